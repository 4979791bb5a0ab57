"""GearTrain: shafts, gears and external spur meshes (docs/model.md §7), in SI units.

What a train is: shafts that carry gears, joined by meshes whose driver and driven gears sit on
two shafts. A shaft rotates as one rigid body, or, with two gears and a `torsional_stiffness`, as
two bodies joined by a torsional spring. In the lateral-torsional form each shaft's centre also
moves in the plane on its bearings. Every mesh is a gear pair of today (its geometry and its
potential-energy stiffness), placed by its layout angle.

Sign rules (docs/model.md §7.1): every rotation is measured in its body's own sense of rotation
in operation; the input turns counter-clockwise (`input_sense`) and every external mesh reverses
the sense. A mesh's deflection is δ = r_b,dr θ_dr − r_b,dn θ_dn + (u_dr − u_dn)·n, n the unit
vector of its line of action pointing into the driven gear (the direction of the force on it),
so that the mesh force k δ drives the driven gear and brakes the driver.

This module gives a train's statics (mesh loads from the torque balance), its kinematics (speed
ratios, mesh frequencies, the speed of a reference Ω) and its linearised modes at the meshes' mean
stiffness in contact. The train's nonlinear dynamics (contact loss and back contact per mesh)
are not built yet: the commands that integrate refuse a train config, saying so.
"""

from __future__ import annotations

import math
from collections import deque
from functools import cached_property
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import BaseModel, Field, ValidationError, field_validator, model_validator

import geardyn.schema as sc
from geardyn.fields import STRICT, ConfigError, quantity
from geardyn.io.presets import load_config, preset_path
from geardyn.model.geometry import GearPair
from geardyn.model.stiffness import TVMSVariant, mesh_stiffness
from geardyn.model.system_fields import MeshDamping

TrainForm = Literal["torsional", "lateral-torsional"]
#: The stiffness models a train's mesh offers so far: those whose mean is the potential-energy
#: pair stiffness's (the fits and the default rectangular levels have that mean by definition),
#: and a constant value. The tables (fourier, pair_table, mesh_table) come with the dynamics.
TrainStiffness = Literal["dtvms", "fttvms", "fttvms_free", "rectangular", "constant"]


class Shaft(BaseModel):
    """One shaft: its bearings (lateral-torsional form) and, carrying two gears, its torsion."""

    model_config = STRICT
    name: str = Field(min_length=1, description="the shaft's name, as gears refer to it")
    bearing_stiffness: float | tuple[float, float] | None = quantity(
        None,
        unit="N/m",
        description="bearing stiffness of the centre, one value or (x, y); "
        "read by the lateral-torsional form, which needs it",
    )
    bearing_damping: float | tuple[float, float] = quantity(
        0.0, unit="N s/m", description="bearing damping of the centre, one value or (x, y)"
    )
    torsional_stiffness: float | None = quantity(
        None,
        gt=0,
        le=1e12,
        unit="N m/rad",
        description="torsional stiffness between the shaft's two gears (unset: the shaft is one rigid body)",
    )
    torsional_damping: float = quantity(
        0.0, ge=0, le=1e9, unit="N m s/rad", description="torsional damping between the shaft's two gears"
    )

    @field_validator("bearing_stiffness", "bearing_damping")
    @classmethod
    def _pairs(cls, v):
        values = v if isinstance(v, tuple) else (v,)
        if v is not None and not all(math.isfinite(x) and 0 <= x <= 1e13 for x in values):
            raise ValueError(f"{v!r}: each value must be in [0, 1e13]")
        return v

    def bearing(self, which: str) -> tuple[float, float]:
        """(x, y) of `bearing_stiffness` or `bearing_damping`."""
        v = getattr(self, which)
        return (float(v), float(v)) if not isinstance(v, tuple) else (float(v[0]), float(v[1]))


class TrainGear(BaseModel):
    """One gear: its shaft, teeth and blank."""

    model_config = STRICT
    name: str = Field(min_length=1, description="the gear's name, as meshes refer to it")
    shaft: str = Field(min_length=1, description="the shaft that carries it")
    z: int = quantity(ge=6, le=1000, unit="1", description="number of teeth")
    profile_shift: float = quantity(0.0, ge=-1.0, le=1.0, unit="1", description="profile shift coefficient x")
    bore_radius: float = quantity(gt=0, unit="m", description="hub bore radius r_int (below the root circle)")
    mass: float = quantity(gt=0, le=1e4, unit="kg", description="mass")
    inertia: float | None = quantity(
        None,
        gt=0,
        unit="kg m²",
        description="moment of inertia (unset: ½ m r², a solid disc of the pitch radius)",
    )


class TrainMesh(BaseModel):
    """One external spur mesh: a gear pair of today (driver = its pinion, driven = its gear),
    its stiffness settings, and where it sits."""

    model_config = STRICT
    #: config keys standing for a field: key → (field, what it is)
    config_aliases: ClassVar[dict[str, tuple[str, str]]] = {
        "pressure_angle_deg": ("pressure_angle", "in degrees, in place of pressure_angle"),
        "layout_angle_deg": ("layout_angle", "in degrees, in place of layout_angle"),
    }
    name: str = Field(min_length=1, description="the mesh's name")
    driver: str = Field(min_length=1, description="the driving gear")
    driven: str = Field(min_length=1, description="the driven gear")
    module: float = GearPair.model_fields["module"]
    pressure_angle: float = GearPair.model_fields["pressure_angle"]
    face_width: float = GearPair.model_fields["face_width"]
    addendum_coefficient: float = GearPair.model_fields["addendum_coefficient"]
    dedendum_coefficient: float = GearPair.model_fields["dedendum_coefficient"]
    youngs_modulus: float = GearPair.model_fields["youngs_modulus"]
    poisson_ratio: float = GearPair.model_fields["poisson_ratio"]
    layout_angle: float = quantity(
        0.0,
        ge=-2 * math.pi,
        le=2 * math.pi,
        unit="rad",
        description="direction of the driven centre from the driver centre (from the x axis, "
        "counter-clockwise)",
    )
    phase: float = quantity(0.0, ge=0, lt=1, unit="mesh periods", description="the mesh's phase at t = 0")
    mu: float = quantity(
        0.1, ge=0, le=0.5, unit="1", description="coefficient of friction μ on the tooth flanks"
    )
    variant: TVMSVariant = Field(
        default_factory=TVMSVariant, description="variant of the potential-energy TVMS"
    )
    stiffness: TrainStiffness = Field("dtvms", description="mesh stiffness model")
    constant_stiffness: float | None = quantity(
        None, gt=0, unit="N/m", description="stiffness of the constant model (unset: the DTVMS mean)"
    )
    half_backlash: float = quantity(gt=0, le=1e-2, unit="m", description="half backlash b (backlash 2b)")
    te_amplitude: float = quantity(
        0.0, ge=0, le=1e-3, unit="m", description="amplitude of the first TE harmonic"
    )
    mesh_damping_ratio: float = quantity(ge=0, le=2, unit="1", description="mesh damping ratio ζ_m")
    mesh_damping: MeshDamping = Field("contact", description="where the mesh damping acts (as [system])")

    @model_validator(mode="before")
    @classmethod
    def _degrees(cls, data: Any) -> Any:
        if isinstance(data, dict):
            data = dict(data)
            for alias, (field, _) in cls.config_aliases.items():
                if alias in data:
                    if field in data:
                        raise ValueError(f"give {field} (rad) or {alias}, not both")
                    deg = data.pop(alias)
                    if not isinstance(deg, int | float) or isinstance(deg, bool):
                        raise ValueError(f"{alias} = {deg!r}: must be a number")
                    data[field] = math.radians(deg)
        return data

    @model_validator(mode="after")
    def _constant_used(self) -> TrainMesh:
        if self.constant_stiffness is not None and self.stiffness != "constant":
            raise ValueError(
                f"constant_stiffness is given but stiffness = {self.stiffness!r} does not use it"
            )
        return self


class GearTrain(BaseModel):
    """A train of external spur meshes (module docstring; docs/model.md §7)."""

    model_config = STRICT
    form: TrainForm = Field(
        "torsional", description="degrees of freedom: rotations, or rotations and centres"
    )
    reference_mesh: str = Field(min_length=1, description="the mesh whose frequency over its ω_n is Ω")
    input: str = Field(min_length=1, description="the input shaft (driven by the input torque)")
    output: str = Field(min_length=1, description="the output shaft (braked by load_torque)")
    input_sense: Literal["ccw", "cw"] = Field(
        "ccw", description="sense of rotation of the input shaft, seen from +z"
    )
    load_torque: float = quantity(ge=0, le=1e7, unit="N m", description="load torque on the output shaft")
    shaft: list[Shaft] = Field(min_length=2, description="the shafts")
    gear: list[TrainGear] = Field(min_length=2, description="the gears")
    mesh: list[TrainMesh] = Field(min_length=1, description="the meshes")

    @model_validator(mode="after")
    def _consistent(self) -> GearTrain:
        problems = []
        for what, items in (("shaft", self.shaft), ("gear", self.gear), ("mesh", self.mesh)):
            names = [i.name for i in items]
            problems += [
                f"{what} name = {n!r} is given twice" for n in dict.fromkeys(names) if names.count(n) > 1
            ]
        shafts, gears = {s.name for s in self.shaft}, {g.name for g in self.gear}
        shaft_list, gear_list = ", ".join(sorted(shafts)), ", ".join(sorted(gears))
        for g in self.gear:
            if g.shaft not in shafts:
                problems.append(f"gear {g.name}: shaft = {g.shaft!r} is not a shaft ({shaft_list})")
        for m in self.mesh:
            for role in ("driver", "driven"):
                if getattr(m, role) not in gears:
                    problems.append(
                        f"mesh {m.name}: {role} = {getattr(m, role)!r} is not a gear ({gear_list})"
                    )
        for key in ("input", "output"):
            if getattr(self, key) not in shafts:
                problems.append(f"{key} = {getattr(self, key)!r} is not a shaft ({shaft_list})")
        if self.reference_mesh not in {m.name for m in self.mesh}:
            problems.append(f"reference_mesh = {self.reference_mesh!r} is not a mesh")
        if problems:
            raise ValueError("; ".join(problems))
        self._check_layout()
        return self

    def _check_layout(self) -> None:
        """Shafts with one or two gears per flexible shaft, every mesh a valid pair on two shafts,
        the meshes a tree joining every shaft (a closed loop is a planetary set, not a train)."""
        on = self.gears_on
        for s in self.shaft:
            if s.torsional_stiffness is not None and len(on[s.name]) != 2:
                raise ValueError(
                    f"shaft {s.name}: torsional_stiffness joins two gears; it carries {len(on[s.name])}"
                )
            if s.torsional_stiffness is not None and s.name in (self.input, self.output):
                raise ValueError(
                    f"shaft {s.name}: the input and output shafts are rigid here (no torsional_stiffness)"
                )
            if self.form == "lateral-torsional" and s.bearing_stiffness is None:
                raise ValueError(f"shaft {s.name}: the lateral-torsional form needs bearing_stiffness [N/m]")
            if not on[s.name]:
                raise ValueError(f"shaft {s.name}: carries no gear")
        for m in self.mesh:
            a, b = self.gear_named(m.driver).shaft, self.gear_named(m.driven).shaft
            if a == b:
                raise ValueError(f"mesh {m.name}: driver and driven are on the same shaft {a}")
        self.pairs  # noqa: B018 (every pair built: one that cannot mesh is refused here)
        if len(self.mesh) != len(self.shaft) - 1 or len(self.reached) != len(self.shaft):
            raise ValueError(
                f"the meshes must join the {len(self.shaft)} shafts in a tree ({len(self.shaft) - 1} "
                f"meshes, no closed loop); {len(self.mesh)} meshes reach {len(self.reached)} shaft(s) "
                f"from {self.input}"
            )

    # -- construction -----------------------------------------------------------------------
    @classmethod
    def from_preset(cls, name: str, **overrides: Any) -> GearTrain:
        return cls.from_config(load_config(preset_path(name)), **overrides)

    @classmethod
    def from_config(cls, config: dict[str, Any], **overrides: Any) -> GearTrain:
        """From a config's [train] table and its [[train.shaft]], [[train.gear]], [[train.mesh]]
        (problems raise geardyn.fields.ConfigError, one line each)."""
        return train_from_config(config, **overrides)

    def with_(self, **changes: Any) -> GearTrain:
        """A copy with fields changed (validated again)."""
        return type(self).model_validate({**self.model_dump(), **changes})

    # -- topology ---------------------------------------------------------------------------
    def gear_named(self, name: str) -> TrainGear:
        return next(g for g in self.gear if g.name == name)

    def mesh_named(self, name: str) -> TrainMesh:
        return next(m for m in self.mesh if m.name == name)

    @cached_property
    def gears_on(self) -> dict[str, list[str]]:
        """Shaft → its gears, in file order."""
        return {s.name: [g.name for g in self.gear if g.shaft == s.name] for s in self.shaft}

    @cached_property
    def reached(self) -> dict[str, tuple[float, int]]:
        """Shaft → (speed ratio to the input, global sense ±1), through the meshes from the
        input (breadth first); an external mesh reverses the sense."""
        out = {self.input: (1.0, 1 if self.input_sense == "ccw" else -1)}
        todo = deque([self.input])
        while todo:
            s = todo.popleft()
            for m in self.mesh:
                dr, dn = self.gear_named(m.driver), self.gear_named(m.driven)
                for here, there in ((dr, dn), (dn, dr)):
                    if here.shaft == s and there.shaft not in out:
                        ratio, sense = out[s]
                        out[there.shaft] = (ratio * here.z / there.z, -sense)
                        todo.append(there.shaft)
        return out

    def pair(self, mesh: str) -> GearPair:
        """The mesh as a gear pair of today: pinion = driver, gear = driven."""
        return self.pairs[mesh]

    @cached_property
    def pairs(self) -> dict[str, GearPair]:
        """Mesh → its gear pair, built (and validated) once: the statics, the coordinates and
        the matrices read its radii and angles many times. A pair that cannot mesh is refused
        naming its mesh."""
        keys = ("module", "pressure_angle", "face_width", "addendum_coefficient", "dedendum_coefficient")
        keys += ("youngs_modulus", "poisson_ratio")
        out = {}
        for m in self.mesh:
            teeth = {
                role: {
                    k: getattr(self.gear_named(getattr(m, role)), k)
                    for k in ("z", "profile_shift", "bore_radius")
                }
                for role in ("driver", "driven")
            }
            try:
                out[m.name] = GearPair(
                    pinion=teeth["driver"], gear=teeth["driven"], **{k: getattr(m, k) for k in keys}
                )
            except ValidationError as exc:  # the pair's own messages, one line
                why = "; ".join(
                    " ".join([".".join(map(str, e["loc"])), e["msg"].removeprefix("Value error, ")]).strip()
                    for e in exc.errors()
                )
                raise ValueError(f"mesh {m.name}: {why}") from None
        return out

    # -- bodies and coordinates ---------------------------------------------------------------
    @cached_property
    def bodies(self) -> list[tuple[str, tuple[str, ...]]]:
        """The rotating bodies: (name, its gears). A rigid shaft is one body named after it; a
        shaft with torsional_stiffness is two, named shaft:gear."""
        out = []
        for s in self.shaft:
            gears = tuple(self.gears_on[s.name])
            if s.torsional_stiffness is None:
                out.append((s.name, gears))
            else:
                out += [(f"{s.name}:{g}", (g,)) for g in gears]
        return out

    def body_of(self, gear: str) -> int:
        return next(i for i, (_, gears) in enumerate(self.bodies) if gear in gears)

    def inertia(self, gear: str) -> float:
        g = self.gear_named(gear)
        if g.inertia is not None:
            return g.inertia
        r = self.pair(self._a_mesh_of(gear)).tooth(self._role_in(gear)).pitch_radius
        return 0.5 * g.mass * r**2

    def _a_mesh_of(self, gear: str) -> str:
        return next(m.name for m in self.mesh if gear in (m.driver, m.driven))

    def _role_in(self, gear: str) -> str:
        m = self.mesh_named(self._a_mesh_of(gear))
        return "pinion" if m.driver == gear else "gear"

    def base_radius(self, mesh: str, role: str) -> float:
        return self.pair(mesh).tooth("pinion" if role == "driver" else "gear").base_radius

    @property
    def coordinates(self) -> list[str]:
        """The names of the linear model's coordinates: θ of every body, then (lateral-torsional)
        x and y of every shaft centre."""
        names = [f"theta[{b}]" for b, _ in self.bodies]
        if self.form == "lateral-torsional":
            names += [f"{c}[{s.name}]" for s in self.shaft for c in ("x", "y")]
        return names

    def line_of_action(self, mesh: str) -> np.ndarray:
        """n: the unit vector of the mesh's line of action along the force on the driven gear,
        from the layout angle φ, the operating pressure angle α_w and the driver's sense s:
        n = R(φ) (sin α_w, s cos α_w) (docs/model.md §7.1)."""
        m = self.mesh_named(mesh)
        a = self.pair(mesh).operating_pressure_angle
        sense = self.reached[self.gear_named(m.driver).shaft][1]
        c, s = math.cos(m.layout_angle), math.sin(m.layout_angle)
        local = np.array([math.sin(a), sense * math.cos(a)])
        return np.array([c * local[0] - s * local[1], s * local[0] + c * local[1]])

    def deflection_gradient(self, mesh: str) -> np.ndarray:
        """g with δ = g·q for the coordinates q (`coordinates`)."""
        m = self.mesh_named(mesh)
        g = np.zeros(len(self.coordinates))
        g[self.body_of(m.driver)] += self.base_radius(mesh, "driver")
        g[self.body_of(m.driven)] -= self.base_radius(mesh, "driven")
        if self.form == "lateral-torsional":
            n, names = self.line_of_action(mesh), [s.name for s in self.shaft]
            base = len(self.bodies)
            for gear, sign in ((m.driver, 1.0), (m.driven, -1.0)):
                i = base + 2 * names.index(self.gear_named(gear).shaft)
                g[i : i + 2] += sign * n
        return g

    # -- stiffness, statics, speeds -------------------------------------------------------------
    def mean_stiffness(self, mesh: str) -> float:
        """k̄ of the mesh [N/m]: the mean of its stiffness model (the potential-energy DTVMS at
        its μ and variant, which its fits share), or its constant value."""
        m = self.mesh_named(mesh)
        if m.stiffness == "constant" and m.constant_stiffness is not None:
            return m.constant_stiffness
        return self.dtvms[mesh].mean

    @cached_property
    def dtvms(self) -> dict[str, Any]:
        """Mesh → its exact piecewise potential-energy DTVMS (MeshStiffness) at its μ and variant."""
        return {m.name: mesh_stiffness(self.pair(m.name), m.mu, m.variant) for m in self.mesh}

    @cached_property
    def static_loads(self) -> dict[str, float]:
        """The static mesh loads W [N] and the input torque [N m], from the torque balance of
        every shaft (exact: a square linear system for a tree). A mesh loaded on its back flank
        (driver and driven named the wrong way round) is refused."""
        shafts = [s.name for s in self.shaft]
        a = np.zeros((len(shafts), len(self.mesh) + 1))
        rhs = np.zeros(len(shafts))
        for j, m in enumerate(self.mesh):
            a[shafts.index(self.gear_named(m.driver).shaft), j] -= self.base_radius(m.name, "driver")
            a[shafts.index(self.gear_named(m.driven).shaft), j] += self.base_radius(m.name, "driven")
        a[shafts.index(self.input), -1] = 1.0
        rhs[shafts.index(self.output)] = self.load_torque
        x = np.linalg.solve(a, rhs)
        loads = {m.name: float(w) for m, w in zip(self.mesh, x[:-1], strict=True)}
        for name, w in loads.items():
            if w < 0:
                m = self.mesh_named(name)
                raise ConfigError(
                    [
                        f"[train] mesh {name}: the power flows from {m.driven} to {m.driver} (towards the "
                        f"output), so the static load W = {w:.4g} N would press the back flanks; swap "
                        "its driver and driven"
                    ]
                )
        return {**loads, "input_torque": float(x[-1])}

    def speed_ratio(self, shaft: str) -> float:
        """ω of the shaft over ω of the input (both positive, in their own senses)."""
        return self.reached[shaft][0]

    def mesh_frequency_ratio(self, mesh: str) -> float:
        """The mesh frequency over the input shaft's rotation frequency: z_dr × its speed ratio."""
        dr = self.gear_named(self.mesh_named(mesh).driver)
        return dr.z * self.speed_ratio(dr.shaft)

    def equivalent_mass(self, mesh: str) -> float:
        """m_e = 1 / (r_b,dr²/I_dr + r_b,dn²/I_dn) [kg], I the inertias of the two bodies it joins."""
        m = self.mesh_named(mesh)
        i = self.inertias
        return 1.0 / (
            self.base_radius(mesh, "driver") ** 2 / i[self.body_of(m.driver)]
            + self.base_radius(mesh, "driven") ** 2 / i[self.body_of(m.driven)]
        )

    @property
    def natural_frequency(self) -> float:
        """ω_n = sqrt(k̄/m_e) of the reference mesh [rad/s]: the scale of Ω."""
        return math.sqrt(self.mean_stiffness(self.reference_mesh) / self.equivalent_mass(self.reference_mesh))

    def input_rpm(self, omega) -> np.ndarray:
        """Input speed [rpm] at which the reference mesh's frequency is Ω ω_n."""
        return (
            60.0
            * np.asarray(omega)
            * self.natural_frequency
            / (2 * math.pi * self.mesh_frequency_ratio(self.reference_mesh))
        )

    # -- the linear model -----------------------------------------------------------------------
    @cached_property
    def inertias(self) -> np.ndarray:
        """Moment of inertia of every body [kg m²]."""
        return np.array([sum(self.inertia(g) for g in gears) for _, gears in self.bodies])

    def mass_matrix(self) -> np.ndarray:
        diag = list(self.inertias)
        if self.form == "lateral-torsional":
            for s in self.shaft:
                mass = sum(self.gear_named(g).mass for g in self.gears_on[s.name])
                diag += [mass, mass]
        return np.diag(diag)

    def stiffness_matrix(self) -> np.ndarray:
        """The linearised stiffness at the meshes' mean stiffness, every mesh in contact:
        Σ k̄_m g_m g_mᵀ, the shafts' torsional springs and (lateral-torsional) the bearings."""
        k = sum(
            self.mean_stiffness(m.name) * np.outer(g, g)
            for m in self.mesh
            for g in [self.deflection_gradient(m.name)]
        )
        index = {b: i for i, (b, _) in enumerate(self.bodies)}
        for s in self.shaft:
            if s.torsional_stiffness is not None:
                a, b = (index[f"{s.name}:{g}"] for g in self.gears_on[s.name])
                k[np.ix_([a, b], [a, b])] += s.torsional_stiffness * np.array([[1.0, -1.0], [-1.0, 1.0]])
        if self.form == "lateral-torsional":
            base = len(self.bodies)
            for j, s in enumerate(self.shaft):
                kx, ky = s.bearing("bearing_stiffness")
                k[base + 2 * j, base + 2 * j] += kx
                k[base + 2 * j + 1, base + 2 * j + 1] += ky
        return k

    def modes(self) -> dict[str, Any]:
        """Natural frequencies [Hz] and mass-normalised mode shapes of the linear model
        (`stiffness_matrix`, `mass_matrix`), ascending; the rigid rotation of the torsional
        train is the zero mode. Also each mode's share of strain energy per mesh."""
        m, k = self.mass_matrix(), self.stiffness_matrix()
        w = 1.0 / np.sqrt(np.diag(m))
        lam, v = np.linalg.eigh(w[:, None] * k * w[None, :])
        shapes = w[:, None] * v  # mass-normalised: φᵀ M φ = 1
        lam = np.where(np.abs(lam) < 1e-9 * np.abs(lam).max(), 0.0, lam)
        freq = np.sqrt(np.maximum(lam, 0.0)) / (2 * math.pi)
        grads = {mesh.name: self.deflection_gradient(mesh.name) for mesh in self.mesh}
        total = np.maximum(lam, np.finfo(float).tiny)
        energy = {
            name: np.where(lam > 0, self.mean_stiffness(name) * (g @ shapes) ** 2 / total, 0.0)
            for name, g in grads.items()
        }
        return {
            "frequency_Hz": freq,
            "shapes": shapes,
            "coordinates": self.coordinates,
            "mesh_energy": energy,
        }

    def campbell(self, rpm_max: float, harmonics: int = 3) -> list[dict[str, Any]]:
        """The crossings of the interference (Campbell) diagram up to `rpm_max` of the input:
        where harmonic h of a mesh's frequency equals a natural frequency, with the mode and
        the mesh's share of that mode's strain energy."""
        modes = self.modes()
        out = []
        for j, f in enumerate(modes["frequency_Hz"]):
            if f <= 0:
                continue
            for mesh in self.mesh:
                for h in range(1, harmonics + 1):
                    rpm = 60.0 * f / (h * self.mesh_frequency_ratio(mesh.name))
                    if rpm <= rpm_max:
                        out.append(
                            {
                                "mode": j,
                                "frequency_Hz": float(f),
                                "mesh": mesh.name,
                                "harmonic": h,
                                "input_rpm": float(rpm),
                                "mesh_energy_share": float(modes["mesh_energy"][mesh.name][j]),
                            }
                        )
        return sorted(out, key=lambda c: c["input_rpm"])


# -- reading a config -------------------------------------------------------------------------
def train_tables() -> sc.Tables:
    """The config tables a train reads: [train], [[train.shaft]], [[train.gear]], [[train.mesh]]."""
    return sc.derive("train", GearTrain)


def train_from_config(config: dict, tables: sc.Tables | None = None, **overrides: Any) -> GearTrain:
    """The GearTrain of a config's [train] tables; problems are reported against `tables`."""
    own, tables = tables is None, tables or train_tables()
    sc.raise_unknown(tables, sc.part_read(tables, config) if own else config)
    return sc.validated(
        tables, "train", {**sc.table_of(config, "train", "a gear train"), **overrides}, config
    )
