"""`gd.bifurcation`: a sweep's inputs checked and its core options set, the chains run the way
they ask for (geardyn.analysis.sweep.runs, .speculative), checkpointed as they finish, and the
dataset returned; the whole method is the package docstring (geardyn.analysis.sweep)."""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

import geardyn._core as _core
from geardyn.analysis.sweep.chains import _lines, _segment_length
from geardyn.analysis.sweep.checkpoint import _bounded, _finish_checkpoint, _open_checkpoint, _save_checkpoint
from geardyn.analysis.sweep.context import RunContext
from geardyn.analysis.sweep.dataset import _dataset
from geardyn.analysis.sweep.runs import _run_independent, _run_unbroken
from geardyn.analysis.sweep.speculative import COARSE_PERIODS, _coarse_options, _run_speculative
from geardyn.analysis.sweep.start import _chain_start, _start_description, _warn_unsettled_starts
from geardyn.engine.options import (
    CLASSIFICATION,
    DEFAULT_METHOD,
    Run,
    check_omega,
    check_omegas,
    plain,
    solver,
)
from geardyn.engine.simulate import initial_state_of
from geardyn.io.datasets import DATASET_MODULES, await_preloads, preload
from geardyn.io.outdir import fingerprint
from geardyn.model.system import GearBearingSystem

SECTIONS = ("stroboscopic", "contact_loss")

#: How long an interrupted sweep waits [s] for the dataset modules' preload before it leaves
#: the partial dataset unwritten (its chains, what --resume reads, are on disk already): Ctrl-C
#: must end a run within a second, and under load those imports take longer.
INTERRUPT_WAIT_S = 0.25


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
    the solver statistics, `restarted` (1: the value's chain went on from the initial state
    after a failed value before it) and `speculative` (1: taken from a speculative segment once
    the true chain landed on its periodic orbit; the package docstring). The attributes say how the
    values were computed: `chain_layout` ("one chain", "verified segments", "independent
    chains" or "independent values"), `chain_start` (where the chain started: led in from below
    the grid by default, docs/model.md §5.10), `seams_recomputed` and `chain_json` (per
    direction). `progress(done, total)` is called after every batch of chains;
    with `checkpoint` (a folder), finished chains are written there as they complete, with the
    partial dataset `partial.nc`, and `resume=True` continues an interrupted sweep from it. A
    checkpoint belongs to one sweep (its inputs' fingerprint, in every file): a folder holding
    one is never reused by other inputs, nor silently by a fresh run of the same inputs;
    `overwrite=True` discards it first. When the sweep is done its checkpoint is marked
    complete (`resume=True` then returns it without computing) and its partial dataset is the
    dataset returned. With `signal`, the core also accumulates per value the time statistics
    of δ and the mesh force over the record (exact moments of the dense output, no samples
    stored): the variables `delta_mean`, `delta_mean_square_dev` (about `delta_centre` =
    b + W/k̄), `delta_min`, `delta_max` and `mesh_force_max` (see geardyn.analysis.frequency for what they
    become). `attrs` are recorded in the dataset (and its checkpoint's) beside its provenance,
    e.g. the configuration it was made from (geardyn.io.datasets.config_attrs); they are not inputs.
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
    # one unbroken chain per line of directions, run in segments (see the package docstring)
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
    given = initial_state is not None
    options = {**plain(core_options), "unbroken": chained, "speculative": speculative}
    if chained:
        options["start"] = "given" if given else "lead-in"
    if speculative:
        options["coarse_periods"] = COARSE_PERIODS
    directions = ["up", "down"] if direction == "both" else [direction]
    lines = _lines(directions, given) if chained else [[d] for d in directions]
    computed = [d for line in lines for d in line]  # a down chain alone continues the up chain
    key = _fingerprint(systems, omegas, {**options, "y0": y0.tolist(), "directions": directions})
    n = len(omegas)
    folder = None if checkpoint is None else Path(checkpoint)
    done = _open_checkpoint(checkpoint, key, computed, resume, overwrite)
    cores = {id(s): s.core for s in systems}
    t0 = time.perf_counter()
    start = _start_description(bool(continuation), chained, given)

    def partial():
        ds = _dataset(
            done,
            systems=systems,
            omegas=omegas,
            pname=pname,
            pvalues=pvalues,
            n=n,
            options=options,
            directions=directions,
            lines=lines,
            start=start,  # as it is when called: the chain start found replaces it
        )
        return ds.assign_attrs(attrs or {})

    work = RunContext(
        models=[cores[id(s)] for s in systems],
        omegas=omegas,
        y0=y0,
        options=core_options,
        coarse=_coarse_options(run, section, n, threads, float(strobe_phase)) if speculative else None,
        directions=computed,
        returned=tuple(directions),
        lines=lines,
        done=done,
        checkpoint=folder,
        key=key,
        progress=progress,
        dataset=partial,
    )
    preload(DATASET_MODULES)  # imported while the core computes, not after it
    try:
        if chained:
            line_start = y0
            if not given:
                line_start, start = _chain_start(work, pname == "omega")
            start = {**start, "state": np.asarray(line_start).tolist()}
            if speculative:
                _run_speculative(work, line_start)
            else:
                _run_unbroken(work, line_start)
        else:
            # chains per core call: progress and checkpoints between calls, a barrier each
            _run_independent(work, batch=4 * threads)
    except KeyboardInterrupt:  # the chains finished so far, and their dataset, are kept
        if folder is not None and _bounded(n, directions):
            # the chains (what resume reads) are on disk already; the dataset is a convenience,
            # and the interrupt may have broken a half-done import it needs: then it stays as
            # last written, and the interrupt, not that failure, is what the caller sees
            # (a preload still importing under load: the dataset is left, not waited for)
            with contextlib.suppress(Exception):
                _save_checkpoint(folder, key, done, partial if await_preloads(INTERRUPT_WAIT_S) else None)
        raise
    ds = partial()
    ds.attrs["wall_time_s"] = time.perf_counter() - t0
    ds.attrs["threads"] = threads
    if folder is not None:
        _save_checkpoint(folder, key, done, lambda: ds)
    _finish_checkpoint(checkpoint, key)
    _warn_unsettled_starts(ds)
    return ds
