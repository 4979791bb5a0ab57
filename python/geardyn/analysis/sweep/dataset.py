"""The dataset of a sweep from its finished chains (complete or partial): the chains assembled
per direction in increasing parameter order, the marks of restarted and speculated values, the
variables in SI and the attributes that say how the values were computed."""

from __future__ import annotations

import json
import math

import numpy as np

import geardyn._core as _core
from geardyn.analysis.sweep.chains import TEXT_KEYS
from geardyn.analysis.sweep.start import LEAD_VALUES
from geardyn.engine.options import (
    EVENT_KINDS,
    FAILURE_NAMES,
    MOTION_NAMES,
    SETTLED_NAMES,
    SIGNAL_COLUMNS,
    Run,
    motion_name,
    plain,
    section_unit,
)
from geardyn.engine.simulate import signal_si
from geardyn.io.datasets import await_preloads
from geardyn.model.system import STATE_NAMES, GearBearingSystem

MOTION_FLAGS = ", ".join(f"{c}: {n}" for c, n in sorted(MOTION_NAMES.items())) + ", n>=1: P-n"
SETTLED_FLAGS = ", ".join(f"{c}: {n}" for c, n in sorted(SETTLED_NAMES.items()))


#: Units and names of the SI signal statistics of a sweep value (see `simulate.signal_si`).
SIGNAL_ATTRS = {
    "delta_centre": {"units": "m", "long_name": "b + W/k̄: the moments' centre"},
    "delta_mean": {"units": "m", "long_name": "mean of δ"},
    "delta_mean_square_dev": {"units": "m2", "long_name": "time mean of (δ − delta_centre)²"},
    "delta_min": {"units": "m"},
    "delta_max": {"units": "m"},
    "mesh_force_max": {"units": "N", "long_name": "largest mesh force"},
}


def _signal_variables(raw: np.ndarray, dims, length: float, force: float) -> dict:
    """The dataset variables of the core's signal columns, in SI."""
    return {k: (dims, v, SIGNAL_ATTRS[k]) for k, v in signal_si(raw, length, force).items()}


def _assemble(chains: dict[int, dict], n: int, length: int, width: int, n_state: int, rows: int) -> dict:
    """Per-direction arrays in sweep order; values of chains not (yet) computed are NaN/0."""
    out = {
        "section": np.full((n, rows, width), np.nan),
        "section_count": np.zeros(n, dtype=np.int64),
        "motion_code": np.zeros(n, dtype=np.int32),
        "event_counts": np.zeros((n, 4), dtype=np.int64),
        "final_state": np.full((n, n_state), np.nan),
        "settled": np.full(n, -1, dtype=np.int8),
        "failure": np.zeros(n, dtype=np.uint8),
        "signal": np.full((n, len(SIGNAL_COLUMNS)), np.nan),
        **{k: [""] * n for k in TEXT_KEYS},
    }
    for k in ("disengagement_ratio", "back_side_ratio", "impacts_per_period", "line_fraction", "lyapunov"):
        out[k] = np.full(n, np.nan)
    for k in ("steps", "rejected", "rhs_evals"):
        out[k] = np.zeros(n, dtype=np.int64)
    for c, ch in chains.items():
        a = c * length
        b = min(a + length, n)
        for k in out:
            if k == "section":
                out[k][a:b, : ch[k].shape[1]] = ch[k]
            elif k in TEXT_KEYS:
                out[k][a:b] = list(ch[k])
            else:
                out[k][a:b] = ch[k]
    return out


def _dataset(done, **inputs):
    """The sweep's dataset from its finished chains `done`; `inputs` those of `_variables`
    (keywords): `systems` those of the values (the first gives the scales and the provenance),
    `directions` those returned, `lines` the chains' order (`_lines`), `start` how the chain
    started (`_chain_start`)."""
    await_preloads()
    import xarray as xr

    from geardyn.io.datasets import provenance

    data, coords, layout = _variables(done, **inputs)
    systems, options, directions, pname, start = (
        inputs[k] for k in ("systems", "options", "directions", "pname", "start")
    )
    system = systems[0]
    summaries = {d: layout[d]["summary"] for d in directions}
    ds = xr.Dataset(data, coords=coords)
    ds = ds.swap_dims({"value": pname}).drop_vars("value")
    ds.attrs.update(provenance(system, **{k: v for k, v in options.items()}))
    ds.attrs.update(
        {
            "parameter": pname,
            "section": options["section"],
            "stiffness_model": system.stiffness,
            "stiffness_scale_N_per_m": system.mean_stiffness,
            "stiffness_scale": system.stiffness_scale_source,
            "rpm_per_omega": float(system.rpm(1.0)),
            "half_backlash_m": system.half_backlash,
            "revolution_period": system.revolution_period,  # of the first value
            "completed_chains": json.dumps({d: sorted(done[d]) for d in directions}),
            "chain_layout": _layout_name(options),
            "chain_start": start["note"],
            "seams_recomputed": int(sum(summaries[d]["seams_recomputed"] for d in directions)),
            "chain_json": json.dumps({"layout": _layout_name(options), "start": start, **summaries}),
            "unsettled_starts_json": json.dumps([u for d in directions for u in layout[d]["unsettled"]]),
        }
    )
    return ds


def _variables(done, *, systems, omegas, pname, pvalues, n, options, directions, lines, start):
    """The sweep's variables and coordinates in xarray's tuple form (dims, values[, attrs]), over
    the dimension `value` (`_dataset` makes the parameter its coordinate), and the chains' layout
    (`_layout`): everything of the dataset but its attributes, without xarray (`skeleton`)."""
    system = systems[0]
    names = STATE_NAMES[system.form]
    width = 2 + len(names)
    bc, wn = system.scale_length, system.natural_frequency
    per_dir = {}
    rows = max((c["section"].shape[1] for chains in done.values() for c in chains.values()), default=0)
    layout = _layout(done, n, options, lines, start)
    for d in directions:
        arrays = _assemble(done[d], n, options["chain_length"], width, len(names), rows)
        arrays["restarted"], arrays["speculative"] = layout[d]["restarted"], layout[d]["speculative"]
        if d == "down":  # back to increasing parameter order
            arrays = {k: (v[::-1] if isinstance(v, np.ndarray) else v[::-1]) for k, v in arrays.items()}
        per_dir[d] = arrays
    dirs = list(per_dir)

    def stack(k):
        return np.stack([per_dir[d][k] for d in dirs])

    sec = stack("section")
    codes = stack("motion_code")
    # a P-n of a stroboscopic section counts section periods: revolutions when the teeth differ
    units = np.array(
        [
            section_unit(options["run"]["strobe_every"] or s.revolution_period, s.revolution_period)
            if options["section"] == "stroboscopic"
            else ""
            for s in systems
        ]
    )
    dims = ("direction", "value")
    data = {
        "section_delta": (
            dims + ("sample",),
            sec[..., 0] * bc,
            {"units": "m", "long_name": "δ on the section"},
        ),
        "section_delta_dot": (dims + ("sample",), sec[..., 1] * bc * wn, {"units": "m/s"}),
        "section_state": (
            dims + ("sample", "state"),
            sec[..., 2:],
            {"units": "1", "long_name": "state over b_c (τ-derivatives) on the section"},
        ),
        "section_count": (dims, stack("section_count")),
        "disengagement_ratio": (dims, stack("disengagement_ratio"), {"units": "1"}),
        "back_side_ratio": (dims, stack("back_side_ratio"), {"units": "1"}),
        "impacts_per_period": (dims, stack("impacts_per_period"), {"units": "1/mesh period"}),
        "lyapunov": (
            dims,
            stack("lyapunov"),
            {"units": "1/mesh period", "long_name": "largest Lyapunov exponent (two-trajectory)"},
        ),
        "line_fraction": (dims, stack("line_fraction"), {"units": "1"}),
        "motion_code": (dims, codes, {"flag_meanings": MOTION_FLAGS}),
        "motion": (dims, np.vectorize(motion_name, otypes=[object])(codes, units[None, :]).astype(str)),
        "settled": (
            dims,
            stack("settled"),
            {"flag_meanings": SETTLED_FLAGS},
        ),
        "settled_note": (dims, np.array([per_dir[d]["settled_note"] for d in dirs], dtype=str)),
        "failure": (
            dims,
            stack("failure"),
            {"flag_meanings": ", ".join(f"{i}: {n}" for i, n in enumerate(FAILURE_NAMES))},
        ),
        "period": (dims, np.where(codes > 0, codes, 0)),
        "event_counts": (dims + ("event_kind",), stack("event_counts")),
        "final_state": (dims + ("state",), stack("final_state")),
        "steps": (dims, stack("steps")),
        "rejected": (dims, stack("rejected")),
        "rhs_evals": (dims, stack("rhs_evals")),
        "error": (dims, np.array([per_dir[d]["error"] for d in dirs], dtype=str)),
        "restarted": (
            dims,
            stack("restarted"),
            {"flag_meanings": "1: continued from the initial state after a failed value before it"},
        ),
        "speculative": (
            dims,
            stack("speculative"),
            {
                "flag_meanings": "1: a speculative segment's value, taken once the true continuation "
                "landed on its periodic orbit at an earlier value of the segment"
            },
        ),
    }
    coords = {
        "direction": dirs,
        "value": np.arange(n),
        "state": names,
        "event_kind": list(EVENT_KINDS),
        "omega": ("value", np.asarray(omegas)),
    }
    if pname != "omega":
        coords[pname] = ("value", np.asarray(pvalues))
    if options["run"]["signal"]:
        data.update(_signal_variables(stack("signal"), dims, bc, system.mean_stiffness * bc))
    return data, coords, layout


def skeleton(system: GearBearingSystem, signal: bool = False) -> dict[str, tuple]:
    """The dataset of a sweep of one value with nothing computed, as {name: (dims, values)} over
    its variables and coordinates (dimension `omega`): their dtypes and dimensions, without a core
    call and without xarray, which a sizing would otherwise import before the sweep instead of
    while it computes (geardyn.jobs.sizing scales it to a request)."""
    sweep = _core.Sweep(run=Run(signal=signal), chain_length=1)
    options = {**plain(sweep), "unbroken": False, "speculative": False}
    grid = np.array([1.0])  # any Ω: the layout is the same
    data, coords, _ = _variables(
        {"up": {}},
        systems=[system],
        omegas=grid,
        pname="omega",
        pvalues=grid,
        n=1,
        options=options,
        directions=["up"],
        lines=[["up"]],
        start={"note": ""},
    )
    out = {}
    for k, v in {**coords, **data}.items():  # xarray's forms: values, (dim, values), (dims, values, attrs)
        dims, values = v[:2] if isinstance(v, tuple) else ((k,), v)
        dims = (dims,) if isinstance(dims, str) else dims
        out[k] = (tuple("omega" if d == "value" else d for d in dims), np.asarray(values))
    del out["value"]  # the parameter's coordinate takes its place (`_dataset`)
    return out


def _layout_name(options: dict) -> str:
    """How a sweep's values were computed (the dataset's `chain_layout`)."""
    if not options["continuation"]:
        return "independent values"
    if not options["unbroken"]:
        return "independent chains"
    return "verified segments" if options["speculative"] else "one chain"


def _layout(done: dict, n: int, options: dict, lines: list[list[str]], start: dict) -> dict:
    """Per direction computed: in sweep order, `restarted` (the values after a failed one in their
    chain, which went on from the initial state) and `speculative` (a confirmed speculation's
    values); `summary` (segments, those speculated, the seams recomputed — speculations not
    confirmed at their first value — the values the true chain computed in speculated segments,
    and how the direction's chain started); `unsettled` (the chains whose first LEAD_VALUES values
    are not all settled)."""
    length = options["chain_length"]
    chains = math.ceil(n / length)
    out = {}
    for line in lines:
        broken = False  # an unbroken line carries a failure on through its later directions
        for j, d in enumerate(line):
            restarted = np.zeros(n, dtype=np.int8)
            speculative = np.zeros(n, dtype=np.int8)
            summary = {"segments": chains, "speculated": 0, "seams_recomputed": 0, "values_continued": 0}
            summary["start"] = f"continues the {line[j - 1]} chain from its end" if j else start["note"]
            unsettled = []
            for c in range(chains):
                a, b = c * length, min((c + 1) * length, n)
                ch = done[d].get(c)
                if ch is None:
                    continue
                if not options["unbroken"]:
                    broken = False  # independent chains: each its own history
                lost = ~np.isfinite(np.asarray(ch["final_state"])).all(axis=1)
                failed = (np.asarray(ch["failure"]) > 0) & lost  # a trajectory, not an exponent, failed
                for i in range(b - a):
                    restarted[a + i] = broken and options["continuation"]
                    broken = broken or bool(failed[i])
                if bool(ch.get("speculated", False)):
                    continued = int(ch["continued"])
                    speculative[a + continued : b] = 1
                    summary["speculated"] += 1
                    summary["seams_recomputed"] += continued > 1
                    summary["values_continued"] += continued
                first = c == 0 or not options["unbroken"]
                if first and options["continuation"] and np.any(np.asarray(ch["settled"])[:LEAD_VALUES] != 1):
                    unsettled.append({"direction": d, "chain": c, "values": [a, min(a + LEAD_VALUES, b)]})
            out[d] = {"restarted": restarted, "speculative": speculative, "summary": summary}
            out[d]["unsettled"] = unsettled
    return out
