"""The pair stiffness of a standard spur pair from its SI values, without geardyn, for the tests.

Geometry (docs/model.md §1.2, no profile shift): R = m z/2, Rb = R cos α0, Ra = R + h_a* m,
Rf = R − h_f* m, α2 = π/(2z) + inv α0; the line of action T1T2 = (R1 + R2) sin α0, contact from
ρ_s = T1T2 − sqrt(Ra2² − Rb2²) to ρ_e = sqrt(Ra1² − Rb1²) (distances from T1), the base pitch
p_b = π m cos α0, ε = (ρ_e − ρ_s)/p_b and the pitch point q_P = (Rb1 tan α0 − ρ_s)/p_b.

The pair stiffness at pair coordinate q (§3.4), 1/k = 1/k_h + Σ_gears (1/k_tooth + 1/k_f), with
the friction toward each tooth's root before the pitch point and toward its tip after (§2.3):

* each tooth's bending, shear and compression by direct integration of the beam energies along
  the centre line of a flank built from the polar involute (tests/beam_energy.py), not by the
  closed forms geardyn evaluates;
* the fillet foundation of Sainsot, Velex & Duverger (2004), the coefficients of their Table 1
  written out here, with docs/model.md §3.3's conventions: h_f = Rf / r_int, θ_f where the flank
  meets the root circle (on the straight flank below the base circle, or the polar involute),
  S_f = 2 Rf θ_f, u_f = Rb / cos α1 − Rf cos θ_f;
* the Hertzian contact, k_h = π E L / (4 (1 − ν²)).

Each smooth piece (the approach [0, q_P), the recess [q_P, ε)) is interpolated here by a
Chebyshev series of degree 24, and k̄ = ∫_0^ε k dq is its exact integral. The beam energies are
converged to ~1e-11 (the central difference of the flank's tangent rounds at ~1e-12): on the
paper's pair the series fall to that floor, ~5e-12 of the first coefficient, by degree 16, and
the trailing coefficients are checked below 1e-10.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
from beam_energy import contact_force, direct_compliances, flank_point
from numpy.polynomial import Chebyshev

#: Sainsot, Velex & Duverger (2004), Table 1: X* = A/θ_f² + B h_f² + C h_f/θ_f + D/θ_f + E h_f + F.
SAINSOT = {
    "L": (-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045),
    "M": (60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086),
    "P": (-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236),
    "Q": (-6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904),
}
DEGREE = 24


def involute(a: float) -> float:
    return math.tan(a) - a


def chord_fillet_angle(tooth) -> float:
    """θ_f: where the flank meets the root circle, seen from the centre: the straight flank at
    half thickness Rb sin α2 when Rf < Rb, else the polar involute at radius Rf."""
    rb, a2, rf = tooth.base_radius, tooth.half_tooth_angle, tooth.root_radius
    if rf < rb:
        return math.asin(rb * math.sin(a2) / rf)
    x, y = flank_point(math.sqrt((rf / rb) ** 2 - 1), rb, a2)
    return math.atan2(x, y)


def fillet_height_by_construction(tooth, alpha1: float, theta_f: float, convention: str) -> float:
    """u_f [m] in one of the conventions of `TVMSVariant.fillet_height`, drawn: the contact on
    the polar involute, the force along its normal (tests/beam_energy.py), the point where that
    line crosses the centre line x = 0, and the reference measured on the drawing: the root
    chord at θ_f, the root circle, the involute's start on the base circle, or (contact_point)
    the contact point itself above the root circle."""
    rb, a2, rf = tooth.base_radius, tooth.half_tooth_angle, tooth.root_radius
    t_c = alpha1 + a2  # roll parameter of the contact (its distance along the line of action / Rb)
    x, y = flank_point(t_c, rb, a2)
    if convention == "contact_point":
        return y - rf
    nx, ny = contact_force(t_c, rb, a2, 0.0)
    crossing = y - x * ny / nx
    reference = {
        "chord": rf * math.cos(theta_f),
        "root_circle": rf,
        "base_circle": flank_point(0.0, rb, a2)[1],
    }[convention]
    return crossing - reference


def sainsot(
    tooth, alpha1: float, theta_f: float, young: float, width: float, u: float | None = None
) -> float:
    """The fillet-foundation compliance of Sainsot, Velex & Duverger (2004) [m/N], with u_f = u
    (default: docs/model.md §3.3's, from the root chord at θ_f to the force's line of action)."""
    h = tooth.root_radius / tooth.bore_radius
    x = {
        n: a / theta_f**2 + b * h**2 + c * h / theta_f + d / theta_f + e * h + f
        for n, (a, b, c, d, e, f) in SAINSOT.items()
    }
    if u is None:
        u = tooth.base_radius / math.cos(alpha1) - tooth.root_radius * math.cos(theta_f)
    ratio = u / (2 * tooth.root_radius * theta_f)
    bracket = x["L"] * ratio**2 + x["M"] * ratio + x["P"] * (1 + x["Q"] * math.tan(alpha1) ** 2)
    return math.cos(alpha1) ** 2 / (young * width) * bracket


@dataclass(frozen=True)
class Piece:
    lo: float
    hi: float
    friction_sign: float  # −1 on the approach, +1 on the recess
    k: Chebyshev  # N/m over [lo, hi]


class PairReference:
    """The geometry and pair stiffness of the [pair] table of a config (a TOML dict) and its μ."""

    def __init__(self, pair: dict, mu: float):
        assert not any(pair[g].get("profile_shift", 0.0) for g in ("pinion", "gear"))
        self.mu = mu
        m, a0 = pair["module"], math.radians(pair["pressure_angle_deg"])
        young, nu = pair.get("youngs_modulus", 2.06e11), pair.get("poisson_ratio", 0.3)
        self.material = (young, nu, pair["face_width"])
        ha, hf = pair.get("addendum_coefficient", 1.0), pair.get("dedendum_coefficient", 1.25)
        self.z1 = pair["pinion"]["z"]
        self.teeth = {}
        for g in ("pinion", "gear"):
            z, r = pair[g]["z"], 0.5 * m * pair[g]["z"]
            self.teeth[g] = SimpleNamespace(
                z=z,
                pitch_radius=r,
                base_radius=r * math.cos(a0),
                tip_radius=r + ha * m,
                root_radius=r - hf * m,
                half_tooth_angle=math.pi / (2 * z) + involute(a0),
                bore_radius=pair[g]["bore_radius"],
            )
        t1, t2 = self.teeth["pinion"], self.teeth["gear"]
        self.loa_length = (t1.pitch_radius + t2.pitch_radius) * math.sin(a0)
        self.rho_start = self.loa_length - math.sqrt(t2.tip_radius**2 - t2.base_radius**2)
        rho_end = math.sqrt(t1.tip_radius**2 - t1.base_radius**2)
        self.base_pitch = math.pi * m * math.cos(a0)
        self.contact_ratio = (rho_end - self.rho_start) / self.base_pitch
        self.pitch_phase = (t1.base_radius * math.tan(a0) - self.rho_start) / self.base_pitch
        self.pieces = [
            self._piece(0.0, self.pitch_phase, -1.0),
            self._piece(self.pitch_phase, self.contact_ratio, 1.0),
        ]
        self.mean = sum(float(p.k.integ(lbnd=p.lo)(p.hi)) for p in self.pieces)

    def pair_stiffness(self, q: float, s: float) -> float:
        """k [N/m] of one pair at q with friction sign s (direct, not interpolated)."""
        young, nu, width = self.material
        rho1 = self.rho_start + q * self.base_pitch
        compliance = 4 * (1 - nu**2) / (math.pi * young * width)
        for g, rho in (("pinion", rho1), ("gear", self.loa_length - rho1)):
            t = self.teeth[g]
            alpha1 = rho / t.base_radius - t.half_tooth_angle
            compliance += direct_compliances(t, alpha1, s * self.mu, material=self.material)
            compliance += sainsot(t, alpha1, chord_fillet_angle(t), young, width)
        return 1.0 / compliance

    def _piece(self, lo: float, hi: float, s: float) -> Piece:
        fit = Chebyshev.interpolate(
            np.vectorize(lambda q: self.pair_stiffness(q, s)), DEGREE, domain=[lo, hi]
        )
        tail = np.max(np.abs(fit.coef[-4:])) / abs(fit.coef[0])
        assert tail < 1e-10, f"the Chebyshev series of [{lo}, {hi}) has not converged: {tail:.1e}"
        return Piece(lo, hi, s, fit)
