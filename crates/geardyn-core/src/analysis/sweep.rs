//! Parameter sweeps (bifurcation diagrams) in parallel over independent chains.
//!
//! The points (system, Ω) are cut into chains of `chain_length` consecutive points, in the
//! order given (a down sweep passes them reversed). Chains run in parallel (rayon, a pool of
//! `threads`); within a chain, with continuation, each point starts from the previous point's
//! final state, and the chain is first warmed up on the `warmup` points before its start so
//! that its first point is reached by continuation too. The chain layout depends only on the
//! inputs, never on the thread count: results are bit-identical with any number of threads.

use super::classify::{ClassifyOptions, Motion};
use super::lyapunov::largest;
use super::settle::{assess, Record, Settled};
use crate::error::{Error, Result};
use crate::model::simulate::{simulate, Batch, EventKind, Options, Signal, N_OBS};
use crate::model::tangent::Tangent1;
use crate::model::{Form, GearModel, System};
use crate::ode::{OdeSystem, Stats};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;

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

/// Where each chain starts: all from one state (warmed up when continuing), or each from its
/// own state (a caller continuing chains across calls; no warm-up).
#[derive(Debug, Clone, Copy)]
pub enum Starts<'a, const N: usize> {
    All(&'a [f64; N]),
    PerChain(&'a [[f64; N]]),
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
    let record = Record { period: model.period(), transient: opts.sim.transient };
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
    slots: Vec<OnceLock<SweepValue>>,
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
        self.slots[slot].set(v).expect("each point computed once");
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
    fn finish(self) -> Result<Vec<Option<SweepValue>>> {
        match self.fatal.into_inner() {
            Some(e) => Err(e),
            None => Ok(self.slots.into_iter().map(OnceLock::into_inner).collect()),
        }
    }

    /// One chain: the points in order, their values into the slots from `slot`, the first from
    /// `start` and each next one (with continuation; else each) from the previous final state,
    /// from `reset` after a failed point. The Lyapunov exponent of an aperiodic point starts
    /// from its final state and feeds nothing back into the chain, so it is spawned as a task of
    /// its own the moment the trajectory is done: threads whose chains have finished take these
    /// tasks over instead of idling. Returns the last point's final state (NaN if it failed;
    /// None if the call was stopped).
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
        let opts = self.opts;
        let mut state = start;
        let mut last = [f64::NAN; N];
        for (i, &(sys, omega)) in points.iter().enumerate() {
            if self.stopped() {
                return None;
            }
            let from = if opts.continuation { state } else { start };
            match trajectory_point::<N, F>(sys, omega, &from, opts) {
                Ok(mut p) => {
                    last.copy_from_slice(&p.value.final_state);
                    if opts.continuation {
                        state = last;
                    }
                    if p.needs_lyapunov(opts) {
                        scope.spawn(move |_| {
                            // A failed exponent marks the value but keeps its trajectory
                            // (the chain went on from its final state).
                            match add_lyapunov::<N, M, F>(&mut p, sys, omega, opts) {
                                Err(e) if is_fatal(&e) => return self.stop(e),
                                Err(e) => {
                                    p.value.error = Some(format!("Lyapunov exponent: {e}"));
                                    p.value.failure = e.failure_code();
                                    p.value.motion = Motion::Unresolved;
                                }
                                Ok(()) => {}
                            }
                            self.put(slot + i, p.value);
                        });
                    } else {
                        self.put(slot + i, p.value);
                    }
                }
                Err(e) if is_fatal(&e) => {
                    self.stop(e);
                    return None;
                }
                Err(e) => {
                    state = reset; // continue the chain from its initial state after a failure
                    last = [f64::NAN; N];
                    self.put(slot + i, failed::<N>(&e));
                }
            }
        }
        Some(last)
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
    if let Starts::PerChain(s) = starts {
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
                let (y0, warm) = match starts {
                    Starts::All(y) => (y, true),
                    Starts::PerChain(s) => (&s[k], false),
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
                tasks.chain::<N, M, F>(scope, &points[a..b], a - first, state, *y0);
            };
            chains.par_iter().enumerate().for_each(|(k, &c)| run_chain(k, c));
        })
    });
    Ok(tasks.finish()?.into_iter().map(|v| v.expect("every point computed")).collect())
}

/// One direction of a speculative continuation sweep (see `speculative`): its points in sweep
/// order, and per segment the final state of a segment already verified (kept, not computed
/// again: the next seam starts there) or None for a segment to compute.
#[derive(Debug, Clone, Copy)]
pub struct Line<'a, const N: usize> {
    pub points: &'a [(&'a System, f64)],
    pub kept: &'a [Option<[f64; N]>],
}

/// What `speculative` computed for one line.
#[derive(Debug, Clone)]
pub struct Speculated {
    /// The values of every segment not kept, segment after segment.
    pub values: Vec<SweepValue>,
    /// Per segment not kept, after the first: its first point continued from the previous
    /// segment's end (the check of its seam), in segment order.
    pub seams: Vec<SweepValue>,
}

/// A state to start from: the given one when finite, else the initial state.
fn usable<const N: usize>(state: &[f64; N], y0: &[f64; N]) -> [f64; N] {
    if state.iter().all(|v| v.is_finite()) {
        *state
    } else {
        *y0
    }
}

/// The speculative parts of a continuation chain per line, cut into segments of
/// `opts.chain_length` points, all in one pool so that no thread waits for another phase: a
/// cheap continuation over the line (`coarse`: one chain from `y0`) gives segment k its start,
/// the (usable) final state of the point before it, and the segment is spawned the moment that
/// state is known (the first starts from `y0` at once); when a segment's chain is done, the
/// check of the next seam (its first point continued from this segment's last final state, or
/// `y0` after a failure) is spawned. Each value is what the same chain run on its own gives:
/// results are bit-identical with any number of threads. Whether a seam holds is the caller's
/// to judge. `done` counts the values (segment points and seam checks) as they finish, for
/// progress reports while the call runs.
pub fn speculative<const N: usize, const M: usize, F: Form<N>>(
    lines: &[Line<'_, N>],
    y0: &[f64; N],
    opts: &SweepOptions,
    coarse: &SweepOptions,
    done: &AtomicUsize,
) -> Result<Vec<Speculated>>
where
    Tangent1<F>: Form<M>,
    for<'a> GearModel<'a, F>: OdeSystem<N>,
    for<'a> GearModel<'a, Tangent1<F>>: OdeSystem<M>,
{
    opts.validate()?;
    coarse.validate()?;
    let seg = opts.chain_length;
    for line in lines {
        let segments = line.points.len().div_ceil(seg);
        if line.kept.len() != segments {
            return Err(Error::invalid(
                "kept",
                format!("need one entry per segment ({segments}), got {}", line.kept.len()),
            ));
        }
    }
    // slots: per line its points, then its seams (one per segment)
    let mut bases = Vec::with_capacity(lines.len());
    let mut slots = 0;
    for line in lines {
        bases.push((slots, slots + line.points.len()));
        slots += line.points.len() + line.kept.len();
    }
    let tasks = Tasks::new(opts, slots, Some(done));
    pool(opts.threads)?.install(|| {
        rayon::scope(|scope| {
            for (line, &(values, seams)) in lines.iter().zip(&bases) {
                let job = Speculation { tasks: &tasks, line: *line, y0: *y0, values, seams };
                job.spawn::<M, F>(scope, coarse);
            }
        })
    });
    let mut slots = tasks.finish()?;
    let mut take = |a: usize, b: usize| -> Vec<SweepValue> {
        slots[a..b].iter_mut().map(|s| s.take().expect("every point computed")).collect()
    };
    let mut out = Vec::with_capacity(lines.len());
    for (line, &(values, seams)) in lines.iter().zip(&bases) {
        let n = line.points.len();
        let todo: Vec<usize> = (0..line.kept.len()).filter(|&k| line.kept[k].is_none()).collect();
        let mut got = Speculated { values: Vec::new(), seams: Vec::new() };
        for &k in &todo {
            got.values.extend(take(values + k * seg, values + ((k + 1) * seg).min(n)));
            if k > 0 {
                got.seams.extend(take(seams + k, seams + k + 1));
            }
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
    y0: [f64; N],
    /// First slot of the line's values and of its seams.
    values: usize,
    seams: usize,
}

impl<'s, const N: usize> Speculation<'s, N> {
    fn todo(&self, k: usize) -> bool {
        self.line.kept.get(k).is_some_and(Option::is_none)
    }

    fn range(&self, k: usize) -> (usize, usize) {
        let seg = self.tasks.opts.chain_length;
        (k * seg, ((k + 1) * seg).min(self.line.points.len()))
    }

    /// Spawn what can start now: the coarse chain (if a later segment needs it), segment 0,
    /// and the seams after kept segments.
    fn spawn<const M: usize, F: Form<N>>(self, scope: &rayon::Scope<'s>, coarse: &'s SweepOptions)
    where
        Tangent1<F>: Form<M>,
        for<'a> GearModel<'a, F>: OdeSystem<N>,
        for<'a> GearModel<'a, Tangent1<F>>: OdeSystem<M>,
    {
        let segments = self.line.kept.len();
        if let Some(last) = (1..segments).rev().find(|&k| self.todo(k)) {
            scope.spawn(move |scope| self.coarse::<M, F>(scope, coarse, last));
        }
        if self.todo(0) {
            scope.spawn(move |scope| self.segment::<M, F>(scope, 0, self.y0));
        }
        for k in 1..segments {
            if let (Some(end), true) = (self.line.kept[k - 1], self.todo(k)) {
                scope.spawn(move |scope| self.seam::<M, F>(scope, k, end));
            }
        }
    }

    /// The coarse continuation from y0 up to the start of segment `last`, spawning every
    /// segment to compute as its start becomes known.
    fn coarse<const M: usize, F: Form<N>>(self, scope: &rayon::Scope<'s>, coarse: &SweepOptions, last: usize)
    where
        Tangent1<F>: Form<M>,
        for<'a> GearModel<'a, F>: OdeSystem<N>,
        for<'a> GearModel<'a, Tangent1<F>>: OdeSystem<M>,
    {
        let (end, _) = self.range(last);
        let mut state = self.y0;
        for (i, &(sys, omega)) in self.line.points[..end].iter().enumerate() {
            if self.tasks.stopped() {
                return;
            }
            match trajectory_point::<N, F>(sys, omega, &state, coarse) {
                Ok(p) => state.copy_from_slice(&p.value.final_state),
                Err(e) if is_fatal(&e) => return self.tasks.stop(e),
                Err(_) => state = self.y0, // as a chain goes on after a failed point
            }
            let k = (i + 1) / self.tasks.opts.chain_length;
            if (i + 1) % self.tasks.opts.chain_length == 0 && self.todo(k) {
                let start = usable(&state, &self.y0);
                scope.spawn(move |scope| self.segment::<M, F>(scope, k, start));
            }
        }
    }

    /// Segment k from `start` (and from it again after a failed point); then the next seam.
    fn segment<const M: usize, F: Form<N>>(self, scope: &rayon::Scope<'s>, k: usize, start: [f64; N])
    where
        Tangent1<F>: Form<M>,
        for<'a> GearModel<'a, F>: OdeSystem<N>,
        for<'a> GearModel<'a, Tangent1<F>>: OdeSystem<M>,
    {
        let (a, b) = self.range(k);
        let points = &self.line.points[a..b];
        if let Some(last) = self.tasks.chain::<N, M, F>(scope, points, self.values + a, start, start) {
            if self.todo(k + 1) {
                let end = usable(&last, &self.y0);
                scope.spawn(move |scope| self.seam::<M, F>(scope, k + 1, end));
            }
        }
    }

    /// The check of seam k: segment k's first point continued from `end` (the true state).
    fn seam<const M: usize, F: Form<N>>(self, scope: &rayon::Scope<'s>, k: usize, end: [f64; N])
    where
        Tangent1<F>: Form<M>,
        for<'a> GearModel<'a, F>: OdeSystem<N>,
        for<'a> GearModel<'a, Tangent1<F>>: OdeSystem<M>,
    {
        let (a, _) = self.range(k);
        self.tasks.chain::<N, M, F>(scope, &self.line.points[a..a + 1], self.seams + k, end, end);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Bearing3;
    use crate::testing::rectangular_system;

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
    /// Two values the same bit for bit (state, section, class, exponent, error).
    fn same(a: &SweepValue, b: &SweepValue) {
        assert_eq!(
            a.final_state.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            b.final_state.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        assert_eq!(a.section, b.section);
        assert_eq!(a.motion, b.motion);
        assert_eq!(a.lyapunov.to_bits(), b.lyapunov.to_bits());
        assert_eq!(a.error, b.error);
    }

    /// The speculative pipeline (coarse chain, segments spawned as their starts are known, seam
    /// checks spawned as segments end) gives exactly what its parts give as separate sweeps: the
    /// coarse chain, each segment from the coarse state before it, each seam from the previous
    /// segment's end (y0 after a failure) or a kept segment's given end; on 1 and 2 threads.
    #[test]
    fn speculative_equals_its_parts_run_one_by_one() {
        let sys = rectangular_system();
        let omegas = [0.8, 0.9, 1.3, 2000.0, 1.1, 1.3, 0.95];
        let points: Vec<(&System, f64)> = omegas.iter().map(|&w| (&sys, w)).collect();
        let opts = SweepOptions {
            sim: Options { transient: 4, periods: 12, ..Options::default() },
            section: Section::Stroboscopic,
            continuation: true,
            chain_length: 2,
            warmup: 0,
            lyapunov_periods: 16,
            classify: ClassifyOptions::default(),
            max_section_points: 64,
            threads: 1,
            chains: None,
        };
        let coarse = SweepOptions {
            sim: Options { transient: 3, periods: 1, ..opts.sim },
            chain_length: points.len(),
            lyapunov_periods: 0,
            ..opts
        };
        let y0 = [0.0; 6];
        let run = |pts: &[(&System, f64)], start: [f64; 6], o: &SweepOptions| {
            let o = SweepOptions { chain_length: pts.len(), ..*o };
            sweep::<6, 12, Bearing3>(pts, Starts::PerChain(&[start]), &o).unwrap()
        };
        let ends = run(&points, y0, &coarse);
        let start = |k: usize| {
            if k == 0 {
                y0
            } else {
                usable(&ends[2 * k - 1].final_state.as_slice().try_into().unwrap(), &y0)
            }
        };
        let segment = |k: usize| run(&points[2 * k..(2 * k + 2).min(7)], start(k), &opts);
        let end =
            |v: &[SweepValue]| usable(&v.last().unwrap().final_state.as_slice().try_into().unwrap(), &y0);
        let kept_end = [0.01, 0.0, 0.0, 0.0, 0.0, 0.0];
        for (kept, threads) in [([None; 4], 1), ([None; 4], 2), ([None, Some(kept_end), None, None], 2)] {
            let line = Line { points: &points, kept: &kept };
            let done = AtomicUsize::new(0);
            let got = speculative::<6, 12, Bearing3>(
                &[line, line],
                &y0,
                &SweepOptions { threads, ..opts },
                &coarse,
                &done,
            )
            .unwrap();
            let todo: Vec<usize> = (0..4).filter(|&k| kept[k].is_none()).collect();
            let want: Vec<SweepValue> = todo.iter().flat_map(|&k| segment(k)).collect();
            let seams: Vec<SweepValue> = todo
                .iter()
                .filter(|&&k| k > 0)
                .flat_map(|&k| {
                    run(&points[2 * k..2 * k + 1], kept[k - 1].unwrap_or_else(|| end(&segment(k - 1))), &opts)
                })
                .collect();
            assert!(want.iter().any(|v| v.lyapunov.is_finite()), "an exponent is computed");
            // every value returned was counted once as it finished (the coarse chain is not)
            assert_eq!(done.into_inner(), 2 * (want.len() + seams.len()));
            for g in &got {
                assert_eq!((g.values.len(), g.seams.len()), (want.len(), seams.len()));
                g.values.iter().zip(&want).chain(g.seams.iter().zip(&seams)).for_each(|(a, b)| same(a, b));
            }
        }
        assert!(ends[3].error.is_some(), "the failure at Ω = 2000 exercises the reset");
    }
}
