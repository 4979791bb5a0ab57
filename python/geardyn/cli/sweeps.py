"""The sweeps over Ω: `geardyn bifurcation` (Poincaré points and motion classes), `geardyn
frequency-response` (the DTE's RMS up and down, its jump bands) and `geardyn compare` (configs
overlaid); each resumable from its checkpoints, with a progress bar per chain."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from geardyn.cli.app import _fail, _interrupted, _report, _resolve, _run, command
from geardyn.cli.options import (
    Config,
    Json,
    MethodOpt,
    Out,
    Overwrite,
    Preset,
    Resume,
    Rtol,
    Sets,
    StiffnessOpt,
    Threads,
    _omega_grid,
    options_model,
)
from geardyn.cli.running import _chain_progress, _locked, _sized, _unwritten
from geardyn.engine.options import (
    CLASSIFICATION,
    DEFAULT_METHOD,
    FREQUENCY_DEFAULTS,
    NOT_SETTLED_HINT,
    UNKNOWN_SETTLED_HINT,
)


def _computed_directions(direction: str) -> int:
    """Directions a sweep computes: a down sweep continues the up chain (geardyn.analysis.sweep)."""
    return 1 if direction == "up" else 2


def _sweep_job(out: Path, as_json: bool, kept: str, label: str | None, job, *args, **kwargs) -> dict:
    """Run a sweep job holding the lock on `out`, with a progress bar (per stiffness model, or
    one named `label`); Ctrl-C ends it saying where the finished chains are kept."""
    with _locked(out), _chain_progress(as_json) as bar:
        progress = bar if label is None else (lambda done, total: bar(label, done, total))
        try:
            return _run(job, *args, progress=progress, **kwargs)
        except KeyboardInterrupt:
            _interrupted(
                f"finished chains are kept in {kept}; run again with --resume to continue; {_unwritten(out)}"
            )


@command()
def bifurcation(
    omega: Annotated[
        str, typer.Option("--omega", help="Ω values: start:stop:count or a list a,b,c")
    ] = "0.95:1.0:1001",
    preset: Preset = None,
    config: Config = None,
    sets: Sets = None,
    stiffness: Annotated[
        list[str] | None,
        typer.Option("--stiffness", help="stiffness model(s); give twice (dtvms, fttvms) to overlay"),
    ] = None,
    section: Annotated[str, typer.Option(help="stroboscopic | contact_loss")] = "stroboscopic",
    direction: Annotated[
        str, typer.Option(help="up | down | both (the chain goes up from its lead-in, down from the top)")
    ] = "up",
    transient: Annotated[int, typer.Option(help="mesh periods discarded per value")] = CLASSIFICATION[
        "transient"
    ],
    record: Annotated[int, typer.Option(help="mesh periods recorded per value")] = CLASSIFICATION["record"],
    lyapunov: Annotated[
        int,
        typer.Option(
            "--lyapunov",
            help="periods of the Lyapunov estimate for aperiodic values (0: none; they stay 'aperiodic')",
        ),
    ] = CLASSIFICATION["lyapunov_periods"],
    method: MethodOpt = DEFAULT_METHOD,
    rtol: Rtol = 1e-8,
    threads: Threads = None,
    resume: Resume = False,
    overwrite: Overwrite = False,
    serial: Annotated[
        bool,
        typer.Option(
            "--serial",
            help="compute the continuation chain strictly serially (default: its segments in parallel, "
            "each taken from its speculation only where the true chain lands on the speculation's orbit)",
        ),
    ] = False,
    out: Out = Path("out/bifurcation"),
    as_json: Json = False,
):
    """Bifurcation diagram over Ω: Poincaré points, motion classes, intervals, disengagement."""
    from geardyn.jobs import commands as jobs
    from geardyn.jobs import sizing

    conf = _resolve(preset, config, sets)
    grid = _omega_grid(omega)
    stiffness = _run(jobs.stiffness_models, conf, stiffness)  # refused before --out is taken
    systems = [_run(jobs.system_of, conf, m) for m in stiffness]
    periods = transient + record + lyapunov
    _sized(out, sizing.bifurcation, systems, grid, _computed_directions(direction), periods, record, threads)
    s = _sweep_job(
        out,
        as_json,
        f"{out}/checkpoint_*/",
        None,
        jobs.bifurcation,
        conf,
        out,
        grid,
        stiffness=stiffness,
        section=section,
        direction=direction,
        transient=transient,
        record=record,
        method=method,
        rtol=rtol,
        lyapunov_periods=lyapunov,
        resume=resume,
        overwrite=overwrite,
        threads=threads,
        speculative=not serial,
    )
    lines = []
    for model, m in s["models"].items():
        for d, runs in m["intervals"].items():
            lines.append(f"{model}, {d} sweep:")
            lines += [f"  {r['motion']:<15} ({r['start']:.4f}, {r['end']:.4f})" for r in runs]
            lines += [f"  {note}" for note in jobs.sweep_notes(m, d, s["omega"])]
    lines.append(f"wrote {len(s['files'])} files to {out}")
    _report(s, as_json, lines)


def _accuracy(grade, f_pb, f_falpha, application_factor):
    """The ISO 6336-1 inputs of the options (exit 2 on a value out of range)."""
    from geardyn.model.iso6336 import IsoAccuracy

    given = {"grade": grade, "f_pb": f_pb, "f_falpha": f_falpha, "application_factor": application_factor}
    return options_model(IsoAccuracy, given)


def _band_lines(bands: list[dict]) -> list[str]:
    """A line per jump of the curve; the other hysteresis bands counted."""
    jumps = [b for b in bands if b["jump"]]
    lines = [] if jumps else ["no jump (the up and down curves agree)"]
    for b in jumps:
        edges = {k: _edge(k, b[f"{k}_bracket"], b) for k in ("lower", "upper")}
        unsettled = f"; {b['unsettled']} of its {b['count']} values not settled" if b["unsettled"] else ""
        lines.append(
            f"jump band Ω ∈ [{b['start']:.4f}, {b['end']:.4f}] ({edges['lower']}, {edges['upper']}): "
            f"up {', '.join(b['up'])}; down {', '.join(b['down'])}; RMS gap {b['rms_gap'] * 1e6:.3g} µm"
            + unsettled
        )
    if len(bands) > len(jumps):
        lines.append(
            f"{len(bands) - len(jumps)} more hysteresis band(s) where the two sweeps settle on different "
            "attractors of about the same RMS (in the JSON)"
        )
    return lines


def _edge(which: str, bracket, band: dict) -> str:
    """How a band's lower or upper edge is known: bracketed, open at the grid's end, or resting
    on a value a sweep did not settle at."""
    if which in band["open_edges"]:
        return f"{which} edge open: the band reaches the end of the grid and may go on beyond it"
    text = f"{which} edge in ({bracket[0]:.4f}, {bracket[1]:.4f})"
    return text + (" on a value not settled" if which in band["unsettled_edges"] else "")


def _peak_line(direction: str, omega, rms, factor, unsettled) -> str:
    """The peak of a sweep's RMS curve; a peak on the first or last value is the grid's end,
    not a peak of the response, and one on a value not settled (in `unsettled`) says so."""
    import numpy as np

    k = int(np.nanargmax(rms))
    notes = ["the end of the grid: the true peak may lie beyond it"] if k in (0, len(omega) - 1) else []
    notes += ["not settled there"] if omega[k] in unsettled else []
    at = f"Ω = {omega[k]:.4f}" + (f" ({'; '.join(notes)})" if notes else "")
    return (
        f"{direction:>4} sweep: peak RMS DTE {rms[k] * 1e6:.4g} µm at {at}; max F/W {np.nanmax(factor):.3f}"
    )


@command("frequency-response")
def frequency_response(
    omega: Annotated[
        str, typer.Option("--omega", help="Ω values: start:stop:count or a list a,b,c")
    ] = FREQUENCY_DEFAULTS["omega"],
    preset: Preset = None,
    config: Config = None,
    sets: Sets = None,
    stiffness: StiffnessOpt = None,
    direction: Annotated[str, typer.Option(help="up | down | both")] = "both",
    transient: Annotated[
        int, typer.Option(help="mesh periods discarded per value (each starts from the last)")
    ] = FREQUENCY_DEFAULTS["transient"],
    record: Annotated[int, typer.Option(help="mesh periods recorded per value")] = FREQUENCY_DEFAULTS[
        "record"
    ],
    lyapunov: Annotated[
        int,
        typer.Option("--lyapunov", help="periods of the Lyapunov estimate for aperiodic values (0: none)"),
    ] = FREQUENCY_DEFAULTS["lyapunov_periods"],
    grade: Annotated[int | None, typer.Option(help="ISO 1328-1 accuracy grade for K_v (default 6)")] = None,
    f_pb: Annotated[float | None, typer.Option("--f-pb", help="base pitch deviation for K_v [µm]")] = None,
    f_falpha: Annotated[
        float | None, typer.Option("--f-falpha", help="profile form deviation for K_v [µm]")
    ] = None,
    application_factor: Annotated[
        float | None, typer.Option("--application-factor", help="K_A for K_v (default 1)")
    ] = None,
    refine: Annotated[
        int, typer.Option(help="narrow each jump edge to 1/(N+1) of the grid step by N values swept there")
    ] = 0,
    rtol: Rtol = 1e-8,
    threads: Threads = None,
    resume: Resume = False,
    overwrite: Overwrite = False,
    out: Out = Path("out/frequency_response"),
    as_json: Json = False,
):
    """Frequency response up and down: RMS and peak-to-peak DTE, max F/W beside ISO K_v, jump bands."""
    from geardyn.jobs import commands as jobs
    from geardyn.jobs import sizing

    conf = _resolve(preset, config, sets)
    grid = _omega_grid(omega)
    accuracy = _accuracy(grade, f_pb, f_falpha, application_factor)
    system = _run(jobs.system_of, conf, stiffness)
    periods = transient + record + lyapunov
    _sized(
        out,
        sizing.frequency_response,
        system,
        grid,
        _computed_directions(direction),
        periods,
        record,
        threads,
    )
    s = _sweep_job(
        out,
        as_json,
        f"{out}/checkpoint/",
        "frequency response",
        jobs.frequency_response,
        conf,
        out,
        grid,
        stiffness=stiffness,
        direction=direction,
        transient=transient,
        record=record,
        lyapunov_periods=lyapunov,
        rtol=rtol,
        threads=threads,
        accuracy=accuracy,
        resume=resume,
        overwrite=overwrite,
        refine=refine,
    )
    import numpy as np

    from geardyn.analysis.intervals import value_ranges

    lines = []
    for d, c in s["curves"].items():
        rms, factor = np.asarray(c["dte_rms_m"], dtype=float), np.asarray(c["dynamic_factor"], dtype=float)
        if np.isfinite(rms).any():
            lines.append(_peak_line(d, s["omega"], rms, factor, s["not_settled"][d]))
        for key, what, hint in (
            ("not_settled", "not settled", NOT_SETTLED_HINT),
            ("settledness_unknown", "of unknown settledness", UNKNOWN_SETTLED_HINT),
        ):
            if s[key][d]:
                lines.append(
                    f"     {len(s[key][d])} of {len(grid)} values {what} (Ω = "
                    f"{value_ranges(grid, s[key][d], more=f'… (all in the JSON: {key})')}): {hint}"
                )
    iso = s["iso"]
    if "n_E1_rpm" in iso:
        lines.append(
            f"ISO 6336-1 K_v: n_E1 = {iso['n_E1_rpm']:.0f} rpm, "
            f"{min(s['iso_kv']):.3f} … {max(s['iso_kv']):.3f}"
        )
    lines += _band_lines(s["jump_bands"])
    lines.append(f"wrote {len(s['files'])} files to {out}")
    _report(s, as_json, lines)


def _config_of(spec: str, sets) -> dict:
    """A compared configuration: a TOML file, or a preset name when no such file exists."""
    from geardyn.config import PRESET_DIR

    path = Path(spec)
    if not path.exists() and (PRESET_DIR / f"{spec}.toml").is_file():
        return _resolve(spec, None, sets)
    return _resolve(None, path, sets)


def _size_compared(resolved: dict, grid, out: Path, threads) -> None:
    """Size the sweep of each compared config (both directions, the frequency response's defaults)."""
    from geardyn.jobs import commands as jobs
    from geardyn.jobs import sizing

    periods = sum(FREQUENCY_DEFAULTS[k] for k in ("transient", "record", "lyapunov_periods"))
    for conf in resolved.values():
        system = _run(jobs.system_of, conf)
        _sized(
            out,
            sizing.frequency_response,
            system,
            grid,
            2,
            periods,
            FREQUENCY_DEFAULTS["record"],
            threads,
        )


@command()
def compare(
    configs: Annotated[
        list[str], typer.Argument(help="two (or more) TOML config files (or preset names) to overlay")
    ],
    sets: Sets = None,
    omega: Annotated[
        str, typer.Option("--omega", help="Ω values of the sweeps: start:stop:count or a list a,b,c")
    ] = FREQUENCY_DEFAULTS["omega"],
    what: Annotated[
        list[str] | None,
        typer.Option("--what", help="tvms | frequency-response | bifurcation (repeatable; default all)"),
    ] = None,
    threads: Threads = None,
    resume: Resume = False,
    overwrite: Overwrite = False,
    out: Out = Path("out/compare"),
    as_json: Json = False,
):
    """Overlay configs (TVMS, frequency response, bifurcation), labelled by config; --set applies to each."""
    from geardyn.jobs import replot

    if len(configs) < 2:
        _fail("compare needs at least two configs")
    seen = [str(Path(c).resolve()) if Path(c).exists() else c for c in configs]
    if twice := next((c for c, r in zip(configs, seen, strict=True) if seen.count(r) > 1), None):
        _fail(f"compare: {twice} is given twice")
    confs = [_config_of(c, sets) for c in configs]
    resolved = dict(zip(replot.labels_of([Path(c) for c in configs], confs), confs, strict=True))
    grid = _omega_grid(omega)
    if {"frequency-response", "bifurcation"} & set(what or replot.COMPARISONS):
        _size_compared(resolved, grid, out, threads)
    s = _sweep_job(
        out,
        as_json,
        f"{out}/checkpoint_*/",
        "compare",
        replot.compare,
        resolved,
        out,
        grid,
        what=tuple(what or replot.COMPARISONS),
        threads=threads,
        resume=resume,
        overwrite=overwrite,
    )
    lines = [f"compared {', '.join(c['label'] for c in s['config'])}"]
    for label, k in s.get("mean_stiffness_N_per_m", {}).items():
        lines.append(f"  {label}: mean k_m {k:.5e} N/m")
    for label, bands in s.get("jump_bands", {}).items():
        jumps = sum(b["jump"] for b in bands)
        lines.append(f"  {label}: {jumps} jump(s) of the frequency response, {len(bands)} hysteresis band(s)")
    lines.append(f"wrote {len(s['files'])} files to {out}")
    _report(s, as_json, lines)
