"""Revolution-periodic dynamics: teeth that differ (docs/model.md, "Revolution periodicity").

The chen2026 pair (z1 = 19) with tooth 3 at 80 % of the pair stiffness (`tooth_scale`) is a
stable P-1 orbit of the revolution map at Ω = 0.8 with 21 impacts per revolution; the healthy
pair is P-1 there with one impact per mesh period. A private stand-in for a damaged mesh
(`_Teeth`: a spall on one tooth, a transmission-error bump over the revolution) goes through the
same hand-over (`revolution_spec`) as `ScaledTeeth` and the damage models do.
"""

import math
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from numpy.polynomial import Chebyshev

import geardyn as gd
from geardyn import _core
from geardyn.analysis.floquet import TIGHT, lyapunov, periodic_orbit, section_flow
from geardyn.config import load_config, preset_path
from geardyn.engine import options
from geardyn.model.stiffness.mesh import Piece
from geardyn.model.system import FORM_CORE, revolution_spec

sys.path.insert(0, str(Path(__file__).parent))
from revolution_reference import Damage, RevolutionModel, RevolutionReference  # noqa: E402

OMEGA = 0.8
WEAK = 3  # the weak tooth pair: it enters contact in mesh period 3 of the revolution


@pytest.fixture(scope="module")
def healthy():
    return gd.GearBearingSystem.from_preset("chen2026-chord")


def z1(system) -> int:
    return system.pair.pinion.z


def weak_tooth(system, scale: float = 0.8):
    scales = [1.0] * z1(system)
    scales[WEAK] = scale
    return system.with_(tooth_scale=scales)


@pytest.fixture(scope="module")
def weak(healthy):
    return weak_tooth(healthy)


class _Teeth:
    """A revolution of R tooth pairs with the DamagedMesh interface (`period`, `pair_pieces`,
    `excitation_pieces`): the healthy pieces, with pair `tooth` at `depth` of its stiffness on
    q ∈ [a, b) (new piece boundaries at a and b), and a transmission error
    e = A sin²(π (x − x0)) on x ∈ [x0, x0 + 1) mesh periods of the revolution (0 elsewhere)."""

    def __init__(self, pieces, period, tooth, a, b, depth, x0, amplitude):
        self.pieces, self.period, self.tooth = pieces, period, tooth
        self.spall, self.depth = (a, b), depth
        self.bump = (x0, amplitude)

    def pair_pieces(self, j):
        if j % self.period != self.tooth:
            return list(self.pieces)
        a, b = self.spall
        out = []
        for p in self.pieces:
            cuts = [p.lo, *(q for q in (a, b) if p.lo < q < p.hi), p.hi]
            for lo, hi in zip(cuts[:-1], cuts[1:]):
                scale = self.depth if a <= 0.5 * (lo + hi) < b else 1.0

                def part(q, p=p, scale=scale):
                    return scale * p(q)

                fit = Chebyshev.interpolate(part, len(p.coeffs) + 8, domain=[lo, hi])
                out.append(Piece(lo, hi, p.friction_sign, fit.coef))
        return out

    def excitation(self, x):
        x0, amp = self.bump
        return np.where((x >= x0) & (x < x0 + 1), amp * np.sin(np.pi * (x - x0)) ** 2, 0.0)

    def excitation_pieces(self):
        x0, amp = self.bump
        bump = Chebyshev.interpolate(lambda x: amp * np.sin(np.pi * (x - x0)) ** 2, 24, domain=[x0, x0 + 1])
        zero = np.zeros(1)
        return [(0.0, x0, zero), (x0, x0 + 1.0, bump.coef), (x0 + 1.0, float(self.period), zero)]


def spalled(system, tooth=5, spall=(0.3, 0.5), x0=10.5, amplitude=None, depth=0.6):
    """The `_Teeth` of `system` (bump amplitude: 5 % of b by default)."""
    amplitude = 0.05 * system.half_backlash if amplitude is None else amplitude
    return _Teeth(system.pair_stiffness.pieces, z1(system), tooth, *spall, depth, x0, amplitude)


def model_with(system, source):
    """The core model of `system` with the revolution of `source` handed over."""
    spec = {**system.mesh_spec(), **revolution_spec(source, system.scale_length)}
    return _core.Model(system.dimensionless(), spec, FORM_CORE[system.form]), spec


def assert_runs_equal(a: dict, b: dict):
    for key in ("final_state", "sample_state", "strobe_state", "event_time", "event_state"):
        np.testing.assert_array_equal(np.asarray(a[key]), np.asarray(b[key]), err_msg=key)


def test_one_tooth_revolution_is_the_healthy_run_bit_for_bit(healthy):
    spec = healthy.mesh_spec()
    one = {**spec, "period": 1, "teeth": [spec["pairs"]["pieces"]]}
    model = _core.Model(healthy.dimensionless(), one, FORM_CORE[healthy.form])
    scaled = healthy.with_(tooth_scale=[1.0])
    assert scaled.revolution_period == model.revolution_period == 1
    run = options.Run(transient=20, periods=30, samples_per_period=16, record_events=True)
    y0 = healthy.static_state().tolist()
    want = healthy.core.simulate(OMEGA, y0, run)
    assert want["event_counts"][1] > 0  # impacts: state events as well as time events
    for core in (model, scaled.core):
        assert_runs_equal(core.simulate(OMEGA, y0, run), want)
        tangent = options.Run(periods=3, record_events=True)
        assert_runs_equal(
            core.simulate(OMEGA, y0, tangent, tangent=True),
            healthy.core.simulate(OMEGA, y0, tangent, tangent=True),
        )


def test_identical_teeth_give_the_healthy_trajectory_and_a_revolution_p1(healthy):
    same = healthy.with_(tooth_scale=[1.0] * z1(healthy))
    assert same.revolution_period == same.core.revolution_period == z1(healthy)
    kw = dict(omega=OMEGA, transient=40 * z1(healthy), periods=16 * z1(healthy), samples_per_period=8)
    a, b = gd.simulate(healthy, **kw), gd.simulate(same, **kw)
    # the per-period tables are fitted to the same values: the same trajectory, bit for bit
    np.testing.assert_array_equal(b.delta.values, a.delta.values)
    assert (a.attrs["motion"], b.attrs["motion"]) == ("P-1", "P-1 (revolution)")
    assert a.attrs["settled"] == b.attrs["settled"] == "settled"
    assert (b.attrs["revolution_period"], b.attrs["section_every_periods"]) == (z1(healthy), z1(healthy))
    # the revolution map is every z1-th point of the mesh map (the record starts a revolution)
    np.testing.assert_array_equal(b.strobe_state.values, a.strobe_state.values[:: z1(healthy)])
    period = 2 * math.pi / OMEGA / healthy.natural_frequency
    np.testing.assert_allclose(np.diff(b.strobe_time.values), z1(healthy) * period, rtol=1e-12)


def test_a_weak_tooth_dips_the_mesh_force_once_per_revolution(healthy, weak):
    r, samples = z1(healthy), 64
    kw = dict(omega=OMEGA, transient=40 * r, periods=2 * r, samples_per_period=samples)
    f_weak = gd.simulate(weak, **kw).mesh_force.values.reshape(2, r, samples)
    f_healthy = gd.simulate(healthy, **kw).mesh_force.values.reshape(2, r, samples)
    scale = f_healthy.max()
    # periodic in the revolution, not in the mesh period
    assert np.abs(f_weak[1] - f_weak[0]).max() < 1e-9 * scale
    assert np.abs(f_weak[0, 1:] - f_weak[0, :-1]).max() > 0.05 * scale
    peaks = f_weak[0].max(axis=1)
    # the dip: where the weak pair carries load (periods 3 and 4) and just after, once
    low = np.flatnonzero(peaks < 0.9 * scale)
    assert set(low) <= {WEAK, WEAK + 1, WEAK + 2} and len(low) >= 1, peaks
    far = [k for k in range(r) if not WEAK <= k <= WEAK + 6]
    np.testing.assert_allclose(peaks[far], f_healthy[0].max(axis=1)[far], rtol=0.05)


def test_every_tooth_breakpoint_is_a_time_event(healthy):
    """Tooth 5's spall (q ∈ [0.3, 0.5)) cuts period 5 of the revolution, the bump of the
    transmission error over x ∈ [10.5, 11.5) periods 10 and 11; with no contact event the
    stepper restarts exactly once at each breakpoint of each period (fixed-step rk4 counts)."""
    loaded = healthy.with_(load_torque=10 * healthy.load_torque)
    model, _ = model_with(loaded, spalled(loaded))
    r = z1(healthy)
    plain = healthy.core.breakpoints()
    extra = {5: [0.3, 0.5], 10: [0.5], 11: [0.5]}
    for n in range(2 * r):
        want = sorted([*plain, *extra.get(n % r, [])])
        np.testing.assert_allclose(model.breakpoints(n), want, atol=1e-14, err_msg=f"period {n}")
    run = options.Run(solver=options.Solver(method="rk4-events"), periods=r + 4, start_period=3)
    raw = model.simulate(0.9, loaded.static_state().tolist(), run)
    assert list(raw["event_counts"]) == [0, 0, 0, 0]
    assert raw["stats"]["restarts"] == sum(len(model.breakpoints(n)) for n in range(3, r + 7))


def test_the_excitation_over_the_revolution_enters_the_transmission_error(healthy):
    """Torsional form: δ = x − e, so x − δ at the samples is the TE harmonic plus the bump at
    the absolute phase (mod R), over b_c."""
    torsional = healthy.with_(form="torsional", load_torque=3 * healthy.load_torque)
    teeth = spalled(torsional, amplitude=0.2 * torsional.half_backlash)
    model, _ = model_with(torsional, teeth)
    run = options.Run(periods=2 * z1(healthy), samples_per_period=32, start_period=7)
    raw = model.simulate(0.6, torsional.static_state().tolist(), run)
    period = 2 * math.pi / 0.6
    u = raw["sample_time"] / period  # absolute mesh phase
    e = raw["sample_state"][:, 0] - raw["sample_obs"][:, 0]
    (order, amp, phase), bc = torsional.dimensionless()["te"][0], torsional.scale_length
    want = amp * np.cos(2 * np.pi * order * u + phase) + teeth.excitation(np.mod(u, z1(healthy))) / bc
    assert np.abs(teeth.excitation(np.mod(u, z1(healthy)))).max() > 0.19 * torsional.half_backlash
    np.testing.assert_allclose(e, want, rtol=0, atol=1e-12)


def test_an_independent_dop853_reference_agrees(healthy):
    """The torsional form with friction, a spalled tooth and the bump of the transmission
    error at 9500 rpm (Ω ≈ 0.6), on its stable P-1 revolution orbit (a drive and a back impact
    every mesh period), against a reference built from the preset's SI values alone
    (tests/revolution_reference.py: its own geometry, beam-energy pair stiffness, fillet and
    Hertz, its own spall and bump, its own k̄, m_e, ω_n and Ω of the speed; scipy's DOP853
    restarted at every breakpoint and contact event), from the same SI state over three
    revolutions: δ/b to 1e-7 (measured 1.3e-10). The two share the documented model and
    Sainsot's published coefficients, and differ in every computation: their pair stiffnesses
    agree to ~5e-11 (the floor of the beam-energy quadrature; tests/test_tooth_energy.py vouches
    for 1e-8), a relative change ε of the stiffness moves this δ by ~5ε b (so 1e-8: 5e-8 b), and
    the two integrations (rtol 1e-11, 1e-12) agree to ~1e-10 b: 1e-7 b holds what the stiffness
    is vouched for. A 1e-6 error of the stiffness moves δ by 5e-6 b, of k̄ alone by 3e-7 b."""
    r, b = z1(healthy), healthy.half_backlash
    torsional = healthy.with_(form="torsional", load_torque=6 * healthy.load_torque)
    spall, depth, x0, bump = (0.2, 0.45), 0.6, 8.0, 0.02 * b
    teeth = spalled(torsional, tooth=WEAK, spall=spall, x0=x0, amplitude=bump, depth=depth)
    model, _ = model_with(torsional, teeth)
    config = tomllib.loads(preset_path("chen2026-chord").read_text())
    config["system"].update(form="torsional", load_torque=6 * config["system"]["load_torque"])
    reference = RevolutionModel(config, Damage(r, WEAK, *spall, depth, x0, bump))
    rpm = 9500.0
    omega = float(torsional.omega_from_rpm(rpm))
    # the orbit coexists with others (one without back contact among them): settled from the
    # first of a few starts that reaches it
    settle = options.Run(transient=40 * r - 1, periods=1)
    check = options.Run(periods=r, record_events=True)
    for offset in ([0.0, 0.0], [1.0, 0.0], [-1.0, 0.0], [0.0, 0.5], [2.0, -0.5], [-2.0, 0.5]):
        start = (torsional.static_state() + offset).tolist()
        y0 = np.asarray(model.simulate(omega, start, settle)["final_state"])
        if list(model.simulate(omega, y0.tolist(), check)["event_counts"]) == [r] * 4:
            break
    else:
        raise AssertionError("no start settles on the orbit with a drive and a back impact a period")
    run = options.Run(solver=TIGHT, periods=3 * r, samples_per_period=16, record_events=True)
    raw = model.simulate(omega, y0.tolist(), run)
    si = y0 * [torsional.scale_length, torsional.scale_length * torsional.natural_frequency]
    y_ref = si / [b, b * reference.natural_frequency]
    ref = RevolutionReference(reference, reference.omega(rpm)).run(y_ref, 0, 3 * r, 16)
    assert list(raw["event_counts"]) == [3 * r] * 4 and ref.events == 4 * 3 * r
    delta = raw["sample_obs"][:, 0] * torsional.scale_length / b
    np.testing.assert_allclose(delta, ref.delta, rtol=0, atol=1e-7)


def test_identical_teeth_revolution_map_is_the_mesh_map_to_the_z1(healthy):
    """With R identical teeth the revolution map is the mesh map applied z1 times: the same
    orbit, monodromy M_rev = M^z1 and multipliers μ^z1 (through one impact per period)."""
    same = healthy.with_(tooth_scale=[1.0] * z1(healthy))
    mesh, rev = periodic_orbit(healthy, OMEGA), periodic_orbit(same, OMEGA)
    assert mesh.impacts["drive_impact"] == 1 and rev.impacts["drive_impact"] == z1(healthy)
    assert (rev.period, rev.mesh_periods) == (1, z1(healthy))
    np.testing.assert_allclose(rev.state, mesh.state, atol=1e-11)
    power = np.linalg.matrix_power(mesh.monodromy, z1(healthy))
    np.testing.assert_allclose(rev.monodromy, power, atol=1e-9 * np.abs(power).max())
    np.testing.assert_allclose(rev.multipliers, mesh.multipliers ** z1(healthy), atol=1e-9)
    assert rev.largest_lyapunov == pytest.approx(mesh.largest_lyapunov, rel=1e-8)


def test_weak_tooth_floquet_multipliers_match_finite_differences(weak):
    """Shooting on the revolution map: residual < 1e-10; the monodromy (tangent flow with a
    saltation at each of the 21 impacts) equals central differences of the map to 1e-6."""
    orbit = periodic_orbit(weak, OMEGA)
    assert orbit.residual < 1e-10 and orbit.stable
    assert orbit.impacts["drive_impact"] == 21 and orbit.mesh_periods == z1(weak)
    x, n = orbit.state, len(orbit.state)
    fd = np.empty((n, n))
    for i in range(n):
        h = 1e-6 * max(1.0, abs(x[i]))
        step = np.eye(n)[i] * h
        fd[:, i] = (section_flow(weak, OMEGA, x + step)[0] - section_flow(weak, OMEGA, x - step)[0]) / (2 * h)
    np.testing.assert_allclose(orbit.monodromy, fd, atol=1e-6 * np.abs(fd).max())
    mu = np.linalg.eigvals(fd)
    np.testing.assert_allclose(orbit.multipliers, mu[np.argsort(-np.abs(mu), kind="stable")], atol=1e-6)


def test_lyapunov_spectrum_on_the_revolution_map(weak):
    """On the P-1 revolution orbit the exponents (per mesh period) sum to ln|det M_rev| / R: the
    volume contracts by det M_rev each revolution, over whole revolutions only (30 periods asked
    are averaged as 38). The classification's one-vector estimate is ln|μ_max| / R."""
    orbit = periodic_orbit(weak, OMEGA)
    r = z1(weak)
    res = lyapunov(
        weak, OMEGA, transient=0, initial_state=orbit.state, periods=30, burn_in=1, rtol=1e-11, atol=1e-13
    )
    assert (res["periods"], res["burn_in"]) == (2 * r, r)
    det = np.log(np.abs(np.linalg.det(orbit.monodromy))) / r
    assert sum(res["spectrum_per_period"]) == pytest.approx(det, rel=1e-6)
    largest = weak.core.largest_lyapunov(OMEGA, list(orbit.state), 0, 40 * r, options.Run())
    assert largest == pytest.approx(orbit.largest_lyapunov, abs=2e-3)


def test_section_every_mesh_period_sees_a_p19(weak):
    kw = dict(omega=OMEGA, transient=40 * z1(weak), periods=8 * z1(weak), samples_per_period=0)
    assert gd.simulate(weak, **kw).attrs["motion"] == "P-1 (revolution)"
    every = gd.simulate(weak, strobe_every=1, **kw)
    assert every.attrs["motion"] == f"P-{z1(weak)}" and every.attrs["section_every_periods"] == 1


def test_tooth_scale_and_damage_are_checked(healthy):
    with pytest.raises(ValueError, match="must divide it"):
        healthy.with_(tooth_scale=[1.0] * 7)
    assert healthy.with_(tooth_scale=[1.0] * healthy.pair.gear.z).revolution_period == healthy.pair.gear.z
    with pytest.raises(ValueError, match=r"\(0, 10\]"):
        healthy.with_(tooth_scale=[1.0, 0.0])
    with pytest.raises(ValueError, match="needs stiffness = dtvms or pair_table"):
        healthy.with_(stiffness="fttvms", tooth_scale=[1.0] * z1(healthy))
    with pytest.raises(_core.GeardynError, match="one per period"):
        spec = {**healthy.mesh_spec(), "period": 2, "teeth": [healthy.mesh_spec()["pairs"]["pieces"]]}
        _core.Model(healthy.dimensionless(), spec, FORM_CORE[healthy.form])
    with pytest.raises(_core.GeardynError, match="need the period"):
        spec = {**healthy.mesh_spec(), "teeth": [healthy.mesh_spec()["pairs"]["pieces"]]}
        _core.Model(healthy.dimensionless(), spec, FORM_CORE[healthy.form])


def test_damage_goes_through_the_damage_models(healthy):
    """`damage` is validated by geardyn.model.stiffness.damage's models (also from a [[system.damage]]
    table) and its DamagedMesh, built on the system's pair, μ, variant and static load, is what
    the core receives, tooth by tooth."""
    crack = {"kind": "crack", "gear": "pinion", "tooth": 2, "depth": 1e-3}
    cracked = healthy.with_(damage=[crack])
    assert isinstance(cracked.damage[0], gd.Crack) and cracked.revolution_period == z1(healthy)
    mesh = gd.DamagedMesh(
        healthy.pair, healthy.mu, healthy.tvms_variant, [gd.Crack(**crack)], load=healthy.static_load
    )
    spec = cracked.mesh_spec()
    assert (spec["period"], len(spec["teeth"])) == (z1(healthy), z1(healthy))
    for j in (1, 2, 3):
        ours, theirs = spec["teeth"][j], mesh.pair_pieces(j)
        assert [o[:3] for o in ours] == [(p.lo, p.hi, p.friction_sign) for p in theirs]
        for o, p in zip(ours, theirs):
            np.testing.assert_allclose(o[3], p.coeffs, rtol=1e-14, atol=0)  # N/m: the spec scales them
    assert spec["teeth"][2] != spec["teeth"][1] and spec["teeth"][1] == spec["teeth"][3]
    pb = healthy.pair.base_pitch  # a spall over q ∈ (0.3, 0.5) of tooth 2: two more breakpoints in period 2
    spall = {
        "kind": "spall",
        "gear": "pinion",
        "tooth": 2,
        "start": 0.3 * pb,
        "length": 0.2 * pb,
        "width_fraction": 0.5,
    }
    spalled_core = healthy.with_(damage=[spall]).core
    extra = sorted(set(spalled_core.breakpoints(2)) - set(healthy.core.breakpoints()))
    assert (
        np.allclose(extra, [0.3, 0.5], atol=1e-12)
        and spalled_core.breakpoints(1) == healthy.core.breakpoints()
    )
    assert cracked.with_(mu=0.05).damage == cracked.damage
    config = load_config(preset_path("chen2026-chord"))
    config["system"]["damage"] = [crack]  # [[system.damage]] in a file
    assert gd.GearBearingSystem.from_config(config).damage == cracked.damage
    ds = gd.simulate(cracked, omega=OMEGA, transient=0, periods=z1(healthy), samples_per_period=4)
    assert ds.attrs["revolution_period"] == z1(healthy)
    with pytest.raises(ValueError, match="not both"):
        healthy.with_(damage=[crack], tooth_scale=[1.0])


def test_a_sweep_of_a_weak_tooth_names_its_revolution_periods(weak, healthy):
    """A sweep's motion names say what its P-n counts, as a single run's do: revolutions when
    the teeth differ (the section once per revolution), mesh periods when they are alike; the
    diagram colours P-1 (revolution) as P-1."""
    from geardyn.analysis.sweep import bifurcation
    from geardyn.figures.plots import _class_colors

    grid = [OMEGA - 0.005, OMEGA]
    kw = dict(transient=40 * z1(weak), record=8 * z1(weak), lyapunov_periods=0, chain_length=2)
    ds = bifurcation(weak, grid, **kw)
    single = gd.simulate(weak, omega=OMEGA, transient=kw["transient"], periods=kw["record"])
    assert ds.motion.values[0, -1] == single.attrs["motion"] == "P-1 (revolution)"
    assert ds.attrs["revolution_period"] == z1(weak)
    assert bifurcation(healthy, grid, **kw).motion.values[0, -1] == "P-1"
    assert _class_colors(["P-1 (revolution)"])["P-1 (revolution)"] == _class_colors(["P-1"])["P-1"]


def test_a_map_of_a_weak_tooth_names_its_revolution_periods(weak, healthy, tmp_path):
    """A parameter map names its motions as the sweep does (its axes are scalar fields, so the
    revolution is the same at every point), in the dataset, the store and the figure."""
    from geardyn.analysis import maps
    from geardyn.figures import maps as map_figure
    from geardyn.figures import plots

    kw = dict(transient=40 * z1(weak), record=8 * z1(weak))
    axes = {"omega": [OMEGA - 0.005, OMEGA], "mu": [0.1, 0.12]}
    ds = maps.parameter_map(weak, axes, store=tmp_path / "w.zarr", **kw)
    assert ds.motion.values[-1, 0] == "P-1 (revolution)" and ds.attrs["revolution_period"] == z1(weak)
    assert maps.open_map(tmp_path / "w.zarr").motion.values[-1, 0] == "P-1 (revolution)"
    # the classes are ordered by their period
    plots.save(map_figure.plot_parameter_map(ds), tmp_path / "w.png")
    assert maps.parameter_map(healthy, axes, **kw).motion.values[-1, 0] == "P-1"
