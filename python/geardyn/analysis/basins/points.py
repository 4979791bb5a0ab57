"""One chunk of a basin map computed: on a worker or a local thread, every point integrated round
after round from its initial state until its record settles, and the attractors it settled on
told apart within the chunk (the driver matches them across chunks)."""

from __future__ import annotations

import os
import socket
import time

import numpy as np

import geardyn._core as _core
from geardyn.analysis.basins.attractors import captured_by, index_in, of_record
from geardyn.analysis.basins.plan import BasinPlan
from geardyn.analysis.maps import cached_system

#: A point's label when it did not settle within the plan's periods, or when its run failed.
NOT_SETTLED, FAILED = -1, -2
SETTLED = 1  # the core's settled code: the record's halves agree


def compute_chunk(plan: BasinPlan, chunk: int, threads: int = 1) -> dict:
    """The points of one chunk: `data` (per point: `label`, the index of its attractor in
    `attractors`, or NOT_SETTLED / FAILED; `periods` integrated; `motion_code` of its last
    record; `steps`; `captured`: labelled because its record ended near a periodic attractor
    known to this chunk, before it settled itself), `attractors` (the plan's seeds, then those
    this chunk found, in the order first met), `errors` {index in the chunk: message}, wall
    time, worker and version (as a map's chunk)."""
    t0 = time.perf_counter()
    sl = plan.chunk_slices(chunk)[0]
    flat = np.arange(sl.start, sl.stop)
    system = cached_system(plan)
    state = plan.initial_states(flat)
    m = len(flat)
    label = np.full(m, NOT_SETTLED, dtype=np.int32)
    code = np.zeros(m, dtype=np.int32)
    periods = np.zeros(m, dtype=np.int64)
    steps = np.zeros(m, dtype=np.int64)
    captured = np.zeros(m, dtype=bool)
    errors: dict[int, str] = {}
    found = list(plan.seeds)
    todo = np.arange(m)
    y0 = list(plan.base)
    for options, length in zip(plan.rounds, plan.round_periods):
        if len(todo) == 0:
            break
        raw = _core.sweep_points(
            [system.core] * len(todo),
            [plan.omega] * len(todo),
            y0,
            options.with_(threads=threads),
            initial_states=state[todo].tolist(),
        )
        periods[todo] += length
        steps[todo] += raw["steps"].astype(np.int64)
        code[todo] = raw["motion_code"]
        state[todo] = raw["final_state"]
        keep = []
        for j, i in enumerate(todo):
            if raw["error"][j]:
                label[i], errors[int(i)] = FAILED, str(raw["error"][j])
                continue
            rows = raw["section"][j, : int(raw["section_count"][j])]
            aperiodic_ok = code[i] < 0 and periods[i] >= plan.aperiodic_after
            if raw["settled"][j] == SETTLED and (code[i] >= 1 or aperiodic_ok):
                a = of_record(int(code[i]), rows, state[i], int(flat[i]))
                label[i] = index_in(found, a, plan.match_tol, plan.cloud_tol)
                continue
            near = captured_by(found, rows, plan.capture_tol)  # an attractor this chunk found
            if near is None:
                keep.append(i)
            else:
                label[i], captured[i] = near, True
        todo = np.asarray(keep, dtype=np.int64)
    return {
        "data": {
            "label": label,
            "motion_code": code,
            "periods": periods,
            "steps": steps,
            "captured": captured,
        },
        "attractors": found,
        "errors": errors,
        "wall_time_s": time.perf_counter() - t0,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
        "version": _core.__version__,
    }
