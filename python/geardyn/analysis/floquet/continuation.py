"""`continue_orbit`: pseudo-arclength continuation of a periodic orbit in Ω through folds, with
detection of period doubling, fold, Neimark–Sacker and grazing, and branch switching at period
doubling."""

from __future__ import annotations

import math

import numpy as np

from geardyn.analysis.floquet.branches import Branch
from geardyn.analysis.floquet.corrector import _correct, _jac_omega, _residual
from geardyn.analysis.floquet.multipliers import _crossed, _sorted_multipliers, _test_functions
from geardyn.analysis.floquet.refinement import _refine, _refine_grazing
from geardyn.analysis.floquet.shooting import _repeats_after, periodic_orbit
from geardyn.analysis.floquet.tangent import TIGHT, _check_omega, check_shootable, section_flow
from geardyn.model.system import GearBearingSystem


def _orbit_deltas(system, omega, x, period) -> tuple[float, np.ndarray]:
    """The largest δ over the orbit from x and δ at its `period` section points (dimensionless)."""
    from geardyn.engine.simulate import simulate

    ds = simulate(
        system,
        omega=omega,
        transient=0,
        periods=period * system.revolution_period,
        samples_per_period=64,
        initial_state=x,
        record_events=False,
        lyapunov_periods=0,
    )
    return float(ds.delta.max()) / system.scale_length, ds.strobe_delta.values / system.scale_length


def continue_orbit(
    system: GearBearingSystem,
    omega_range: tuple[float, float],
    period: int = 1,
    guess=None,
    *,
    step: float = 2e-3,
    max_points: int = 400,
    refine_tol: float = 1e-8,
    switch_period_doubling: bool = False,
    through_grazing: bool = False,
    solver=TIGHT,
) -> list[Branch]:
    """Follow a periodic orbit in Ω by pseudo-arclength continuation (stable and unstable parts,
    through folds), starting at omega_range[0] towards omega_range[1].

    Detects period doubling, fold and Neimark–Sacker points by sign changes of their test
    functions and refines each by bisection along the branch to `refine_tol` in Ω; detects
    grazing (a change of the impact sequence, or |δ̇| at contact loss → 0), refines it the same
    way and stops there (each point's `tolerance`: half its final bracket); with
    `through_grazing`, records the last orbit before it and goes on with the changed impact
    sequence, its stability from the monodromy of the new sequence (the tangent flow carries the
    saltation matrices of its events), no bifurcation read across the grazing (the multipliers
    jump there). With `switch_period_doubling`, continues the doubled branch from each
    period-doubling point.
    Returns the branches computed (the first is the one asked for).
    """
    check_shootable(system)
    w0, w1 = (_check_omega(w) for w in omega_range)
    if w0 == w1:
        raise ValueError(f"the range of Ω is empty: from {w0:g} to {w1:g} (give two different ends)")
    if not (isinstance(step, int | float) and math.isfinite(step) and 0 < step <= 1):
        raise ValueError(f"step = {step!r}: the arclength step must be a number in (0, 1]")
    orbit = periodic_orbit(system, w0, period, guess, solver=solver)
    n = len(orbit.state)
    direction = 1.0 if w1 > w0 else -1.0
    z = np.append(orbit.state, w0)
    tangent = np.zeros(n + 1)
    tangent[-1] = direction
    branch = Branch(period, revolution_period=system.revolution_period, length_scale=system.scale_length)
    branches = [branch]

    def record(zz, m):
        mu = _sorted_multipliers(m)
        branch.omega.append(float(zz[-1]))
        branch.states.append(zz[:-1].copy())
        branch.multipliers.append(mu)
        branch.stable.append(bool(np.max(np.abs(mu)) < 1))
        peak, section = _orbit_deltas(system, zz[-1], zz[:-1], period)
        branch.max_delta.append(peak)
        branch.section_delta.append(section)
        return mu

    g, m, raw = _residual(system, period, z, solver)
    mu = record(z, m)
    events = tuple(raw["event_counts"])
    shift = _half_shift(system, period, z, solver)
    prev_tests = _test_functions(mu)
    lo, hi = sorted((w0, w1))

    def inside(w: float) -> bool:
        return lo - 1e-12 <= w <= hi + 1e-12

    ds = step
    for _ in range(max_points):
        # tangent: null vector of [G_x − I | G_Ω], oriented along the previous tangent
        jac = np.hstack([m - np.eye(n), _jac_omega(system, period, z, solver)[:, None]])
        t = np.linalg.svd(jac)[2][-1]
        t = t if t @ tangent >= 0 else -t
        tangent = t
        # never predict beyond the end of the range: shorten the step to land on it
        if (z[-1] + ds * t[-1] - w1) * direction > 0:
            ds = (w1 - z[-1]) / t[-1]
        # predictor + corrector
        corrected = _correct(system, period, z + ds * t, t, solver)
        if corrected is None:
            if ds < 1e-6:
                branch.stopped = f"corrector failed at Ω = {z[-1]:.6f} (no orbit found near the branch)"
                break
            ds *= 0.5
            continue
        zc, mc, rawc = corrected
        if period > 1 and (d := _repeats_after(system, zc[-1], zc[:-1], period, 1e-7, solver)) < period:
            # the corrector fell onto the P-d orbit (run n/d times): a step too long near a grazing
            # or a turn, else the branch merges into it (inverse period doubling)
            if ds < 1e-6:
                branch.stopped = f"merged into the P-{d} orbit at Ω = {zc[-1]:.6f}"
                break
            ds *= 0.5
            continue
        new_shift = _half_shift(system, period, zc, solver)
        if shift is not None and new_shift @ shift < 0:
            # the half-period shift reversed: the step went through the P-(n/2) orbit (inverse
            # period doubling) onto the same orbit's other section point, from which it would
            # retrace the branch. Near the merge |shift|² is linear in Ω: extrapolated to 0
            a, b = shift @ shift, new_shift @ new_shift
            merge = (a * zc[-1] - b * z[-1]) / (a - b) if a != b else z[-1]
            branch.stopped = (
                f"merged into the P-{period // 2} orbit at Ω ≈ {merge:.6f} (inverse period doubling: "
                "where the distance between the orbit's halves extrapolates to 0)"
            )
            break
        if not inside(zc[-1]):
            if (zc[-1] - w1) * direction > 0:  # the corrector stepped past the end: solve at it
                end = periodic_orbit(system, w1, period, zc[:-1], solver=solver)
                zc = np.append(end.state, w1)
                _, mc, rawc = _residual(system, period, zc, solver)
            else:
                branch.stopped = f"the branch folded back out of the range at Ω = {z[-1]:.6f}"
                break
        new_events = tuple(rawc["event_counts"])
        if _grazed(events, new_events, rawc["min_loss_speed"]):
            pt, before = _refine_grazing(system, period, z, zc, events, new_events, refine_tol, solver)
            record(np.append(before.state, before.omega), before.monodromy)  # the last orbit before it
            branch.points.append(pt)
            if not through_grazing:
                branch.stopped = f"grazing at Ω = {pt.omega_text} ({pt.note})"
                break
            events, prev_tests = new_events, _test_functions(_sorted_multipliers(mc))
        mu = _sorted_multipliers(mc)
        tests = _test_functions(mu)
        for kind in ("period_doubling", "fold", "neimark_sacker"):
            if _crossed(kind, prev_tests, tests):
                pt = _refine(system, period, z, zc, kind, refine_tol, solver)
                if not inside(pt.omega):
                    continue
                branch.points.append(pt)
                if kind == "period_doubling" and switch_period_doubling:
                    branches += _switch_branch(
                        system, pt, period, w1, step, max_points, refine_tol, solver, through_grazing
                    )
        z, m, raw, prev_tests, shift = zc, mc, rawc, tests, new_shift
        record(z, m)
        if (z[-1] - w1) * direction >= -1e-12:
            branch.stopped = f"reached the end of the range, Ω = {w1:g}"
            break
        ds = min(step, ds * 1.5)
    else:  # the Ω where the budget ran out, not where the branch started
        branch.stopped = f"{max_points} points computed (max_points), at Ω = {z[-1]:.6f}"
    return branches


def _half_shift(system, period, z, solver) -> np.ndarray | None:
    """P^{n/2}(x) − x at z = (x, Ω) for an even period n (None for odd): it vanishes where the
    P-n orbit merges into the P-(n/2) one and reverses through it."""
    if period % 2:
        return None
    return section_flow(system, z[-1], z[:-1], period // 2, tol=solver)[0] - z[:-1]


def _grazed(events: tuple, counts: tuple, loss_speed: float | None) -> bool:
    """Past a grazing: the impact sequence `counts` differs from the branch's `events`, or a
    contact loss has |δ̇| → 0 (the orbit touches the flank tangentially)."""
    return tuple(counts) != events or (loss_speed is not None and loss_speed < 1e-6)


def _switch_branch(system, pt, period, w1, step, max_points, tol, solver, through_grazing) -> list[Branch]:
    """Start the doubled branch at a period-doubling point: x ± ε v, v the eigenvector of −1."""
    _, m, _ = section_flow(system, pt.omega, pt.state, period, tol=solver)
    vals, vecs = np.linalg.eig(m)
    v = np.real(vecs[:, np.argmin(np.abs(vals + 1))])
    v /= np.linalg.norm(v)
    direction = 1.0 if w1 > pt.omega else -1.0
    for side in (1.0, -1.0):
        for eps in (1e-3, 1e-2):
            w = pt.omega + direction * 10 * tol + direction * 1e-4
            try:
                orb = periodic_orbit(system, w, 2 * period, pt.state + side * eps * v, solver=solver)
            except RuntimeError:
                continue
            p1, _, _ = section_flow(system, w, orb.state, period, tol=solver)
            if np.max(np.abs(p1 - orb.state)) > 1e-6 * max(1.0, np.max(np.abs(orb.state))):  # truly doubled
                return continue_orbit(
                    system,
                    (w, w1),
                    2 * period,
                    orb.state,
                    step=step,
                    max_points=max_points,
                    refine_tol=tol,
                    through_grazing=through_grazing,
                    solver=solver,
                )
    return []
