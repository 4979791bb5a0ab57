//! Parameter sweeps (bifurcation diagrams) in parallel over independent chains.
//!
//! The points (system, Ω) are cut into chains of `chain_length` consecutive points, in the
//! order given (a down sweep passes them reversed). Chains run in parallel (rayon, a pool of
//! `threads`); within a chain, with continuation, each point starts from the previous point's
//! final state, and the chain is first warmed up on the `warmup` points before its start so
//! that its first point is reached by continuation too. The chain layout depends only on the
//! inputs, never on the thread count: results are bit-identical with any number of threads.

use super::classify::{section_scale, ClassifyOptions, Motion};
use super::lyapunov::largest;
use super::settle::{assess, Record, Settled};
use crate::error::{Error, Result};
use crate::model::simulate::{simulate, Batch, EventKind, Options, Signal, N_OBS};
use crate::model::tangent::Tangent1;
use crate::model::{Form, GearModel, System};
use crate::ode::{OdeSystem, Stats};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, OnceLock};

/// Which Poincaré section a sweep keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Section {
    /// At the strobe phase, once every `sim.strobe_every` mesh periods (by default once per
    /// revolution of the mesh: every period when the teeth are alike).
    Stroboscopic,
    /// At every loss of drive-side contact (the paper's Eq. 24).
    ContactLoss,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepOptions {
    /// transient, periods (recorded), strobe phase, method, budgets.
    pub sim: Options,
    pub section: Section,
    pub continuation: bool,
    pub chain_length: usize,
    pub warmup: usize,
    /// Periods of the Lyapunov estimate (saltation-corrected tangent flow, after a burn-in of
    /// a quarter as many periods) for aperiodic points (0: none).
    pub lyapunov_periods: u64,
    pub classify: ClassifyOptions,
    /// Cap on contact-loss section points per value.
    pub max_section_points: usize,
    pub threads: usize,
    /// Run only the chains with indices in this range (all: None); lets a caller checkpoint
    /// between batches of chains without changing the layout.
    pub chains: Option<(usize, usize)>,
}

/// Where each chain starts: all from one state (warmed up when continuing, and continued from it
/// after a failed point), or each from its own state (a caller continuing chains across calls; no
/// warm-up), continued from the second state after a failed point.
#[derive(Debug, Clone, Copy)]
pub enum Starts<'a, const N: usize> {
    All(&'a [f64; N]),
    PerChain(&'a [[f64; N]], &'a [f64; N]),
}

impl SweepOptions {
    pub fn validate(&self) -> Result<()> {
        self.sim.validate()?;
        if self.chain_length == 0 {
            return Err(Error::invalid("chain_length", "must be ≥ 1"));
        }
        if self.threads == 0 || self.threads > 1024 {
            return Err(Error::invalid("threads", format!("must be in [1, 1024], got {}", self.threads)));
        }
        Ok(())
    }
}

/// Section columns: δ, δ', then the state.
pub const SECTION_LEAD: usize = 2;

/// The section rows a record is classified on: δ, δ' and the form's reduced coordinates
/// ([`Form::reduce`]) of each point, from its observables (rows of N_OBS) and states (rows of N).
pub fn classified_rows<const N: usize, F: Form<N>>(obs: &[f64], states: &[f64]) -> Vec<f64> {
    lead_rows::<N>(obs, states, SECTION_LEAD + F::REDUCED, F::reduce)
}

/// Rows of δ, δ' and what `push` appends for each state.
fn lead_rows<const N: usize>(
    obs: &[f64],
    states: &[f64],
    width: usize,
    push: impl Fn(&[f64; N], &mut Vec<f64>),
) -> Vec<f64> {
    let mut rows = Vec::with_capacity(states.len() / N * width);
    for (o, y) in obs.chunks_exact(N_OBS).zip(states.chunks_exact(N)) {
        rows.extend_from_slice(&o[..SECTION_LEAD]);
        push(y.try_into().expect("state rows of N"), &mut rows);
    }
    rows
}

/// The result at one point of the sweep.
#[derive(Debug, Clone)]
pub struct SweepValue {
    /// Rows of (δ, δ', state…) on the chosen section.
    pub section: Vec<f64>,
    pub disengagement_ratio: f64,
    pub back_side_ratio: f64,
    pub impacts_per_period: f64,
    pub event_counts: [u64; 4],
    pub motion: Motion,
    pub line_fraction: f64,
    pub lyapunov: f64,
    /// Whether the record was on its attractor (see `analysis::settle`).
    pub settled: Settled,
    /// Statistics of δ and the mesh force (with `sim.signal`): RMS, peak-to-peak, peak force.
    pub signal: Option<Signal>,
    pub stats: Stats,
    pub final_state: Vec<f64>,
    pub error: Option<String>,
    /// `Failure` code of a failed integration (0: none).
    pub failure: u8,
}

/// Errors that end a whole sweep rather than one point of it.
fn is_fatal(e: &Error) -> bool {
    matches!(e, Error::Interrupted | Error::OutOfMemory { .. })
}

fn failed<const N: usize>(e: &Error) -> SweepValue {
    SweepValue {
        section: Vec::new(),
        disengagement_ratio: f64::NAN,
        back_side_ratio: f64::NAN,
        impacts_per_period: f64::NAN,
        event_counts: [0; 4],
        motion: Motion::Unresolved,
        line_fraction: f64::NAN,
        lyapunov: f64::NAN,
        settled: Settled::Unknown("the integration failed".into()),
        signal: None,
        stats: Stats::default(),
        final_state: vec![f64::NAN; N],
        error: Some(e.to_string()),
        failure: e.failure_code(),
    }
}

/// One point: integrate, cut the section, classify (Lyapunov exponent if aperiodic).
pub fn sweep_point<const N: usize, const M: usize, F: Form<N>>(
    system: &System,
    omega: f64,
    y0: &[f64; N],
    opts: &SweepOptions,
) -> Result<SweepValue>
where
    Tangent1<F>: Form<M>,
    for<'a> GearModel<'a, F>: OdeSystem<N>,
    for<'a> GearModel<'a, Tangent1<F>>: OdeSystem<M>,
{
    let mut p = trajectory_point::<N, F>(system, omega, y0, opts)?;
    add_lyapunov::<N, M, F>(&mut p, system, omega, opts)?;
    Ok(p.value)
}

/// A point whose trajectory is done, with the stroboscopic rows its classification needs.
struct Point {
    value: SweepValue,
    strobe: Vec<f64>,
    batches: Vec<Batch>,
    record: Record,
}

impl Point {
    /// A point whose integration failed.
    fn failed<const N: usize>(e: &Error) -> Self {
        let record = Record { period: f64::NAN, transient: 0 };
        Point { value: failed::<N>(e), strobe: Vec::new(), batches: Vec::new(), record }
    }

    fn needs_lyapunov(&self, opts: &SweepOptions) -> bool {
        opts.lyapunov_periods > 0 && !matches!(self.value.motion, Motion::Periodic(_) | Motion::Unresolved)
    }

    /// Class and settledness from the stroboscopic rows, with the exponent when known.
    fn assess<const N: usize, F: Form<N>>(&mut self, lyapunov: Option<f64>, opts: &ClassifyOptions) {
        let width = SECTION_LEAD + F::REDUCED;
        let (motion, line_fraction, settled) =
            assess(&self.strobe, width, &self.batches, lyapunov, opts, Some(self.record));
        self.value.motion = motion;
        self.value.line_fraction = line_fraction;
        self.value.settled = settled;
    }
}

/// Integrate, cut the section and classify without the Lyapunov exponent.
fn trajectory_point<const N: usize, F: Form<N>>(
    system: &System,
    omega: f64,
    y0: &[f64; N],
    opts: &SweepOptions,
) -> Result<Point>
where
    for<'a> GearModel<'a, F>: OdeSystem<N>,
{
    let mut model = GearModel::<F>::new(system, omega)?;
    let sim = Options {
        samples_per_period: 0,
        record_events: opts.section == Section::ContactLoss,
        energy: false,
        ..opts.sim
    };
    let out = simulate(&mut model, y0, &sim)?;
    let width = SECTION_LEAD + N;
    let strobe = classified_rows::<N, F>(&out.strobe_obs, &out.strobe_state);
    let section = match opts.section {
        Section::Stroboscopic => {
            lead_rows::<N>(&out.strobe_obs, &out.strobe_state, width, |y, rows| rows.extend_from_slice(y))
        }
        Section::ContactLoss => {
            let mut rows = Vec::new();
            for (e, &kind) in out.event_kind.iter().enumerate() {
                if kind == EventKind::ContactLoss as u8 {
                    if rows.len() / width >= opts.max_section_points {
                        break;
                    }
                    rows.extend_from_slice(&out.event_obs[e * N_OBS..e * N_OBS + SECTION_LEAD]);
                    rows.extend_from_slice(&out.event_state[e * N..(e + 1) * N]);
                }
            }
            rows
        }
    };
    let periods = opts.sim.periods as f64;
    let c = out.event_counts;
    let value = SweepValue {
        section,
        disengagement_ratio: out.disengagement_ratio(),
        back_side_ratio: out.back_side_ratio(),
        impacts_per_period: (c[EventKind::DriveImpact as usize] + c[EventKind::BackImpact as usize]) as f64
            / periods,
        event_counts: c,
        motion: Motion::Unresolved,
        line_fraction: f64::NAN,
        lyapunov: f64::NAN,
        settled: Settled::Unknown(String::new()),
        signal: out.signal,
        stats: out.stats,
        final_state: out.final_state,
        error: None,
        failure: 0,
    };
    // a run that goes on from where an earlier one of the same trajectory stopped (start_period
    // periods in) has been moving that long before its own transient: the settledness checks
    // count it
    let record = Record { period: model.period(), transient: opts.sim.start_period + opts.sim.transient };
    let mut p = Point { value, strobe, batches: out.batches, record };
    p.assess::<N, F>(None, &opts.classify);
    Ok(p)
}

/// For an aperiodic point: the largest Lyapunov exponent from its final state (saltation-
/// corrected tangent flow after a burn-in), and the classification that uses it.
fn add_lyapunov<const N: usize, const M: usize, F: Form<N>>(
    p: &mut Point,
    system: &System,
    omega: f64,
    opts: &SweepOptions,
) -> Result<()>
where
    Tangent1<F>: Form<M>,
    for<'a> GearModel<'a, Tangent1<F>>: OdeSystem<M>,
{
    if !p.needs_lyapunov(opts) {
        return Ok(());
    }
    let final_state: [f64; N] = p.value.final_state.as_slice().try_into().expect("state length");
    let start = opts.sim.start_period + opts.sim.transient + opts.sim.periods;
    let lyapunov = largest::<N, M, F>(system, omega, &final_state, start, opts.lyapunov_periods, &opts.sim)?;
    p.value.lyapunov = lyapunov;
    p.assess::<N, F>(Some(lyapunov), &opts.classify);
    Ok(())
}

/// What the tasks of one sweep call share: its options, one slot per value, and the error that
/// ends the call (an interrupt or a failed allocation: every chain stops at its next point).
/// Every value lands in its own slot: scheduling cannot change any result.
struct Tasks<'a> {
    opts: &'a SweepOptions,
    /// Boxed: a slot waiting for its value is a pointer, not a whole value (a sweep of 10⁶
    /// values held 0.6 GB of empty slots from its start, and an interrupt waited on their drop).
    slots: Vec<OnceLock<Box<SweepValue>>>,
    fatal: OnceLock<Error>,
    /// Values finished so far, for a caller that reports progress while the call runs.
    done: Option<&'a AtomicUsize>,
}

impl<'a> Tasks<'a> {
    fn new(opts: &'a SweepOptions, slots: usize, done: Option<&'a AtomicUsize>) -> Self {
        let slots = (0..slots).map(|_| OnceLock::new()).collect();
        Tasks { opts, slots, fatal: OnceLock::new(), done }
    }

    fn put(&self, slot: usize, v: SweepValue) {
        self.slots[slot].set(Box::new(v)).expect("each point computed once");
        if let Some(done) = self.done {
            done.fetch_add(1, Ordering::Relaxed);
        }
    }

    fn stop(&self, e: Error) {
        let _ = self.fatal.set(e);
    }

    fn stopped(&self) -> bool {
        self.fatal.get().is_some()
    }

    /// The value of every slot (None: never computed), or the error that ended the call.
    fn finish(self) -> Result<Vec<Option<Box<SweepValue>>>> {
        match self.fatal.into_inner() {
            Some(e) => Err(e),
            None => Ok(self.slots.into_iter().map(OnceLock::into_inner).collect()),
        }
    }

    /// A point of slot `slot` whose trajectory is done: into its slot, or, when it needs its
    /// Lyapunov exponent (and `lyapunov`), spawned as a task of its own that computes it first.
    /// The exponent starts from the point's final state and feeds nothing back into the chain,
    /// so threads whose chains have finished take these tasks over instead of idling. A failed
    /// exponent marks the value but keeps its trajectory (the chain went on from its final state).
    fn finish_point<'s, const N: usize, const M: usize, F: Form<N>>(
        &'s self,
        scope: &rayon::Scope<'s>,
        slot: usize,
        mut p: Point,
        sys: &'s System,
        omega: f64,
        lyapunov: bool,
    ) where
        Tangent1<F>: Form<M>,
        for<'m> GearModel<'m, Tangent1<F>>: OdeSystem<M>,
    {
        if !(lyapunov && p.needs_lyapunov(self.opts)) {
            return self.put(slot, p.value);
        }
        scope.spawn(move |_| {
            match add_lyapunov::<N, M, F>(&mut p, sys, omega, self.opts) {
                Err(e) if is_fatal(&e) => return self.stop(e),
                Err(e) => {
                    p.value.error = Some(format!("Lyapunov exponent: {e}"));
                    p.value.failure = e.failure_code();
                    p.value.motion = Motion::Unresolved;
                }
                Ok(()) => {}
            }
            self.put(slot, p.value);
        });
    }

    /// One chain: the points in order, their values into the slots from `slot`, the first from
    /// `start` and each next one (with continuation; else each) from the previous final state,
    /// from `reset` after a failed point (see `finish_point` for the Lyapunov exponents).
    /// Returns the state the chain would go on from (None if the call was stopped).
    fn chain<'s, const N: usize, const M: usize, F: Form<N>>(
        &'s self,
        scope: &rayon::Scope<'s>,
        points: &'s [(&'s System, f64)],
        slot: usize,
        start: [f64; N],
        reset: [f64; N],
    ) -> Option<[f64; N]>
    where
        Tangent1<F>: Form<M>,
        for<'m> GearModel<'m, F>: OdeSystem<N>,
        for<'m> GearModel<'m, Tangent1<F>>: OdeSystem<M>,
    {
        let mut state = start;
        for (i, &(sys, omega)) in points.iter().enumerate() {
            if self.stopped() {
                return None;
            }
            let from = if self.opts.continuation { state } else { start };
            match step::<N, F>(sys, omega, &from, &reset, self.opts) {
                Ok((p, next)) => {
                    state = next;
                    self.finish_point::<N, M, F>(scope, slot + i, p, sys, omega, true);
                }
                Err(e) => {
                    self.stop(e);
                    return None;
                }
            }
        }
        Some(state)
    }
}

/// One value of a chain from `state`: its point (a failed value when the integration failed) and
/// the state the chain goes on from (its final state, or `reset` after a failure). Err: an error
/// that ends the whole sweep (an interrupt, a failed allocation).
fn step<const N: usize, F: Form<N>>(
    sys: &System,
    omega: f64,
    state: &[f64; N],
    reset: &[f64; N],
    opts: &SweepOptions,
) -> Result<(Point, [f64; N])>
where
    for<'a> GearModel<'a, F>: OdeSystem<N>,
{
    match trajectory_point::<N, F>(sys, omega, state, opts) {
        Ok(p) => {
            let next = p.value.final_state.as_slice().try_into().expect("state length");
            Ok((p, next))
        }
        Err(e) if is_fatal(&e) => Err(e),
        Err(e) => Ok((Point::failed::<N>(&e), *reset)),
    }
}

fn pool(threads: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::invalid("threads", e.to_string()))
}

/// Sweep the points (system, Ω); returns one value per point, in order.
pub fn sweep<const N: usize, const M: usize, F: Form<N>>(
    points: &[(&System, f64)],
    starts: Starts<'_, N>,
    opts: &SweepOptions,
) -> Result<Vec<SweepValue>>
where
    Tangent1<F>: Form<M>,
    for<'a> GearModel<'a, F>: OdeSystem<N>,
    for<'a> GearModel<'a, Tangent1<F>>: OdeSystem<M>,
{
    opts.validate()?;
    let n = points.len();
    let all: Vec<(usize, usize)> =
        (0..n).step_by(opts.chain_length).map(|a| (a, (a + opts.chain_length).min(n))).collect();
    let chains = match opts.chains {
        None => &all[..],
        Some((c0, c1)) if c0 < c1 && c1 <= all.len() => &all[c0..c1],
        Some((c0, c1)) => {
            return Err(Error::invalid(
                "chains",
                format!("[{c0}, {c1}) is not within the {} chains", all.len()),
            ))
        }
    };
    if let Starts::PerChain(s, _) = starts {
        if s.len() != chains.len() {
            return Err(Error::invalid(
                "initial_states",
                format!("need one state per chain ({}), got {}", chains.len(), s.len()),
            ));
        }
    }
    let first = chains.first().map_or(0, |c| c.0);
    let tasks = Tasks::new(opts, chains.last().map_or(0, |c| c.1) - first, None);
    pool(opts.threads)?.install(|| {
        rayon::scope(|scope| {
            let tasks = &tasks;
            let run_chain = |k: usize, (a, b): (usize, usize)| {
                let (y0, reset, warm) = match starts {
                    Starts::All(y) => (y, y, true),
                    Starts::PerChain(s, reset) => (&s[k], reset, false),
                };
                let mut state = *y0;
                if opts.continuation && a > 0 && warm {
                    for &(sys, omega) in &points[a.saturating_sub(opts.warmup)..a] {
                        match trajectory_point::<N, F>(sys, omega, &state, opts) {
                            Ok(p) => state.copy_from_slice(&p.value.final_state),
                            Err(e) if is_fatal(&e) => return tasks.stop(e),
                            Err(_) => {}
                        }
                    }
                }
                tasks.chain::<N, M, F>(scope, &points[a..b], a - first, state, *reset);
            };
            chains.par_iter().enumerate().for_each(|(k, &c)| run_chain(k, c));
        })
    });
    Ok(tasks.finish()?.into_iter().map(|v| *v.expect("every point computed")).collect())
}

/// One line of a speculative continuation sweep (see `speculative`): its points in sweep order,
/// cut into segments beginning at `segments` (strictly increasing, the first 0), the state the
/// line starts from, per segment the final state of a segment already verified (kept, not
/// computed again: the next segment continues from there) or None for a segment to compute, and
/// the first point whose Lyapunov exponent is wanted (the points before it only lead the chain in).
#[derive(Debug, Clone, Copy)]
pub struct Line<'a, const N: usize> {
    pub points: &'a [(&'a System, f64)],
    pub segments: &'a [usize],
    pub kept: &'a [Option<[f64; N]>],
    pub start: [f64; N],
    pub lyapunov_from: usize,
}

impl<const N: usize> Line<'_, N> {
    fn validate(&self) -> Result<()> {
        let n = self.points.len();
        let cut = self.segments.first() == Some(&0)
            && self.segments.windows(2).all(|w| w[0] < w[1])
            && self.segments.last().is_some_and(|&s| s < n);
        if !cut {
            return Err(Error::invalid(
                "segments",
                format!(
                    "must start at 0 and increase strictly below the {n} points, got {:?}",
                    self.segments
                ),
            ));
        }
        if self.kept.len() != self.segments.len() {
            return Err(Error::invalid(
                "kept",
                format!("need one entry per segment ({}), got {}", self.segments.len(), self.kept.len()),
            ));
        }
        if !self.start.iter().all(|v| v.is_finite()) {
            return Err(Error::invalid("start", "must be finite"));
        }
        Ok(())
    }

    /// The points [a, b) of segment k.
    fn range(&self, k: usize) -> (usize, usize) {
        (self.segments[k], self.segments.get(k + 1).copied().unwrap_or(self.points.len()))
    }
}

/// A state to start from: the given one when finite, else `fallback`.
fn usable<const N: usize>(state: &[f64; N], fallback: &[f64; N]) -> [f64; N] {
    if state.iter().all(|v| v.is_finite()) {
        *state
    } else {
        *fallback
    }
}

/// What `speculative` computed for one line, per segment not kept, in segment order.
#[derive(Debug, Clone)]
pub struct Speculated {
    /// The values of the segments, one segment after the other.
    pub values: Vec<SweepValue>,
    /// Whether the segment was speculated (started from the coarse continuation).
    pub speculated: Vec<bool>,
    /// How many of its first values the true continuation computed: 1 when the speculation was
    /// confirmed at its first value, the segment's length when it never was (or it was not
    /// speculated); the values after those are the speculation's, confirmed.
    pub continued: Vec<usize>,
}

/// Whether two values at one point lie on the same periodic orbit: both periodic with the same
/// period n, and each of the last n points of either section (the classified rows) within
/// tol·scale of a point of the other in every coordinate, order-free (scale: the union's extent
/// floored by its magnitude, as in the period test). Aperiodic values never do: two trajectories
/// on one chaotic attractor part at once, and where a chaotic transient ends depends on the
/// trajectory, so agreeing there says nothing about the values that follow.
fn same_orbit(a: &Point, b: &Point, tol: f64, width: usize) -> bool {
    let (Motion::Periodic(n), Motion::Periodic(m)) = (a.value.motion, b.value.motion) else {
        return false;
    };
    if n != m || tol < 0.0 || a.value.error.is_some() || b.value.error.is_some() {
        return false;
    }
    let n = n as usize;
    let (ra, rb) = (a.strobe.len() / width, b.strobe.len() / width);
    if ra < n || rb < n {
        return false;
    }
    let (pa, pb) = (&a.strobe[(ra - n) * width..], &b.strobe[(rb - n) * width..]);
    let union: Vec<f64> = pa.iter().chain(pb).copied().collect();
    let scale = section_scale(&union, width);
    let close =
        |x: &[f64], y: &[f64]| x.iter().zip(y).zip(&scale).all(|((u, v), s)| (u - v).abs() <= tol * s);
    let covered =
        |p: &[f64], q: &[f64]| p.chunks_exact(width).all(|x| q.chunks_exact(width).any(|y| close(x, y)));
    covered(pa, pb) && covered(pb, pa)
}

/// The shared state of one line of `speculative`, per segment.
struct LineState<const N: usize> {
    /// Whether it is speculated, once decided (`Speculation::decide`).
    speculated: Vec<OnceLock<bool>>,
    /// The coarse chain's state at its start, once the coarse chain is there.
    coarse_start: Vec<OnceLock<[f64; N]>>,
    /// What its speculation still waits for: the coarse chain's state, the decision.
    unguessed: Vec<AtomicUsize>,
    /// Its speculative values, once computed (taken by its true continuation).
    guess: Vec<Mutex<Option<Vec<Point>>>>,
    /// What its true continuation still waits for: the previous segment's end, its speculation
    /// (computed, or decided against).
    pending: Vec<AtomicUsize>,
    /// The state the chain goes on from after it (the next segment's true start).
    ends: Vec<OnceLock<[f64; N]>>,
    /// How many of its values the true continuation computed.
    continued: Vec<OnceLock<usize>>,
}

impl<const N: usize> LineState<N> {
    fn new(line: &Line<'_, N>) -> Self {
        let segments = line.segments.len();
        let guessable = |k: usize| k > 0 && line.kept[k].is_none();
        let waits = |k: usize| usize::from(k > 0 && line.kept[k - 1].is_none()) + usize::from(guessable(k));
        LineState {
            speculated: onces(segments),
            coarse_start: onces(segments),
            unguessed: (0..segments).map(|_| AtomicUsize::new(2)).collect(),
            guess: (0..segments).map(|_| Mutex::new(None)).collect(),
            pending: (0..segments).map(|k| AtomicUsize::new(waits(k))).collect(),
            ends: onces(segments),
            continued: onces(segments),
        }
    }
}

fn onces<T>(n: usize) -> Vec<OnceLock<T>> {
    (0..n).map(|_| OnceLock::new()).collect()
}

/// A continuation chain per line, computed in parallel and equal to the serial chain: the line is
/// cut into segments; a cheap continuation over it (`coarse`: one chain from the line's start)
/// gives every later segment a speculative start, the (usable) state of the coarse chain before
/// it, and the segment is speculated from there once that state is known and the chain is worth
/// guessing: segment k ≥ 2 only if the true chain ended segment k − 2 on a periodic value (in an
/// aperiodic stretch no speculation could be confirmed, and it would only keep a core from the
/// true chain and the exponents), segment 1 always. The true chain
/// then runs segment by segment: from the end of the previous segment (the line's start for the
/// first, a kept segment's given end) it continues into the segment value by value, until a value
/// lands on the same periodic orbit as the speculation's at that point (`same_orbit`, tolerance
/// `seam_tol`, negative: never); from there on the speculative values are taken (and their
/// Lyapunov exponents computed, only now that they are final), and the segment's end is the
/// speculation's. A speculation never confirmed leaves the true chain to compute the whole
/// segment: serial where attractors are aperiodic or differ, in parallel where they agree. A
/// failed point restarts the chain from `reset`, in the true chain and the speculation alike.
/// With `coarse` None nothing is speculated: the serial chain, its exponents in parallel. Every
/// value depends only on the inputs: results are bit-identical with any number of threads.
/// `done` counts the final values as they are known, for progress reports while the call runs.
pub fn speculative<const N: usize, const M: usize, F: Form<N>>(
    lines: &[Line<'_, N>],
    reset: &[f64; N],
    opts: &SweepOptions,
    coarse: Option<&SweepOptions>,
    seam_tol: f64,
    done: &AtomicUsize,
) -> Result<Vec<Speculated>>
where
    Tangent1<F>: Form<M>,
    for<'a> GearModel<'a, F>: OdeSystem<N>,
    for<'a> GearModel<'a, Tangent1<F>>: OdeSystem<M>,
{
    opts.validate()?;
    if let Some(c) = coarse {
        c.validate()?;
    }
    lines.iter().try_for_each(Line::validate)?;
    let mut bases = Vec::with_capacity(lines.len());
    let mut slots = 0;
    for line in lines {
        bases.push(slots);
        slots += line.points.len();
    }
    let tasks = Tasks::new(opts, slots, Some(done));
    let states: Vec<LineState<N>> = lines.iter().map(LineState::new).collect();
    pool(opts.threads)?.install(|| {
        rayon::scope(|scope| {
            for ((line, state), &base) in lines.iter().zip(&states).zip(&bases) {
                let job =
                    Speculation { tasks: &tasks, line: *line, state, base, reset: *reset, tol: seam_tol };
                job.spawn::<M, F>(scope, coarse);
            }
        })
    });
    let mut slots = tasks.finish()?;
    let mut out = Vec::with_capacity(lines.len());
    for ((line, state), &base) in lines.iter().zip(&states).zip(&bases) {
        let mut got = Speculated { values: Vec::new(), speculated: Vec::new(), continued: Vec::new() };
        for k in (0..line.segments.len()).filter(|&k| line.kept[k].is_none()) {
            let (a, b) = line.range(k);
            got.values.extend(
                slots[base + a..base + b].iter_mut().map(|s| *s.take().expect("every point computed")),
            );
            got.speculated.push(state.speculated[k].get().copied().unwrap_or(false));
            got.continued.push(*state.continued[k].get().expect("every segment continued"));
        }
        out.push(got);
    }
    Ok(out)
}

/// The tasks of one line of `speculative`.
#[derive(Clone, Copy)]
struct Speculation<'s, const N: usize> {
    tasks: &'s Tasks<'s>,
    line: Line<'s, N>,
    state: &'s LineState<N>,
    /// The slot of the line's first value.
    base: usize,
    reset: [f64; N],
    tol: f64,
}

impl<'s, const N: usize> Speculation<'s, N> {
    /// Spawn what can start now: the coarse chain (if a segment may be speculated), the decisions
    /// known at once, and the true continuation of every segment that waits for nothing.
    fn spawn<const M: usize, F: Form<N>>(self, scope: &rayon::Scope<'s>, coarse: Option<&'s SweepOptions>)
    where
        Tangent1<F>: Form<M>,
        for<'a> GearModel<'a, F>: OdeSystem<N>,
        for<'a> GearModel<'a, Tangent1<F>>: OdeSystem<M>,
    {
        let segments = self.line.segments.len();
        let kept = |k: usize| self.line.kept[k].is_some();
        let last = (1..segments).rev().find(|&k| !kept(k));
        match (coarse, last) {
            (Some(coarse), Some(last)) => scope.spawn(move |scope| self.coarse::<M, F>(scope, coarse, last)),
            _ => (1..segments).filter(|&k| !kept(k)).for_each(|k| self.decide::<M, F>(scope, k, false)),
        }
        if coarse.is_some() {
            // segment 1, and those after a kept segment, have no true chain before them to go by
            for k in (1..segments).filter(|&k| !kept(k) && (k == 1 || kept(k - 2))) {
                self.decide::<M, F>(scope, k, true);
            }
        }
        if !kept(0) {
            // (every later segment waits for its speculation or the decision against it)
            scope.spawn(move |scope| self.continue_into::<M, F>(scope, 0));
        }
    }

    /// One dependency of segment k's true continuation is met; the last one spawns it.
    fn release<const M: usize, F: Form<N>>(self, scope: &rayon::Scope<'s>, k: usize)
    where
        Tangent1<F>: Form<M>,
        for<'a> GearModel<'a, F>: OdeSystem<N>,
        for<'a> GearModel<'a, Tangent1<F>>: OdeSystem<M>,
    {
        if self.state.pending[k].fetch_sub(1, Ordering::AcqRel) == 1 {
            scope.spawn(move |scope| self.continue_into::<M, F>(scope, k));
        }
    }

    /// Whether segment k is speculated: if not, its true continuation waits for nothing more;
    /// if so, the speculation starts once the coarse chain's state is known too.
    fn decide<const M: usize, F: Form<N>>(self, scope: &rayon::Scope<'s>, k: usize, yes: bool)
    where
        Tangent1<F>: Form<M>,
        for<'a> GearModel<'a, F>: OdeSystem<N>,
        for<'a> GearModel<'a, Tangent1<F>>: OdeSystem<M>,
    {
        if k >= self.line.segments.len()
            || self.line.kept[k].is_some()
            || self.state.speculated[k].set(yes).is_err()
        {
            return;
        }
        if yes {
            self.unguess::<M, F>(scope, k);
        } else {
            self.release::<M, F>(scope, k);
        }
    }

    /// One dependency of segment k's speculation is met (the coarse state, a decision for it);
    /// the last one starts it if it was decided for.
    fn unguess<const M: usize, F: Form<N>>(self, scope: &rayon::Scope<'s>, k: usize)
    where
        Tangent1<F>: Form<M>,
        for<'a> GearModel<'a, F>: OdeSystem<N>,
        for<'a> GearModel<'a, Tangent1<F>>: OdeSystem<M>,
    {
        if self.state.unguessed[k].fetch_sub(1, Ordering::AcqRel) == 1
            && self.state.speculated[k].get() == Some(&true)
        {
            let start = *self.state.coarse_start[k].get().expect("the coarse chain was there");
            scope.spawn(move |scope| self.speculate::<M, F>(scope, k, start));
        }
    }

    /// Where segment k's true continuation starts: the line's start, or the previous segment's end.
    fn start_of(&self, k: usize) -> [f64; N] {
        match k {
            0 => self.line.start,
            _ => self.line.kept[k - 1]
                .or_else(|| self.state.ends[k - 1].get().copied())
                .expect("the previous segment has ended"),
        }
    }

    /// The coarse continuation from the line's start up to the start of segment `last`, passing
    /// every segment its speculative start as it becomes known.
    fn coarse<const M: usize, F: Form<N>>(self, scope: &rayon::Scope<'s>, coarse: &SweepOptions, last: usize)
    where
        Tangent1<F>: Form<M>,
        for<'a> GearModel<'a, F>: OdeSystem<N>,
        for<'a> GearModel<'a, Tangent1<F>>: OdeSystem<M>,
    {
        let (end, _) = self.line.range(last);
        let mut state = self.line.start;
        let mut next = 1;
        for (i, &(sys, omega)) in self.line.points[..end].iter().enumerate() {
            if self.tasks.stopped() {
                return;
            }
            match step::<N, F>(sys, omega, &state, &self.reset, coarse) {
                Ok((_, s)) => state = s,
                Err(e) => return self.tasks.stop(e),
            }
            if self.line.segments.get(next) == Some(&(i + 1)) {
                if self.line.kept[next].is_none() {
                    self.state.coarse_start[next].set(state).expect("one coarse chain");
                    self.unguess::<M, F>(scope, next);
                }
                next += 1;
            }
        }
    }

    /// Segment k speculated from `start` (no Lyapunov exponents: they wait until it is confirmed).
    fn speculate<const M: usize, F: Form<N>>(self, scope: &rayon::Scope<'s>, k: usize, start: [f64; N])
    where
        Tangent1<F>: Form<M>,
        for<'a> GearModel<'a, F>: OdeSystem<N>,
        for<'a> GearModel<'a, Tangent1<F>>: OdeSystem<M>,
    {
        let (a, b) = self.line.range(k);
        let mut state = start;
        let mut points = Vec::with_capacity(b - a);
        for &(sys, omega) in &self.line.points[a..b] {
            if self.tasks.stopped() {
                return;
            }
            match step::<N, F>(sys, omega, &state, &self.reset, self.tasks.opts) {
                Ok((p, s)) => {
                    points.push(p);
                    state = s;
                }
                Err(e) => return self.tasks.stop(e),
            }
        }
        *self.state.guess[k].lock().expect("no task panics") = Some(points);
        self.release::<M, F>(scope, k);
    }

    /// The true chain into segment k, until it lands on the speculation's orbit (then the
    /// speculation's values are taken) or through the whole segment; then the next segment.
    fn continue_into<const M: usize, F: Form<N>>(self, scope: &rayon::Scope<'s>, k: usize)
    where
        Tangent1<F>: Form<M>,
        for<'a> GearModel<'a, F>: OdeSystem<N>,
        for<'a> GearModel<'a, Tangent1<F>>: OdeSystem<M>,
    {
        let (a, b) = self.line.range(k);
        let width = SECTION_LEAD + F::REDUCED;
        let mut guess = self.state.guess[k].lock().expect("no task panics").take();
        let mut state = self.start_of(k);
        let mut continued = b - a;
        let mut periodic = false; // the segment's last value
        for i in a..b {
            if self.tasks.stopped() {
                return;
            }
            let (sys, omega) = self.line.points[i];
            let p = match step::<N, F>(sys, omega, &state, &self.reset, self.tasks.opts) {
                Ok((p, s)) => {
                    state = s;
                    p
                }
                Err(e) => return self.tasks.stop(e),
            };
            let confirmed = guess.as_ref().is_some_and(|g| same_orbit(&p, &g[i - a], self.tol, width));
            periodic = matches!(p.value.motion, Motion::Periodic(_));
            self.final_point::<M, F>(scope, i, p);
            if confirmed {
                continued = i + 1 - a;
                let rest = guess.take().expect("a speculation").into_iter().enumerate().skip(i + 1 - a);
                for (j, q) in rest {
                    let end: &[f64; N] = q.value.final_state.as_slice().try_into().expect("state length");
                    state = usable(end, &self.reset);
                    periodic = matches!(q.value.motion, Motion::Periodic(_));
                    self.final_point::<M, F>(scope, a + j, q);
                }
                break;
            }
        }
        self.decide::<M, F>(scope, k + 2, periodic);
        self.state.continued[k].set(continued).expect("each segment continued once");
        self.state.ends[k].set(state).expect("each segment ends once");
        if k + 1 < self.line.segments.len() && self.line.kept[k + 1].is_none() {
            self.release::<M, F>(scope, k + 1);
        }
    }

    /// Value i of the line is final: into its slot, after its Lyapunov exponent if it needs one.
    fn final_point<const M: usize, F: Form<N>>(self, scope: &rayon::Scope<'s>, i: usize, p: Point)
    where
        Tangent1<F>: Form<M>,
        for<'a> GearModel<'a, F>: OdeSystem<N>,
        for<'a> GearModel<'a, Tangent1<F>>: OdeSystem<M>,
    {
        let (sys, omega) = self.line.points[i];
        self.tasks.finish_point::<N, M, F>(scope, self.base + i, p, sys, omega, i >= self.line.lyapunov_from);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Bearing3, Params};
    use crate::testing::{params, rectangular_mesh, rectangular_system};

    /// The two-phase sweep (trajectories in chains, then the Lyapunov exponents as one flat
    /// parallel list) gives exactly what point-by-point continuation gives; a failed point is
    /// reported and the chain goes on from the initial state.
    #[test]
    fn sweep_equals_point_by_point_continuation() {
        let sys = rectangular_system();
        let points = [(&sys, 0.8), (&sys, 1.3), (&sys, 2000.0), (&sys, 1.3)];
        let opts = SweepOptions {
            sim: Options { transient: 0, periods: 12, ..Options::default() },
            section: Section::Stroboscopic,
            continuation: true,
            chain_length: 8,
            warmup: 0,
            lyapunov_periods: 16,
            classify: ClassifyOptions::default(),
            max_section_points: 64,
            threads: 2,
            chains: None,
        };
        let y0 = [0.0; 6];
        let got = sweep::<6, 12, Bearing3>(&points, Starts::All(&y0), &opts).unwrap();
        let mut state = y0;
        let mut want = Vec::new();
        for &(s, omega) in &points {
            match sweep_point::<6, 12, Bearing3>(s, omega, &state, &opts) {
                Ok(v) => {
                    state.copy_from_slice(&v.final_state);
                    want.push(Some(v));
                }
                Err(_) => {
                    state = y0;
                    want.push(None);
                }
            }
        }
        assert!(got[2].error.as_deref().is_some_and(|e| e.contains("omega")), "{:?}", got[2].error);
        assert!(want[2].is_none() && got[2].final_state.iter().all(|v| v.is_nan()));
        let mut exponents = 0;
        for (g, w) in got.iter().zip(&want) {
            let Some(w) = w else { continue };
            assert_eq!(g.final_state, w.final_state);
            assert_eq!(g.section, w.section);
            assert_eq!(g.motion, w.motion);
            assert_eq!(g.lyapunov.to_bits(), w.lyapunov.to_bits());
            exponents += g.lyapunov.is_finite() as usize;
        }
        assert!(exponents > 0, "no point exercised the Lyapunov phase");
    }

    /// A run continued from where its trajectory stopped (start_period > 0) counts the periods
    /// before it as transient: from the same state, the record is settled with start_period
    /// covering the decay, and not without (the transient of 0 periods is too short).
    #[test]
    fn a_continued_run_counts_its_earlier_periods_as_transient() {
        // heavily loaded, lightly forced: P-1 in contact, reached long before the record
        let sys = System::new(params(0.5, 0.1, 0.05), rectangular_mesh(1.2, 0.8, 0.6456)).unwrap();
        let mut o = SweepOptions {
            sim: Options { transient: 200, periods: 16, ..Options::default() },
            section: Section::Stroboscopic,
            continuation: false,
            chain_length: 1,
            warmup: 0,
            lyapunov_periods: 0,
            classify: ClassifyOptions { decay_rate: 0.05, ..ClassifyOptions::default() },
            max_section_points: 64,
            threads: 1,
            chains: None,
        };
        let first = sweep_point::<6, 12, Bearing3>(&sys, 0.5, &[0.0; 6], &o).unwrap();
        assert_eq!(first.motion, Motion::Periodic(1));
        assert!(matches!(first.settled, Settled::Yes), "{:?}", first.settled);
        o.sim.transient = 0;
        let y: [f64; 6] = first.final_state.as_slice().try_into().unwrap();
        let fresh = sweep_point::<6, 12, Bearing3>(&sys, 0.5, &y, &o).unwrap();
        assert!(matches!(fresh.settled, Settled::No(_) | Settled::Unknown(_)), "{:?}", fresh.settled);
        o.sim.start_period = 216;
        let continued = sweep_point::<6, 12, Bearing3>(&sys, 0.5, &y, &o).unwrap();
        assert!(matches!(continued.settled, Settled::Yes), "{:?}", continued.settled);
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// Two values the same bit for bit (state, section, class, exponent, error).
    fn same(a: &SweepValue, b: &SweepValue) {
        assert_eq!(bits(&a.final_state), bits(&b.final_state));
        assert_eq!(a.section, b.section);
        assert_eq!(a.motion, b.motion);
        assert_eq!(a.lyapunov.to_bits(), b.lyapunov.to_bits());
        assert_eq!(a.error, b.error);
    }

    fn options(threads: usize) -> (SweepOptions, SweepOptions) {
        let opts = SweepOptions {
            sim: Options { transient: 4, periods: 12, ..Options::default() },
            section: Section::Stroboscopic,
            continuation: true,
            chain_length: 2,
            warmup: 0,
            lyapunov_periods: 16,
            classify: ClassifyOptions::default(),
            max_section_points: 64,
            threads,
            chains: None,
        };
        let coarse = SweepOptions {
            sim: Options { transient: 3, periods: 1, ..opts.sim },
            lyapunov_periods: 0,
            ..opts
        };
        (opts, coarse)
    }

    /// One chain over `pts` from `start`, continued from `reset` after a failed point.
    fn serial(
        pts: &[(&System, f64)],
        start: [f64; 6],
        reset: &[f64; 6],
        o: &SweepOptions,
    ) -> Vec<SweepValue> {
        let o = SweepOptions { chain_length: pts.len(), ..*o };
        sweep::<6, 12, Bearing3>(pts, Starts::PerChain(&[start], reset), &o).unwrap()
    }

    /// A speculation never confirmed (seam tolerance negative), or none at all (no coarse
    /// chain), leaves the true chain to compute every segment: the serial chain bit for bit, with
    /// its restart from `reset` after the failed point at Ω = 2000, on 1 and 2 threads; a kept
    /// segment's end is where the next segment continues from; no exponents before
    /// `lyapunov_from`.
    #[test]
    fn unconfirmed_speculation_gives_the_serial_chain() {
        let sys = rectangular_system();
        let omegas = [0.8, 0.9, 1.3, 2000.0, 1.1, 1.3, 0.95];
        let points: Vec<(&System, f64)> = omegas.iter().map(|&w| (&sys, w)).collect();
        let (start, reset) = ([0.01, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0; 6]);
        let segments = [0, 2, 4, 6];
        for threads in [1, 2] {
            let (opts, coarse) = options(threads);
            let want = serial(&points, start, &reset, &opts);
            assert!(want[3].error.is_some() && want.iter().any(|v| v.lyapunov.is_finite()));
            for guess in [Some(&coarse), None] {
                let line =
                    Line { points: &points, segments: &segments, kept: &[None; 4], start, lyapunov_from: 0 };
                let late = Line { lyapunov_from: 5, ..line };
                let done = AtomicUsize::new(0);
                let got =
                    speculative::<6, 12, Bearing3>(&[line, late], &reset, &opts, guess, -1.0, &done).unwrap();
                assert_eq!(done.into_inner(), 2 * omegas.len());
                want.iter().zip(&got[0].values).for_each(|(a, b)| same(a, b));
                assert_eq!(got[0].continued, [2, 2, 2, 1]);
                // segment 1 is always guessed, later ones after a periodic end two segments before
                assert_eq!(got[0].speculated[..2], [false, guess.is_some()]);
                let periodic = |k: usize| matches!(want[2 * k - 3].motion, Motion::Periodic(_));
                for k in 2..4 {
                    assert_eq!(got[0].speculated[k], guess.is_some() && periodic(k), "{k}");
                }
                for (i, (a, b)) in want.iter().zip(&got[1].values).enumerate() {
                    assert_eq!(bits(&a.final_state), bits(&b.final_state));
                    assert!(i >= 5 || b.lyapunov.is_nan(), "no exponent before lyapunov_from");
                }
            }
            // segment 1 kept: segment 2 continues from its given end
            let kept_end = [0.02, 0.0, 0.0, 0.0, 0.0, 0.0];
            let kept = [None, Some(kept_end), None, None];
            let line = Line { points: &points, segments: &segments, kept: &kept, start, lyapunov_from: 0 };
            let got = speculative::<6, 12, Bearing3>(
                &[line],
                &reset,
                &opts,
                Some(&coarse),
                -1.0,
                &AtomicUsize::new(0),
            )
            .unwrap();
            let tail = serial(&points[4..], kept_end, &reset, &opts);
            want[..2].iter().chain(&tail).zip(&got[0].values).for_each(|(a, b)| same(a, b));
        }
    }

    /// Where the speculation lands on the true chain's periodic orbit it is taken from there on:
    /// the same classes as the serial chain, the first values of each confirmed segment from the
    /// true chain, the rest bit for bit the speculation's (each segment run alone from the coarse
    /// chain's state before it), the same bits on 1 and 2 threads.
    #[test]
    fn confirmed_speculation_is_taken_after_the_value_that_confirms_it() {
        // loaded, well damped, a small transmission error: periodic, in contact
        let p = Params { bearing_damping: [0.2, 0.2], ..params(0.5, 0.3, 0.02) };
        let sys = System::new(p, rectangular_mesh(1.1, 0.9, 0.6456)).unwrap();
        let omegas: Vec<f64> = (0..12).map(|i| 0.5 + 0.05 * i as f64).collect();
        let points: Vec<(&System, f64)> = omegas.iter().map(|&w| (&sys, w)).collect();
        let (start, reset) = ([0.0; 6], [0.0; 6]);
        let segments = [0, 4, 8];
        let (opts, coarse) = options(1);
        let opts = SweepOptions { sim: Options { transient: 200, periods: 24, ..opts.sim }, ..opts };
        let want = serial(&points, start, &reset, &opts);
        let ends = serial(&points, start, &reset, &coarse);
        let line = Line { points: &points, segments: &segments, kept: &[None; 3], start, lyapunov_from: 0 };
        let runs: Vec<Speculated> = [1, 2]
            .iter()
            .map(|&threads| {
                let o = SweepOptions { threads, ..opts };
                let tol = o.classify.tol;
                speculative::<6, 12, Bearing3>(&[line], &reset, &o, Some(&coarse), tol, &AtomicUsize::new(0))
                    .unwrap()
                    .remove(0)
            })
            .collect();
        runs[0].values.iter().zip(&runs[1].values).for_each(|(a, b)| same(a, b));
        let got = &runs[0];
        assert!(want.iter().all(|v| matches!(v.motion, Motion::Periodic(_))), "a periodic branch");
        assert_eq!(
            got.values.iter().map(|v| v.motion).collect::<Vec<_>>(),
            want.iter().map(|v| v.motion).collect::<Vec<_>>()
        );
        assert_eq!(got.continued, [4, 1, 1], "confirmed at the first value of each seam");
        for k in 1..3 {
            let (a, b) = (segments[k], segments[k] + 4);
            let start = ends[a - 1].final_state.as_slice().try_into().unwrap();
            let guess = serial(&points[a..b], start, &reset, &opts);
            guess[1..].iter().zip(&got.values[a + 1..b]).for_each(|(x, y)| same(x, y));
        }
        want[..4].iter().zip(&got.values[..4]).for_each(|(x, y)| same(x, y));
    }

    /// A bad layout is refused.
    #[test]
    fn speculative_refuses_a_bad_layout() {
        let sys = rectangular_system();
        let points = [(&sys, 0.9), (&sys, 1.0)];
        let (opts, coarse) = options(1);
        let bad = |segments: &[usize], kept: &[Option<[f64; 6]>]| {
            let line = Line { points: &points, segments, kept, start: [0.0; 6], lyapunov_from: 0 };
            speculative::<6, 12, Bearing3>(
                &[line],
                &[0.0; 6],
                &opts,
                Some(&coarse),
                1e-5,
                &AtomicUsize::new(0),
            )
            .unwrap_err()
            .to_string()
        };
        assert!(bad(&[1], &[None]).contains("segments"));
        assert!(bad(&[0, 2], &[None, None]).contains("segments"));
        assert!(bad(&[0, 1], &[None]).contains("kept"));
    }
}
