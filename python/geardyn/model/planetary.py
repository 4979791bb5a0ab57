"""PlanetarySet: a sun, a ring, a carrier and N planets (docs/model.md §8), in SI units; its
linear model and modes.

The lumped-parameter model of Lin & Parker (1999, J. Vib. Acoust. 121, 316): each central member
j ∈ {carrier, ring, sun} has translations x_j, y_j and a rotation u_j = r_j θ_j (r_j its base
radius; the carrier's: the radius of the planet centres), each planet n translations ζ_n
(radial), η_n (tangential) and u_n = r_p θ_n, all in the carrier's frame, the carrier held at
rest (no gyroscopic terms). The meshes are springs along their lines of action at their mean
stiffness in contact, the planet pins springs between planet and carrier, the central members
sit on bearings (translation) and torsional supports (rotation; 0: free). Planet n sits at ψ_n
from the x axis; its sun mesh acts along ψ_sn = ψ_n − α_s, its ring mesh along ψ_rn = ψ_n + α_r.

With identical, equally spaced planets the modes fall in three classes (Lin & Parker 1999):
rotational (6, simple: central members only rotate, every planet moves alike), translational
(6 pairs of multiplicity 2: central members only translate) and planet modes (3, each of
multiplicity N − 3: the central members stay at rest). `modes` names each mode's class from its
shape. `static_loads` gives the linear statics and the planets' load-sharing factor, with pin
position errors. The nonlinear dynamics of a planetary set (contact loss per mesh, TVMS, mesh
phasing) are not built yet.
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import Any

import numpy as np
from pydantic import BaseModel, Field, model_validator

from geardyn.fields import STRICT, quantity

#: The central members, in the order of their coordinates (Lin & Parker's).
CENTRAL = ("carrier", "ring", "sun")
#: Coordinates per body: central (x, y, u), planet (ζ radial, η tangential, u).
CENTRAL_COORDS, PLANET_COORDS = ("x", "y", "u"), ("zeta", "eta", "u")
#: Relative size below which a mode's part counts as zero (its class), and the relative gap
#: between eigenvalues within which they count as one (its multiplicity): the eigensolver's
#: round-off is ~1e-13 of the largest.
SHAPE_TOL, MULTIPLICITY_TOL = 1e-7, 1e-8
MODE_CLASSES = ("rigid", "rotational", "translational", "planet", "other")


def _stiffness(description: str):
    return quantity(gt=0, le=1e13, unit="N/m", description=description)


def _support(description: str):
    return quantity(0.0, ge=0, le=1e13, unit="N m/rad", description=description)


class PlanetarySet(BaseModel):
    """A simple planetary gear set of standard spur gears: its geometry, bodies and springs."""

    model_config = STRICT
    sun_teeth: int = quantity(ge=6, le=1000, unit="1", description="teeth of the sun z_s")
    planet_teeth: int = quantity(ge=6, le=1000, unit="1", description="teeth of each planet z_p")
    ring_teeth: int = quantity(
        ge=12, le=2000, unit="1", description="teeth of the ring z_r (internal; z_s + 2 z_p)"
    )
    planets: int = quantity(3, ge=1, le=16, unit="1", description="number of planets N")
    planet_angles: list[float] | None = Field(
        None,
        description="angles ψ_n of the planet centres [rad] from the x axis (unset: equally spaced, "
        "ψ_n = 2π(n − 1)/N)",
    )
    module: float = quantity(gt=0, le=0.1, unit="m", description="module m")
    pressure_angle: float = quantity(
        math.radians(20.0), gt=0, lt=math.radians(35), unit="rad", description="pressure angle α"
    )
    sun_mass: float = quantity(gt=0, le=1e4, unit="kg", description="mass of the sun")
    ring_mass: float = quantity(gt=0, le=1e4, unit="kg", description="mass of the ring")
    carrier_mass: float = quantity(gt=0, le=1e4, unit="kg", description="mass of the carrier")
    planet_mass: float = quantity(gt=0, le=1e4, unit="kg", description="mass of each planet")
    sun_inertia: float = quantity(gt=0, le=1e4, unit="kg m²", description="inertia of the sun")
    ring_inertia: float = quantity(gt=0, le=1e4, unit="kg m²", description="inertia of the ring")
    carrier_inertia: float = quantity(
        gt=0, le=1e4, unit="kg m²", description="inertia of the carrier, its planet pins included"
    )
    planet_inertia: float = quantity(gt=0, le=1e4, unit="kg m²", description="inertia of each planet")
    sun_planet_stiffness: float = _stiffness("mean stiffness of each sun–planet mesh in contact")
    ring_planet_stiffness: float = _stiffness("mean stiffness of each ring–planet mesh in contact")
    planet_bearing_stiffness: float = _stiffness("each planet's pin bearing stiffness (radial = tangential)")
    sun_bearing_stiffness: float = _stiffness("bearing stiffness of the sun's centre (x = y)")
    ring_bearing_stiffness: float = _stiffness("bearing stiffness of the ring's centre (x = y)")
    carrier_bearing_stiffness: float = _stiffness("bearing stiffness of the carrier's centre (x = y)")
    sun_torsional_stiffness: float = _support("torsional support of the sun (0: free)")
    ring_torsional_stiffness: float = _support("torsional support of the ring (0: free; large: held)")
    carrier_torsional_stiffness: float = _support("torsional support of the carrier (0: free)")

    @model_validator(mode="after")
    def _buildable(self) -> PlanetarySet:
        if self.ring_teeth != self.sun_teeth + 2 * self.planet_teeth:
            raise ValueError(
                f"ring_teeth = {self.ring_teeth}: standard gears need z_r = z_s + 2 z_p = "
                f"{self.sun_teeth + 2 * self.planet_teeth} (profile shifts are not offered yet)"
            )
        if self.planet_angles is not None and len(self.planet_angles) != self.planets:
            raise ValueError(f"planet_angles has {len(self.planet_angles)} angles for {self.planets} planets")
        teeth = self.sun_teeth + self.ring_teeth  # a planet fits where ψ (z_s + z_r) / 2π is whole
        for n, psi in enumerate(self.angles):
            turns = psi * teeth / (2 * math.pi)
            if abs(turns - round(turns)) > 1e-6:
                raise ValueError(
                    f"planet {n + 1} at ψ = {math.degrees(psi):.4f}° cannot mesh with sun and ring at once: "
                    f"ψ (z_s + z_r) / 360° = {turns:.4f} must be whole (nearest: "
                    f"{math.degrees(round(turns) * 2 * math.pi / teeth):.4f}°)"
                )
        return self

    # -- geometry ------------------------------------------------------------------------------
    @property
    def angles(self) -> list[float]:
        """ψ_n of each planet [rad]."""
        if self.planet_angles is not None:
            return list(self.planet_angles)
        return [2 * math.pi * n / self.planets for n in range(self.planets)]

    def base_radius(self, body: str) -> float:
        """r of body's u = r θ: the base radius of sun, ring or planet; the carrier's is the
        radius of the planet centres, m (z_s + z_p) / 2."""
        z = {"sun": self.sun_teeth, "ring": self.ring_teeth, "planet": self.planet_teeth}
        if body == "carrier":
            return self.module * (self.sun_teeth + self.planet_teeth) / 2
        return self.module * z[body] * math.cos(self.pressure_angle) / 2

    @property
    def coordinates(self) -> list[str]:
        """The names of the coordinates, e.g. 'sun.x', 'planet2.eta'."""
        out = [f"{j}.{c}" for j in CENTRAL for c in CENTRAL_COORDS]
        return out + [f"planet{n + 1}.{c}" for n in range(self.planets) for c in PLANET_COORDS]

    def _index(self, body: str, coord: str) -> int:
        if body in CENTRAL:
            return 3 * CENTRAL.index(body) + CENTRAL_COORDS.index(coord)
        return 9 + 3 * (int(body.removeprefix("planet")) - 1) + PLANET_COORDS.index(coord)

    # -- the linear model ------------------------------------------------------------------------
    def mass_matrix(self) -> np.ndarray:
        """M (diagonal): masses for the translations, I / r² for each u = r θ."""
        m = []
        for j in CENTRAL:
            mass, inertia = getattr(self, f"{j}_mass"), getattr(self, f"{j}_inertia")
            m += [mass, mass, inertia / self.base_radius(j) ** 2]
        planet = [self.planet_mass, self.planet_mass, self.planet_inertia / self.base_radius("planet") ** 2]
        m += planet * self.planets
        return np.diag(m)

    def springs(self) -> list[tuple[str, float, np.ndarray]]:
        """Every spring as (name, stiffness, gradient of its deflection): the potential energy is
        ½ Σ k (g · q)² (docs/model.md §8)."""
        n_dof = 9 + 3 * self.planets
        alpha = self.pressure_angle  # standard gears: both meshes work at the pressure angle
        out = []

        def grad(entries: dict[tuple[str, str], float]) -> np.ndarray:
            g = np.zeros(n_dof)
            for (body, coord), v in entries.items():
                g[self._index(body, coord)] += v
            return g

        for n, psi in enumerate(self.angles):
            p = f"planet{n + 1}"
            ps, pr = psi - alpha, psi + alpha
            sun_mesh = {
                ("sun", "x"): -math.sin(ps),
                ("sun", "y"): math.cos(ps),
                (p, "zeta"): -math.sin(alpha),
                (p, "eta"): -math.cos(alpha),
                ("sun", "u"): 1.0,
                (p, "u"): 1.0,
            }
            ring_mesh = {
                ("ring", "x"): -math.sin(pr),
                ("ring", "y"): math.cos(pr),
                (p, "zeta"): math.sin(alpha),
                (p, "eta"): -math.cos(alpha),
                ("ring", "u"): 1.0,
                (p, "u"): -1.0,
            }
            pin_radial = {("carrier", "x"): math.cos(psi), ("carrier", "y"): math.sin(psi), (p, "zeta"): -1.0}
            pin_tangential = {
                ("carrier", "x"): -math.sin(psi),
                ("carrier", "y"): math.cos(psi),
                ("carrier", "u"): 1.0,
                (p, "eta"): -1.0,
            }
            out += [
                (f"sun-{p}", self.sun_planet_stiffness, grad(sun_mesh)),
                (f"ring-{p}", self.ring_planet_stiffness, grad(ring_mesh)),
                (f"{p}-pin-radial", self.planet_bearing_stiffness, grad(pin_radial)),
                (f"{p}-pin-tangential", self.planet_bearing_stiffness, grad(pin_tangential)),
            ]
        for j in CENTRAL:
            k = getattr(self, f"{j}_bearing_stiffness")
            out += [(f"{j}-bearing-{c}", k, grad({(j, c): 1.0})) for c in ("x", "y")]
            k_u = getattr(self, f"{j}_torsional_stiffness") / self.base_radius(j) ** 2
            if k_u > 0:
                out.append((f"{j}-torsion", k_u, grad({(j, "u"): 1.0})))
        return out

    def stiffness_matrix(self) -> np.ndarray:
        """K = Σ k g gᵀ over `springs`."""
        return sum(k * np.outer(g, g) for _, k, g in self.springs())

    def static_loads(self, sun_torque: float, pin_errors: list[float] | None = None) -> dict[str, Any]:
        """The linear statics under a torque on the sun [N m], reacted by the torsional supports
        (the ring's and the carrier's; a sun support would take a share too), with each planet
        pin's tangential position error e_n [m] (the pin e_n further along its η than nominal;
        its spring's deflection gains e_n): K q = F − Σ_n k_p e_n g_n. Returns the
        displacements, each mesh's force k δ [N] and the load-sharing factor, the largest
        sun–planet force over their mean."""
        errors = np.zeros(self.planets) if pin_errors is None else np.asarray(pin_errors, dtype=float)
        if errors.shape != (self.planets,) or not np.all(np.isfinite(errors)):
            raise ValueError(f"pin_errors: give {self.planets} finite values [m], got {pin_errors!r}")
        springs = self.springs()
        error_of = {f"planet{n + 1}-pin-tangential": e for n, e in enumerate(errors)}
        force = np.zeros(9 + 3 * self.planets)
        force[self._index("sun", "u")] = sun_torque / self.base_radius("sun")
        for name, k, g in springs:
            force -= k * error_of.get(name, 0.0) * g
        k_matrix = self.stiffness_matrix()
        if np.linalg.matrix_rank(k_matrix) < len(force):
            raise ValueError(
                "the set is free to turn (a zero mode): hold the ring or the carrier with a torsional "
                "support to react the sun's torque"
            )
        q = np.linalg.solve(k_matrix, force)
        forces = {
            name: k * (float(g @ q) + error_of.get(name, 0.0))
            for name, k, g in springs
            if "planet" in name  # the meshes and pins, not the central members' supports
        }
        sun = np.array([forces[f"sun-planet{n + 1}"] for n in range(self.planets)])
        return {
            "displacement": q,
            "coordinates": self.coordinates,
            "forces": forces,
            "load_sharing_factor": float(sun.max() / sun.mean()),
        }

    @cached_property
    def _modes(self) -> dict[str, Any]:
        m, k = self.mass_matrix(), self.stiffness_matrix()
        w = 1.0 / np.sqrt(np.diag(m))
        lam, v = np.linalg.eigh(w[:, None] * k * w[None, :])
        shapes = w[:, None] * v  # mass-normalised: φᵀ M φ = 1
        lam = np.where(np.abs(lam) < 1e-9 * np.abs(lam).max(), 0.0, lam)
        return {"lam": lam, "shapes": shapes, "v": v}

    def modes(self) -> dict[str, Any]:
        """Natural frequencies [Hz] (ascending), mass-normalised shapes, and per mode its
        multiplicity (eigenvalues within MULTIPLICITY_TOL of the largest count as one) and its
        class: 'rotational' (central members only rotate, every planet alike), 'translational'
        (central members only translate), 'planet' (central members at rest), 'rigid' (a zero
        mode: a free rotation), or 'other' (a set without the symmetry the classes need)."""
        lam, shapes, v = (self._modes[k] for k in ("lam", "shapes", "v"))
        freq = np.sqrt(np.maximum(lam, 0.0)) / (2 * math.pi)
        scale = MULTIPLICITY_TOL * float(np.abs(lam).max())
        multiplicity = np.array([int(np.sum(np.abs(lam - x) <= scale)) for x in lam])
        return {
            "frequency_Hz": freq,
            "shapes": shapes,
            "coordinates": self.coordinates,
            "multiplicity": multiplicity,
            "kind": [self._kind(v[:, j], lam[j]) for j in range(len(lam))],
        }

    def _kind(self, vec: np.ndarray, lam: float) -> str:
        """The class of one mode from its shape (in the mass-weighted coordinates, unit norm)."""
        if lam == 0.0:
            return "rigid"
        central = vec[:9].reshape(3, 3)
        planets = vec[9:].reshape(self.planets, 3)
        if np.abs(central).max() < SHAPE_TOL:
            return "planet"
        if np.abs(central[:, 2]).max() < SHAPE_TOL:
            return "translational"
        if np.abs(central[:, :2]).max() < SHAPE_TOL and np.abs(planets - planets[0]).max() < SHAPE_TOL:
            return "rotational"
        return "other"
