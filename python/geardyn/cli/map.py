"""`geardyn map`: a parameter map (Ω × μ × …) into a chunked Zarr store, locally or on a Dask
cluster (`--workers N` starts a LocalCluster, `--scheduler ADDRESS` joins a running one).

Importing this module registers the command on `geardyn.cli.app.app`.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from geardyn.cli.app import _INVOCATION, _fail, _interrupted, _report, _resolve, _run, command
from geardyn.cli.options import Config, Json, Preset, Rtol, Scheduler, Sets, Workers, _increasing
from geardyn.cli.running import _chain_progress, _sized, _unwritten
from geardyn.engine.options import CLASSIFICATION, NOT_SETTLED_HINT
from geardyn.io import outdir
from geardyn.io.datasets import config_attrs
from geardyn.jobs import sizing
from geardyn.jobs.cluster import check_cluster, cluster_client, probe_scheduler, scheduler_wait


def parse_axis(text: str) -> tuple[str, np.ndarray]:
    """'NAME=start:stop:count' (inclusive) or 'NAME=a,b,c'."""
    from geardyn.analysis.intervals import parse_range

    name, sep, values = text.partition("=")
    if not sep or not name.strip():
        raise ValueError(f"--axis expects NAME=start:stop:count or NAME=a,b,c, got {text!r}")
    try:
        return name.strip(), parse_range(values.strip())
    except ValueError as exc:
        raise ValueError(f"--axis {name.strip()}: {exc}") from None


def parse_axes(items: list[str], why: str) -> dict[str, np.ndarray]:
    """Every --axis of a command (`parse_axis`), each name once and its values increasing (exit 2
    otherwise; `why`: what needs them so)."""
    axes: dict[str, np.ndarray] = {}
    for item in items:
        try:
            name, values = parse_axis(item)
        except ValueError as exc:
            _fail(str(exc))
        if name in axes:
            _fail(f"--axis {name} given twice")
        _increasing(f"--axis {item}", values, why)
        axes[name] = values
    return axes


def run_map(
    config: dict,
    store: Path,
    axes: dict[str, np.ndarray],
    *,
    out: Path | None = None,
    omega: float | None = None,
    transient: int = CLASSIFICATION["transient"],
    record: int = CLASSIFICATION["record"],
    lyapunov_periods: int = CLASSIFICATION["lyapunov_periods"],
    rtol: float | None = None,
    chunk_omega: int | None = None,
    chunk_points: int | None = None,
    resume: bool = False,
    overwrite: bool = False,
    scheduler: str | None = None,
    workers: int | None = None,
    threads: int | None = None,
    mark_mu: float | None = None,
    progress=None,
) -> dict:
    """The map job: compute into `store`, draw the figure into `out` (default: beside the store),
    return a JSON-able summary. `workers` starts a LocalCluster of that many processes (one
    thread each); `scheduler` connects to a running cluster; neither: threads of this process.
    `mark_mu` draws the paper's μ on the figure (default: only for the paper's configs)."""
    from geardyn.analysis.maps import (
        checked_axes,
        map_section_unit,
        not_settled,
        parameter_map,
    )
    from geardyn.engine.options import check_omega, motion_name
    from geardyn.figures import plots
    from geardyn.figures.maps import plot_parameter_map
    from geardyn.model.system import GearBearingSystem

    check_cluster(scheduler, workers)
    if scheduler is not None:
        probe_scheduler(scheduler, scheduler_wait(_INVOCATION.started))  # before the imports of dask
    try:
        import dask.array  # noqa: F401  (the store's template)
        import zarr  # noqa: F401
    except ImportError:
        raise ValueError(
            "geardyn map writes a Zarr store: pip install -e .[distributed] (zarr>=3, dask)"
        ) from None
    from geardyn.io.paper import is_paper_config, paper_mu

    if mark_mu is None and is_paper_config(config):
        mark_mu = paper_mu()
    system = GearBearingSystem.from_config(config)
    axes = checked_axes(system, axes, label="--axis {}")  # refused before a cluster starts
    if omega is not None:
        check_omega(omega, name="--omega")
    store = Path(store)
    out = Path(out) if out is not None else store.parent
    with cluster_client(scheduler, workers, _INVOCATION.started) as client:
        ds = parameter_map(
            system,
            axes,
            omega=omega,
            transient=transient,
            record=record,
            lyapunov_periods=lyapunov_periods,
            rtol=rtol,
            chunk_omega=chunk_omega,
            chunk_points=chunk_points,
            store=store,
            resume=resume,
            overwrite=overwrite,
            executor=client if client is not None else "local",
            threads=threads,
            attrs=config_attrs(config),
            progress=progress,
        )
    files = [os.path.relpath(store, out)]
    dims = list(axes)
    x = "omega" if "omega" in dims else dims[0]
    others = [d for d in dims if d != x]
    if others and all(ds.sizes[d] >= 2 for d in (x, others[0])):
        y = "mu" if "mu" in others else others[0]
        fig = plot_parameter_map(ds, x=x, y=y, mark_y=mark_mu if y == "mu" else None)
        files.append(plots.save(fig, out / f"{store.stem}.png").name)
    # reduced without loading the whole map (a 10^7-point store is ~1 GB)
    codes, counts = np.unique(ds.motion_code.where(ds.computed, -99).values, return_counts=True)
    unit = map_section_unit(ds)
    motion = {("not computed" if c == -99 else motion_name(c, unit)): int(n) for c, n in zip(codes, counts)}
    dr = ds.disengagement_ratio
    wall = ds.chunk_wall_time_s.values
    points = int(math.prod(ds.sizes[d] for d in dims))
    return {
        "store": str(store),
        "axes": {d: [float(ds[d].values[0]), float(ds[d].values[-1]), int(ds.sizes[d])] for d in dims},
        "points": points,
        "chunks_total": int(ds.attrs["chunks_total"]),
        "chunks_computed": int(ds.attrs["chunks_computed"]),
        "chunks_reused": int(ds.attrs["chunks_reused"]),
        "executor": ds.attrs["executor"],
        "wall_time_s": float(ds.attrs["wall_time_s"]),
        "core_seconds_per_point": float(np.nansum(wall) / points),
        "failed_points": int(ds.failed.sum()),
        "not_settled_points": int(not_settled(ds).sum()),
        "motion_counts": dict(sorted(motion.items())),
        **{f"disengagement_ratio_{k}": float(getattr(dr, k)()) for k in ("min", "max", "mean")},
        "inputs_fingerprint": ds.attrs["inputs_fingerprint"],
        "out": str(out),
        "files": files,
    }


def _not_settled_lines(s: dict) -> list[str]:
    """The warning that some classes are guesses (records not settled), if any."""
    n = s["not_settled_points"]
    return [f"{n} of {s['points']} points not settled; {NOT_SETTLED_HINT}"] if n else []


@command("map")
def map_(
    axis: Annotated[
        list[str],
        typer.Option(
            "--axis",
            help="NAME=start:stop:count or NAME=a,b,c (repeatable); NAME is omega or a numeric "
            "system field (mu, load_torque, half_backlash, mesh_damping_ratio, te_amplitude, …)",
        ),
    ],
    store: Annotated[
        Path, typer.Option("--store", help="Zarr store written chunk by chunk (e.g. maps/x.zarr)")
    ],
    preset: Preset = None,
    config: Config = None,
    sets: Sets = None,
    omega: Annotated[float | None, typer.Option("--omega", help="Ω when omega is not an axis")] = None,
    transient: Annotated[int, typer.Option(help="mesh periods discarded per point")] = CLASSIFICATION[
        "transient"
    ],
    record: Annotated[int, typer.Option(help="mesh periods recorded per point")] = CLASSIFICATION["record"],
    lyapunov: Annotated[
        int,
        typer.Option(
            "--lyapunov",
            help="periods of the Lyapunov estimate for aperiodic points (0: none; they are then 'aperiodic')",
        ),
    ] = CLASSIFICATION["lyapunov_periods"],
    rtol: Rtol = 1e-8,
    chunk_omega: Annotated[
        int | None,
        typer.Option(
            "--chunk-omega",
            help="Ω values per chunk: a multiple of 64 (the continuation chain), or at least the Ω "
            "values of the axis (one chunk along Ω)",
        ),
    ] = None,
    chunk_points: Annotated[int | None, typer.Option("--chunk-points", help="points per chunk")] = None,
    scheduler: Scheduler = None,
    workers: Workers = None,
    threads: Annotated[
        int | None,
        typer.Option(help="local: chunks at once (default all cores); Dask: core threads per chunk (1)"),
    ] = None,
    resume: Annotated[
        bool, typer.Option("--resume", help="continue the interrupted study in --store (same inputs)")
    ] = False,
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="replace the map in --store and start anew")
    ] = False,
    out: Annotated[
        Path | None, typer.Option("--out", help="figure directory (default: beside the store)")
    ] = None,
    as_json: Json = False,
):
    """Parameter map (e.g. Ω × μ): motion class, disengagement, impacts per point, into a Zarr
    store; resumable; local threads or a Dask cluster. Figure: classes and disengagement."""
    conf = _resolve(preset, config, sets)
    axes = parse_axes(axis, "a map's chains and its figure go up each axis")
    periods = transient + record + lyapunov
    _sized(
        store.parent,
        sizing.parameter_map,
        math.prod(len(v) for v in axes.values()),
        periods,
        threads,
        axes.get("omega", 1.0 if omega is None else omega),
        option="--store",
    )
    figures = store.parent if out is None else out
    # the figure takes its name once the whole command has succeeded, as every result does
    with _chain_progress(as_json, unit="chunks") as bar, outdir.staged(figures):
        try:
            s = _run(
                run_map,
                conf,
                store,
                axes,
                out=out,
                omega=omega,
                transient=transient,
                record=record,
                lyapunov_periods=lyapunov,
                rtol=rtol,
                chunk_omega=chunk_omega,
                chunk_points=chunk_points,
                resume=resume,
                overwrite=overwrite,
                scheduler=scheduler,
                workers=workers,
                threads=threads,
                progress=lambda done, total: bar("map", done, total),
            )
        except KeyboardInterrupt:
            _interrupted(
                f"finished chunks are kept in {store}; run again with --resume to continue; "
                + _unwritten(figures)
            )
    lines = [
        f"{s['points']} points in {s['chunks_total']} chunks: {s['chunks_computed']} computed, "
        f"{s['chunks_reused']} reused from the store ({s['executor']}, {s['wall_time_s']:.1f} s, "
        f"{1e3 * s['core_seconds_per_point']:.2f} ms of core time per point)",
        "motion classes: " + ", ".join(f"{k} {v}" for k, v in s["motion_counts"].items()),
        *_not_settled_lines(s),
        f"disengagement ratio {s['disengagement_ratio_min']:.3f} – {s['disengagement_ratio_max']:.3f}",
        f"wrote {', '.join(str(Path(s['out']) / f) for f in s['files'])}",
    ]
    _report(s, as_json, lines)
