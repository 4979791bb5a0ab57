"""The basins job (`geardyn basins`): a basin map at one Ω into --out (basins.nc, attractors.csv,
basins.json, basins.png), resumable from its checkpoint, on threads or a Dask cluster."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from geardyn.io.datasets import config_attrs, config_summary, to_json, write_netcdf
from geardyn.io.outdir import result_files, write_csv, write_text
from geardyn.jobs.cluster import cluster_client
from geardyn.jobs.common import system_of

CHECKPOINT = "checkpoint_basins"  # inside --out: the finished chunks of an interrupted run


def run_basins(
    config: dict,
    out: Path,
    omega: float,
    axes: dict | None = None,
    *,
    resolution: int | None = None,
    stiffness: str | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    threads: int | None = None,
    resume: bool = False,
    overwrite: bool = False,
    progress=None,
    started: float | None = None,
    **options,
) -> dict:
    """Compute the basin map (`gd.basins`, `options` passed on) and write its files; the summary.
    `started`: when the command started (time.perf_counter), from which a --scheduler's wait
    is counted."""
    from geardyn.analysis.basins import BASIN_DEFAULTS, attractor_table, basins
    from geardyn.figures import plots
    from geardyn.figures.basins import plot_basins

    out = Path(out)
    system = system_of(config, stiffness)
    with cluster_client(scheduler, workers, started) as client:
        ds = basins(
            system,
            omega,
            axes,
            resolution=resolution or BASIN_DEFAULTS["resolution"],
            checkpoint=out / CHECKPOINT,
            resume=resume,
            overwrite=overwrite,
            executor=client if client is not None else "local",
            threads=threads,
            progress=progress,
            attrs=config_attrs(config),
            **options,
        )
    write_netcdf(ds, out / "basins.nc")
    table = attractor_table(ds)
    header = [k for k in table[0] if k != "representative_state"] if table else ["attractor"]
    write_csv(out / "attractors.csv", header, [[row[k] for k in header] for row in table])
    plots.save(plot_basins(ds), out / "basins.png")
    x, y = ds.attrs["plane"].split(",")
    summary = {
        "omega": float(ds.attrs["omega"]),
        "plane": {d: [float(ds[d].values[0]), float(ds[d].values[-1]), int(ds.sizes[d])] for d in (x, y)},
        "points": int(ds.attractor.size),
        "attractors": table,
        "not_settled_points": int(ds.attrs["not_settled_points"]),
        "failed_points": int(ds.attrs["failed_points"]),
        "basin_fraction_sum": float(np.sum([a["basin_fraction"] for a in table])),
        "chunks_computed": int(ds.attrs["chunks_computed"]),
        "chunks_reused": int(ds.attrs["chunks_reused"]),
        "core_time_s": float(ds.attrs["core_time_s"]),
        "executor": ds.attrs["executor"],
        "inputs_fingerprint": ds.attrs["inputs_fingerprint"],
    }
    write_text(out / "basins.json", to_json({"config": config_summary(config), **summary}) + "\n")
    return {**summary, "files": result_files(out)}
