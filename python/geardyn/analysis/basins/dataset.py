"""The dataset of a basin map: the label of every point of the plane, and per attractor its class,
basin fraction, the measures of its own run, its section points and a state on it."""

from __future__ import annotations

import json

import numpy as np

from geardyn.analysis.basins.attractors import Attractor
from geardyn.analysis.basins.plan import RELATIVE, BasinPlan
from geardyn.analysis.basins.points import FAILED, NOT_SETTLED
from geardyn.analysis.frequency import CURVES, curve_key
from geardyn.engine.options import motion_name, plain
from geardyn.io.datasets import provenance, to_json
from geardyn.model.system import STATE_NAMES, GearBearingSystem

#: The per-attractor measures: the frequency response's curves of its own run (their units
#: there), the ratios first.
MEASURES = {
    name: CURVES[name]
    for name in (
        "disengagement_ratio",
        "back_side_ratio",
        "impacts_per_period",
        "dte_rms",
        "dte_mean",
        "dte_ptp",
        "dynamic_factor",
        "mesh_force_max",
    )
}
AXIS_ATTRS = {
    "delta": {"units": "1", "long_name": "δ(0)/b_c"},
    "delta_dot": {"units": "1", "long_name": "δ′(0) = dδ/dτ over b_c (τ = ω_n t)"},
}
LABEL_FLAGS = f"n>=0: attractor n, {NOT_SETTLED}: not settled, {FAILED}: failed"


def basin_dataset(
    system: GearBearingSystem,
    plan: BasinPlan,
    labels: np.ndarray,
    data: dict,
    found: list[Attractor],
    measured: list,
    run: dict,
    options: dict,
    extra: dict,
):
    import xarray as xr

    dims = plan.dims
    names = STATE_NAMES[system.form]
    coords = {
        d: (d, np.asarray(v), AXIS_ATTRS.get(d, {"units": "1", "long_name": f"{d}(0) (dimensionless)"}))
        for d, v in zip(dims, plan.axes)
    }
    k = len(found)
    counts = np.array([np.sum(labels == i) for i in range(k)], dtype=np.int64)
    shape = plan.shape
    per_attractor = {
        "motion": (("attractor",), [_class(ds) for ds, _ in measured], {"long_name": "class of its own run"}),
        "motion_code": (
            ("attractor",),
            np.array([int(ds.motion_code.values.ravel()[0]) for ds, _ in measured]),
        ),
        "basin_motion_code": (
            ("attractor",),
            np.array([a.code for a in found], dtype=np.int32),
            {"long_name": "class of the settled records it was found by (n>=1: P-n)"},
        ),
        "settled": (("attractor",), np.array([int(ds.settled.values.ravel()[0]) for ds, _ in measured])),
        "basin_points": (("attractor",), counts, {"units": "1"}),
        "basin_fraction": (
            ("attractor",),
            counts / plan.points,
            {"units": "1", "long_name": "share of the plane"},
        ),
        "lyapunov": (
            ("attractor",),
            np.array([float(ds.lyapunov.values.ravel()[0]) for ds, _ in measured]),
            {"units": "1/mesh period", "long_name": "largest Lyapunov exponent (NaN: not estimated)"},
        ),
        "first_point": (
            ("attractor", "plane"),
            np.array([np.unravel_index(a.first_point, shape) for a in found], dtype=np.int64).reshape(k, 2),
            {"long_name": "grid indices of the first point that settled on it"},
        ),
        "representative_state": (
            ("attractor", "state"),
            np.array([a.final_state for a in found]).reshape(k, len(names)),
            {"units": "1", "long_name": "a state on the attractor at t = 0 (mesh phase 0), over b_c"},
        ),
    }
    for name, unit in MEASURES.items():
        per_attractor[name] = (
            ("attractor",),
            np.array([float(fr[name].values.ravel()[0]) for _, fr in measured]),
            {"units": unit},
        )
    rows = max([int(ds.section_count.values.ravel()[0]) for ds, _ in measured] + [0])
    for var in ("section_delta", "section_delta_dot"):
        arr = np.full((k, rows), np.nan)
        for i, (ds, _) in enumerate(measured):
            v = ds[var].values.ravel()
            arr[i, : min(rows, len(v))] = v[:rows]
        per_attractor[var] = (("attractor", "sample"), arr, measured[0][0][var].attrs if measured else {})
    ds = xr.Dataset(
        {
            "attractor": (
                dims,
                labels,
                {"long_name": "attractor of each initial state", "flag_meanings": LABEL_FLAGS},
            ),
            "periods": (
                dims,
                data["periods"].reshape(shape),
                {"units": "mesh periods", "long_name": "integrated"},
            ),
            "steps": (dims, data["steps"].reshape(shape), {"units": "1"}),
            "captured": (
                dims,
                data["captured"].reshape(shape),
                {"long_name": "labelled on reaching a known periodic attractor, before settling itself"},
            ),
            "record_motion_code": (
                dims,
                data["motion_code"].reshape(shape),
                {"long_name": "class of each point's last record (n>=1: P-n)"},
            ),
            **{f"attractor_{n}": v for n, v in per_attractor.items()},
        },
        coords={**coords, "state": ("state", names)},
    )
    not_settled, failed = int(np.sum(labels == NOT_SETTLED)), int(np.sum(labels == FAILED))
    parameters = {
        "omega": plan.omega,
        "plane": list(dims),
        "fixed_state": list(plan.base),
        "set_through": {d: ("x_dot" if d == "delta_dot" else "x") for d in dims if d in RELATIVE},
        "round_periods": list(plan.round_periods),
        "aperiodic_after": plan.aperiodic_after,
        "match_tol": plan.match_tol,
        "cloud_tol": plan.cloud_tol,
        "capture_tol": plan.capture_tol,
        "round_options": plain(plan.rounds[0]),
        **options,
    }
    errors = run.pop("errors")
    ds.attrs.update(provenance(system, **parameters))
    ds.attrs.update(extra)
    ds.attrs.update(
        {
            "kind": "basins",
            "omega": plan.omega,
            "plane": ",".join(dims),
            "attractors": k,
            "not_settled_points": not_settled,
            "failed_points": failed,
            "not_settled_fraction": not_settled / plan.points,
            "inputs_fingerprint": plan.fingerprint,
            "scale_length_m": system.scale_length,  # b_c: the plane's lengths are over it
            "natural_frequency_rad_s": system.natural_frequency,  # ω_n: τ = ω_n t
            "errors_json": to_json(dict(list(errors.items())[:100]), indent=None),
            **run,
        }
    )
    return ds


def _class(ds) -> str:
    return motion_name(int(ds.motion_code.values.ravel()[0]))


def attractor_table(ds) -> list[dict]:
    """The attractors of a basin dataset as rows (JSON-able): class, basin fraction, measures."""
    out = []
    for i in range(ds.sizes["attractor"]):
        row = {"attractor": i, "motion": str(ds.attractor_motion.values[i])}
        row["settled"] = bool(ds.attractor_settled.values[i] == 1)
        row["basin_fraction"] = float(ds.attractor_basin_fraction.values[i])
        for name in MEASURES:
            row[curve_key(name)] = float(ds[f"attractor_{name}"].values[i])
        row["largest_lyapunov_per_period"] = float(ds.attractor_lyapunov.values[i])
        row["representative_state"] = [float(x) for x in ds.attractor_representative_state.values[i]]
        out.append(row)
    return json.loads(to_json(out))
