"""`geardyn basins`: the basins of attraction at one Ω, every coexisting attractor with its basin
share, class, disengagement ratio and DTE; locally or on a Dask cluster, resumable.

Importing this module registers the command on `geardyn.cli.app.app`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from geardyn.analysis.basins import BASIN_DEFAULTS
from geardyn.cli.app import _INVOCATION, _fail, _interrupted, _report, _resolve, _run, command
from geardyn.cli.map import parse_axes
from geardyn.cli.options import Config, Json, Overwrite, Preset, Rtol, Scheduler, Sets, StiffnessOpt, Workers
from geardyn.cli.running import _chain_progress, _locked, _sized, _unwritten
from geardyn.jobs import sizing


def _percent(value: float) -> str:
    return f"{100 * value:.1f} %"


@command("basins")
def basins_(
    omega: Annotated[float, typer.Option("--omega", help="dimensionless mesh frequency Ω = ω_h/ω_n")],
    axis: Annotated[
        list[str] | None,
        typer.Option(
            "--axis",
            help="NAME=start:stop:count, twice: the plane of initial states at t = 0 (NAME: delta, "
            "delta_dot — over b_c, d/dτ with τ = ω_n t — or a state name, e.g. y1, x_dot); "
            "default delta × delta_dot around the static deflection",
        ),
    ] = None,
    resolution: Annotated[
        int, typer.Option("--resolution", min=2, help="values per default axis (without --axis)")
    ] = BASIN_DEFAULTS["resolution"],
    record: Annotated[
        int, typer.Option(min=8, help="mesh periods per round of each point (8 rounds, then doubling)")
    ] = BASIN_DEFAULTS["record"],
    max_periods: Annotated[
        int, typer.Option("--max-periods", help="mesh periods a point may take to settle")
    ] = BASIN_DEFAULTS["max_periods"],
    attractor_record: Annotated[
        int,
        typer.Option(
            "--attractor-record", min=8, help="mesh periods each attractor's ratios and DTE are measured over"
        ),
    ] = BASIN_DEFAULTS["attractor_record"],
    lyapunov: Annotated[
        int, typer.Option("--lyapunov", min=0, help="periods of an aperiodic attractor's Lyapunov estimate")
    ] = BASIN_DEFAULTS["lyapunov_periods"],
    rtol: Rtol = 1e-8,
    preset: Preset = None,
    config: Config = None,
    sets: Sets = None,
    stiffness: StiffnessOpt = None,
    scheduler: Scheduler = None,
    workers: Workers = None,
    threads: Annotated[
        int | None,
        typer.Option(
            min=1, help="local: chunks at once (default all cores); Dask: core threads per chunk (1)"
        ),
    ] = None,
    resume: Annotated[
        bool, typer.Option("--resume", help="continue the interrupted basin map in --out (same inputs)")
    ] = False,
    overwrite: Overwrite = False,
    out: Annotated[Path, typer.Option("--out", help="output directory for figures and data")] = Path(
        "out/basins"
    ),
    as_json: Json = False,
):
    """Basins of attraction at one Ω: each initial state of a plane integrated until it settles,
    every coexisting attractor told apart, with its basin share, class, ratios and DTE."""
    from geardyn.jobs.basins import CHECKPOINT, run_basins

    conf = _resolve(preset, config, sets)
    axes = parse_axes(axis or [], "a basin map's figure goes up each axis")
    if axes and len(axes) != 2:
        _fail(f"--axis: give two (the plane's coordinates), got {len(axes)}")
    points = math.prod(len(v) for v in axes.values()) if axes else resolution**2
    # sized as a map's points (per point a few numbers; most settle within three rounds)
    _sized(out, sizing.parameter_map, points, 3 * record + attractor_record, threads)
    with _locked(out), _chain_progress(as_json, unit="chunks") as bar:
        try:
            s = _run(
                run_basins,
                conf,
                out,
                omega,
                axes or None,
                resolution=resolution,
                stiffness=stiffness,
                scheduler=scheduler,
                workers=workers,
                threads=threads,
                resume=resume,
                overwrite=overwrite,
                progress=lambda done, total: bar("basins", done, total),
                record=record,
                max_periods=max_periods,
                attractor_record=attractor_record,
                lyapunov_periods=lyapunov,
                rtol=rtol,
                started=_INVOCATION.started,
            )
        except KeyboardInterrupt:
            _interrupted(
                f"{_unwritten(out, kept=(CHECKPOINT,))}; its finished chunks are kept in "
                f"{out / CHECKPOINT}: run again with --resume to continue"
            )
    lines = [
        f"{s['points']} initial states at Ω = {s['omega']:g}: {len(s['attractors'])} attractors "
        f"({s['chunks_computed']} chunks computed, {s['chunks_reused']} reused, {s['executor']})",
        *(
            f"  A{a['attractor']}: {a['motion']}{'' if a['settled'] else ' (not settled)'}, basin "
            f"{_percent(a['basin_fraction'])}, disengagement {_percent(a['disengagement_ratio'])}, "
            f"DTE RMS {a['dte_rms_m'] * 1e6:.4g} µm"
            for a in s["attractors"]
        ),
        *(
            [f"  {s['not_settled_points']} points not settled within --max-periods {max_periods}"]
            if s["not_settled_points"]
            else []
        ),
        *([f"  {s['failed_points']} points failed"] if s["failed_points"] else []),
        f"wrote {len(s['files'])} files to {out}",
    ]
    _report(s, as_json, lines)
