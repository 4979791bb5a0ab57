"""`gd.parameter_map`: 2-D/3-D parameter studies (Ω × μ × …), chunked, local or on a Dask cluster.

Layout (a function of the inputs only, so results never depend on how they are executed):

* The *chain axis* is "omega" when it is an axis, else the last axis. Along it each run of
  values (the other axes fixed) is a bifurcation sweep: cut into continuation chains of
  `chain_length` values, each warmed up on the `warmup` values before it and starting from the
  run's static equilibrium, exactly as `geardyn.analysis.sweep.bifurcation` does. A row of the map is
  therefore bit-identical to the bifurcation sweep at the same fixed parameters.
* A *chunk* is a block of whole chains × a block of the other axes, sized to ~1–10 s of core
  time. It is the unit of execution, of retry, of storage (one Zarr chunk) and of resume.

Execution: `executor="local"` computes chunks on threads of this process (the core releases the
GIL); a `dask.distributed.Client` sends them to any cluster. The plan (system, axes, options) is
scattered once to every worker; each worker rebuilds each distinct system's compiled core once
(cached), since `_core.Model` does not pickle. Workers return small per-point arrays; only the
client writes the store (workers need no access to it), chunk by chunk, and marks a chunk done
after its data, so an interrupted study resumes without recomputing a finished chunk, and a
chunk lost with a dying worker is simply recomputed (by the scheduler, else by the client).

The modules: `variables` (what a map holds), `axes` (the axes checked), `plan` (`plan_map`:
options, chunks), `chunks` (`compute_chunk`), `store` (the memory and Zarr sinks, checksums,
resume), `reading` (`open_map`), `executors` (local threads, Dask) and `driver`
(`parameter_map`). This package re-exports what the rest of geardyn, the tests and the docs use.
"""

from geardyn.analysis.maps.axes import _apply, axis_names, checked_axes
from geardyn.analysis.maps.chunks import cached_system, compute_chunk
from geardyn.analysis.maps.driver import drive_chunks, parameter_map
from geardyn.analysis.maps.executors import _Dask, _executor
from geardyn.analysis.maps.plan import CHUNK_PERIODS, MIN_CHUNKS, MapPlan, plan_map
from geardyn.analysis.maps.reading import map_section_unit, not_settled, open_map
from geardyn.analysis.maps.store import DamagedStore
from geardyn.analysis.maps.variables import (
    AXIS_LABELS,
    AXIS_UNITS,
    CHECKSUM,
    MARKER,
    STORE_FORMAT,
    VARIABLES,
)

__all__ = [
    "AXIS_LABELS",
    "AXIS_UNITS",
    "CHECKSUM",
    "CHUNK_PERIODS",
    "MARKER",
    "MIN_CHUNKS",
    "STORE_FORMAT",
    "VARIABLES",
    "DamagedStore",
    "MapPlan",
    "_Dask",
    "_apply",
    "_executor",
    "axis_names",
    "cached_system",
    "checked_axes",
    "compute_chunk",
    "drive_chunks",
    "map_section_unit",
    "not_settled",
    "open_map",
    "parameter_map",
    "plan_map",
]
