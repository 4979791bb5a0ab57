//! Chebyshev series on an interval: the representation of one smooth piece of stiffness.

use crate::error::{Error, Result};

/// f(x) = Σ_n c_n T_n(t), t = (2x − lo − hi) / (hi − lo), for x in [lo, hi].
#[derive(Debug, Clone, PartialEq)]
pub struct Chebyshev {
    lo: f64,
    hi: f64,
    coeffs: Vec<f64>,
}

impl Chebyshev {
    pub fn new(lo: f64, hi: f64, coeffs: Vec<f64>) -> Result<Self> {
        if !(lo.is_finite() && hi.is_finite() && hi > lo) {
            return Err(Error::invalid(
                "chebyshev interval",
                format!("needs finite lo < hi, got [{lo}, {hi}]"),
            ));
        }
        if coeffs.is_empty() || coeffs.iter().any(|c| !c.is_finite()) {
            return Err(Error::invalid(
                "chebyshev coefficients",
                "need at least one coefficient, all finite",
            ));
        }
        Ok(Self { lo, hi, coeffs })
    }

    pub fn lo(&self) -> f64 {
        self.lo
    }

    pub fn hi(&self) -> f64 {
        self.hi
    }

    pub fn coeffs(&self) -> &[f64] {
        &self.coeffs
    }

    /// Clenshaw recurrence; no allocation. Outside [lo, hi] it extrapolates (callers pick the piece).
    #[inline]
    pub fn eval(&self, x: f64) -> f64 {
        let t = (2.0 * x - self.lo - self.hi) / (self.hi - self.lo);
        let t2 = 2.0 * t;
        let (mut b1, mut b2) = (0.0, 0.0);
        for &c in self.coeffs[1..].iter().rev() {
            let b0 = c + t2 * b1 - b2;
            b2 = b1;
            b1 = b0;
        }
        self.coeffs[0] + t * b1 - b2
    }

    /// Value and derivative d f / d x (Clenshaw for the series and its derivative together).
    #[inline]
    pub fn eval_with_derivative(&self, x: f64) -> (f64, f64) {
        let scale = 2.0 / (self.hi - self.lo);
        let t = (x - self.lo) * scale - 1.0;
        // Recurrences for T_n(t) and T_n'(t) summed directly: stable for the modest degrees used.
        let (mut t_prev, mut t_cur) = (1.0, t);
        let (mut d_prev, mut d_cur) = (0.0, 1.0);
        let mut f = self.coeffs[0];
        let mut df = 0.0;
        if self.coeffs.len() > 1 {
            f += self.coeffs[1] * t_cur;
            df += self.coeffs[1] * d_cur;
        }
        for &c in &self.coeffs[2.min(self.coeffs.len())..] {
            let t_next = 2.0 * t * t_cur - t_prev;
            let d_next = 2.0 * t_cur + 2.0 * t * d_cur - d_prev;
            f += c * t_next;
            df += c * d_next;
            t_prev = t_cur;
            t_cur = t_next;
            d_prev = d_cur;
            d_cur = d_next;
        }
        (f, df * scale)
    }

    /// Exact ∫_lo^hi f(x) dx: ∫_{-1}^{1} T_n = 2 / (1 − n²) for even n, 0 for odd n.
    pub fn integral(&self) -> f64 {
        let half = 0.5 * (self.hi - self.lo);
        self.coeffs
            .iter()
            .enumerate()
            .filter(|(n, _)| n % 2 == 0)
            .map(|(n, c)| c * 2.0 / (1.0 - (n * n) as f64))
            .sum::<f64>()
            * half
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series_of_t3() -> Chebyshev {
        // T_3(t) = 4t³ − 3t on [1, 3] (t = x − 2)
        Chebyshev::new(1.0, 3.0, vec![0.0, 0.0, 0.0, 1.0]).unwrap()
    }

    #[test]
    fn clenshaw_matches_closed_form() {
        let c = series_of_t3();
        for &x in &[1.0, 1.3, 2.0, 2.71, 3.0] {
            let t: f64 = x - 2.0;
            assert!((c.eval(x) - (4.0 * t * t * t - 3.0 * t)).abs() < 1e-15);
            let (f, df) = c.eval_with_derivative(x);
            assert!((f - c.eval(x)).abs() < 1e-14);
            assert!((df - (12.0 * t * t - 3.0)).abs() < 1e-13);
        }
    }

    #[test]
    fn exact_integral() {
        // ∫_1^3 (1 + 2 T_2) dx with T_2 = 2t² − 1: ∫_{-1}^{1} (4t² − 1) dt = 8/3 − 2 = 2/3
        let c = Chebyshev::new(1.0, 3.0, vec![1.0, 5.0, 2.0]).unwrap();
        assert!((c.integral() - 2.0 / 3.0).abs() < 1e-15);
        assert_eq!(series_of_t3().integral(), 0.0);
    }

    #[test]
    fn refuses_bad_input() {
        assert!(Chebyshev::new(1.0, 1.0, vec![1.0]).is_err());
        assert!(Chebyshev::new(0.0, 1.0, vec![]).is_err());
        assert!(Chebyshev::new(0.0, 1.0, vec![f64::NAN]).is_err());
        let msg = Chebyshev::new(2.0, 1.0, vec![1.0]).unwrap_err().to_string();
        assert!(msg.contains("chebyshev interval"), "{msg}");
    }
}
