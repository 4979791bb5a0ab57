//! One-step ODE integrators for piecewise-smooth systems, driven step by step by the caller.
//!
//! # Why a stepper
//! The gear model changes its right-hand side when teeth lose or regain contact (state events)
//! and at the mesh-stiffness breakpoints (time events). Integrating across such a switch with an
//! adaptive method ruins both accuracy and efficiency, so the model owns the loop:
//!
//! 1. [`Stepper::step`] takes one accepted step, never past a `t_limit` (the next time event)
//!    and landing on it bit-exactly;
//! 2. the model checks its event functions on the step's dense output
//!    ([`Stepper::dense_dot`], [`events::first_crossing`]);
//! 3. at an event it cuts the step ([`Stepper::truncate`]), switches mode and calls
//!    [`Stepper::reset`], which forgets the FSAL stage but keeps the step-size proposal, so a
//!    restart costs one RHS evaluation, not a new initial-step search.
//!
//! # One stepper, two methods
//! DOPRI5 and DOP853 are one stepper, [`EmbeddedRk`], with two [`RkScheme`]s (as scipy's
//! `integrate/_ivp` separates its `RungeKutta` solver from a method's tableau): the stepper
//! carries the state, the step-size proposal and its controller, the accept/reject
//! bookkeeping, landing, restarts and failures; a scheme supplies the stages of an attempt, its
//! error norm and its dense output. RK4 shares with them where a stepper stands between steps
//! (`Position`: t, y, the cached f, the last step's interpolant, the counters).
//!
//! # Why const generics
//! The dimension `N` is a const generic and all states are `[f64; N]`: `step` never allocates,
//! the stage loops are fully unrolled for small `N` (6 for the gear-bearing model), and the whole
//! step is monomorphised and inlined around the model's RHS. The steppers are meant to be
//! called tens of millions of times per run.
//!
//! # Errors
//! Failures are `Error::Integration` with the time and state at which the stepper stopped (the
//! last good state): step budget exhausted, step size below the minimum (blow-up, stiffness, an
//! unhandled discontinuity) or a non-finite state/derivative. A step never hangs and never
//! returns a NaN silently. Bad arguments are `Error::InvalidInput`.
//!
//! # Example: a state event (x = 0) on the oscillator x'' = −x
//! ```
//! use geardyn_core::ode::{events, Dopri5, FnSystem, Limits, Stepper, Tolerances};
//!
//! let sys = FnSystem(|_t: f64, y: &[f64; 2], dy: &mut [f64; 2]| {
//!     dy[0] = y[1];
//!     dy[1] = -y[0];
//! });
//! let mut st = Dopri5::<2>::new(Tolerances::new(1e-10, 1e-12)?, Limits::default())?;
//! st.reset(&sys, 0.0, &[1.0, 0.0]);
//! let mut inside_positive = true; // x > 0 at the start
//! let mut events_found = Vec::new();
//! while st.t() < 10.0 {
//!     st.step(&sys, 10.0)?;
//!     if let Some(tc) = events::linear_crossing(&st, &[1.0, 0.0], 0.0, inside_positive, 4) {
//!         st.truncate(tc)?; // the state is now the dense output at tc
//!         events_found.push(tc);
//!         inside_positive = !inside_positive; // "switch mode"
//!         let y = *st.y();
//!         st.reset(&sys, tc, &y);
//!     }
//! }
//! assert_eq!(events_found.len(), 3); // π/2, 3π/2, 5π/2
//! assert!((events_found[0] - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
//! # Ok::<(), geardyn_core::Error>(())
//! ```

#![allow(clippy::needless_range_loop)] // fixed-size arrays, several operands per index

/// The `Stepper` methods that only read a stepper's state, for steppers that stand at a
/// [`Position`] in their field `pos`.
macro_rules! stepper_accessors {
    () => {
        #[inline]
        fn t(&self) -> f64 {
            self.pos.t
        }

        #[inline]
        fn y(&self) -> &[f64; N] {
            &self.pos.y
        }

        #[inline]
        fn t_prev(&self) -> f64 {
            self.pos.seg.t0()
        }

        #[inline]
        fn segment(&self) -> &DenseSegment<N> {
            &self.pos.seg
        }

        #[inline]
        fn stats(&self) -> Stats {
            self.pos.stats
        }

        fn reset_stats(&mut self) {
            self.pos.stats = Stats::default();
        }
    };
}

pub mod adaptive;
pub mod dense;
pub mod dop853;
pub mod dopri5;
pub mod events;
mod fastmath;
pub mod rk4;
pub mod scan;

pub use adaptive::{EmbeddedRk, RkScheme};
pub use dense::DenseSegment;
pub use dop853::Dop853;
pub use dopri5::Dopri5;
pub use events::{brent_root, first_crossing, first_crossing_from, linear_crossing, time_tol};
pub use rk4::Rk4;

use crate::error::{Error, Failure, Result};

/// A first-order system dy/dt = f(t, y) of fixed dimension N.
///
/// The caller switches modes (contact states) by mutating the system between steps; after a
/// switch it must call [`Stepper::reset`], because the stepper caches f at the current point.
/// The RHS must be a pure function of (t, y) within a mode.
pub trait OdeSystem<const N: usize> {
    /// Right-hand side dy/dt = f(t, y) in the system's current mode.
    fn rhs(&self, t: f64, y: &[f64; N], dy: &mut [f64; N]);

    /// The size of each component that its relative tolerance is relative to: the error
    /// control accepts an error in yᵢ of about atol + rtol·magnitudesᵢ(y). Default |yᵢ|. A
    /// system with components whose absolute size nothing depends on — coordinates that drift
    /// together while only their differences act (the 4dof form's rigid-body rotation) — gives
    /// the size of what does act instead, so that a drift does not loosen its accuracy.
    #[inline(always)]
    fn magnitudes(&self, y: &[f64; N]) -> [f64; N] {
        y.map(f64::abs)
    }
}

/// Adapter: any `Fn(t, &y, &mut dy)` closure is a system (tests, small examples).
#[derive(Clone, Copy, Debug)]
pub struct FnSystem<F>(pub F);

impl<const N: usize, F: Fn(f64, &[f64; N], &mut [f64; N])> OdeSystem<N> for FnSystem<F> {
    #[inline]
    fn rhs(&self, t: f64, y: &[f64; N], dy: &mut [f64; N]) {
        (self.0)(t, y, dy)
    }
}

impl<const N: usize, T: OdeSystem<N> + ?Sized> OdeSystem<N> for &T {
    #[inline]
    fn rhs(&self, t: f64, y: &[f64; N], dy: &mut [f64; N]) {
        (**self).rhs(t, y, dy)
    }

    #[inline(always)]
    fn magnitudes(&self, y: &[f64; N]) -> [f64; N] {
        (**self).magnitudes(y)
    }
}

/// Error tolerances of the adaptive method: component i is accepted when its local error
/// estimate is below `atol + rtol·max(m_i(y_old), m_i(y_new))` in the method's norm, m the
/// system's [`magnitudes`](OdeSystem::magnitudes) (|y_i| unless it says otherwise).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance, in [1e-14, 1e-1] (below 1e-14 round-off dominates the error estimate).
    pub rtol: f64,
    /// Absolute tolerance, finite and > 0 (the scale below which a component counts as ~0).
    pub atol: f64,
}

impl Tolerances {
    /// Validated tolerances.
    pub fn new(rtol: f64, atol: f64) -> Result<Self> {
        let t = Self { rtol, atol };
        t.validate()?;
        Ok(t)
    }

    /// Check the ranges documented on the fields.
    pub fn validate(&self) -> Result<()> {
        if !(self.rtol.is_finite() && (1e-14..=1e-1).contains(&self.rtol)) {
            return Err(Error::invalid(
                "rtol",
                format!("must be finite and in [1e-14, 1e-1], got {}", self.rtol),
            ));
        }
        if !(self.atol.is_finite() && self.atol > 0.0) {
            return Err(Error::invalid("atol", format!("must be finite and > 0, got {}", self.atol)));
        }
        Ok(())
    }
}

impl Tolerances {
    /// rtol = 1e-8, atol = 1e-10: tight enough for bifurcation diagrams of O(1)
    /// (nondimensional) states, where trajectories are followed over many periods.
    pub const DEFAULT: Tolerances = Tolerances { rtol: 1e-8, atol: 1e-10 };
}

impl Default for Tolerances {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Safeguards of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Budget of step attempts (accepted + rejected) since construction or
    /// [`Stepper::reset_stats`]; exceeding it is an error (e.g. chattering between modes).
    pub max_steps: u64,
    /// Smallest step the controller may propose (≥ 0). Independently of it, a step that cannot
    /// change t in floating point (h ≤ 10·ε·|t|) is always an error. Steps shortened to land on
    /// `t_limit` are exempt: their length is dictated by the caller.
    pub h_min: f64,
    /// Largest step (> 0, may be +∞), e.g. a fraction of the mesh period so that no event
    /// function can go in and out of its region unseen.
    pub h_max: f64,
}

impl Default for Limits {
    /// 10⁸ attempts (tens of seconds of work with a cheap RHS, well above the few million
    /// steps of a long run), no minimum beyond round-off, no maximum.
    fn default() -> Self {
        Self { max_steps: 100_000_000, h_min: 0.0, h_max: f64::INFINITY }
    }
}

impl Limits {
    /// Check: max_steps ≥ 1, 0 ≤ h_min finite, h_max > 0 (may be +∞), h_min ≤ h_max.
    pub fn validate(&self) -> Result<()> {
        if self.max_steps == 0 {
            return Err(Error::invalid("max_steps", "must be ≥ 1"));
        }
        if !(self.h_min.is_finite() && self.h_min >= 0.0) {
            return Err(Error::invalid("h_min", format!("must be finite and ≥ 0, got {}", self.h_min)));
        }
        if self.h_max.is_nan() || self.h_max <= 0.0 || self.h_max < self.h_min {
            return Err(Error::invalid(
                "h_max",
                format!("must be > 0 and ≥ h_min = {}, got {}", self.h_min, self.h_max),
            ));
        }
        Ok(())
    }
}

/// Work counters. Identities (checked in the tests):
/// * DOP853: `rhs_evals = 11·(steps + rejected) + steps + restarts + initial_steps +
///   3·dense_extensions` (f at the new point is evaluated only for an accepted step);
/// * DOPRI5 (FSAL): `rhs_evals = 6·(steps + rejected) + restarts + initial_steps`;
/// * RK4: `rhs_evals = 4·(steps + rejected) + restarts` (an RK4 attempt is rejected only when
///   its result is not finite, which is also an error).
#[derive(Default, Clone, Copy, Debug, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected attempts (error estimate too large, or a non-finite trial state).
    pub rejected: u64,
    /// Evaluations of the right-hand side.
    pub rhs_evals: u64,
    /// Evaluations of f at a step start that FSAL could not supply: every `reset`, and the
    /// first step after a `truncate` that was not followed by a `reset`.
    pub restarts: u64,
    /// Automatic initial step-size selections (DOP853, DOPRI5; one extra RHS evaluation each). Happens
    /// only when no step-size proposal exists, i.e. normally once per stepper.
    pub initial_steps: u64,
    /// Steps whose dense output needed extra stages (DOP853's `densify`: 3 evaluations each).
    pub dense_extensions: u64,
}

/// A one-step integrator driven by the caller (see the module docs).
///
/// Time runs forward only. The dense output of the last accepted step is valid on
/// [`t_prev`](Self::t_prev), [`t`](Self::t)] and stays valid after a `truncate` on the
/// shortened interval.
pub trait Stepper<const N: usize> {
    /// (Re)start at (t, y): evaluate f(t, y), forget the FSAL stage and the error history; keep
    /// the step-size proposal if there is one, otherwise choose an initial step. Non-finite t, y
    /// or f(t, y) are reported by the next `step`.
    fn reset<S: OdeSystem<N> + ?Sized>(&mut self, sys: &S, t: f64, y: &[f64; N]);

    /// Take ONE accepted step, never past `t_limit` (> t; may be +∞). If the proposed step
    /// would reach or pass `t_limit`, or stop just short of it, the step is exactly
    /// `t_limit − t` and afterwards `t() == t_limit` bit-exactly. Rejected attempts are retried
    /// internally. On error the stepper stays at its last good (t, y).
    fn step<S: OdeSystem<N> + ?Sized>(&mut self, sys: &S, t_limit: f64) -> Result<()>;

    /// Current time: end of the last accepted step (or the cut time after `truncate`).
    fn t(&self) -> f64;

    /// Current state.
    fn y(&self) -> &[f64; N];

    /// Start of the last accepted step (equals `t()` right after `reset`).
    fn t_prev(&self) -> f64;

    /// The last step's interpolant (copyable, e.g. to keep it for later sampling). Its end
    /// points are exact; its interior is of the method's order only after [`densify`](Self::densify).
    fn segment(&self) -> &DenseSegment<N>;

    /// The tolerances of the error control (None for a fixed-step method): an accepted step's
    /// error, and its dense output's, are of the order of atol + rtol·|y| or below.
    #[inline]
    fn tolerances(&self) -> Option<Tolerances> {
        None
    }

    /// The order of the dense output (7 for DOP853, 4 for DOPRI5, 3 for RK4's Hermite): its error
    /// over a step of length h is O(h^(order+1)), so steps k times shorter interpolate about
    /// k^(order+1) times more accurately.
    const DENSE_ORDER: u32;

    /// Complete the last step's dense output to the method's order, before any use of its
    /// interior (`dense`, `dense_dot`, `truncate` inside the step). A no-op for methods whose
    /// interpolant comes with the step (DOPRI5, RK4); DOP853 evaluates its three extra stages
    /// here, once per step, so steps whose interior nobody looks at do not pay for them. `sys`
    /// must be in the mode the step was taken in.
    #[inline]
    fn densify<S: OdeSystem<N> + ?Sized>(&mut self, _sys: &S) {}

    /// Dense output of all components at t in [t_prev, t]. `dense(t_prev)` is the state at the
    /// start of the step and `dense(t())` is `y()`, both bit-exactly.
    #[inline]
    fn dense(&self, t: f64, out: &mut [f64; N]) {
        self.segment().eval(t, out)
    }

    /// Dense output of Σᵢ wᵢ·yᵢ at t, without allocation (event functions that are linear in a
    /// few components, e.g. a relative displacement minus the backlash).
    #[inline]
    fn dense_dot(&self, t: f64, w: &[f64; N]) -> f64 {
        self.segment().eval_dot(t, w)
    }

    /// Cut the last accepted step at `t_cut` in [t_prev, t]: (t, y) become
    /// (t_cut, dense(t_cut)). The caller normally switches mode and calls `reset` next; if it
    /// continues without `reset`, the next step re-evaluates f at the cut point (a restart).
    /// Errors if `t_cut` is outside [t_prev, t] or NaN (nothing is changed then).
    fn truncate(&mut self, t_cut: f64) -> Result<()>;

    /// Work counters since construction or `reset_stats`.
    fn stats(&self) -> Stats;

    /// Zero the counters; this also renews the `Limits::max_steps` budget.
    fn reset_stats(&mut self);
}

/// Where a stepper stands before its next step. Anything but `Ready` is handled off the hot path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Status {
    /// f(t, y) is cached and finite.
    Ready,
    /// Never reset.
    Uninit,
    /// After a `truncate` without `reset`: f(t, y) must be evaluated first.
    NeedRhs,
    /// The last `reset` got a non-finite t or y.
    BadState,
    /// f(t, y) at the last restart was not finite.
    BadRhs,
}

/// `Error::Integration` of kind `kind` at (t, y).
#[cold]
pub(crate) fn integration_error<const N: usize>(
    kind: Failure,
    message: String,
    t: f64,
    y: &[f64; N],
) -> Error {
    Error::integration(kind, message, t, y)
}

/// True if every component is finite (branch-free: x·0 is NaN exactly for non-finite x).
#[inline]
pub(crate) fn all_finite<const N: usize>(y: &[f64; N]) -> bool {
    let mut probe = 0.0;
    for v in y {
        probe += v * 0.0;
    }
    probe == 0.0
}

/// Σ xᵢ as a balanced tree of additions: ⌈log₂ N⌉ dependent additions instead of N − 1 (the
/// error norm sits on the integrator's serial dependency chain).
#[inline]
pub(crate) fn pairwise_sum<const N: usize>(x: &[f64; N]) -> f64 {
    let mut v = *x;
    let mut width = 1;
    while width < N {
        let mut i = 0;
        while i + width < N {
            v[i] += v[i + width];
            i += 2 * width;
        }
        width *= 2;
    }
    if N == 0 {
        0.0
    } else {
        v[0]
    }
}

/// Where a stepper stands between steps: (t, y), f(t, y) (valid when `status` is `Ready`), the
/// last step's interpolant and the work counters. The steppers differ only in how they get
/// from one position to the next.
#[derive(Clone, Debug)]
pub(crate) struct Position<const N: usize> {
    pub t: f64,
    pub y: [f64; N],
    pub f: [f64; N],
    pub status: Status,
    pub seg: DenseSegment<N>,
    pub stats: Stats,
}

impl<const N: usize> Position<N> {
    /// A stepper never reset.
    pub fn new() -> Self {
        Self {
            t: 0.0,
            y: [0.0; N],
            f: [0.0; N],
            status: Status::Uninit,
            seg: DenseSegment::point(0.0, &[0.0; N]),
            stats: Stats::default(),
        }
    }

    /// A restart at (t, y): f(t, y) evaluated, and the status it leaves (`Ready`, or why the
    /// next step must fail).
    pub fn restart<S: OdeSystem<N> + ?Sized>(&mut self, sys: &S, t: f64, y: &[f64; N]) {
        self.t = t;
        self.y = *y;
        self.seg = DenseSegment::point(t, y);
        if !(t.is_finite() && all_finite(y)) {
            self.status = Status::BadState;
            return;
        }
        sys.rhs(t, y, &mut self.f);
        self.stats.rhs_evals += 1;
        self.stats.restarts += 1;
        self.status = if all_finite(&self.f) { Status::Ready } else { Status::BadRhs };
    }

    /// Make the cached f(t, y) usable before a step, or say why it cannot be (off the hot path).
    #[cold]
    #[inline(never)]
    pub fn refresh<S: OdeSystem<N> + ?Sized>(&mut self, sys: &S) -> Result<()> {
        match self.status {
            Status::Ready => Ok(()),
            Status::Uninit => Err(Error::invalid("stepper", "reset(t, y) must be called before step")),
            Status::BadState => Err(integration_error(
                Failure::NonFinite,
                "non-finite initial time or state given to reset".into(),
                self.t,
                &self.y,
            )),
            Status::BadRhs => Err(self.bad_rhs()),
            Status::NeedRhs => {
                sys.rhs(self.t, &self.y, &mut self.f);
                self.stats.rhs_evals += 1;
                self.stats.restarts += 1;
                if all_finite(&self.f) {
                    self.status = Status::Ready;
                    Ok(())
                } else {
                    self.status = Status::BadRhs;
                    Err(self.bad_rhs())
                }
            }
        }
    }

    #[cold]
    fn bad_rhs(&self) -> Error {
        integration_error(
            Failure::NonFinite,
            format!("non-finite derivative f(t, y) at the step start: {:?}", self.f),
            self.t,
            &self.y,
        )
    }

    /// An accepted step to (`seg.t1()`, `y`) with f there: the next step needs that f finite.
    #[inline]
    pub fn advance(&mut self, y: [f64; N], f: [f64; N], seg: DenseSegment<N>) {
        self.t = seg.t1();
        self.y = y;
        self.f = f;
        self.seg = seg;
        self.stats.steps += 1;
        if !all_finite(&self.f) {
            self.status = Status::BadRhs;
        }
    }

    /// The steppers' `truncate`: (t, y) move to the dense output at `t_cut`; the cached f is
    /// then stale, so a `Ready` stepper must re-evaluate it before its next step.
    pub fn cut(&mut self, t_cut: f64) -> Result<()> {
        check_cut(t_cut, self.seg.t0(), self.t)?;
        if t_cut != self.t {
            self.seg.eval(t_cut, &mut self.y);
            self.t = t_cut;
            if self.status == Status::Ready {
                self.status = Status::NeedRhs;
            }
        }
        Ok(())
    }
}

/// Validation shared by the steppers' `truncate`.
pub(crate) fn check_cut(t_cut: f64, t_prev: f64, t: f64) -> Result<()> {
    if t_cut >= t_prev && t_cut <= t {
        Ok(())
    } else {
        Err(Error::invalid("t_cut", format!("must lie in the last step [{t_prev:e}, {t:e}], got {t_cut:e}")))
    }
}

/// Validation shared by the steppers' `step`.
#[cold]
pub(crate) fn bad_limit(t_limit: f64, t: f64) -> Error {
    Error::invalid("t_limit", format!("must be > t = {t:e} (time runs forward), got {t_limit:e}"))
}

/// Refuse N = 0 (norms divide by N).
pub(crate) fn check_dim<const N: usize>() -> Result<()> {
    if N == 0 {
        Err(Error::invalid("N", "the system dimension must be ≥ 1"))
    } else {
        Ok(())
    }
}

#[cfg(test)]
pub(crate) mod test_systems {
    //! Reference problems with exact solutions, and the runs the methods' tests share.
    use super::{EmbeddedRk, FnSystem, Limits, OdeSystem, RkScheme, Stats, Stepper, Tolerances};
    use std::cell::Cell;

    /// y' = −y, y(t) = y0·e^(−t).
    pub struct Decay;
    impl OdeSystem<1> for Decay {
        fn rhs(&self, _t: f64, y: &[f64; 1], dy: &mut [f64; 1]) {
            dy[0] = -y[0];
        }
    }

    /// x'' = −x as (x, v): from (1, 0), x = cos t, v = −sin t.
    pub struct Oscillator;
    impl OdeSystem<2> for Oscillator {
        fn rhs(&self, _t: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
            dy[0] = y[1];
            dy[1] = -y[0];
        }
    }
    pub fn oscillator_exact(t: f64) -> [f64; 2] {
        [t.cos(), -t.sin()]
    }

    /// Largest componentwise difference.
    pub fn max_abs_diff<const N: usize>(a: &[f64; N], b: &[f64; N]) -> f64 {
        a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
    }

    /// Integrate from (0, y0) to t_end with t_limit = t_end, landing on it.
    pub fn run_to<const N: usize, S: OdeSystem<N>, St: Stepper<N>>(
        st: &mut St,
        sys: &S,
        y0: [f64; N],
        t_end: f64,
    ) {
        st.reset(sys, 0.0, &y0);
        while st.t() < t_end {
            st.step(sys, t_end).unwrap();
        }
        assert_eq!(st.t(), t_end);
    }

    /// Global errors at t = 10 of an adaptive method at rtol = atol = 10^−k for each k, on the
    /// decay (first) and on the oscillator (second), against their exact solutions.
    pub fn tolerance_errors<S1: Stepper<1>, S2: Stepper<2>>(
        decay: impl Fn(f64) -> S1,
        oscillator: impl Fn(f64) -> S2,
        ks: &[i32],
    ) -> [Vec<f64>; 2] {
        let tols = ks.iter().map(|&k| 10f64.powi(-k));
        let on_decay = tols.clone().map(|tol| {
            let mut st = decay(tol);
            run_to(&mut st, &Decay, [1.0], 10.0);
            (st.y()[0] - (-10f64).exp()).abs()
        });
        let on_oscillator = tols.map(|tol| {
            let mut st = oscillator(tol);
            run_to(&mut st, &Oscillator, [1.0, 0.0], 10.0);
            max_abs_diff(st.y(), &oscillator_exact(10.0))
        });
        [on_decay.collect(), on_oscillator.collect()]
    }

    /// Tolerance proportionality of `tolerance_errors(.., ks)`: every error below 100·tol (the
    /// solutions are O(1), so tol is the error scale) and falling by ≥ `min_fall` from one k to
    /// the next.
    pub fn assert_proportional(errors: &[Vec<f64>; 2], ks: &[i32], min_fall: f64) {
        for (which, errs) in errors.iter().enumerate() {
            for (i, (&k, &err)) in ks.iter().zip(errs).enumerate() {
                let tol = 10f64.powi(-k);
                eprintln!("problem {which} tol {tol:e}: err {err:e}");
                assert!(err <= 100.0 * tol, "problem {which}, tol {tol:e}: error {err:e}");
                if i > 0 {
                    assert!(err < errs[i - 1] / min_fall, "problem {which}, tol {tol:e}: {errs:?}");
                }
            }
        }
    }

    /// Wraps a system and counts its RHS calls (to check `Stats::rhs_evals` against reality).
    pub struct Counting<S>(pub S, pub Cell<u64>);
    impl<const N: usize, S: OdeSystem<N>> OdeSystem<N> for Counting<S> {
        fn rhs(&self, t: f64, y: &[f64; N], dy: &mut [f64; N]) {
            self.1.set(self.1.get() + 1);
            self.0.rhs(t, y, dy)
        }
        fn magnitudes(&self, y: &[f64; N]) -> [f64; N] {
            self.0.magnitudes(y)
        }
    }

    /// An adaptive stepper of method M at (rtol, atol) with the default limits.
    pub fn adaptive<const N: usize, M: RkScheme<N>>(rtol: f64, atol: f64) -> EmbeddedRk<N, M> {
        EmbeddedRk::new(Tolerances::new(rtol, atol).unwrap(), Limits::default()).unwrap()
    }

    /// The observed orders of the solution and of the (densified) dense output at mid-step,
    /// between consecutive fixed steps h = 2^−k, k in `ks`, on the oscillator to `t_end`: the
    /// error control off (atol huge, h_max = h), so every step is h and none is rejected.
    pub fn fixed_step_orders<M: RkScheme<2>>(ks: std::ops::Range<i32>, t_end: f64) -> Vec<(f64, f64)> {
        let mut errs = Vec::new();
        for k in ks {
            let h = 0.5f64.powi(k);
            let limits = Limits { h_max: h, ..Limits::default() };
            let st = EmbeddedRk::<2, M>::new(Tolerances::new(1e-1, 1e6).unwrap(), limits).unwrap();
            let mut st = st.with_initial_step(h).unwrap();
            st.reset(&Oscillator, 0.0, &[1.0, 0.0]);
            let mut dense_err: f64 = 0.0;
            let mut ym = [0.0; 2];
            while st.t() < t_end {
                st.step(&Oscillator, t_end).unwrap();
                assert_eq!(st.last_step(), h);
                st.densify(&Oscillator);
                let tm = 0.5 * (st.t_prev() + st.t());
                st.dense(tm, &mut ym);
                dense_err = dense_err.max(max_abs_diff(&ym, &oscillator_exact(tm)));
            }
            assert_eq!((st.stats().steps, st.stats().rejected), ((t_end / h) as u64, 0));
            errs.push((max_abs_diff(st.y(), &oscillator_exact(t_end)), dense_err));
        }
        let orders = errs.windows(2).map(|w| ((w[0].0 / w[1].0).log2(), (w[0].1 / w[1].1).log2()));
        errs[1..]
            .iter()
            .zip(orders)
            .map(|(e, (p, pd))| {
                eprintln!("errors {:e} {:e}: order {p:.3}, dense order {pd:.3}", e.0, e.1);
                (p, pd)
            })
            .collect()
    }

    /// Errors of an adaptive run on the oscillator to t = 10 at rtol = atol = `tol`: at the step
    /// ends, at mid-step before `densify` and at nine points of every step after it. Checks on
    /// the way that both ends of every step are reproduced bit for bit, before and after
    /// `densify`, that `dense_dot` is the dot product of `dense`, and that the interpolant's
    /// derivative at the end is f there (the Hermite condition).
    pub fn dense_errors<M: RkScheme<2>>(tol: f64) -> (f64, f64, f64) {
        let mut st = adaptive::<2, M>(tol, tol);
        st.reset(&Oscillator, 0.0, &[1.0, 0.0]);
        let (mut node_err, mut before_err, mut dense_err): (f64, f64, f64) = (0.0, 0.0, 0.0);
        let mut out = [0.0; 2];
        let ends_exact = |st: &EmbeddedRk<2, M>, y_prev: &[f64; 2]| {
            let mut out = [0.0; 2];
            st.dense(st.t_prev(), &mut out);
            assert_eq!(&out, y_prev);
            st.dense(st.t(), &mut out);
            assert_eq!(&out, st.y());
            assert_eq!(st.dense_dot(st.t(), &[2.0, -3.0]), 2.0 * st.y()[0] - 3.0 * st.y()[1]);
        };
        while st.t() < 10.0 {
            let y_prev = *st.y();
            st.step(&Oscillator, 10.0).unwrap();
            ends_exact(&st, &y_prev);
            let tm = 0.5 * (st.t_prev() + st.t());
            st.dense(tm, &mut out);
            before_err = before_err.max(max_abs_diff(&out, &oscillator_exact(tm)));
            st.densify(&Oscillator);
            ends_exact(&st, &y_prev);
            node_err = node_err.max(max_abs_diff(st.y(), &oscillator_exact(st.t())));
            for j in 1..10 {
                let tj = st.t_prev() + (st.t() - st.t_prev()) * j as f64 / 10.0;
                st.dense(tj, &mut out);
                dense_err = dense_err.max(max_abs_diff(&out, &oscillator_exact(tj)));
                assert!((st.dense_dot(tj, &[1.0, 1.0]) - (out[0] + out[1])).abs() <= 1e-15);
            }
        }
        let mut d = [0.0; 2];
        st.segment().eval_derivative(st.segment().t1(), &mut d);
        let y = st.segment().y1();
        assert!((d[0] - y[1]).abs() < 1e-12 && (d[1] + y[0]).abs() < 1e-12);
        eprintln!(
            "node error {node_err:e}, mid-step before densify {before_err:e}, dense error {dense_err:e}"
        );
        (node_err, before_err, dense_err)
    }

    /// The counters of a nonlinear run with time events every 0.5 to t = 10, a reset after every
    /// third, a cut inside a (densified) step continued without reset after every seventh, then
    /// one step from the imposed proposal `h_big`, which forces rejections; with the number of RHS
    /// calls actually made.
    pub fn exercise<M: RkScheme<2>>(h_big: f64) -> (Stats, u64) {
        let sys = Counting(
            FnSystem(|_t: f64, y: &[f64; 2], dy: &mut [f64; 2]| {
                dy[0] = y[1];
                dy[1] = -y[0] - 0.1 * y[1] + (3.0 * y[0]).sin();
            }),
            Cell::new(0),
        );
        let mut st = adaptive::<2, M>(1e-6, 1e-9);
        st.reset(&sys, 0.0, &[1.0, 0.0]);
        for k in 1..=20 {
            let tk = k as f64 * 0.5;
            while st.t() < tk {
                st.step(&sys, tk).unwrap();
            }
            if k % 3 == 0 {
                let y = *st.y();
                st.reset(&sys, st.t(), &y);
            }
            if k % 7 == 0 {
                st.step(&sys, f64::INFINITY).unwrap();
                st.densify(&sys);
                st.truncate(0.5 * (st.t_prev() + st.t())).unwrap();
            }
        }
        st.set_step_proposal(h_big).unwrap();
        st.step(&sys, 100.0).unwrap();
        let s = st.stats();
        eprintln!("{s:?}");
        assert!(s.rejected > 0, "{s:?}");
        (s, sys.1.get())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairwise_sum_adds_every_term() {
        assert_eq!(pairwise_sum(&[1.0, 2.0, 4.0, 8.0, 16.0, 32.0]), 63.0);
        assert_eq!(pairwise_sum(&[1.0, 2.0, 4.0]), 7.0);
        assert_eq!(pairwise_sum(&[5.0]), 5.0);
        assert_eq!(pairwise_sum::<0>(&[]), 0.0);
        let x: [f64; 42] = std::array::from_fn(|i| (i * i) as f64);
        assert_eq!(pairwise_sum(&x), x.iter().sum::<f64>());
    }

    #[test]
    fn tolerances_are_validated() {
        assert!(Tolerances::new(1e-8, 1e-10).is_ok());
        assert!(Tolerances::new(1e-14, 1e-300).is_ok());
        assert!(Tolerances::new(1e-1, 1e3).is_ok());
        for (r, a) in [(1e-15, 1e-10), (0.2, 1e-10), (f64::NAN, 1.0), (1e-6, 0.0), (1e-6, -1.0)] {
            match Tolerances::new(r, a) {
                Err(Error::InvalidInput { .. }) => {}
                other => panic!("({r}, {a}) accepted: {other:?}"),
            }
        }
        match Tolerances::new(1e-6, f64::INFINITY) {
            Err(Error::InvalidInput { field, .. }) => assert_eq!(field, "atol"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn limits_are_validated() {
        assert!(Limits::default().validate().is_ok());
        let bad = [
            Limits { max_steps: 0, ..Limits::default() },
            Limits { h_min: -1.0, ..Limits::default() },
            Limits { h_min: f64::NAN, ..Limits::default() },
            Limits { h_max: 0.0, ..Limits::default() },
            Limits { h_max: f64::NAN, ..Limits::default() },
            Limits { h_min: 1.0, h_max: 0.5, ..Limits::default() },
        ];
        for l in bad {
            assert!(matches!(l.validate(), Err(Error::InvalidInput { .. })), "{l:?} accepted");
        }
    }

    #[test]
    fn finiteness_probe() {
        assert!(all_finite(&[1.0, -1e308, 0.0]));
        assert!(!all_finite(&[1.0, f64::NAN]));
        assert!(!all_finite(&[f64::INFINITY, 1.0]));
        assert!(!all_finite(&[f64::NEG_INFINITY]));
    }
}
