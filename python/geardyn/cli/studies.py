"""The studies: `geardyn paper` (the paper reproduced, every figure and number beside its own,
in one report) and `geardyn calibrate` (a search for the unprinted parameters that best
reproduce the paper's reported outcomes)."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Annotated

import typer

from geardyn.cli.app import _fail, _interrupted, _report, _resolve, _run, command
from geardyn.cli.options import (
    Config,
    Json,
    Out,
    Preset,
    Scheduler,
    Sets,
    Threads,
    Workers,
    _omega_grid,
    options_model,
)
from geardyn.cli.running import _cluster, _locked, _sized, _unwritten
from geardyn.io import outdir


@command()
def paper(
    preset: Preset = None,
    config: Config = None,
    sets: Sets = None,
    quick: Annotated[bool, typer.Option("--quick", help="reduced resolution, same code paths (CI)")] = False,
    compare_paper: Annotated[
        bool,
        typer.Option(
            "--compare-paper",
            help="put the paper's numbers beside ours for any config (automatic for a chen2026 preset: "
            "\\[meta].name starting with chen2026 and the paper's \\[pair])",
        ),
    ] = False,
    one_basis: Annotated[
        bool,
        typer.Option(
            "--one-basis",
            help="the chen2026 preset only, without its second part on the paper's own stiffness "
            "(preset chen2026-paper-stiffness, in OUT/paper-stiffness)",
        ),
    ] = False,
    omega: Annotated[
        str | None,
        typer.Option(
            "--omega",
            help="another config only: the Ω values of its diagrams, start:stop:count or a list "
            "(default: around the pair's primary resonance, from a coarse frequency response)",
        ),
    ] = None,
    threads: Threads = None,
    out: Out = Path("report"),
    as_json: Json = False,
):
    """Reproduce the paper: every figure and number beside the paper's, in report/index.html.

    For another config: the same kinds of analysis over the pair's own speed range (around its
    primary resonance, or --omega), one response per motion class found, titled by the config and
    compared with nothing. The chen2026 preset gets a second part on the paper's own stiffness,
    compared side by side."""
    from geardyn.io.paper import PAPER_PRESET
    from geardyn.studies import report

    conf = _resolve(preset, config, sets)
    grid = (
        None if omega is None else _run(report.check_window_request, conf, compare_paper, _omega_grid(omega))
    )
    log = (lambda m: typer.echo(m, err=True)) if as_json else typer.echo
    name = Path(config).stem if config else preset
    both = not one_basis and config is None and not sets and (preset or PAPER_PRESET) == PAPER_PRESET
    _sized(out, report.report_estimate, conf, quick, grid, threads, 2 if both else 1, compare_paper)
    with _locked(out):
        if both:
            s = _run(report.build_both, conf, out, quick=quick, threads=threads, log=log)
        else:
            s = _run(
                report.build,
                conf,
                out,
                quick=quick,
                threads=threads,
                log=log,
                name=name,
                compare_paper=compare_paper,
                omega=grid,
            )
    _report(
        s,
        as_json,
        [
            f"wrote {out}/index.html, {out}/README.md and {len(s['files'])} files "
            f"in {s['timings'].get('both bases', s['timings']['total']):.0f} s"
        ],
    )


@command()
def calibrate(
    preset: Preset = None,
    config: Config = None,
    sets: Sets = None,
    objective: Annotated[
        str,
        typer.Option(
            help="route: bifurcation points by continuation, searched by differential evolution; "
            "sweep: motion classes of a brute-force sweep, Latin hypercube + evolution strategy"
        ),
    ] = "route",
    seed: Annotated[int, typer.Option(help="random seed of the search")] = 2026,
    budget: Annotated[
        int | None,
        typer.Option(
            help="number of candidate evaluations (default: the objective's); route: rounded down to "
            "whole generations of popsize × unknowns, at least one"
        ),
    ] = None,
    initial: Annotated[
        int, typer.Option(help="sweep: Latin-hypercube candidates before the local search")
    ] = 160,
    popsize: Annotated[
        int | None, typer.Option(help="route: population of differential evolution per unknown")
    ] = None,
    bounds: Annotated[
        str | None,
        typer.Option(
            help="route: ranges of the unknowns, paper (as documented) or wide (TE amplitude to 50 µm, "
            "mesh damping 0.005–0.25)"
        ),
    ] = None,
    fold: Annotated[
        bool,
        typer.Option("--fold", help="route: score the fold inside the P-1 motion that the paper names, too"),
    ] = False,
    write_preset: Annotated[
        bool,
        typer.Option(
            "--write-preset",
            help="write the best values into the preset file (python/geardyn/presets/NAME.toml)",
        ),
    ] = False,
    threads: Annotated[
        int | None, typer.Option(help="worker threads (default: all cores; route: candidates at once)")
    ] = None,
    scheduler: Scheduler = None,
    workers: Workers = None,
    resume: Annotated[
        bool,
        typer.Option(
            "--resume",
            help="continue the search in --out from its evaluation log (same inputs; a larger --budget "
            "extends a finished one)",
        ),
    ] = False,
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="discard the evaluation log in --out and start anew")
    ] = False,
    out: Out = Path("out/calibrate"),
    as_json: Json = False,
):
    """Search the unprinted parameters that best reproduce the paper's reported outcomes.

    An interrupted search keeps its evaluations in OUT/evaluations.jsonl: --resume continues it,
    --overwrite discards it, and a run without either refuses; a finished search's log is
    replaced by a new search."""
    from rich.progress import Progress

    from geardyn.config import preset_path
    from geardyn.io.datasets import to_json
    from geardyn.studies import calibrate as cal

    if objective not in ("route", "sweep"):
        _fail(f"--objective {objective!r}: give route or sweep")
    if objective == "sweep" and (scheduler is not None or workers is not None):
        _fail(
            "--scheduler/--workers: the route objective's candidates run on a cluster; the sweep "
            "objective's run one after the other (each on --threads)"
        )
    if write_preset and config is not None:
        _fail("--write-preset writes a built-in preset: use --preset, not --config")
    conf = _resolve(preset, config, sets)
    base = _run(cal.GearBearingSystem.from_config, conf)
    cautions = cal.target_warnings(conf)
    given = {"seed": seed, "budget": budget, "popsize": popsize, "bounds": bounds, "fold": fold or None}
    if objective == "sweep" and (bounds is not None or fold):
        _fail("--bounds/--fold: options of the route objective (--objective route)")
    if objective == "route":
        settings = options_model(cal.RouteSettings, given)
        search, kw = cal.search_route, {"threads": threads or os.cpu_count() or 1}
    else:
        budget = cal.DEFAULT_SETTINGS.budget if budget is None else budget
        settings = options_model(
            cal.Settings, {"seed": seed, "budget": budget, "initial": min(initial, budget)}
        )
        search, kw = cal.calibrate, {"threads": threads}
    log = Path(out) / "evaluations.jsonl"
    _sized(out, cal.search_estimate, base, settings, kw["threads"])
    for caution in () if as_json else cautions:
        typer.echo(f"warning: {caution}", err=True)
    with _locked(out), Progress(disable=as_json) as bar:
        _run(cal.claim_log, log, base, settings, resume=resume, overwrite=overwrite)  # before any work
        task = bar.add_task("calibrate", total=settings.budget)
        try:
            with _cluster(scheduler, workers) as client:
                if client is not None:
                    kw["client"] = client
                result = _run(
                    search,
                    base,
                    settings,
                    log=log,
                    progress=lambda i, n, best: bar.update(
                        task, completed=i, description=f"best J = {best:.4f}"
                    ),
                    **kw,
                )
        except KeyboardInterrupt:
            _interrupted(
                f"the evaluations done are kept in {log} (the same command with --resume continues "
                f"from them); {_unwritten(out, kept=(log.name,))}"
            )
        result["warnings"] = cautions
        outdir.write_text(Path(out) / cal.BEST_FILE, to_json(result))
    written = {"files": outdir.result_files(out)}
    if write_preset:
        cal.write_preset(preset_path(preset or "chen2026"), result)
    _report({**result, **written}, as_json, _calibration_lines(result, seed, out, write_preset))


def _calibration_lines(result: dict, seed: int, out: Path, written: bool) -> list[str]:
    b = result["best"]
    if result.get("method") == "route":
        worst = b["terms"][b["worst_term"]]
        verdict = "≤ 1: within its tolerance" if worst <= 1 else "> 1: outside its tolerance"
        parts = f"  worst term {b['worst_term']} = {worst:.3f} ({verdict})"
    else:
        parts = f"  sequence score {b['sequence_score']:.3f}"
    budget = result["settings"]["budget"]
    return [
        f"best objective J = {b['objective']:.4f} after {result['evaluations']} evaluations (seed {seed})",
        *(
            [
                f"  (--budget {budget}: differential evolution evaluates whole generations of "
                f"--popsize × {len(result['unknowns'])} unknowns)"
            ]
            if result.get("method") == "route" and result["evaluations"] != budget
            else []
        ),
        *[f"  {k} = {v:.6g}" for k, v in b["params"].items()],
        f"{parts}; disengagement P-1 {b['d_p1']:.3f}, P-2 {b['d_p2']:.3f}, chaos {b['d_chaos']:.3f}",
        *[_branch_line(r) for r in b.get("branches", [])],
        *[f"  imprecise {note}" for note in b.get("route_notes", [])],
        f"log: {out}/evaluations.jsonl" + ("; preset updated" if written else ""),
    ]


def _branch_line(branch: dict) -> str:
    """A route branch of a calibration result (`RouteBranch.summary`): where it starts, how it ended."""
    start = branch["start"]
    where = f" from Ω = {start:.6f}" if start is not None and math.isfinite(start) else ""
    return f"  P-{branch['period']} branch{where}: {branch['ended']}"
