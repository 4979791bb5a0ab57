//! The adaptive embedded Runge–Kutta stepper that DOPRI5 and DOP853 share, as scipy's
//! `integrate/_ivp` separates its `RungeKutta` solver from a method's tableau: [`EmbeddedRk`]
//! carries the state, the step-size proposal and its controller, the accept/reject bookkeeping,
//! landing on `t_limit`, restarts, budgets and failures; a [`RkScheme`] supplies what differs
//! between methods — the stages of an attempt with its error norm, f at the new point and the
//! step's dense output.

#![allow(clippy::needless_range_loop)] // fixed-size arrays, several operands per index

use super::{
    bad_limit, check_dim, fastmath, integration_error, DenseSegment, Limits, OdeSystem, Position, Stats,
    Status, Stepper, Tolerances,
};
use crate::error::{Error, Failure, Result};

/// Hairer's floor of the previous error norm in a PI controller's term, log₂ 1e-4 (and its value
/// after a restart).
pub(crate) const LG_FACOLD_MIN: f64 = -13.287_712_379_549_449;

/// log₂ 0.9: Hairer's safety factor, the same in both methods, enters the step-size factor's
/// exponent.
pub(crate) const LG_SAFE: f64 = -0.152_003_093_445_049_3;
const SAFE: f64 = 0.9;

/// A step-size controller of Hairer's form: after an accepted step of error norm err the next
/// step is h/fac, fac = err^expo / facold^beta / 0.9 bounded to [facc2, facc1] (facold: the
/// previous accepted error norm, floored at 1e-4; beta = 0: no PI term); after a rejection
/// h/min(facc1, err^expo / 0.9). The constants are those of the methods' codes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Controller {
    /// Exponent of the error norm.
    pub expo: f64,
    /// Weight of the previous accepted error norm (the PI term); 0: none.
    pub beta: f64,
    /// The most a step shrinks by (Hairer's 1/FAC1).
    pub facc1: f64,
    /// 1 over the most a step grows by (Hairer's 1/FAC2).
    pub facc2: f64,
}

impl Controller {
    /// 1/fac after an accepted step, from lg_err = log₂ err and the previous log₂ facold:
    /// 2^(−expo·lg_err + beta·lg_facold + log₂ 0.9) (err = 0: the growth bound).
    #[inline(always)]
    pub fn accepted(&self, lg_err: f64, lg_facold: f64) -> f64 {
        // beta is a method's constant: without a PI term this folds to log₂ 0.9 at compile time
        let base = if self.beta == 0.0 { LG_SAFE } else { self.beta.mul_add(lg_facold, LG_SAFE) };
        fastmath::exp2((-self.expo).mul_add(lg_err, base)).clamp(1.0 / self.facc1, 1.0 / self.facc2)
    }

    /// The next attempt after a rejected one of length `hs` and squared error norm `err2`: shrunk
    /// with the error alone, by at most `facc1` (also for a NaN/∞ estimate: `min` ignores NaN).
    #[inline]
    pub fn rejected(&self, hs: f64, err2: f64) -> f64 {
        hs / self.facc1.min(err2.sqrt().powf(self.expo) / SAFE)
    }
}

/// One attempted step: from (t, y), where f = `f`, to `t_new`, of length `hs = t_new − t` (with
/// which θ(t_new) = 1 exactly in the dense output), at the tolerances `tol`.
#[derive(Clone, Copy, Debug)]
pub struct Trial<'a, const N: usize> {
    pub t: f64,
    pub t_new: f64,
    pub hs: f64,
    pub y: &'a [f64; N],
    pub f: &'a [f64; N],
    pub tol: Tolerances,
}

impl<const N: usize> Trial<'_, N> {
    /// The error scale of each component, atol + rtol·max(mᵢ(y_old), mᵢ(y_new)) with m the
    /// system's [`magnitudes`](OdeSystem::magnitudes) (|yᵢ| by default): the attempt is
    /// accepted when its error estimates are within these in the method's norm.
    #[inline(always)]
    pub fn error_scales<S: OdeSystem<N> + ?Sized>(&self, sys: &S, yn: &[f64; N]) -> [f64; N] {
        let Tolerances { rtol, atol } = self.tol;
        let (m0, m1) = (sys.magnitudes(self.y), sys.magnitudes(yn));
        let mut sc = [0.0; N];
        for i in 0..N {
            sc[i] = atol + rtol * m0[i].max(m1[i]);
        }
        sc
    }
}

/// What an attempt gives.
#[derive(Clone, Debug)]
pub enum Outcome<const N: usize> {
    /// Within tolerance (squared error norm `err2` ≤ 1): the new state `y`, f there, and the
    /// step's interpolant (its interior of the method's order after
    /// [`densify`](RkScheme::densify)).
    Accepted { err2: f64, y: [f64; N], f: [f64; N], seg: DenseSegment<N> },
    /// Beyond it, or not finite (`err2` NaN).
    Rejected { err2: f64 },
}

/// A method's constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spec {
    /// Order of the solution (the initial-step heuristic scales with it).
    pub order: i32,
    /// Order of the dense output, see [`Stepper::DENSE_ORDER`].
    pub dense_order: u32,
    pub control: Controller,
}

/// What an embedded Runge–Kutta method supplies to [`EmbeddedRk`]: its stages, error norm and
/// dense output, and its constants.
pub trait RkScheme<const N: usize>: Clone + std::fmt::Debug + Default {
    const SPEC: Spec;

    /// One attempt, its right-hand-side evaluations counted in `stats`.
    fn attempt<S: OdeSystem<N> + ?Sized>(&mut self, sys: &S, at: Trial<N>, stats: &mut Stats) -> Outcome<N>;

    /// A restart: the last step is forgotten (the interpolant is now a point, exact).
    #[inline]
    fn forget_step(&mut self) {}

    /// See [`Stepper::densify`]; `seg` is the last accepted step's interpolant.
    #[inline]
    fn densify<S: OdeSystem<N> + ?Sized>(&mut self, sys: &S, seg: &mut DenseSegment<N>, stats: &mut Stats) {
        let _ = (sys, seg, stats);
    }

    /// Whether the last step (`seg`, the stepper now at `t`) may be cut at `t_cut`.
    #[inline]
    fn check_cut(&self, seg: &DenseSegment<N>, t_cut: f64, t: f64) -> Result<()> {
        let _ = (seg, t_cut, t);
        Ok(())
    }
}

/// An adaptive embedded Runge–Kutta stepper of dimension N with the method `M`
/// ([`Dopri5`](super::Dopri5), [`Dop853`](super::Dop853); see the [module docs](super)).
///
/// * A step is accepted when the method's error norm, over the scales of
///   [`Trial::error_scales`], is ≤ 1, and advanced with the higher-order solution (local
///   extrapolation).
/// * Step size: the method's [`Controller`], no increase right after a rejection.
/// * Landing: a step that would reach within 1 % of `t_limit` is stretched or cut to end on it
///   exactly. A step cut short that way does not shrink the proposal for the next step nor
///   enter the PI history, so frequent time events cost no extra steps.
/// * Non-finite trial results are rejections: overflow in a too-long trial step is survivable;
///   a genuine NaN region ends in an error naming the non-finite state.
/// * `reset` keeps the proposal; only a stepper without one runs the initial-step heuristic.
#[derive(Clone, Debug)]
pub struct EmbeddedRk<const N: usize, M> {
    tol: Tolerances,
    limits: Limits,
    /// Step-size proposal for the next attempt; NaN = unset.
    h: f64,
    /// log₂ of the previous accepted error norm (PI term), floored at log₂ 1e-4.
    lg_facold: f64,
    last_rejected: bool,
    pos: Position<N>,
    method: M,
}

impl<const N: usize, M: RkScheme<N>> EmbeddedRk<N, M> {
    /// A stepper with validated tolerances and limits. Call [`Stepper::reset`] before stepping.
    pub fn new(tol: Tolerances, limits: Limits) -> Result<Self> {
        check_dim::<N>()?;
        tol.validate()?;
        limits.validate()?;
        let (h, lg_facold, last_rejected) = (f64::NAN, LG_FACOLD_MIN, false);
        Ok(Self { tol, limits, h, lg_facold, last_rejected, pos: Position::new(), method: M::default() })
    }

    /// Builder form of [`set_step_proposal`](Self::set_step_proposal).
    pub fn with_initial_step(mut self, h: f64) -> Result<Self> {
        self.set_step_proposal(h)?;
        Ok(self)
    }

    /// Impose the next step-size proposal (finite, > 0; clipped to `h_max` when used). With a
    /// proposal set, `reset` does not run the initial-step heuristic.
    pub fn set_step_proposal(&mut self, h: f64) -> Result<()> {
        self.h = proposal(h)?;
        Ok(())
    }

    /// The step size the next attempt will use (before clipping to `h_max` / `t_limit`).
    pub fn step_proposal(&self) -> Option<f64> {
        if self.h.is_nan() {
            None
        } else {
            Some(self.h)
        }
    }

    /// Length of the last accepted step (0 right after `reset`).
    pub fn last_step(&self) -> f64 {
        self.pos.seg.t1() - self.pos.seg.t0()
    }

    pub fn tolerances(&self) -> Tolerances {
        self.tol
    }

    /// Change the tolerances (takes effect at the next attempt).
    pub fn set_tolerances(&mut self, tol: Tolerances) -> Result<()> {
        tol.validate()?;
        self.tol = tol;
        Ok(())
    }

    pub fn limits(&self) -> Limits {
        self.limits
    }

    pub fn set_limits(&mut self, limits: Limits) -> Result<()> {
        limits.validate()?;
        self.limits = limits;
        Ok(())
    }
}

impl<const N: usize, M: RkScheme<N>> Stepper<N> for EmbeddedRk<N, M> {
    fn reset<S: OdeSystem<N> + ?Sized>(&mut self, sys: &S, t: f64, y: &[f64; N]) {
        self.pos.restart(sys, t, y);
        self.method.forget_step();
        self.lg_facold = LG_FACOLD_MIN;
        self.last_rejected = false;
        let pos = &mut self.pos;
        if pos.status == Status::Ready && self.h.is_nan() {
            self.h = initial_step(sys, (t, y, &pos.f), self.tol, self.limits, M::SPEC.order, &mut pos.stats);
        }
    }

    #[inline]
    fn step<S: OdeSystem<N> + ?Sized>(&mut self, sys: &S, t_limit: f64) -> Result<()> {
        if self.pos.status != Status::Ready {
            self.pos.refresh(sys)?;
        }
        let (t, y, f) = (self.pos.t, self.pos.y, self.pos.f);
        if t_limit <= t || t_limit.is_nan() {
            return Err(bad_limit(t_limit, t));
        }
        let control = M::SPEC.control;
        let h_floor = self.limits.h_min.max(10.0 * f64::EPSILON * t.abs());
        let mut h = self.h.min(self.limits.h_max);
        let mut nonfinite = false;
        loop {
            let stats = &mut self.pos.stats;
            if stats.steps + stats.rejected >= self.limits.max_steps {
                return Err(too_many_steps(&self.limits, stats, t, &y));
            }
            let attempt = Attempt::new(t, h, t_limit);
            let Attempt { t_new, hs, .. } = attempt;
            if attempt.too_short(h_floor) {
                return Err(step_too_small(&self.limits, hs, nonfinite, t, &y));
            }
            let trial = Trial { t, t_new, hs, y: &y, f: &f, tol: self.tol };
            match self.method.attempt(sys, trial, stats) {
                Outcome::Accepted { err2, y: y_new, f: f_new, seg } => {
                    let lg_err = 0.5 * fastmath::log2(err2); // err = 0: the growth bound
                    let inv_fac = control.accepted(lg_err, self.lg_facold);
                    let (h_new, clipped) = attempt.next_proposal(h, inv_fac, self.last_rejected);
                    if control.beta != 0.0 && !clipped {
                        // a step shortened to land does not enter the PI history either
                        self.lg_facold = lg_err.max(LG_FACOLD_MIN);
                    }
                    self.h = h_new.min(self.limits.h_max);
                    self.last_rejected = false;
                    self.pos.advance(y_new, f_new, seg);
                    return Ok(());
                }
                Outcome::Rejected { err2 } => {
                    // and no growth at the next acceptance
                    stats.rejected += 1;
                    self.last_rejected = true;
                    nonfinite = !err2.is_finite();
                    h = control.rejected(hs, err2);
                }
            }
        }
    }

    const DENSE_ORDER: u32 = M::SPEC.dense_order;

    #[inline]
    fn densify<S: OdeSystem<N> + ?Sized>(&mut self, sys: &S) {
        self.method.densify(sys, &mut self.pos.seg, &mut self.pos.stats);
    }

    stepper_accessors!();

    #[inline]
    fn tolerances(&self) -> Option<Tolerances> {
        Some(self.tol)
    }

    fn truncate(&mut self, t_cut: f64) -> Result<()> {
        self.method.check_cut(&self.pos.seg, t_cut, self.pos.t)?;
        self.pos.cut(t_cut)
    }
}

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
    let m = sys.magnitudes(y);
    for i in 0..N {
        sk[i] = tol.atol + tol.rtol * m[i];
        dnf += (f0[i] / sk[i]).powi(2);
        dny += (m[i] / sk[i]).powi(2);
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

#[cfg(test)]
mod tests {
    //! The stepper's behaviour, common to its methods: every case is a test for DOPRI5 and one
    //! for DOP853 (`<case>::dopri5`, `<case>::dop853`). The methods' own properties — tableaux,
    //! orders, dense outputs, work — are tested in their modules.
    use super::*;
    use crate::ode::dop853::Dp853;
    use crate::ode::dopri5::Dp54;
    use crate::ode::test_systems::{
        adaptive, assert_proportional, max_abs_diff, oscillator_exact, tolerance_errors, Decay, Oscillator,
    };
    use crate::ode::FnSystem;

    /// A method at the dimensions the cases use, and what its tolerance proportionality is held to.
    trait Method {
        type M0: RkScheme<0>;
        type M1: RkScheme<1>;
        type M2: RkScheme<2>;
        /// rtol = atol = 10^−k for these k …
        const KS: &'static [i32];
        /// … and the least fall of the error per two decades.
        const MIN_FALL: f64;
    }

    struct Dopri5Method;
    impl Method for Dopri5Method {
        type M0 = Dp54;
        type M1 = Dp54;
        type M2 = Dp54;
        const KS: &'static [i32] = &[4, 6, 8, 10];
        const MIN_FALL: f64 = 10.0;
    }

    /// An 8th-order method is far more accurate than asked at loose tolerances (1e-8 at 1e-4
    /// on the decay), so its error falls more slowly there.
    struct Dop853Method;
    impl Method for Dop853Method {
        type M0 = Dp853<0>;
        type M1 = Dp853<1>;
        type M2 = Dp853<2>;
        const KS: &'static [i32] = &[4, 6, 8, 10, 12];
        const MIN_FALL: f64 = 5.0;
    }

    /// `#[test] fn dopri5` and `#[test] fn dop853` in a module named after each case.
    macro_rules! for_both_methods {
        ($($case:ident),* $(,)?) => {$(
            mod $case {
                #[test]
                fn dopri5() {
                    super::$case::<super::Dopri5Method>();
                }
                #[test]
                fn dop853() {
                    super::$case::<super::Dop853Method>();
                }
            }
        )*};
    }

    for_both_methods!(
        global_error_proportional_to_tolerance,
        lands_exactly_on_t_limit,
        lands_on_a_thousand_time_events,
        reset_keeps_step_proposal,
        truncate_then_continue,
        max_steps_exceeded_is_reported,
        blow_up_stops_near_singularity,
        non_finite_rhs_or_state_is_an_error,
        invalid_configuration_is_refused,
        h_max_is_respected,
        magnitudes_set_what_rtol_is_relative_to,
    );

    /// Global error at t = 10 against the exact solution, rtol = atol = 10^−k: below 100·rtol
    /// (the solutions are O(1), so rtol is the error scale) and falling with the tolerance.
    fn global_error_proportional_to_tolerance<F: Method>() {
        let errors = tolerance_errors(
            |tol| adaptive::<1, F::M1>(tol, tol),
            |tol| adaptive::<2, F::M2>(tol, tol),
            F::KS,
        );
        assert_proportional(&errors, F::KS, F::MIN_FALL);
    }

    /// t_limit = π/3 is hit bit-exactly, even though π/3 is not a sum of proposed steps; a later
    /// call with t_limit ≤ t (or NaN) is refused, not a zero step.
    fn lands_exactly_on_t_limit<F: Method>() {
        let t_lim = std::f64::consts::PI / 3.0;
        let mut st = adaptive::<2, F::M2>(1e-8, 1e-8);
        st.reset(&Oscillator, 0.0, &[1.0, 0.0]);
        while st.t() < t_lim {
            st.step(&Oscillator, t_lim).unwrap();
            assert!(st.t() <= t_lim);
        }
        assert_eq!(st.t().to_bits(), t_lim.to_bits());
        assert!(max_abs_diff(st.y(), &oscillator_exact(t_lim)) < 1e-7);
        assert!(matches!(st.step(&Oscillator, t_lim), Err(Error::InvalidInput { .. })));
        assert!(matches!(st.step(&Oscillator, f64::NAN), Err(Error::InvalidInput { .. })));
    }

    /// 1000 time events t_k = k/100 on (0, 10]: each one is landed on exactly, the accuracy is
    /// that of an event-free run (≤ 100·rtol), and the clipped steps do not wreck the proposal
    /// (the run costs about one step per event interval, not many).
    fn lands_on_a_thousand_time_events<F: Method>() {
        let tol = 1e-8;
        let mut st = adaptive::<2, F::M2>(tol, tol);
        st.reset(&Oscillator, 0.0, &[1.0, 0.0]);
        for k in 1..=1000 {
            let tk = k as f64 / 100.0;
            while st.t() < tk {
                st.step(&Oscillator, tk).unwrap();
            }
            assert_eq!(st.t(), tk, "event {k}");
        }
        assert!(max_abs_diff(st.y(), &oscillator_exact(10.0)) <= 100.0 * tol);
        let s = st.stats();
        eprintln!("1000 time events: {s:?}");
        assert!(s.steps <= 1100, "{s:?}");
    }

    /// The proposal survives reset (no new initial step), and a restart costs one evaluation.
    fn reset_keeps_step_proposal<F: Method>() {
        let mut st = adaptive::<2, F::M2>(1e-8, 1e-8);
        assert_eq!(st.step_proposal(), None);
        st.reset(&Oscillator, 0.0, &[1.0, 0.0]);
        let h0 = st.step_proposal().unwrap();
        assert!(h0 > 0.0 && h0 < 1.0, "{h0}");
        for _ in 0..5 {
            st.step(&Oscillator, 10.0).unwrap();
        }
        let h = st.step_proposal().unwrap();
        let before = st.stats();
        let y = *st.y();
        st.reset(&Oscillator, st.t(), &y);
        assert_eq!(st.step_proposal(), Some(h));
        assert_eq!(st.stats().rhs_evals, before.rhs_evals + 1);
        assert_eq!(st.stats().initial_steps, 1);
        assert_eq!(st.t_prev(), st.t());
    }

    /// truncate: (t, y) become (t_cut, dense(t_cut)); continuing without reset stays on the
    /// exact solution (within the tolerance) and out-of-step cut times are refused.
    fn truncate_then_continue<F: Method>() {
        let mut st = adaptive::<2, F::M2>(1e-10, 1e-10);
        st.reset(&Oscillator, 0.0, &[1.0, 0.0]);
        st.step(&Oscillator, 10.0).unwrap();
        st.step(&Oscillator, 10.0).unwrap();
        st.densify(&Oscillator);
        let (t0, t1) = (st.t_prev(), st.t());
        assert!(matches!(st.truncate(t1 + 1e-9), Err(Error::InvalidInput { .. })));
        assert!(matches!(st.truncate(t0 - 1e-9), Err(Error::InvalidInput { .. })));
        assert!(matches!(st.truncate(f64::NAN), Err(Error::InvalidInput { .. })));
        assert_eq!(st.t(), t1);
        let tc = t0 + 0.3 * (t1 - t0);
        let mut yc = [0.0; 2];
        st.dense(tc, &mut yc);
        st.truncate(tc).unwrap();
        assert_eq!((st.t(), *st.y()), (tc, yc));
        st.dense(tc, &mut yc);
        assert_eq!(&yc, st.y());
        while st.t() < 3.0 {
            st.step(&Oscillator, 3.0).unwrap();
        }
        assert!(max_abs_diff(st.y(), &oscillator_exact(3.0)) < 1e-8);
    }

    /// max_steps exceeded: an Integration error saying so, at the current (t, y).
    fn max_steps_exceeded_is_reported<F: Method>() {
        let limits = Limits { max_steps: 10, ..Limits::default() };
        let mut st = EmbeddedRk::<2, F::M2>::new(Tolerances::new(1e-8, 1e-8).unwrap(), limits).unwrap();
        st.reset(&Oscillator, 0.0, &[1.0, 0.0]);
        let err = loop {
            if let Err(e) = st.step(&Oscillator, 100.0) {
                break e;
            }
        };
        match err {
            Error::Integration { message, time, state, .. } => {
                assert!(message.contains("maximum number of steps"), "{message}");
                assert_eq!(time, st.t());
                assert_eq!(state, st.y().to_vec());
                assert!(time > 0.0 && time < 100.0);
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(st.stats().steps + st.stats().rejected, 10);
    }

    /// y' = y², y(0) = 1 blows up at t = 1: the stepper must stop with an error close to t = 1
    /// (step size floor reached), after a bounded number of steps, not hang or return ∞.
    fn blow_up_stops_near_singularity<F: Method>() {
        let sys = FnSystem(|_t: f64, y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = y[0] * y[0]);
        let mut st = adaptive::<1, F::M1>(1e-8, 1e-8);
        st.reset(&sys, 0.0, &[1.0]);
        let err = loop {
            if let Err(e) = st.step(&sys, 2.0) {
                break e;
            }
        };
        eprintln!("{err}  ({:?})", st.stats());
        match err {
            Error::Integration { message, time, state, .. } => {
                assert!(message.contains("step size") || message.contains("non-finite"), "{message}");
                // The numerical blow-up time differs from 1 by the global error (~1e-9 here).
                assert!((time - 1.0).abs() < 1e-6, "stopped at {time}");
                assert!(state[0].is_finite() && state[0] > 1e6);
            }
            other => panic!("{other:?}"),
        }
        assert!(st.stats().steps < 10_000);
    }

    /// An RHS that returns NaN: at once (error names the non-finite derivative, at t0), from
    /// t > 0.5 on (trial steps into the NaN region are rejected and shrunk until the step floor;
    /// the error names the non-finite state, at the last good t < 0.5), and a NaN initial state.
    fn non_finite_rhs_or_state_is_an_error<F: Method>() {
        let nan = FnSystem(|_t: f64, _y: &[f64; 2], dy: &mut [f64; 2]| *dy = [f64::NAN, 0.0]);
        let mut st = adaptive::<2, F::M2>(1e-8, 1e-8);
        st.reset(&nan, 0.25, &[1.0, 2.0]);
        match st.step(&nan, 1.0) {
            Err(Error::Integration { message, time, state, .. }) => {
                assert!(message.contains("non-finite derivative"), "{message}");
                assert_eq!((time, state), (0.25, vec![1.0, 2.0]));
            }
            other => panic!("{other:?}"),
        }

        let late = FnSystem(|t: f64, y: &[f64; 1], dy: &mut [f64; 1]| {
            dy[0] = if t > 0.5 { f64::NAN } else { -y[0] }
        });
        let mut st = adaptive::<1, F::M1>(1e-8, 1e-8);
        st.reset(&late, 0.0, &[1.0]);
        let err = loop {
            if let Err(e) = st.step(&late, 1.0) {
                break e;
            }
            assert!(st.y()[0].is_finite());
        };
        match err {
            Error::Integration { message, time, state, .. } => {
                assert!(message.contains("non-finite state"), "{message}");
                assert!(time <= 0.5 && time > 0.5 - 1e-9, "{time}");
                assert!((state[0] - (-time).exp()).abs() < 1e-7);
            }
            other => panic!("{other:?}"),
        }

        let mut st = adaptive::<1, F::M1>(1e-8, 1e-8);
        st.reset(&Decay, 0.0, &[f64::NAN]);
        match st.step(&Decay, 1.0) {
            Err(Error::Integration { message, .. }) => assert!(message.contains("non-finite")),
            other => panic!("{other:?}"),
        }
        // Never reset: a usage error, not a panic.
        let mut st = adaptive::<1, F::M1>(1e-8, 1e-8);
        assert!(matches!(st.step(&Decay, 1.0), Err(Error::InvalidInput { .. })));
    }

    fn invalid_configuration_is_refused<F: Method>() {
        assert!(EmbeddedRk::<0, F::M0>::new(Tolerances::default(), Limits::default()).is_err());
        let bad_tol = Tolerances { rtol: 1.0, atol: 1e-9 };
        assert!(EmbeddedRk::<1, F::M1>::new(bad_tol, Limits::default()).is_err());
        let bad_lim = Limits { h_max: -1.0, ..Limits::default() };
        assert!(EmbeddedRk::<1, F::M1>::new(Tolerances::default(), bad_lim).is_err());
        let mut st = adaptive::<1, F::M1>(1e-8, 1e-8);
        assert!(st.set_step_proposal(0.0).is_err());
        assert!(st.set_step_proposal(f64::INFINITY).is_err());
        assert!(st.set_tolerances(bad_tol).is_err());
        assert_eq!(st.tolerances(), Tolerances::new(1e-8, 1e-8).unwrap());
    }

    /// h_max is respected by every step.
    fn h_max_is_respected<F: Method>() {
        let limits = Limits { h_max: 0.01, ..Limits::default() };
        let mut st = EmbeddedRk::<2, F::M2>::new(Tolerances::new(1e-4, 1e-4).unwrap(), limits).unwrap();
        st.reset(&Oscillator, 0.0, &[1.0, 0.0]);
        while st.t() < 1.0 {
            st.step(&Oscillator, 1.0).unwrap();
            assert!(st.last_step() <= 0.01 * LANDING_STRETCH);
        }
        assert!(st.stats().steps >= 100);
    }

    /// The decay x' = −x carried 1e6 off (y = x + 1e6): rtol of |y| allows an error 1e6 times
    /// larger than rtol of |x|, so the run takes a fraction of the steps and loses the accuracy;
    /// a system that says its size is |y − 1e6| (`magnitudes`) gets the plain decay's steps and
    /// accuracy (to the offset's round-off, 1e-10).
    fn magnitudes_set_what_rtol_is_relative_to<F: Method>() {
        const OFFSET: f64 = 1e6;
        struct Offset(bool);
        impl OdeSystem<1> for Offset {
            fn rhs(&self, _t: f64, y: &[f64; 1], dy: &mut [f64; 1]) {
                dy[0] = OFFSET - y[0];
            }
            fn magnitudes(&self, y: &[f64; 1]) -> [f64; 1] {
                [if self.0 { y[0] - OFFSET } else { y[0] }.abs()]
            }
        }
        let tol = 1e-8;
        let mut plain = adaptive::<1, F::M1>(tol, tol);
        plain.reset(&Decay, 0.0, &[1.0]);
        while plain.t() < 10.0 {
            plain.step(&Decay, 10.0).unwrap();
        }
        let plain_steps = plain.stats().steps;
        for own in [false, true] {
            let sys = Offset(own);
            let mut st = adaptive::<1, F::M1>(tol, tol);
            st.reset(&sys, 0.0, &[1.0 + OFFSET]);
            while st.t() < 10.0 {
                st.step(&sys, 10.0).unwrap();
            }
            let err = (st.y()[0] - OFFSET - (-10f64).exp()).abs();
            let steps = st.stats().steps;
            eprintln!("own magnitudes {own}: {steps} steps (plain {plain_steps}), error {err:e}");
            if own {
                assert!(steps.abs_diff(plain_steps) <= 1, "{steps} vs {plain_steps}");
                assert!(err < 100.0 * tol, "{err:e}");
            } else {
                assert!(steps < plain_steps / 2 && err > 100.0 * tol, "{steps} steps, error {err:e}");
            }
        }
    }

    /// The controller's constants in log₂ form are the documented safety factor and 1e-4 floor.
    #[test]
    fn controller_constants() {
        assert!((LG_SAFE - SAFE.log2()).abs() < 1e-15);
        assert!((LG_FACOLD_MIN - 1e-4f64.log2()).abs() < 1e-14);
    }
}
