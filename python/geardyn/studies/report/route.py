"""The report's route by continuation on both stiffness models beside the paper's intervals:
the paper reports its FTTVMS route shifted from its DTVMS one (Fig. 6), which a brute-force
diagram can only bracket; continuation locates each point of either route."""

from __future__ import annotations

from geardyn.io.outdir import write_csv
from geardyn.io.paper import FOLD_TARGET, PD_P2, ROUTE_TARGETS, TARGETS
from geardyn.studies.report.basis import models_of, system_of
from geardyn.studies.report.document import Report, md_table

#: The route points shown, in the order of the route (p2_onset, not shown, repeats pd_p1 on
#: these presets), with their labels.
LABELS = {
    "p1_fold": "fold inside P-1",
    "pd_p1": "P-1 → P-2 (period doubling)",
    "pd_p2": "P-2 → P-4",
    "pd_p4": "P-4 → P-8",
    "p8_end": "end of P-8",
}


def _omega(v) -> str:
    return "not found" if v is None else f"{v:.5f}"


def route_finding(rep: Report, config: dict) -> str:
    """### 5: both routes by the route objective's continuation (`geardyn calibrate`'s settings
    of this preset), their shift, and the disengagement ratios measured on the located branches."""
    from geardyn.studies.calibrate import route_objective, route_settings_of

    settings = route_settings_of(config.get("calibration"))
    models = models_of(config)
    got = {role: route_objective(system_of(config, role), settings) for role in ("dtvms", "fttvms")}
    targets = {**ROUTE_TARGETS, **FOLD_TARGET}
    rows, csv_rows = [], []
    for name in LABELS:
        if f"omega_{name}" not in got["dtvms"]:  # the fold, when the preset's search did not score it
            continue
        d, f = got["dtvms"][f"omega_{name}"], got["fttvms"][f"omega_{name}"]
        lo, hi = targets[name][0]
        shift = f"{f - d:+.2e}" if d is not None and f is not None else "—"
        rows.append([LABELS[name], f"({lo:.3f}, {hi:.3f})", _omega(d), _omega(f), shift])
        csv_rows.append([name, lo, hi, d, f])
    for key, label in (("d_p1", "P-1"), ("d_p2", "P-2"), ("d_chaos", "chaos")):
        at, paper = TARGETS[key]
        where = f" at Ω = {at:.3f}" if at else " (mean over the paper's chaotic range)"
        rows.append(
            [
                f"disengagement, {label}{where}",
                f"{100 * paper:.1f} %",
                f"{100 * got['dtvms'][key]:.1f} %",
                f"{100 * got['fttvms'][key]:.1f} %",
                "",
            ]
        )
    write_csv(
        rep.out / "data" / "route_continuation.csv",
        ["point", "paper_low", "paper_high", "omega_dtvms", "omega_fttvms"],
        csv_rows,
    )
    pd2 = (got["dtvms"]["omega_pd_p2"], got["fttvms"]["omega_pd_p2"])
    lo, hi = targets["pd_p2"][0]
    paper = f"P-2 → P-4 at {PD_P2['fttvms']:g} against ({lo:.3f}, {hi:.3f})"
    if None not in pd2:
        rep.compare(
            "FTTVMS − DTVMS shift of P-2 → P-4 by continuation",
            PD_P2["fttvms"] - PD_P2["dtvms"],
            pd2[1] - pd2[0],
            "Fig. 6",
            f"paper: its FTTVMS P-2 → P-4 point {PD_P2['fttvms']:g} against DTVMS's interval "
            f"({lo:.3f}, {hi:.3f})",
        )
    notes = [f"{role.upper()} {n}" for role in ("dtvms", "fttvms") for n in got[role]["route_notes"]]
    return (
        "### 5. The route on both stiffness models, by continuation\n\n"
        f"The paper reports its FTTVMS route shifted from its DTVMS one ({paper}). Each point of "
        "both routes located by the continuation of "
        f"`geardyn calibrate --objective route` (its settings of this preset: step {settings.step:g}, "
        f"tolerance {settings.tol:g} in Ω), DTVMS = `{models['dtvms']}`, FTTVMS = `{models['fttvms']}`; "
        "the disengagement ratios are measured on the located branches as that objective does "
        "(`data/route_continuation.csv`):\n\n"
        + md_table(["route point", "paper", "DTVMS", "FTTVMS", "FTTVMS − DTVMS"], rows)
        + ("\n\nKnown less precisely: " + "; ".join(notes) if notes else "")
    )
