"""Stiffness supplied by the user (Fourier table, pair table, mesh table), the inverse problem
behind the paper's Table 2, and the stiffness scale k̄ that every result states."""

import math

import numpy as np
import pytest
from numpy.polynomial import chebyshev as cheb

import geardyn as gd
from geardyn.io.paper import paper_fourier_coefficients
from geardyn.model.stiffness.tables import FourierTable, MeshTable, PairTable, pair_stiffness_from_fourier

TIGHT = dict(rtol=1e-11, atol=1e-13)


@pytest.fixture(scope="module")
def system():
    return gd.GearBearingSystem.from_preset("chen2026-chord")


@pytest.fixture(scope="module")
def p1_reference(system):
    """A P-1 response of our DTVMS (Ω = 0.9) at tight tolerance: what a faithful table of the
    same stiffness must reproduce."""
    return gd.simulate(system, omega=0.9, transient=800, periods=8, samples_per_period=64, **TIGHT)


def _inside_samples(lo, hi, n=40):
    """Chebyshev points strictly inside [lo, hi] (no sample on a jump)."""
    return lo + (hi - lo) * (0.5 - 0.5 * np.cos(np.pi * (np.arange(n) + 0.5) / n))


# -- Fourier tables --------------------------------------------------------------------------
def test_the_papers_table_ships_and_reads_like_the_csv(tmp_path, system):
    shipped = FourierTable(source="paper_table2")
    a0, a, b, w = shipped.coefficients(19)
    paper = paper_fourier_coefficients()
    assert a0 == paper["a"][0] and w == pytest.approx(18.95851473) and a.size == 8
    path = tmp_path / "t.csv"
    path.write_text("i,a_i,b_i\n0,5e8,\n1,1e7,2e6\n2,-3e6,1e6\n")
    t = FourierTable(source=str(path), w="z1")
    assert t.coefficients(19) == (5e8, pytest.approx([1e7, -3e6]), pytest.approx([2e6, 1e6]), 19.0)
    with pytest.raises(ValueError, match="w is missing"):
        FourierTable(source=str(path))
    with pytest.raises(ValueError, match="give source or a0"):
        FourierTable(source="paper_table2", a0=1.0)


def test_a_fourier_table_of_our_exact_fit_is_the_fttvms_model(system):
    """stiffness = "fourier" with our own exact fit (w = z1), on our scale, is stiffness = "fttvms",
    bit for bit (the fit's a0 is the DTVMS mean to round-off: on its own scale Ω moves by 1e-16)."""
    fit = gd.fourier_fit(system.dtvms, 8)
    table = {"a0": fit.a0, "a": list(fit.a), "b": list(fit.b), "w": "z1"}
    mine = system.with_(stiffness="fourier", fourier_coefficients=table, stiffness_scale="dtvms")
    ours = system.with_(stiffness="fttvms")
    assert mine.mean_stiffness == ours.mean_stiffness
    assert fit.a0 == pytest.approx(system.dtvms.mean, rel=1e-15)
    a = gd.simulate(mine, omega=0.97, transient=50, periods=20)
    b = gd.simulate(ours, omega=0.97, transient=50, periods=20)
    np.testing.assert_array_equal(a.delta.values, b.delta.values)


def test_the_stiffness_scale_is_the_models_mean_or_as_told_and_stated(system):
    paper = system.with_(stiffness="fourier", fourier_coefficients={"source": "paper_table2"})
    assert paper.mean_stiffness == paper_fourier_coefficients()["a"][0]
    assert paper.with_(stiffness_scale="dtvms").mean_stiffness == system.dtvms.mean
    assert paper.with_(stiffness_scale=5e8).mean_stiffness == 5e8
    # ω_n follows k̄: the same Ω is another speed on the paper's stiffness
    ratio = paper.natural_frequency / system.natural_frequency
    assert ratio == pytest.approx(math.sqrt(paper.mean_stiffness / system.dtvms.mean))
    ds = gd.simulate(paper, omega=0.97, transient=10, periods=10)
    assert ds.attrs["stiffness_scale_N_per_m"] == paper.mean_stiffness
    assert ds.attrs["stiffness_scale"] == "mean of the fourier stiffness"
    bif = gd.bifurcation(
        paper.with_(stiffness_scale="dtvms"), [0.97, 0.98], transient=10, record=8, lyapunov_periods=0
    )
    assert bif.attrs["stiffness_scale"] == "mean of the potential-energy DTVMS"
    with pytest.raises(ValueError, match="needs fourier_coefficients"):
        system.with_(stiffness="fourier")
    with pytest.raises(ValueError, match="fourier_coefficients is given but stiffness = 'fttvms'"):
        system.with_(stiffness="fttvms", fourier_coefficients={"source": "paper_table2"})


def test_the_printed_w_runs_over_its_own_period(system):
    """w ≠ z1 (as printed, 18.9585): the series is not mesh-periodic; it is tabulated over its own
    period and the run agrees with the direct sum to integration accuracy (P-1 at Ω = 0.9)."""
    t = {"source": "paper_table2"}
    printed = system.with_(stiffness="fourier", fourier_coefficients=t)
    ds = gd.simulate(printed, omega=0.9, transient=0, periods=40, samples_per_period=8, **TIGHT)
    k = printed.fourier_coefficients.coefficients(19)
    theta = ds.time.values * 0.9 * printed.natural_frequency / 19  # pinion angle: ω_h t / z1
    direct = (
        k[0]
        + np.cos(np.outer(theta, np.arange(1, 9)) * k[3]) @ k[1]
        + np.sin(np.outer(theta, np.arange(1, 9)) * k[3]) @ k[2]
    )
    in_contact = ds.contact_state.values == 0
    np.testing.assert_allclose(ds.mesh_stiffness.values[in_contact], direct[in_contact], rtol=1e-12)


# -- pair and mesh tables reproduce the DTVMS they sample ------------------------------------
def test_a_pair_table_sampled_from_our_dtvms_reproduces_its_dynamics(system, p1_reference):
    eps, qp = system.pair.contact_ratio, system.pair.pitch_phase
    q = np.concatenate([_inside_samples(0, qp), _inside_samples(qp, eps)])
    k = system.dtvms.pair_stiffness(q)
    table = system.with_(stiffness="pair_table", pair_table={"q": list(q), "k": list(k), "degree": 16})
    assert table.mean_stiffness == pytest.approx(system.dtvms.mean, rel=1e-12)
    assert table.pair_stiffness.pitch_step == pytest.approx(system.dtvms.pitch_step, rel=1e-8)
    ds = gd.simulate(table, omega=0.9, transient=800, periods=8, samples_per_period=64, **TIGHT)
    assert ds.attrs["motion"] == p1_reference.attrs["motion"] == "P-1"
    np.testing.assert_allclose(
        ds.delta.values, p1_reference.delta.values, rtol=0, atol=1e-9 * system.half_backlash
    )


def test_a_mesh_table_sampled_from_our_dtvms_reproduces_its_dynamics(system, p1_reference):
    jumps = [0.0, system.pair.contact_ratio - 1, system.pair.pitch_phase, 1.0]
    u = np.concatenate([_inside_samples(a, b) for a, b in zip(jumps[:-1], jumps[1:])])
    table = {"phase": list(u), "k": list(system.dtvms.core.mesh(u)), "jumps": jumps[1:-1], "degree": 16}
    mesh = system.with_(stiffness="mesh_table", mesh_table=table)
    assert mesh.mean_stiffness == pytest.approx(system.dtvms.mean, rel=1e-12)
    ds = gd.simulate(mesh, omega=0.9, transient=800, periods=8, samples_per_period=64, **TIGHT)
    np.testing.assert_allclose(
        ds.delta.values, p1_reference.delta.values, rtol=0, atol=1e-9 * system.half_backlash
    )


def test_a_power_series_pair_table_with_a_step(system):
    """p(q) = c0 before the pitch point and c0 + Δ after: k_m is 2 c0 in double contact (both pairs
    before the pitch point there), c0 + Δ in single contact after the pitch point."""
    c0, step = 3e8, -2e7
    s = system.with_(stiffness="pair_table", pair_table={"coefficients": [c0], "pitch_step": step})
    k, eps, qp = s.pair_stiffness, s.pair.contact_ratio, s.pair.pitch_phase
    u = np.array([0.1 * (eps - 1), 0.5 * (eps - 1 + qp), 0.5 * (qp + 1)])
    np.testing.assert_allclose(k.core.mesh(u), [c0 + c0 + step, c0, c0 + step], rtol=1e-14)
    assert k.pitch_step == pytest.approx(-step)


def test_table_data_that_cannot_be_right_is_refused(system, tmp_path):
    u = np.linspace(0, 1, 101)
    with pytest.raises(ValueError, match="a jump inside that is not declared"):
        MeshTable(phase=list(u), k=list(system.dtvms.core.mesh(u)), jumps=[0.5]).pieces()
    with pytest.raises(ValueError, match="one of: samples"):
        PairTable(q=[0.0, 1.0], k=[1.0, 2.0], coefficients=[1.0])
    with pytest.raises(ValueError, match="at least 2 samples"):
        PairTable(q=[0.1, 0.2], k=[3e8, 3e8]).pieces(system.pair)
    path = tmp_path / "p.csv"
    path.write_text("q,k\n0.1,3e8\n")
    with pytest.raises(ValueError, match="csv or q and k"):
        PairTable(csv=str(path), q=[0.1])


def test_a_config_names_its_table_files_relative_to_itself(tmp_path, system):
    eps, qp = system.pair.contact_ratio, system.pair.pitch_phase
    q = np.concatenate([_inside_samples(0, qp, 12), _inside_samples(qp, eps, 12)])
    (tmp_path / "data").mkdir()
    rows = "\n".join(f"{a:.17g},{b:.17g}" for a, b in zip(q, system.dtvms.pair_stiffness(q)))
    (tmp_path / "data" / "pair.csv").write_text("q,k\n" + rows + "\n")
    text = (
        gd.config.preset_path("chen2026-chord")
        .read_text()
        .replace('stiffness = "dtvms"', 'stiffness = "pair_table"')
    )
    (tmp_path / "mine.toml").write_text(text + '\n[system.pair_table]\ncsv = "data/pair.csv"\n')
    mine = gd.GearBearingSystem.from_config(gd.load_config(tmp_path / "mine.toml"))
    assert mine.mean_stiffness == pytest.approx(system.dtvms.mean, rel=1e-6)


# -- the inverse problem ---------------------------------------------------------------------
def test_the_inverse_problem_recovers_a_known_pair_stiffness(system):
    """A pair stiffness of the fitted form (quartic + pitch step) → its exact Fourier series (order
    8) → the inverse problem returns it (coefficients to 1e-9 of the mean) with zero shift."""
    eps, qp = system.pair.contact_ratio, system.pair.pitch_phase
    truth = [3.2e8, 1.1e7, -6.0e6, 2.0e6, 1.0e6]  # Chebyshev over [0, ε), N/m
    step = -2.5e7

    def p(q):
        return cheb.chebval(2 * q / eps - 1, truth) + step * (q >= qp)

    q = np.concatenate([_inside_samples(0, qp, 30), _inside_samples(qp, eps, 30)])
    known = gd.GearBearingSystem.from_preset("chen2026-chord").with_(
        stiffness="pair_table", pair_table={"q": list(q), "k": list(p(q)), "degree": 4}
    )
    fit = gd.fourier_fit(known.pair_stiffness, 8)
    table = FourierTable(a0=fit.a0, a=list(fit.a), b=list(fit.b), w="z1")
    k, result = pair_stiffness_from_fourier(system.pair, table, degree=4)
    assert abs(result.phase_shift) < 1e-7 and result.max_residual < 1e-9
    assert result.pitch_step == pytest.approx(step, rel=1e-6)
    qq = np.linspace(0.01, eps - 0.01, 200)
    np.testing.assert_allclose(k.pair_stiffness(qq), p(qq), rtol=1e-8)


def test_table_2_is_the_fit_of_a_dtvms_with_our_kinematics(system):
    """The paper's Table 2 comes back from a quartic pair stiffness with a pitch-point step: the
    exact 8th-order Fourier fit of the reconstructed DTVMS has a0 and every harmonic amplitude
    within 0.5 % of a0 of the table's; the breakpoints are our geometry's."""
    table = FourierTable(source="paper_table2", w="z1")
    k, result = pair_stiffness_from_fourier(system.pair, table, degree=4)
    a0, a, b, _ = table.coefficients(19)
    fit = gd.fourier_fit(k, 8)
    assert abs(fit.a0 - a0) / a0 < 5e-3
    np.testing.assert_array_less(np.abs(np.hypot(fit.a, fit.b) - np.hypot(a, b)) / a0, 5e-3)
    assert result.max_amplitude_residual < 2e-3  # measured 9.7e-4
    assert -3.0e7 < result.pitch_step < -2.0e7  # a step down at the pitch point
    assert 0 < result.phase_shift < 0.02  # Table 2's θ = 0 lies ~1 % of a period after pair entry
    kinds = [(round(bp.phase, 12), bp.kind) for bp in k.breakpoints]
    assert kinds == [(round(bp.phase, 12), bp.kind) for bp in system.dtvms.breakpoints]


def test_the_paper_stiffness_preset_reports_its_stiffness_and_fit(tmp_path):
    """`geardyn tvms --preset chen2026-paper-stiffness --json`: the DTVMS behind Table 2 and its
    exact Fourier fit, whose a0 and amplitudes are Table 2's to 0.5 % of a0; the Fourier models of
    the preset are Table 2 itself (fttvms: w = z1, fttvms_free: w as printed)."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    r = subprocess.run(
        [
            str(Path(sys.executable).with_name("geardyn")),
            "tvms",
            "--preset",
            "chen2026-paper-stiffness",
            "--json",
            "--out",
            str(tmp_path / "t"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    paper = paper_fourier_coefficients()
    a0 = paper["a"][0]
    assert s["stiffness"].startswith("pair_table") and abs(s["mean_stiffness_N_per_m"] - a0) / a0 < 5e-3
    fit = s["fourier_exact"]
    amp = np.hypot(fit["a"], fit["b"])
    want = np.hypot([paper["a"][i] for i in range(1, 9)], [paper["b"][i] for i in range(1, 9)])
    np.testing.assert_array_less(np.abs(amp - want) / a0, 5e-3)
    assert 2.0e7 < s["pitch_step_of_stiffness_N_per_m"] < 3.0e7  # a step down at the pitch point
    preset = gd.GearBearingSystem.from_preset("chen2026-paper-stiffness")
    assert preset.with_(stiffness="fttvms").fourier[3] == 19.0
    assert preset.with_(stiffness="fttvms_free").fourier[3] == pytest.approx(paper["w"])
    assert preset.stiffness_scale_source == "mean of the pair_table stiffness"
