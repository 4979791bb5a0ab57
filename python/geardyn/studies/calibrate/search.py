"""The searches: the sweep's seeded Latin hypercube with mutations of the best, the route's
seeded differential evolution; both resume from their evaluation log."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from geardyn.io.datasets import to_json
from geardyn.model.system import GearBearingSystem
from geardyn.studies.calibrate.candidates import (
    UNKNOWNS,
    _from_unit,
    _to_unit,
    apply,
    from_unit,
    route_unknowns,
)
from geardyn.studies.calibrate.log import logged_evaluations, search_of
from geardyn.studies.calibrate.route_scoring import DEFAULT_ROUTE, RouteSettings, route_objective
from geardyn.studies.calibrate.sweep_scoring import DEFAULT_SETTINGS, Settings, objective, objective_grid

#: Seconds of one route evaluation (a candidate's continuation route over ROUTE_RANGE and its
#: disengagement runs): 0.08–0.84 s, mean 0.42 s, measured on the first 7 candidates of seed
#: 2026 (`geardyn calibrate --budget 1 --popsize 1 --threads 1`, their logged `seconds`).
ROUTE_SECONDS = 0.5
#: Bytes of one evaluation in the log (JSON: its candidate, terms, branches): 1.3–1.6 kB measured.
LOG_RECORD_BYTES = 2000
#: Memory of a search beyond the command's own (its imports, one candidate's runs at a time per
#: thread): 150 MB peak resident measured for a route search, 54 MB for `geardyn --version`.
SEARCH_MEMORY = 10**8


def search_estimate(base: GearBearingSystem, settings: Settings | RouteSettings, threads: int | None):
    """What a search takes (geardyn.jobs.sizing.Estimate): its evaluations (a route search's whole
    generations, `route_evaluations`), each a route (ROUTE_SECONDS, `threads` at once) or a
    sweep of the objective's grid (sizing.sweep_seconds); its log and best.json."""
    from geardyn.jobs import sizing

    if isinstance(settings, RouteSettings):
        evaluations = route_evaluations(settings, len(route_unknowns(base, settings.bounds)))
        seconds = evaluations * ROUTE_SECONDS / max(1, threads or 1)
    else:
        evaluations = settings.budget
        periods = settings.transient + settings.record
        seconds = evaluations * sizing.sweep_seconds(objective_grid(settings), 1, periods, threads)
    disk = (evaluations + 1) * LOG_RECORD_BYTES
    parts = {"evaluations.jsonl": evaluations * LOG_RECORD_BYTES, "best.json": LOG_RECORD_BYTES}
    return sizing.Estimate(f"{evaluations} evaluations", SEARCH_MEMORY, disk, seconds, parts)


def _candidate(i: int, s: Settings, history: list[dict]) -> dict:
    """The i-th candidate: Latin hypercube first, then mutations of the best so far. A pure
    function of (seed, i, the evaluated history), hence reproducible and resumable."""
    rng = np.random.default_rng([s.seed, i])
    dim = len(UNKNOWNS)
    if i < s.initial:
        strata = np.random.default_rng(s.seed).permuted(np.tile(np.arange(s.initial), (dim, 1)), axis=1)
        return _from_unit((strata[:, i] + rng.random(dim)) / s.initial)
    ranked = sorted(history, key=lambda h: h["objective"])
    parent = ranked[int(rng.integers(0, min(4, len(ranked))))]
    progress = (i - s.initial) / max(1, s.budget - s.initial)
    sigma = 0.12 * (1 - progress) + 0.01
    return _from_unit(_to_unit(parent["params"]) + sigma * rng.standard_normal(dim))


def calibrate(
    base: GearBearingSystem,
    settings: Settings = DEFAULT_SETTINGS,
    log: str | Path | None = None,
    threads: int | None = None,
    progress=None,
) -> dict:
    """Run (or resume, from `log`) the search; returns the best candidate and the history."""
    log = Path(log) if log else None
    search = search_of(base, settings)[0]
    history = sorted(logged_evaluations(log, base, settings), key=lambda h: h["index"])
    history = [h for k, h in enumerate(history) if h["index"] == k]  # a clean prefix
    t0 = time.perf_counter()
    for i in range(len(history), settings.budget):
        params = _candidate(i, settings, history)
        system = apply(base, params)
        rec = {
            "index": i,
            "params": params,
            **objective(system, settings, threads),
            "settings": settings.model_dump(),
            "search": search,
        }
        history.append(rec)
        if log:
            log.parent.mkdir(parents=True, exist_ok=True)
            with log.open("a") as fh:
                fh.write(to_json(rec, indent=None) + "\n")
        if progress:
            progress(i + 1, settings.budget, min(h["objective"] for h in history))
    best = min(history, key=lambda h: (h["objective"], h["index"]))
    return {
        "best": best,
        "evaluations": len(history),
        "settings": settings.model_dump(),
        "wall_time_s": time.perf_counter() - t0,
    }


def route_record(base: GearBearingSystem | str, settings: RouteSettings, unknowns: dict, key: tuple) -> dict:
    """One candidate of the route search (its point `key` in the unit cube) evaluated: a pure
    function of its inputs, run here or on a cluster's worker (`base` as its JSON there: a
    system's compiled core does not pickle)."""
    if isinstance(base, str):
        base = GearBearingSystem.model_validate_json(base)
    params = from_unit(key, unknowns)
    return {"x": list(key), "params": params, **route_objective(apply(base, params), settings)}


def route_evaluations(settings: RouteSettings, dim: int) -> int:
    """The evaluations a route search of `settings.budget` runs: differential evolution
    evaluates whole generations of popsize × dim candidates, so the budget is rounded down to
    whole generations, and at least one (the initial population)."""
    per_generation = settings.popsize * dim
    return per_generation * max(1, settings.budget // per_generation)


def search_route(
    base: GearBearingSystem,
    settings: RouteSettings = DEFAULT_ROUTE,
    log: str | Path | None = None,
    threads: int | None = 1,
    progress=None,
    client=None,
) -> dict:
    """Seeded differential evolution on the route objective (scipy, Latin-hypercube start,
    deferred updating: a generation is evaluated as a batch, `threads` candidates at once, or
    on a dask.distributed `client`'s workers, one candidate a task). Every evaluation is
    appended to `log`; a rerun replays the logged ones (same seed, same values, hence the same
    path) and goes on from there: interrupting loses at most the evaluations in flight. Each
    candidate's objective is a pure function of it, so the search is the same wherever its
    candidates run."""
    import threading
    from concurrent.futures import ThreadPoolExecutor

    from scipy.optimize import differential_evolution

    log = Path(log) if log else None
    unknowns = route_unknowns(base, settings.bounds)
    search, s_dump = search_of(base, settings)
    done = {tuple(r["x"]): r for r in logged_evaluations(log, base, settings)}
    history: list[dict] = []
    lock = threading.Lock()
    t0 = time.perf_counter()

    fresh: dict[tuple, dict] = {}  # computed on a cluster for this generation, not yet logged

    def evaluate(x) -> float:
        key = tuple(float(v) for v in x)
        rec = done.get(key)
        if rec is None:
            rec = fresh.pop(key, None) or route_record(base, settings, unknowns, key)
            rec["settings"], rec["search"] = s_dump, search
            with lock:
                if log:
                    log.parent.mkdir(parents=True, exist_ok=True)
                    with log.open("a") as fh:
                        fh.write(to_json(rec, indent=None) + "\n")
        with lock:
            history.append(rec)
            if progress:
                progress(len(history), settings.budget, min(h["objective"] for h in history))
        return rec["objective"]

    dim = len(unknowns)
    generations = route_evaluations(settings, dim) // (settings.popsize * dim) - 1
    pool = ThreadPoolExecutor(threads) if threads and threads > 1 and client is None else None
    workers = pool.map if pool else map
    if client is not None:

        def workers(func, population):
            # the generation's new candidates on the cluster, then logged here in population order
            keys = [tuple(float(v) for v in x) for x in population]
            todo = [k for k in dict.fromkeys(keys) if k not in done]
            futures = client.map(
                route_record,
                [base.model_dump_json()] * len(todo),
                [settings] * len(todo),
                [unknowns] * len(todo),
                todo,
                pure=False,
            )
            fresh.update(zip(todo, client.gather(futures)))
            return map(func, population)

    try:
        differential_evolution(
            evaluate,
            [(0.0, 1.0)] * dim,
            seed=settings.seed,
            popsize=settings.popsize,
            maxiter=generations,
            init="latinhypercube",
            polish=False,
            updating="deferred",
            tol=0.0,
            atol=0.0,
            workers=workers,
        )
    finally:
        if pool:
            pool.shutdown()
    best = min(history, key=lambda h: (h["objective"], h["x"]))  # whatever order threads finished in
    return {
        "best": best,
        "evaluations": len(history),
        "settings": settings.model_dump(),
        "method": "route",
        "unknowns": {k: list(v) for k, v in unknowns.items()},
        "wall_time_s": time.perf_counter() - t0,
    }
