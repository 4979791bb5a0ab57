"""The subcommands at one Ω: `geardyn response` (a time history and its figures), `geardyn
disengagement` (time ratios over many steady periods), `geardyn orbit` (a periodic orbit by
shooting, its Floquet multipliers) and `geardyn continue` (that orbit continued in Ω, its
bifurcations)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from geardyn.cli.app import _report, _resolve, _run, command
from geardyn.cli.options import Config, Json, MethodOpt, Omega, Out, Preset, Rtol, Sets, StiffnessOpt
from geardyn.cli.running import _chain_progress, _locked, _sized, _status
from geardyn.engine.options import DEFAULT_METHOD, RESPONSE_PERIODS, RESPONSE_TRANSIENT, SETTLE_MIN_POINTS


@command()
def response(
    omega: Omega = 0.992,
    preset: Preset = None,
    config: Config = None,
    sets: Sets = None,
    stiffness: StiffnessOpt = None,
    transient: Annotated[int, typer.Option(help="mesh periods discarded")] = RESPONSE_TRANSIENT,
    periods: Annotated[
        int | None,
        typer.Option(
            help=f"mesh periods recorded (default {RESPONSE_PERIODS}; with teeth that differ, at least "
            f"{SETTLE_MIN_POINTS} revolutions: what the settledness check needs)"
        ),
    ] = None,
    samples: Annotated[int, typer.Option("--samples", help="samples per mesh period")] = 128,
    method: MethodOpt = DEFAULT_METHOD,
    rtol: Rtol = 1e-8,
    no_csv: Annotated[
        bool,
        typer.Option("--no-csv", help="write no time_series.csv/.parquet (response.nc has every sample)"),
    ] = False,
    csv_stride: Annotated[
        int,
        typer.Option("--csv-stride", help="every N-th sample in time_series.csv/.parquet (default 1: all)"),
    ] = 1,
    out: Out = Path("out/response"),
    as_json: Json = False,
):
    """Dynamic response at one Ω: time history, phase portrait + Poincaré, spectrum, mesh force."""
    from geardyn.engine.options import response_periods
    from geardyn.jobs import commands as jobs
    from geardyn.jobs import sizing

    conf = _resolve(preset, config, sets)
    stride = None if no_csv else csv_stride
    _run(jobs.check_response_counts, samples, stride)
    system = _run(jobs.system_of, conf, stiffness)
    periods = response_periods(system.revolution_period) if periods is None else periods
    _sized(out, sizing.response, system, omega, transient, periods, samples, stride)
    what = f"computing {transient + periods} mesh periods at Ω = {omega:g}, then the figures and files"
    with _locked(out), _status(as_json, what) as quiet, _chain_progress(as_json, unit="rows") as bar:

        def progress(done, total):
            quiet()
            bar("writing time_series.csv", done, total)

        s = _run(
            jobs.response,
            conf,
            out,
            omega,
            stiffness=stiffness,
            transient=transient,
            periods=periods,
            samples_per_period=samples,
            method=method,
            rtol=rtol,
            csv_stride=stride,
            progress=progress,
        )
    _report(
        s,
        as_json,
        [
            f"Ω = {s['omega']:.5f} ({s['rpm']:.0f} rpm, {s['stiffness_model']}), {s['periods']} periods "
            f"after {s['transient']}",
            *jobs.motion_lines(s),
            jobs.settled_part_line(s),
            f"disengagement ratio  {jobs.ratio_text(s, 'disengagement_ratio', 4)}   "
            f"back-side ratio {jobs.ratio_text(s, 'back_side_ratio', 4)}",
            f"impacts per period   {jobs.ratio_text(s, 'impacts_per_period', 3)}   distinct Poincaré points "
            f"{s['distinct_strobe_points']}",
            f"DTE δ − δ_s          RMS {s['dte_rms_m'] * 1e6:.4g} µm, peak-to-peak "
            f"{s['dte_ptp_m'] * 1e6:.4g} µm; max F / W {s['dynamic_factor']:.3f}",
            *jobs.skipped_lines(s),
            f"wrote {len(s['files'])} files to {out}  ({s['core_time_s']:.2f} s in the core)",
        ],
    )


@command()
def disengagement(
    omega: Omega = 0.95,
    preset: Preset = None,
    config: Config = None,
    sets: Sets = None,
    stiffness: StiffnessOpt = None,
    periods: Annotated[int, typer.Option(help="steady mesh periods measured")] = 100_000,
    transient: Annotated[int, typer.Option(help="mesh periods discarded first")] = RESPONSE_TRANSIENT,
    rtol: Rtol = 1e-8,
    out: Out = Path("out/disengagement"),
    as_json: Json = False,
):
    """Disengagement (separated) and back-side time ratios over many steady mesh periods."""
    from geardyn.jobs import commands as jobs
    from geardyn.jobs import sizing

    conf = _resolve(preset, config, sets)
    _sized(out, sizing.disengagement, omega, transient, periods)
    with _locked(out), _status(as_json, f"{transient + periods} mesh periods at Ω = {omega:g}"):
        s = _run(
            jobs.disengagement,
            conf,
            out,
            omega,
            periods=periods,
            transient=transient,
            stiffness=stiffness,
            rtol=rtol,
        )
    _report(
        s,
        as_json,
        [
            f"Ω = {s['omega']:.5f} ({s['rpm']:.0f} rpm), {s['periods']} periods after {s['transient']}, "
            f"{s['stiffness_model']}",
            *jobs.motion_lines(s),
            jobs.settled_part_line(s),
            f"disengagement ratio  {jobs.ratio_text(s, 'disengagement_ratio', 6)}",
            f"back-side ratio      {jobs.ratio_text(s, 'back_side_ratio', 6)}",
            f"impacts per period   {jobs.ratio_text(s, 'impacts_per_period', 4)}",
            f"core time            {s['core_time_s']:.3f} s",
            f"wrote {out / 'disengagement.json'}",
        ],
    )


@command()
def orbit(
    omega: Omega = 0.95,
    period: Annotated[int, typer.Option(help="period n of the orbit (mesh periods)")] = 1,
    preset: Preset = None,
    config: Config = None,
    sets: Sets = None,
    stiffness: StiffnessOpt = None,
    out: Out = Path("out/orbit"),
    as_json: Json = False,
):
    """Periodic orbit by shooting: Floquet multipliers, stability, impact sequence."""
    from geardyn.jobs import commands as jobs
    from geardyn.jobs import sizing

    conf = _resolve(preset, config, sets)
    _sized(out, sizing.orbit, omega, period)
    with _locked(out):
        s = _run(jobs.orbit, conf, out, omega, period, stiffness)
    _report(
        s,
        as_json,
        [
            *(f"warning: {w}" for w in s["warnings"]),
            f"P-{s['period']} orbit at Ω = {s['omega']:.5f}: {'stable' if s['stable'] else 'unstable'}, "
            f"residual {s['residual']:.1e}",
            "|μ| = " + ", ".join(f"{m:.5f}" for m in s["multipliers_abs"]),
            f"largest Lyapunov exponent ln|μ|/n = {s['largest_lyapunov_per_period']:.5f} per mesh period",
            f"events per orbit: {s['impacts']}",
            f"wrote {len(s['files'])} files to {out}",
        ],
    )


@command("continue")
def continue_(
    start: Annotated[float, typer.Option("--from", help="Ω where the branch starts")] = 0.952,
    end: Annotated[float, typer.Option("--to", help="Ω where it ends")] = 0.99,
    period: Annotated[int, typer.Option(help="period n of the starting orbit")] = 1,
    step: Annotated[float, typer.Option(help="arclength step")] = 1e-3,
    preset: Preset = None,
    config: Config = None,
    sets: Sets = None,
    stiffness: StiffnessOpt = None,
    threads: Annotated[int | None, typer.Option(help="threads of the comparison sweep")] = None,
    through_grazing: Annotated[
        bool,
        typer.Option(
            "--through-grazing",
            help="go on past a grazing with the changed impact sequence (stability from the monodromy "
            "with its saltation matrices) instead of ending the branch there",
        ),
    ] = False,
    out: Out = Path("out/continue"),
    as_json: Json = False,
):
    """Continue a periodic orbit in Ω: period doubling, folds, Neimark–Sacker, grazing."""
    from geardyn.jobs import commands as jobs
    from geardyn.jobs import sizing

    conf = _resolve(preset, config, sets)
    system = _run(jobs.system_of, conf, stiffness)  # a refused --stiffness: before --out is taken
    _sized(out, sizing.continuation, system, start, end, period, step, threads)
    what = f"continuing the P-{period} orbit from Ω = {start:g} to {end:g}"
    with _locked(out), _status(as_json, what):
        s = _run(
            jobs.continuation,
            conf,
            out,
            start,
            end,
            period,
            stiffness,
            step=step,
            threads=threads,
            through_grazing=through_grazing,
        )
    _report(
        s,
        as_json,
        [
            f"{p['kind']:<16} Ω = {p['omega_text']}  (P-{p['period']} branch {p['branch']})"
            for p in s["bifurcations"]
        ]
        + [
            f"branch {k} (P-{b['period']}, {b['points']} points): ended: {b['stopped']}"
            for k, b in enumerate(s["branches"])
        ]
        + [f"wrote {len(s['files'])} files to {out}"],
    )
