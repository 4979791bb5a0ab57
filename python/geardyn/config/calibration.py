"""The [calibration] table: the record `geardyn calibrate --write-preset` writes of the search that
produced the values marked calibrated (read by the report, not by computations)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field

from geardyn.engine.options import METHODS
from geardyn.fields import STRICT, quantity
from geardyn.io.paper import FOLD_TARGET, ROUTE_TARGETS, TARGETS

#: An integration method by name (`geardyn.engine.options.METHODS`).
Integrator = Literal[METHODS]


def _optional(unit: str, description: str, **constraints):
    return quantity(None, unit=unit, description=description, **constraints)


def _route_field(name: str):
    (lo, hi), what = {**ROUTE_TARGETS, **FOLD_TARGET}[name]
    return _optional("1", f"route: {what} (paper: in ({lo}, {hi}))")


class CalibrationRecord(BaseModel):
    """The [calibration] table of a preset: the settings and the outcome of the search that
    produced the values marked calibrated (a field of the other objective stays unset)."""

    model_config = STRICT
    method: Literal["sweep", "route"] = Field(
        "sweep", description="the objective: sweep (classes of a brute-force sweep) or route (continuation)"
    )
    seed: int = quantity(ge=0, unit="1", description="random seed of the search")
    budget: int = quantity(ge=1, unit="1", description="number of candidate evaluations")
    initial: int | None = _optional("1", "sweep: Latin-hypercube candidates before the local search", ge=1)
    points: int | None = _optional("1", "sweep: Ω values of the objective's sweep over [0.95, 1.0]", ge=2)
    popsize: int | None = _optional("1", "route: population of differential evolution, per unknown", ge=1)
    step: float | None = _optional("1", "route: Ω step of the continuation", gt=0)
    tol: float | None = _optional("1", "route: Ω accuracy of a located bifurcation", gt=0)
    transient: int = quantity(ge=0, unit="mesh periods", description="discarded per Ω value (per run)")
    record: int = quantity(ge=1, unit="mesh periods", description="recorded per Ω value (per run)")
    rtol: float = quantity(gt=0, lt=1, unit="1", description="relative tolerance of the sweep (the shooting)")
    # a record without it was computed before DOP853 became the default
    integrator: Integrator = Field("dopri5", description="integration method of the search's runs")
    objective: float = quantity(unit="1", description="J of the best candidate (smaller is better)")
    sequence_score: float | None = _optional(
        "1", "sweep: S, agreement of the motion classes with the paper's sequence", ge=0, le=1
    )
    d_p1: float = quantity(
        unit="1",
        description=f"disengagement ratio at Ω = {TARGETS['d_p1'][0]:.3f} (paper: {TARGETS['d_p1'][1]})",
    )
    d_p2: float = quantity(
        unit="1",
        description=f"disengagement ratio at Ω = {TARGETS['d_p2'][0]:.3f} (paper: {TARGETS['d_p2'][1]})",
    )
    d_chaos: float = quantity(
        unit="1",
        description="mean disengagement ratio over the paper's chaotic range "
        f"(paper: {TARGETS['d_chaos'][1]})",
    )
    omega_p1_start: float | None = _route_field("p1_start")
    omega_pd_p1: float | None = _route_field("pd_p1")
    omega_p2_onset: float | None = _route_field("p2_onset")
    omega_pd_p2: float | None = _route_field("pd_p2")
    omega_pd_p4: float | None = _route_field("pd_p4")
    omega_p8_end: float | None = _route_field("p8_end")
    omega_p1_fold: float | None = _route_field("p1_fold")
    bounds: Literal["paper", "wide"] | None = Field(
        None,
        description="route: ranges of the unknowns (wide: TE amplitude to 50 µm, mesh damping 0.005–0.25)",
    )
    fold: bool | None = Field(None, description="route: whether the fold inside P-1 was scored")
    route_notes: list[str] | None = Field(
        None, description="route: the points known to less than tol in Ω, with their brackets and why"
    )
    evaluations: int = quantity(ge=0, unit="1", description="candidates evaluated")
    calibrated: list[str] = Field(description="the [system] keys the search set")
