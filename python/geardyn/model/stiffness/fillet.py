"""Fillet-foundation (gear body) compliance of Sainsot, Velex & Duverger (2004), docs/model.md §3.3.

    1/k_f = cos² α1 / (E L) · [L* (u_f/S_f)² + M* (u_f/S_f) + P* (1 + Q* tan² α1)]

with the polynomial fits X*(h_f, θ_f) = A/θ_f² + B h_f² + C h_f/θ_f + D/θ_f + E h_f + F and
our conventions for θ_f, S_f and u_f (public codes disagree; see docs/model.md §3.3). θ_f is
that of a rack-generated fillet by default (Sainsot's), or the chord angle of the flank; u_f is
measured from the θ_f chord by default, or from the root circle, the base circle, or to the
contact point itself (TVMSVariant fields `fillet_angle`, `fillet_height`).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from geardyn.model.geometry import GearPair, ToothGeometry
from geardyn.model.stiffness.tooth import Material
from geardyn.model.stiffness.variants import DEFAULT_VARIANT, TVMSVariant

#: (A, B, C, D, E, F) for L*, M*, P*, Q* (Sainsot et al. 2004, Table 1).
COEFFICIENTS = {
    "L": (-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045),
    "M": (60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086),
    "P": (-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236),
    "Q": (-6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904),
}
#: Range over which the fit was made.
H_F_RANGE = (1.4, 7.0)
THETA_F_RANGE = (0.01, 0.12)


class FilletFitRangeWarning(UserWarning):
    """The Sainsot fit is used outside the range it was fitted on."""


def _poly(name: str, h_f: float, theta_f: float) -> float:
    a, b, c, d, e, f = COEFFICIENTS[name]
    return a / theta_f**2 + b * h_f**2 + c * h_f / theta_f + d / theta_f + e * h_f + f


def rack_tip_land(pair: GearPair, tip_radius: float) -> float:
    """Half width e* (in modules) of the flat tip of the generating rack's tooth.

    The rack tooth is πm/2 wide at its reference line, its flanks lean at α0, its tip lies
    h_f* m beyond the reference line and is rounded with radius ρ* m tangent to flank and tip:
    e* = π/4 − h_f* tan α0 − ρ* (1 − sin α0) / cos α0.
    """
    a0 = pair.pressure_angle
    return (
        math.pi / 4
        - pair.dedendum_coefficient * math.tan(a0)
        - tip_radius * (1 - math.sin(a0)) / math.cos(a0)
    )


def rack_generated_fillet_angle(pair: GearPair, which: str, tip_radius: float) -> float:
    """θ_f [rad] at the junction of a rack-generated fillet with the root circle.

    The rack's flat tip generates the root circle; its end (half width e* m from the middle of
    the tooth space) touches the root circle when the rack has rolled e* m along the generating
    pitch circle R = m z / 2, i.e. at the angle e* m / R from the middle of the space. The tooth
    centre line is π / z from there: θ_f = π / z − 2 e* / z (any profile shift: it moves the rack,
    not its tooth).
    """
    z = getattr(pair, which).z
    land = rack_tip_land(pair, tip_radius)
    if land < 0.0:
        a0 = pair.pressure_angle
        widest = rack_tip_land(pair, 0.0) * math.cos(a0) / (1 - math.sin(a0))
        raise ValueError(
            f"rack tip radius ρ* = {tip_radius:g} modules leaves the rack no flat tip: at most "
            f"{widest:.4f} for dedendum_coefficient = {pair.dedendum_coefficient:g} and this pressure angle"
        )
    return math.pi / z - 2.0 * land / z


def fillet_angle(pair: GearPair, which: str, variant: TVMSVariant = DEFAULT_VARIANT) -> float:
    """θ_f of one gear in the variant's convention: the chord angle or the rack-generated one."""
    if variant.fillet_angle == "chord":
        return pair.tooth(which).root_half_angle
    return rack_generated_fillet_angle(pair, which, variant.tip_radius)


def fillet_parameters(t: ToothGeometry, theta_f: float | None = None) -> dict[str, float]:
    """h_f = Rf / r_int, θ_f (default: the chord angle), S_f = 2 Rf θ_f, the fitted coefficients."""
    h_f = t.root_radius / t.bore_radius
    theta_f = t.root_half_angle if theta_f is None else theta_f
    out = {"h_f": h_f, "theta_f": theta_f, "S_f": 2.0 * t.root_radius * theta_f}
    out.update({f"{n}*": _poly(n, h_f, theta_f) for n in COEFFICIENTS})
    return out


def check_fit_range(t: ToothGeometry, which: str, theta_f: float | None = None) -> list[str]:
    """A note per quantity outside the fit's range, naming the value, each also warned (the
    compliance is computed anyway): results record the notes (`stiffness_notes_json`)."""
    p = fillet_parameters(t, theta_f)
    notes = [
        f"{which}: {label} = {p[key]:.4g} is outside the Sainsot fit range [{lo}, {hi}]; fillet "
        "compliance extrapolated"
        for key, (lo, hi), label in (
            ("h_f", H_F_RANGE, "Rf / bore_radius"),
            ("theta_f", THETA_F_RANGE, "fillet-foundation angle θ_f [rad]"),
        )
        if not lo <= p[key] <= hi
    ]
    for note in notes:
        warnings.warn(note, FilletFitRangeWarning, stacklevel=3)
    return notes


def fillet_height(
    t: ToothGeometry, alpha1: np.ndarray, theta_f: float, convention: str = "chord"
) -> np.ndarray:
    """u_f [m] at force angles α1 in one of the conventions of `TVMSVariant.fillet_height`.

    Along the tooth centre line, from the foundation's reference to the force: the force's line
    of action crosses the centre line Rb / cos α1 from the gear centre, the contact point itself
    lies Rb [(α1 + α2) sin α1 + cos α1] from it (docs/model.md §3.1, §3.3).
    """
    if convention == "chord":  # the root chord at θ_f (geardyn's default, docs/model.md §3.3)
        return t.base_radius / np.cos(alpha1) - t.root_radius * math.cos(theta_f)
    if convention == "root_circle":
        return t.base_radius / np.cos(alpha1) - t.root_radius
    if convention == "base_circle":  # the tooth's section at the base circle, Rb cos α2
        return t.base_radius / np.cos(alpha1) - t.base_radius * math.cos(t.half_tooth_angle)
    if convention == "contact_point":
        a2 = t.half_tooth_angle
        return t.base_radius * ((alpha1 + a2) * np.sin(alpha1) + np.cos(alpha1)) - t.root_radius
    raise ValueError(f"unknown fillet_height convention {convention!r}")


def fillet_compliance(
    t: ToothGeometry,
    mat: Material,
    alpha1: np.ndarray,
    theta_f: float | None = None,
    height: str = DEFAULT_VARIANT.fillet_height,
) -> np.ndarray:
    """Fillet-foundation compliance [m/N] at force angles α1 (friction-independent), u_f in the
    convention `height` (`fillet_height`)."""
    alpha1 = np.atleast_1d(np.asarray(alpha1, dtype=float))
    p = fillet_parameters(t, theta_f)
    u_f = fillet_height(t, alpha1, p["theta_f"], height)
    ratio = u_f / p["S_f"]
    bracket = p["L*"] * ratio**2 + p["M*"] * ratio + p["P*"] * (1.0 + p["Q*"] * np.tan(alpha1) ** 2)
    return np.cos(alpha1) ** 2 / (mat.youngs_modulus * mat.face_width) * bracket
