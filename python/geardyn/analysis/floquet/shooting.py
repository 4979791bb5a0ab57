"""`periodic_orbit`: Newton shooting on the n-period stroboscopic map x = Pⁿ(x), the orbit found
(`PeriodicOrbit`), its minimal period, a guess from a bifurcation dataset and its dataset."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from geardyn.analysis.floquet.multipliers import _sorted_multipliers, multiplier_variables
from geardyn.analysis.floquet.tangent import TIGHT, _check_omega, check_shootable, section_flow, section_state
from geardyn.engine.options import EVENT_KINDS
from geardyn.engine.simulate import initial_state_of
from geardyn.model.system import GearBearingSystem


@dataclass
class PeriodicOrbit:
    """A periodic orbit of the stroboscopic map (period n revolutions of R mesh periods; R = 1
    when the teeth are alike) and its stability."""

    omega: float
    period: int
    state: np.ndarray  # on the section (start of a revolution), dimensionless
    monodromy: np.ndarray
    multipliers: np.ndarray  # Floquet multipliers, largest modulus first
    residual: float
    iterations: int
    impacts: dict  # events per kind over one orbit period
    min_loss_speed: float | None  # smallest |δ̇| (dimensionless) at a contact loss (None: no loss)
    revolution_period: int = 1  # R: mesh periods per period of the section

    @property
    def mesh_periods(self) -> int:
        """n·R: the orbit's period in mesh periods."""
        return self.period * self.revolution_period

    @property
    def stable(self) -> bool:
        return bool(np.max(np.abs(self.multipliers)) < 1.0)

    @property
    def largest_lyapunov(self) -> float:
        """ln|μ_max| / (n R): the largest Lyapunov exponent per mesh period of this orbit."""
        return float(np.log(np.max(np.abs(self.multipliers))) / self.mesh_periods)

    def summary(self) -> dict:
        return {
            "omega": self.omega,
            "period": self.period,
            "revolution_period": self.revolution_period,
            "mesh_periods": self.mesh_periods,
            "stable": self.stable,
            "multipliers_abs": np.abs(self.multipliers).tolist(),
            "multipliers_real": self.multipliers.real.tolist(),
            "multipliers_imag": self.multipliers.imag.tolist(),
            "largest_lyapunov_per_period": self.largest_lyapunov,
            "residual": self.residual,
            "iterations": self.iterations,
            "impacts": self.impacts,
            "min_loss_speed": self.min_loss_speed,
            "state": self.state.tolist(),
        }


def orbit_dataset(system: GearBearingSystem, orbit: PeriodicOrbit, samples_per_period: int = 256):
    """One period of the orbit (n·R mesh periods from its state, with shooting's solver) as
    `simulate` records it, saying what the orbit is: its class is P-n by construction (the
    record-based classification of one period cannot tell), its multipliers (`multiplier_real`,
    `multiplier_imag`, `multiplier_abs`, largest first), stability, residual and the events per
    orbit period in attrs (`impacts_json`); `orbit_json` is the whole summary."""
    from geardyn.engine.options import SETTLED_NAMES, motion_name, section_unit
    from geardyn.engine.simulate import simulate
    from geardyn.io.datasets import to_json

    r = orbit.revolution_period
    ds = simulate(
        system,
        omega=orbit.omega,
        transient=0,
        periods=orbit.mesh_periods,
        samples_per_period=samples_per_period,
        initial_state=orbit.state,
        rtol=TIGHT.rtol,
        atol=TIGHT.atol,
        lyapunov_periods=0,
    )
    ds = ds.assign(multiplier_variables(orbit.multipliers, ("multiplier",)))
    for stale in ("line_fraction", "lyapunov"):
        ds.attrs.pop(stale, None)
    ds.attrs.update(
        motion=motion_name(orbit.period, section_unit(r, r)),
        motion_code=orbit.period,
        settled=SETTLED_NAMES[1],
        settled_note=f"periodic orbit by shooting: |Pⁿ(x) − x| = {orbit.residual:.1e} of the state",
        orbit_period=orbit.period,
        orbit_mesh_periods=orbit.mesh_periods,
        stability="stable" if orbit.stable else "unstable",
        residual=orbit.residual,
        newton_iterations=orbit.iterations,
        largest_lyapunov_per_period=orbit.largest_lyapunov,
        impacts_json=to_json(orbit.impacts, indent=None),
        orbit_json=to_json(orbit.summary(), indent=None),
    )
    return ds


def check_period(period) -> int:
    """The period n of an orbit, in mesh periods: an integer in [1, 256]."""
    if isinstance(period, bool) or not isinstance(period, int) or not 1 <= period <= 256:
        raise ValueError(f"period must be an integer in [1, 256] (mesh periods), got {period!r}")
    return period


def periodic_orbit(
    system: GearBearingSystem,
    omega: float,
    period: int = 1,
    guess=None,
    *,
    transient: int = 300,
    tol: float = 1e-10,
    max_iter: int = 40,
    solver=TIGHT,
) -> PeriodicOrbit:
    """Solve x = Pⁿ(x) by Newton with the exact monodromy matrix (P: the map over a revolution
    of `system.revolution_period` mesh periods, one when the teeth are alike).

    guess: a state on the stroboscopic section (dimensionless; default: the state after
    `transient` periods from the static equilibrium, rounded up to whole revolutions), or a
    bifurcation dataset point via `orbit_guess(ds, omega)`. Raises RuntimeError when Newton
    does not converge.
    """
    check_shootable(system)
    omega = _check_omega(omega)
    check_period(period)
    if guess is None:
        x = section_state(system, omega, transient + 1)
    else:
        x = initial_state_of(system, guess)
    n = len(x)
    scale = max(1.0, float(np.max(np.abs(x))))
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 (reported as the iteration count)
        px, m, raw = section_flow(system, omega, x, period, tol=solver)
        g = px - x
        res = float(np.max(np.abs(g))) / scale
        if res < tol:
            break
        try:
            step = np.linalg.solve(m - np.eye(n), g)
        except np.linalg.LinAlgError:
            raise RuntimeError(
                f"shooting stopped at Ω = {omega} (period {period}): its Newton matrix M − I is "
                f"singular after {it} iterations (residual {res:.2e}): a multiplier at +1, as at a "
                "fold, or a state where the flow does not depend on some coordinate; try another "
                "guess, Ω or period"
            ) from None
        # damped Newton: halve the step while the residual does not decrease (impact sequences
        # change discontinuously far from the orbit)
        lam = 1.0
        for _ in range(8):
            trial = x - lam * step
            pt, _, _ = section_flow(system, omega, trial, period, tol=solver)
            if np.max(np.abs(pt - trial)) / scale < res or lam < 1e-2:
                break
            lam *= 0.5
        x = x - lam * step
    else:
        raise RuntimeError(
            f"shooting did not converge at Ω = {omega} (period {period}): residual {res:.2e} "
            f"after {max_iter} Newton iterations; try another guess or period"
        )
    px, m, raw = section_flow(system, omega, x, period, tol=solver)
    counts = dict(zip(EVENT_KINDS, (int(c) for c in raw["event_counts"])))
    return PeriodicOrbit(
        omega,
        period,
        x,
        m,
        _sorted_multipliers(m),
        float(np.max(np.abs(px - x))) / scale,
        it,
        counts,
        raw["min_loss_speed"],
        system.revolution_period,
    )


def minimal_period(system: GearBearingSystem, orbit: PeriodicOrbit, rel_tol: float = 1e-7) -> int:
    """The smallest d dividing the orbit's period n with P^d(x) = x (to `rel_tol` of the state):
    a "P-3 orbit" of a P-1 attractor is the P-1 orbit, its multipliers cubed."""
    return _repeats_after(system, orbit.omega, orbit.state, orbit.period, max(rel_tol, 10 * orbit.residual))


def _repeats_after(system, omega, x, n: int, rel_tol: float, solver=TIGHT) -> int:
    """The smallest d dividing n with P^d(x) = x to `rel_tol` of the state (n if none)."""
    scale = max(1.0, float(np.max(np.abs(x))))
    for d in (d for d in range(1, n) if n % d == 0):
        px, _, _ = section_flow(system, omega, x, d, tol=solver)
        if np.max(np.abs(px - x)) / scale <= rel_tol:
            return d
    return n


def orbit_guess(ds, omega: float, direction: str = "up") -> np.ndarray:
    """The final state of a bifurcation dataset at the value nearest to Ω (a shooting guess)."""
    sub = ds.sel(direction=direction)
    i = int(np.argmin(np.abs(sub.omega.values - omega)))
    return sub.final_state.values[i]
