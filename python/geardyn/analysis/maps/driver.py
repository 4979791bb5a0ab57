"""`gd.parameter_map`: plan the map, run its chunks on an executor, write each as it arrives,
resubmit failed ones, report progress, and return the dataset with this call's statistics."""

from __future__ import annotations

import contextlib
import itertools
import json
import queue
import time
from collections import Counter
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

import geardyn._core as _core
from geardyn.analysis.maps.axes import _check_int
from geardyn.analysis.maps.executors import _CANCELLED, _executor
from geardyn.analysis.maps.plan import plan_map
from geardyn.analysis.maps.reading import _with_motion, open_map
from geardyn.analysis.maps.store import _MemorySink, _ZarrSink
from geardyn.engine.options import CLASSIFICATION
from geardyn.io.outdir import lock_store
from geardyn.model.system import GearBearingSystem


def drive_chunks(plan, runner, sink, todo, retries, progress, done_before) -> tuple[list[int], dict, dict]:
    """Submit every chunk of `todo` to `runner` (an executor), hand each result to
    `sink.write(chunk, slices, result)` as it completes, resubmit failed ones up to `retries`;
    `plan` needs n_chunks, chunk_slices, dims and values (a map's, a basin map's). Returns the
    chunks computed, the points' errors by their coordinates and the workers per chunk."""
    results: queue.Queue = queue.Queue()
    pending: dict[int, Any] = {}
    attempts: dict[int, int] = {}
    computed: list[int] = []
    errors: dict[str, str] = {}
    workers: dict[int, str] = {}

    def launch(chunk: int) -> None:
        fut = runner.submit(chunk, attempts.get(chunk, 0))
        pending[chunk] = fut
        fut.add_done_callback(lambda f, c=chunk: results.put((c, f)))

    for chunk in todo:
        launch(chunk)
    total = plan.n_chunks
    try:
        while pending:
            try:
                chunk, fut = results.get(timeout=0.2)
            except queue.Empty:
                continue
            if pending.get(chunk) is not fut:
                continue
            try:
                res = fut.result()
            except (Exception, *_CANCELLED) as exc:
                attempts[chunk] = attempts.get(chunk, 0) + 1
                if attempts[chunk] > retries:
                    raise RuntimeError(
                        f"chunk {chunk} failed {attempts[chunk]} times (last: {type(exc).__name__}: {exc}); "
                        "finished chunks are in the store: resume=True continues"
                    ) from exc
                launch(chunk)
                continue
            del pending[chunk]
            if res["version"] != _core.__version__:  # never mix results of two versions in a map
                raise RuntimeError(
                    f"worker {res['worker']} runs geardyn {res['version']}, this process "
                    f"{_core.__version__}: install the same geardyn on every worker"
                )
            sl = plan.chunk_slices(chunk)
            sink.write(chunk, sl, res)
            computed.append(chunk)
            workers[chunk] = res["worker"]
            shape = tuple(s.stop - s.start for s in sl)
            for i, m in res["errors"].items():
                point = tuple(int(j) + s.start for j, s in zip(np.unravel_index(i, shape), sl))
                errors[json.dumps(dict(zip(plan.dims, (plan.values[d][j] for d, j in enumerate(point)))))] = m
            if progress is not None:
                progress(done_before + len(computed), total)
    except BaseException:
        runner.cancel(pending.values())
        runner.close(wait=False)
        raise
    runner.close(wait=True)
    return computed, errors, workers


def parameter_map(
    system: GearBearingSystem,
    axes: Mapping[str, Any],
    *,
    omega: float | None = None,
    transient: int = CLASSIFICATION["transient"],
    record: int = CLASSIFICATION["record"],
    lyapunov_periods: int = CLASSIFICATION["lyapunov_periods"],
    rtol: float | None = None,
    atol: float | None = None,
    continuation: bool = True,
    chain_length: int = 64,
    warmup: int = 8,
    chunk_omega: int | None = None,
    chunk_points: int | None = None,
    store: str | Path | None = None,
    resume: bool = False,
    overwrite: bool = False,
    executor="local",
    threads: int | None = None,
    retries: int = 3,
    progress: Callable[[int, int], None] | None = None,
    attrs: Mapping[str, str] | None = None,
):
    """Motion class, period, disengagement and back-side ratios, impact rate, Lyapunov exponent
    and max/min δ at every point of a parameter grid, e.g. axes={"omega": Ω values, "mu": μ values}.

    axes: {name: values} with names "omega" or numeric GearBearingSystem fields (see
    `axis_names()`); values an array or "start:stop:count". Give `omega=` when "omega" is not an
    axis. Continuation runs along omega (else the last axis) in the order given, in chains of
    `chain_length` values warmed up on `warmup` values, each run from its static equilibrium:
    a map row equals `geardyn.analysis.sweep.bifurcation` at the same fixed parameters, bit for bit.
    Lyapunov exponents (aperiodic points only) need `lyapunov_periods` > 0.

    The grid is cut into chunks of whole chains (`chunk_omega` values of the chain axis,
    `chunk_points` points; default ≈ 60 000 integrated mesh periods, ≥ 16 chunks when possible).
    executor: "local" (`threads` chunks at once in this process, default all cores) or a
    `dask.distributed.Client` (`threads` core threads per chunk task, default 1: a worker
    already runs one task per thread). A chunk that fails or is lost with its worker is
    recomputed up to `retries` times. With `store` (a Zarr path) every chunk is written as it
    arrives; `resume=True` continues an interrupted study, skipping finished chunks whose data
    on disk is intact (checksum; a lost or damaged chunk is recomputed). An existing store is
    used only by `resume=True` with the same inputs, or replaced with `overwrite=True`. While a
    call writes a store, another refuses it (a lock file beside the store).
    `progress(done_chunks, total_chunks)` is called after every chunk. `attrs` are recorded in the
    map's attributes beside its provenance (e.g. its configuration: geardyn.io.datasets.config_attrs);
    they are not inputs.

    Returns an xarray.Dataset (dims = the axes; lazily opened from the store when one is given).
    attrs: provenance, `inputs_fingerprint`, and this call's statistics (`chunks_computed`,
    `chunks_reused`, `computed_chunks` as JSON, `errors_json`, `wall_time_s`, `executor`).
    """
    plan = plan_map(
        system,
        axes,
        omega=omega,
        transient=transient,
        record=record,
        lyapunov_periods=lyapunov_periods,
        rtol=rtol,
        atol=atol,
        continuation=continuation,
        chain_length=chain_length,
        warmup=warmup,
        chunk_omega=chunk_omega,
        chunk_points=chunk_points,
    )
    retries = _check_int("retries", retries, 0)
    if resume and store is None:
        raise ValueError("resume=True needs the store of the interrupted study")
    runner = _executor(executor, plan, threads)
    with contextlib.ExitStack() as held:
        try:
            if store is not None:
                held.enter_context(lock_store(store))
            extra = dict(attrs or {})
            sink = (
                _MemorySink(plan, extra)
                if store is None
                else _ZarrSink(Path(store), plan, resume, overwrite, extra)
            )
            done = sink.done()
        except BaseException:
            runner.close(wait=False)
            raise
        todo = [c for c in range(plan.n_chunks) if c not in done]
        t0 = time.perf_counter()
        if progress is not None:
            progress(len(done), plan.n_chunks)
        computed, errors, workers = drive_chunks(plan, runner, sink, todo, retries, progress, len(done))
    ds = _with_motion(sink.ds) if store is None else open_map(store)
    ds.attrs.update(
        {
            "chunks_total": plan.n_chunks,
            "chunks_computed": len(computed),
            "chunks_reused": len(done),
            "computed_chunks": json.dumps(sorted(computed)),
            "chunk_workers": json.dumps(dict(Counter(workers.values()))),
            "failed_points": len(errors),
            "errors_json": json.dumps(dict(itertools.islice(errors.items(), 100))),
            "wall_time_s": time.perf_counter() - t0,
            "executor": runner.name,
        }
    )
    return ds
