"""Every attractor at a set of named states: which coexisting motion did a published ratio see?

For each state (a name and its Ω) a basin map (`gd.basins`) finds the attractors reached from a
plane of initial states and their basin shares; each attractor's disengagement ratio is measured
over `periods` mesh periods by its own run (as a paper counts it). The P-1 branch is followed by
continuation over the states' window (through grazings), so that a fold on it, if there is one,
is located with the other bifurcations. `closest` picks, per state, the attractor whose ratio is
nearest to a printed one.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass

import numpy as np

from geardyn.analysis.basins import attractor_table, basins
from geardyn.model.system import GearBearingSystem


@dataclass(frozen=True)
class StateAttractor:
    """One attractor found at a state's Ω."""

    state: str
    omega: float
    attractor: int
    motion: str
    settled: bool
    basin_fraction: float
    disengagement_ratio: float
    periods: int
    dte_rms: float  # m

    def row(self) -> dict:
        """As JSON and CSV carry it (the unit in the key)."""
        row = asdict(self)
        row["dte_rms_m"] = row.pop("dte_rms")
        return row


def attractors_by_state(
    system: GearBearingSystem,
    states: Mapping[str, float],
    *,
    resolution: int = 24,
    periods: int = 100_000,
    threads: int | None = None,
    executor="local",
    progress: Callable[[str, int, int], None] | None = None,
) -> list[StateAttractor]:
    """Every attractor of a `resolution`² basin map at each state's Ω, its disengagement ratio over
    `periods` mesh periods (after the basin map's default transient of its own run)."""
    rows = []
    for name, omega in states.items():
        ds = basins(
            system,
            float(omega),
            resolution=resolution,
            attractor_record=periods,
            threads=threads,
            executor=executor,
            progress=None if progress is None else (lambda d, t, n=name: progress(n, d, t)),
        )
        for a in attractor_table(ds):
            rows.append(
                StateAttractor(
                    name,
                    float(omega),
                    a["attractor"],
                    a["motion"],
                    a["settled"],
                    a["basin_fraction"],
                    a["disengagement_ratio"],
                    periods,
                    a["dte_rms_m"],
                )
            )
    return rows


def closest(rows: list[StateAttractor], printed: Mapping[str, float]) -> dict[str, StateAttractor]:
    """Per state with a printed ratio (a fraction), the attractor whose ratio is nearest to it."""
    out = {}
    for name, value in printed.items():
        mine = [r for r in rows if r.state == name and np.isfinite(r.disengagement_ratio)]
        if mine:
            out[name] = min(mine, key=lambda r: abs(r.disengagement_ratio - value))
    return out


def p1_branch(system: GearBearingSystem, window: tuple[float, float], step: float = 2e-3) -> dict:
    """The P-1 branch followed by continuation from window[0] towards window[1] (through
    grazings, which change its impact sequence; started on the orbit a short sweep up to
    window[0] settles on), with its bifurcations: kind (fold, period doubling, Neimark–Sacker,
    grazing) and Ω of each, whether a fold was found, and why it stopped."""
    from geardyn.analysis.floquet import continue_orbit
    from geardyn.jobs.orbits import settled_guess

    start, end = window
    guess = settled_guess(system, start, 1)
    (branch, *_) = continue_orbit(system, (start, end), 1, guess, step=step, through_grazing=True)
    points = [{"kind": p.kind, "omega": float(p.omega), "note": p.note} for p in branch.points]
    return {
        "window": [float(start), float(end)],
        "bifurcations": points,
        "fold": any(p["kind"] == "fold" for p in points),
        "stopped": branch.stopped,
        "omega_range": [float(np.min(branch.omega)), float(np.max(branch.omega))],
    }
