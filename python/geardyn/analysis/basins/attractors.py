"""Attractors as a basin map tells them apart: a settled record's stroboscopic points, one cycle of
them for a P-n motion, a cloud for an aperiodic one; and when two records are on the same one."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Points of an aperiodic record kept to compare it by (its last ones).
CLOUD_POINTS = 256
#: The share of each cloud's points that must lie near the other's for two aperiodic records to
#: be one attractor (a chaotic record of a few hundred points covers its attractor sparsely).
CLOUD_SHARE = 0.25


@dataclass(frozen=True, eq=False)
class Attractor:
    """What a settled record shows of its attractor: its motion code (n ≥ 1: P-n; else an
    aperiodic class), its section points (rows of δ, δ′ and the state: one cycle for P-n, the
    last CLOUD_POINTS otherwise), the state where the record ended (on the attractor, at a
    period boundary) and the flat index of the grid point it came from."""

    code: int
    points: np.ndarray
    final_state: np.ndarray
    first_point: int

    @property
    def periodic(self) -> bool:
        return self.code >= 1


def of_record(code: int, section: np.ndarray, final_state: np.ndarray, point: int) -> Attractor:
    """The attractor a settled record (its section rows, oldest first) is on."""
    rows = section[-code:] if code >= 1 else section[-CLOUD_POINTS:]
    return Attractor(int(code), np.array(rows, dtype=float), np.array(final_state, dtype=float), int(point))


def same(a: Attractor, b: Attractor, match_tol: float, cloud_tol: float) -> bool:
    """Whether two records are on one attractor. Periodic: every section point of each within
    match_tol of one of the other's (whatever period each record was classified with), per
    coordinate, relative to the two cycles' extent (at least 1, as the period test of the
    classification). Aperiodic (any two aperiodic classes: quasi-periodic and chaotic records
    of one set can be told apart only by their exponents): in the (δ, δ′) plane, at least
    CLOUD_SHARE of the points of each within cloud_tol of the union's extent of a point of the
    other."""
    if a.periodic != b.periodic:
        return False
    both = np.vstack([a.points, b.points])
    if a.periodic:  # not by n: a record still converging can look P-3 on its P-1 orbit
        scale = np.maximum(np.ptp(both, axis=0), 1.0)
        diff = np.abs(a.points[:, None, :] - b.points[None, :, :]) / scale
        close = np.all(diff <= match_tol, axis=2)
        return bool(close.any(axis=1).all() and close.any(axis=0).all())
    plane = both[:, :2]
    scale = np.maximum(np.ptp(plane, axis=0), 1e-300)
    pa, pb = a.points[:, :2] / scale, b.points[:, :2] / scale
    dist = np.sqrt(((pa[:, None, :] - pb[None, :, :]) ** 2).sum(axis=2))
    near = dist <= cloud_tol
    return bool(near.any(axis=1).mean() >= CLOUD_SHARE and near.any(axis=0).mean() >= CLOUD_SHARE)


def index_in(found: list[Attractor], a: Attractor, match_tol: float, cloud_tol: float) -> int:
    """The index of a's attractor in `found`, appended if new."""
    for k, f in enumerate(found):
        if same(f, a, match_tol, cloud_tol):
            return k
    found.append(a)
    return len(found) - 1


#: Section points at the end of a record that must all lie near an attractor for the record to
#: be captured by it (before it settles on its own).
CAPTURE_POINTS = 8


def captured_by(found: list[Attractor], section: np.ndarray, capture_tol: float) -> int | None:
    """The index of the periodic attractor in `found` whose cycle the last CAPTURE_POINTS section
    points of a record all lie within capture_tol of (per coordinate, relative to the cycle's
    extent, at least 1), the last no farther than the first: a trajectory that close to a stable
    orbit, and not leaving it, converges onto it. None if no attractor holds it."""
    if len(section) < CAPTURE_POINTS:
        return None
    tail = section[-CAPTURE_POINTS:]
    for k, a in enumerate(found):
        if not a.periodic:
            continue
        scale = np.maximum(np.ptp(a.points, axis=0), 1.0)
        d = np.min(np.max(np.abs(tail[:, None, :] - a.points[None, :, :]) / scale, axis=2), axis=1)
        if np.all(d <= capture_tol) and d[-1] <= d[0]:
            return k
    return None
