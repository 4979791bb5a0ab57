"""The pseudo-arclength corrector: the residual G(z) = Pⁿ(x; Ω) − x at z = (x, Ω), its Ω
derivative, and Newton on the hyperplane normal to the branch's tangent."""

from __future__ import annotations

import numpy as np

from geardyn.analysis.floquet.tangent import section_flow


def _residual(system, period, z, solver):
    """G(z) = Pⁿ(x; Ω) − x at z = (x, Ω), the monodromy matrix and the run's record."""
    px, m, raw = section_flow(system, z[-1], z[:-1], period, tol=solver)
    return px - z[:-1], m, raw


def _jac_omega(system, period, z, solver, h=1e-7):
    """∂G/∂Ω at z by central differences; one-sided (second order) within h of an end of the
    core's Ω range, where a central step would leave it."""
    from geardyn.engine.options import OMEGA_MAX, OMEGA_MIN

    dz = np.append(np.zeros(z.size - 1), h)
    g = lambda k: _residual(system, period, z + k * dz, solver)[0]  # noqa: E731
    if z[-1] - h < OMEGA_MIN:
        return (-3 * _residual(system, period, z, solver)[0] + 4 * g(1) - g(2)) / (2 * h)
    if z[-1] + h > OMEGA_MAX:
        return (3 * _residual(system, period, z, solver)[0] - 4 * g(-1) + g(-2)) / (2 * h)
    return (g(1) - g(-1)) / (2 * h)


def _correct(system, period, zp, t, solver, max_iter: int = 12):
    """The branch point on the hyperplane through zp normal to t: Newton on
    [G(z); tᵀ(z − zp)] = 0 (the pseudo-arclength corrector), as (z, monodromy, the run's
    record), or None when it does not converge."""
    n = zp.size - 1
    zc = zp.copy()
    for _ in range(max_iter):
        gc, mc, rawc = _residual(system, period, zc, solver)
        if np.max(np.abs(gc)) < 1e-10 * max(1, np.max(np.abs(zc[:-1]))):
            return zc, mc, rawc
        jc = np.vstack(
            [np.hstack([mc - np.eye(n), _jac_omega(system, period, zc, solver)[:, None]]), t[None, :]]
        )
        zc = zc - np.linalg.solve(jc, np.append(gc, t @ (zc - zp)))
    return None
