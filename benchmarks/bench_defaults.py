"""The paths users take by default, against their targets, in one run.

1. Stiffness models: the chen2026 preset with its DTVMS and with its 8th-order Fourier fit
   (FTTVMS, tabulated like the DTVMS), 3,000 mesh periods at Ω = 0.99 from the static state,
   rtol 1e-8: ns per right-hand-side evaluation (stepper included) and µs per mesh period, the
   two interleaved, best of 5. Target: FTTVMS within 1.2× DTVMS per RHS.
2. `geardyn bifurcation --preset chen2026` with its defaults (1001 values, continuation up,
   Lyapunov exponents for aperiodic values), the whole process (start-up, files, figures) with
   `--threads 1` and `--threads 2`, alternating, best of 2; and `--threads 1` on one core (the
   process pinned to it: its imports on a background thread cannot use the other core then).
   Targets: ≤ 10 s on 2 threads, ≥ 1.8× from 1 to 2.
3. The 100,000-period disengagement run at Ω = 0.95, rtol 1e-8: the core's time. Target ≤ 1.2 s.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import geardyn as gd

OMEGA, PERIODS, REPS = 0.99, 3000, 5
RTOL, ATOL = 1e-8, 1e-10
CLI_REPS, LONG_PERIODS = 2, 100_000


def core_run(system: gd.GearBearingSystem, omega: float, periods: int):
    """A run from the static state with no samples, event log or Lyapunov exponent: the
    integration alone."""
    return gd.simulate(
        system,
        omega=omega,
        transient=0,
        periods=periods,
        samples_per_period=0,
        record_events=False,
        rtol=RTOL,
        atol=ATOL,
        lyapunov_periods=0,
    )


def per_rhs(system: gd.GearBearingSystem) -> tuple[float, float]:
    """(core seconds, RHS evaluations) of one run."""
    ds = core_run(system, OMEGA, PERIODS)
    return ds.attrs["wall_time_s"], ds.attrs["solver_rhs_evals"]


def bench_stiffness_models() -> dict:
    models = {m: gd.GearBearingSystem.from_preset("chen2026", stiffness=m) for m in ("dtvms", "fttvms")}
    runs: dict[str, list[tuple[float, float]]] = {m: [] for m in models}
    for _ in range(REPS):
        for m, system in models.items():
            runs[m].append(per_rhs(system))
    best = {m: min(r) for m, r in runs.items()}
    out = {
        m: {"s": t, "rhs": n, "ns_per_rhs": 1e9 * t / n, "us_per_period": 1e6 * t / PERIODS}
        for m, (t, n) in best.items()
    }
    out["ratio_per_rhs"] = out["fttvms"]["ns_per_rhs"] / out["dtvms"]["ns_per_rhs"]
    return out


#: The CLI runs: label → (--threads, pinned to one core).
CLI_RUNS = {"2": (2, False), "1": (1, False), "1 on 1 core": (1, True)}


def one_core() -> None:
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})


def bench_cli_bifurcation() -> dict:
    exe = Path(sys.executable).with_name("geardyn")
    walls: dict[str, list[float]] = {k: [] for k in CLI_RUNS}
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(CLI_REPS):
            for label, (threads, pinned) in CLI_RUNS.items():
                out = Path(tmp) / f"b-{label.replace(' ', '_')}-{rep}"
                t0 = time.perf_counter()
                subprocess.run(
                    [
                        str(exe),
                        "bifurcation",
                        "--preset",
                        "chen2026",
                        "--threads",
                        str(threads),
                        "--out",
                        str(out),
                    ],
                    check=True,
                    capture_output=True,
                    preexec_fn=one_core if pinned else None,
                )
                walls[label].append(time.perf_counter() - t0)
    best = {k: min(v) for k, v in walls.items()}
    return {
        "wall_s": best,
        "runs": walls,
        "speedup": best["1"] / best["2"],
        "speedup_cores": best["1 on 1 core"] / best["2"],
    }


def bench_long() -> dict:
    ds = core_run(gd.GearBearingSystem.from_preset("chen2026"), 0.95, LONG_PERIODS)
    t = ds.attrs["wall_time_s"]
    return {
        "core_s": t,
        "us_per_period": 1e6 * t / LONG_PERIODS,
        "ns_per_rhs": 1e9 * t / ds.attrs["solver_rhs_evals"],
        "disengagement_ratio": ds.attrs["disengagement_ratio"],
    }


def verdict(ok: bool) -> str:
    return "met" if ok else "**MISSED**"


def main() -> dict:
    load0 = os.getloadavg()[0]
    stiff = bench_stiffness_models()
    cli = bench_cli_bifurcation()
    long = bench_long()
    print("| case | measured | target | |")
    print("|---|---|---|---|")
    for m in ("dtvms", "fttvms"):
        s = stiff[m]
        print(
            f"| {m}, Ω {OMEGA}, {PERIODS} periods | {s['ns_per_rhs']:.1f} ns/RHS, "
            f"{s['us_per_period']:.1f} µs/period | | |"
        )
    r = stiff["ratio_per_rhs"]
    print(f"| FTTVMS / DTVMS per RHS | {r:.2f}× | ≤ 1.2× | {verdict(r <= 1.2)} |")
    w, sp, spc = cli["wall_s"], cli["speedup"], cli["speedup_cores"]
    print(
        f"| `geardyn bifurcation` defaults, 2 threads, whole process | {w['2']:.1f} s | ≤ 10 s "
        f"| {verdict(w['2'] <= 10)} |"
    )
    print(f"| same, 1 thread | {w['1']:.1f} s (speed-up {sp:.2f}×) | ≥ 1.8× | {verdict(sp >= 1.8)} |")
    print(
        f"| same, 1 thread on 1 core | {w['1 on 1 core']:.1f} s (speed-up {spc:.2f}×) | ≥ 1.8× "
        f"| {verdict(spc >= 1.8)} |"
    )
    print(
        f"| 100,000-period disengagement, rtol {RTOL:g} | {long['core_s']:.2f} s core, "
        f"{long['us_per_period']:.1f} µs/period, {long['ns_per_rhs']:.1f} ns/RHS | ≤ 1.2 s | "
        f"{verdict(long['core_s'] <= 1.2)} |"
    )
    print(
        f"\nLoad average at the start {load0:.1f}, at the end {os.getloadavg()[0]:.1f} "
        f"(2-core machine; absolute times grow with it). CLI runs [s]: "
        + "; ".join(f"{k} thread(s) " + ", ".join(f"{x:.1f}" for x in v) for k, v in cli["runs"].items())
    )
    return {"stiffness": stiff, "cli": cli, "long": long}


if __name__ == "__main__":
    main()
