"""Literature variants of the potential-energy TVMS (geardyn.model.stiffness.variants).

Each variant's pair stiffness is checked against a reference built without tooth.py, fillet.py
or mesh.py: the beam energies of both teeth integrated directly (tests/beam_energy.py, with the
variant's shear coefficient, clamping and friction signs), the Sainsot fillet formula with its
published coefficients, θ_f found independently (tests/pair_reference.py: the chord from the
polar involute; the rack-generated one here, from the rack's tip circle constructed by root
finding) and u_f drawn in each convention (pair_reference.fillet_height_by_construction), and
the Hertz formula evaluated here.
"""

import json
import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

import geardyn as gd
from geardyn.config import ConfigError, apply_overrides, load_config, preset_path
from geardyn.model.stiffness import TVMSVariant
from geardyn.model.stiffness.fillet import FilletFitRangeWarning, fillet_angle
from geardyn.model.stiffness.tooth import Material, tooth_compliances
from tests.beam_energy import NU, E, L, direct_compliances

sys.path.insert(0, str(Path(__file__).parent))
from pair_reference import chord_fillet_angle, fillet_height_by_construction, sainsot  # noqa: E402

MU = 0.1
LOAD = 500.0  # N, static mesh load of the load-dependent Hertz in these tests
GOLDEN = Path(__file__).parent / "data" / "tvms_before_variants.json"

#: every option alone, the others at their default
SINGLE_OPTIONS = [
    {"shear": "as_printed"},
    {"root": "base_circle"},
    {"root": "as_printed"},
    {"fillet_angle": "rack_generated"},
    {"fillet_angle": "rack_generated", "rack_tip_radius": 0.25},
    {"fillet_height": "root_circle"},
    {"fillet_height": "base_circle"},
    {"fillet_height": "contact_point"},
    {"fillet_angle": "rack_generated", "fillet_height": "root_circle"},
    {"hertz": "none"},
    {"hertz": "per_gear"},
    {"hertz": "per_gear", "hertz_youngs_moduli": (2.06e11, 1.1e11), "hertz_poisson_ratios": (0.3, 0.33)},
    {"hertz": "load_dependent", "load": LOAD},
    {"friction": "as_printed"},
]

#: The signs in front of μ in the paper's Eqs. 5–7 (bending: the moment; shear: F_b; axial:
#: F_a), for a contact above (α1 > α_d) and below its tooth's pitch point, written in
#: geardyn's convention s = +1 toward the tip (F_b = cos α1 + s μ sin α1, F_a = sin α1 − s μ cos α1).
#: Eq. 5: "−μ(…)" above, "+μ(…)" below; Eq. 6: (cos + μ sin)² above, (cos − μ sin)² below;
#: Eq. 7: (sin + μ cos)² above, no μ below.
PAPER_SIGNS = {True: {"bending": -1, "shear": 1, "axial": -1}, False: {"bending": 1, "shear": -1, "axial": 0}}


#: The fillet angle of the chen2026 preset (the default before the rack-generated one).
CHORD = {"fillet_angle": "chord"}


@pytest.fixture(scope="module")
def pair():
    return gd.GearPair.from_preset("chen2026")


def stiffness(pair, variant=None, mu=MU):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FilletFitRangeWarning)  # rack-generated θ_f of z = 19
        return gd.mesh_stiffness(pair, mu, variant)


# -- the default is today's model ---------------------------------------------------------------
@pytest.mark.parametrize("mu", [0.0, MU])
def test_default_variant_is_the_model_exactly(pair, mu):
    base = stiffness(pair, mu=mu)
    theta = base.angles(periods=3, points_per_period=400)
    spelled = TVMSVariant(
        shear="consistent",
        root="straight_flank",
        fillet_angle="rack_generated",
        fillet_height="chord",
        hertz="standard",
        friction="consistent",
    )
    for variant in (TVMSVariant(), spelled, {}, {"hertz": "standard"}):
        k = stiffness(pair, variant, mu)
        assert np.array_equal(k(theta), base(theta))
        assert k.mean == base.mean
        assert all(np.array_equal(p.coeffs, q.coeffs) for p, q in zip(k.pieces, base.pieces, strict=True))


def test_the_chord_variant_reproduces_the_model_before_variants():
    # k(θ) and the mean written by the code before variants existed, whose θ_f was the chord
    # angle (equal bit for bit on the machine that wrote them; 1e-14 leaves room for another libm)
    for case in json.loads(GOLDEN.read_text())["cases"]:
        k = stiffness(gd.GearPair.from_preset("chen2026", **case["pair"]), CHORD, mu=case["mu"])
        np.testing.assert_allclose(k(np.array(case["theta"])), case["k"], rtol=1e-14)
        assert k.mean == pytest.approx(case["mean"], rel=1e-14)


# -- the independent reference -------------------------------------------------------------------
def rack_fillet_angle(pair, which, tip_radius):
    """θ_f of a rack-generated tooth, the rack built numerically.

    Rack tooth (it cuts the space): half width π m/4 at its reference line, flanks at α0, tip
    h_f* m deep. Its tip circle (radius ρ* m) touches the tip line and the flank: the centre's
    offset ξ_c from the middle of the space solves distance(centre, flank) = ρ by root finding.
    Rolling the rack (pitch line on R = m z / 2, no slip) the tip line's end at ξ_c reaches the
    root circle after a rack travel ξ_c, a gear turn ξ_c / R: θ_f = π/z − ξ_c / R.
    """
    m, a0, z = pair.module, pair.pressure_angle, getattr(pair, which).z
    rho, depth = tip_radius * m, pair.dedendum_coefficient * m - tip_radius * m

    def flank_distance(xi):  # distance of (xi, depth) from the flank ξ = π m/4 − η tan α0
        return (math.pi * m / 4 - depth * math.tan(a0) - xi) * math.cos(a0) - rho

    xi_c = brentq(flank_distance, -m, m, xtol=1e-18, rtol=1e-15)
    return math.pi / z - xi_c / (m * z / 2)


def hertz_reference(v: TVMSVariant):
    if v.hertz == "standard":
        return 4 * (1 - NU**2) / (math.pi * E * L)
    if v.hertz == "none":
        return 0.0
    if v.hertz == "per_gear":  # half of the standard compliance from each gear's own material
        es = v.hertz_youngs_moduli or (E, E)
        nus = v.hertz_poisson_ratios or (NU, NU)
        return sum((1 - n**2) / e for e, n in zip(es, nus, strict=True)) * 2 / (math.pi * L)
    return 1.275 / (E**0.9 * L**0.8 * v.load**0.1)


def reference_pair_stiffness(pair, v: TVMSVariant, q):
    """1 / (Hertz + Σ_gears (direct beam energy + fillet)) at pair coordinate q."""
    rho1 = pair.contact_start + q * pair.base_pitch
    rho = {"pinion": rho1, "gear": pair.line_of_action_length - rho1}
    s = -1.0 if q < pair.pitch_phase else 1.0  # friction toward the root before the pitch point
    compliance = hertz_reference(v)
    for g in ("pinion", "gear"):
        t = pair.tooth(g)
        alpha1 = rho[g] / t.base_radius - t.half_tooth_angle
        if v.friction == "consistent":
            s_mu = s * MU
        else:  # the paper's case: this tooth's α1 against its value α_d at the pitch point
            pitch = {"pinion": pair.pitch_point, "gear": pair.line_of_action_length - pair.pitch_point}[g]
            alpha_d = pitch / t.base_radius - t.half_tooth_angle
            s_mu = {part: sign * MU for part, sign in PAPER_SIGNS[alpha1 > alpha_d].items()}
        compliance += direct_compliances(
            t, alpha1, s_mu, {"consistent": 1.0, "as_printed": 0.5}[v.shear], v.root
        )
        theta_f = (
            chord_fillet_angle(t) if v.fillet_angle == "chord" else rack_fillet_angle(pair, g, v.tip_radius)
        )
        u_f = fillet_height_by_construction(t, alpha1, theta_f, v.fillet_height)
        compliance += sainsot(t, alpha1, theta_f, E, L, u_f)
    return 1.0 / compliance


QS = [0.05, 0.5, 0.8, 0.95, 1.3, 1.6]  # approach (q < q_P = 0.874) and recess, single and double


@pytest.mark.parametrize(
    "options", [{}, *SINGLE_OPTIONS], ids=lambda o: "-".join(f"{k}={v}" for k, v in o.items()) or "default"
)
def test_variant_equals_direct_integration(pair, options):
    v = TVMSVariant(**options)
    k = stiffness(pair, v)
    for q in QS:
        assert k.pair_stiffness(q) == pytest.approx(reference_pair_stiffness(pair, v, q), rel=1e-8), q


@pytest.mark.parametrize("which", ["pinion", "gear"])  # Rf < Rb and Rf ≥ Rb
@pytest.mark.parametrize("root", ["straight_flank", "base_circle", "as_printed"])
@pytest.mark.parametrize("shear", ["consistent", "as_printed"])
def test_tooth_variants_equal_direct_integration(pair, which, root, shear):
    # both friction directions, and different signs per part (as printed)
    t = pair.tooth(which)
    v = TVMSVariant(root=root, shear=shear)
    mat = Material(E, NU, L)
    for alpha1 in (0.0, 0.25):
        for s_mu in (-MU, MU, {"bending": -MU, "shear": MU, "axial": 0.0}):
            closed = sum(c[0] for c in tooth_compliances(t, mat, np.array([alpha1]), s_mu, v).values())
            direct = direct_compliances(t, alpha1, s_mu, v.shear_factor, root)
            assert closed == pytest.approx(direct, rel=1e-8)


# -- the closed forms ----------------------------------------------------------------------------
@pytest.mark.parametrize("tip_radius", [None, 0.0, 0.25, 0.45])
@pytest.mark.parametrize("which", ["pinion", "gear"])
def test_rack_generated_fillet_angle(tip_radius, which):
    pair = gd.GearPair.from_preset("chen2026", pinion={"z": 19, "profile_shift": 0.2, "bore_radius": 0.01})
    v = TVMSVariant(fillet_angle="rack_generated", rack_tip_radius=tip_radius)
    theta = fillet_angle(pair, which, v)
    assert theta == pytest.approx(rack_fillet_angle(pair, which, v.tip_radius), rel=1e-12)
    z = getattr(pair, which).z
    # the fillet holds more of the root than the flank's own junction, and less than a pitch
    assert chord_fillet_angle(pair.tooth(which)) < theta < math.pi / z


def test_a_rack_tip_too_round_for_a_tip_land_is_refused(pair):
    with pytest.raises(ValueError, match="leaves the rack no flat tip"):
        stiffness(pair, {"fillet_angle": "rack_generated", "rack_tip_radius": 0.6})


def test_per_gear_hertz_is_the_standard_one_for_one_material(pair):
    standard = stiffness(pair).pair_stiffness(np.array(QS))
    np.testing.assert_allclose(
        stiffness(pair, {"hertz": "per_gear"}).pair_stiffness(np.array(QS)), standard, rtol=1e-14
    )
    # each gear at half the modulus: each carries the whole standard compliance, twice in all
    halves = stiffness(pair, {"hertz": "per_gear", "hertz_youngs_moduli": (E / 2, E / 2)})
    k_h = stiffness(pair).components(0.0)["hertz"][0, 0]
    assert halves.components(0.0)["hertz"][0, 0] == pytest.approx(k_h / 2, rel=1e-14)


# -- sanity --------------------------------------------------------------------------------------
def test_without_hertz_the_pair_is_stiffer(pair):
    q = np.linspace(0, pair.contact_ratio, 50, endpoint=False)
    assert np.all(stiffness(pair, {"hertz": "none"}).pair_stiffness(q) > stiffness(pair).pair_stiffness(q))


def test_load_dependent_hertz_stiffens_with_load(pair):
    means = [stiffness(pair, {"hertz": "load_dependent", "load": f}).mean for f in (10.0, 100.0, 1e3, 1e4)]
    assert np.all(np.diff(means) > 0)
    # F^0.1: the contact stiffness itself grows by 10^0.1 per decade
    k_h = [
        stiffness(pair, {"hertz": "load_dependent", "load": f}).components(0.0)["hertz"][0, 0]
        for f in (10.0, 100.0)
    ]
    assert k_h[1] / k_h[0] == pytest.approx(10**0.1, rel=1e-14)


def test_printed_shear_is_half_and_stiffer(pair):
    mat, t = Material(E, NU, L), pair.tooth("pinion")
    a1 = np.array([0.1, 0.3])
    half = tooth_compliances(t, mat, a1, MU, TVMSVariant(shear="as_printed"))["shear"]
    np.testing.assert_allclose(half, 0.5 * tooth_compliances(t, mat, a1, MU)["shear"], rtol=1e-15)
    assert stiffness(pair, {"shear": "as_printed"}).mean > stiffness(pair).mean


def test_roots(pair):
    # no straight flank: stiffer; the involute continued below the gear's root circle: softer
    # than stopping at the root circle, stiffer than the straight flank
    means = {r: stiffness(pair, {"root": r}).mean for r in ("straight_flank", "base_circle", "as_printed")}
    assert means["straight_flank"] < means["as_printed"] < means["base_circle"]


def test_printed_friction_signs_change_the_step(pair):
    # with the printed signs the paper's pair steps up at the pitch point (docs/stiffness.md);
    # without friction the signs do not matter
    assert stiffness(pair).pitch_step > 0 > stiffness(pair, {"friction": "as_printed"}).pitch_step
    theta = np.linspace(0, 0.3, 101)
    assert np.array_equal(
        stiffness(pair, {"friction": "as_printed"}, mu=0.0)(theta), stiffness(pair, mu=0.0)(theta)
    )


# -- the model and where it is read ------------------------------------------------------------
@pytest.mark.parametrize(
    "options, message",
    [
        ({"hertz": "load_dependent"}, "needs the static mesh load"),
        ({"load": 10.0}, "load is given but hertz = 'standard'"),
        (
            {"fillet_angle": "chord", "rack_tip_radius": 0.3},
            "rack_tip_radius is given but fillet_angle = 'chord'",
        ),
        ({"hertz": "per_gear", "hertz_youngs_moduli": (2e11, -1.0)}, "must be positive"),
        ({"hertz": "per_gear", "hertz_poisson_ratios": (0.0, 0.3)}, "must be positive"),
        ({"hertz": "per_gear", "hertz_poisson_ratios": (0.3, 0.5)}, "below 0.5"),
        ({"shear": "2EL"}, "shear"),
        ({"hertz": "load_dependent", "load": 0.0}, "greater than 0"),
    ],
)
def test_invalid_variants_are_refused(options, message):
    with pytest.raises(ValueError, match=message):
        TVMSVariant(**options)


def test_variant_is_frozen_and_typed(pair):
    with pytest.raises(ValueError):
        TVMSVariant().shear = "as_printed"
    with pytest.raises(TypeError, match="variant must be a TVMSVariant"):
        gd.mesh_stiffness(pair, MU, "as_printed")


def test_config_variant_reaches_the_dynamics_and_the_dataset():
    config = apply_overrides(
        load_config(preset_path("chen2026-chord")), ["stiffness.variant.shear=as_printed"]
    )
    system = gd.GearBearingSystem.from_config(config)
    assert system.tvms_variant == TVMSVariant(shear="as_printed", **CHORD)  # the preset's θ_f
    assert system.dtvms.mean == stiffness(system.pair, {"shear": "as_printed", **CHORD}).mean
    assert gd.GearBearingSystem.from_preset("chen2026-chord").dtvms.variant == TVMSVariant(**CHORD)
    attrs = system.dtvms.to_dataset(periods=1, points_per_period=20).attrs
    assert json.loads(attrs["TVMSVariant_json"])["shear"] == "as_printed"


def test_config_variant_problems_are_config_errors():
    base = load_config(preset_path("chen2026"))
    with pytest.raises(ConfigError, match=r"\[stiffness.variant\] hertz = 'load_dependent' needs"):
        gd.GearBearingSystem.from_config(apply_overrides(base, ["stiffness.variant.hertz=load_dependent"]))
    with pytest.raises(ConfigError, match="set it as \\[stiffness\\] variant"):
        apply_overrides(base, ["system.tvms_variant.shear=as_printed"])


def test_geardyn_tvms_uses_the_configs_variant(tmp_path):
    def geardyn(*args):
        exe = Path(sys.executable).with_name("geardyn")
        cmd = [str(exe), "tvms", "--preset", "chen2026-chord", "--out", str(tmp_path), *args]
        return subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=tmp_path)

    r = geardyn("--set", "stiffness.variant.shear=as_printed", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["tvms_variant"] == TVMSVariant(shear="as_printed", **CHORD).model_dump()
    as_printed = stiffness(gd.GearPair.from_preset("chen2026-chord"), {"shear": "as_printed", **CHORD})
    assert s["mean_stiffness_N_per_m"] == as_printed.mean
    assert (
        "TVMS variant         shear = as_printed, fillet_angle = chord\n"
        in geardyn("--set", "stiffness.variant.shear=as_printed").stdout
    )
    r = geardyn("--set", "stiffness.variant.hertz=load_dependent")
    assert r.returncode == 2 and "needs the static mesh load" in r.stderr


def test_the_docs_table_is_the_scripts_output(tmp_path):
    root = Path(__file__).resolve().parents[1]
    script = root / "examples" / "tvms_variants.py"
    r = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=600, cwd=tmp_path
    )
    assert r.returncode == 0, r.stderr
    rows = [line for line in r.stdout.splitlines() if line.startswith("|")]
    doc = (root / "docs" / "stiffness.md").read_text()
    assert len(rows) == 14 and all(line in doc.splitlines() for line in rows)
