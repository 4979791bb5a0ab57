"""Re-use of saved results: `geardyn plot FILE --out DIR` and `geardyn compare A B --out DIR`.

A saved result says what it is through its variables and attributes (`result_kind`): a
response (or orbit) has a time series, a bifurcation sweep its section points and swept
parameter, a frequency response `kind = "frequency_response"`, a map store `geardyn_map`, a
TVMS file `k_mesh`, a continuation branch (`geardyn continue`) its multipliers per point, a
damage study (`geardyn damage`) its severities.
`replot` draws each kind with the figures of the command that made it; `compare` computes two
configurations side by side (TVMS, frequency response, bifurcation diagram from the same
up/down sweeps) and overlays them, each labelled by its config.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from geardyn.figures import plots
from geardyn.io.outdir import result_files

KINDS = ("response", "bifurcation", "frequency_response", "map", "tvms", "branch", "damage")


def result_kind(ds) -> str:
    """Which kind of saved result `ds` is (one of KINDS), from its attributes and variables."""
    a, v = ds.attrs, ds.variables
    if a.get("kind") == "frequency_response":
        return "frequency_response"
    if "geardyn_map" in a:
        return "map"
    if "section_delta" in v and "parameter" in a:
        return "bifurcation"
    if "delta" in v and "time" in ds.dims:
        return "response"
    if "k_mesh" in v and "theta" in ds.dims:
        return "tvms"
    if "multiplier_real" in v and "length_scale_m" in a:
        return "branch"
    if "severity" in ds.dims and "quantity" in a:
        return "damage"
    raise ValueError(
        f"not a result geardyn can re-plot (one of {', '.join(KINDS)}): variables "
        f"{', '.join(sorted(map(str, ds.data_vars))[:8])}"
    )


def open_result(path: str | Path):
    """A saved result: a map store (a .zarr folder) or a NetCDF file."""
    path = Path(path)
    if not path.exists():
        raise ValueError(f"{path}: no such file or store")
    if path.is_dir():
        from geardyn.analysis.maps import open_map

        return open_map(path)
    from geardyn.io.datasets import read_netcdf

    try:
        return read_netcdf(path)
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: not a NetCDF result ({exc})") from None


def _response_figures(ds) -> tuple[dict, list[dict]]:
    from geardyn.jobs.response import response_figures

    cycles = min(int(np.ptp(ds.mesh_cycles.values)) + 1, 10) if ds.sizes["time"] else 10
    return response_figures(ds, cycles=cycles)


def _bifurcation_figures(ds) -> dict:
    from geardyn.analysis.intervals import hysteresis_bands

    dirs = [str(d) for d in ds.direction.values]
    bands = hysteresis_bands(ds) if set(dirs) == {"up", "down"} else []
    label = str(ds.attrs.get("stiffness_model", "")).upper()
    return {
        f"bifurcation_{d}.png": plots.plot_bifurcation({label: ds}, direction=d, bands=bands) for d in dirs
    }


def _frequency_figures(ds) -> dict:
    return {"frequency_response.png": plots.plot_frequency_response({"": ds})}


def _map_figures(ds) -> dict:
    from geardyn.figures.maps import plot_parameter_map

    dims = [d for d in ds.dims if d != "chunk" and ds.sizes[d] > 1]
    if len(dims) < 2:
        raise ValueError(f"a map needs two axes with several values to plot, has {dims}")
    x = "omega" if "omega" in dims else dims[0]
    y = next(d for d in dims if d != x)
    return {f"map_{x}_{y}.png": plot_parameter_map(ds, x=x, y=y)}


def unfinished_map(ds) -> str | None:
    """What a map store with chunks not done shows (blank points), in words; None when complete."""
    from geardyn.analysis.maps import MARKER

    done = np.isfinite(ds[MARKER].values)
    if done.all():
        return None
    return (
        f"the map is incomplete: {int((~done).sum())} of {done.size} chunks are not done, their "
        "points are blank (resume the study: geardyn map --resume)"
    )


def _tvms_figures(ds) -> dict:
    name = json.loads(ds.attrs.get("parameters_json", "{}")).get("mu")
    label = "k_m" if name is None else f"k_m (μ = {name:g})"
    return {"tvms.png": plots.plot_tvms_datasets({label: ds})}


def _branch_figures(ds) -> dict:
    from geardyn.analysis.floquet import Branch

    return {"branches.png": plots.plot_branches([Branch.from_dataset(ds)], attrs=ds.attrs)}


def _damage_figures(ds) -> dict:
    from geardyn.jobs.damage import damage_figures

    return damage_figures(ds)


FIGURES = {
    "response": _response_figures,
    "bifurcation": _bifurcation_figures,
    "frequency_response": _frequency_figures,
    "map": _map_figures,
    "tvms": _tvms_figures,
    "branch": _branch_figures,
    "damage": _damage_figures,
}


def replot(path: str | Path, out: str | Path) -> dict:
    """The figures of the saved result at `path` into `out` (the plot job)."""
    ds = open_result(path)
    kind = result_kind(ds)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    figures = FIGURES[kind](ds)
    figures, skipped = figures if isinstance(figures, tuple) else (figures, [])
    unfinished = unfinished_map(ds) if kind == "map" else None
    warnings = [unfinished] if unfinished else []
    for name, fig in figures.items():
        plots.save(fig, out / name)
    made_from = {"name": ds.attrs.get("config_name"), "source": ds.attrs.get("config_source")}
    return {
        "config": made_from if made_from["name"] is not None else None,
        "source": str(path),
        "kind": kind,
        "figures": sorted(figures),
        "skipped_figures": skipped,
        "warnings": warnings,
        "files": result_files(out),
    }


COMPARISONS = ("tvms", "frequency-response", "bifurcation")


def labels_of(paths: list[Path], configs: list[dict] | None = None) -> list[str]:
    """Legend labels naming the configs: their [meta].name when each has its own, else their
    file stems, else the paths."""
    names = [(c.get("meta") or {}).get("name") for c in configs or []]
    for labels in (names, [Path(p).stem for p in paths]):
        if labels and all(labels) and len(set(labels)) == len(labels):
            return labels
    return [str(p) for p in paths]


def compare(
    configs: dict[str, dict],
    out: str | Path,
    omega: np.ndarray,
    what: tuple[str, ...] = COMPARISONS,
    threads: int | None = None,
    progress=None,
    resume: bool = False,
    overwrite: bool = False,
) -> dict:
    """Overlay configurations (label → resolved config): the potential-energy TVMS of each pair
    at its μ and variant (as `geardyn tvms` computes it), and from one up and down sweep per
    config over `omega` (with the signal statistics) both the frequency response and the
    bifurcation diagram. Writes the figures and each config's data (NetCDF); each config's sweep
    is checkpointed in `out`/checkpoint_LABEL (`resume`, `overwrite`: geardyn.analysis.sweep.bifurcation)."""
    from geardyn.analysis.frequency import band_dict, curves, jump_bands
    from geardyn.analysis.sweep import bifurcation
    from geardyn.engine.options import FREQUENCY_DEFAULTS
    from geardyn.io.datasets import config_attrs, config_summary, write_netcdf
    from geardyn.jobs.common import system_of
    from geardyn.model.stiffness import mesh_stiffness

    unknown = set(what) - set(COMPARISONS)
    if unknown:
        raise ValueError(f"--what: unknown {sorted(unknown)}; choose from {', '.join(COMPARISONS)}")
    t0 = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    systems = {label: system_of(conf) for label, conf in configs.items()}
    summary: dict = {
        "config": [{"label": label, **config_summary(conf)} for label, conf in configs.items()],
        "omega": np.asarray(omega).tolist(),
    }
    if "tvms" in what:
        tv = {
            label: mesh_stiffness(s.pair, s.mu, s.tvms_variant)
            .to_dataset()
            .assign_attrs(config_attrs(configs[label]))
            for label, s in systems.items()
        }
        for label, ds in tv.items():
            write_netcdf(ds, out / f"tvms_{_slug(label)}.nc")
        # the potential-energy TVMS of each pair (with friction), as `geardyn tvms` titles it
        drawn = {label: ds.assign_attrs(stiffness_model="dtvms") for label, ds in tv.items()}
        plots.save(plots.plot_tvms_datasets(drawn), out / "compare_tvms.png")
        summary["mean_stiffness_N_per_m"] = {
            label: ds.attrs["mean_stiffness_N_per_m"] for label, ds in tv.items()
        }
    if {"frequency-response", "bifurcation"} & set(what):
        sweeps, responses = {}, {}
        for k, (label, s) in enumerate(systems.items()):
            sweeps[label] = bifurcation(
                s,
                omega,
                direction="both",
                signal=True,
                threads=threads,
                progress=(lambda d, t, k=k: progress(k * t + d, len(systems) * t)) if progress else None,
                attrs=config_attrs(configs[label]),
                checkpoint=out / f"checkpoint_{_slug(label)}",
                resume=resume,
                overwrite=overwrite,
                **{key: FREQUENCY_DEFAULTS[key] for key in ("transient", "record", "lyapunov_periods")},
            )
            responses[label] = curves(s, sweeps[label])
            fr = responses[label].drop_vars("section_state").assign_attrs(config_attrs(configs[label]))
            write_netcdf(fr, out / f"frequency_response_{_slug(label)}.nc")
        summary["jump_bands"] = {
            label: [band_dict(b) for b in jump_bands(fr)] for label, fr in responses.items()
        }
        if "frequency-response" in what:
            plots.save(plots.plot_frequency_response(responses), out / "compare_frequency_response.png")
        if "bifurcation" in what:
            for d in ("up", "down"):
                plots.save(plots.plot_bifurcation(sweeps, direction=d), out / f"compare_bifurcation_{d}.png")
            for label, ds in sweeps.items():
                write_netcdf(ds, out / f"bifurcation_{_slug(label)}.nc")
    summary["files"] = result_files(out)
    summary["wall_time_s"] = time.perf_counter() - t0
    return summary


def _slug(label: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in label)
