//! ln and exp for the step-size controller, as short polynomials.
//!
//! The PI controller raises error norms to fractional powers once per step; with libm's
//! `ln`/`exp` that was ~8 % of the integrator's time. A step-size factor needs a few digits, not
//! sixteen: these are accurate to ~2e-11 relative (tested against libm to 1e-9), branch-light and inlined.

use std::f64::consts::{LN_2, LOG2_E, SQRT_2};

/// ln x for x ≥ 0 (0 → −∞; subnormals → ln of the smallest normal; NaN and ∞ not expected).
#[inline]
pub fn ln(x: f64) -> f64 {
    if x < f64::MIN_POSITIVE {
        return if x == 0.0 { f64::NEG_INFINITY } else { -708.396_418_532_264_1 };
    }
    let bits = x.to_bits();
    let mut k = ((bits >> 52) as i64) - 1023;
    let mut m = f64::from_bits((bits & ((1u64 << 52) - 1)) | (1023u64 << 52)); // [1, 2)
    if m > SQRT_2 {
        m *= 0.5;
        k += 1;
    }
    // ln m = 2 atanh s, s = (m − 1)/(m + 1) ∈ [−0.172, 0.172]: odd series to s¹¹, tail < 2e-11 |s|
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    let p = s2.mul_add(1.0 / 11.0, 1.0 / 9.0);
    let p = s2.mul_add(p, 1.0 / 7.0);
    let p = s2.mul_add(p, 0.2);
    let p = s2.mul_add(p, 1.0 / 3.0);
    let p = s2.mul_add(p, 1.0);
    (k as f64).mul_add(LN_2, 2.0 * s * p)
}

/// eˣ for x in [−700, 700] (clamped there).
#[inline]
pub fn exp(x: f64) -> f64 {
    let x = x.clamp(-700.0, 700.0);
    let k = (x * LOG2_E).round();
    let r = k.mul_add(-LN_2, x); // |r| ≤ ln2/2
                                 // Taylor to r⁹ (Horner on 1/n!): tail < r¹⁰/10! ≈ 7e-12
    let mut p: f64 = 1.0 / 362_880.0;
    for c in [1.0 / 40_320.0, 1.0 / 5040.0, 1.0 / 720.0, 1.0 / 120.0, 1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0, 1.0] {
        p = p.mul_add(r, c);
    }
    p * f64::from_bits(((k as i64 + 1023) as u64) << 52)
}

#[cfg(test)]
mod tests {
    #[test]
    fn ln_and_exp_match_libm() {
        let mut worst = (0.0f64, 0.0f64);
        for i in 0..=20_000 {
            // ln over 1e-300 … 1e300 log-uniformly; exp over [−700, 700]
            let x = 10f64.powf(-300.0 + 600.0 * i as f64 / 20_000.0);
            worst.0 = worst.0.max((super::ln(x) - x.ln()).abs() / x.ln().abs().max(1.0));
            let y = -700.0 + 1400.0 * i as f64 / 20_000.0;
            worst.1 = worst.1.max((super::exp(y) - y.exp()).abs() / y.exp());
        }
        assert!(worst.0 < 1e-9 && worst.1 < 1e-9, "relative errors ln, exp: {worst:?}");
        assert_eq!(super::ln(0.0), f64::NEG_INFINITY);
        assert_eq!(super::ln(1.0), 0.0);
        assert!((super::ln(5e-324) - f64::MIN_POSITIVE.ln()).abs() < 1e-9);
        assert_eq!(super::exp(0.0), 1.0);
        assert_eq!(super::exp(f64::NEG_INFINITY), super::exp(-700.0));
    }
}
