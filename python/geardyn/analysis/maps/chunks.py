"""One chunk of a map computed: on a worker or a local thread, each distinct system's core built
once per process, its continuation chains run by the core and turned into per-point variables."""

from __future__ import annotations

import itertools
import os
import socket
import threading
import time
from collections import OrderedDict

import numpy as np

import geardyn._core as _core
from geardyn.analysis.maps.axes import _apply
from geardyn.analysis.maps.plan import MapPlan
from geardyn.analysis.maps.variables import VARIABLES
from geardyn.engine.options import plain
from geardyn.model.system import GearBearingSystem

_SYSTEMS: OrderedDict = OrderedDict()
_SYSTEMS_LOCK = threading.Lock()
_SYSTEMS_MAX = 2048


def cached_system(plan, changes: tuple[tuple[str, float], ...] = ()) -> GearBearingSystem:
    """The system of a plan (anything with `system_json`: a map's, a basin map's) at these axis
    values with its core built: once per process (LRU cache)."""
    key = (plan.system_json, changes)
    with _SYSTEMS_LOCK:
        if key in _SYSTEMS:
            _SYSTEMS.move_to_end(key)
            return _SYSTEMS[key]
    base = GearBearingSystem.model_validate_json(plan.system_json)
    s = _apply(base, dict(changes))
    s.core  # noqa: B018  (build outside the lock: other threads keep going)
    with _SYSTEMS_LOCK:
        _SYSTEMS[key] = s
        while len(_SYSTEMS) > _SYSTEMS_MAX:
            _SYSTEMS.popitem(last=False)
    return s


def _run(plan: MapPlan, fixed: tuple[tuple[str, float], ...], a: int, b: int, threads: int) -> dict:
    """One core call: points [a, b) of the run at `fixed` (whole chains), with their warm-up."""
    opts = plain(plan.options)
    n = plan.shape[plan.chain_dim]
    length = opts["chain_length"]
    name = plan.dims[plan.chain_dim]
    if name == "omega":
        s = cached_system(plan, fixed)
        models, omegas = [s.core] * n, list(plan.values[plan.chain_dim])
        y0, scale = s.static_state(), np.full(b - a, s.scale_length)
    else:
        # the parameter varies along the run: build the systems the chains touch (with their
        # warm-up); the core never reads the other points, which hold a placeholder
        first = a - opts["warmup"] if opts["continuation"] and a > 0 else a
        axis = plan.values[plan.chain_dim]
        used = {i: cached_system(plan, (*fixed, (name, axis[i]))) for i in range(max(0, first), b)}
        models = [used.get(i, used[a]).core for i in range(n)]
        omegas = [plan.omega] * n
        y0 = cached_system(plan, (*fixed, (name, axis[0]))).static_state()
        scale = np.array([used[i].scale_length for i in range(a, b)])
    chains = (a // length, -(-b // length))
    raw = _core.sweep_points(models, omegas, y0.tolist(), plan.options.with_(threads=threads, chains=chains))
    count = raw["section_count"].astype(np.int64)
    delta = raw["section"][:, :, 0]  # δ/b_c on the stroboscopic section, NaN-padded
    has = np.arange(delta.shape[1])[None, :] < count[:, None]
    some = count > 0
    dmax = np.where(some, np.max(np.where(has, delta, -np.inf), axis=1, initial=-np.inf), np.nan)
    dmin = np.where(some, np.min(np.where(has, delta, np.inf), axis=1, initial=np.inf), np.nan)
    code = raw["motion_code"].astype(np.int32)
    errors = [e or "" for e in raw["error"]]
    return {
        "motion_code": code,
        "settled": raw["settled"].astype(np.int8),
        "period": np.where(code > 0, code, 0).astype(np.int32),
        "disengagement_ratio": raw["disengagement_ratio"],
        "back_side_ratio": raw["back_side_ratio"],
        "impacts_per_period": raw["impacts_per_period"],
        "lyapunov": raw["lyapunov"],
        "line_fraction": raw["line_fraction"],
        "delta_max": dmax * scale,
        "delta_min": dmin * scale,
        "steps": raw["steps"].astype(np.int64),
        "rhs_evals": raw["rhs_evals"].astype(np.int64),
        "failed": np.array([bool(e) for e in errors]),
        "computed": np.ones(b - a, dtype=bool),
        "errors": errors,
    }


def compute_chunk(plan: MapPlan, chunk: int, threads: int = 1) -> dict:
    """The per-point variables of one chunk (arrays shaped like the chunk block, dims in the
    axes' order), its error messages {flat index in the block: message} and wall time."""
    t0 = time.perf_counter()
    sl = plan.chunk_slices(chunk)
    c = plan.chain_dim
    others = [d for d in range(len(plan.dims)) if d != c]
    a, b = sl[c].start, sl[c].stop
    lead = tuple(sl[d].stop - sl[d].start for d in others)
    out = {k: np.full((*lead, b - a), fill, dtype=dt) for k, (dt, fill, _) in VARIABLES.items()}
    messages = np.full((*lead, b - a), "", dtype=object)
    for pos in itertools.product(*(range(sl[d].start, sl[d].stop) for d in others)):
        fixed = tuple((plan.dims[d], plan.values[d][i]) for d, i in zip(others, pos))
        res = _run(plan, fixed, a, b, threads)
        at = tuple(i - sl[d].start for d, i in zip(others, pos))
        for k in VARIABLES:
            out[k][at] = res[k]
        messages[at] = res["errors"]
    block = {k: np.moveaxis(v, -1, c) for k, v in out.items()}
    messages = np.moveaxis(messages, -1, c)
    bad = zip(*np.nonzero(messages != ""))
    errors = {int(np.ravel_multi_index(i, messages.shape)): str(messages[i]) for i in bad}
    return {
        "data": block,
        "errors": errors,
        "wall_time_s": time.perf_counter() - t0,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
        "version": _core.__version__,
    }
