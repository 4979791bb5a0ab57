"""Convergence through hundreds of impacts: DOP853 and DOPRI5 with events against fixed-step RK4, blind and
with events.

The paper preset (chen2026-chord: DTVMS, μ = 0.1) at Ω = 0.8 from the static state: the response settles on a
period-1 attractor with a contact loss and a drive-side impact in every mesh period (~400 contact events
in 200 periods) and, per period, three stiffness breakpoints. The attractor contracts errors instead of
amplifying them, so the global error measures the integrator, not chaos. Errors are taken against the
default method (DOP853) at rtol 1e-13 (itself checked against rtol 1e-12): of δ and of the whole state at
the end, and the largest error of δ over the whole run (16 samples per period). Prints the Markdown tables
of docs/convergence.md and writes its figure. Run:
    python examples/convergence_study.py [output.png]      (default docs/figures/convergence.png)
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import geardyn as gd
from geardyn.engine.options import DEFAULT_METHOD
from geardyn.figures.plots import figure, legend_below, save

ROOT = Path(__file__).resolve().parents[1]
OMEGA, PERIODS, SAMPLES = 0.8, 200, 16
RTOLS = [10.0**-k for k in range(4, 13)]  # atol = rtol / 100 (the state is O(1) over b)
STEPS = [2**k for k in range(5, 15)]  # RK4 steps per mesh period, 32 … 16384
REF_RTOL, REF_CHECK = 1e-13, 1e-12  # the reference, and the sweep's tightest run that checks it
DELTA_ROW = np.array([1.0, -1.0, 1.0, 0.0, 0.0, 0.0])  # δ + e = y1 − y2 + x
#: The adaptive methods: name, and the order of their solution (the expected slope against work).
ADAPTIVE = {"dop853": ("DOP853 + events", 8), "dopri5": ("DOPRI5 + events", 5)}
EVENT_COUNTS = ("contact_loss_count", "drive_impact_count", "back_impact_count", "back_release_count")


def run(system, **solver):
    return gd.simulate(
        system,
        omega=OMEGA,
        transient=0,
        periods=PERIODS,
        samples_per_period=SAMPLES,
        record_events=False,
        **solver,
    )


def errors(ds, ref, scale: float) -> dict:
    """Errors against the reference, dimensionless (lengths over b, τ-derivatives over b ω_n)."""
    dy = np.asarray(ds.attrs["final_state"]) - np.asarray(ref.attrs["final_state"])
    return {
        "end_delta": abs(float(DELTA_ROW @ dy)),  # e(t_end) is the same for both: it cancels
        "end_state": float(np.max(np.abs(dy))),
        "max_delta": float(np.max(np.abs(ds.delta.values - ref.delta.values)) / scale),
        "rhs_per_period": ds.attrs["solver_rhs_evals"] / PERIODS,
        "events": sum(int(ds.attrs[k]) for k in EVENT_COUNTS),
    }


def order(x, err, floor: float) -> float:
    """Least-squares slope of log(err) against log(x), over the errors above `floor`."""
    x, err = np.asarray(x, dtype=float), np.asarray(err)
    keep = err > floor
    return float(np.polyfit(np.log(x[keep]), np.log(err[keep]), 1)[0])


def study(system) -> dict:
    scale = system.scale_length
    ref = run(system, method=DEFAULT_METHOD, rtol=REF_RTOL, atol=REF_RTOL / 100)
    res = {m: {} for m in (*ADAPTIVE, "rk4-events", "rk4")}
    for method in ADAPTIVE:
        for rtol in RTOLS:
            res[method][rtol] = errors(run(system, method=method, rtol=rtol, atol=rtol / 100), ref, scale)
    # Fits stop where the reference's own uncertainty (rtol 1e-12 against 1e-13) is within 10×.
    check = res["reference"] = res[DEFAULT_METHOD][REF_CHECK]
    floor = res["floor"] = {k: 10 * check[k] for k in ("end_delta", "end_state", "max_delta")}
    for method in ("rk4-events", "rk4"):
        for n in STEPS:
            res[method][n] = errors(run(system, method=method, steps_per_period=n), ref, scale)
    if min(e["events"] for m in (*ADAPTIVE, "rk4-events") for e in res[m].values()) < 200:
        raise RuntimeError("fewer than 200 contact events in the span: not the regime this study needs")

    def fit(method, x, key):
        return order(x, [e[key] for e in res[method].values()], floor[key])

    h = [1.0 / n for n in STEPS]
    res["orders"] = {}
    for method, (name, _) in ADAPTIVE.items():
        work = [e["rhs_per_period"] for e in res[method].values()]
        res["orders"][name, "error vs rtol"] = {k: fit(method, RTOLS, k) for k in floor}
        res["orders"][name, "error vs RHS evaluations (−p)"] = {k: fit(method, work, k) for k in floor}
    res["orders"] |= {
        ("RK4 + events", "error vs h"): {k: fit("rk4-events", h, k) for k in floor},
        ("RK4 blind", "error vs h"): {k: fit("rk4", h, k) for k in floor},
    }
    return res


def print_tables(res) -> None:
    print(
        f"Ω = {OMEGA}, {PERIODS} mesh periods from the static state; reference {ADAPTIVE[DEFAULT_METHOD][0]} "
        f"rtol {REF_RTOL:g}. "
        "Errors over b (lengths) and b ω_n (velocities).\n"
    )
    print(
        "| method | setting | RHS evals / period | contact events | error δ(t_end) | error state(t_end) "
        f"| max error δ over {PERIODS} periods |"
    )
    print("|---|---|---|---|---|---|---|")
    rows = [(name, f"rtol {k:.0e}", e) for m, (name, _) in ADAPTIVE.items() for k, e in res[m].items()]
    rows += [
        (name, f"{n} steps/period", e)
        for m, name in (("rk4-events", "RK4 + events"), ("rk4", "RK4 blind"))
        for n, e in res[m].items()
    ]
    rows.append(("reference check", f"rtol {REF_CHECK:g} vs {REF_RTOL:g}", res["reference"]))
    for name, setting, e in rows:
        print(
            f"| {name} | {setting} | {e['rhs_per_period']:,.0f} | {e['events']} | {e['end_delta']:.2e} "
            f"| {e['end_state']:.2e} | {e['max_delta']:.2e} |"
        )
    print("\n| method | fit | order from δ(t_end) | from state(t_end) | from max δ error | expected |")
    print("|---|---|---|---|---|---|")
    expected = {"RK4 + events": "4", "RK4 blind": "1"}
    for name, p in ADAPTIVE.values():
        expected[name, "error vs rtol"] = "1 (tolerance proportionality)"
        expected[name, "error vs RHS evaluations (−p)"] = f"−{p}"
    for (method, what), o in res["orders"].items():
        exp = expected.get((method, what)) or expected[method]
        print(
            f"| {method} | {what} | {o['end_delta']:.2f} | {o['end_state']:.2f} | {o['max_delta']:.2f} "
            f"| {exp} |"
        )
    print(
        f"\nfits use the errors above 10× the reference check: δ(t_end) > {res['floor']['end_delta']:.0e}, "
        f"state > {res['floor']['end_state']:.0e}, max δ > {res['floor']['max_delta']:.0e}"
    )


def plot(res, path: Path) -> Path:
    fig, (ax_work, ax_h) = figure(9.6, 4.6, ncols=2)
    styles = {
        "dop853": ("DOP853 + events (default)", "C1", "D", "rtol 1e-4 … 1e-12"),
        "dopri5": ("DOPRI5 + events", "C0", "o", "rtol 1e-4 … 1e-12"),
        "rk4-events": ("RK4 + events", "C2", "s", "32 … 16384 steps/period"),
        "rk4": ("RK4 blind (the paper's)", "C3", "^", "32 … 16384 steps/period"),
    }
    for method, (name, color, marker, sweep) in styles.items():
        e = list(res[method].values())
        ax_work.loglog(
            [r["rhs_per_period"] for r in e],
            [r["end_delta"] for r in e],
            marker=marker,
            color=color,
            label=f"{name}, {sweep}",
        )
    ax_work.axhline(
        res["reference"]["end_delta"],
        color="0.5",
        ls=":",
        lw=1,
        label=f"reference check (rtol {REF_CHECK:g} vs {REF_RTOL:g})",
    )
    events = res[DEFAULT_METHOD][RTOLS[-1]]["events"]
    ax_work.set(
        xlabel="work: RHS evaluations per mesh period",
        ylabel=r"$|\delta(t_{end}) - \delta_{ref}|$ / b",
        title=f"error after {PERIODS} mesh periods ({events} contact events)",
    )
    legend_below(ax_work, ncols=1)

    h = np.array([1.0 / n for n in STEPS])
    for method in ("rk4-events", "rk4"):
        name, color, marker, _ = styles[method]
        e = list(res[method].values())
        ax_h.loglog(
            h, [r["end_delta"] for r in e], marker=marker, color=color, label=f"{name}: at $t_{{end}}$"
        )
        ax_h.loglog(
            h,
            [r["max_delta"] for r in e],
            marker=marker,
            mfc="none",
            ls="--",
            color=color,
            label=f"{name}: max over the run",
        )
    # Reference slopes h^p, 3× above the highest point of the range the order is fitted on.
    for method, p in (("rk4", 1), ("rk4-events", 4)):
        err = np.array([r["max_delta"] for r in res[method].values()])
        keep = err > res["floor"]["max_delta"]
        c = 3 * np.max(err[keep] / h[keep] ** p)
        ax_h.loglog(h[keep], c * h[keep] ** p, color="0.3", lw=0.9, ls=(0, (1, 2)))
        mid = h[keep][len(h[keep]) // 2]
        ax_h.annotate(
            f"slope {p}",
            (mid, c * mid**p),
            textcoords="offset points",
            xytext=(-6, 4),
            ha="right",
            fontsize=8,
            color="0.3",
        )
    ax_h.set(
        xlabel="step size h / T (T the mesh period)",
        ylabel=r"$|\delta - \delta_{ref}|$ / b",
        title="RK4: order of convergence",
        ylim=(1e-16, None),
    )
    legend_below(ax_h, ncols=1)
    return save(fig, path)


def main(out: Path) -> dict:
    res = study(gd.GearBearingSystem.from_preset("chen2026-chord"))
    print_tables(res)
    print(f"\nfigure: {plot(res, out)}")
    return res


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "figures" / "convergence.png")
