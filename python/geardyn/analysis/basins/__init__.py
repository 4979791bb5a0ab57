"""`gd.basins`: basins of attraction at one Ω over a plane of initial states, every coexisting
attractor found, told apart and measured.

Method (docs/basins.md compares it with Attractors.jl's `AttractorsViaRecurrences`): each grid
point is integrated by the core from its initial state in rounds of whole mesh periods until
its stroboscopic record is settled; the settled record names its attractor (a P-n cycle of
section points, or an aperiodic cloud), and records on one attractor are matched by their
section points. Nothing depends on the order or place points are computed in: the plan fixes
the layout, chunks run on threads or a Dask cluster (the map machinery), and the attractors are
matched chunk after chunk in grid order.

The modules: `plan` (the plane, rounds and chunks), `points` (one chunk computed),
`attractors` (an attractor of a record; when two are one), `store` (finished chunks, in memory
or a resumable checkpoint folder), `dataset` (the result) and `driver` (`basins`).
"""

from geardyn.analysis.basins.dataset import MEASURES, attractor_table
from geardyn.analysis.basins.driver import basins, merged, seeded
from geardyn.analysis.basins.plan import (
    BASIN_DEFAULTS,
    CHUNK_POINTS,
    BasinPlan,
    default_axis,
    plan_basins,
    plane_names,
)
from geardyn.analysis.basins.points import FAILED, NOT_SETTLED

__all__ = [
    "BASIN_DEFAULTS",
    "CHUNK_POINTS",
    "FAILED",
    "MEASURES",
    "NOT_SETTLED",
    "BasinPlan",
    "attractor_table",
    "basins",
    "default_axis",
    "merged",
    "plan_basins",
    "plane_names",
    "seeded",
]
