"""`gd.basins`: plan the basin map, run its chunks on an executor (threads or a Dask cluster, the
map machinery), match the chunks' attractors, measure each attractor by its own run and return
the dataset."""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Callable, Mapping
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from geardyn.analysis.basins.attractors import Attractor, index_in
from geardyn.analysis.basins.dataset import basin_dataset
from geardyn.analysis.basins.plan import BASIN_DEFAULTS, coarse, default_axis, plan_basins
from geardyn.analysis.basins.points import FAILED, compute_chunk
from geardyn.analysis.basins.store import BasinSink
from geardyn.analysis.intervals import parse_range
from geardyn.analysis.maps import _executor, drive_chunks
from geardyn.analysis.maps.axes import _check_int
from geardyn.engine.options import MAX_PERIOD
from geardyn.model.system import GearBearingSystem


def basins(
    system: GearBearingSystem,
    omega: float,
    axes: Mapping[str, Any] | None = None,
    *,
    resolution: int = BASIN_DEFAULTS["resolution"],
    record: int = BASIN_DEFAULTS["record"],
    max_periods: int = BASIN_DEFAULTS["max_periods"],
    aperiodic_after: int = BASIN_DEFAULTS["aperiodic_after"],
    attractor_transient: int = BASIN_DEFAULTS["attractor_transient"],
    attractor_record: int = BASIN_DEFAULTS["attractor_record"],
    lyapunov_periods: int = BASIN_DEFAULTS["lyapunov_periods"],
    match_tol: float = BASIN_DEFAULTS["match_tol"],
    cloud_tol: float = BASIN_DEFAULTS["cloud_tol"],
    capture_tol: float = BASIN_DEFAULTS["capture_tol"],
    rtol: float | None = None,
    atol: float | None = None,
    checkpoint: str | Path | None = None,
    resume: bool = False,
    overwrite: bool = False,
    executor="local",
    threads: int | None = None,
    retries: int = 3,
    progress: Callable[[int, int], None] | None = None,
    attrs: Mapping[str, str] | None = None,
):
    """Basins of attraction at one Ω over a plane of initial states at t = 0 (mesh phase 0, the
    stroboscopic section), each point's other coordinates at the static equilibrium.

    axes: {name: values} for two coordinates of `geardyn.analysis.basins.plane_names(form)`:
    "delta", "delta_dot" (δ over b_c and δ′ = dδ/dτ, τ = ω_n t; set through x and x′) or the
    form's state names (dimensionless, as `initial_state`); values an increasing array or
    "start:stop:count". Default: δ × δ′ around the static deflection (`default_axis`),
    `resolution` values each.

    Each point is integrated in rounds (`record` periods: 8 rounds, then doubling, up to
    `max_periods`) from its initial state until a record is settled (its two halves agree): a
    P-n motion at once, an aperiodic one only after `aperiodic_after` periods and with its
    Lyapunov exponent (a chaotic transient is not an attractor). Its attractor is then told
    apart from those already found (periodic: every section point of each cycle within
    `match_tol` of the other's, relative to their extent; aperiodic: overlapping clouds in the
    (δ, δ′) plane within `cloud_tol`). A point whose record ends within `capture_tol` of a
    periodic attractor known to its chunk (its last 8 section points, not moving away) is
    labelled with it before it settles (`captured`): near a stable orbit it converges onto it.
    Every chunk knows the attractors found first on a coarse subgrid (SEED_VALUES values per
    axis), and those it found itself. A point that never settles is labelled NOT_SETTLED (−1),
    a failed one FAILED (−2). Each attractor is then measured by its own run from the state
    where its first point settled: `attractor_transient` periods, then a record of
    `attractor_record` periods for its class, settledness, disengagement and back-side ratios,
    impact rate and DTE statistics (as the frequency response), and a Lyapunov exponent over
    `lyapunov_periods` periods if aperiodic.

    The grid is cut into chunks of CHUNK_POINTS points, the unit of execution, retry and resume:
    executor "local" (`threads` chunks at once, default all cores) or a
    `dask.distributed.Client`. With `checkpoint` (a folder) each finished chunk is written
    there; `resume=True` continues an interrupted call of the same inputs. Results do not
    depend on the executor or the thread count: the layout is a function of the inputs and the
    attractors are matched chunk after chunk in grid order.

    Returns an xarray.Dataset: `attractor` (the plane's two dims) with the label of each point,
    `periods` (how long it took to settle), and per attractor (dim "attractor") its class,
    basin fraction and measures, its section points and representative state.
    """
    if not isinstance(system, GearBearingSystem):
        raise TypeError(f"system must be a GearBearingSystem, got {type(system).__name__}")
    resolution = _check_int("resolution", resolution, 2)
    if axes is None:
        axes = {name: default_axis(system, name, omega, resolution) for name in ("delta", "delta_dot")}
    parsed = {k: parse_range(v) if isinstance(v, str) else v for k, v in dict(axes).items()}
    plan = plan_basins(
        system,
        omega,
        parsed,
        record=record,
        max_periods=max_periods,
        aperiodic_after=aperiodic_after,
        match_tol=match_tol,
        cloud_tol=cloud_tol,
        capture_tol=capture_tol,
        rtol=rtol,
        atol=atol,
    )
    for name, v, lo in (
        ("attractor_transient", attractor_transient, 0),
        ("attractor_record", attractor_record, 8),
        ("lyapunov_periods", lyapunov_periods, 0),
        ("retries", retries, 0),
    ):
        _check_int(name, v, lo)
    t0 = time.perf_counter()
    cores = threads or os.cpu_count() or 1
    plan = seeded(plan, cores)
    runner = _executor(executor, plan, threads, compute=compute_chunk)
    try:
        sink = BasinSink(plan, None if checkpoint is None else Path(checkpoint), resume, overwrite)
    except BaseException:
        runner.close(wait=False)
        raise
    done = sink.done()
    todo = [c for c in range(plan.n_chunks) if c not in done]
    if progress is not None:
        progress(len(done), plan.n_chunks)
    computed, errors, _ = drive_chunks(plan, runner, sink, todo, retries, progress, len(done))
    sink.finish()
    labels, found = merged(plan, sink.chunks)
    with ThreadPoolExecutor(max(1, min(cores, len(found)))) as pool:  # the core releases the GIL
        measured = list(
            pool.map(
                lambda a: _measure(
                    system, plan, a, attractor_transient, attractor_record, lyapunov_periods, rtol, atol
                ),
                found,
            )
        )
    chunks = [sink.chunks[k] for k in range(plan.n_chunks)]
    keys = ("periods", "steps", "motion_code", "captured")
    data = {k: np.concatenate([c["data"][k] for c in chunks]) for k in keys}
    run = {
        "wall_time_s": time.perf_counter() - t0,
        "core_time_s": float(sum(c["wall_time_s"] for c in chunks)),
        "chunks_total": plan.n_chunks,
        "chunks_computed": len(computed),
        "chunks_reused": len(done),
        "failed_points": int(np.sum(labels == FAILED)),
        "errors": errors,
        "executor": runner.name,
    }
    options = {
        "attractor_transient": attractor_transient,
        "attractor_record": attractor_record,
        "lyapunov_periods": lyapunov_periods,
    }
    return basin_dataset(system, plan, labels, data, found, measured, run, options, dict(attrs or {}))


def seeded(plan, threads: int):
    """The plan with its seeds: the attractors of its coarse subgrid (one chunk, computed here),
    each with its first point's index on the whole grid."""
    sub, (k0, k1) = coarse(plan)
    found = compute_chunk(sub, 0, threads)["attractors"]

    def on_grid(a: Attractor) -> Attractor:
        i, j = np.unravel_index(a.first_point, sub.shape)
        return dataclasses.replace(a, first_point=int(np.ravel_multi_index((i * k0, j * k1), plan.shape)))

    return dataclasses.replace(plan, seeds=tuple(on_grid(a) for a in found))


def merged(plan, chunks: dict[int, dict]) -> tuple[np.ndarray, list[Attractor]]:
    """The points' labels over the whole plane and the attractors, matched chunk after chunk in
    grid order (so the numbering is that of the first point on each attractor)."""
    found: list[Attractor] = []
    labels = np.empty(plan.points, dtype=np.int32)
    for k in range(plan.n_chunks):
        res = chunks[k]
        to_global = [index_in(found, a, plan.match_tol, plan.cloud_tol) for a in res["attractors"]]
        local = np.array(res["data"]["label"], dtype=np.int32)  # NOT_SETTLED, FAILED stay
        on = local >= 0
        local[on] = np.asarray(to_global, dtype=np.int32)[local[on]]
        labels[plan.chunk_slices(k)[0]] = local
    return labels.reshape(plan.shape), found


def _measure(system, plan, a: Attractor, transient: int, record: int, lyapunov: int, rtol, atol):
    """An attractor's own run from where its first point settled: the bifurcation sweep of one
    value (no continuation), with the signal statistics the DTE comes from."""
    from geardyn.analysis.frequency import curves
    from geardyn.analysis.sweep import bifurcation

    ds = bifurcation(
        system,
        np.array([plan.omega]),
        continuation=False,
        initial_state=a.final_state,
        transient=transient,
        record=record,
        lyapunov_periods=lyapunov,
        rtol=rtol,
        atol=atol,
        signal=True,
        threads=1,
        max_period=min(MAX_PERIOD, max(1, record // 2)),
    )
    return ds, curves(system, ds)
