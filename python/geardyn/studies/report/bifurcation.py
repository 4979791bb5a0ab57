"""The report's bifurcation diagrams (Fig. 6) of DTVMS and FTTVMS, their runs of motion
classes, and those runs matched against the intervals the paper reports (Sect. 3.2)."""

from __future__ import annotations

import numpy as np

from geardyn.analysis.intervals import dominant, intervals
from geardyn.figures import plots
from geardyn.io.datasets import write_netcdf
from geardyn.io.outdir import write_csv
from geardyn.io.paper import PD_P2
from geardyn.studies.report.basis import models_note, system_of
from geardyn.studies.report.document import Report, md_table
from geardyn.studies.report.interactive import interactive_points
from geardyn.studies.report.plan import Resolution, Window

# A run of ours is put beside a paper interval only if it is at least this long and wide: a
# third of the narrowest interval the paper reports (0.003); shorter runs are "isolated".
MATCH_MIN_VALUES = 4
MATCH_MIN_WIDTH = 1e-3


PAPER_INTERVALS = [  # (model, what, Ω)
    ("DTVMS", "period doubling / inverse period doubling", "(0.956, 0.965)"),
    ("DTVMS", "P-2", "(0.965, 0.969)"),
    ("DTVMS", "P-2 → P-4", "(0.969, 0.972)"),
    ("DTVMS", "P-4 → P-8", "(0.972, 0.976)"),
    ("DTVMS", "quasi-periodic, then chaos", "(0.976, 0.979)"),
    ("DTVMS", "P-4 window in chaos", "(0.986, 0.989)"),
    ("FTTVMS", "P-2 → P-4 point", "0.974"),
    ("FTTVMS", "quasi-periodic", "(0.979, 0.984)"),
    ("FTTVMS", "P-4 window width", "0.008"),
]


def _first(runs, motion, after: float = -np.inf):
    return next((r for r in runs if r.motion == motion and r.start > after), None)


def _transition(runs, a: str, b: str):
    """Ω between the last point of an `a` run and the first of the `b` run right after it."""
    for r0, r1 in zip(runs, runs[1:]):
        if r0.motion == a and r1.motion == b:
            return 0.5 * (r0.end + r1.start)
    return None


def _window_in_chaos(runs, motion="P-4"):
    for r0, r1, r2 in zip(runs, runs[1:], runs[2:]):
        if r0.motion == "chaotic" and r1.motion == motion and r2.motion == "chaotic":
            return r1
    return None


def _isolated(runs, significant, motion: str):
    """What to show when `motion` occurs only in runs too short to match a paper interval:
    a string saying so (where); None when it does not occur at all or also in a long run."""
    blips = [r for r in runs if r.motion == motion]
    if not blips or any(r.motion == motion for r in significant):
        return None
    n = sum(r.count for r in blips)
    where = ", ".join(f"{r.start:.4f}" for r in blips[:3]) + (", …" if len(blips) > 3 else "")
    return f"isolated only: {n} value{'s' * (n > 1)} at Ω = {where}"


def _span(run):
    return (run.start, run.end) if run else None


def _range(significant, runs, motion: str):
    """Our Ω range of the first long run of `motion`, else where it occurs isolated."""
    return _span(_first(significant, motion)) or _isolated(runs, significant, motion)


def _onset(significant, runs, a: str, b: str):
    """Our Ω of the transition a → b between long runs, else where `b` occurs isolated."""
    return _transition(significant, a, b) or _isolated(runs, significant, b)


def _sweep_intervals_table(rep: Report, model: str, runs) -> str:
    rows = [[r.motion, f"({r.start:.4f}, {r.end:.4f})", r.count] for r in runs]
    write_csv(
        rep.out / "data" / f"intervals_{model}.csv",
        ["motion", "start", "end", "count"],
        [[r.motion, r.start, r.end, r.count] for r in runs],
    )
    return f"**{model.upper()}, up sweep** (ours):\n\n" + md_table(["motion", "Ω interval", "values"], rows)


def compare_intervals(rep: Report, runs: dict) -> None:
    """The paper's Sect. 3.2 intervals against ours: only runs of at least MATCH_MIN_VALUES
    values spanning MATCH_MIN_WIDTH count (neighbours of one class merged across shorter
    runs); a class seen only in shorter runs is reported as isolated."""
    sig = {m: dominant(rs, MATCH_MIN_VALUES, MATCH_MIN_WIDTH) for m, rs in runs.items()}
    d, f, d_all, f_all = sig["dtvms"], sig["fttvms"], runs["dtvms"], runs["fttvms"]
    first_nonp1 = next((r for r in d if r.motion != "P-1"), None)
    rep.compare(
        "DTVMS: first departure from P-1 (period doubling)",
        (0.956, 0.965),
        _span(first_nonp1),
        "Fig. 6a",
        f"ours: {first_nonp1.motion}" if first_nonp1 else "",
    )
    rep.compare("DTVMS: period-2 motion", (0.965, 0.969), _range(d, d_all, "P-2"), "Fig. 6a")
    for a, b, paper, within in (
        ("P-2", "P-4", PD_P2["dtvms"], "(0.969, 0.972)"),
        ("P-4", "P-8", 0.974, "(0.972, 0.976)"),
    ):
        rep.compare(f"DTVMS: {a} → {b}", paper, _onset(d, d_all, a, b), "Fig. 6a", f"paper: in {within}")
    rep.compare("DTVMS: quasi-periodic range", (0.976, 0.979), _range(d, d_all, "quasi-periodic"), "Fig. 6a")
    w = _window_in_chaos(d)
    rep.compare(
        "DTVMS: P-4 window inside chaos", (0.986, 0.989), _span(w) or _isolated(d_all, d, "P-4"), "Fig. 6a"
    )
    rep.compare("DTVMS: P-4 window width", 0.003, (w.end - w.start) if w else None, "Fig. 6a")
    rep.compare("FTTVMS: P-2 → P-4 point", PD_P2["fttvms"], _onset(f, f_all, "P-2", "P-4"), "Fig. 6b")
    rep.compare("FTTVMS: quasi-periodic range", (0.979, 0.984), _range(f, f_all, "quasi-periodic"), "Fig. 6b")
    wf = _window_in_chaos(f)
    rep.compare("FTTVMS: P-4 window width", 0.008, (wf.end - wf.start) if wf else None, "Fig. 6b")


def bifurcation_part(rep: Report, config: dict, res: Resolution, threads, window: Window) -> tuple[str, dict]:
    from geardyn.analysis.sweep import bifurcation

    grid = window.grid
    results = {}
    for model in ("dtvms", "fttvms"):
        system = system_of(config, model)
        ds = bifurcation(
            system,
            grid,
            transient=res.transient,
            record=res.record,
            direction="both",
            lyapunov_periods=res.lyapunov,
            threads=threads,
        )
        write_netcdf(ds, rep.out / "data" / f"bifurcation_{model}.nc")
        results[model] = ds
    how = (
        f"{len(grid)} values of Ω, up sweep with continuation, {res.transient} transient and "
        f"{res.record} recorded mesh periods per value"
    )
    md = [models_note(config)] if models_note(config) else []
    md.append(f"Ω from {window.start:.4g} to {window.stop:.4g}: {window.basis}.")
    md += [
        rep.figure(
            rep.named("fig6_bifurcation", "bifurcation"),
            plots.plot_bifurcation({"DTVMS": results["dtvms"], "FTTVMS": results["fttvms"]}, direction="up"),
            f"Bifurcation diagrams of DTVMS and FTTVMS overlaid: stroboscopic δ against Ω ({how}); "
            "below, the disengagement ratio.",
            "Fig. 6",
        )
    ]
    for model, letter in (("dtvms", "a"), ("fttvms", "b")):
        md.append(
            rep.figure(
                rep.named(f"fig6_{model}", f"bifurcation_{model}"),
                plots.plot_bifurcation({model.upper(): results[model]}),
                f"{model.upper()} alone, coloured by motion class (period from the stroboscopic "
                "section; aperiodic values classified by their largest Lyapunov exponent).",
                f"Fig. 6{letter}",
            )
        )
    md.append(
        rep.interactive(
            "bifurcation_dtvms_up",
            interactive_points(results["dtvms"], "up"),
            "The DTVMS up sweep, coloured by motion class: wheel to zoom about the cursor (shift: Ω "
            "only, alt: δ only), drag to pan, double-click or reset for the whole diagram.",
        )
    )
    runs = {m: intervals(results[m], "up") for m in results}
    md += [_sweep_intervals_table(rep, m, rs) for m, rs in runs.items()]
    if rep.paper:
        md.append(
            "**The paper's intervals** (Sect. 3.2):\n\n"
            + md_table(["model", "motion", "Ω"], [list(r) for r in PAPER_INTERVALS])
        )
        compare_intervals(rep, runs)
    return "\n\n".join(md), results
