"""gd.simulate on the real model: exact references, consistency of forms, work balance, errors."""

import math
import sys
import threading
import time
import typing
from pathlib import Path

import numpy as np
import pytest

import geardyn as gd
from geardyn.engine import options

sys.path.insert(0, str(Path(__file__).parent))
from bearing_reference import paper_table2  # noqa: E402


@pytest.fixture(scope="module")
def paper():
    return gd.GearBearingSystem.from_preset("chen2026-chord")


def linear_system(paper, **kw):
    """Constant stiffness, no friction, heavy load: δ never leaves the drive side."""
    return paper.with_(stiffness="constant", mu=0.0, load_torque=200.0, te_amplitude=2e-6, **kw)


def linear_response(sys, omega):
    """Complex amplitudes (Ŷ1, Ŷ2, X̂, Δ̂) of the 3-DOF linear system forced by e = A cos Ωτ."""
    p = sys.dimensionless()
    r1, r2 = p["mass_ratio"]
    k1, k2 = p["bearing_stiffness"]
    d1, d2 = p["bearing_damping"]
    c, a = p["mesh_damping"], p["te"][0][1]
    s = 1j * omega
    z = 1.0 + c * s  # κ + c s, κ = 1 (constant model at k̄)
    # unknowns Y1, Y2, X; Δ = X + Y1 − Y2 − A
    m = np.array(
        [
            [s * s + d1 * s + k1 + r1 * z, -r1 * z, r1 * z],
            [-r2 * z, s * s + d2 * s + k2 + r2 * z, -r2 * z],
            [z, -z, s * s + z],
        ]
    )
    rhs = np.array([r1 * z * a, -r2 * z * a, z * a])
    y1, y2, x = np.linalg.solve(m, rhs)
    return y1, y2, x, x + y1 - y2 - a


def static_part(sys):
    p = sys.dimensionless()
    f = p["load"]
    y1 = -p["mass_ratio"][0] * f / p["bearing_stiffness"][0]
    y2 = p["mass_ratio"][1] * f / p["bearing_stiffness"][1]
    return y1, y2, p["half_backlash"] + f - y1 + y2  # Δ_static = b + f, E's mean is 0


@pytest.mark.parametrize("omega", [0.4, 0.95, 1.6])
def test_linear_steady_amplitude_matches_closed_form(paper, omega):
    sys = linear_system(paper)
    y1, y2, x, dhat = linear_response(sys, omega)
    s1, s2, sx = static_part(sys)
    w = omega
    y0 = [s1 + y1.real, s2 + y2.real, sx + x.real, -w * y1.imag, -w * y2.imag, -w * x.imag]
    n = 64
    ds = gd.simulate(
        sys,
        omega=omega,
        transient=20,
        periods=1,
        samples_per_period=n,
        rtol=1e-12,
        atol=1e-14,
        initial_state=y0,
    )
    delta = ds.delta.values / sys.scale_length
    c1 = 2 * np.fft.rfft(delta)[1] / n  # uniform samples: the harmonic exactly
    assert abs(c1) == pytest.approx(abs(dhat), rel=1e-8)
    assert ds.attrs["disengagement_ratio"] == 0.0


def test_three_and_four_dof_forms_give_the_same_delta(paper):
    kw = dict(omega=0.8, transient=0, periods=40, samples_per_period=16, rtol=1e-11, atol=1e-13)
    d3 = gd.simulate(paper, **kw)
    d4 = gd.simulate(paper.with_(form="4dof"), **kw)
    assert d3.attrs["contact_loss_count"] > 0  # through impacts, with friction and DTVMS
    np.testing.assert_allclose(d4.delta.values, d3.delta.values, rtol=0, atol=1e-7 * paper.scale_length)


@pytest.mark.parametrize("damping", ["contact", "always"])
@pytest.mark.parametrize("omega", [0.8, 0.97])
def test_work_balance_on_the_paper_preset(paper, omega, damping):
    ds = gd.simulate(
        paper.with_(mesh_damping=damping),
        omega=omega,
        transient=100,
        periods=20,
        samples_per_period=0,
        rtol=1e-11,
        atol=1e-13,
        energy=True,
    )
    a = ds.attrs
    net = (
        a["work_load"]
        + a["work_te"]
        + a["work_parametric"]
        - a["work_bearing"]
        - a["work_mesh"]
        - a["work_friction"]
    )
    dissipation = a["work_bearing"] + a["work_mesh"] + abs(a["work_friction"])
    assert a["disengagement_ratio"] > 0  # through separated flights
    assert abs(net - a["work_energy_change"]) <= 1e-6 * dissipation


@pytest.mark.parametrize("damping", ["contact", "always"])
def test_mesh_damping_in_separation(paper, damping):
    """Separated, the mesh force is the damping force c_m δ̇ with mesh_damping = "always" (0 with
    "contact"), and it produces no friction torque (friction acts in contact only)."""
    system = paper.with_(mesh_damping=damping)
    ds = gd.simulate(system, omega=0.97, transient=100, periods=10, samples_per_period=64)
    gap = ds.contact_state.values == options.MODES.index("separated")
    assert gap.sum() > 100
    c_m = 2 * system.mesh_damping_ratio * math.sqrt(system.mean_stiffness * system.equivalent_mass)
    expect = c_m * ds.delta_dot.values[gap] if damping == "always" else 0.0
    np.testing.assert_allclose(ds.mesh_force.values[gap], expect, rtol=1e-12, atol=0)
    for torque in (ds.friction_torque_pinion, ds.friction_torque_gear):
        assert np.all(torque.values[gap] == 0)


def test_mesh_damping_names_are_the_cores():
    from geardyn import _core
    from geardyn.model.system import MeshDamping

    assert typing.get_args(MeshDamping) == tuple(_core.MESH_DAMPING_MODES)


def test_core_refuses_an_unknown_mesh_damping_mode(paper):
    from geardyn import _core
    from geardyn.model.system import FORM_CORE

    params = {**paper.dimensionless(), "mesh_damping_mode": "sometimes"}
    with pytest.raises(gd.GeardynError, match="mesh_damping_mode.*sometimes"):
        _core.Model(params, paper.mesh_spec(), FORM_CORE[paper.form])


def test_dataset_contents(paper):
    ds = gd.simulate(paper, omega=0.97, transient=50, periods=30, samples_per_period=32)
    assert ds.sizes["time"] == 30 * 32 and ds.sizes["strobe"] == 30
    for v in (
        "delta",
        "delta_dot",
        "y1",
        "y2",
        "y1_dot",
        "y2_dot",
        "mesh_force",
        "friction_torque_pinion",
        "contact_state",
    ):
        assert v in ds, v
        assert "units" in ds[v].attrs or v == "contact_state", v
    # docs/model.md §4.8: contact_state 0 drive, 1 separated, 2 back
    assert ds.contact_state.attrs["flag_meanings"].split() == ["drive", "separated", "back"]
    kinds = ds.event_kind.values
    assert (kinds == 0).sum() == ds.attrs["contact_loss_count"]
    assert ds.attrs["drive_side_ratio"] + ds.attrs["disengagement_ratio"] + ds.attrs[
        "back_side_ratio"
    ] == pytest.approx(1.0, abs=1e-12)
    sep = ds.contact_state.values == 1
    assert np.all(ds.mesh_force.values[sep] == 0)
    # the sampled separated fraction estimates the exact ratio
    assert sep.mean() == pytest.approx(ds.attrs["disengagement_ratio"], abs=0.05)
    assert ds.attrs["rpm"] == pytest.approx(float(paper.rpm(0.97)))
    assert ds.attrs["solver_steps"] > 0 and ds.attrs["wall_time_s"] > 0


def test_rpm_and_omega_are_the_same_speed(paper):
    rpm = float(paper.rpm(0.97))
    a = gd.simulate(paper, rpm=rpm, transient=5, periods=5, samples_per_period=8)
    b = gd.simulate(paper, omega=0.97, transient=5, periods=5, samples_per_period=8)
    np.testing.assert_allclose(a.delta.values, b.delta.values, rtol=1e-9)


def test_fttvms_and_dtvms_share_the_scale(paper):
    f = paper.with_(stiffness="fttvms")
    assert f.natural_frequency == paper.natural_frequency
    spec = f.mesh_spec()
    assert spec["kind"] == "fourier" and spec["a0"] == pytest.approx(1.0, rel=1e-9)


def test_paper_table2_coefficients_can_drive_the_model(paper):
    """Table 2 as printed (w = 18.9585, not z1) drives the mesh force: at every sample in
    contact F = k(θ) g + c_m δ̇ with k(θ) = a0 + Σ a_i cos(i w θ) + b_i sin(i w θ) summed here
    from the data file at the pinion angle θ = 2π n1/60 · t of the requested speed, g = δ ∓ b,
    c_m = 2ζ sqrt(a0 m_e) (the scale of a Fourier model is its a0) with m_e from the inertias
    and base radii; separated, F = 0. Both sides evaluate the same series in double precision:
    the phases i w θ reach ~3e3 rad, so they agree to ~1e-13 of the largest force; 1e-10 leaves
    room for the time coordinate's round-off. Summed with w = z1 instead, the series misses by
    37 % of the largest force."""
    w, a, b = paper_table2()
    assert len(a) == 9 and w != paper.pair.pinion.z
    sys = paper.with_(stiffness="fourier", fourier_coefficients={"a0": a[0], "a": a[1:], "b": b[1:], "w": w})
    rpm = 16000.0
    ds = gd.simulate(sys, rpm=rpm, transient=20, periods=40, samples_per_period=64)
    theta = 2 * math.pi * rpm / 60 * ds.time.values
    order = np.arange(1, len(a))[:, None]
    k = a[0] + (a[1:, None] * np.cos(order * w * theta) + b[1:, None] * np.sin(order * w * theta)).sum(0)
    pair = sys.pair
    rb1, rb2 = (0.5 * pair.module * g.z * math.cos(pair.pressure_angle) for g in (pair.pinion, pair.gear))
    m_e = 1.0 / (rb1**2 / sys.inertia_pinion + rb2**2 / sys.inertia_gear)
    c_m = 2 * sys.mesh_damping_ratio * math.sqrt(a[0] * m_e)
    state, delta, bl = ds.contact_state.values, ds.delta.values, sys.half_backlash
    gap = np.where(state == 0, delta - bl, delta + bl)
    expect = np.where(state == 1, 0.0, k * gap + c_m * ds.delta_dot.values)
    assert (state == 0).sum() > 100 and (state == 1).sum() > 100  # in contact and separated
    force = ds.mesh_force.values
    np.testing.assert_allclose(force, expect, rtol=0, atol=1e-10 * np.abs(force).max())


def test_gil_is_released(paper):
    counter = [0]
    done = threading.Event()

    def run():
        gd.simulate(paper, omega=0.97, transient=3000, periods=1, samples_per_period=0)
        done.set()

    th = threading.Thread(target=run)
    th.start()
    t0 = time.perf_counter()
    while not done.is_set():
        counter[0] += 1
    th.join()
    assert time.perf_counter() - t0 > 0.02 and counter[0] > 1000


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        ({"omega": 0.0}, ValueError, "omega"),
        ({"omega": float("nan")}, ValueError, "omega"),
        ({"omega": -1}, ValueError, "omega"),
        ({"omega": 1.0, "rpm": 1000}, ValueError, "exactly one"),
        ({"omega": 1.0, "periods": 0}, ValueError, "periods"),
        ({"omega": 1.0, "method": "euler"}, ValueError, "method"),
        ({"omega": 1.0, "rtol": 0.5}, ValueError, "rtol"),
        ({"omega": 1.0, "initial_state": [0.0] * 5}, ValueError, "initial_state"),
        ({"omega": 1.0, "initial_state": [math.nan] * 6}, ValueError, "initial_state"),
    ],
)
def test_bad_simulation_input_refused(paper, kwargs, exc, match):
    with pytest.raises(exc, match=match):
        gd.simulate(paper, **kwargs)


@pytest.mark.parametrize(
    "field, value",
    [
        ("mass_pinion", -1.0),
        ("mass_gear", float("nan")),
        ("bearing_stiffness_gear", 0.0),
        ("half_backlash", -1e-5),
        ("mesh_damping_ratio", -0.1),
        ("mu", 0.7),
        ("stiffness", "splines"),
        ("mesh_damping", "sometimes"),
    ],
)
def test_bad_system_parameters_refused(paper, field, value):
    with pytest.raises(ValueError, match=field):
        paper.with_(**{field: value})


def test_inconsistent_stiffness_data_refused(paper):
    with pytest.raises(ValueError, match="fourier_coefficients"):
        paper.with_(
            stiffness="fttvms", fourier_coefficients={"a0": 5e8, "a": [1.0, 2.0], "b": [1.0], "w": 19}
        )
    with pytest.raises(gd.GeardynError, match="piece 1 starts"):
        gd._core.Model(
            paper.dimensionless(),
            {
                "kind": "piecewise",
                "scale": 1.0,
                "pairs": {"pieces": [(0.0, 0.5, -1.0, [1.0]), (0.6, 1.6, 1.0, [1.0])], "contact_ratio": 1.6},
            },
            gd._core.Form.bearing3,
        )
    with pytest.raises(gd.GeardynError, match="missing field"):
        gd._core.Model({"mass_ratio": [1, 1]}, paper.mesh_spec(), gd._core.Form.bearing3)
    # a misspelt parameter or mesh key is refused, never ignored
    with pytest.raises(gd.GeardynError, match="params.loads: unknown key"):
        gd._core.Model({**paper.dimensionless(), "loads": 1.0}, paper.mesh_spec(), gd._core.Form.bearing3)
    with pytest.raises(gd.GeardynError, match="mesh.scal: unknown key"):
        gd._core.Model(paper.dimensionless(), {**paper.mesh_spec(), "scal": 1.0}, gd._core.Form.bearing3)


def test_forced_failure_reports_time_state_and_kind(paper):
    message = r"integration failed \(step_budget\) at t = .*; largest state component .* \(index \d+ of \d+\)"
    with pytest.raises(gd.IntegrationError, match=message) as e:
        gd.simulate(paper, omega=0.97, transient=10, periods=10, max_steps_per_period=20)
    assert e.value.kind == "step_budget"
    assert len(str(e.value)) < 200  # the largest component, not the whole state, in one line


def test_sampled_delta_is_the_state_minus_te_everywhere(paper):
    """δ reported at every sample (period starts included) equals x + y1 − y2 − e(t) from the
    sampled state and the analytic transmission error (regression: the sample at each period
    start used the previous period's last interval, its TE table extrapolated to u = 0)."""
    ds = gd.simulate(paper, omega=0.97, transient=0, periods=4, samples_per_period=16)
    ((order, amp, phase),) = paper.dimensionless()["te"]
    omega_h = 0.97 * paper.natural_frequency
    e = amp * paper.scale_length * np.cos(order * omega_h * ds.time.values + phase)
    expected = ds.x + ds.y1 - ds.y2 - e
    np.testing.assert_allclose(ds.delta.values, expected, rtol=0, atol=1e-12 * paper.scale_length)


def test_the_options_contract_is_typed_with_one_default_each(paper):
    """A misspelt option is an error (not silently ignored), a dict is not an option object,
    and every default has one source, the core's option classes."""
    from geardyn import _core

    with pytest.raises(TypeError, match="periodz"):
        _core.Run(periodz=50)
    with pytest.raises(TypeError):
        paper.core.simulate(0.9, paper.static_state().tolist(), {"periods": 5})
    with pytest.raises(gd.GeardynError, match=r"method.*dop853.*dopri5.*rk4-events.*rk4.*rk5"):
        _core.Solver(method="rk5")
    from geardyn.engine.options import DEFAULT_METHOD, METHODS

    assert DEFAULT_METHOD == _core.Solver().method == "dop853" and DEFAULT_METHOD in METHODS
    assert gd.simulate(paper, omega=0.9, transient=0, periods=2).attrs["method"] == DEFAULT_METHOD
    ds = gd.simulate(paper, omega=0.9, transient=0, periods=2, method="rk4")
    assert ds.attrs["steps_per_period"] == _core.Solver().steps_per_period == 256
    solver = _core.Solver(rtol=1e-9)
    assert solver.atol == pytest.approx(1e-11)  # atol = 1e-2·rtol unless given
    import pickle

    assert pickle.loads(pickle.dumps(solver)) == solver
    sweep = _core.Sweep(run=_core.Run(solver=solver, periods=8))
    assert sweep.classify.period_tol == pytest.approx(1e-6)  # Classify.for_rtol(rtol)
    assert pickle.loads(pickle.dumps(sweep)).as_dict()["run"].as_dict()["periods"] == 8
    assert gd._core.EVENT_KINDS == ["contact_loss", "drive_impact", "back_impact", "back_release"]


@pytest.mark.parametrize("omega", [0.8, 0.95])
def test_the_adaptive_methods_agree_to_their_tolerance(paper, omega):
    """DOP853 (the default) and DOPRI5 are independent methods: on the preset, through every
    contact event of 20 periods from the static state, each at rtol 1e-11 matches the other at
    rtol 1e-12 to 1e-8 of max |δ| (errors grow ~1e3× in 20 periods at Ω = 0.95), and at rtol 1e-8
    DOP853 is as accurate as DOPRI5 (within 3×) with at most 60 % of its RHS evaluations."""
    run = dict(omega=omega, transient=0, periods=20, samples_per_period=32, record_events=False)

    def delta(method, rtol):
        ds = gd.simulate(paper, method=method, rtol=rtol, atol=rtol * 1e-2, **run)
        return ds.delta.values, ds.attrs["solver_rhs_evals"]

    ref853, ref5 = delta("dop853", 1e-12)[0], delta("dopri5", 1e-12)[0]
    scale = np.max(np.abs(ref853))
    assert np.max(np.abs(delta("dop853", 1e-11)[0] - ref5)) < 1e-8 * scale
    assert np.max(np.abs(delta("dopri5", 1e-11)[0] - ref853)) < 1e-8 * scale
    (d8, n8), (d5, n5) = delta("dop853", 1e-8), delta("dopri5", 1e-8)
    e8, e5 = np.max(np.abs(d8 - ref5)), np.max(np.abs(d5 - ref5))
    assert e8 < 3 * e5 and n8 < 0.6 * n5, (e8 / scale, e5 / scale, n8, n5)
