"""The sweep objective: the motion classes of a brute-force up-sweep scored against the
paper's sequence, plus the disengagement targets."""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, Field

from geardyn.config import STRICT, quantity
from geardyn.config.calibration import Integrator
from geardyn.engine.options import DEFAULT_METHOD
from geardyn.io.paper import PAPER_SEQUENCE, TARGETS
from geardyn.model.system import GearBearingSystem


def paper_classes(omega: float) -> set[str]:
    for a, b, classes in PAPER_SEQUENCE:
        if a <= omega < b:
            return classes
    return set()


#: Without Lyapunov exponents (too costly for thousands of candidates), the objective scores an
#: aperiodic value as quasi-periodic when the strongest lines of its section's spectrum hold at
#: least this share of the variance, as chaotic otherwise: a proxy for scoring only (what a
#: sweep reports is "aperiodic"; its class needs an exponent).
SPECTRAL_QP_FRACTION = 0.6


def scored_class(motion: str, line_fraction: float) -> str:
    """The class the objective scores (see SPECTRAL_QP_FRACTION)."""
    if motion != "aperiodic":
        return str(motion)
    return "quasi-periodic" if line_fraction >= SPECTRAL_QP_FRACTION else "chaotic"


def agreement(omega: float, motion: str) -> float:
    want = paper_classes(omega)
    if motion in want:
        return 1.0
    periodic = motion.startswith("P-")
    if periodic and any(w.startswith("P-") for w in want):
        return 0.25
    if not periodic and motion != "unresolved" and want & {"quasi-periodic", "chaotic"}:
        return 0.5
    return 0.0


class Settings(BaseModel):
    """The search: its seed and size, and the sweep the objective runs."""

    model_config = STRICT
    seed: int = quantity(2026, ge=0, unit="1", description="random seed of the search")
    budget: int = quantity(480, ge=1, unit="1", description="number of candidate evaluations")
    initial: int = quantity(
        160, ge=1, unit="1", description="Latin-hypercube candidates before the local search"
    )
    points: int = quantity(
        51, ge=2, unit="1", description="Ω values of the objective's sweep over [0.95, 1.0]"
    )
    transient: int = quantity(300, ge=0, unit="mesh periods", description="discarded per Ω value")
    record: int = quantity(64, ge=1, unit="mesh periods", description="recorded per Ω value")
    rtol: float = quantity(1e-7, gt=0, lt=1, unit="1", description="relative tolerance of the sweep")
    integrator: Integrator = Field(DEFAULT_METHOD, description="integration method of the sweep")


DEFAULT_SETTINGS = Settings()


def objective_grid(s: Settings) -> np.ndarray:
    """The Ω values of the objective's sweep: `s.points` over the paper's window [0.95, 1.0]."""
    return np.round(np.linspace(0.95, 1.0, s.points), 6)


def objective(system: GearBearingSystem, s: Settings, threads: int | None = None) -> dict:
    """J and its parts for one candidate (see the module docstring)."""
    from geardyn.analysis.sweep import bifurcation

    grid = objective_grid(s)
    ds = bifurcation(
        system,
        grid,
        transient=s.transient,
        record=s.record,
        lyapunov_periods=0,
        chain_length=len(grid),
        rtol=s.rtol,
        atol=s.rtol * 1e-2,
        method=s.integrator,
        threads=threads,
    )
    up = ds.sel(direction="up")
    motion = np.array([scored_class(m, lf) for m, lf in zip(up.motion.values, up.line_fraction.values)])
    ratio = up.disengagement_ratio.values
    per_interval = []
    for a, b, _ in PAPER_SEQUENCE:
        inside = (grid >= a) & (grid < b)
        if inside.any():
            per_interval.append(np.mean([agreement(w, m) for w, m in zip(grid[inside], motion[inside])]))
    score = float(np.mean(per_interval))
    chaos = np.array([("chaotic" in paper_classes(w)) for w in grid])
    d = {
        "d_p1": float(np.interp(0.950, grid, ratio)),
        "d_p2": float(np.interp(0.967, grid, ratio)),
        "d_chaos": float(np.nanmean(ratio[chaos])),
    }
    misfit = sum(abs(d[k] - TARGETS[k][1]) for k in d) / len(d)
    j = (1.0 - score) + misfit if np.isfinite(misfit) else 2.0 + (1.0 - score)
    return {"objective": float(j), "sequence_score": score, **d, "motion": [str(m) for m in motion]}
