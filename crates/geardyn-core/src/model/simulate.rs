//! The event-driven driver: integrates the model through its time and state events.
//!
//! Per mesh period the time events are the stiffness/friction breakpoints (those of its mesh
//! period of the revolution, when the teeth differ) and the stroboscopic phase; the stepper lands
//! on each exactly, switches the smooth branch and restarts. Within a smooth interval, after
//! every accepted step the contact-mode event functions (δ ∓ b) are scanned on the dense output;
//! the first crossing is located to ~1e-12 in time, the step is cut there, the mode switched
//! and the method restarted.
//! With `Method::Rk4Blind` none of this happens: fixed steps, mode and branch taken from the
//! state inside the RHS (the paper's Runge–Kutta), crossings only interpolated for statistics.

use super::contact_scan::{self, Jet, StepScan, Surface, Tolerance};
use super::{Contact, Form, GearModel, Mode, Power};
use crate::control::{push_row, reserve_rows, CancelToken, POLL_STEPS};
use crate::error::{Error, Failure, Result};
use crate::ode::{brent_root, time_tol, Dop853, Dopri5, Limits, OdeSystem, Rk4, Stats, Stepper, Tolerances};

/// Contact events, as logged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum EventKind {
    /// Drive side → separated (the paper's Poincaré section, Eq. 24).
    ContactLoss = 0,
    /// Separated → drive side.
    DriveImpact = 1,
    /// Separated → back side.
    BackImpact = 2,
    /// Back side → separated.
    BackRelease = 3,
}

impl EventKind {
    pub const ALL: [EventKind; 4] =
        [EventKind::ContactLoss, EventKind::DriveImpact, EventKind::BackImpact, EventKind::BackRelease];
    pub fn name(self) -> &'static str {
        match self {
            EventKind::ContactLoss => "contact_loss",
            EventKind::DriveImpact => "drive_impact",
            EventKind::BackImpact => "back_impact",
            EventKind::BackRelease => "back_release",
        }
    }
    fn between(from: Mode, to: Mode) -> EventKind {
        match (from, to) {
            (Mode::Drive, _) => EventKind::ContactLoss,
            (Mode::Back, _) => EventKind::BackRelease,
            (Mode::Separated, Mode::Drive) => EventKind::DriveImpact,
            (Mode::Separated, _) => EventKind::BackImpact,
        }
    }
}

/// Integration method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Dormand–Prince 8(5,3) (DOP853), exact time events, state events located on its
    /// 7th-order dense output.
    Dop853 { rtol: f64, atol: f64 },
    /// Dormand–Prince 5(4), exact time events, located state events.
    Dopri5 { rtol: f64, atol: f64 },
    /// Classical RK4 with fixed steps (T / steps_per_period), exact time events, state events
    /// located on its Hermite dense output.
    Rk4Events { steps_per_period: u32 },
    /// Classical RK4 with fixed steps stepping blindly over every event (the paper's method).
    Rk4Blind { steps_per_period: u32 },
}

impl Method {
    /// DOP853 at the default tolerances: at rtol 1e-8 it is as accurate as DOPRI5 on the gear
    /// models with 0.4–0.5× its right-hand-side evaluations (docs/performance.md).
    pub const DEFAULT: Method =
        Method::Dop853 { rtol: Tolerances::DEFAULT.rtol, atol: Tolerances::DEFAULT.atol };
}

/// What to integrate and record.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Mesh periods integrated and discarded first.
    pub transient: u64,
    /// Mesh periods recorded after the transient.
    pub periods: u64,
    /// Uniform samples of the state per recorded period (0: none).
    pub samples_per_period: u32,
    /// Phase of the stroboscopic section in [0, 1) (0: the start of each mesh period).
    pub strobe_phase: f64,
    pub method: Method,
    /// Keep every recorded event with its state (the contact-loss section needs them).
    pub record_events: bool,
    /// Stroboscopic points only in the last `n` recorded periods (None: in every one) — long
    /// statistics runs keep a window for classification, not 10⁹ points.
    pub strobe_periods: Option<u64>,
    /// A stroboscopic point in every mesh period n (absolute index) with n mod k = 0, k =
    /// `strobe_every` (None: the mesh's revolution R, so the section is the revolution map:
    /// every mesh period when the teeth are alike).
    pub strobe_every: Option<u64>,
    /// Integrate the work balance over the recorded span.
    pub energy: bool,
    /// Accumulate the statistics of δ and the mesh force over the recorded span ([`Signal`]).
    pub signal: bool,
    /// Budget of accepted steps per mesh period: a period needing more is a failure
    /// (`Failure::StepBudget`), so a stuck run ends instead of hanging.
    pub max_steps_per_period: u64,
    /// Largest step as a fraction of the mesh period (keeps event scanning reliable).
    pub max_step_fraction: f64,
    /// Index of the first mesh period (continuing a run: only a Fourier κ with w ≠ z1 and
    /// the absolute times depend on it).
    pub start_period: u64,
    /// Polled at every period and every `POLL_STEPS` steps (see `crate::control`).
    pub cancel: CancelToken,
}

/// Default step budget per mesh period: ~1 s of work; a period of the presets takes 10²–10³.
pub const MAX_STEPS_PER_PERIOD: u64 = 10_000_000;

/// Number of batches the recorded span is cut into for statistics (see [`Batch`]).
pub const BATCHES: u64 = 64;

impl Default for Options {
    fn default() -> Self {
        Self {
            transient: 0,
            periods: 1,
            samples_per_period: 0,
            strobe_phase: 0.0,
            method: Method::DEFAULT,
            record_events: false,
            strobe_periods: None,
            strobe_every: None,
            energy: false,
            signal: false,
            max_steps_per_period: MAX_STEPS_PER_PERIOD,
            max_step_fraction: 0.25,
            start_period: 0,
            cancel: CancelToken::current(),
        }
    }
}

impl Options {
    pub fn validate(&self) -> Result<()> {
        if self.periods == 0 {
            return Err(Error::invalid("periods", "must be ≥ 1"));
        }
        if self.transient.checked_add(self.periods).is_none_or(|n| n > 1 << 40) {
            return Err(Error::invalid("periods", "transient + periods is too large"));
        }
        if !(self.strobe_phase.is_finite() && (0.0..1.0).contains(&self.strobe_phase)) {
            return Err(Error::invalid(
                "strobe_phase",
                format!("must be in [0, 1), got {}", self.strobe_phase),
            ));
        }
        if !(self.max_step_fraction > 0.0 && self.max_step_fraction <= 1.0) {
            return Err(Error::invalid("max_step_fraction", "must be in (0, 1]"));
        }
        if self.max_steps_per_period == 0 {
            return Err(Error::invalid("max_steps_per_period", "must be ≥ 1"));
        }
        if self.strobe_every == Some(0) {
            return Err(Error::invalid("strobe_every", "must be ≥ 1 mesh period"));
        }
        match self.method {
            Method::Dop853 { rtol, atol } | Method::Dopri5 { rtol, atol } => {
                Tolerances::new(rtol, atol)?;
            }
            Method::Rk4Events { steps_per_period } | Method::Rk4Blind { steps_per_period } => {
                if !(4..=1 << 24).contains(&steps_per_period) {
                    return Err(Error::invalid(
                        "steps_per_period",
                        format!("must be in [4, 2^24], got {steps_per_period}"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The last recorded periods that may carry a stroboscopic point.
    pub fn strobe_window(&self) -> u64 {
        self.strobe_periods.map_or(self.periods, |w| w.min(self.periods))
    }

    /// Stroboscopic points of a run with one point every `every` mesh periods.
    pub fn strobe_rows(&self, every: u64) -> u64 {
        let end = self.start_period.saturating_add(self.transient + self.periods);
        let multiples_below = |n: u64| n.div_ceil(every);
        multiples_below(end) - multiples_below(end - self.strobe_window())
    }

    /// Rows of the result arrays a run will fill: (samples, strobe points; at most, when
    /// `strobe_every` is left to the mesh). Events are not known in advance (their buffers grow
    /// fallibly).
    pub fn output_rows(&self) -> (u64, u64) {
        let strobes = self.strobe_rows(self.strobe_every.unwrap_or(1));
        (self.periods.saturating_mul(self.samples_per_period as u64), strobes)
    }

    /// Bytes of the sample and strobe arrays (time, state and observables per row) of a run
    /// with `n_state` states, plus `events_per_period` logged events per recorded period.
    pub fn output_bytes(&self, n_state: usize, events_per_period: f64) -> u64 {
        let row = 8 * (1 + n_state + N_OBS) as u64;
        let (samples, strobes) = self.output_rows();
        let events = if self.record_events { events_per_period * self.periods as f64 } else { 0.0 };
        (samples.saturating_add(strobes))
            .saturating_mul(row)
            .saturating_add((events * (row + 1) as f64) as u64)
    }
}

/// A state beyond this (in units of b_c) has left any physical regime: reported as diverged.
pub const DIVERGED: f64 = 1e12;

/// Number of derived quantities per sample: see [`Observables`].
pub const N_OBS: usize = 7;

/// Derived quantities of a sample: δ, δ', f, κ, T_f1, T_f2 (friction torques over k̄ b_c · 1 m),
/// mode index.
pub struct Observables;

impl Observables {
    pub const NAMES: [&'static str; N_OBS] =
        ["delta", "ddelta", "mesh_force", "kappa", "friction_torque_pinion", "friction_torque_gear", "mode"];
    fn of(c: &Contact, mu: f64, mode: Mode) -> [f64; N_OBS] {
        let fr = mu * c.sigma * c.force;
        [c.delta, c.ddelta, c.force, c.kappa, -fr * c.arms.pinion, fr * c.arms.gear, mode.index() as f64]
    }
}

/// Work balance over the recorded span (see [`Power`]); `energy_change` is the change of
/// the kinetic + bearing potential energy, which must equal inputs − dissipations.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Energy {
    pub work: [f64; 6],
    pub energy_change: f64,
}

impl Energy {
    /// inputs (load, te, parametric) − dissipations (bearing, mesh, friction)
    pub fn net_work(&self) -> f64 {
        self.work[0] + self.work[1] + self.work[2] - self.work[3] - self.work[4] - self.work[5]
    }
}

/// Time statistics of δ and of the mesh force f over the recorded span, without storing
/// samples: the moments are exact integrals of the dense output (five-point Gauss–Legendre per
/// step, exact for its square), the extremes are taken over the step ends and those nodes
/// (steps are at most a quarter mesh period, typically a hundredth). Moments are about
/// `centre` = b + W/(k̄ b_c), the static deflection under the stiffness scale, so that a small
/// dynamic part keeps its digits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Signal {
    pub centre: f64,
    /// (1/T) ∫ (δ − centre) dτ
    pub mean_dev: f64,
    /// (1/T) ∫ (δ − centre)² dτ
    pub mean_square_dev: f64,
    pub delta_min: f64,
    pub delta_max: f64,
    pub force_max: f64,
}

impl Signal {
    /// Column names of [`Signal::as_array`] (the bindings export them).
    pub const NAMES: [&'static str; 6] =
        ["centre", "mean_dev", "mean_square_dev", "delta_min", "delta_max", "force_max"];

    fn new(centre: f64) -> Self {
        let inf = f64::INFINITY;
        Self { centre, mean_dev: 0.0, mean_square_dev: 0.0, delta_min: inf, delta_max: -inf, force_max: -inf }
    }

    fn extremes(&mut self, delta: f64, force: f64) {
        self.delta_min = self.delta_min.min(delta);
        self.delta_max = self.delta_max.max(delta);
        self.force_max = self.force_max.max(force);
    }

    pub fn as_array(&self) -> [f64; 6] {
        [self.centre, self.mean_dev, self.mean_square_dev, self.delta_min, self.delta_max, self.force_max]
    }
}

/// Everything a run produces. Times are absolute (n·T + τ), flat arrays row-major.
#[derive(Debug, Clone, Default)]
pub struct Output {
    pub n_state: usize,
    pub sample_time: Vec<f64>,
    pub sample_state: Vec<f64>,
    pub sample_obs: Vec<f64>,
    pub strobe_time: Vec<f64>,
    pub strobe_state: Vec<f64>,
    pub strobe_obs: Vec<f64>,
    pub event_time: Vec<f64>,
    pub event_kind: Vec<u8>,
    pub event_state: Vec<f64>,
    pub event_obs: Vec<f64>,
    /// Time spent in each mode (Drive, Separated, Back) over the recorded span.
    pub mode_time: [f64; 3],
    pub recorded_time: f64,
    /// Recorded events per kind (EventKind order).
    pub event_counts: [u64; 4],
    /// The recorded span cut into up to [`BATCHES`] consecutive batches of whole periods: the
    /// raw material of statistics with error bars and of the settledness check.
    pub batches: Vec<Batch>,
    pub stats: Stats,
    pub final_state: Vec<f64>,
    pub final_mode: Option<Mode>,
    pub energy: Option<Energy>,
    pub signal: Option<Signal>,
    /// Smallest |δ'| at a contact loss (∞ if none): → 0 announces a grazing bifurcation.
    pub min_loss_speed: f64,
    /// Steps re-integrated with shorter steps because a dip of δ came within the grazing band of
    /// a surface (docs/model.md §5.5), over the whole run.
    pub grazings: u64,
    /// Mesh periods between stroboscopic points (the option, or the mesh's revolution).
    pub strobe_every: u64,
}

/// Mode times and event counts over a batch of consecutive recorded periods.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Batch {
    pub periods: u64,
    pub mode_time: [f64; 3],
    pub event_counts: [u64; 4],
}

impl Batch {
    /// Time fraction separated, in back contact, and impacts per period over the batch.
    pub fn ratios(&self) -> [f64; 3] {
        let total: f64 = self.mode_time.iter().sum();
        let impacts = self.event_counts[EventKind::DriveImpact as usize]
            + self.event_counts[EventKind::BackImpact as usize];
        [self.mode_time[1] / total, self.mode_time[2] / total, impacts as f64 / self.periods as f64]
    }
}

impl Output {
    pub fn disengagement_ratio(&self) -> f64 {
        self.mode_time[1] / self.recorded_time
    }
    pub fn back_side_ratio(&self) -> f64 {
        self.mode_time[2] / self.recorded_time
    }
}

/// Reserve `rows` rows of `width` values in a result buffer (fallible: see `crate::control`).
fn reserve(v: &mut Vec<f64>, rows: u64, width: usize) -> Result<()> {
    let n = rows.checked_mul(width as u64).and_then(|n| usize::try_from(n).ok()).unwrap_or(usize::MAX);
    reserve_rows(v, n, "the requested samples and stroboscopic points")
}

/// Five-point Gauss–Legendre on [0, 1]: exact to degree 9 (the power integrands are products
/// of the quartic dense output with smooth coefficients).
const GL5: [(f64, f64); 5] = [
    (0.046_910_077_030_668_0, 0.118_463_442_528_094_5),
    (0.230_765_344_947_158_45, 0.239_314_335_249_683_2),
    (0.5, 0.284_444_444_444_444_4),
    (0.769_234_655_052_841_6, 0.239_314_335_249_683_2),
    (0.953_089_922_969_332, 0.118_463_442_528_094_5),
];

/// Time tolerance of a turning point of δ, relative to the step: the extreme value is off by
/// O(tolerance²), far below the integration error.
const TURN_TOL: f64 = 1e-6;

/// The grazing band of a step (docs/model.md §5.5): this many times δ's tolerance scale
/// Σ |DELTA_i|·(atol + rtol·m_i), m the form's magnitudes (|y_i|, but for the 4dof rotation:
/// §5.4). Within it the interpolant cannot tell a shallow dip across a surface from a near miss:
/// the dense output's own error, against the exact flow of the linear
/// contact motion, is up to 1.4 (DOP853) and 0.23 (DOPRI5) of that scale at rtol 1e-8, 5.9 and
/// 0.24 at 1e-12, 7.5 and 0.28 at 1e-14 (`the_dense_output_is_within_the_grazing_band`: DOP853's 7th-order dense
/// output loses on its 8th-order steps as the tolerance tightens); the band is three times the
/// worst. (DOP853's error estimate, about its 8th-order solution, understates the dense output's
/// error by up to 20×: it is not used.)
pub const GRAZING_FACTOR: f64 = 30.0;

/// The round-off floor of δ − b, relative to the magnitudes it is computed from (b, δ and the
/// transmission error): ~500 ulp, above the tables' 1e-14 fit.
pub const FLOOR_REL: f64 = 1e-13;

/// A grazing is re-integrated with steps this many times shorter ...
const REFINE_SPLIT: f64 = 8.0;
/// ... at most this many times over (each cuts the local error by ~8⁸ with DOP853); past it, or
/// once the band is within a few floors (`contact_scan`), the interpolant's sign decides.
const MAX_REFINE: u8 = 2;

/// The mode/δ invariant allows this many round-off floors: the scan decides at one floor, a
/// sample evaluates the same interpolant by another sum; a contact change the scan missed lies
/// orders of magnitude beyond (at least the grazing band).
const CHECK_FLOORS: f64 = 10.0;

/// Integrate the model from `y0` (local time 0 of period 0) according to `opts`.
pub fn simulate<const N: usize, F: Form<N>>(
    model: &mut GearModel<'_, F>,
    y0: &[f64; N],
    opts: &Options,
) -> Result<Output> {
    opts.validate()?;
    if y0.iter().any(|v| !v.is_finite()) {
        return Err(Error::invalid("initial_state", format!("must be finite, got {y0:?}")));
    }
    let period = model.period();
    // the stepper's own budget is a backstop; the driver enforces the budget per period
    let max_steps = opts.max_steps_per_period.saturating_mul(opts.transient + opts.periods).saturating_mul(2);
    let limits = Limits { max_steps, h_min: 0.0, h_max: opts.max_step_fraction * period };
    match opts.method {
        Method::Dop853 { rtol, atol } => {
            let st = Dop853::<N>::new(Tolerances::new(rtol, atol)?, limits)?;
            Driver::<N, F, _>::new(model, st, opts).run(y0)
        }
        Method::Dopri5 { rtol, atol } => {
            let st = Dopri5::<N>::new(Tolerances::new(rtol, atol)?, limits)?;
            Driver::<N, F, _>::new(model, st, opts).run(y0)
        }
        Method::Rk4Events { steps_per_period } => {
            let st = Rk4::<N>::with_limits(period / steps_per_period as f64, limits)?;
            Driver::<N, F, _>::new(model, st, opts).run(y0)
        }
        Method::Rk4Blind { steps_per_period } => {
            let st = Rk4::<N>::with_limits(period / steps_per_period as f64, limits)?;
            model.blind = true;
            let out = Driver::<N, F, _>::new(model, st, opts).run(y0);
            model.blind = false;
            out
        }
    }
}

struct Driver<'m, 'a, const N: usize, F, St> {
    model: &'m mut GearModel<'a, F>,
    st: St,
    opts: &'m Options,
    out: Output,
    /// Event/interval boundaries of each mesh period of the revolution as phases, ending with 1.
    phases: Vec<Vec<f64>>,
    /// Which boundaries change the vector field (a restart is needed there).
    is_break: Vec<Vec<bool>>,
    /// Mesh periods between stroboscopic points.
    strobe_every: u64,
    recording: bool,
    next_sample: u32,
    energy_start: f64,
    zero_length_events: u32,
    /// δ, δ' at the end of the last step scanned for events: the next step starts there.
    step_end: Option<EndValues<N>>,
    /// A grazing being re-integrated with shorter steps.
    refine: Option<Refinement>,
    /// Mode times and event counts where the current batch started.
    batch_start: Batch,
}

/// δ and δ' of an exact state, with what they were evaluated on (reused only for the same), and
/// the transmission error e and its second derivative there (for the curvature of δ).
#[derive(Clone, Copy)]
struct EndValues<const N: usize> {
    t: f64,
    period: u64,
    interval: usize,
    y: [f64; N],
    delta: f64,
    ddelta: f64,
    te: f64,
    te_rate: f64,
    te_accel: f64,
    /// Σ |DELTA_i y_i|: the magnitude δ is summed from (its round-off scales with it).
    mag: f64,
    /// Σ |DELTA_i|·m_i(y), m the form's tolerance magnitudes: δ's tolerance is rtol times this
    /// plus atol Σ |DELTA_i| (the 4dof form's drifting rotation is not in it; in `mag` it is).
    tol_mag: f64,
}

/// Steps are at most `cap` long until `until` (in the current smooth interval): the re-integration
/// of a grazing, at nesting `level`.
#[derive(Clone, Copy)]
struct Refinement {
    until: f64,
    cap: f64,
    level: u8,
}

impl<'m, 'a, const N: usize, F: Form<N>, St: Stepper<N>> Driver<'m, 'a, N, F, St>
where
    GearModel<'a, F>: crate::ode::OdeSystem<N>,
{
    fn new(model: &'m mut GearModel<'a, F>, st: St, opts: &'m Options) -> Self {
        let (phases, is_break) = (0..model.mesh.period()).map(|r| Self::boundaries(model, opts, r)).unzip();
        let strobe_every = opts.strobe_every.unwrap_or(model.mesh.period() as u64);
        let out = Output { n_state: N, min_loss_speed: f64::INFINITY, strobe_every, ..Output::default() };
        Self {
            model,
            st,
            opts,
            out,
            phases,
            is_break,
            strobe_every,
            recording: false,
            next_sample: 0,
            energy_start: 0.0,
            zero_length_events: 0,
            step_end: None,
            refine: None,
            batch_start: Batch::default(),
        }
    }

    /// The boundaries of a mesh period of residue r, and which are breaks: its breakpoints and
    /// the stroboscopic phase (blind stepping lands only on the period start and the latter).
    fn boundaries(model: &GearModel<'a, F>, opts: &Options, residue: usize) -> (Vec<f64>, Vec<bool>) {
        let mut pts: Vec<(f64, bool)> = if model.blind {
            vec![(0.0, true)]
        } else {
            model.mesh.breakpoints(residue).iter().map(|&u| (u, true)).collect()
        };
        pts.push((opts.strobe_phase, false));
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut phases: Vec<f64> = Vec::new();
        let mut is_break: Vec<bool> = Vec::new();
        for (u, brk) in pts {
            if let Some(last) = phases.last() {
                if (u - last).abs() < 1e-14 {
                    let k = is_break.len() - 1;
                    is_break[k] |= brk;
                    continue;
                }
            }
            phases.push(u);
            is_break.push(brk);
        }
        phases.push(1.0);
        is_break.push(true);
        (phases, is_break)
    }

    fn abs_time(&self, tau: f64) -> f64 {
        self.model.period_index as f64 * self.model.period() + tau
    }

    fn contact(&self, tau: f64, y: &[f64; N]) -> Contact {
        self.model.contact(tau, y)
    }

    fn run(mut self, y0: &[f64; N]) -> Result<Output> {
        let period = self.model.period();
        let blind = self.model.blind;
        let b = self.model.params.half_backlash;
        // The initial mode from the state, evaluated on the first interval of the first period
        // (a reused model still holds the interval where its last run ended).
        self.model.enter_period(self.opts.start_period);
        self.model.interval = self.model.mesh.interval_of(self.model.residue, 0.0);
        {
            let c = self.contact(0.0, y0);
            self.model.mode = Mode::from_delta(c.delta, b);
        }
        let total = self.opts.transient + self.opts.periods;
        let samples = self.opts.output_rows().0;
        let strobes = self.opts.strobe_rows(self.strobe_every);
        let out = &mut self.out;
        reserve(&mut out.sample_time, samples, 1)?;
        reserve(&mut out.sample_state, samples, N)?;
        reserve(&mut out.sample_obs, samples, N_OBS)?;
        reserve(&mut out.strobe_time, strobes, 1)?;
        reserve(&mut out.strobe_state, strobes, N)?;
        reserve(&mut out.strobe_obs, strobes, N_OBS)?;
        let strobe_from = total - self.opts.strobe_window();
        // batches of whole revolutions: their statistics do not depend on where they start
        let revolution = self.model.mesh.period() as u64;
        let revolutions = self.opts.periods.div_ceil(revolution);
        let batch_len = revolution * revolutions.div_ceil(BATCHES.min(revolutions));
        let jumps = self.model.mesh.excitation.is_some() && !blind;
        let (cancel, budget) = (self.opts.cancel, self.opts.max_steps_per_period);
        let mut y = *y0;
        for n in 0..total {
            cancel.check()?;
            self.model.enter_period(self.opts.start_period + n);
            let r = self.model.residue;
            if n >= self.opts.transient && (n - self.opts.transient).is_multiple_of(batch_len) {
                self.close_batch(n - self.opts.transient);
            }
            if n == self.opts.transient {
                self.recording = true;
                self.energy_start = F::energy(self.model.params, &y);
                if self.opts.energy {
                    self.out.energy = Some(Energy::default());
                }
                if self.opts.signal {
                    let p = self.model.params;
                    self.out.signal = Some(Signal::new(p.half_backlash + p.load));
                }
            }
            self.next_sample = 0;
            self.model.interval = self.model.mesh.interval_of(r, 0.0);
            self.record_sample(0.0, &y)?;
            let strobing = n >= strobe_from && self.model.period_index.is_multiple_of(self.strobe_every);
            let mut steps = 0u64;
            let last = self.phases[r].len() - 1;
            for k in 0..last {
                let (u0, u1) = (self.phases[r][k], self.phases[r][k + 1]);
                self.model.interval = self.model.mesh.interval_of(r, 0.5 * (u0 + u1));
                let tau0 = u0 * period;
                let first = n == 0 && k == 0;
                if jumps && self.is_break[r][k] && !first {
                    self.mode_after_jump(tau0, &y)?;
                }
                if first || self.is_break[r][k] {
                    self.st.reset(&*self.model, tau0, &y);
                }
                if self.recording && u0 == self.opts.strobe_phase && strobing {
                    let obs = self.observe(tau0, &y);
                    let what = "stroboscopic points";
                    let t = self.abs_time(tau0);
                    push_row(&mut self.out.strobe_time, &[t], what)?;
                    push_row(&mut self.out.strobe_state, &y, what)?;
                    push_row(&mut self.out.strobe_obs, &obs, what)?;
                }
                let target = if k + 1 == last { period } else { u1 * period };
                self.refine = None;
                while self.st.t() < target {
                    steps += 1;
                    if steps > budget {
                        return Err(Error::integration(
                            Failure::StepBudget,
                            format!(
                                "mesh period {} needs more than max_steps_per_period = {budget} steps",
                                self.model.period_index
                            ),
                            self.abs_time(self.st.t()),
                            self.st.y(),
                        ));
                    }
                    if steps.is_multiple_of(POLL_STEPS) {
                        cancel.check()?;
                    }
                    let mode_before = self.model.mode;
                    let limit = self.step_limit(target);
                    self.st.step(&*self.model, limit)?;
                    let event = if blind {
                        self.blind_crossing(mode_before)
                    } else {
                        match self.find_event() {
                            StepScan::Clear => None,
                            StepScan::Event { t, to } => Some((t, to)),
                            StepScan::Refine => {
                                self.refine_last_step()?;
                                continue;
                            }
                        }
                    };
                    if let Some((t_ev, _)) = event {
                        if t_ev < self.st.t() {
                            self.st.truncate(t_ev)?;
                        }
                    }
                    self.account_segment(mode_before, event)?;
                    if let Some((t_ev, to)) = event {
                        self.switch(t_ev, mode_before, to)?;
                    }
                }
                y = *self.st.y();
            }
            if y.iter().any(|v| v.abs() > DIVERGED) {
                return Err(Error::integration(
                    Failure::Diverged,
                    format!("the solution diverged (|state| > {DIVERGED:e} b_c)"),
                    self.abs_time(period),
                    &y,
                ));
            }
        }
        if self.recording {
            self.close_batch(self.opts.periods);
            self.out.recorded_time = self.opts.periods as f64 * period;
            if let Some(e) = self.out.energy.as_mut() {
                e.energy_change = F::energy(self.model.params, &y) - self.energy_start;
            }
            if let Some(s) = self.out.signal.as_mut() {
                s.mean_dev /= self.out.recorded_time;
                s.mean_square_dev /= self.out.recorded_time;
            }
        }
        self.out.stats = self.st.stats();
        self.out.final_state = y.to_vec();
        self.out.final_mode = Some(self.model.mode);
        Ok(self.out)
    }

    /// End the current batch (if it has periods) and start the next one after `recorded`
    /// recorded periods.
    fn close_batch(&mut self, recorded: u64) {
        let now =
            Batch { periods: recorded, mode_time: self.out.mode_time, event_counts: self.out.event_counts };
        if self.recording && now.periods > self.batch_start.periods {
            let (a, b) = (self.batch_start, now);
            self.out.batches.push(Batch {
                periods: b.periods - a.periods,
                mode_time: std::array::from_fn(|i| b.mode_time[i] - a.mode_time[i]),
                event_counts: std::array::from_fn(|i| b.event_counts[i] - a.event_counts[i]),
            });
        }
        self.batch_start = now;
    }

    /// δ on the dense output of the last step.
    #[inline]
    fn delta_at(&self, t: f64) -> f64 {
        let u = self.model.phase(t);
        let iv = if self.model.blind {
            self.model.mesh.interval_of(self.model.residue, u)
        } else {
            self.model.interval
        };
        let e = self.model.transmission_error(iv, u).0;
        self.st.dense_dot(t, &F::DELTA) - e
    }

    /// δ, δ' and e, ë of the exact state y at local time t (one table evaluation). δ is summed
    /// as the dense output's `dense_dot` sums it and e is the table's as the model evaluates it,
    /// which reproduces the end states exactly: the value equals `delta_at` at a step end bit for
    /// bit.
    #[inline]
    fn delta_of(&self, t: f64, y: &[f64; N]) -> EndValues<N> {
        let (interval, u) = (self.model.interval, self.model.phase(t));
        let [e, de_du, dde_du] = self.model.mesh.te_jet(interval, u);
        let rate = self.model.phase_rate();
        let m = F::magnitudes(y);
        let (mut d, mut v, mut mag, mut tol_mag) = (0.0, 0.0, 0.0, 0.0);
        for i in 0..N {
            d += F::DELTA[i] * y[i];
            v += F::DDELTA[i] * y[i];
            mag += (F::DELTA[i] * y[i]).abs();
            tol_mag += F::DELTA[i].abs() * m[i];
        }
        let period = self.model.period_index;
        let (te_rate, te_accel) = (de_du * rate, dde_du * rate * rate);
        let (delta, ddelta) = (d - e, v - te_rate);
        EndValues { t, period, interval, y: *y, delta, ddelta, te: e, te_rate, te_accel, mag, tol_mag }
    }

    /// The first contact change inside the last step and the mode after it, or a grazing to
    /// re-integrate (docs/model.md §5.5; the scan itself: `contact_scan`). δ, δ' at the step
    /// start are those of the last step's end when the step continues from there unchanged; δ''
    /// at both ends is that of the mode the step was integrated in (the segment's end slopes).
    fn find_event(&mut self) -> StepScan {
        let t0 = self.st.t_prev();
        let seg = self.st.segment();
        let (y0, y1, t1) = (*seg.y0(), *seg.y1(), seg.t1());
        let (a0, a1) = seg.end_slopes_dot(&F::DDELTA);
        let (period, interval) = (self.model.period_index, self.model.interval);
        let start = match self.step_end {
            Some(e) if e.t == t0 && e.period == period && e.interval == interval && e.y == y0 => e,
            _ => self.delta_of(t0, &y0),
        };
        let end = self.delta_of(t1, &y1);
        self.step_end = Some(end);
        // in units of θ: h·δ', h²·δ'' (h·f from the segment: no division)
        let h = t1 - t0;
        let jet = |e: &EndValues<N>, hf: f64| Jet {
            delta: e.delta,
            rate: h * e.ddelta,
            accel: h * hf - h * h * e.te_accel,
            te: e.te,
            te_rate: h * e.te_rate,
        };
        let tol = self.scan_tolerance(&start, &end);
        contact_scan::scan_step(&*self.model, &mut self.st, jet(&start, a0), jet(&end, a1), tol)
    }

    /// The tolerances of the last step's scan (see the constants): the band is GRAZING_FACTOR ×
    /// δ's tolerance scale, Σ |DELTA_i| atol + rtol (Σ |DELTA_i| m_i at both ends) (≥ Σ |DELTA_i|
    /// (atol + rtol·max m_i), m the magnitudes the error control takes rtol of: |y_i|, but for
    /// the 4dof form's rotation), narrowed for the shorter steps of a re-integration; none (the
    /// interpolant decides) for a method without error control or past `MAX_REFINE` nested
    /// re-integrations.
    fn scan_tolerance(&self, start: &EndValues<N>, end: &EndValues<N>) -> Tolerance {
        let floor = self.floor(start.mag.max(end.mag), start.te.abs().max(end.te.abs()));
        let level = self.refine.map_or(0, |r| r.level);
        let band = match self.st.tolerances() {
            Some(Tolerances { rtol, atol }) if level < MAX_REFINE => {
                let weights: f64 = F::DELTA.iter().map(|w| w.abs()).sum();
                // re-integrated steps are REFINE_SPLIT^level times shorter: their interpolants
                // that many times to the power order + 1 more accurate
                let sharper = REFINE_SPLIT.powi(-((St::DENSE_ORDER as i32 + 1) * level as i32));
                GRAZING_FACTOR * weights.mul_add(atol, rtol * (start.tol_mag + end.tol_mag)) * sharper
            }
            _ => 0.0,
        };
        // a start this close to a surface is on it: the floor, plus what δ moves over a located
        // event's time uncertainty
        let on_surface = floor + start.ddelta.abs() * 2.0 * time_tol(start.t);
        Tolerance { band, floor, on_surface }
    }

    /// The round-off floor of δ ∓ b for δ summed from terms of total magnitude `mag` (Σ
    /// |DELTA_i y_i|: the 4dof form's rigid rotation grows without bound) and e of magnitude `te`.
    fn floor(&self, mag: f64, te: f64) -> f64 {
        FLOOR_REL * (self.model.params.half_backlash + mag + te)
    }

    /// Undo the last step (back to its start, exactly) and re-integrate it with steps
    /// `REFINE_SPLIT` times shorter: a grazing the band could not decide.
    fn refine_last_step(&mut self) -> Result<()> {
        let (t0, t1) = (self.st.t_prev(), self.st.t());
        self.out.grazings += 1;
        self.st.truncate(t0)?;
        let level = self.refine.map_or(0, |r| r.level) + 1;
        let until = self.refine.map_or(t1, |r| r.until.max(t1));
        self.refine = Some(Refinement { until, cap: (t1 - t0) / REFINE_SPLIT, level });
        Ok(())
    }

    /// The limit of the next step: the interval's end, or closer while a grazing is re-integrated.
    fn step_limit(&mut self, target: f64) -> f64 {
        match self.refine {
            Some(r) if self.st.t() < r.until => target.min(self.st.t() + r.cap),
            _ => {
                self.refine = None;
                target
            }
        }
    }

    /// The state must be in its mode's region: a sample or an event whose δ lies outside it by
    /// more than `CHECK_FLOORS` floors (plus what δ' moves over the located event's time uncertainty: Brent's
    /// final bracket, `time_tol` + 4 ulp of τ, counted twice) is a failure, never a silent result.
    fn check_mode(&self, tau: f64, c: &Contact, what: &str, y: &[f64; N]) -> Result<()> {
        if self.model.blind {
            return Ok(());
        }
        let b = self.model.params.half_backlash;
        let te: f64 = F::DELTA.iter().zip(y).map(|(w, v)| w * v).sum::<f64>() - c.delta;
        let mag: f64 = F::DELTA.iter().zip(y).map(|(w, v)| (w * v).abs()).sum();
        let tol = CHECK_FLOORS * self.floor(mag, te.abs()) + c.ddelta.abs() * 2.0 * time_tol(tau);
        let (surfaces, n) = Surface::of(self.model.mode, b);
        let depth = surfaces[..n].iter().map(|s| -s.distance(c.delta)).fold(f64::NEG_INFINITY, f64::max);
        if depth > tol {
            return Err(Error::integration(
                Failure::ModeMismatch,
                format!(
                    "{what} in mode {:?} with δ = {} (b = {b}): {depth:e} outside its region (tolerance {tol:e})",
                    self.model.mode, c.delta
                ),
                self.abs_time(tau),
                y,
            ));
        }
        Ok(())
    }

    /// Blind RK4: the RHS chose the mode itself; a mode change between step ends is an
    /// event, timed by linear interpolation of δ (statistics only; the step is not cut).
    fn blind_crossing(&mut self, _mode_before: Mode) -> Option<(f64, Mode)> {
        let (t0, t1) = (self.st.t_prev(), self.st.t());
        let b = self.model.params.half_backlash;
        let (d0, d1) = (self.delta_at(t0), self.delta_at(t1));
        let m0 = self.model.mode;
        let m1 = Mode::from_delta(d1, b);
        if m0 == m1 {
            return None;
        }
        // Crossed level: the surface between the two modes nearest to m0.
        let level = match (m0, m1) {
            (Mode::Drive, _) | (_, Mode::Drive) => b,
            _ => -b,
        };
        let s = ((level - d0) / (d1 - d0)).clamp(0.0, 1.0);
        let t = t0 + s * (t1 - t0);
        // A jump across both surfaces in one step is logged as two events at the same time.
        Some((t.max(t0), m1))
    }

    /// Time in mode, samples, and the work integrals over the last (possibly cut) step.
    /// Blind RK4 steps are not cut: their time is split at the interpolated crossing.
    fn account_segment(&mut self, mode: Mode, event: Option<(f64, Mode)>) -> Result<()> {
        let (t0, t1) = (self.st.t_prev(), self.st.t());
        if !self.recording || t1 <= t0 {
            return Ok(());
        }
        let split = event.map_or(t1, |e| e.0.clamp(t0, t1));
        self.out.mode_time[mode.index()] += split - t0;
        if let Some((_, to)) = event {
            self.out.mode_time[to.index()] += t1 - split;
        }
        let period = self.model.period();
        let spp = self.opts.samples_per_period;
        let sample_due = spp > 0 && period * (self.next_sample as f64 / spp as f64) <= t1;
        if sample_due || self.opts.signal || self.opts.energy {
            self.st.densify(&*self.model);
        }
        if spp > 0 {
            let mut buf = [0.0; N];
            while self.next_sample < spp {
                let ts = period * (self.next_sample as f64 / spp as f64);
                if ts > t1 {
                    break;
                }
                if ts >= t0 {
                    self.st.dense(ts, &mut buf);
                    self.record_sample(ts, &buf)?;
                } else {
                    self.next_sample += 1;
                }
            }
        }
        if self.opts.signal {
            self.account_signal(t0, t1);
        }
        if self.opts.energy {
            let mut acc = [0.0; 6];
            let mut buf = [0.0; N];
            let h = t1 - t0;
            for (x, w) in GL5 {
                let t = t0 + x * h;
                self.st.dense(t, &mut buf);
                let c = self.contact(t, &buf);
                let p = Power::of::<N, F>(self.model.params, &buf, &c).as_array();
                for i in 0..6 {
                    acc[i] += w * h * p[i];
                }
            }
            if let Some(e) = self.out.energy.as_mut() {
                for i in 0..6 {
                    e.work[i] += acc[i];
                }
            }
        }
        Ok(())
    }

    /// The step's share of the signal statistics ([`Signal`]): moments by Gauss–Legendre; the
    /// extremes at the nodes, the step ends and every turning point of δ between them, located
    /// as a root of δ' on the dense output (a long step would otherwise cut off its peaks).
    fn account_signal(&mut self, t0: f64, t1: f64) {
        let Some(mut s) = self.out.signal else { return };
        let h = t1 - t0;
        let at = |t: f64| {
            let mut buf = [0.0; N];
            self.st.dense(t, &mut buf);
            self.contact(t, &buf)
        };
        let mut prev = (t0, at(t0));
        s.extremes(prev.1.delta, prev.1.force);
        for (i, (x, w)) in GL5.into_iter().chain([(1.0, 0.0)]).enumerate() {
            let t = if i == GL5.len() { t1 } else { t0 + x * h };
            let c = at(t);
            let d = c.delta - s.centre;
            s.mean_dev += w * h * d;
            s.mean_square_dev += w * h * d * d;
            s.extremes(c.delta, c.force);
            let (ta, ca) = prev;
            if (ca.ddelta > 0.0) != (c.ddelta > 0.0) && ca.ddelta != 0.0 && c.ddelta != 0.0 {
                let turn = brent_root(|t| at(t).ddelta, ta, t, ca.ddelta, c.ddelta, TURN_TOL * h);
                if let Some(tr) = turn {
                    let cr = at(tr);
                    s.extremes(cr.delta, cr.force);
                }
            }
            prev = (t, c);
        }
        self.out.signal = Some(s);
    }

    /// Observables at local time τ in the current mode.
    fn observe(&self, tau: f64, y: &[f64; N]) -> [f64; N_OBS] {
        let c = self.contact(tau, y);
        let mode = if self.model.blind {
            Mode::from_delta(c.delta, self.model.params.half_backlash)
        } else {
            self.model.mode
        };
        Observables::of(&c, self.model.params.mu, mode)
    }

    fn record_sample(&mut self, tau: f64, y: &[f64; N]) -> Result<()> {
        if !self.recording || self.opts.samples_per_period == 0 {
            return Ok(());
        }
        self.check_mode(tau, &self.contact(tau, y), "a sample", y)?;
        let obs = self.observe(tau, y);
        let what = "samples";
        let t = self.abs_time(tau);
        push_row(&mut self.out.sample_time, &[t], what)?;
        push_row(&mut self.out.sample_state, y, what)?;
        push_row(&mut self.out.sample_obs, &obs, what)?;
        self.next_sample += 1;
        Ok(())
    }

    /// Switch mode at t_ev (the stepper already stands there, unless blind), log, restart.
    fn switch(&mut self, t_ev: f64, from: Mode, to: Mode) -> Result<()> {
        let kind = EventKind::between(from, to);
        if self.model.blind {
            // The RK4 state is not cut; log the interpolated time and the dense state there.
            let mut buf = [0.0; N];
            self.st.dense(t_ev, &mut buf);
            return self.jump_mode(t_ev, from, to, &buf);
        }
        let y = *self.st.y();
        if t_ev - self.st.t_prev() <= time_tol(t_ev) {
            self.zero_length_events += 1;
            if self.zero_length_events > 64 {
                return Err(Error::integration(
                    Failure::Chattering,
                    "contact chattering: 64 mode switches without the time advancing (grazing contact)",
                    self.abs_time(t_ev),
                    &y,
                ));
            }
        } else {
            self.zero_length_events = 0;
        }
        let c = self.contact(t_ev, &y);
        self.check_mode(t_ev, &c, "a contact event", &y)?;
        if self.recording {
            self.log_event(t_ev, kind, &y)?;
        }
        let ddelta = c.ddelta;
        if kind == EventKind::ContactLoss {
            self.out.min_loss_speed = self.out.min_loss_speed.min(ddelta.abs());
        }
        let mut y = y;
        let mut f_minus = [0.0; N];
        self.model.rhs(t_ev, &y, &mut f_minus);
        self.model.mode = to;
        let mut f_plus = [0.0; N];
        self.model.rhs(t_ev, &y, &mut f_plus);
        F::apply_saltation(&mut y, &f_minus, &f_plus, ddelta);
        self.st.reset(&*self.model, t_ev, &y);
        Ok(())
    }

    /// A switch without locating a crossing (the state is not cut): log it, as two events when
    /// it jumps over the whole gap (drive ↔ back), and take the new mode.
    fn jump_mode(&mut self, tau: f64, from: Mode, to: Mode, y: &[f64; N]) -> Result<()> {
        if self.recording {
            self.log_event(tau, EventKind::between(from, to), y)?;
            if from != Mode::Separated && to != Mode::Separated {
                self.log_event(tau, EventKind::between(Mode::Separated, to), y)?;
            }
        }
        self.model.mode = to;
        Ok(())
    }

    /// At a breakpoint the transmission error over the revolution may jump (a relieved tooth
    /// taking load), and δ with it: the mode is the one of δ after the jump. The switching time
    /// does not depend on the state, so the tangent flow is continuous there (no saltation).
    fn mode_after_jump(&mut self, tau: f64, y: &[f64; N]) -> Result<()> {
        let to = Mode::from_delta(self.contact(tau, y).delta, self.model.params.half_backlash);
        let from = self.model.mode;
        if to == from {
            return Ok(());
        }
        self.jump_mode(tau, from, to, y)
    }

    fn log_event(&mut self, tau: f64, kind: EventKind, y: &[f64; N]) -> Result<()> {
        self.out.event_counts[kind as usize] += 1;
        if self.opts.record_events {
            // δ, δ' do not depend on the mode; the force is the one before the switch
            let obs = self.observe(tau, y);
            let what = "the event log";
            let t = self.abs_time(tau);
            push_row(&mut self.out.event_time, &[t], what)?;
            push_row(&mut self.out.event_kind, &[kind as u8], what)?;
            push_row(&mut self.out.event_state, y, what)?;
            push_row(&mut self.out.event_obs, &obs, what)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{System, Torsional};
    use crate::testing::{params, rectangular_mesh};

    /// The mode/δ invariant's door: a drive-mode sample 1e-6 b inside the gap is a
    /// `ModeMismatch` failure naming it; one on the surface within the round-off floor, or in
    /// its region, passes.
    #[test]
    fn a_sample_outside_its_mode_is_a_typed_failure() {
        let sys = System::new(params(0.1, 0.05, 0.0), rectangular_mesh(1.2, 0.8, 0.6)).unwrap();
        let mut model = GearModel::<Torsional>::new(&sys, 0.9).unwrap();
        let opts = Options::default();
        let st = Dop853::<2>::new(Tolerances::DEFAULT, Limits::default()).unwrap();
        let driver = Driver::<2, Torsional, _>::new(&mut model, st, &opts);
        driver.model.mode = Mode::Drive;
        let at = |d: f64| [d, 0.0];
        for (delta, ok) in [(1.0 - 1e-6, false), (1.0 - 1e-14, true), (1.5, true)] {
            let y = at(delta);
            let c = driver.contact(0.3, &y);
            match driver.check_mode(0.3, &c, "a sample", &y) {
                Ok(()) => assert!(ok, "δ = {delta} accepted in drive"),
                Err(Error::Integration { kind, message, .. }) => {
                    assert!(!ok && kind == Failure::ModeMismatch, "δ = {delta}: {message}");
                    assert!(message.contains("a sample in mode Drive"), "{message}");
                }
                Err(e) => panic!("{e}"),
            }
        }
        driver.model.mode = Mode::Separated;
        let y = at(1.0 + 1e-6);
        let c = driver.contact(0.3, &y);
        assert!(driver.check_mode(0.3, &c, "a sample", &y).is_err());
    }
}
