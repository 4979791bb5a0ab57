"""`gd.simulate`: one response of the gear-bearing system, as an xarray.Dataset in SI units.

The integration runs in the Rust core (GIL released): DOP853, Dormand–Prince 8(5,3), by default
(or DOPRI5, Dormand–Prince 5(4), with method="dopri5"), landing exactly on every
stiffness/friction breakpoint and locating every contact event (docs/model.md §5), or the
fixed-step RK4 of the paper (method="rk4", blind to events) for comparison.
"""

from __future__ import annotations

import math
import time

import numpy as np

from geardyn.engine.options import (
    BATCH_COLUMNS,
    CLASSIFICATION,
    DEFAULT_METHOD,
    EVENT_KINDS,
    MAX_SAMPLES_PER_PERIOD,
    MODES,
    OBSERVABLES,
    RESPONSE_TRANSIENT,
    SETTLED_NAMES,
    SIGNAL_COLUMNS,
    Classify,
    Run,
    check_memory,
    check_omega,
    motion_name,
    section_unit,
    solver,
)
from geardyn.model.system import STATE_NAMES, GearBearingSystem


def _check_int(name: str, value, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not lo <= value <= hi:
        raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {value!r}")
    return int(value)


def _optional_int(name: str, value) -> int | None:
    return None if value is None else _check_int(name, value, 1, 10**12)


def _omega_of(system: GearBearingSystem, omega, rpm) -> float:
    if (omega is None) == (rpm is None):
        raise ValueError("give exactly one of omega (dimensionless mesh frequency) or rpm")
    if rpm is not None:
        if isinstance(rpm, bool) or not isinstance(rpm, int | float) or not np.isfinite(rpm) or rpm <= 0:
            raise ValueError(f"rpm must be a finite number > 0, got {rpm!r}")
        return check_omega(float(system.omega_from_rpm(rpm)), name=f"Ω at {rpm:g} rpm")
    return check_omega(omega)


def initial_state_of(system: GearBearingSystem, initial_state) -> np.ndarray:
    n = len(STATE_NAMES[system.form])
    if initial_state is None:
        return system.static_state()
    y0 = np.asarray(initial_state, dtype=float)
    if y0.shape != (n,):
        raise ValueError(
            f"initial_state must have {n} values {STATE_NAMES[system.form]} "
            f"(dimensionless, over b_c), got shape {y0.shape}"
        )
    if not np.all(np.isfinite(y0)):
        raise ValueError("initial_state must be finite")
    return y0


def section_rows(raw: dict) -> np.ndarray:
    """The stroboscopic section of a core run as the core classifies it: rows of δ, δ' and the
    form's reduced state (the 4dof form without its neutral rigid-body rotation: the 3dof state)."""
    return raw["section"]


def motion_headline(motion: str, settled: str) -> str:
    """What a record shows, in one phrase: its class when settled, else that it is not settled
    and the latest class (the core reads the class from the record's second half when the two
    halves disagree), or the class with its settledness unknown."""
    if settled == "not settled":
        return f"not settled (latest: {motion})"
    if settled == "unknown":
        return f"{motion} (settledness unknown)"
    return motion


def assess(system: GearBearingSystem, omega: float, raw: dict, run: Run, lyapunov_periods: int) -> dict:
    """Motion class and settledness of a core run; the largest Lyapunov exponent from its
    final state when the section is aperiodic and `lyapunov_periods` > 0 (as sweeps do)."""
    import geardyn._core as _core

    rows, batches = section_rows(raw), raw["batches"]
    classify = Classify.for_rtol(run.solver.rtol, system.decay_rate)
    record = {"omega": omega, "transient": run.transient}
    code, line_fraction, settled, note = _core.assess(rows, batches, None, classify, **record)
    lyapunov = None
    if code < 0 and lyapunov_periods > 0:
        lyap_run = Run(solver=run.solver, periods=1)
        start = run.transient + run.periods
        lyapunov = system.core.largest_lyapunov(omega, raw["final_state"], start, lyapunov_periods, lyap_run)
        code, line_fraction, settled, note = _core.assess(rows, batches, lyapunov, classify, **record)
    motion = motion_name(code, section_unit(raw["strobe_every"], system.revolution_period))
    return {
        "motion": motion,
        "motion_headline": motion_headline(motion, SETTLED_NAMES[settled]),
        "motion_code": int(code),
        "line_fraction": float(line_fraction),
        "lyapunov": lyapunov,
        "settled": SETTLED_NAMES[settled],
        "settled_note": note,
    }


def simulate(
    system: GearBearingSystem,
    omega: float | None = None,
    transient: int = RESPONSE_TRANSIENT,
    periods: int = 100,
    samples_per_period: int = 64,
    method: str = DEFAULT_METHOD,
    rtol: float | None = None,
    atol: float | None = None,
    initial_state=None,
    *,
    rpm: float | None = None,
    steps_per_period: int | None = None,
    strobe_phase: float = 0.0,
    strobe_periods: int | None = None,
    strobe_every: int | None = None,
    record_events: bool = True,
    energy: bool = False,
    max_steps_per_period: int | None = None,
    lyapunov_periods: int = CLASSIFICATION["lyapunov_periods"],
    memory_limit: int | None = None,
    signal: bool = False,
):
    """Integrate `transient` mesh periods, then record `periods` of them.

    omega: dimensionless mesh frequency Ω = ω_h/ω_n (or give rpm, the pinion speed).
    rtol, atol, steps_per_period, max_steps_per_period: the solver (None: the core's
    defaults, see `geardyn._core.Solver`). strobe_periods: stroboscopic points only in the
    last n recorded periods (None: all); strobe_every: one point every k mesh periods (None: once
    per revolution, `system.revolution_period`, every period when the teeth are alike; a P-n
    motion then counts revolutions, "P-n (revolution)"). initial_state: dimensionless state over b_c (default:
    static equilibrium, at rest). lyapunov_periods: periods of the Lyapunov estimate that
    classifies an aperiodic section (0: none, the class stays "aperiodic"). memory_limit:
    bytes the results may take (default: half the available memory): larger requests are
    refused with a MemoryError before any work. signal: also the exact time statistics of δ and
    the mesh force over the record (attrs `dte_rms_m`, `dte_mean_m`, `dte_ptp_m`,
    `dynamic_factor`, `mesh_force_max_N`, `static_deflection_m`; geardyn.engine.dte defines them).

    Returns an xarray.Dataset: time histories on `samples_per_period` uniform samples per
    mesh period, the contact-event log, the stroboscopic points, ratios and counts in attrs,
    and what the motion is: `motion` (P-n, quasi-periodic, chaotic, aperiodic; the second half's
    class when the halves of the record disagree), `settled` ("settled", "not settled" with
    `settled_note` saying why, or "unknown") and `motion_headline`, both in one phrase.
    """
    from geardyn.io.datasets import provenance

    if not isinstance(system, GearBearingSystem):
        raise TypeError(f"system must be a GearBearingSystem, got {type(system).__name__}")
    omega = _omega_of(system, omega, rpm)
    lyapunov_periods = _check_int("lyapunov_periods", lyapunov_periods, 0, 10**7)
    run = Run(
        solver=solver(method, rtol, atol, steps_per_period, max_steps_per_period),
        transient=_check_int("transient", transient, 0, 10**12),
        periods=_check_int("periods", periods, 1, 10**12),
        samples_per_period=_check_int("samples_per_period", samples_per_period, 0, MAX_SAMPLES_PER_PERIOD),
        strobe_phase=float(strobe_phase),
        strobe_periods=_optional_int("strobe_periods", strobe_periods),
        strobe_every=_optional_int("strobe_every", strobe_every),
        record_events=bool(record_events),
        energy=bool(energy),
        signal=bool(signal),
    )
    check_memory(run, len(STATE_NAMES[system.form]), f"a {periods}-period response", memory_limit)
    y0 = initial_state_of(system, initial_state)
    t0 = time.perf_counter()
    raw = system.core.simulate(omega, y0.tolist(), run)
    motion = assess(system, omega, raw, run, lyapunov_periods)
    wall = time.perf_counter() - t0
    ds = to_dataset(system, omega, raw)
    ds.attrs.update(provenance(system, omega=omega, run=run.as_dict(), lyapunov_periods=lyapunov_periods))
    ds.attrs.update({k: v for k, v in motion.items() if v is not None})
    ds.attrs.update({"steps_per_period": run.solver.steps_per_period, "method": run.solver.method})
    ds.attrs["wall_time_s"] = wall
    return ds


#: The variables of a response dataset (`to_dataset`) beside the state's, per entry of each
#: dimension, as (float64, int8) counts: per sample (δ, δ̇, F, k_m, the two friction torques and
#: the coordinates time, τ, mesh periods; the contact state), per event (time, δ, δ̇, phase; its
#: kind) and per stroboscopic point (time, δ, δ̇); each has the state beside it.
RESPONSE_LAYOUT = {"time": (9, 1), "event": (4, 1), "strobe": (3, 0)}


def response_bytes(n_state: int, sizes: dict[str, int]) -> int:
    """Bytes of the numbers of a response dataset of `n_state` states with `sizes` entries of
    time, event and strobe (`RESPONSE_LAYOUT`): what response.nc holds, known before any run
    (geardyn.jobs.sizing), without building one."""
    return sum(sizes[d] * (8 * (n_state + f) + i) for d, (f, i) in RESPONSE_LAYOUT.items())


def response_columns(n_state: int) -> int:
    """Columns of a response's time-series table (`io.datasets.table_of(ds, "time")`): every
    per-sample variable and coordinate."""
    return n_state + sum(RESPONSE_LAYOUT["time"])


def to_dataset(system: GearBearingSystem, omega: float, raw: dict):
    """SI dataset from the core's dimensionless output."""
    import xarray as xr

    wn, bc, kbar = system.natural_frequency, system.scale_length, system.mean_stiffness
    names = STATE_NAMES[system.form]
    period_tau = 2 * math.pi / omega
    t = raw["sample_time"] / wn
    st = raw["sample_state"]
    obs = dict(zip(OBSERVABLES, raw["sample_obs"].T))
    ev_obs = dict(zip(OBSERVABLES, raw["event_obs"].T))
    strobe_obs = dict(zip(OBSERVABLES, raw["strobe_obs"].T))
    data = {}
    for i, n in enumerate(names):
        scale, unit = (bc * wn, "m/s") if n.endswith("_dot") else (bc, "m")
        data[n] = (("time",), st[:, i] * scale, {"units": unit})
    data["delta"] = (
        ("time",),
        obs["delta"] * bc,
        {"units": "m", "long_name": "dynamic transmission error δ"},
    )
    data["delta_dot"] = (("time",), obs["ddelta"] * bc * wn, {"units": "m/s", "long_name": "δ̇"})
    data["mesh_force"] = (
        ("time",),
        obs["mesh_force"] * kbar * bc,
        {"units": "N", "long_name": "dynamic mesh force F"},
    )
    data["mesh_stiffness"] = (
        ("time",),
        obs["kappa"] * kbar,
        {"units": "N/m", "long_name": "k_m in contact (0 separated)"},
    )
    data["friction_torque_pinion"] = (("time",), obs["friction_torque_pinion"] * kbar * bc, {"units": "N m"})
    data["friction_torque_gear"] = (("time",), obs["friction_torque_gear"] * kbar * bc, {"units": "N m"})
    data["contact_state"] = (
        ("time",),
        obs["mode"].astype(np.int8),
        {"flag_values": list(range(len(MODES))), "flag_meanings": " ".join(MODES)},
    )
    coords = {
        "time": ("time", t, {"units": "s"}),
        "tau": ("time", raw["sample_time"], {"units": "1", "long_name": "τ = ω_n t"}),
        "mesh_cycles": ("time", raw["sample_time"] / period_tau, {"units": "1", "long_name": "mesh periods"}),
    }
    ev_state = raw["event_state"]
    data["event_time"] = (("event",), raw["event_time"] / wn, {"units": "s"})
    data["event_kind"] = (
        ("event",),
        raw["event_kind"].astype(np.int8),
        {"flag_values": list(range(len(EVENT_KINDS))), "flag_meanings": " ".join(EVENT_KINDS)},
    )
    data["event_state"] = (
        ("event", "state"),
        ev_state,
        {"units": "1", "long_name": "state over b_c (τ-derivatives)"},
    )
    data["event_delta"] = (("event",), ev_obs["delta"] * bc, {"units": "m"})
    data["event_delta_dot"] = (("event",), ev_obs["ddelta"] * bc * wn, {"units": "m/s"})
    data["event_phase"] = (
        ("event",),
        np.mod(raw["event_time"] / period_tau, 1.0),
        {"units": "1", "long_name": "mesh phase at the event"},
    )
    data["strobe_time"] = (("strobe",), raw["strobe_time"] / wn, {"units": "s"})
    data["strobe_state"] = (("strobe", "state"), raw["strobe_state"], {"units": "1"})
    data["strobe_delta"] = (("strobe",), strobe_obs["delta"] * bc, {"units": "m"})
    data["strobe_delta_dot"] = (("strobe",), strobe_obs["ddelta"] * bc * wn, {"units": "m/s"})
    coords["state"] = ("state", names)
    ds = xr.Dataset(data, coords=coords)
    counts = dict(zip(EVENT_KINDS, raw["event_counts"]))
    stats = raw["stats"]
    ds.attrs.update(
        {
            "omega": omega,
            "rpm": float(system.rpm(omega)),
            "mesh_frequency_hz": omega * wn / (2 * math.pi),
            "natural_frequency_rad_s": wn,
            "stiffness_scale_N_per_m": kbar,
            "stiffness_scale": system.stiffness_scale_source,
            "length_scale_m": bc,
            "half_backlash_m": system.half_backlash,
            "stiffness_model": system.stiffness,
            "form": system.form,
            "revolution_period": system.revolution_period,
            "section_every_periods": int(raw["strobe_every"]),
            **settled_part_ratios(raw["batches"]),
            **{f"{k}_count": int(v) for k, v in counts.items()},
            **{f"solver_{k}": v for k, v in stats.items()},
            "final_state": list(raw["final_state"]),
            "final_mode": MODES[raw["final_mode"]],
        }
    )
    if raw["energy"] is not None:
        for k, v in raw["energy"].items():
            ds.attrs[f"work_{k}"] = v
    if raw["signal"] is not None:
        from geardyn.engine.dte import dte_statistics, static_deflection

        stats = dte_statistics(system, **signal_si(np.asarray(raw["signal"]), bc, kbar * bc))
        ds.attrs.update({f"{k}_{u}" if u != "1" else k: float(v) for k, (v, u) in stats.items()})
        ds.attrs["static_deflection_m"] = static_deflection(system)
    return ds


#: The ratios of a record, each given over its settled part (the headline) and, beside it, over
#: the whole record (`NAME_whole_record`).
RECORD_RATIOS = ("disengagement_ratio", "back_side_ratio", "drive_side_ratio", "impacts_per_period")


def _ratios(batches: np.ndarray) -> dict[str, float]:
    """The RECORD_RATIOS of batches of a record (rows of the core's BATCH_COLUMNS)."""
    col = dict(zip(BATCH_COLUMNS, np.asarray(batches, dtype=float).T))
    time = col["time_drive"] + col["time_separated"] + col["time_back"]
    total = time.sum()
    return {
        "disengagement_ratio": col["time_separated"].sum() / total,
        "back_side_ratio": col["time_back"].sum() / total,
        "drive_side_ratio": col["time_drive"].sum() / total,
        "impacts_per_period": (col["drive_impact"] + col["back_impact"]).sum() / col["periods"].sum(),
    }


def settled_part_ratios(batches: np.ndarray) -> dict:
    """The record's ratios over its settled part, the second half of its batches (the part the
    settledness check holds the first half's batches against, §5.8), so that a transient left
    at the start of the record does not enter them; beside each, its value over the whole
    record; `settled_part_periods` says how long the part is."""
    batches = np.asarray(batches, dtype=float).reshape(-1, len(BATCH_COLUMNS))
    part = batches[batches.shape[0] // 2 :]
    whole = {f"{k}_whole_record": v for k, v in _ratios(batches).items()}
    periods = int(part[:, BATCH_COLUMNS.index("periods")].sum())
    return {**_ratios(part), **whole, "settled_part_periods": periods}


def signal_si(raw: np.ndarray, length: float, force: float) -> dict[str, np.ndarray]:
    """The core's signal columns (SIGNAL_COLUMNS, last axis; lengths over b_c, forces over
    k̄ b_c) in SI: delta_centre, delta_mean, delta_mean_square_dev (about the centre), delta_min,
    delta_max [m, m²] and mesh_force_max [N]."""
    col = {name: raw[..., i] for i, name in enumerate(SIGNAL_COLUMNS)}
    centre = col["centre"] * length
    return {
        "delta_centre": centre,
        "delta_mean": centre + col["mean_dev"] * length,
        "delta_mean_square_dev": col["mean_square_dev"] * length**2,
        "delta_min": col["delta_min"] * length,
        "delta_max": col["delta_max"] * length,
        "mesh_force_max": col["force_max"] * force,
    }
