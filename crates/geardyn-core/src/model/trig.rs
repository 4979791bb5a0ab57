//! sin and cos of moderate arguments (|x| ≲ 10⁴), to ~1 ulp, without a libm call.
//!
//! The transmission error is evaluated in every right-hand side and every event scan; libm's
//! `sin_cos` (with its general range reduction) dominated the profile. Here: Cody–Waite
//! reduction by π/2 with a three-part constant, then Taylor polynomials on [−π/4, π/4]
//! (truncation < 2e-17 there).

use std::f64::consts::FRAC_PI_2;

const PIO2_1: f64 = 1.570_796_326_734_125_6; // π/2 to 33 bits
const PIO2_2: f64 = 6.077_100_506_303_966e-11; // next 33 bits
const PIO2_3: f64 = 2.022_266_248_795_950_6e-21; // the rest

#[inline]
fn sin_poly(x: f64) -> f64 {
    let x2 = x * x;
    // x − x³/3! + … − x¹⁵/15!
    let p = -7.647_163_731_819_816e-13;
    let p = p * x2 + 1.605_904_383_682_161_3e-10;
    let p = p * x2 - 2.505_210_838_544_172e-8;
    let p = p * x2 + 2.755_731_922_398_589e-6;
    let p = p * x2 - 1.984_126_984_126_984e-4;
    let p = p * x2 + 8.333_333_333_333_333e-3;
    let p = p * x2 - 1.666_666_666_666_666_6e-1;
    x + x * x2 * p
}

#[inline]
fn cos_poly(x: f64) -> f64 {
    let x2 = x * x;
    // 1 − x²/2! + … + x¹⁶/16!
    let p = 4.779_477_332_387_385e-14;
    let p = p * x2 - 1.147_074_559_772_972_5e-11;
    let p = p * x2 + 2.087_675_698_786_81e-9;
    let p = p * x2 - 2.755_731_922_398_589_3e-7;
    let p = p * x2 + 2.480_158_730_158_73e-5;
    let p = p * x2 - 1.388_888_888_888_889e-3;
    let p = p * x2 + 4.166_666_666_666_666_4e-2;
    let p = p * x2 - 0.5;
    1.0 + x2 * p
}

/// Round to nearest by the 1.5·2⁵² trick (no libm call on targets without SSE4.1).
#[inline]
fn round_nearest(x: f64) -> f64 {
    const MAGIC: f64 = 6_755_399_441_055_744.0;
    (x + MAGIC) - MAGIC
}

/// (sin x, cos x).
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    let k = round_nearest(x / FRAC_PI_2);
    let r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3;
    let (s, c) = (sin_poly(r), cos_poly(r));
    match (k as i64).rem_euclid(4) {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn matches_libm_to_a_few_ulp() {
        let mut worst: f64 = 0.0;
        for i in 0..200_001 {
            let x = -50.0 + 1e-3 * i as f64 * 1.000_037;
            let (s, c) = super::sin_cos(x);
            let (s0, c0) = x.sin_cos();
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
        }
        assert!(worst < 4e-16, "{worst}");
    }
}
