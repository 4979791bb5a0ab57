"""Time-varying mesh stiffness (DTVMS) of a spur pair with sliding friction (docs/model.md §3.4).

One pair's stiffness k_pair(q) is a smooth function of its pair coordinate q = (ρ1 − ρ_s)/p_b on
the approach [0, q_P) and on the recess [q_P, ε), with a jump at the pitch point q_P where
friction reverses. Each smooth piece is held as a Chebyshev interpolant accurate to ~1e-13
relative; the mesh stiffness k_m(u) = Σ_j k_pair(u + j) at mesh phase u then has exact
breakpoints (pair enters, pair leaves, pitch crossing). The same pieces are what the Rust core
consumes (`geardyn._core.PairStiffness`), so what is plotted is what the dynamics integrates.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
import numpy.polynomial.chebyshev as cheb

import geardyn._core as _core
from geardyn.model.geometry import GearPair
from geardyn.model.stiffness.fillet import check_fit_range, fillet_angle, fillet_compliance
from geardyn.model.stiffness.tooth import Material, hertz_compliance, tooth_compliances
from geardyn.model.stiffness.variants import DEFAULT_VARIANT, TVMSVariant

GEARS = ("pinion", "gear")
TOOTH_PARTS = ("bending", "shear", "axial", "fillet")
CHEB_TOL = 1e-14  # relative size of the neglected Chebyshev tail
CHEB_MAX_DEGREE = 512

#: A tooth's bending/shear/axial compliances: (tooth, material, α1, s μ, variant) → {part: array}.
ToothModel = Callable[..., dict[str, np.ndarray]]


@dataclass(frozen=True)
class Breakpoint:
    """A point of one mesh period where k_m (or the friction direction) is not smooth."""

    angle: float  # pinion angle [rad] within the first mesh period
    phase: float  # mesh phase u ∈ [0, 1)
    kind: str  # pair_enters | pair_leaves | pitch_crossing | piece_boundary
    pair: int  # which pair (0 = most recently entered) causes it


@dataclass(frozen=True)
class Piece:
    """One smooth piece of the pair stiffness on q ∈ [lo, hi), with friction sign λ."""

    lo: float
    hi: float
    friction_sign: float
    coeffs: np.ndarray  # Chebyshev coefficients on [lo, hi]

    def __call__(self, q: np.ndarray) -> np.ndarray:
        return cheb.chebval((2.0 * np.asarray(q) - self.lo - self.hi) / (self.hi - self.lo), self.coeffs)


def contact_angles(pair: GearPair, q: np.ndarray) -> dict[str, np.ndarray]:
    """Force angle α1 on each gear at pair coordinate q (docs/model.md §2.2: α1 = ρ_i / Rb_i − α2_i)."""
    rho1 = pair.contact_start + np.asarray(q, dtype=float) * pair.base_pitch
    rho = {"pinion": rho1, "gear": pair.line_of_action_length - rho1}
    return {g: rho[g] / pair.tooth(g).base_radius - pair.tooth(g).half_tooth_angle for g in GEARS}


def friction_sign(pair: GearPair, q: np.ndarray) -> np.ndarray:
    """s = −1 before the pitch point (approach), +1 from it on (recess); same on both gears."""
    return np.where(np.asarray(q) < pair.pitch_phase, -1.0, 1.0)


def friction_bounds(pair: GearPair) -> list[tuple[float, float, float]]:
    """(lo, hi, s): the intervals of the path [0, ε) with one friction direction s (§2.3)."""
    eps, qp = pair.contact_ratio, pair.pitch_phase
    if 0.0 < qp < eps:
        return [(0.0, qp, -1.0), (qp, eps, 1.0)]
    return [(0.0, eps, 1.0 if qp <= 0 else -1.0)]  # pitch point off the path (large profile shift)


def pair_compliances(
    pair: GearPair,
    mu: float,
    q: np.ndarray,
    sign: float | None = None,
    variant: TVMSVariant = DEFAULT_VARIANT,
    teeth: Mapping[str, ToothModel] | None = None,
    contact_width: float | None = None,
):
    """All compliances [m/N] of one pair at pair coordinates q: {(gear, part): array, 'hertz'}.

    `sign` forces the friction direction (used to evaluate a piece up to its end); by default it
    follows the pitch point. `variant` selects the literature form of each ingredient. `teeth`
    replaces, per gear, the bending/shear/axial compliance of the tooth (a callable with the
    signature of `tooth_compliances`: a cracked or narrowed tooth, damage.py); `contact_width`
    is the face width of the Hertzian contact [m] (default: the pair's).
    """
    q = np.atleast_1d(np.asarray(q, dtype=float))
    mat = material(pair)
    angles = contact_angles(pair, q)
    signs = friction_sign(pair, q) if sign is None else np.full_like(q, sign)
    out: dict = {}
    for g in GEARS:
        tooth = pair.tooth(g)
        tooth_model = (teeth or {}).get(g, tooth_compliances)
        parts = {}
        for s in np.unique(signs):  # the integrals are evaluated per friction direction
            sel = signs == s
            s_mu = {part: sign * mu for part, sign in variant.friction_signs(g, s).items()}
            comp = tooth_model(tooth, mat, angles[g][sel], s_mu, variant)
            for k, v in comp.items():
                parts.setdefault(k, np.empty_like(q))[sel] = v
        theta_f = fillet_angle(pair, g, variant)
        parts["fillet"] = fillet_compliance(tooth, mat, angles[g], theta_f, variant.fillet_height)
        out.update({(g, k): v for k, v in parts.items()})
    contact = mat if contact_width is None else replace(mat, face_width=contact_width)
    out["hertz"] = np.full_like(q, hertz_compliance(contact, variant))
    return out


def total_compliance(components: dict) -> np.ndarray:
    return sum(components.values())


def material(pair: GearPair) -> Material:
    return Material(pair.youngs_modulus, pair.poisson_ratio, pair.face_width)


def interpolate(f, lo: float, hi: float, scale: float = 0.0) -> np.ndarray:
    """Chebyshev interpolant of f on [lo, hi], degree doubled until the tail is negligible.

    Negligible: below CHEB_TOL of the largest coefficient, or of `scale` when that is larger (a
    function that is small where it is evaluated, against the size it has elsewhere).
    """
    deg = 16
    while True:
        c = cheb.chebinterpolate(lambda t: f(0.5 * (hi - lo) * (t + 1.0) + lo), deg)
        scale = max(np.max(np.abs(c)), scale)
        if np.max(np.abs(c[-4:])) <= CHEB_TOL * scale:
            keep = np.nonzero(np.abs(c) > 0.1 * CHEB_TOL * scale)[0]
            return c[: keep[-1] + 1]
        if deg >= CHEB_MAX_DEGREE:
            raise ValueError(
                f"the pair stiffness is not smooth on the path interval [{lo:.6g}, {hi:.6g}] "
                f"(not resolved by a degree-{deg} Chebyshev series): a degenerate tooth geometry"
            )
        deg *= 2


class MeshStiffness:
    """Exact piecewise TVMS of a gear pair, evaluable at any pinion angle (rad).

    `k(theta)` is k_m at pinion angles θ, with θ = 0 where a pair enters contact (start of the
    double-contact zone); jumps are exact and the value at a breakpoint is the one after it.
    `variant` (a TVMSVariant) selects literature forms of the ingredients; the pieces' friction
    signs (used by the dynamics) stay the physical ones of docs/model.md §2.3.
    """

    def __init__(self, pair: GearPair, mu: float, variant: TVMSVariant = DEFAULT_VARIANT):
        if not (isinstance(mu, int | float) and not isinstance(mu, bool) and math.isfinite(mu)):
            raise ValueError(f"mu must be a finite number, got {mu!r}")
        if not 0.0 <= mu <= 0.5:
            raise ValueError(f"mu = {mu:g} is outside the allowed range [0, 0.5]")
        self.pair = pair
        self.mu = float(mu)
        self.variant = variant
        #: What the result cannot vouch for (fits used outside their range), one line each.
        self.notes: list[str] = [
            n for g in GEARS for n in check_fit_range(pair.tooth(g), g, fillet_angle(pair, g, variant))
        ]
        eps = pair.contact_ratio
        pieces = []
        for lo, hi, s in friction_bounds(pair):
            coeffs = interpolate(
                lambda q, s=s: 1.0 / total_compliance(pair_compliances(pair, self.mu, q, s, variant)),
                lo,
                hi,
            )
            pieces.append(Piece(lo, hi, s, coeffs))
        self.pieces: tuple[Piece, ...] = tuple(pieces)
        self.core = _core.PairStiffness(
            [(p.lo, p.hi, p.friction_sign, p.coeffs.tolist()) for p in pieces], eps
        )

    # -- evaluation ---------------------------------------------------------------------------
    @property
    def mesh_period(self) -> float:
        """Pinion angle of one mesh period, 2π / z1 [rad]."""
        return self.pair.mesh_period_angle

    def phase(self, theta) -> np.ndarray:
        """Mesh phase u ∈ [0, 1) of pinion angles θ."""
        u = np.asarray(theta, dtype=float) / self.mesh_period
        return u - np.floor(u)

    def __call__(self, theta) -> np.ndarray:
        """Mesh stiffness k_m [N/m] at pinion angles θ [rad]."""
        theta = np.asarray(theta, dtype=float)
        if not np.all(np.isfinite(theta)):
            raise ValueError("theta must be finite")
        return self.core.mesh(np.ascontiguousarray(self.phase(theta).ravel())).reshape(theta.shape)

    def pair_stiffness(self, q) -> np.ndarray:
        """One pair's stiffness [N/m] at pair coordinates q (NaN outside [0, ε))."""
        q = np.asarray(q, dtype=float)
        return self.core.pair(np.ascontiguousarray(q.ravel())).reshape(q.shape)

    @property
    def mean(self) -> float:
        """Exact mean of k_m over a mesh period [N/m] (= ∫_0^ε k_pair dq)."""
        return self.core.mean

    @cached_property
    def _extremes(self) -> tuple[float, float]:
        # Between breakpoints k_m is smooth: sample each piece densely including both ends.
        phases = [b.phase for b in self.breakpoints] + [1.0]
        vals = []
        for a, b in zip(phases[:-1], phases[1:]):
            if b - a < 1e-12:
                continue
            u = np.linspace(a, b, 4001)
            vals.append(self._mesh_on_piece(u, 0.5 * (a + b)))
        v = np.concatenate(vals)
        return float(v.min()), float(v.max())

    def _mesh_on_piece(self, u: np.ndarray, u_mid: float) -> np.ndarray:
        """k_m on a smooth interval of phase, continued to both closed ends (left/right limits)."""
        total = np.zeros_like(u)
        for j in range(math.ceil(self.pair.contact_ratio)):
            qm = u_mid + j
            for p in self.pieces:
                if p.lo <= qm < p.hi:
                    total += p(u + j)
        return total

    @property
    def min(self) -> float:
        return self._extremes[0]

    @property
    def max(self) -> float:
        return self._extremes[1]

    @cached_property
    def breakpoints(self) -> tuple[Breakpoint, ...]:
        """Breakpoints within the first mesh period, sorted by angle."""
        return tuple(
            Breakpoint(phase * self.mesh_period, phase, kind, pair)
            for phase, kind, pair in self.core.breakpoints()
        )

    @property
    def pitch_step(self) -> float:
        """k_m just before minus just after the pitch crossing [N/m] (> 0: a step down)."""
        if len(self.pieces) < 2:
            return 0.0
        a, r = self.pieces
        return float(a(a.hi) - r(r.lo))

    def components(self, theta) -> dict:
        """Compliance parts as stiffnesses [N/m] per pair in contact at angles θ.

        Returns {(gear, part): array (pairs, n)} for part in bending/shear/axial/fillet,
        {'hertz': (pairs, n)}, {'pair': (pairs, n)}; NaN where a pair is not in contact.
        """
        u = self.phase(theta).ravel()
        n_pairs = math.ceil(self.pair.contact_ratio)
        out: dict = {}
        for j in range(n_pairs):
            q = u + j
            inside = q < self.pair.contact_ratio
            comp = pair_compliances(self.pair, self.mu, q[inside], variant=self.variant)
            for key, c in comp.items():
                arr = out.setdefault(key, np.full((n_pairs, u.size), np.nan))
                arr[j, inside] = 1.0 / c
            pair_k = out.setdefault("pair", np.full((n_pairs, u.size), np.nan))
            pair_k[j, inside] = 1.0 / total_compliance(comp)
        return out

    # -- export -------------------------------------------------------------------------------
    def angles(self, periods: float = 2.0, points_per_period: int = 2000) -> np.ndarray:
        """A pinion-angle grid over `periods` mesh periods that contains every breakpoint."""
        n = max(2, int(round(periods * points_per_period)))
        theta = np.linspace(0.0, periods * self.mesh_period, n)
        extra = [b.angle + i * self.mesh_period for i in range(math.ceil(periods)) for b in self.breakpoints]
        return np.unique(np.concatenate([theta, [t for t in extra if t <= theta[-1]]]))

    def to_dataset(self, theta=None, periods: float = 2.0, points_per_period: int = 2000):
        """xarray.Dataset of k_m, each pair's stiffness and every component, with units."""
        import xarray as xr

        from geardyn.io.datasets import provenance, to_json

        theta = self.angles(periods, points_per_period) if theta is None else np.asarray(theta, float)
        comps = self.components(theta)
        pairs = np.arange(comps["pair"].shape[0])
        data = {
            "k_mesh": (("theta",), self(theta), {"units": "N/m", "long_name": "mesh stiffness k_m"}),
            "k_pair": (("pair", "theta"), comps["pair"], {"units": "N/m", "long_name": "pair stiffness"}),
            "k_hertz": (("pair", "theta"), comps["hertz"], {"units": "N/m", "long_name": "Hertzian"}),
        }
        for part in TOOTH_PARTS:
            stacked = np.stack([comps[(g, part)] for g in GEARS])
            data[f"k_{part}"] = (
                ("gear", "pair", "theta"),
                stacked,
                {"units": "N/m", "long_name": f"{part} stiffness of one tooth"},
            )
        ds = xr.Dataset(
            data,
            coords={
                "theta": ("theta", theta, {"units": "rad", "long_name": "pinion angle"}),
                "phase": ("theta", self.phase(theta), {"units": "1", "long_name": "mesh phase u"}),
                "pair": ("pair", pairs, {"long_name": "tooth pair (0 = most recently entered)"}),
                "gear": ("gear", list(GEARS)),
            },
        )
        ds.attrs.update(provenance(self.pair, self.variant, mu=self.mu))
        ds.attrs["stiffness_notes_json"] = to_json(self.notes, indent=None)
        ds.attrs.update(
            {
                "contact_ratio": self.pair.contact_ratio,
                "mean_stiffness_N_per_m": self.mean,
                "pitch_step_N_per_m": self.pitch_step,
                "breakpoints": json.dumps([b.__dict__ for b in self.breakpoints]),
                "convention": "theta = 0 where a pair enters contact; values right-continuous",
            }
        )
        return ds


def mesh_stiffness(
    pair: GearPair, mu: float = 0.0, variant: TVMSVariant | dict | None = None
) -> MeshStiffness:
    """Exact piecewise DTVMS of `pair` with coefficient of friction `mu` (docs/model.md §3).

    `variant`: a TVMSVariant (or its fields as a dict) choosing literature forms of the shear,
    root, fillet angle, Hertz and friction terms (docs/stiffness.md); None: geardyn's model.
    """
    return MeshStiffness(checked_pair(pair), mu, as_variant(variant))


def checked_pair(pair: GearPair) -> GearPair:
    if not isinstance(pair, GearPair):
        raise TypeError(f"pair must be a GearPair, got {type(pair).__name__}")
    return pair


def as_variant(variant: TVMSVariant | dict | None) -> TVMSVariant:
    """The TVMSVariant meant by a variant, the dict of its fields, or None (geardyn's model)."""
    if variant is None:
        return DEFAULT_VARIANT
    if isinstance(variant, dict):
        return TVMSVariant.model_validate(variant)
    if not isinstance(variant, TVMSVariant):
        raise TypeError(
            f"variant must be a TVMSVariant or a dict of its fields, got {type(variant).__name__}"
        )
    return variant
