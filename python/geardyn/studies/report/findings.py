"""The report's further analyses, what the paper did not state: FTTVMS against DTVMS, exact
events against fixed-step RK4, coexisting attractors and bifurcation points by continuation."""

from __future__ import annotations

import numpy as np

from geardyn.analysis.intervals import hysteresis_bands, intervals, run_option
from geardyn.figures import plots
from geardyn.io.datasets import write_netcdf
from geardyn.io.outdir import write_csv
from geardyn.studies.report.basis import system_of
from geardyn.studies.report.document import Report, md_table
from geardyn.studies.report.plan import Resolution, Window
from geardyn.studies.report.route import route_finding

# hysteresis bands of fewer values are counted, not tabulated (all are shaded and in the CSV)
BAND_TABLE_MIN_VALUES = 4


def findings_part(rep: Report, config: dict, bif: dict, res: Resolution, threads, window: Window) -> str:
    """What the paper did not state, each backed by a figure: one ### section each."""
    md = []
    d, f = (bif[m].sel(direction="up") for m in ("dtvms", "fttvms"))
    omega = d.omega.values
    differ = d.motion.values != f.motion.values
    ddiff = np.abs(d.disengagement_ratio.values - f.disengagement_ratio.values)
    fig, ax = plots.figure(6.4, 3.0)
    ax.plot(omega, 100 * ddiff, color="k", lw=1.0, label="|DTVMS − FTTVMS| disengagement")
    ax.scatter(
        omega[differ], np.zeros(differ.sum()), s=6, color="tab:red", label="motion class differs", zorder=3
    )
    ax.set_xlabel("dimensionless mesh frequency Ω")
    ax.set_ylabel("difference (percentage points)")
    ax.set_title("Where FTTVMS and DTVMS disagree")
    plots.legend_below(ax, ncols=2)
    worst = int(np.nanargmax(ddiff)) if np.isfinite(ddiff).any() else 0
    md.append(
        f"### 1. FTTVMS vs DTVMS\n\nThe motion class differs at {int(differ.sum())} of {len(omega)} Ω "
        f"values; the disengagement ratios differ most at Ω = {omega[worst]:.4f} "
        f"({100 * ddiff[worst]:.2f} points).\n\n"
        + rep.figure(
            "finding_fttvms_vs_dtvms",
            fig,
            "Difference of the disengagement ratios of the two stiffness models along the up sweep; red "
            "dots: Ω where their motion classes differ.",
        )
    )
    md.append(rk4_finding(rep, config, res, threads, window))
    md.append(hysteresis_finding(rep, bif["dtvms"]))
    md.append(continuation_finding(rep, config, bif, res))
    if rep.paper:  # the paper's route points are the paper's pair's
        md.append(route_finding(rep, config))
    return "\n\n".join(md)


def rk4_finding(rep: Report, config: dict, res: Resolution, threads, window: Window) -> str:
    """Exact events vs fixed-step RK4 that steps blindly across them (the paper's method)."""
    from geardyn.analysis.sweep import bifurcation

    grid = np.round(np.linspace(window.start, window.stop, res.rk4_points), 6)
    system = system_of(config, "dtvms")
    kw = dict(transient=res.transient, record=res.record, lyapunov_periods=0, threads=threads)
    exact = bifurcation(system, grid, **kw)
    rk4 = bifurcation(system, grid, method="rk4", rtol=1e-8, **kw)  # rtol only sets the period test
    write_netcdf(rk4, rep.out / "data" / "bifurcation_dtvms_rk4.nc")
    return rk4_text(rep, exact, rk4)


def rk4_text(rep: Report, exact, rk4) -> str:
    """The RK4 finding; its step count is the run's own (the dataset's provenance)."""
    steps = int(run_option(rk4, "steps_per_period"))
    agree = int(np.sum(exact.motion.values == rk4.motion.values))
    label = f"RK4, {steps} steps/period, blind"
    fig = plots.plot_bifurcation({f"{run_option(exact, 'method').upper()} + events": exact, label: rk4})
    return (
        "### 2. Exact event handling vs fixed-step RK4\n\nWith a fixed-step Runge–Kutta scheme"
        + rep.if_paper(" (the paper's)")
        + f", here {steps} steps per mesh period with contact events crossed blindly, the motion class "
        f"agrees with the event-exact diagram at {agree} of {rk4.sizes['omega']} Ω values.\n\n"
        + rep.figure(
            "finding_rk4",
            fig,
            f"Up-sweep bifurcation diagrams (DTVMS) integrated with event location and with {label}.",
        )
    )


def hysteresis_finding(rep: Report, ds) -> str:
    """Coexisting attractors: the bands where the up and down sweeps differ (analysis)."""
    from geardyn.analysis.intervals import SECTION_TEST_LEVEL, SEPARATION_GAP, classification_tolerance

    bands = hysteresis_bands(ds)
    write_csv(
        rep.out / "data" / "hysteresis_dtvms.csv",
        ["start", "end", "count", "up", "down"],
        [[b.start, b.end, b.count, " ".join(b.up), " ".join(b.down)] for b in bands],
    )
    wide = [b for b in bands if b.count >= BAND_TABLE_MIN_VALUES]
    narrow = [b for b in bands if b.count < BAND_TABLE_MIN_VALUES]
    n = ds.sizes[ds.attrs["parameter"]]
    text = (
        "### 3. Coexisting attractors\n\nA hysteresis band is a run of Ω values where the up and down "
        "sweeps (DTVMS) settle on different attractors: a different motion class or, for periodic "
        "motion of one period, a different set of Poincaré points (compared order-free, within the "
        f"classification tolerance {classification_tolerance(ds):g} relative to the attractor). Two "
        "aperiodic motions of one class are different when their shares of time separated differ by "
        f"more than {SEPARATION_GAP:g} and their Poincaré points fail a two-sample Kolmogorov–Smirnov "
        f"test at the level {SECTION_TEST_LEVEL:g}. "
        "The dataset keeps both directions (`direction`). "
    )
    if bands:
        text += (
            f"The sweeps differ at {sum(b.count for b in bands)} of {n} Ω values, in {len(bands)} "
            f"band{'s' * (len(bands) > 1)}."
        )
    else:
        text += f"There is no hysteresis band over these {n} Ω values."
    if wide:
        rows = [[f"({b.start:.5f}, {b.end:.5f})", b.count, ", ".join(b.up), ", ".join(b.down)] for b in wide]
        text += f"\n\nBands of at least {BAND_TABLE_MIN_VALUES} values:\n\n" + md_table(
            ["hysteresis band Ω", "values", "up sweep", "down sweep"], rows
        )
    if narrow:
        text += (
            f"\n\n{len(narrow)} narrower band(s) ({sum(b.count for b in narrow)} values) are shaded in the "
            "figure and listed with the others in `data/hysteresis_dtvms.csv`."
        )
    up, dn = ds.sel(direction="up"), ds.sel(direction="down")
    fig = plots.plot_bifurcation({"up sweep": up, "down sweep": dn}, bands=bands)
    return (
        text
        + "\n\n"
        + rep.figure(
            "finding_hysteresis",
            fig,
            "Up and down sweeps (DTVMS) overlaid; shaded: the hysteresis bands, where the two sweeps "
            "settle on different attractors.",
        )
    )


def continuation_finding(rep: Report, config: dict, bif: dict, res: Resolution) -> str:
    from geardyn.analysis.floquet import continue_orbit, periodic_orbit

    system = system_of(config, "dtvms")
    d = bif["dtvms"].sel(direction="up")
    omega, motion = d.omega.values, d.motion.values
    p1 = np.flatnonzero(motion[:-1] == "P-1")  # a branch needs a start below the window's end
    if p1.size == 0:
        return "### 4. Exact bifurcation points\n\nNo P-1 motion in the diagram to start a branch from."
    i = int(p1[0])
    try:
        start = periodic_orbit(system, float(omega[i]), 1, d.final_state.values[i])
        branches = continue_orbit(
            system,
            (float(omega[i]), float(omega[-1])),  # over the window, up to its end
            1,
            start.state,
            step=res.continuation_step,
            switch_period_doubling=True,
        )
    except RuntimeError as exc:
        return f"### 4. Exact bifurcation points\n\nThe branch could not be followed: {exc}"
    runs = intervals(bif["dtvms"], "up")
    rows = []
    for br in branches:
        for p in br.points:
            inside = next(
                ((a.end, b.start) for a, b in zip(runs, runs[1:]) if a.end <= p.omega <= b.start), None
            )
            rows.append(
                [
                    p.kind.replace("_", " "),
                    p.omega_text,
                    f"P-{br.period}",
                    f"({inside[0]:.4f}, {inside[1]:.4f})" if inside else "within a run",
                ]
            )
            if p.kind == "period_doubling":
                rep.compare(
                    f"period doubling by continuation (P-{br.period} branch)",
                    "interval only",
                    float(p.omega),
                    "Fig. 6a",
                    "refined to 1e-8 in Ω; brute-force interval "
                    + (f"({inside[0]:.4f}, {inside[1]:.4f})" if inside else "—"),
                )
    for k, br in enumerate(branches):
        write_netcdf(br.to_dataset(system), rep.out / "data" / f"branch_{k}_P{br.period}.nc")
    write_csv(
        rep.out / "data" / "continuation_points.csv",
        ["kind", "omega", "branch", "brute_force_interval"],
        rows,
    )
    fig = plots.plot_branches(branches, bif["dtvms"])
    return (
        "### 4. Exact bifurcation points\n\nA brute-force sweep"
        + rep.if_paper(" (the paper's method)")
        + " locates bifurcations only as intervals. Continuation of the P-1 orbit (shooting with the "
        "saltation-corrected monodromy matrix, pseudo-arclength through folds) finds them exactly; each "
        "lies in the brute-force interval where the period changes (or explains a jump: a fold ends the "
        "branch):\n\n"
        + md_table(["bifurcation", "Ω", "branch", "brute-force interval"], rows)
        + "\n\n"
        + rep.figure(
            "finding_continuation",
            fig,
            "Continued periodic orbits (maximum δ; solid stable, dashed unstable) over the brute-force "
            "up sweep (grey), bifurcation points marked; below, the largest Lyapunov exponent from the "
            "sweep and ln|μ_max|/n along the branches.",
        )
    )
