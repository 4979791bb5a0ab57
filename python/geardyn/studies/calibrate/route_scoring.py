"""The route objective: the bifurcations located by continuation scored against the paper's
intervals, plus the disengagement targets from short runs on the located branches."""

from __future__ import annotations

import math
import time
from typing import Literal

import numpy as np
from pydantic import BaseModel, Field

from geardyn.config import STRICT, quantity
from geardyn.config.calibration import Integrator
from geardyn.engine.options import DEFAULT_METHOD
from geardyn.io.paper import FOLD_TARGET, ROUTE_TARGETS, TARGETS
from geardyn.model.system import GearBearingSystem

#: Ω range of the route: the paper's Fig. 6.
ROUTE_RANGE = (0.95, 1.0)
#: The Ω of the disengagement targets: P-1 and P-2 as in TARGETS, chaos as the mean over these
#: values of the paper's chaotic ranges (0.979, 0.986) and (0.989, 1.0).
CHAOS_OMEGAS = (0.981, 0.984, 0.992, 0.997)
#: The scales of J's terms: the acceptance tolerances, ±0.003 in Ω and ±5 points of disengagement.
ROUTE_TOL = 0.003
DISENGAGEMENT_TOL = 0.05
#: A bifurcation not found counts as found at the end of the range (Ω = 1.0) plus this much Ω:
#: missing is worse than any point found, and a candidate whose branch failed early is not
#: rewarded for where it failed.
MISSING = 0.005


class RouteSettings(BaseModel):
    """The route objective (continuation) and its search (differential evolution)."""

    model_config = STRICT
    seed: int = quantity(2026, ge=0, unit="1", description="random seed of the search")
    budget: int = quantity(
        10500,
        ge=1,
        unit="1",
        description="candidate evaluations: whole generations of popsize × unknowns, at least one",
    )
    popsize: int = quantity(
        15, ge=1, unit="1", description="population of differential evolution, per unknown"
    )
    step: float = quantity(1e-3, gt=0, le=0.01, unit="1", description="Ω step of the continuation")
    tol: float = quantity(1e-6, gt=0, le=1e-3, unit="1", description="Ω accuracy of a located bifurcation")
    rtol: float = quantity(1e-9, gt=0, lt=1e-6, unit="1", description="relative tolerance of the shooting")
    integrator: Integrator = Field(DEFAULT_METHOD, description="integration method of every run")
    transient: int = quantity(
        150, ge=0, unit="mesh periods", description="discarded before a disengagement run"
    )
    record: int = quantity(64, ge=1, unit="mesh periods", description="recorded by a disengagement run")
    bounds: Literal["paper", "wide"] = Field(
        "paper",
        description="ranges of the unknowns: as documented, or wide (TE amplitude to 50 µm, "
        "mesh damping 0.005–0.25)",
    )
    fold: bool = Field(False, description="score the fold inside the P-1 motion (p1_fold) too")

    def targets(self) -> dict:
        """The route points scored: the paper's route, and its fold inside P-1 when asked for."""
        return {**ROUTE_TARGETS, **(FOLD_TARGET if self.fold else {})}


DEFAULT_ROUTE = RouteSettings()


def route_settings_of(record: dict | None) -> RouteSettings:
    """The route settings a preset's [calibration] table was searched with (its unset ones, and
    all of them for a record of another method, at their defaults; the fold scored)."""
    if not record or record.get("method") != "route":
        return DEFAULT_ROUTE.model_copy(update={"fold": True})
    return RouteSettings(**{k: record[k] for k in RouteSettings.model_fields if record.get(k) is not None})


def _distance(omega: float, interval: tuple[float, float]) -> float:
    lo, hi = interval
    return max(lo - omega, 0.0, omega - hi)


def _start_state(system: GearBearingSystem, omega: float, s: RouteSettings) -> np.ndarray:
    from geardyn.engine.simulate import simulate

    ds = simulate(
        system,
        omega=omega,
        transient=2 * s.transient,
        periods=1,
        samples_per_period=0,
        record_events=False,
        lyapunov_periods=0,
        method=s.integrator,
    )
    return np.asarray(ds.attrs["final_state"])


def _choose(branch):
    """The doubling the route continues from: on P-1 the last one where it loses stability
    before P-2 must be there (0.969), on the others their first one."""
    from geardyn.analysis.route import losing_doublings

    pds = losing_doublings(branch)
    if branch.period == 1:
        before = [p for p in pds if p.omega <= ROUTE_TARGETS["pd_p2"][0][0]]
        return (before or pds or [None])[-1 if before else 0]
    return pds[0] if pds else None


def route_located(branches, tol: float = DEFAULT_ROUTE.tol, fold: bool = False) -> dict:
    """The route.Point of every ROUTE_TARGETS point (None: not found), with its bracket; with
    `fold` also p1_fold, the first fold on the P-1 branch."""
    from geardyn.analysis.route import first_stable, losing_doublings, loss_of_stability

    by_period = {b.period: b for b in branches}
    p1 = by_period[1]
    pds = losing_doublings(p1)
    points = {"p1_start": first_stable(p1, tol), "pd_p1": pds[0] if pds else None, "p2_onset": _choose(p1)}
    for name, period in (("pd_p2", 2), ("pd_p4", 4)):
        br = by_period.get(period)
        pd = losing_doublings(br)[:1] if br is not None and br.orbits and br.orbits[0].stable else []
        points[name] = pd[0] if pd else None
    points["p8_end"] = loss_of_stability(by_period[8]) if 8 in by_period else None
    if fold:
        points["p1_fold"] = next((p for p in p1.points if p.kind == "fold"), None)
    return points


def route_points(branches) -> dict:
    """The located Ω of every ROUTE_TARGETS point (None: not found)."""
    return {k: (p.omega if p else None) for k, p in route_located(branches).items()}


def route_notes(located: dict, tol: float) -> list[str]:
    """One line per route point known to less than `tol` in Ω: its bracket and why."""
    return [
        f"{name}: Ω = {p.omega:.6f} only within ({p.bracket[0]:.6f}, {p.bracket[1]:.6f}), "
        f"{p.width:.1e} wide: {p.note}"
        for name, p in located.items()
        if p is not None and p.bracket is not None and (not p.located or p.width > tol)
    ]


#: The branch on which each route point is looked for (its period).
ROUTE_BRANCH = {"p1_start": 1, "pd_p1": 1, "p2_onset": 1, "pd_p2": 2, "pd_p4": 4, "p8_end": 8, "p1_fold": 1}


def stability_margins(branches, targets: dict = ROUTE_TARGETS) -> dict:
    """For each route point, 1 − max|μ| at best over its paper interval on its branch (0: the
    branch loses stability there; 1: no orbit of the branch there): what grades a missing
    point, so that candidates closer to losing stability in the right place rank higher."""
    by_period = {b.period: b for b in branches}
    margins = {}
    for name, ((lo, hi), _) in targets.items():
        period = ROUTE_BRANCH[name]
        br = by_period.get(period)
        inside = [o for o in (br.orbits if br else []) if lo <= o.omega <= hi]
        margins[name] = min((abs(1 - float(np.max(np.abs(o.multipliers)))) for o in inside), default=1.0)
    return margins


def route_terms(points: dict, margins: dict, targets: dict = ROUTE_TARGETS) -> dict:
    """J's route terms in units of ROUTE_TOL: the distance of each located point to its paper
    interval; a missing point counts as found at the end of the range, plus MISSING, plus
    ROUTE_TOL times its branch's stability margin over the interval (at most 1)."""
    terms = {}
    for name, (interval, _) in targets.items():
        w = points.get(name)
        missing = _distance(ROUTE_RANGE[1], interval) + MISSING + ROUTE_TOL * min(1.0, margins.get(name, 1.0))
        d = _distance(w, interval) if w is not None else missing
        terms[name] = d / ROUTE_TOL
    return terms


def _disengagement(system, omega, state, s: RouteSettings) -> tuple[float, np.ndarray]:
    from geardyn.engine.simulate import simulate

    ds = simulate(
        system,
        omega=omega,
        transient=s.transient,
        periods=s.record,
        samples_per_period=0,
        initial_state=state,
        record_events=False,
        lyapunov_periods=0,
        rtol=1e-7,
        method=s.integrator,
    )
    # the whole record: the objective the calibration was searched with
    return float(ds.attrs["disengagement_ratio_whole_record"]), np.asarray(ds.attrs["final_state"])


def _state_near(branches, omega: float, fallback: np.ndarray) -> np.ndarray:
    """The state of the deepest branch stable at Ω (else of the deepest branch reaching Ω)."""
    for want_stable in (True, False):
        for br in reversed(branches):
            st = br.stable_at(omega)
            if st is not None and (st or not want_stable):
                return br.orbit_near(omega).state
    return fallback


def route_disengagement(system, branches, start: np.ndarray, s: RouteSettings) -> dict:
    """d_p1, d_p2 from short runs started on the located branches; d_chaos the mean over
    CHAOS_OMEGAS of a chain of runs (each from the previous one's end, as an up sweep)."""
    d = {}
    for key in ("d_p1", "d_p2"):
        w = TARGETS[key][0]
        d[key] = _disengagement(system, w, _state_near(branches, w, start), s)[0]
    deepest = branches[-1] if branches[-1].orbits else branches[0]
    state = deepest.orbits[-1].state if deepest.orbits else start
    chaos = []
    for w in CHAOS_OMEGAS:
        ratio, state = _disengagement(system, w, state, s)
        chaos.append(ratio)
    d["d_chaos"] = float(np.mean(chaos))
    return d


def route_objective(system: GearBearingSystem, s: RouteSettings = DEFAULT_ROUTE) -> dict:
    """J and its parts for one candidate, never raising (a failure is a finite penalty):

        J = Σ route terms (distance to the paper's interval / ROUTE_TOL)
            + Σ |d − d_paper| / DISENGAGEMENT_TOL   over P-1, P-2, chaos

    A term ≤ 1 is within the acceptance tolerance."""
    from geardyn.analysis.route import FAILURES, cascade
    from geardyn.engine.options import Solver

    t0 = time.perf_counter()
    w0, w1 = ROUTE_RANGE
    solver = Solver(method=s.integrator, rtol=s.rtol, atol=s.rtol * 1e-2)
    failure = ""
    try:
        start = _start_state(system, w0, s)
        branches = cascade(system, (w0, start), w1, _choose, depth=4, step=s.step, tol=s.tol, solver=solver)
        located = route_located(branches, s.tol, s.fold)
        margins = stability_margins(branches, s.targets())
        d = route_disengagement(system, branches, start, s)
    except FAILURES as exc:  # the start itself failed: every point missing, disengagement unknown
        failure, branches = f"{type(exc).__name__}: {exc}", []
        located, margins = dict.fromkeys(s.targets()), {}
        d = {"d_p1": math.nan, "d_p2": math.nan, "d_chaos": math.nan}
    points = {k: (p.omega if p else None) for k, p in located.items()}
    terms = route_terms(points, margins, s.targets())
    for k, v in d.items():  # an unknown disengagement counts as wrong by 100 %
        terms[k] = (abs(v - TARGETS[k][1]) if math.isfinite(v) else 1.0) / DISENGAGEMENT_TOL
    return {
        "objective": float(sum(terms.values())),
        "worst_term": max(terms, key=terms.get),
        "terms": terms,
        **d,
        **{f"omega_{k}": v for k, v in points.items()},
        "route_brackets": {k: list(p.bracket) if p and p.bracket else None for k, p in located.items()},
        "route_notes": route_notes(located, s.tol),
        "branches": [b.summary() for b in branches],
        "failure": failure,
        "seconds": time.perf_counter() - t0,
    }
