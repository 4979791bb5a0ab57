"""`gd.bifurcation`: sweeps over Ω (or any system parameter) in the Rust core, in parallel.

With continuation (the default) each direction is one continuation chain: every value starts
from the previous value's final state, as in a sweep by hand. By default the chain is computed
in parallel (`speculative=True`): a cheap continuation over the whole grid (COARSE_PERIODS per
value, no record) gives every segment (a function of the grid only) its start on the branch a
continuation follows; the segments then run at once from those starts; every seam is checked
by continuing from the previous segment's final state into the segment's first value, and a
segment is kept only if that lands on the attractor its speculative start found (periodic: the
same period and Poincaré set; aperiodic: the same class, share of time separated and region of
the section, `same_attractor`), else it is recomputed from the true state — serial only where the
attractors change. Where chaos coexists with a periodic orbit the chain's own history decides
which one it follows, there as in any serial sweep. `speculative=False` runs the strictly serial
chain, in segments of `segment` values (up and down in parallel). Alternatively
(`chain_length=L`, or no continuation) the values are cut into independent chains of L values
that run in parallel (rayon), each warmed up on the `warmup` values before it — at the price of
restarts at the chain boundaries where attractors coexist. The layout depends only on the
inputs, so results are bit-identical with any number of threads. Lyapunov exponents of aperiodic
values run in the core as tasks of their own, taken up by whichever thread is free. An
interrupted sweep keeps every finished (verified) chain and `resume=True` continues it.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import time
import warnings
import zipfile
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from geardyn import _core
from geardyn.io import DATASET_MODULES, preload
from geardyn.options import (
    CLASSIFICATION,
    DEFAULT_METHOD,
    EVENT_KINDS,
    FAILURE_NAMES,
    MOTION_NAMES,
    SETTLED_NAMES,
    SIGNAL_COLUMNS,
    Run,
    check_omega,
    check_omegas,
    motion_name,
    plain,
    section_unit,
    solver,
)
from geardyn.outdir import atomic, fingerprint, in_use_error, write_text
from geardyn.simulate import initial_state_of, signal_si
from geardyn.system import STATE_NAMES, GearBearingSystem

DIRECTIONS = ("up", "down")
SECTIONS = ("stroboscopic", "contact_loss")
MOTION_FLAGS = ", ".join(f"{c}: {n}" for c, n in sorted(MOTION_NAMES.items())) + ", n>=1: P-n"
SETTLED_FLAGS = ", ".join(f"{c}: {n}" for c, n in sorted(SETTLED_NAMES.items()))


def _points(system: GearBearingSystem, omega, parameter, stiffness):
    """(systems, omegas, parameter name, parameter values) of the sweep, validated."""
    if stiffness is not None:
        system = system.with_(stiffness=stiffness)
    if parameter is None:
        values = check_omegas(omega)
        return [system] * values.size, values, "omega", values
    name, values = parameter
    if not isinstance(name, str) or name not in GearBearingSystem.model_fields or name == "pair":
        raise ValueError(f"parameter name must be a field of GearBearingSystem, got {name!r}")
    values = list(values)
    if not values:
        raise ValueError("parameter values must not be empty")
    if omega is None or np.ndim(omega) != 0:
        raise ValueError("a parameter sweep needs one scalar omega")
    omega = check_omega(float(omega))
    systems = [system.with_(**{name: v}) for v in values]  # each validated: errors name the field
    return systems, np.full(len(values), omega), name, np.asarray(values)


def _fingerprint(systems, omegas, options) -> str:
    distinct = {id(s): s for s in systems}.values()
    return fingerprint(*(s.model_dump_json() for s in distinct), np.asarray(omegas, dtype=float), options)


def bifurcation(
    system: GearBearingSystem,
    omega=None,
    *,
    parameter: tuple[str, Sequence] | None = None,
    transient: int = CLASSIFICATION["transient"],
    record: int = CLASSIFICATION["record"],
    section: str = "stroboscopic",
    direction: str = "up",
    continuation: bool = True,
    stiffness: str | None = None,
    method: str = DEFAULT_METHOD,
    rtol: float | None = None,
    atol: float | None = None,
    lyapunov_periods: int = CLASSIFICATION["lyapunov_periods"],
    chain_length: int | None = None,
    segment: int | None = None,
    warmup: int = 8,
    speculative: bool = True,
    threads: int | None = None,
    initial_state=None,
    strobe_phase: float = 0.0,
    max_period: int = 64,
    progress: Callable[[int, int], None] | None = None,
    checkpoint: str | Path | None = None,
    resume: bool = False,
    overwrite: bool = False,
    signal: bool = False,
    attrs: dict[str, str] | None = None,
):
    """Bifurcation diagram over `omega` (array) or `parameter=(name, values)` at one Ω.

    Returns an xarray.Dataset (direction × value × sample): the Poincaré points (δ, δ̇ and the
    state), per value the disengagement and back-side ratios, impact rate, motion class and
    period (P-n from the stroboscopic section with a tolerance of 1e3·rtol relative to the
    attractor; aperiodic values get the largest Lyapunov exponent over `lyapunov_periods`
    periods: chaotic above 5e-3 per mesh period, quasi-periodic within ±5e-3, else and
    without an exponent "aperiodic"), whether each value was settled (`settled`,
    `settled_note`: the two halves of its record agree), failures (`failure`, `error`) and
    the solver statistics. `progress(done, total)` is called after every batch of chains;
    with `checkpoint` (a folder), finished chains are written there as they complete, with the
    partial dataset `partial.nc`, and `resume=True` continues an interrupted sweep from it. A
    checkpoint belongs to one sweep (its inputs' fingerprint, in every file): a folder holding
    one is never reused by other inputs, nor silently by a fresh run of the same inputs;
    `overwrite=True` discards it first. When the sweep is done its checkpoint is marked
    complete (`resume=True` then returns it without computing) and its partial dataset is the
    dataset returned. With `signal`, the core also accumulates per value the time statistics
    of δ and the mesh force over the record (exact moments of the dense output, no samples
    stored): the variables `delta_mean`, `delta_mean_square_dev` (about `delta_centre` =
    b + W/k̄), `delta_min`, `delta_max` and `mesh_force_max` (see geardyn.frequency for what they
    become). `attrs` are recorded in the dataset (and its checkpoint's) beside its provenance,
    e.g. the configuration it was made from (geardyn.io.config_attrs); they are not inputs.
    """
    if not isinstance(system, GearBearingSystem):
        raise TypeError(f"system must be a GearBearingSystem, got {type(system).__name__}")
    if section not in SECTIONS:
        raise ValueError(f"section must be one of {SECTIONS}, got {section!r}")
    if direction not in ("up", "down", "both"):
        raise ValueError(f"direction must be 'up', 'down' or 'both', got {direction!r}")
    for name, v, lo in (
        ("transient", transient, 0),
        ("record", record, 4),
        ("chain_length", 1 if chain_length is None else chain_length, 1),
        ("segment", 1 if segment is None else segment, 1),
        ("warmup", warmup, 0),
        ("lyapunov_periods", lyapunov_periods, 0),
        ("max_period", max_period, 1),
    ):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < lo:
            raise ValueError(f"{name} must be an integer ≥ {lo}, got {v!r}")
    threads = (os.cpu_count() or 1) if threads is None else threads
    if not isinstance(threads, int) or threads < 1:
        raise ValueError(f"threads must be a positive integer, got {threads!r}")
    systems, omegas, pname, pvalues = _points(system, omega, parameter, stiffness)
    # "up" is increasing parameter, "down" decreasing, whatever order the values came in
    if np.issubdtype(np.asarray(pvalues).dtype, np.number):
        order = np.argsort(pvalues, kind="stable")
        systems, omegas, pvalues = [systems[i] for i in order], omegas[order], np.asarray(pvalues)[order]
    y0 = initial_state_of(systems[0], initial_state)
    # one unbroken chain per direction, run in segments (see the module docstring)
    chained = bool(continuation) and chain_length is None
    speculative = chained and bool(speculative)
    if chain_length is None:
        chain_length = (segment or _segment_length(len(omegas), speculative)) if chained else 64
    run = Run(
        solver=solver(method, rtol, atol),
        transient=int(transient),
        periods=int(record),
        strobe_phase=float(strobe_phase),
        signal=bool(signal),
    )
    core_options = _core.Sweep(
        run=run,
        # one set of options for every point: the slowest of the systems' decays (the strictest)
        classify=_core.Classify(
            period_tol=_core.Classify.for_rtol(run.solver.rtol).period_tol,
            max_period=int(max_period),
            decay_rate=min(s.decay_rate for s in systems),  # cached per system
        ),
        section=section,
        continuation=bool(continuation),
        chain_length=int(chain_length),
        warmup=int(warmup),
        lyapunov_periods=int(lyapunov_periods),
        threads=threads,
    )
    options = {**plain(core_options), "unbroken": chained, "speculative": speculative}
    if speculative:
        options["coarse_periods"] = COARSE_PERIODS
    directions = ["up", "down"] if direction == "both" else [direction]
    key = _fingerprint(systems, omegas, {**options, "y0": y0.tolist(), "directions": directions})
    n = len(omegas)
    n_chains = math.ceil(n / chain_length)
    done = _open_checkpoint(checkpoint, key, directions, resume, overwrite)
    cores = {id(s): s.core for s in systems}
    models = [cores[id(s)] for s in systems]
    total = n_chains * len(directions)
    t0 = time.perf_counter()

    def partial():
        return _dataset(done, systems, omegas, pname, pvalues, n, options).assign_attrs(attrs or {})

    work = _Work(models, omegas, y0, directions, n, n_chains, done, checkpoint, key, progress, total, partial)
    preload(DATASET_MODULES)  # imported while the core computes, not after it
    try:
        if speculative:
            coarse = _core.Sweep(
                run=Run(
                    solver=run.solver, transient=COARSE_PERIODS, periods=1, strobe_phase=float(strobe_phase)
                ),
                section=section,
                chain_length=n,
                warmup=0,
                threads=threads,
            )
            _run_speculative(work, (core_options, coarse))
            directions = []  # done
        elif chained:
            _run_unbroken(work, core_options)
            directions = []  # done
        batch = 4 * threads  # chains per core call: progress and checkpoints between calls, a barrier each
        for d, (m_d, w_d) in _ordered(models, omegas, directions, n).items():
            todo = [c for c in range(n_chains) if c not in done[d]]
            for k in range(0, len(todo), batch):
                group = todo[k : k + batch]
                # contiguous runs of chains: one core call each
                for c0, c1 in _runs(group):
                    raw = _core.sweep_points(m_d, w_d, y0.tolist(), core_options.with_(chains=(c0, c1)))
                    _split_chains(raw, range(c0, c1), chain_length, n, done[d])
                work.saved()
    except KeyboardInterrupt:  # the chains finished so far, and their dataset, are kept
        if checkpoint is not None:
            # the chains (what resume reads) are on disk already; the dataset is a convenience,
            # and the interrupt may have broken a half-done import it needs: then it stays as
            # last written, and the interrupt, not that failure, is what the caller sees
            with contextlib.suppress(Exception):
                _save_checkpoint(Path(checkpoint), key, done, partial)
        raise
    ds = partial()
    ds.attrs["wall_time_s"] = time.perf_counter() - t0
    ds.attrs["threads"] = threads
    if checkpoint is not None:
        _save_checkpoint(Path(checkpoint), key, done, lambda: ds)
    _finish_checkpoint(checkpoint, key)
    return ds


@dataclass
class _Work:
    """What every way of running a sweep's chains shares: the points (`models`, `omegas`, each
    direction's in sweep order from `lists`), the start `y0`, the finished chains `done` per
    direction, and where they go (the checkpoint folder and its fingerprint `key`, the
    `progress` callback over `total` chains, the partial `dataset`)."""

    models: list
    omegas: np.ndarray
    y0: np.ndarray
    directions: list[str]
    n: int
    n_chains: int
    done: dict
    checkpoint: str | Path | None
    key: str
    progress: Callable[[int, int], None] | None
    total: int
    dataset: Callable[[], Any]
    #: When the partial dataset was last written (time.monotonic()).
    dataset_written: float = -math.inf
    #: The chains last reported done (`report`).
    shown: int = 0

    def lists(self) -> dict:
        return _ordered(self.models, self.omegas, self.directions, self.n)

    def saved(self, with_dataset: bool = True) -> None:
        """Checkpoint the finished chains (and the partial dataset, at most every PARTIAL_EVERY_S),
        report progress."""
        if self.checkpoint is not None:
            now = time.monotonic()
            due = with_dataset and now - self.dataset_written >= PARTIAL_EVERY_S
            _save_checkpoint(Path(self.checkpoint), self.key, self.done, self.dataset if due else None)
            if due:
                self.dataset_written = now
        self.report(sum(len(v) for v in self.done.values()))

    def report(self, done: int) -> None:
        """Progress: `done` of the total chains, never backwards (an estimate made during a
        core call can run ahead of the chains verified after it)."""
        if self.progress is not None and (done > self.shown or done == self.total):
            self.shown = done
            self.progress(done, self.total)


def _run_unbroken(work: _Work, options) -> None:
    """Each direction one chain with continuation, cut into segments: per core call, segment k
    of every direction (one chain each, started from the state where segment k − 1 ended)."""
    seg, lists, done = options.chain_length, work.lists(), work.done
    state = {d: work.y0.tolist() for d in work.directions}
    for k in range(work.n_chains):
        todo = {d: state[d] for d in work.directions if k not in done[d]}
        if todo:
            _segment_from(lists, work.y0, options, k, seg, work.n, todo, done)
        for d in work.directions:  # the next segment starts from the last final state (y0 after a failure)
            state[d] = _end(done[d][k], work.y0)
        work.saved(with_dataset=bool(todo))


#: Segments a speculative sweep is cut into (at least SEGMENT_MIN values each): enough for
#: every core to have work, few enough that warm-ups and seam checks stay a small overhead.
SEGMENTS, SEGMENT_MIN, SEGMENT_SERIAL = 16, 32, 16


def _segment_length(n: int, speculative: bool) -> int:
    """Values per segment: a function of the grid only (results never depend on threads)."""
    return max(SEGMENT_MIN, math.ceil(n / SEGMENTS)) if speculative else SEGMENT_SERIAL


def _value(chain: dict, i: int) -> dict:
    """The i-th value of a chain dict (negative i from the end)."""
    return {k: v[i] for k, v in chain.items() if k in CHAIN_KEYS}


def same_attractor(a: dict, b: dict, tol: float) -> bool:
    """Whether two runs at one parameter value are on the same attractor. Periodic: the same
    period and the same section points (order-free, within the classification tolerance).
    Aperiodic: the same class, the same share of time separated (within 0.03), and each run's
    section points inside the other's region (its bounding box, widened by 5 % of its extent, for
    at least 95 % of the points): coexisting chaotic attractors occupy different regions of the
    section, one attractor's records overlap. Unresolved or failed runs are never the same."""
    from geardyn.analysis import same_section_set

    ca, cb = int(a["motion_code"]), int(b["motion_code"])
    if ca != cb or ca == 0 or a["error"] or b["error"]:
        return False
    pa = a["section"][: int(a["section_count"])][:, :SECTION_COLUMNS]
    pb = b["section"][: int(b["section_count"])][:, :SECTION_COLUMNS]
    if ca > 0:
        return same_section_set(pa[-ca:], pb[-cb:], tol)
    if abs(float(a["disengagement_ratio"]) - float(b["disengagement_ratio"])) > 0.03:
        return False

    def inside(p, q) -> bool:
        lo, hi = q.min(axis=0), q.max(axis=0)
        pad = 0.05 * (hi - lo)
        return np.mean(np.all((p >= lo - pad) & (p <= hi + pad), axis=1)) >= 0.95

    return len(pa) > 0 and len(pb) > 0 and inside(pa, pb) and inside(pb, pa)


#: Section columns compared by `same_attractor`: δ and δ′ (the state follows from them on the section).
SECTION_COLUMNS = 2


def _run_speculative(work: _Work, options) -> None:
    """Each direction one continuation chain, computed in parallel: every segment starts
    speculatively (from the coarse continuation's state before it), and each seam is checked by
    continuing from the previous segment's final state to the segment's first value, all in one
    core call (`_core.speculative_points`: a segment starts as soon as the coarse chain reaches
    it, a seam as soon as the segment before it ends, so no core waits for a phase to end); a
    segment whose speculative start lands on another attractor than the true continuation is
    recomputed from the true state (serial only where attractors really change). Only verified
    segments are checkpointed. `options`: (the sweep's, the coarse chain's)."""
    options, coarse = options
    seg, tol = options.chain_length, options.classify.period_tol
    lists, done, y0, n = work.lists(), work.done, work.y0, work.n
    directions, n_segments = work.directions, work.n_chains
    todo = {d: [k for k in range(n_segments) if k not in done[d]] for d in directions}
    spec: dict[str, dict[int, dict]] = {d: {} for d in directions}
    checks: dict[tuple[str, int], dict] = {}
    lines = [d for d in directions if todo[d]]  # (a completed checkpoint is only read)
    if lines:  # phases 1 and 2 in one core call: every segment not yet verified, and its seam
        got = _core.speculative_points(
            [lists[d][0] for d in lines],
            [lists[d][1] for d in lines],
            y0.tolist(),
            options,
            coarse,
            [[_end(done[d][k], y0) if k in done[d] else None for k in range(n_segments)] for d in lines],
            progress=_values_progress(work, {d: todo[d] for d in lines}, seg),
        )
        for d, (values, seams) in zip(lines, got, strict=True):
            _split_chains(values, todo[d], seg, n, spec[d])
            checks.update({(d, k): _value(seams, j) for j, k in enumerate(k for k in todo[d] if k > 0)})

    def final(d: str, k: int) -> list:
        return _end(done[d][k], y0)

    def seam_runs(seams: list[tuple[str, int]], start_of) -> dict:
        """The true continuation into the first value of each (direction, segment): one call."""
        if not seams:
            return {}
        m, w, starts = [], [], []
        for d, k in seams:
            m.append(lists[d][0][k * seg])
            w.append(lists[d][1][k * seg])
            starts.append(start_of(d, k))
        raw = _core.sweep_points(m, w, y0.tolist(), options.with_(chain_length=1), initial_states=starts)
        return {s: _value(raw, j) for j, s in enumerate(seams)}

    for k in range(n_segments):
        redo = []
        for d in directions:
            if k in done[d]:
                continue
            if k == 0 or same_attractor(_value(spec[d][k], 0), checks[(d, k)], tol):
                done[d][k] = spec[d][k]
            else:
                redo.append(d)
        if redo:  # recompute from the true state (and the next seam's check is from it, below)
            _segment_from(lists, y0, options, k, seg, n, {d: final(d, k - 1) for d in redo}, done)
            if k + 1 < n_segments:  # the next seams start from the recomputed ends
                checks.update(
                    seam_runs(
                        [(d, k + 1) for d in redo if k + 1 not in done[d]], lambda d, kk: final(d, kk - 1)
                    )
                )
        work.saved(with_dataset=bool(redo))  # the partial dataset only after a recomputation took time


def _values_progress(work: _Work, todo: dict, seg: int) -> Callable[[int], None] | None:
    """The core's count of finished values (segment points and seam checks) during a
    speculative call, reported as the share of the chains to do (`work.progress` counts
    chains; the chains become final only when their seams are verified, after the call)."""
    if work.progress is None:
        return None
    before = sum(len(v) for v in work.done.values())
    chains = sum(len(ks) for ks in todo.values())
    values = sum(min(seg, work.n - k * seg) + (k > 0) for ks in todo.values() for k in ks)
    # (at most one chain short of the end: the last is done when its seam is verified)
    return lambda count: work.report(before + (chains * min(count, values)) // values - (count >= values))


#: Mesh periods per value of the coarse continuation that starts the segments of a speculative
#: sweep: each value begins next to the previous value's attractor, so a short run follows the
#: branch (a start from rest inside a band of coexisting attractors could land on either); it
#: is only a guess, the seams decide.
COARSE_PERIODS = 25


def _ordered(models: list, omegas: np.ndarray, directions, n: int) -> dict:
    """direction → (its models, its Ω values) in sweep order (down: decreasing)."""
    orders = {d: (np.arange(n) if d == "up" else np.arange(n)[::-1]) for d in directions}
    return {d: ([models[i] for i in orders[d]], omegas[orders[d]].tolist()) for d in directions}


def _segment_from(lists: dict, y0: np.ndarray, options, k: int, seg: int, n: int, starts: dict, into: dict):
    """Segment k of each direction in `starts` (direction → its initial state), continued from
    there in one core call (one chain per direction), into `into[direction]`."""
    a, b = k * seg, min((k + 1) * seg, n)
    raw = _core.sweep_points(
        [m for d in starts for m in lists[d][0][a:b]],
        [w for d in starts for w in lists[d][1][a:b]],
        y0.tolist(),
        options.with_(chain_length=b - a),
        initial_states=list(starts.values()),
    )
    for j, d in enumerate(starts):
        part = {key_: v[j * (b - a) : (j + 1) * (b - a)] for key_, v in raw.items() if key_ in CHAIN_KEYS}
        _split_chains(part, [k], seg, n, into[d])


def _usable(state, y0: np.ndarray) -> list:
    """A state to start from: the given one when finite, else the initial state."""
    state = np.asarray(state)
    return (state if np.isfinite(state).all() else y0).tolist()


def _end(chain: dict, y0: np.ndarray) -> list:
    """A chain's last final state (the initial state after a failure, as a serial chain does)."""
    return _usable(chain["final_state"][-1], y0)


def _runs(chains: list[int]) -> list[tuple[int, int]]:
    runs: list[tuple[int, int]] = []
    for c in sorted(chains):
        if runs and runs[-1][1] == c:
            runs[-1] = (runs[-1][0], c + 1)
        else:
            runs.append((c, c + 1))
    return runs


def _split_chains(raw: dict, chains: Iterable[int], length: int, n: int, into: dict) -> None:
    """Cut a core result covering `chains` (their values one chain after the other) into
    per-chain dicts of arrays."""
    offset = 0
    for c in chains:
        size = min((c + 1) * length, n) - c * length
        sl = slice(offset, offset + size)
        into[c] = {k: raw[k][sl] for k in CHAIN_KEYS if k not in TEXT_KEYS}
        for k in TEXT_KEYS:
            into[c][k] = [e or "" for e in raw[k][sl]]
        offset += size


def _assemble(chains: dict[int, dict], n: int, length: int, width: int, n_state: int, rows: int) -> dict:
    """Per-direction arrays in sweep order; values of chains not (yet) computed are NaN/0."""
    out = {
        "section": np.full((n, rows, width), np.nan),
        "section_count": np.zeros(n, dtype=np.int64),
        "motion_code": np.zeros(n, dtype=np.int32),
        "event_counts": np.zeros((n, 4), dtype=np.int64),
        "final_state": np.full((n, n_state), np.nan),
        "settled": np.full(n, -1, dtype=np.int8),
        "failure": np.zeros(n, dtype=np.uint8),
        "signal": np.full((n, len(SIGNAL_COLUMNS)), np.nan),
        **{k: [""] * n for k in TEXT_KEYS},
    }
    for k in ("disengagement_ratio", "back_side_ratio", "impacts_per_period", "line_fraction", "lyapunov"):
        out[k] = np.full(n, np.nan)
    for k in ("steps", "rejected", "rhs_evals"):
        out[k] = np.zeros(n, dtype=np.int64)
    for c, ch in chains.items():
        a = c * length
        b = min(a + length, n)
        for k in out:
            if k == "section":
                out[k][a:b, : ch[k].shape[1]] = ch[k]
            elif k in TEXT_KEYS:
                out[k][a:b] = list(ch[k])
            else:
                out[k][a:b] = ch[k]
    return out


def _dataset(done, systems, omegas, pname, pvalues, n, options):
    """The sweep's dataset from its finished chains; `systems` those of the values (the first
    gives the scales and the provenance)."""
    import xarray as xr

    from geardyn.io import provenance

    system = systems[0]
    names = STATE_NAMES[system.form]
    width = 2 + len(names)
    bc, wn = system.scale_length, system.natural_frequency
    per_dir = {}
    rows = max((c["section"].shape[1] for chains in done.values() for c in chains.values()), default=0)
    for d, chains in done.items():
        arrays = _assemble(chains, n, options["chain_length"], width, len(names), rows)
        if d == "down":  # back to increasing parameter order
            arrays = {k: (v[::-1] if isinstance(v, np.ndarray) else v[::-1]) for k, v in arrays.items()}
        per_dir[d] = arrays
    dirs = list(per_dir)

    def stack(k):
        return np.stack([per_dir[d][k] for d in dirs])

    sec = stack("section")
    codes = stack("motion_code")
    # a P-n of a stroboscopic section counts section periods: revolutions when the teeth differ
    units = np.array(
        [
            section_unit(options["run"]["strobe_every"] or s.revolution_period, s.revolution_period)
            if options["section"] == "stroboscopic"
            else ""
            for s in systems
        ]
    )
    dims = ("direction", "value")
    data = {
        "section_delta": (
            dims + ("sample",),
            sec[..., 0] * bc,
            {"units": "m", "long_name": "δ on the section"},
        ),
        "section_delta_dot": (dims + ("sample",), sec[..., 1] * bc * wn, {"units": "m/s"}),
        "section_state": (
            dims + ("sample", "state"),
            sec[..., 2:],
            {"units": "1", "long_name": "state over b_c (τ-derivatives) on the section"},
        ),
        "section_count": (dims, stack("section_count")),
        "disengagement_ratio": (dims, stack("disengagement_ratio"), {"units": "1"}),
        "back_side_ratio": (dims, stack("back_side_ratio"), {"units": "1"}),
        "impacts_per_period": (dims, stack("impacts_per_period"), {"units": "1/mesh period"}),
        "lyapunov": (
            dims,
            stack("lyapunov"),
            {"units": "1/mesh period", "long_name": "largest Lyapunov exponent (two-trajectory)"},
        ),
        "line_fraction": (dims, stack("line_fraction"), {"units": "1"}),
        "motion_code": (dims, codes, {"flag_meanings": MOTION_FLAGS}),
        "motion": (dims, np.vectorize(motion_name, otypes=[object])(codes, units[None, :]).astype(str)),
        "settled": (
            dims,
            stack("settled"),
            {"flag_meanings": SETTLED_FLAGS},
        ),
        "settled_note": (dims, np.array([per_dir[d]["settled_note"] for d in dirs], dtype=str)),
        "failure": (
            dims,
            stack("failure"),
            {"flag_meanings": ", ".join(f"{i}: {n}" for i, n in enumerate(FAILURE_NAMES))},
        ),
        "period": (dims, np.where(codes > 0, codes, 0)),
        "event_counts": (dims + ("event_kind",), stack("event_counts")),
        "final_state": (dims + ("state",), stack("final_state")),
        "steps": (dims, stack("steps")),
        "rejected": (dims, stack("rejected")),
        "rhs_evals": (dims, stack("rhs_evals")),
        "error": (dims, np.array([per_dir[d]["error"] for d in dirs], dtype=str)),
    }
    coords = {
        "direction": dirs,
        "value": np.arange(n),
        "state": names,
        "event_kind": list(EVENT_KINDS),
        "omega": ("value", np.asarray(omegas)),
    }
    if pname != "omega":
        coords[pname] = ("value", np.asarray(pvalues))
    if options["run"]["signal"]:
        data.update(_signal_variables(stack("signal"), dims, bc, system.mean_stiffness * bc))
    ds = xr.Dataset(data, coords=coords)
    ds = ds.swap_dims({"value": pname}).drop_vars("value")
    ds.attrs.update(provenance(system, **{k: v for k, v in options.items()}))
    ds.attrs.update(
        {
            "parameter": pname,
            "section": options["section"],
            "stiffness_model": system.stiffness,
            "stiffness_scale_N_per_m": system.mean_stiffness,
            "stiffness_scale": system.stiffness_scale_source,
            "rpm_per_omega": float(system.rpm(1.0)),
            "half_backlash_m": system.half_backlash,
            "revolution_period": system.revolution_period,  # of the first value
            "completed_chains": json.dumps({d: sorted(c) for d, c in done.items()}),
        }
    )
    return ds


#: Units and names of the SI signal statistics of a sweep value (see `simulate.signal_si`).
SIGNAL_ATTRS = {
    "delta_centre": {"units": "m", "long_name": "b + W/k̄: the moments' centre"},
    "delta_mean": {"units": "m", "long_name": "mean of δ"},
    "delta_mean_square_dev": {"units": "m2", "long_name": "time mean of (δ − delta_centre)²"},
    "delta_min": {"units": "m"},
    "delta_max": {"units": "m"},
    "mesh_force_max": {"units": "N", "long_name": "largest mesh force"},
}


def _signal_variables(raw: np.ndarray, dims, length: float, force: float) -> dict:
    """The dataset variables of the core's signal columns, in SI."""
    return {k: (dims, v, SIGNAL_ATTRS[k]) for k, v in signal_si(raw, length, force).items()}


CHAIN_KEYS = (
    "section",
    "section_count",
    "motion_code",
    "event_counts",
    "final_state",
    "disengagement_ratio",
    "back_side_ratio",
    "impacts_per_period",
    "line_fraction",
    "lyapunov",
    "steps",
    "rejected",
    "rhs_evals",
    "settled",
    "settled_note",
    "failure",
    "error",
    "signal",
)
TEXT_KEYS = ("error", "settled_note")


_STORED = "stored"  # a chain dict's flag: its file in the checkpoint is this run's, verified


def _open_checkpoint(checkpoint, key: str, directions: list[str], resume: bool, overwrite: bool) -> dict:
    """Claim the checkpoint folder for the sweep `key`; the chains it may reuse (on resume).

    A folder holding another sweep's checkpoint is refused (unless `overwrite`, which clears
    it), as is one of the same sweep without `resume`: neither silent reuse nor silent loss."""
    done: dict[str, dict[int, dict]] = {d: {} for d in directions}
    if checkpoint is None:
        if resume:
            raise ValueError("resume=True needs the checkpoint folder of the interrupted sweep")
        return done
    if resume and overwrite:
        raise ValueError("resume=True continues a checkpoint and overwrite=True discards it: give one")
    folder = Path(checkpoint)
    held = _manifest(folder)
    if held is not None and overwrite:
        _clear_checkpoint(folder)
    elif held is not None:
        same = held.get("fingerprint") == key
        if not same or not resume:
            raise in_use_error(
                folder, "sweep checkpoint", same=same, complete=bool(held.get("complete")), resume=resume
            )
        done = _load_chains(folder, key, directions)
    _write_manifest(folder, key, complete=False)
    return done


def _finish_checkpoint(checkpoint, key: str) -> None:
    if checkpoint is not None:
        _write_manifest(Path(checkpoint), key, complete=True)


def _write_manifest(folder: Path, key: str, complete: bool) -> None:
    write_text(folder / "manifest.json", json.dumps({"fingerprint": key, "complete": complete}))


_CHAIN_FILE = re.compile(rf"({'|'.join(DIRECTIONS)})_(\d+)\.npz")  # direction_chain.npz


def _chain_files(folder: Path) -> list[tuple[str, int, Path]]:
    """(direction, chain, file) of the chain files in `folder`."""
    found = ((_CHAIN_FILE.fullmatch(f.name), f) for f in sorted(folder.glob("*.npz")))
    return [(m[1], int(m[2]), f) for m, f in found if m]


def _manifest(folder: Path) -> dict | None:
    """The manifest of the checkpoint in `folder`; None if it holds none. Chain files without a
    readable manifest are a checkpoint of unknown inputs: {} (refused but for overwrite)."""
    f = folder / "manifest.json"
    if f.is_file():
        try:
            held = json.loads(f.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            return {}
        return held if isinstance(held, dict) else {}
    return {} if _chain_files(folder) or (folder / PARTIAL_DATASET).exists() else None


def _clear_checkpoint(folder: Path) -> None:
    """Remove a checkpoint's files (and only those: the folder may hold the user's own)."""
    for f in (*(f for _, _, f in _chain_files(folder)), folder / PARTIAL_DATASET, folder / "manifest.json"):
        f.unlink(missing_ok=True)


#: A checkpoint's partial dataset: what the sweep has finished, in one NetCDF file.
PARTIAL_DATASET = "partial.nc"
#: Seconds between rewrites of a checkpoint's partial dataset (`partial.nc`): the chains are
#: written as they finish (what resume needs); the dataset, a whole NetCDF file, is rewritten at
#: most this often, and always when the sweep ends or is interrupted.
PARTIAL_EVERY_S = 5.0


def _save_checkpoint(folder: Path, key: str, done: dict, dataset=None) -> None:
    """Every finished chain as it came from the core (exact), stamped with the sweep's
    fingerprint, plus the partial dataset `dataset()` unless None (`_Work.saved` throttles it)."""
    from geardyn.io import write_netcdf

    for d, chains in done.items():
        for c, ch in chains.items():
            if ch.get(_STORED):
                continue
            arrays = {k: np.asarray(ch[k], dtype=str if k in TEXT_KEYS else None) for k in CHAIN_KEYS}
            with atomic(folder / f"{d}_{c:05d}.npz") as tmp:
                np.savez(tmp, fingerprint=np.array(key), **arrays)
            ch[_STORED] = True
    if dataset is not None:
        write_netcdf(dataset(), folder / PARTIAL_DATASET)


def _load_chains(folder: Path, key: str, directions: list[str]) -> dict:
    """The chains in `folder`, each verified: another sweep's file is refused, a damaged one is
    removed (with a warning) so that its chain is recomputed."""
    done: dict[str, dict[int, dict]] = {d: {} for d in directions}
    for d, c, f in _chain_files(folder):
        if d not in done:
            continue
        ch = _read_chain(f, key)
        if ch is None:
            warnings.warn(f"{f} is damaged (unreadable): its chain is recomputed", stacklevel=4)
            f.unlink()
        else:
            done[d][c] = ch
    return done


def _read_chain(f: Path, key: str) -> dict | None:
    """One chain file, if it decodes (None if not) and belongs to the sweep `key`."""
    try:
        with np.load(f) as z:
            owner = str(z["fingerprint"]) if "fingerprint" in z.files else "none"
            if owner == key:
                ch = {k: z[k] for k in CHAIN_KEYS}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return None
    if owner != key:
        raise ValueError(
            f"{f} belongs to another sweep (fingerprint {owner}, this sweep {key}): "
            "overwrite=True (--overwrite) discards the checkpoint"
        )
    for k in TEXT_KEYS:
        ch[k] = [str(e) for e in ch[k]]
    ch[_STORED] = True
    return ch
