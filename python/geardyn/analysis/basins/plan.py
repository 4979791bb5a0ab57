"""The plan of a basin map: the plane of initial states, the rounds each point is integrated in,
the core options of each round and the cut into chunks — everything a worker needs, picklable."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

import geardyn._core as _core
from geardyn.analysis.maps.axes import _check_int
from geardyn.engine.options import DEFAULT_METHOD, Run, check_omega, plain, solver
from geardyn.io.outdir import fingerprint
from geardyn.model.system import STATE_NAMES, GearBearingSystem

#: The defaults of `gd.basins` and `geardyn basins` (one source for both).
BASIN_DEFAULTS = {
    "resolution": 100,  # grid values per axis
    "record": 32,  # mesh periods of a point's round (SHORT_ROUNDS of them, then doubling)
    "max_periods": 2048,  # mesh periods a point may take to settle before it is "not settled"
    "aperiodic_after": 1024,  # mesh periods before an aperiodic record may count as settled
    "attractor_transient": 100,  # periods of each attractor's own run, before its record
    "attractor_record": 100,  # periods its ratios and DTE are measured over
    "lyapunov_periods": 200,  # periods of an aperiodic attractor's Lyapunov estimate
    "match_tol": 1e-3,  # periodic attractors are one when their section points agree this well
    "cloud_tol": 0.05,  # aperiodic ones when most points lie this close to the other's cloud
    "capture_tol": 1e-2,  # a record ending this close to a known periodic attractor is on it
}
#: Coordinates of the plane besides the state's own: δ and δ′ (dimensionless: over b_c, and
#: ′ = d/dτ with τ = ω_n t), set through the form's relative coordinate x and its rate.
RELATIVE = ("delta", "delta_dot")
ROUND_LYAPUNOV = 64  # periods of an aperiodic record's exponent in a round (after aperiodic_after)
SHORT_ROUNDS = 8  # rounds of `record` periods before the rounds double
CHUNK_POINTS = 256  # points per chunk: ≈ 1–5 s of core time, a unit of progress and resume


@dataclass(frozen=True, eq=False)
class BasinPlan:
    system_json: str
    omega: float
    dims: tuple[str, str]  # the plane's two coordinates (first: rows of the map)
    axes: tuple[tuple[float, ...], tuple[float, ...]]
    base: tuple[float, ...]  # the state every other coordinate keeps (the static equilibrium)
    te_at_start: tuple[float, float]  # e(0), e′(0): δ = x + y1 − y2 − e
    rounds: tuple[Any, ...]  # geardyn._core.Sweep per round (record doubles each round)
    round_periods: tuple[int, ...]
    aperiodic_after: int
    match_tol: float
    cloud_tol: float
    capture_tol: float
    fingerprint: str
    #: attractors known before the chunks run (found on a coarse subgrid by `seeded`): every
    #: chunk starts from them, so its points can be captured from their first rounds
    seeds: tuple = ()

    @property
    def shape(self) -> tuple[int, int]:
        return (len(self.axes[0]), len(self.axes[1]))

    @property
    def points(self) -> int:
        return math.prod(self.shape)

    @property
    def n_chunks(self) -> int:
        return math.ceil(self.points / CHUNK_POINTS)

    # what the chunk driver (geardyn.analysis.maps.drive_chunks) reads: one flat axis of points
    @property
    def values(self) -> tuple[range]:
        return (range(self.points),)

    def chunk_slices(self, chunk: int) -> tuple[slice]:
        return (slice(chunk * CHUNK_POINTS, min((chunk + 1) * CHUNK_POINTS, self.points)),)

    def initial_states(self, flat: np.ndarray) -> np.ndarray:
        """The initial states (rows, dimensionless) of the points with these flat indices
        (C order over the plane: the first coordinate's index is flat // shape[1])."""
        i, j = np.unravel_index(flat, self.shape)
        names = STATE_NAMES[GearBearingSystem.model_validate_json(self.system_json).form]
        y = np.tile(np.asarray(self.base, dtype=float), (len(flat), 1))
        for name, v in zip(self.dims, (np.asarray(self.axes[0])[i], np.asarray(self.axes[1])[j])):
            if name not in RELATIVE:
                y[:, names.index(name)] = v
        for name, v in zip(self.dims, (np.asarray(self.axes[0])[i], np.asarray(self.axes[1])[j])):
            if name in RELATIVE:  # x (or x′) so that δ (or δ′) takes the value, the rest as set
                rate = name == "delta_dot"
                k = len(names) // 2 if rate else 0
                ys = y[:, k : k + 2] if len(names) > 2 else np.zeros((len(flat), 2))
                x = names.index("x_dot" if rate else "x")
                y[:, x] = v + self.te_at_start[int(rate)] - ys[:, 0] + ys[:, 1]
        return y


#: Values per axis of the coarse subgrid the seed attractors are found on.
SEED_VALUES = 8


def coarse(plan: BasinPlan) -> tuple[BasinPlan, tuple[int, int]]:
    """The plan of the coarse subgrid (every k-th value of each axis, at most SEED_VALUES), one
    chunk whose attractors seed the plan's chunks, and the steps k per axis."""
    steps = tuple(-(-len(v) // SEED_VALUES) for v in plan.axes)
    axes = tuple(v[::k] for v, k in zip(plan.axes, steps))
    return dataclasses.replace(plan, axes=axes, fingerprint=f"{plan.fingerprint}-seeds"), steps


def plane_names(form: str) -> tuple[str, ...]:
    """The coordinates a basin plane can span for a form: δ, δ′ and the state's own."""
    return (*RELATIVE, *STATE_NAMES[form])


def default_axis(system: GearBearingSystem, name: str, omega: float, n: int) -> np.ndarray:
    """A plane axis around the static equilibrium: δ over the backlash gap and beyond the static
    deflection (δ_s ± max(2b, 2(δ_s − b)), over b_c), δ′ over the same span times Ω (the rate
    of an oscillation of that amplitude at the mesh frequency), a state coordinate ±1 about its
    static value (its rate ±Ω)."""
    p = system.dimensionless()
    b, load = p["half_backlash"], p["load"]
    reach = max(2 * b, 2 * load)
    if name == "delta":
        lo, hi = b + load - reach, b + load + reach
    elif name == "delta_dot":
        lo, hi = -reach * omega, reach * omega
    else:
        centre = system.static_state()[STATE_NAMES[system.form].index(name)]
        half = omega if name.endswith("_dot") else 1.0
        lo, hi = centre - half, centre + half
    # ends to 12 digits: they print as a user would have typed them (−0.9, not −0.8999999999999999)
    return np.linspace(float(f"{lo:.12g}"), float(f"{hi:.12g}"), n)


def _te_at_start(system: GearBearingSystem, omega: float) -> tuple[float, float]:
    """e(0) and e′(0) (dimensionless, ′ = d/dτ): e(τ) = Σ A cos(r Ω τ + ψ)."""
    te = system.dimensionless()["te"]
    return (
        float(sum(a * math.cos(ph) for _, a, ph in te)),
        float(sum(-a * r * omega * math.sin(ph) for r, a, ph in te)),
    )


def plan_basins(
    system: GearBearingSystem,
    omega: float,
    axes: dict[str, Any],
    *,
    record: int = BASIN_DEFAULTS["record"],
    max_periods: int = BASIN_DEFAULTS["max_periods"],
    aperiodic_after: int = BASIN_DEFAULTS["aperiodic_after"],
    match_tol: float = BASIN_DEFAULTS["match_tol"],
    cloud_tol: float = BASIN_DEFAULTS["cloud_tol"],
    capture_tol: float = BASIN_DEFAULTS["capture_tol"],
    rtol: float | None = None,
    atol: float | None = None,
) -> BasinPlan:
    """Validate the inputs of `basins` and fix the layout (see the package docstring)."""
    if not isinstance(system, GearBearingSystem):
        raise TypeError(f"system must be a GearBearingSystem, got {type(system).__name__}")
    if system.form == "4dof":
        raise ValueError(
            "basins need a form without a neutral rotation: use form='3dof' (the same δ(t); the 4dof "
            "form's rigid-body rotation has no attractor)"
        )
    omega = check_omega(float(omega) if isinstance(omega, np.floating) else omega)
    if not isinstance(axes, dict) or len(axes) != 2:
        raise ValueError(f"axes must give two plane coordinates {{name: values}}, got {axes!r}")
    allowed = plane_names(system.form)
    values = []
    for name, v in axes.items():
        if name not in allowed:
            raise ValueError(f"basin plane coordinate {name!r} is not one of {', '.join(allowed)}")
        arr = np.asarray(v, dtype=float)
        if arr.ndim != 1 or len(arr) < 2 or not np.all(np.isfinite(arr)) or np.any(np.diff(arr) <= 0):
            raise ValueError(f"basin axis {name}: give at least 2 finite values in increasing order")
        values.append(tuple(float(x) for x in arr))
    dims = tuple(axes)
    if {"delta", "x"} <= set(dims) or {"delta_dot", "x_dot"} <= set(dims):
        raise ValueError("δ is set through x (and δ′ through x′): give one of each pair, not both")
    record = _check_int("record", record, 8)
    max_periods = _check_int("max_periods", max_periods, record)
    aperiodic_after = _check_int("aperiodic_after", aperiodic_after, 0)
    for name, v in (("match_tol", match_tol), ("cloud_tol", cloud_tol), ("capture_tol", capture_tol)):
        if isinstance(v, bool) or not isinstance(v, int | float) or not 0 < v < 1:
            raise ValueError(f"{name} must be a number in (0, 1), got {v!r}")
    every = system.revolution_period  # a round must end where the excitation repeats
    record = -(-record // every) * every
    periods, total = [], 0
    while total < max_periods:
        # short rounds first (most points settle within a few), then doubling up to the cap
        r = min(record * 2 ** max(0, len(periods) - SHORT_ROUNDS + 1), max_periods - total)
        r = -(-r // every) * every
        periods.append(r)
        total += r
    run_solver = solver(DEFAULT_METHOD, rtol, atol)
    # each round goes on where the one before stopped: start_period counts the periods before it
    # (the revolution's phase, and the transient the settledness checks ask for)
    before = np.concatenate([[0], np.cumsum(periods)[:-1]]).astype(int)
    rounds = tuple(
        _core.Sweep(
            run=Run(solver=run_solver, transient=0, periods=r, start_period=int(t0), signal=False),
            classify=_core.Classify(
                period_tol=_core.Classify.for_rtol(run_solver.rtol).period_tol,
                max_period=max(1, r // (2 * every)),
                decay_rate=system.decay_rate,
            ),
            section="stroboscopic",
            continuation=False,
            chain_length=1,
            warmup=0,
            # an aperiodic record is settled only with its exponent (a chaotic transient's
            # statistics look stationary too): estimated once it may count
            lyapunov_periods=ROUND_LYAPUNOV if t0 + r >= aperiodic_after else 0,
        )
        for r, t0 in zip(periods, before)
    )
    system_json = system.model_dump_json()
    base = tuple(float(x) for x in system.static_state())
    key = fingerprint(
        "basins",
        system_json,
        omega,
        dims,
        values,
        [plain(r) for r in rounds],
        aperiodic_after,
        match_tol,
        cloud_tol,
        capture_tol,
    )
    return BasinPlan(
        system_json,
        float(omega),
        dims,  # type: ignore[arg-type]
        tuple(values),  # type: ignore[arg-type]
        base,
        _te_at_start(system, omega),
        rounds,
        tuple(periods),
        aperiodic_after,
        float(match_tol),
        float(cloud_tol),
        float(capture_tol),
        key,
    )
