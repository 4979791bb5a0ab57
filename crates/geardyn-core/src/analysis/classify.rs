//! Motion classification from a Poincaré section.
//!
//! * P-n: the smallest n ≤ n_max with |x_{k+n} − x_k| ≤ tol·scale for every k (scale: the
//!   section's extent, so the tolerance is relative to the attractor, tied by the caller to
//!   the integration tolerance);
//! * otherwise aperiodic, and only a Lyapunov exponent says more: chaotic if the largest
//!   exponent exceeds the threshold, quasi-periodic if it is within ± the threshold of 0.
//!   Without an exponent, or with a clearly negative one (the motion is still converging to
//!   a periodic orbit, see `settle`), the class stays "aperiodic": no guess. The spectral
//!   line fraction (the share of the section's variance in its strongest lines) is reported
//!   beside the class as a hint, never used for it.

use crate::error::{require_positive, Error, Result};

/// Detected motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Motion {
    Periodic(u32),
    QuasiPeriodic,
    Chaotic,
    /// Not periodic within the tolerance, and no Lyapunov exponent to say more.
    Aperiodic,
    /// Too few points, a failed integration, or no section points at all.
    Unresolved,
}

/// (code, name) of the non-periodic classes; a code n ≥ 1 is "P-n".
pub const MOTION_CODES: [(i32, &str); 4] =
    [(0, "unresolved"), (-1, "quasi-periodic"), (-2, "chaotic"), (-3, "aperiodic")];

impl Motion {
    /// Stable integer codes for datasets: n ≥ 1 periodic, else [`MOTION_CODES`].
    pub fn code(self) -> i32 {
        match self {
            Motion::Periodic(n) => n as i32,
            Motion::QuasiPeriodic => -1,
            Motion::Chaotic => -2,
            Motion::Aperiodic => -3,
            Motion::Unresolved => 0,
        }
    }
}

/// The longest period n a record is classified P-n with (ClassifyOptions::max_period).
pub const MAX_PERIOD: u32 = 4096;

/// Settings of [`classify`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClassifyOptions {
    pub max_period: u32,
    /// Relative tolerance of the repetition test.
    pub tol: f64,
    /// Lyapunov exponent (per mesh period) above which aperiodic motion is chaotic (and
    /// within ± which it is quasi-periodic).
    pub lyapunov_threshold: f64,
    /// The system's slowest modal decay rate per unit τ (−Re of the least-damped eigenvalue of
    /// the linearised system): how long a transient takes to die out, in natural time, however
    /// many mesh periods that is (see `settle::assess`). 0: unknown, no such check.
    pub decay_rate: f64,
}

impl Default for ClassifyOptions {
    fn default() -> Self {
        Self { max_period: 64, tol: 1e-5, lyapunov_threshold: 5e-3, decay_rate: 0.0 }
    }
}

impl ClassifyOptions {
    /// The repetition tolerance that goes with an integration tolerance: 10³·rtol (the section
    /// points of a settled P-n orbit repeat to a few hundred rtol), at least 1e-9.
    pub fn for_rtol(rtol: f64) -> Self {
        Self { tol: (1e3 * rtol).max(1e-9), ..Self::default() }
    }

    pub fn validate(&self) -> Result<()> {
        if !(self.tol.is_finite() && self.tol > 0.0 && self.tol < 1.0) {
            return Err(Error::invalid("period_tol", format!("must be in (0, 1), got {}", self.tol)));
        }
        if !(1..=MAX_PERIOD).contains(&self.max_period) {
            return Err(Error::invalid(
                "max_period",
                format!("must be in [1, {MAX_PERIOD}], got {}", self.max_period),
            ));
        }
        require_positive("lyapunov_threshold", self.lyapunov_threshold)?;
        crate::error::require_nonnegative("decay_rate", self.decay_rate)?;
        Ok(())
    }
}

/// Smallest period n of the section sequence `points` (rows of `dim` values), or None.
pub fn detect_period(points: &[f64], dim: usize, max_period: u32, tol: f64) -> Option<u32> {
    let rows = points.len().checked_div(dim).unwrap_or(0);
    if rows < 2 {
        return None;
    }
    let scale = section_scale(points, dim);
    'n: for n in 1..=max_period.min((rows / 2) as u32) {
        let n = n as usize;
        for r in 0..rows - n {
            for d in 0..dim {
                if (points[(r + n) * dim + d] - points[r * dim + d]).abs() > tol * scale[d] {
                    continue 'n;
                }
            }
        }
        return Some(n as u32);
    }
    None
}

/// Scale per coordinate of a section: its extent, floored by its magnitude (a P-1 orbit has
/// zero extent, so any repetition within tol·|x| counts).
pub fn section_scale(points: &[f64], dim: usize) -> Vec<f64> {
    let rows = points.len().checked_div(dim).unwrap_or(0);
    (0..dim)
        .map(|d| {
            let (mut lo, mut hi, mut mag) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
            for r in 0..rows {
                let v = points[r * dim + d];
                lo = lo.min(v);
                hi = hi.max(v);
                mag = mag.max(v.abs());
            }
            (hi - lo).max(mag).max(1e-300)
        })
        .collect()
}

/// The line fraction looks at the last this many points of a series: enough bins to separate
/// lines from a broadband floor, and a bounded cost (n²/2 products) whatever the record length.
pub const LINE_FRACTION_WINDOW: usize = 2048;

/// Share of the variance of a series held by its 4 strongest spectral lines (each ±2 bins,
/// Hann window), over its last LINE_FRACTION_WINDOW points: ≈ 1 for (quasi-)periodic
/// sequences, small for broadband (chaotic) ones.
pub fn line_fraction(series: &[f64]) -> f64 {
    use std::f64::consts::TAU;
    let series = &series[series.len().saturating_sub(LINE_FRACTION_WINDOW)..];
    let n = series.len();
    if n < 8 {
        return f64::NAN;
    }
    let mean = series.iter().sum::<f64>() / n as f64;
    let w: Vec<f64> = (0..n).map(|k| 0.5 - 0.5 * (TAU * k as f64 / (n - 1) as f64).cos()).collect();
    let x: Vec<f64> = series.iter().zip(&w).map(|(v, w)| (v - mean) * w).collect();
    // direct DFT on a table of the n roots of unity (exact twiddles: (f k) mod n indexes them)
    let roots: Vec<(f64, f64)> = (0..n).map(|k| (TAU * k as f64 / n as f64).sin_cos()).collect();
    let power: Vec<f64> = (0..=n / 2)
        .map(|f| {
            let (mut re, mut im, mut j) = (0.0, 0.0, 0);
            for v in &x {
                let (s, c) = roots[j];
                re += v * c;
                im -= v * s;
                j += f;
                if j >= n {
                    j -= n;
                }
            }
            re * re + im * im
        })
        .collect();
    let total: f64 = power.iter().sum();
    if total <= 0.0 {
        return 1.0;
    }
    let mut taken = vec![false; power.len()];
    let mut held = 0.0;
    for _ in 0..4 {
        let peak = (0..power.len()).filter(|&i| !taken[i]).max_by(|&a, &b| power[a].total_cmp(&power[b]));
        let Some(p) = peak else { break };
        for i in p.saturating_sub(2)..=(p + 2).min(power.len() - 1) {
            if !taken[i] {
                taken[i] = true;
                held += power[i];
            }
        }
    }
    held / total
}

/// Classify a section sequence (rows of `dim` values); returns the class and the spectral
/// line fraction of its first coordinate (1 for periodic motion).
pub fn classify(points: &[f64], dim: usize, lyapunov: Option<f64>, opts: &ClassifyOptions) -> (Motion, f64) {
    let rows = points.len().checked_div(dim).unwrap_or(0);
    if rows < 4 {
        return (Motion::Unresolved, f64::NAN);
    }
    if let Some(n) = detect_period(points, dim, opts.max_period, opts.tol) {
        return (Motion::Periodic(n), 1.0);
    }
    let series: Vec<f64> = (0..rows).map(|r| points[r * dim]).collect();
    (aperiodic_class(lyapunov, opts.lyapunov_threshold), line_fraction(&series))
}

/// The class of an aperiodic section given (or not) its largest Lyapunov exponent.
pub fn aperiodic_class(lyapunov: Option<f64>, threshold: f64) -> Motion {
    match lyapunov {
        Some(l) if l > threshold => Motion::Chaotic,
        Some(l) if l >= -threshold => Motion::QuasiPeriodic,
        _ => Motion::Aperiodic,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn periodic(n: usize, rows: usize) -> Vec<f64> {
        (0..rows).flat_map(|k| [((k % n) as f64 * 1.3).sin() + 2.0, ((k % n) as f64).cos()]).collect()
    }

    #[test]
    fn periodic_sections_are_found() {
        for n in [1, 2, 4, 8] {
            let (m, _) = classify(&periodic(n, 200), 2, None, &ClassifyOptions::default());
            assert_eq!(m, Motion::Periodic(n as u32));
        }
        // noise below the tolerance is still periodic, above it not
        let mut p = periodic(2, 200);
        for (i, v) in p.iter_mut().enumerate() {
            *v += 1e-7 * ((i * i) as f64 * 0.37).sin(); // aperiodic noise
        }
        assert_eq!(detect_period(&p, 2, 64, 1e-5), Some(2));
        assert_eq!(detect_period(&p, 2, 64, 1e-9), None);
    }

    #[test]
    fn line_fraction_reads_the_last_window_and_equals_the_plain_dft() {
        use std::f64::consts::TAU;
        // the plain O(n²) sine-cosine DFT, written out, on a short series
        let series: Vec<f64> =
            (0..300).map(|k| (0.37 * k as f64).sin() + 0.1 * ((k * k) as f64).cos()).collect();
        let n = series.len();
        let mean = series.iter().sum::<f64>() / n as f64;
        let x: Vec<f64> = series
            .iter()
            .enumerate()
            .map(|(k, v)| (v - mean) * (0.5 - 0.5 * (TAU * k as f64 / (n - 1) as f64).cos()))
            .collect();
        let power: Vec<f64> = (0..=n / 2)
            .map(|f| {
                let (re, im) = x.iter().enumerate().fold((0.0, 0.0), |(re, im), (k, v)| {
                    let (s, c) = (TAU * (f * k) as f64 / n as f64).sin_cos();
                    (re + v * c, im - v * s)
                });
                re * re + im * im
            })
            .collect();
        // the same four strongest lines, ±2 bins each, picked from the plain spectrum
        let total: f64 = power.iter().sum();
        let mut taken = vec![false; power.len()];
        let mut held = 0.0;
        for _ in 0..4 {
            let p = (0..power.len())
                .filter(|&i| !taken[i])
                .max_by(|&a, &b| power[a].total_cmp(&power[b]))
                .unwrap();
            for i in p.saturating_sub(2)..=(p + 2).min(power.len() - 1) {
                if !taken[i] {
                    taken[i] = true;
                    held += power[i];
                }
            }
        }
        let lf = line_fraction(&series);
        assert!((lf - held / total).abs() < 1e-12, "{lf} vs {}", held / total);
        // a long record: its last window only (the cost stays bounded)
        let long: Vec<f64> = (0..100_000).map(|k| (0.37 * k as f64).sin() + ((k / 50_000) as f64)).collect();
        let tail = &long[long.len() - LINE_FRACTION_WINDOW..];
        assert_eq!(line_fraction(&long).to_bits(), line_fraction(tail).to_bits());
    }

    #[test]
    fn quasi_periodic_and_chaotic_sections() {
        let alpha = (5f64.sqrt() - 1.0) / 2.0; // golden mean rotation: points on a closed curve
        let qp: Vec<f64> = (0..256)
            .flat_map(|k| {
                let t = std::f64::consts::TAU * alpha * k as f64;
                [t.cos(), t.sin()]
            })
            .collect();
        let (m, lf) = classify(&qp, 2, None, &ClassifyOptions::default());
        assert_eq!(m, Motion::Aperiodic); // no exponent: no guess
        assert!(lf > 0.9, "a discrete spectrum: line fraction {lf}");
        // the logistic map at r = 4 is chaotic (Lyapunov exponent ln 2)
        let mut x = 0.1234f64;
        let chaos: Vec<f64> = (0..256)
            .flat_map(|_| {
                x = 4.0 * x * (1.0 - x);
                [x, 0.0]
            })
            .collect();
        let (m, lf) = classify(&chaos, 2, None, &ClassifyOptions::default());
        assert_eq!(m, Motion::Aperiodic);
        assert!(lf < 0.5, "a broadband spectrum: line fraction {lf}");
        // an exponent, when given, decides; a clearly negative one says nothing but "aperiodic"
        let o = ClassifyOptions::default();
        assert_eq!(classify(&qp, 2, Some(0.2), &o).0, Motion::Chaotic);
        assert_eq!(classify(&chaos, 2, Some(1e-4), &o).0, Motion::QuasiPeriodic);
        assert_eq!(classify(&chaos, 2, Some(-1e-4), &o).0, Motion::QuasiPeriodic);
        assert_eq!(classify(&chaos, 2, Some(-0.1), &o).0, Motion::Aperiodic);
        assert_eq!(classify(&chaos, 2, Some(f64::NAN), &o).0, Motion::Aperiodic);
    }

    #[test]
    fn too_few_points_are_unresolved() {
        assert_eq!(classify(&[1.0, 2.0], 2, None, &ClassifyOptions::default()).0, Motion::Unresolved);
        assert_eq!(Motion::Chaotic.code(), -2);
    }
}
