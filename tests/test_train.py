"""Gear trains (geardyn.model.train, `geardyn modes`): the linear model, the statics and the
kinematics against references written here from docs/model.md §7 alone: the mass and stiffness
matrices assembled independently and solved with numpy.linalg.eig, the torque balance and the
power balance of the static loads, the line of action checked by the torque its force exerts,
and the one-mesh train against today's pair."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tomllib
import warnings

import numpy as np
import pytest

import geardyn as gd
from geardyn.config import load_config, preset_path
from geardyn.model.train import GearTrain

GEARDYN = [sys.executable, "-m", "geardyn"]


def trains():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the small pinions' fillet fit range: not the subject
        return {name: GearTrain.from_preset(name) for name in ("two-stage", "idler")}


TRAINS = trains()


def base_radius(train, gear: str) -> float:
    """r_b = m z cos α / 2 of a standard gear, from the mesh it is in (same module on both sides)."""
    mesh = next(m for m in train.mesh if gear in (m.driver, m.driven))
    return mesh.module * train.gear_named(gear).z * math.cos(mesh.pressure_angle) / 2


def senses(train) -> dict[str, int]:
    """Global sense of every shaft: the input's, reversed by every external mesh on the way."""
    out = {train.input: 1 if train.input_sense == "ccw" else -1}
    while len(out) < len(train.shaft):
        for m in train.mesh:
            a, b = train.gear_named(m.driver).shaft, train.gear_named(m.driven).shaft
            for x, y in ((a, b), (b, a)):
                if x in out and y not in out:
                    out[y] = -out[x]
    return out


def reference_matrices(train):
    """M and K assembled from the rules of docs/model.md §7 (rigid shafts, as both presets)."""
    shafts = [s.name for s in train.shaft]
    nθ = len(shafts)
    n = nθ + (2 * nθ if train.form == "lateral-torsional" else 0)
    mass, k = np.zeros((n, n)), np.zeros((n, n))
    sense = senses(train)
    for g in train.gear:
        j = shafts.index(g.shaft)
        r = next(m.module for m in train.mesh if g.name in (m.driver, m.driven)) * g.z / 2
        mass[j, j] += g.inertia if g.inertia is not None else 0.5 * g.mass * r**2
        if n > nθ:
            for c in (0, 1):
                mass[nθ + 2 * j + c, nθ + 2 * j + c] += g.mass
    for m in train.mesh:
        grad = np.zeros(n)
        dr, dn = train.gear_named(m.driver), train.gear_named(m.driven)
        grad[shafts.index(dr.shaft)] += base_radius(train, m.driver)
        grad[shafts.index(dn.shaft)] -= base_radius(train, m.driven)
        if n > nθ:
            a, s = m.pressure_angle, sense[dr.shaft]
            phi = m.layout_angle
            # force on the driven gear: R(φ) (sin α, s cos α)
            nvec = np.array(
                [
                    math.cos(phi) * math.sin(a) - math.sin(phi) * s * math.cos(a),
                    math.sin(phi) * math.sin(a) + math.cos(phi) * s * math.cos(a),
                ]
            )
            grad[nθ + 2 * shafts.index(dr.shaft) : nθ + 2 * shafts.index(dr.shaft) + 2] += nvec
            grad[nθ + 2 * shafts.index(dn.shaft) : nθ + 2 * shafts.index(dn.shaft) + 2] -= nvec
        k += train.mean_stiffness(m.name) * np.outer(grad, grad)
    if n > nθ:
        for j, s in enumerate(train.shaft):
            kb = s.bearing_stiffness if isinstance(s.bearing_stiffness, tuple) else (s.bearing_stiffness,) * 2
            k[nθ + 2 * j, nθ + 2 * j] += kb[0]
            k[nθ + 2 * j + 1, nθ + 2 * j + 1] += kb[1]
    return mass, k


@pytest.mark.parametrize("name", list(TRAINS))
def test_the_modes_are_those_of_an_independent_assembly(name):
    """Natural frequencies of M⁻¹K (numpy.linalg.eig, general: no symmetry used) against the
    train's (symmetric, mass-normalised): to 1e-9 of the highest, round-off of two eigen
    solvers; the shapes are M-orthonormal and solve K φ = ω² M φ."""
    train = TRAINS[name]
    mass, k = reference_matrices(train)
    lam = np.sort(np.linalg.eig(np.linalg.solve(mass, k))[0].real)
    expected = np.sqrt(np.clip(lam, 0, None)) / (2 * math.pi)
    got = train.modes()
    f = got["frequency_Hz"]
    assert len(f) == len(train.coordinates) == len(expected)
    assert np.max(np.abs(f - expected)) < 1e-9 * expected.max(), (f, expected)
    assert f[0] == 0.0 and f[1] > 100  # the rigid rotation, then the elastic modes
    phi, w2 = got["shapes"], (2 * math.pi * f) ** 2
    assert np.allclose(phi.T @ mass @ phi, np.eye(len(f)), atol=1e-9)
    assert np.max(np.abs(k @ phi - mass @ phi * w2)) < 1e-9 * np.abs(k).max() * np.abs(phi).max()


def test_the_mesh_energy_shares_of_a_torsional_mode_add_up_to_one():
    """In the torsional form all strain energy is in the meshes: the shares of each elastic
    mode sum to 1."""
    m = TRAINS["two-stage"].modes()
    total = sum(m["mesh_energy"].values())
    assert np.allclose(total[1:], 1.0, atol=1e-12) and total[0] == 0.0


def test_a_one_mesh_train_has_the_natural_frequency_of_the_pair():
    """The chen2026 pair as a one-mesh torsional train (its inertias, μ, TVMS variant): the one
    elastic mode is sqrt(k̄/m_e) of today's GearBearingSystem to 1e-12, and so is the train's
    Ω scale; m_e = 1/(r_b1²/I1 + r_b2²/I2) written out here. Its static mesh load is the
    pair's W = T1/r_b1."""
    conf = load_config(preset_path("chen2026"))
    system = gd.GearBearingSystem.from_preset("chen2026")
    p, s = conf["pair"], conf["system"]
    i1, i2 = system.inertias
    train = GearTrain.model_validate(
        {
            "reference_mesh": "m",
            "input": "a",
            "output": "b",
            # the pair's T1 acts on the pinion; the train's load on the output: T1 r_b2 / r_b1
            "load_torque": system.static_load * system.pair.tooth("gear").base_radius,
            "shaft": [{"name": "a"}, {"name": "b"}],
            "gear": [
                {"name": "p", "shaft": "a", **p["pinion"], "mass": s["mass_pinion"], "inertia": i1},
                {"name": "g", "shaft": "b", **p["gear"], "mass": s["mass_gear"], "inertia": i2},
            ],
            "mesh": [
                {
                    "name": "m",
                    "driver": "p",
                    "driven": "g",
                    **{k: v for k, v in p.items() if k not in ("pinion", "gear")},
                    "mu": conf["stiffness"]["mu"],
                    "variant": conf["stiffness"].get("variant", {}),
                    "half_backlash": s["half_backlash"],
                    "mesh_damping_ratio": s["mesh_damping_ratio"],
                }
            ],
        }
    )
    rb1, rb2 = system.pair.tooth("pinion").base_radius, system.pair.tooth("gear").base_radius
    me = 1.0 / (rb1**2 / i1 + rb2**2 / i2)
    assert train.mean_stiffness("m") == pytest.approx(system.mean_stiffness, rel=1e-14)
    expected = math.sqrt(system.mean_stiffness / me)
    f = train.modes()["frequency_Hz"]
    assert abs(2 * math.pi * f[1] - expected) < 1e-12 * expected
    assert abs(train.natural_frequency - system.natural_frequency) < 1e-12 * expected
    assert train.input_rpm(1.0) == pytest.approx(float(system.rpm(1.0)), rel=1e-12)
    assert train.static_loads["m"] == pytest.approx(system.static_load, rel=1e-14)


@pytest.mark.parametrize("name", list(TRAINS))
def test_the_static_loads_balance_every_shaft_and_the_power(name):
    """Torque balance on every shaft (mesh loads × base radii, the input torque, the load) to
    1e-12 of the load torque; input power = output power (lossless statics, speed ratios z/z);
    the two-stage loads in closed form, the idler's two meshes equally loaded."""
    train = TRAINS[name]
    loads = train.static_loads
    for s in train.shaft:
        torque = (loads["input_torque"] if s.name == train.input else 0.0) - (
            train.load_torque if s.name == train.output else 0.0
        )
        for m in train.mesh:
            if train.gear_named(m.driver).shaft == s.name:
                torque -= loads[m.name] * base_radius(train, m.driver)
            if train.gear_named(m.driven).shaft == s.name:
                torque += loads[m.name] * base_radius(train, m.driven)
        assert abs(torque) < 1e-12 * train.load_torque, (s.name, torque)
    ratio = math.prod(train.gear_named(m.driver).z / train.gear_named(m.driven).z for m in train.mesh)
    assert loads["input_torque"] == pytest.approx(train.load_torque * ratio, rel=1e-13)
    if name == "two-stage":
        w2 = train.load_torque / base_radius(train, "g2")
        assert loads["m2"] == pytest.approx(w2, rel=1e-13)
        assert loads["m1"] == pytest.approx(
            w2 * base_radius(train, "p2") / base_radius(train, "g1"), rel=1e-13
        )
    else:
        assert loads["m1"] == pytest.approx(loads["m2"], rel=1e-13)


@pytest.mark.parametrize("layout_deg", [0.0, 37.0, 200.0])
@pytest.mark.parametrize("input_sense", ["ccw", "cw"])
def test_the_line_of_action_turns_the_driven_gear_its_way(layout_deg, input_sense):
    """The force W n at the contact point (where the line of action touches the driven's base
    circle's tangent through the pitch point) has the moment +W r_b about the driven centre in
    the driven's sense and −W r_b,dr about the driver's in the driver's sense, and pushes the
    centres apart (W sin α along the centre line)."""
    train = TRAINS["idler"].with_(input_sense=input_sense)
    mesh = train.mesh[0]
    mesh_data = [
        m.model_dump() | ({"layout_angle": math.radians(layout_deg)} if m.name == mesh.name else {})
        for m in train.mesh
    ]
    train = train.with_(mesh=mesh_data)
    n = train.line_of_action(mesh.name)
    phi, pair = math.radians(layout_deg), train.pair(mesh.name)
    e = np.array([math.cos(phi), math.sin(phi)])
    pitch = pair.tooth("pinion").pitch_radius * e  # driver centre at the origin
    driven_centre = pair.centre_distance * e
    sense = senses(train)
    s_dr, s_dn = sense[train.gear_named(mesh.driver).shaft], sense[train.gear_named(mesh.driven).shaft]

    def moment(about, force):
        r = pitch - about
        return r[0] * force[1] - r[1] * force[0]

    assert s_dn * moment(driven_centre, n) == pytest.approx(pair.tooth("gear").base_radius, rel=1e-12)
    assert s_dr * moment(np.zeros(2), -n) == pytest.approx(-pair.tooth("pinion").base_radius, rel=1e-12)
    assert n @ e == pytest.approx(math.sin(pair.operating_pressure_angle), rel=1e-12)


def test_modes_writes_strict_json_and_the_interference_diagram(tmp_path):
    r = subprocess.run(
        [*GEARDYN, "modes", "--preset", "idler", "--rpm-max", "6000", "--out", str(tmp_path / "o"), "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["form"] == "lateral-torsional" and len(s["coordinates"]) == 9
    assert {"modes.json", "campbell.png"} <= set(s["files"])
    assert s["campbell"]["crossings"] and all(c["input_rpm"] <= 6000 for c in s["campbell"]["crossings"])
    c = s["campbell"]["crossings"][0]  # a crossing: h × z_dr × its shaft's speed = f_n
    train = TRAINS["idler"]
    z = train.gear_named(train.mesh_named(c["mesh"]).driver).z
    speed = train.speed_ratio(train.gear_named(train.mesh_named(c["mesh"]).driver).shaft)
    assert c["harmonic"] * z * speed * c["input_rpm"] / 60 == pytest.approx(c["frequency_Hz"], rel=1e-12)
    assert (
        json.loads((tmp_path / "o" / "modes.json").read_text())["modes"][1]["frequency_Hz"]
        == s["modes"][1]["frequency_Hz"]
    )


def to_toml(conf: dict) -> str:
    """TOML of a config of tables whose values are scalars, lists of scalars or lists of tables
    of scalars (what the train presets hold)."""

    def value(v):
        return json.dumps(v) if not isinstance(v, bool) else str(v).lower()

    lines = []
    for name, table in conf.items():
        lines.append(f"[{name}]")
        lines += [
            f"{k} = {value(v)}"
            for k, v in table.items()
            if not (isinstance(v, list) and v and isinstance(v[0], dict))
        ]
        for k, items in table.items():
            if isinstance(items, list) and items and isinstance(items[0], dict):
                for item in items:
                    lines.append(f"[[{name}.{k}]]")
                    lines += [f"{key} = {value(v)}" for key, v in item.items()]
    assert tomllib.loads("\n".join(lines)) == conf
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(
    "change, message",
    [
        (
            lambda c: c["train"]["mesh"][1].update(driver="g2", driven="p2"),
            "mesh m2: the power flows from p2 to g2",
        ),
        (lambda c: c["train"]["gear"][3].update(shaft="s9"), "gear g2: shaft = 's9' is not a shaft"),
        (
            lambda c: c["train"]["shaft"][0].update(torsional_stiffness=1e4),
            "shaft s1: torsional_stiffness joins two gears",
        ),
        (lambda c: c["train"]["mesh"].append({**c["train"]["mesh"][0], "name": "m3"}), "in a tree"),
        (lambda c: c.update(pair={"module": 0.002}), "a gear pair ([pair], [system]) or a gear train"),
        # a mesh that cannot be cut: the pair's own message, in one line (pinion = the driver)
        (
            lambda c: c["train"]["gear"][0].update(bore_radius=0.018),
            "mesh m1: pinion.bore_radius = 18 mm must be <",
        ),
        (
            lambda c: c["train"]["mesh"][0].update(module=-1.0),
            "[train] mesh[0].module = -1.0: must be above 0 m",
        ),
    ],
)
def test_a_wrong_train_is_refused_in_one_line(tmp_path, change, message):
    conf = tomllib.loads(preset_path("two-stage").read_text())
    change(conf)
    path = tmp_path / "t.toml"
    path.write_text(to_toml(conf))
    r = subprocess.run(
        [*GEARDYN, "modes", "--config", str(path), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    errors = [line for line in r.stderr.splitlines() if line.startswith("error")]
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert any(message in e for e in errors), r.stderr


def test_a_train_config_is_refused_where_a_pair_is_needed(tmp_path):
    r = subprocess.run(
        [*GEARDYN, "response", "--preset", "two-stage", "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "gear train ([train]), which only `geardyn modes` runs so far" in r.stderr
