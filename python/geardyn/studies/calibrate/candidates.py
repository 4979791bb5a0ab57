"""The candidates of both searches: the unknowns and their ranges, the candidate system
they make of a base, and the unit cube the searches move in."""

from __future__ import annotations

import math

import numpy as np

from geardyn.model.system import GearBearingSystem

UNKNOWNS = {  # name: (low, high), searched in log space
    "load_torque": (1.0, 80.0),
    "te_amplitude": (0.2e-6, 15e-6),
    "mesh_damping_ratio": (0.01, 0.15),
    "inertia_factor": (0.25, 1.2),  # I ≤ m Ra² (a ring at the tip circle): f ≤ (Ra/R)² ≈ 1.22
}


def apply(base: GearBearingSystem, params: dict) -> GearBearingSystem:
    """The candidate system: the unknowns set on the base (inertia_factor → both inertias;
    te_ratio2 and te_phase2 → a second transmission-error harmonic beside te_amplitude)."""
    derived = {"inertia_factor", "te_amplitude", "te_ratio2", "te_phase2"}
    fields = {k: v for k, v in params.items() if k not in derived}
    if "te_ratio2" in params:
        fields["te"] = te_harmonics(params)
    elif "te_amplitude" in params:
        fields["te_amplitude"] = params["te_amplitude"]
    if "inertia_factor" in params:
        f = params["inertia_factor"]
        for name, mass, gear in (
            ("inertia_pinion", base.mass_pinion, "pinion"),
            ("inertia_gear", base.mass_gear, "gear"),
        ):
            fields[name] = f * mass * base.pair.tooth(gear).pitch_radius ** 2
    return base.with_(**fields)


def te_harmonics(params: dict) -> list[dict]:
    """The transmission error of a route candidate: A cos(Ωτ) + r₂A cos(2Ωτ + ψ₂)."""
    a = params["te_amplitude"]
    return [
        {"order": 1, "amplitude": a, "phase": 0.0},
        {"order": 2, "amplitude": params["te_ratio2"] * a, "phase": params["te_phase2"]},
    ]


def _to_unit(params: dict) -> np.ndarray:
    return np.array(
        [
            (math.log(params[k]) - math.log(lo)) / (math.log(hi) - math.log(lo))
            for k, (lo, hi) in UNKNOWNS.items()
        ]
    )


def _from_unit(x: np.ndarray) -> dict:
    return {
        k: float(math.exp(math.log(lo) + float(np.clip(v, 0, 1)) * (math.log(hi) - math.log(lo))))
        for v, (k, (lo, hi)) in zip(x, UNKNOWNS.items())
    }


#: Shaft seats of the inertia bounds: a steel shaft of the bore's radius and this length (two
#: bearings and a coupling beside a 27 mm face) adds ½ ρ π r⁴ L to the blank's inertia.
SHAFT_LENGTH = 0.2  # m
STEEL_DENSITY = 7850.0  # kg/m³


def inertia_bounds(base: GearBearingSystem, gear: str) -> tuple[float, float]:
    """(solid disc to the root circle, ½ m Rf²; a ring at the tip circle, m Ra², plus the shaft):
    every blank of mass m with its teeth lies between."""
    tooth = base.pair.tooth(gear)
    mass = base.mass_pinion if gear == "pinion" else base.mass_gear
    r = getattr(base.pair, gear).bore_radius
    shaft = 0.5 * STEEL_DENSITY * math.pi * r**4 * SHAFT_LENGTH
    return 0.5 * mass * tooth.root_radius**2, mass * tooth.tip_radius**2 + shaft


#: The ranges `bounds = "wide"` widens (docs/calibration.md): the TE amplitude to 50 µm, five
#: times the chen2026 backlash (b only scales W and e, so this is also a smaller b at the same TE), the
#: mesh damping from nearly undamped to heavily damped meshes. The inertias stay within what
#: blanks of the given masses allow (`inertia_bounds`): they cannot be widened physically.
WIDE_BOUNDS = {"te_amplitude": (0.2e-6, 50e-6), "mesh_damping_ratio": (0.005, 0.25)}


def route_unknowns(base: GearBearingSystem, bounds: str = "paper") -> dict[str, tuple[float, float, str]]:
    """The unknowns of the route search: name → (low, high, "log" | "linear"); `bounds` "wide"
    widens the TE amplitude and the mesh damping (WIDE_BOUNDS)."""
    wide = WIDE_BOUNDS if bounds == "wide" else {}
    return {
        "load_torque": (1.0, 80.0, "log"),
        "te_amplitude": (*wide.get("te_amplitude", (0.2e-6, 20e-6)), "log"),
        "te_ratio2": (0.0, 0.5, "linear"),
        "te_phase2": (-math.pi, math.pi, "linear"),
        "mesh_damping_ratio": (*wide.get("mesh_damping_ratio", (0.01, 0.15)), "log"),
        "inertia_pinion": (*inertia_bounds(base, "pinion"), "log"),
        "inertia_gear": (*inertia_bounds(base, "gear"), "log"),
    }


def from_unit(x, unknowns: dict) -> dict:
    """Parameters from a point of the unit cube (log or linear in each unknown)."""
    out = {}
    for v, (k, (lo, hi, scale)) in zip(x, unknowns.items()):
        v = float(np.clip(v, 0.0, 1.0))
        out[k] = math.exp(math.log(lo) + v * math.log(hi / lo)) if scale == "log" else lo + v * (hi - lo)
    return out


def route_params(system: GearBearingSystem) -> dict:
    """The route unknowns of a system (the inverse of `apply` for them): a preset's calibrated
    point, to re-evaluate or to map around."""
    te = system.te
    a = te[0].amplitude if te else 0.0
    second = next((h for h in te if h.order == 2), None)
    return {
        "load_torque": system.load_torque,
        "te_amplitude": a,
        "te_ratio2": second.amplitude / a if second and a else 0.0,
        "te_phase2": second.phase if second else 0.0,
        "mesh_damping_ratio": system.mesh_damping_ratio,
        "inertia_pinion": system.inertia_pinion,
        "inertia_gear": system.inertia_gear,
    }


def to_unit(params: dict, unknowns: dict) -> np.ndarray:
    """The unit-cube point of parameters (the inverse of `from_unit`)."""
    return np.array(
        [
            math.log(params[k] / lo) / math.log(hi / lo) if scale == "log" else (params[k] - lo) / (hi - lo)
            for k, (lo, hi, scale) in unknowns.items()
        ]
    )
