"""Periodic orbits, Floquet multipliers, saltation, continuation, Lyapunov exponents."""

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import geardyn as gd
from geardyn import config
from geardyn.analysis import floquet as fq
from geardyn.analysis.sweep import bifurcation
from geardyn.cli.main import app
from geardyn.io.datasets import read_netcdf

runner = CliRunner()


@pytest.fixture(scope="module")
def paper():
    return gd.GearBearingSystem.from_preset("chen2026-chord")


@pytest.fixture(scope="module")
def cascade(paper):
    return paper.with_(
        stiffness="constant",
        form="torsional",
        mu=0.0,
        te_amplitude=3e-6,
        mesh_damping_ratio=0.03,
        load_torque=10.0,
    )


def _fd_map_jacobian(system, omega, x, h=1e-6):
    def p(v):
        ds = gd.simulate(
            system,
            omega=omega,
            transient=0,
            periods=1,
            samples_per_period=0,
            initial_state=v,
            rtol=1e-12,
            atol=1e-14,
            record_events=False,
        )
        return np.asarray(ds.attrs["final_state"])

    n = len(x)
    jac = np.empty((n, n))
    for i in range(n):
        e = np.zeros(n)
        e[i] = h
        jac[:, i] = (p(x + e) - p(x - e)) / (2 * h)
    return jac


def _attractor_state(system, omega, transient=300):
    ds = gd.simulate(
        system, omega=omega, transient=transient, periods=1, samples_per_period=0, record_events=False
    )
    return np.asarray(ds.attrs["final_state"])


# at contact the field jumps by 2ζδ' and its friction, or (damping always) by the friction alone
@pytest.mark.parametrize("damping", ["contact", "always"])
@pytest.mark.parametrize(
    "omega, te, kinds",
    [
        (0.97, None, {"contact_loss", "drive_impact"}),  # separation and re-impact on the drive side
        (0.80, 12e-6, {"back_impact", "back_release"}),  # through the gap onto the back flank
    ],
)
def test_saltation_matches_finite_differences(paper, omega, te, kinds, damping):
    system = paper.with_(mesh_damping=damping)
    system = system if te is None else system.with_(te_amplitude=te)
    x = _attractor_state(system, omega)
    seen = set()
    for _ in range(12):  # one-period maps along the attractor until every event kind was crossed
        px, m, raw = fq.flow(system, omega, x, 1)
        counts = dict(
            zip(("contact_loss", "drive_impact", "back_impact", "back_release"), raw["event_counts"])
        )
        jac = _fd_map_jacobian(system, omega, x)
        assert np.max(np.abs(m - jac)) <= 1e-6 * max(1.0, np.max(np.abs(jac)))
        seen |= {k for k, v in counts.items() if v}
        x = px
        if kinds <= seen:
            break
    assert kinds <= seen, seen


def test_time_events_have_identity_saltation(paper):
    # always in contact (heavy load): only stiffness/friction jumps are crossed, Φ continuous
    system = paper.with_(load_torque=200.0)
    x = _attractor_state(system, 0.9)
    _, m, raw = fq.flow(system, 0.9, x, 1)
    assert sum(raw["event_counts"]) == 0
    np.testing.assert_allclose(m, _fd_map_jacobian(system, 0.9, x), atol=1e-7)


def _transition(k, c, h):
    wd = np.sqrt(k - c * c / 4)
    e, s, co = np.exp(-c * h / 2), np.sin(wd * h), np.cos(wd * h)
    return np.array(
        [[e * (co + c * s / (2 * wd)), e * s / wd], [-e * k * s / wd, e * (co - c * s / (2 * wd))]]
    )


def test_meissner_multipliers_closed_form(paper):
    """Rectangular TVMS, always in contact: multipliers = eigenvalues of the product of the two
    constant-stiffness transition matrices (Meissner's equation with damping)."""
    kbar = paper.with_(mu=0.0).mean_stiffness  # the scale k̄ of the system below (μ = 0)
    frac = paper.pair.contact_ratio - 1
    kd, ks, zeta = 1.1, (1 - 1.1 * frac) / (1 - frac), 0.02
    system = paper.with_(
        stiffness="rectangular",
        rectangular_levels=(kd * kbar, ks * kbar),
        form="torsional",
        mu=0.0,
        te_amplitude=0.0,
        mesh_damping_ratio=zeta,
        load_torque=500.0,
    )
    for omega in (0.8, 1.5):  # between the parametric-resonance tongues: the in-contact orbit
        orbit = fq.periodic_orbit(system, omega, 1, system.static_state())
        period = 2 * np.pi / omega
        exact = _transition(ks, 2 * zeta, (1 - frac) * period) @ _transition(kd, 2 * zeta, frac * period)
        mu = np.linalg.eigvals(exact)
        mu = mu[np.argsort(-np.abs(mu))]
        assert sum(orbit.impacts.values()) == 0
        np.testing.assert_allclose(np.sort_complex(orbit.multipliers), np.sort_complex(mu), atol=1e-9)


def test_stable_orbit_lyapunov_equals_floquet(paper):
    # from the static state the motion at 0.95 is transiently chaotic for thousands of periods: reach
    # the P-1 orbit by continuation from Ω = 0.9 (P-1 at once)
    sweep = bifurcation(paper, np.linspace(0.9, 0.95, 11), transient=500, record=16, lyapunov_periods=0)
    guess = fq.orbit_guess(sweep, 0.95)
    orbit = fq.periodic_orbit(paper, 0.95, 1, guess)
    assert orbit.stable and orbit.residual < 1e-10
    lyap = fq.lyapunov(
        paper, 0.95, transient=0, initial_state=orbit.state, periods=2000, burn_in=300, rtol=1e-11, atol=1e-13
    )
    assert abs(lyap["largest"] - orbit.largest_lyapunov) < 1e-4


def test_chaotic_exponent_positive_and_stable(paper):
    runs = [
        fq.lyapunov(paper, 0.98, periods=p, rtol=r, atol=r * 1e-2) for p, r in ((2000, 1e-9), (4000, 1e-10))
    ]
    l1 = [r["largest"] for r in runs]
    assert min(l1) > 0.1
    assert abs(l1[0] - l1[1]) < 0.1 * np.mean(l1)  # tolerance and run length change it by < 10 %
    for r in runs:  # the independent two-trajectory estimate agrees
        assert abs(r["two_trajectory_largest"] - r["largest"]) < 0.1 * r["largest"]


def test_continuation_locates_period_doubling(cascade):
    # reference: the multiplier of the P-2 orbit through −1 (tests/test_sweep.py: 1.18284…)
    guess = bifurcation(cascade, [1.2], transient=1000, record=8, lyapunov_periods=0).final_state.values[0, 0]
    branches = fq.continue_orbit(
        cascade, (1.2, 1.17), period=2, guess=guess, step=2e-3, switch_period_doubling=True
    )
    pd = [p for p in branches[0].points if p.kind == "period_doubling"]
    assert len(pd) == 1
    mu = fq.periodic_orbit(cascade, pd[0].omega, 2, pd[0].state).multipliers
    assert np.min(np.abs(mu + 1)) < 1e-6  # refined onto the bifurcation: a multiplier at −1
    assert len(branches) == 2 and branches[1].period == 4  # switched onto the doubled branch
    # inside the brute-force interval where the period changes
    grid = np.round(np.arange(1.19, 1.176, -5e-4), 6)
    ds = bifurcation(
        cascade, grid, transient=2000, record=64, direction="down", lyapunov_periods=0, chain_length=1000
    )
    motion = ds.motion.sel(direction="down").values
    om = ds.omega.values
    last_p2, first_p4 = om[motion == "P-2"].min(), om[motion == "P-4"].max()
    # brute force resolves the doubling to one grid step at best: next to it the multiplier is
    # ≈ −1 and the transient decays too slowly to tell P-2 from P-4
    step = 5e-4
    assert first_p4 - step <= pd[0].omega <= last_p2 + step


def test_bad_orbit_input(paper):
    with pytest.raises(ValueError, match="period"):
        fq.periodic_orbit(paper, 0.95, period=0)
    with pytest.raises(ValueError, match="omega"):
        fq.periodic_orbit(paper, -1.0)
    with pytest.raises(TypeError, match="GearBearingSystem"):
        fq.lyapunov("paper", 0.95)


# -- grazing, orbit and branch files ------------------------------------------------------------
REDUCER = Path(__file__).parent / "data" / "reducer_z21_z62.toml"


def _strict_json(text: str):
    def refuse(constant):
        raise ValueError(f"not strict JSON: {constant}")

    return json.loads(text, parse_constant=refuse)


@pytest.fixture(scope="module")
def reducer():
    return gd.GearBearingSystem.from_config(config.resolve(None, REDUCER, None))


@pytest.fixture(scope="module")
def reducer_guess(reducer):
    return bifurcation(reducer, np.linspace(0.55, 0.6, 11), transient=500, record=16, lyapunov_periods=0)


def test_grazing_is_refined_whatever_the_step(reducer, reducer_guess):
    """The grazing of the P-1 orbit is bisected onto the first contact loss: the same Ω to the
    stated tolerance for every arclength step, with no loss just before it and a loss just after
    it in independent shooting (a coarse step used to report the first point past it)."""
    guess = fq.orbit_guess(reducer_guess, 0.6)
    found = []
    for step in (5e-4, 2e-3, 5e-3, 1e-2):
        branch = fq.continue_orbit(reducer, (0.6, 0.64), 1, guess, step=step)[0]
        (pt,) = [p for p in branch.points if p.kind == "grazing"]
        assert 0 < pt.tolerance <= 0.5e-8 and "grazing at Ω = " + pt.omega_text in branch.stopped
        found.append(pt)
    for a in found:
        for b in found:
            assert abs(a.omega - b.omega) <= a.tolerance + b.tolerance
    pt = found[0]
    margin = 10 * pt.tolerance
    assert _separations(reducer, pt.omega - margin, 1, pt.state) == 0
    assert _separations(reducer, pt.omega + margin, 1, pt.state) == 1
    # the digits printed are those the bracket guarantees: the last to ±1
    assert pt.omega_text == f"{pt.omega:.8f}" and fq.omega_decimals(0.5e-7) == 7


def test_grazing_is_the_first_touch_of_the_flank(reducer, reducer_guess):
    """Event-free: δ sampled densely along the orbit just before the grazing stays above b, and
    just after it dips below b. (The event scan misses a dip this shallow between its samples: a
    grazing read from the orbit's events came ~1e-6 late in Ω.)"""
    guess = fq.orbit_guess(reducer_guess, 0.6)
    (pt,) = fq.continue_orbit(reducer, (0.6, 0.64), 1, guess, step=1e-2)[0].points
    b = reducer.half_backlash
    for omega, above in ((pt.omega - 1e-6, True), (pt.omega + 1e-6, False)):
        orbit = fq.periodic_orbit(reducer, omega, 1, pt.state)
        ds = gd.simulate(
            reducer, omega=omega, transient=0, periods=1, samples_per_period=20000, initial_state=orbit.state
        )
        assert (float(ds.delta.min()) > b) == above, (omega, float(ds.delta.min()) - b)


@pytest.fixture(scope="module")
def orbit_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("orbit")
    r = runner.invoke(app, ["orbit", "--config", str(REDUCER), "--omega", "0.6", "--out", str(out), "--json"])
    assert r.exit_code == 0, r.output
    return out, _strict_json(r.stdout)


def test_orbit_file_says_what_the_console_says(orbit_run):
    out, s = orbit_run
    ds = read_netcdf(out / "orbit.nc")
    assert ds.attrs["motion"] == "P-1" and ds.attrs["settled"] == "settled"
    assert "line_fraction" not in ds.attrs and "shooting" in ds.attrs["settled_note"]
    assert ds.attrs["stability"] == ("stable" if s["stable"] else "unstable")
    assert ds.attrs["residual"] == s["residual"] < 1e-10
    for part in ("real", "imag", "abs"):
        assert ds[f"multiplier_{part}"].attrs["units"] == "1"
        np.testing.assert_array_equal(ds[f"multiplier_{part}"].values, s[f"multipliers_{part}"])
    assert _strict_json(ds.attrs["impacts_json"]) == s["impacts"]
    assert ds.attrs["contact_loss_count"] == s["impacts"]["contact_loss"]  # the record is the orbit
    saved = _strict_json((out / "orbit.json").read_text())
    assert (
        saved == {k: v for k, v in s.items() if k not in ("command", "out", "files", "wall_time_s")}
        and "orbit.json" in s["files"]
    )


def test_orbit_spectrum_is_drawn_as_lines(orbit_run):
    """A periodic orbit's record is exactly its period: its spectrum is harmonics, drawn as
    stems at whole mesh orders (not a curve through them)."""
    from matplotlib.collections import LineCollection

    from geardyn.figures import plots

    ds = read_netcdf(orbit_run[0] / "orbit.nc")
    ax = plots.plot_spectrum(ds).axes[0]
    (stems,) = [c for c in ax.collections if isinstance(c, LineCollection)]
    x = np.array([seg[0][0] for seg in stems.get_segments()])
    assert x.size >= 2 and np.allclose(x, np.round(x))
    orders, amp = plots.line_spectrum(ds)
    i = int(np.argmax(amp))
    assert orders[i] in x


@pytest.fixture(scope="module")
def continue_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("continue")
    args = ["continue", "--config", str(REDUCER), "--from", "0.6", "--to", "0.64", "--step", "0.01"]
    r = runner.invoke(app, [*args, "--out", str(out)])
    assert r.exit_code == 0, r.output
    return out, r.stdout


def test_continue_prints_the_refined_grazing(continue_run):
    out, text = continue_run
    ds = read_netcdf(out / "branch_0_P1.nc")
    (pt,) = _strict_json(ds.attrs["bifurcations_json"])
    assert "bifurcations" not in ds.attrs
    assert pt["kind"] == "grazing" and 0 < pt["omega_tolerance"] <= 0.5e-8
    assert f"grazing          Ω = {pt['omega']:.8f}  (P-1 branch 0)" in text.splitlines()
    for name in ("multiplier_real", "multiplier_imag", "state", "omega"):
        assert ds[name].attrs["units"] == "1", name
    assert ds.section_delta.attrs["units"] == ds.max_delta.attrs["units"] == "m"


def test_branch_figure_plots_like_with_like(continue_run, tmp_path):
    """The branch is drawn as its stroboscopic δ (µm), the quantity of the brute-force points;
    every artist of the λ₁ panel has a legend entry; `geardyn plot` re-draws a branch file."""
    from geardyn.figures import plots

    out, _ = continue_run
    ds = read_netcdf(out / "branch_0_P1.nc")
    branch = fq.Branch.from_dataset(ds)
    assert [p.kind for p in branch.points] == ["grazing"] and branch.length_scale == ds.attrs[
        "length_scale_m"
    ]
    fig = plots.plot_branches([branch], read_netcdf(out / "bifurcation.nc"))
    ax, ax2 = fig.axes[:2]
    assert "stroboscopic" in ax.get_ylabel()
    (line,) = [ln for ln in ax.get_lines() if ln.get_label() == "P-1 orbit, stable"]
    np.testing.assert_allclose(line.get_ydata(), ds.section_delta.values[:, 0] * 1e6)
    labels = [t.get_text() for t in ax2.get_legend().get_texts()]
    drawn = [a.get_label() for a in ax2.get_lines() if not a.get_label().startswith("_")]
    assert sorted(labels) == sorted(drawn) and len(drawn) == 2
    r = runner.invoke(app, ["plot", str(out / "branch_0_P1.nc"), "--out", str(tmp_path), "--json"])
    assert r.exit_code == 0, r.output
    assert (
        _strict_json(r.stdout)["figures"] == ["branches.png"] and (tmp_path / "branches.png").stat().st_size
    )


def test_paper_fold_and_grazing_do_not_depend_on_the_step(paper):
    """On the paper preset the fold of the P-1 branch (refined along the arclength: at fixed Ω the
    secant's trial points fell on either sheet, 2e-6 off at step 2e-3) and the grazing of the
    doubled branch come out the same to their tolerance for two arclength steps; the grazing lies
    between the P-2 orbits just either side of it."""
    from geardyn.jobs.commands import settled_guess

    guess = settled_guess(paper, 0.952, 1)
    found = []
    for step in (1e-3, 2e-3):
        branches = fq.continue_orbit(paper, (0.952, 0.99), 1, guess, step=step, switch_period_doubling=True)
        points = {(p.kind, b.period): p for b in branches for p in b.points}
        found.append((points["fold", 1], points["grazing", 2]))
    for a, b in zip(*found):
        assert a.tolerance <= 0.5e-8 and b.tolerance <= 0.5e-8
        assert abs(a.omega - b.omega) <= a.tolerance + b.tolerance, (a.kind, a.omega, b.omega)
    graze = found[0][1]
    margin = 10 * graze.tolerance
    assert _separations(paper, graze.omega - margin, 2, graze.state) == 2
    assert _separations(paper, graze.omega + margin, 2, graze.state) == 1


def _separations(system, omega, period, guess) -> int:
    """Event-free: the times the teeth separate over the orbit at Ω (shot from `guess`), counted
    on δ sampled 20,000 times per mesh period (the event scan can miss the shallow dip of a
    first touch)."""
    orbit = fq.periodic_orbit(system, omega, period, guess)
    ds = gd.simulate(
        system, omega=omega, transient=0, periods=period, samples_per_period=20000, initial_state=orbit.state
    )
    apart = np.abs(ds.delta.values) < system.half_backlash
    return int(np.count_nonzero(apart[1:] & ~apart[:-1]) + (apart[0] and not apart[-1]))


def test_a_branch_out_of_points_says_where_it_stopped():
    import re

    from geardyn.analysis.floquet import continue_orbit

    system = gd.GearBearingSystem.from_preset("ks1991")
    (branch,) = continue_orbit(system, (0.5, 0.6), 1, max_points=3, step=1e-3)
    at = float(re.search(r"at Ω = ([0-9.]+)", branch.stopped).group(1))
    assert "max_points" in branch.stopped and at == pytest.approx(branch.omega[-1], abs=1e-6) and at > 0.5


def test_a_branch_starts_at_the_lowest_omega_the_core_takes():
    """The corrector's Ω derivative steps one-sided at an end of the core's range (a central step
    left it: "omega … got 0.0009999")."""
    from geardyn.analysis.floquet import continue_orbit
    from geardyn.engine.options import OMEGA_MIN

    system = gd.GearBearingSystem.from_preset("ks1991")
    (branch,) = continue_orbit(system, (OMEGA_MIN, OMEGA_MIN * 1.2), 1, max_points=4, step=1e-4)
    assert branch.omega[0] == OMEGA_MIN and len(branch.omega) >= 2


def test_a_singular_newton_matrix_is_said_in_the_shooting_terms():
    """At Ω = 2 the preset's guess gives a singular M − I at the first Newton step: the failure
    says so in shooting's terms, not numpy's bare "Singular matrix"."""
    from geardyn.analysis.floquet import periodic_orbit
    from geardyn.jobs.orbits import settled_guess

    paper = gd.GearBearingSystem.from_preset("chen2026-chord")
    with pytest.raises(RuntimeError, match=r"Newton matrix M − I is singular"):
        periodic_orbit(paper, 2.0, 1, settled_guess(paper, 2.0, 1))
