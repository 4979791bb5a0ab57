"""The mesh stiffness subcommands: `geardyn tvms` (the healthy pair's time-varying mesh
stiffness, its Fourier fits and figures) and `geardyn damage` (vibration signatures of a cracked
or spalled tooth against the damage's severity)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from geardyn.cli.app import _fail, _interrupted, _report, _resolve, _run, command
from geardyn.cli.options import Config, Json, Omega, Out, Preset, Rtol, Sets
from geardyn.cli.running import _chain_progress, _locked, _sized, _status, _unwritten
from geardyn.engine.options import DAMAGE_DEFAULTS, NOT_SETTLED_HINT

#: A pitch-point step below this share of the mean stiffness is the round-off of two fitted
#: pieces meeting (the step is exactly 0 without friction), not a step.
STEP_ROUND_OFF = 1e-10


def _step_text(step: float, mean: float) -> str:
    if abs(step) < STEP_ROUND_OFF * mean:
        return f"0 N/m (|step| < {STEP_ROUND_OFF:g} k̄: round-off)"
    return f"{step:.4e} N/m"


def _variant_text(variant: dict) -> str:
    """The options of a TVMS variant that differ from geardyn's model ('default' if none)."""
    from geardyn.model.stiffness import TVMSVariant

    fields = TVMSVariant.model_fields
    changed = [f"{k} = {v}" for k, v in variant.items() if v != fields[k].default]
    return ", ".join(changed) or "default (docs/model.md §3)"


@command()
def tvms(
    preset: Preset = None,
    config: Config = None,
    sets: Sets = None,
    mu: Annotated[
        list[float] | None,
        typer.Option(
            "--mu", help="friction coefficient(s); the first is the main one (default: the preset's)"
        ),
    ] = None,
    order: Annotated[int | None, typer.Option("--order", help="Fourier order (default 8)")] = None,
    out: Out = Path("out/tvms"),
    as_json: Json = False,
):
    """Time-varying mesh stiffness with friction: curves, Fourier table, Figs. 4–5, components."""
    from geardyn.jobs import commands as jobs

    conf = _resolve(preset, config, sets)
    with _locked(out), _status(as_json, "computing the mesh stiffness, its Fourier fits and figures"):
        s = _run(jobs.tvms, conf, out, mus=mu, order=order)
    _report(
        s,
        as_json,
        [
            f"contact ratio        {s['contact_ratio']:.6f}",
            f"TVMS variant         {_variant_text(s['tvms_variant'])}",
            f"mean k_m (μ = {s['mu']:g})    {s['mean_stiffness_N_per_m']:.5e} N/m   "
            f"(min {s['min_stiffness_N_per_m']:.4e}, max {s['max_stiffness_N_per_m']:.4e})",
            *[
                f"pitch-point step μ = {m:<5} {_step_text(v, s['mean_stiffness_N_per_m'])}"
                for m, v in s["pitch_step_N_per_m"].items()
            ],
            f"Fourier free fit     w = {s['fourier_free']['w']:.6f} "
            f"({100 * s['fourier_free']['w_relative_error']:+.4f} % vs z1)",
            f"wrote {len(s['files'])} files to {out}  ({s['wall_time_s']:.2f} s)",
        ],
    )


def _damage_fields(quantity: str, given: dict) -> dict:
    """The damage model's fields of the options given (option → value, None: not given); an
    option of the other damage: exit 2."""
    from geardyn.jobs.commands import DAMAGE_FIELD_OPTIONS, damage_option

    fields = {}
    for q, options in DAMAGE_FIELD_OPTIONS.items():
        for name, option in options.items():
            if given[option] is None:
                continue
            if q != quantity:
                _fail(f"{option} describes a {q.split('_')[0]}: not with {damage_option(quantity)}")
            fields[name] = given[option]
    return fields


@command()
def damage(
    crack_depth: Annotated[
        str | None,
        typer.Option("--crack-depth", help="root crack depths in m: start:stop:count or a list (0: healthy)"),
    ] = None,
    spall_length: Annotated[
        str | None,
        typer.Option("--spall-length", help="spall lengths in m: start:stop:count or a list (0: healthy)"),
    ] = None,
    crack_angle: Annotated[
        float | None,
        typer.Option("--crack-angle", help="crack angle υ to the tooth centre line in ° (default 45)"),
    ] = None,
    spall_start: Annotated[
        float | None,
        typer.Option(
            "--spall-start", help="start of the spall along the path of contact in m (default: pitch point)"
        ),
    ] = None,
    spall_width: Annotated[
        float | None,
        typer.Option("--spall-width", help="share of the face width the spall takes (default 0.5)"),
    ] = None,
    tooth: Annotated[int, typer.Option("--tooth", help="the damaged tooth (0-based, docs/damage.md)")] = 0,
    gear: Annotated[str, typer.Option("--gear", help="pinion | gear: the damaged tooth's gear")] = "pinion",
    omega: Omega = DAMAGE_DEFAULTS["omega"],
    transient: Annotated[
        int, typer.Option(help="revolutions of the damaged gear discarded per case (each from the last)")
    ] = DAMAGE_DEFAULTS["transient"],
    revolutions: Annotated[
        int, typer.Option(help="revolutions of the damaged gear recorded per case")
    ] = DAMAGE_DEFAULTS["revolutions"],
    samples: Annotated[int, typer.Option("--samples", help="samples per mesh period")] = DAMAGE_DEFAULTS[
        "samples"
    ],
    rtol: Rtol = 1e-8,
    preset: Preset = None,
    config: Config = None,
    sets: Sets = None,
    out: Out = Path("out/damage"),
    as_json: Json = False,
):
    """Vibration signatures against damage severity: indicators, shaft-order spectra, mesh stiffness."""
    from geardyn.analysis.intervals import parse_range
    from geardyn.jobs import commands as jobs
    from geardyn.jobs import sizing

    given = {q: v for q, v in (("crack_depth", crack_depth), ("spall_length", spall_length)) if v is not None}
    if len(given) != 1:
        _fail("give one of --crack-depth or --spall-length (the severities of the run, in m)")
    ((quantity, text),) = given.items()
    options = {"--crack-angle": crack_angle, "--spall-start": spall_start, "--spall-width": spall_width}
    fields = _damage_fields(quantity, options)
    try:
        values = parse_range(text)
    except ValueError as exc:
        _fail(f"{jobs.damage_option(quantity)}: {exc}")
    conf = _resolve(preset, config, sets)
    repeat = _run(jobs.damaged_gear_teeth, conf, gear)
    opts = {"transient": transient, "revolutions": revolutions, "samples": samples}
    _sized(out, sizing.damage, omega, len(values), repeat, *opts.values())
    done = [0]
    before = f"building the damaged meshes of {len(values)} cases"
    after = "writing damage.nc, indicators.csv and the figures"
    with (
        _locked(out),
        _status(as_json, before) as quiet,
        _chain_progress(as_json, unit="cases", then=after) as bar,
    ):

        def progress(d, total):
            quiet()
            done[0] = d
            bar("damage", d, total)

        try:
            s = _run(
                jobs.damage,
                conf,
                out,
                quantity,
                values,
                tooth=tooth,
                gear=gear,
                omega=omega,
                transient=transient,
                revolutions=revolutions,
                samples_per_period=samples,
                rtol=rtol,
                progress=progress,
                **fields,
            )
        except KeyboardInterrupt:
            _interrupted(f"{done[0]} of {len(values)} cases were done; {_unwritten(out)}")
    _report(s, as_json, _damage_lines(s, out))


def _damage_lines(s: dict, out: Path) -> list[str]:
    """The console table of a damage study: per case its mesh stiffness, motion and the
    indicators of the DTE ("—" where undefined)."""
    q = s["quantity"]

    def num(x, fmt: str = ".3f") -> str:
        return "—" if x is None or x != x else format(x, fmt)

    lines = [
        f"{q.replace('_', ' ')} on {s['gear']} tooth {s['tooth']}, Ω = {s['omega']:g}, "
        f"{s['revolutions']} revolutions recorded per case; DTE indicators",
        f"{q.split('_')[1] + ' (mm)':>11} {'mean k_m':>10} {'min k_m':>10} {'motion':>16} {'settled':>11} "
        f"{'RMS (µm)':>9} {'kurt.':>6} {'FM0':>6} {'FM4':>7} {'NA4':>7} {'sidebands':>9}",
    ]
    for i, v in enumerate(s[f"{q}_m"]):
        k_mean, k_min = s["mean_mesh_stiffness_N_per_m"][i], s["min_mesh_stiffness_N_per_m"][i]
        lines.append(
            f"{v * 1e3:>11.4g} {k_mean:>10.4e} {k_min:>10.4e} {s['motion'][i]:>16} {s['settled'][i]:>11} "
            f"{s['dte_rms_m'][i] * 1e6:>9.4g} {num(s['dte_kurtosis'][i]):>6} {num(s['dte_fm0'][i]):>6} "
            f"{num(s['dte_fm4'][i]):>7} {num(s['dte_na4'][i]):>7} {num(s['dte_sideband_ratio'][i], '.3e'):>9}"
        )
    unsettled = s["settled"].count("not settled")
    if unsettled:
        lines.append(f"{unsettled} of {len(s['settled'])} cases not settled; {NOT_SETTLED_HINT}")
    lines.append(f"wrote {len(s['files'])} files to {out}  ({s['wall_time_s']:.1f} s)")
    return lines
