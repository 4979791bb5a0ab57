"""The fillet-foundation angle θ_f and height u_f (geardyn.model.stiffness.fillet, the
TVMSVariant fields `fillet_angle` and `fillet_height`), and the evidence for their default
(docs/stiffness.md, "The fillet-foundation angle and height: evidence for the default").

The rack-generated θ_f is checked against the generation itself, built here: the generating
rack's tip circle, its centre carried along by the rack rolling without slip on the pitch circle,
the envelope of the circle in the gear's frame (the trochoidal fillet) and the point where that
envelope comes closest to the gear centre, its junction with the root circle. u_f is checked in
each convention against the tooth drawn (tests/pair_reference.py).
"""

import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

import geardyn as gd
from geardyn.config import apply_overrides, load_config, preset_path
from geardyn.model.stiffness import TVMSVariant
from geardyn.model.stiffness.fillet import FilletFitRangeWarning, fillet_angle, fillet_height

sys.path.insert(0, str(Path(__file__).parent))
from pair_reference import fillet_height_by_construction  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
HEIGHTS = ("chord", "root_circle", "base_circle", "contact_point")
PAIRS = {
    "chen2026": {},  # z = 19 (Rf < Rb) and 48 (Rf ≥ Rb)
    "ks1991": {},  # 25 / 25
    "shifted": {"pinion": {"z": 15, "profile_shift": 0.3, "bore_radius": 0.008}},  # with the chen2026 gear
}


def pair_named(name):
    return gd.GearPair.from_preset("chen2026" if name == "shifted" else name, **PAIRS[name])


def generated_fillet_angle(pair, which, tip_radius):
    """θ_f and the radius of the fillet's junction with the root circle, from the generation.

    The rack in the gear's generating position (y: distance from the gear centre, x: along the
    rack from the middle of the tooth space it cuts): reference line at y = R + x m, tip line
    h_f* m below it, flank through (π m/4, reference line) at α0. The tip circle's centre lies
    ρ inside the flank and ρ above the tip line (two lines intersected). With the gear turned by
    φ the rack has moved by −R φ; in the gear's frame the centre is C(φ) = Rot(−φ) (c_x − R φ, c_y)
    and the envelope of the circle is C ± ρ n, n normal to C'(φ). The envelope's closest point
    to the centre is where |P|² is stationary: found by minimising it, then refined as the root of
    its central difference. θ_f = π/z − its polar angle from the middle of the space.
    """
    gear = getattr(pair, which)
    m, a0, z = pair.module, pair.pressure_angle, gear.z
    pitch, rho = m * z / 2, tip_radius * m
    y_ref = pitch + gear.profile_shift * m
    y_tip = y_ref - pair.dedendum_coefficient * m
    inward = np.array([-math.cos(a0), math.sin(a0)])  # normal of the flank into the rack's tooth
    centre = np.linalg.solve(
        np.array([inward, [0.0, 1.0]]), [inward @ [math.pi * m / 4, y_ref] + rho, y_tip + rho]
    )

    def envelope(phi):
        c, s = math.cos(phi), math.sin(phi)
        turn = np.array([[c, s], [-s, c]])  # Rot(−φ)
        p = turn @ [centre[0] - pitch * phi, centre[1]]
        dp = turn @ [centre[1] - pitch, pitch * phi - centre[0]]  # d/dφ of the above
        n = np.array([-dp[1], dp[0]]) / math.hypot(*dp)
        return min(p + rho * n, p - rho * n, key=lambda q: q @ q)

    def r2(phi):
        q = envelope(phi)
        return float(q @ q)

    rough = minimize_scalar(r2, bounds=(0.0, 2 * math.pi / z), method="bounded", options={"xatol": 1e-12}).x
    h = 1e-6
    phi = brentq(lambda f: r2(f + h) - r2(f - h), rough - 1e-4, rough + 1e-4, xtol=1e-16)
    p = envelope(phi)
    return math.pi / z - math.atan2(p[0], p[1]), math.hypot(*p)


@pytest.mark.parametrize("tip_radius", [0.0, 0.25, 0.30, 0.38])
@pytest.mark.parametrize("which", ["pinion", "gear"])
@pytest.mark.parametrize("name", list(PAIRS))
def test_rack_generated_fillet_angle_is_the_generated_junction(name, which, tip_radius):
    pair = pair_named(name)
    theta, radius = generated_fillet_angle(pair, which, tip_radius)
    v = TVMSVariant(fillet_angle="rack_generated", rack_tip_radius=tip_radius)
    assert fillet_angle(pair, which, v) == pytest.approx(theta, rel=1e-9)  # observed ≤ 3e-11
    # the junction is on the root circle (the rack's tip line cuts it)
    assert radius == pytest.approx(pair.tooth(which).root_radius, rel=1e-12)


@pytest.mark.parametrize("convention", HEIGHTS)
@pytest.mark.parametrize("which", ["pinion", "gear"])  # Rf < Rb and Rf ≥ Rb
def test_fillet_height_equals_the_drawn_tooth(which, convention):
    pair = gd.GearPair.from_preset("chen2026")
    t = pair.tooth(which)
    for theta_f in (t.root_half_angle, fillet_angle(pair, which, TVMSVariant(fillet_angle="rack_generated"))):
        for alpha1 in (0.02, 0.2, 0.45):
            drawn = fillet_height_by_construction(t, alpha1, theta_f, convention)
            closed = fillet_height(t, np.array([alpha1]), theta_f, convention)[0]
            assert closed == pytest.approx(drawn, rel=1e-10)


def test_fillet_height_conventions_order_as_their_references():
    # u_f is measured up from the reference: the higher the reference on the centre line, the
    # shorter u_f and the stiffer the foundation; the contact point lies above the force's
    # crossing, so contact_point is the softest
    pair = gd.GearPair.from_preset("chen2026")
    means = {h: gd.mesh_stiffness(pair, 0.1, {"fillet_height": h}).mean for h in HEIGHTS}
    assert means["contact_point"] < means["chord"] < means["root_circle"]
    for g in ("pinion", "gear"):  # the base-circle section lies above the root on the pinion only
        t = pair.tooth(g)
        u = {h: fillet_height(t, np.array([0.2]), t.root_half_angle, h)[0] for h in HEIGHTS}
        assert bool(u["base_circle"] < u["root_circle"]) is t.root_below_base
        assert u["root_circle"] < u["chord"] < u["contact_point"]


def test_unknown_fillet_height_is_refused():
    with pytest.raises(ValueError, match="fillet_height"):
        TVMSVariant(fillet_height="tip")
    t = gd.GearPair.from_preset("chen2026").tooth("gear")
    with pytest.raises(ValueError, match="unknown fillet_height convention 'tip'"):
        fillet_height(t, np.array([0.1]), 0.05, "tip")


def test_config_fillet_height_reaches_the_system():
    config = apply_overrides(
        load_config(preset_path("chen2026-chord")), ["stiffness.variant.fillet_height=root_circle"]
    )
    system = gd.GearBearingSystem.from_config(config)
    chosen = {"fillet_angle": "chord", "fillet_height": "root_circle"}  # (the preset's θ_f)
    assert system.tvms_variant == TVMSVariant(**chosen)
    assert system.dtvms.mean == gd.mesh_stiffness(system.pair, system.mu, chosen).mean


def test_the_default_fillet_angle_is_the_rack_generated_one():
    """A pair's default TVMS has Sainsot's θ_f of a rack-cut tooth (ISO 53 profile A, ρ* = 0.38),
    in the API and in a config that sets no variant, as the chen2026 preset; chen2026-chord keeps
    the chord angle its calibration was made on, and says so in its variant."""
    assert TVMSVariant().fillet_angle == "rack_generated"
    pair = gd.GearPair.from_preset("ks1991")
    rack = {"fillet_angle": "rack_generated", "rack_tip_radius": 0.38}
    assert gd.mesh_stiffness(pair, 0.0).mean == gd.mesh_stiffness(pair, 0.0, rack).mean
    assert (
        gd.mesh_stiffness(pair, 0.0).mean
        > 1.15 * gd.mesh_stiffness(pair, 0.0, {"fillet_angle": "chord"}).mean
    )
    assert load_config(preset_path("chen2026-chord"))["stiffness"]["variant"] == {"fillet_angle": "chord"}
    config = load_config(preset_path("chen2026"))
    assert "variant" not in config["stiffness"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FilletFitRangeWarning)  # the pinion's θ_f, 0.159
        assert gd.GearBearingSystem.from_config(config).tvms_variant == TVMSVariant()


def test_the_docs_evidence_is_the_scripts_output(tmp_path):
    script = ROOT / "examples" / "fillet_default.py"
    r = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=300, cwd=tmp_path
    )
    assert r.returncode == 0, r.stderr
    rows = [line for line in r.stdout.splitlines() if line.startswith("|")]
    doc = (ROOT / "docs" / "stiffness.md").read_text().splitlines()
    missing = [line for line in rows if line not in doc]
    assert rows and not missing, "docs/stiffness.md lacks rows the script prints:\n" + "\n".join(missing)
