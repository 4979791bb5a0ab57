"""The report's disengagement ratio by motion state (Fig. 11), aperiodic states over long runs."""

from __future__ import annotations

import numpy as np

from geardyn.figures import plots
from geardyn.io.outdir import write_csv
from geardyn.studies.report.basis import system_of
from geardyn.studies.report.document import PAPER, Report, md_table
from geardyn.studies.report.plan import Resolution
from geardyn.studies.report.responses import representatives

#: How far below the P-1 state the report follows the P-1 branch, looking for a fold.
P1_BELOW = 0.1

#: The motion states of the paper's Fig. 11, with the keys of its values in PAPER.
PAPER_STATES = [
    ("P-1", "d_p1"),
    ("P-2", "d_p2"),
    ("P-4", "d_p4"),
    ("P-8", "d_p8"),
    ("quasi-periodic", "d_qp"),
    ("chaotic", "d_chaos"),
]


def disengagement_part(rep: Report, config: dict, bif: dict, res: Resolution) -> str:
    """Fig. 11: the disengagement ratio by motion state, aperiodic states over long runs."""
    from geardyn.engine.simulate import simulate

    ds = bif["dtvms"].sel(direction="up")
    omega, motion, ratio = ds.omega.values, ds.motion.values, ds.disengagement_ratio.values
    # the paper's states (Fig. 11) for a report compared with it, else those the diagram shows
    shown = {m: om for m, om, _ in representatives(bif["dtvms"])}  # the Ω of each class's response
    states = PAPER_STATES if rep.paper else [(m, None) for m in shown]
    rows, ours, at = [], {}, {}
    system = system_of(config, "dtvms")
    for name, key in states:
        idx = np.flatnonzero(motion == name)
        if idx.size == 0:
            rows.append([name, None, None, "not found in our diagram"])
            ours[name] = None
            rep.compare(
                f"disengagement ratio, {name} [%]",
                PAPER.get(key),
                None,
                "Fig. 11 / Sect. 3.3",
                "this motion does not occur in our DTVMS diagram",
            )
            continue
        # a representative value: where the state's response is shown, else the middle of its values
        i = int(np.argmin(np.abs(omega - shown[name]))) if not rep.paper else idx[idx.size // 2]
        if name in ("quasi-periodic", "chaotic"):
            long = simulate(
                system,
                omega=float(omega[i]),
                transient=res.transient,
                periods=res.aperiodic_periods,
                samples_per_period=0,
                record_events=False,
                initial_state=ds.final_state.values[i],
            )
            value, how = 100 * long.attrs["disengagement_ratio"], f"{res.aperiodic_periods} periods"
        else:
            value, how = 100 * ratio[i], f"{res.record} periods"
        ours[name] = value
        at[name] = float(omega[i])
        rows.append([name, value, f"{omega[i]:.4f}", how])
        rep.compare(
            f"disengagement ratio, {name} [%]",
            PAPER.get(key),
            value,
            "Fig. 11 / Sect. 3.3",
            f"Ω = {omega[i]:.4f}, {how}",
        )
    rep.compare("steady periods used for aperiodic statistics", 100_000, res.aperiodic_periods, "Sect. 3.3")
    header = ["state", "geardyn [%]", "Ω", "basis"]
    if rep.paper:  # the paper's value in the second column
        header.insert(1, "paper [%]")
        rows = [[r[0], PAPER[key], *r[1:]] for r, (_, key) in zip(rows, states)]
    write_csv(
        rep.out / "data" / "disengagement_by_state.csv",
        ["state", "paper_percent", "geardyn_percent", "omega", "basis"]
        if rep.paper
        else ["state", "geardyn_percent", "omega", "basis"],
        rows,
    )
    fig, ax = plots.figure(6.4, 3.4)
    x = np.arange(len(states))
    ours_bars = [ours[n] if ours[n] is not None else 0 for n, _ in states]
    if rep.paper:
        ax.bar(x - 0.2, [PAPER[k] for _, k in states], 0.4, label="paper", color="0.6")
        ax.bar(x + 0.2, ours_bars, 0.4, label="geardyn (DTVMS)", color="tab:red")
    else:
        ax.bar(x, ours_bars, 0.5, label="geardyn (DTVMS)", color="tab:red")
    ax.set_xticks(x, [n for n, _ in states])
    ax.set_ylabel("disengagement ratio (%)")
    ax.set_title("Proportion of disengagement time by motion state")
    plots.legend_below(ax, ncols=2)
    caption = (
        "Share of the time the teeth are apart, by motion state of the DTVMS up sweep ("
        + rep.named("at the middle Ω of each state's values", "at the Ω of each state's response")
        + f"; aperiodic states over {res.aperiodic_periods} periods)"
        + rep.if_paper("; a state absent from our diagram has no bar")
        + "."
    )
    name = rep.named("fig11_disengagement", "disengagement_by_state")
    body = rep.figure(name, fig, caption, "Fig. 11") + "\n\n" + md_table(header, rows)
    if rep.paper and at:
        body += "\n\n" + attractors_part(rep, system, at, res, states)
    return body


def attractors_part(rep: Report, system, at: dict[str, float], res: Resolution, states) -> str:
    """Every attractor at the paper's states: a basin map at each state's Ω, each attractor's
    ratio over the long record, the one closest to the printed ratio; the P-1 branch's
    bifurcations by continuation (a fold, if there is one)."""
    from geardyn.studies.attractors import attractors_by_state, closest

    found = attractors_by_state(system, at, resolution=res.basin_resolution, periods=res.aperiodic_periods)
    printed = {n: PAPER[k] / 100 for n, k in states if n in at}
    near = closest(found, printed)
    rows = []
    for a in found:
        mark = "closest" if near.get(a.state) is a else ""
        rows.append(
            [
                a.state,
                f"{a.omega:.4f}",
                f"A{a.attractor}",
                a.motion,
                100 * a.basin_fraction,
                100 * a.disengagement_ratio,
                PAPER[dict(states)[a.state]],
                mark,
            ]
        )
    for name, a in near.items():
        rep.compare(
            f"disengagement ratio, {name}, closest coexisting attractor [%]",
            100 * printed[name],
            100 * a.disengagement_ratio,
            "Fig. 11 / Sect. 3.3",
            f"A{a.attractor} ({a.motion}) at Ω = {a.omega:.4f}, basin {100 * a.basin_fraction:.1f} % "
            f"of the δ × δ′ plane, {a.periods} periods",
        )
    header = ["state", "Ω", "attractor", "class", "basin [%]", "geardyn [%]", "paper [%]", ""]
    write_csv(
        rep.out / "data" / "attractors_by_state.csv",
        [
            "state",
            "omega",
            "attractor",
            "motion",
            "basin_percent",
            "geardyn_percent",
            "paper_percent",
            "closest",
        ],
        rows,
    )
    text = (
        f"Every coexisting attractor at the states above: a basin map of {res.basin_resolution} × "
        f"{res.basin_resolution} initial states (δ × δ′ at t = 0 around the static deflection, "
        f"docs/basins.md) at each state's Ω, each attractor's ratio over {res.aperiodic_periods} "
        "periods of its own run, the one closest to the paper's value marked."
    )
    if "P-1" in at:
        text += " " + _p1_branch_text(system, at["P-1"], at.get("P-2", at["P-1"] + 0.02) + 0.005)
    return text + "\n\n" + md_table(header, rows)


def _p1_branch_text(system, start: float, end: float) -> str:
    """What continuation finds on the P-1 branch from the P-1 state down by P1_BELOW and up to
    `end`: its bifurcations, a fold among them or not."""
    from geardyn.studies.attractors import p1_branch

    found, ends = [], []
    for to in (max(start - P1_BELOW, 0.05), end):
        try:
            branch = p1_branch(system, (start, to))
        except (ValueError, RuntimeError, ArithmeticError) as exc:  # no orbit to follow there
            ends.append(f"towards Ω = {to:.4f}: {exc}")
            continue
        found += branch["bifurcations"]
        ends.append(f"towards Ω = {to:.4f}: {branch['stopped']}")
    found.sort(key=lambda p: p["omega"])
    events = ", ".join(f"{p['kind'].replace('_', ' ')} at Ω = {p['omega']:.5f}" for p in found)
    fold = "a fold" if any(p["kind"] == "fold" for p in found) else "no fold"
    return (
        f"The P-1 branch, followed by continuation from Ω = {start:.4f} down and up through its "
        f"grazings: {fold} ({events or 'no bifurcation'}; {'; '.join(ends)})."
    )
