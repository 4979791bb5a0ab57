//! What the adaptive Runge–Kutta steppers (DOPRI5, DOP853) share off their hot path: the
//! start of a run (initial step, a cached f that must be refreshed) and the errors that end one.

#![allow(clippy::needless_range_loop)] // fixed-size arrays, several operands per index

use super::{all_finite, integration_error, Limits, OdeSystem, Stats, Status, Tolerances};
use crate::error::{Error, Failure, Result};

/// A proposed step reaching within 1 % of `t_limit` is stretched to land on it (as Hairer's
/// codes do with their end point), instead of leaving a sliver step.
pub(crate) const LANDING_STRETCH: f64 = 1.01;

/// A step-size proposal as given by the caller: finite and > 0.
pub(crate) fn proposal(h: f64) -> Result<f64> {
    if h.is_finite() && h > 0.0 {
        Ok(h)
    } else {
        Err(Error::invalid("h", format!("must be finite and > 0, got {h}")))
    }
}

/// The attempt of proposed size `h` from `t`: it ends at `t_new`, exactly on `t_limit` when it
/// would reach within 1 % of it (`landing`); `hs = t_new − t` is the step actually taken, with
/// which θ(t_new) = 1 exactly in the dense output.
#[derive(Clone, Copy)]
pub(crate) struct Attempt {
    pub t_new: f64,
    pub hs: f64,
    pub landing: bool,
}

impl Attempt {
    #[inline]
    pub fn new(t: f64, h: f64, t_limit: f64) -> Self {
        let landing = t + LANDING_STRETCH * h >= t_limit;
        let t_new = if landing { t_limit } else { t + h };
        Self { t_new, hs: t_new - t, landing }
    }

    /// Shorter than the floor (a step shortened to land is exempt: the caller chose its length).
    #[inline]
    pub fn too_short(&self, h_floor: f64) -> bool {
        !self.landing && (self.hs <= 0.0 || self.hs < h_floor)
    }

    /// The proposal after this attempt was accepted, from the controller's factor `inv_fac`
    /// (h_new / hs), and whether the step was clipped to land. A step shortened to land says
    /// little about the natural step size: the proposal it was cut from is kept (if the short
    /// step suggests more, fine). Right after a rejection the step does not grow.
    #[inline]
    pub fn next_proposal(&self, h: f64, inv_fac: f64, last_rejected: bool) -> (f64, bool) {
        let clipped = self.landing && self.hs < h;
        let mut h_new = self.hs * inv_fac;
        if clipped {
            h_new = h_new.max(h);
        }
        if last_rejected {
            h_new = h_new.min(if clipped { h } else { self.hs });
        }
        (h_new, clipped)
    }
}

/// Hairer's `hinit` for a method of order `order`: a step whose explicit-Euler error estimate
/// is ~0.01 in the error norm, refined by a second-derivative estimate from one extra RHS
/// evaluation (counted in `stats`).
pub(crate) fn initial_step<const N: usize, S: OdeSystem<N> + ?Sized>(
    sys: &S,
    (t, y, f0): (f64, &[f64; N], &[f64; N]),
    tol: Tolerances,
    limits: Limits,
    order: i32,
    stats: &mut Stats,
) -> f64 {
    let n = N as f64;
    let mut sk = [0.0; N];
    let (mut dnf, mut dny) = (0.0, 0.0);
    for i in 0..N {
        sk[i] = tol.atol + tol.rtol * y[i].abs();
        dnf += (f0[i] / sk[i]).powi(2);
        dny += (y[i] / sk[i]).powi(2);
    }
    let (dnf, dny) = ((dnf / n).sqrt(), (dny / n).sqrt());
    let mut h = if dnf <= 1e-5 || dny <= 1e-5 { 1e-6 } else { 0.01 * dny / dnf };
    h = h.min(limits.h_max);
    let mut y1 = [0.0; N];
    for i in 0..N {
        y1[i] = y[i] + h * f0[i];
    }
    let mut f1 = [0.0; N];
    sys.rhs(t + h, &y1, &mut f1);
    stats.rhs_evals += 1;
    stats.initial_steps += 1;
    let mut d2 = 0.0;
    for i in 0..N {
        d2 += ((f1[i] - f0[i]) / sk[i]).powi(2);
    }
    let der2 = (d2 / n).sqrt() / h;
    // f64::max ignores a NaN from a non-finite f1: then only the first guess is used.
    let der12 = der2.max(dnf);
    let h1 = if der12 <= 1e-15 { (h * 1e-3).max(1e-6) } else { (0.01 / der12).powf(1.0 / order as f64) };
    let mut h = (100.0 * h).min(h1).min(limits.h_max);
    if !(h.is_finite() && h > 0.0) {
        h = 1e-6_f64.min(limits.h_max);
    }
    h.max(limits.h_min)
}

/// Make the cached f(t, y) usable before a step, or say why it cannot be (off the hot path).
#[cold]
#[inline(never)]
pub(crate) fn refresh_rhs<const N: usize, S: OdeSystem<N> + ?Sized>(
    sys: &S,
    (t, y): (f64, &[f64; N]),
    f: &mut [f64; N],
    status: &mut Status,
    stats: &mut Stats,
) -> Result<()> {
    match *status {
        Status::Ready => Ok(()),
        Status::Uninit => Err(Error::invalid("stepper", "reset(t, y) must be called before step")),
        Status::BadState => Err(integration_error(
            Failure::NonFinite,
            "non-finite initial time or state given to reset".into(),
            t,
            y,
        )),
        Status::BadRhs => Err(bad_rhs(t, y, f)),
        Status::NeedRhs => {
            sys.rhs(t, y, f);
            stats.rhs_evals += 1;
            stats.restarts += 1;
            if all_finite(f) {
                *status = Status::Ready;
                Ok(())
            } else {
                *status = Status::BadRhs;
                Err(bad_rhs(t, y, f))
            }
        }
    }
}

/// A restart at (t, y): f(t, y) evaluated into `f` and the status it leaves (`Ready`, or why
/// the next step must fail).
pub(crate) fn restart<const N: usize, S: OdeSystem<N> + ?Sized>(
    sys: &S,
    t: f64,
    y: &[f64; N],
    f: &mut [f64; N],
    stats: &mut Stats,
) -> Status {
    if !(t.is_finite() && all_finite(y)) {
        return Status::BadState;
    }
    sys.rhs(t, y, f);
    stats.rhs_evals += 1;
    stats.restarts += 1;
    if all_finite(f) {
        Status::Ready
    } else {
        Status::BadRhs
    }
}

#[cold]
pub(crate) fn bad_rhs<const N: usize>(t: f64, y: &[f64; N], f: &[f64; N]) -> Error {
    integration_error(
        Failure::NonFinite,
        format!("non-finite derivative f(t, y) at the step start: {f:?}"),
        t,
        y,
    )
}

#[cold]
#[inline(never)]
pub(crate) fn too_many_steps<const N: usize>(limits: &Limits, stats: &Stats, t: f64, y: &[f64; N]) -> Error {
    integration_error(
        Failure::StepBudget,
        format!(
            "maximum number of steps exceeded (max_steps = {}: {} accepted, {} rejected)",
            limits.max_steps, stats.steps, stats.rejected
        ),
        t,
        y,
    )
}

#[cold]
#[inline(never)]
pub(crate) fn step_too_small<const N: usize>(
    limits: &Limits,
    h: f64,
    nonfinite: bool,
    t: f64,
    y: &[f64; N],
) -> Error {
    let floor = limits.h_min.max(10.0 * f64::EPSILON * t.abs());
    let why = if nonfinite {
        "non-finite state or derivative in the trial steps; step size"
    } else {
        "step size too small (error tolerance cannot be met: blow-up, stiffness or an \
         unhandled discontinuity?):"
    };
    integration_error(
        if nonfinite { Failure::NonFinite } else { Failure::StepTooSmall },
        format!("{why} h = {h:e} below the minimum {floor:e} (h_min = {:e})", limits.h_min),
        t,
        y,
    )
}
