"""Basin-map benchmark: a 200 × 200 plane of initial states (δ × δ′, the default ranges) of the
ks1991 preset at Ω = 0.7, the bistable case of docs/basins.md, on 2 threads; and a 100 × 100
plane of the chen2026 preset at Ω = 0.9 (one P-1 attractor; its slow decay and long transients
make each point dearer).

Against what a user would otherwise use: a brute-force loop of scipy's solve_ivp (DOP853, event
by event: tests/ks1991_reference.py, rtol 1e-9) over the same initial states for the periods
geardyn's points took to settle, on one core (a user's loop), timed on SAMPLE points and scaled
to the plane; and per point on one core for both (geardyn: its summed chunk core time).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

import geardyn as gd
from geardyn.analysis.basins import plan_basins
from geardyn.io.presets import load_config, preset_path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from ks1991_reference import Reference, from_config  # noqa: E402

SAMPLE = 12


def timed(system, omega, resolution):
    t0 = time.perf_counter()
    ds = gd.basins(system, omega, resolution=resolution, threads=2)
    return time.perf_counter() - t0, ds


def scipy_per_point(ds, omega: float) -> float:
    """Seconds of the scipy reference per point, over as many periods as geardyn's point took."""
    params = from_config(load_config(preset_path("ks1991")))
    system = gd.GearBearingSystem.from_preset("ks1991")
    plan = plan_basins(system, omega, {d: ds[d].values for d in ("delta", "delta_dot")})
    flat = np.random.default_rng(0).choice(plan.points, size=SAMPLE, replace=False)
    periods = ds.periods.values.ravel()[flat]
    t0 = time.perf_counter()
    for y0, n in zip(plan.initial_states(flat), periods):
        Reference(params, omega, rtol=1e-9, atol=1e-11).run(y0, int(n), 1, samples=0)
    return (time.perf_counter() - t0) / SAMPLE


def main() -> None:
    ks = gd.GearBearingSystem.from_preset("ks1991")
    wall, ds = timed(ks, 0.7, 200)
    n = ds.attractor.size
    per_point = ds.attrs["core_time_s"] / n
    ref = scipy_per_point(ds, 0.7)
    fractions = ", ".join(
        f"{m} {f:.3f}" for m, f in zip(ds.attractor_motion.values, ds.attractor_basin_fraction.values)
    )
    print("| case | points | wall (2 threads) | core ms per point | mean periods | attractors |")
    print("|---|---|---|---|---|---|")
    print(
        f"| ks1991 Ω 0.7 | {n} | {wall:.1f} s | {1e3 * per_point:.2f} | "
        f"{ds.periods.mean().item():.0f} | {fractions} |"
    )
    paper = gd.GearBearingSystem.from_preset("chen2026")
    wall2, ds2 = timed(paper, 0.9, 100)
    n2 = ds2.attractor.size
    fractions2 = ", ".join(
        f"{m} {f:.3f}" for m, f in zip(ds2.attractor_motion.values, ds2.attractor_basin_fraction.values)
    )
    print(
        f"| chen2026 Ω 0.9 | {n2} | {wall2:.1f} s | {1e3 * ds2.attrs['core_time_s'] / n2:.2f} | "
        f"{ds2.periods.mean().item():.0f} | {fractions2}; not settled {ds2.attrs['not_settled_points']} |"
    )
    print()
    print(
        f"scipy solve_ivp reference (ks1991, same points and periods, one core): {1e3 * ref:.1f} ms per "
        f"point; geardyn {1e3 * per_point:.2f} ms: {ref / per_point:.0f}× faster per core; the "
        f"200 × 200 plane would take the scipy loop {ref * n / 60:.0f} min on one core, geardyn {wall:.1f} s "
        f"on two"
    )


if __name__ == "__main__":
    main()
