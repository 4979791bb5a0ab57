"""DTVMS: pieces, breakpoints, the pitch-point step, the ISO 6336 check, export, hand-over."""

import math

import numpy as np
import pytest

import geardyn as gd
from geardyn.model.stiffness.mesh import pair_compliances, total_compliance


@pytest.fixture(scope="module")
def pair():
    return gd.GearPair.from_preset("chen2026")


@pytest.fixture(scope="module")
def k(pair):
    return gd.mesh_stiffness(pair, mu=0.1)


def test_chebyshev_pieces_match_direct_evaluation(pair, k):
    # The interpolant (used everywhere, and by the core) against the formulas themselves.
    for p in k.pieces:
        q = np.linspace(p.lo, p.hi, 301)[:-1]
        direct = 1.0 / total_compliance(pair_compliances(pair, k.mu, q))
        np.testing.assert_allclose(k.pair_stiffness(q), direct, rtol=1e-12)
        np.testing.assert_allclose(p(q), direct, rtol=1e-12)


def test_core_and_python_agree_on_the_mesh(pair, k):
    theta = np.linspace(0, 3 * k.mesh_period, 997)
    u = k.phase(theta)
    py = sum(
        np.where(u + j < pair.contact_ratio, 1.0, 0.0) * np.nan_to_num(k.pair_stiffness(u + j))
        for j in range(2)
    )
    np.testing.assert_allclose(k(theta), py, rtol=1e-15)


def test_breakpoints_of_the_paper_pair(pair, k):
    kinds = [b.kind for b in k.breakpoints]
    assert kinds == ["pair_enters", "pair_leaves", "pitch_crossing"]
    leave, pitch = k.breakpoints[1], k.breakpoints[2]
    assert leave.phase == pytest.approx(pair.contact_ratio - 1, abs=1e-15)
    assert pitch.phase == pytest.approx(0.87375, abs=1e-5)
    assert pitch.angle == pytest.approx(pitch.phase * 2 * math.pi / 19)


def test_jumps_are_exact_not_smeared(pair, k):
    # k just before / after the pair-leaves angle differs by the leaving pair's whole stiffness
    t = k.breakpoints[1].angle
    eps = 1e-12
    before, after = k(t - eps), k(t + eps)
    leaving = k.pieces[-1](pair.contact_ratio)
    assert before - after == pytest.approx(leaving, rel=1e-6)


@pytest.mark.parametrize("mu", [0.05, 0.1, 0.15])
def test_step_down_at_pitch_point(pair, mu):
    km = gd.mesh_stiffness(pair, mu=mu)
    t = km.breakpoints[2].angle
    assert km.pitch_step > 0
    assert km(t - 1e-12) - km(t + 1e-12) == pytest.approx(km.pitch_step, rel=1e-6)


def test_step_grows_with_mu_and_vanishes_without_friction(pair):
    steps = [gd.mesh_stiffness(pair, mu=mu).pitch_step for mu in (0.0, 0.05, 0.1, 0.15)]
    assert abs(steps[0]) < 1e-12 * gd.mesh_stiffness(pair, mu=0.0).mean
    assert steps[1] < steps[2] < steps[3]


def test_mean_is_the_exact_integral(pair, k):
    theta = np.linspace(0, k.mesh_period, 400_001)[:-1]
    assert k(theta).mean() == pytest.approx(k.mean, rel=2e-5)  # a Riemann sum with 3 jumps
    assert k.min < k.mean < k.max


def test_mean_against_iso_6336(k):
    # ISO 6336-1 Method B for this pair: c_γα·L = 5.14e8 N/m (docs/stiffness.md); within ±15 %.
    assert abs(k.mean / 5.14e8 - 1) < 0.15


def test_single_pair_stiffness_near_iso_single_pair(pair, k):
    # ISO 6336-1 c'·L = 3.46e8 N/m is the maximum single-pair stiffness: ours within ±15 %.
    q = np.linspace(0, pair.contact_ratio, 2001)[:-1]
    assert abs(np.nanmax(k.pair_stiffness(q)) / 3.46e8 - 1) < 0.15


def test_dataset_export_roundtrip(tmp_path, k):
    from geardyn.io.datasets import read_netcdf, write_netcdf

    ds = k.to_dataset(periods=2, points_per_period=200)
    assert ds.k_mesh.attrs["units"] == "N/m" and ds.theta.attrs["units"] == "rad"
    assert set(ds.gear.values) == {"pinion", "gear"}
    for b in k.breakpoints:  # the grid holds every breakpoint
        assert np.any(np.isclose(ds.theta.values, b.angle, rtol=0, atol=1e-15))
    back = read_netcdf(write_netcdf(ds, tmp_path / "k.nc"))
    np.testing.assert_array_equal(back.k_mesh.values, ds.k_mesh.values)
    np.testing.assert_array_equal(back.k_bending.values, ds.k_bending.values)
    assert back.attrs["mean_stiffness_N_per_m"] == ds.attrs["mean_stiffness_N_per_m"]
    # per pair, components combine to the pair stiffness
    comp = sum((1 / ds[f"k_{p}"]).sum("gear", skipna=False) for p in ("bending", "shear", "axial", "fillet"))
    recomposed = 1 / (comp + 1 / ds.k_hertz)
    np.testing.assert_allclose(recomposed.values, ds.k_pair.values, rtol=1e-12)


@pytest.mark.parametrize("mu", [-0.1, float("nan"), 0.8, "0.1", True])
def test_bad_mu_refused(pair, mu):
    with pytest.raises(ValueError, match="mu"):
        gd.mesh_stiffness(pair, mu=mu)


def test_wrong_pair_type_refused():
    with pytest.raises(TypeError, match="GearPair"):
        gd.mesh_stiffness({"z": 19}, mu=0.1)


def test_fillet_fit_range_warning():
    from geardyn.model.stiffness.fillet import FilletFitRangeWarning

    big_bore = gd.GearPair.from_preset("chen2026", pinion={"z": 19, "bore_radius": 0.0160})
    with pytest.warns(FilletFitRangeWarning, match="Rf / bore_radius = 1.031"):
        gd.mesh_stiffness(big_bore, mu=0.1)


def test_core_refuses_inconsistent_handover():
    with pytest.raises(gd.GeardynError, match="piece 1 starts"):
        gd._core.PairStiffness([(0.0, 0.5, -1.0, [1.0]), (0.6, 1.6, 1.0, [1.0])], 1.6)
    with pytest.raises(gd.GeardynError, match="contact_ratio"):
        gd._core.PairStiffness([(0.0, 0.5, -1.0, [1.0])], float("nan"))
    with pytest.raises(gd.GeardynError, match="finite"):
        gd._core.PairStiffness([(0.0, 1.6, -1.0, [float("inf")])], 1.6)
    assert issubclass(gd.GeardynError, ValueError)


def test_extrapolated_fillet_fit_is_recorded_in_every_result():
    """A pair outside the fillet fit's range: the notes travel with the stiffness, its dataset
    and every dynamics result made with it (strict JSON); a pair inside records none."""
    import json
    import warnings

    from geardyn.model.stiffness.fillet import FilletFitRangeWarning

    def strict(text):
        return json.loads(text, parse_constant=lambda c: pytest.fail(f"non-strict JSON: {c}"))

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FilletFitRangeWarning)
        system = gd.GearBearingSystem.from_preset("chen2026-chord").with_(
            pair=gd.GearPair.from_preset("chen2026-chord", pinion={"z": 19, "bore_radius": 0.0160})
        )
        notes = system.dtvms.notes
        assert len(notes) == 1 and "Rf / bore_radius = 1.031" in notes[0]
        assert strict(system.dtvms.to_dataset().attrs["stiffness_notes_json"]) == notes
        ds = gd.simulate(system, omega=0.9, transient=2, periods=2, lyapunov_periods=0)
    assert strict(ds.attrs["stiffness_notes_json"]) == notes
    plain = gd.simulate(gd.GearBearingSystem.from_preset("chen2026-chord"), omega=0.9, transient=2, periods=2)
    assert strict(plain.attrs["stiffness_notes_json"]) == []
