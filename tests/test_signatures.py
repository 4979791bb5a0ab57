"""Condition indicators and shaft-order spectra (geardyn.analysis.signatures) against closed forms, on
deterministic signals (no random noise)."""

import math

import numpy as np
import pytest

from geardyn.analysis import signatures as sg

Z = 19  # mesh order of the synthetic signals (the chen2026 pinion)
N = Z * 32  # samples per revolution
REVS = 4


def angle(revolutions: int = 1, n: int = N) -> np.ndarray:
    return 2 * np.pi * np.arange(revolutions * n) / n


def mesh_signal(theta: np.ndarray) -> np.ndarray:
    """Two mesh harmonics and two lines that are neither regular nor sidebands (orders 5, 11)."""
    lines = 0.01 * (np.cos(5 * theta) + np.cos(11 * theta + 1))
    return np.cos(Z * theta) + 0.3 * np.cos(2 * Z * theta + 0.4) + lines


#: The Fourier coefficients c_k of a once-per-revolution dip of the mesh amplitude (a Fejér
#: kernel: non-negative, concentrated at the damaged tooth's angle).
DIP = 0.2 * (1 - np.arange(1, 8) / 8)
DIP_ANGLE = 1.3


def damaged_signal(theta: np.ndarray) -> np.ndarray:
    """The mesh signal with its first harmonic modulated once per revolution: cos(zθ)(1 − m(θ))
    with m = Σ c_k cos k(θ − θ0), so that its sidebands z ± k have amplitudes c_k / 2 exactly."""
    m = sum(c * np.cos(k * (theta - DIP_ANGLE)) for k, c in enumerate(DIP, 1))
    return mesh_signal(theta) - np.cos(Z * theta) * m


def test_sine_rms_crest_factor_and_kurtosis():
    x = 3.0 * np.sin(angle() * 7 + 0.25 * np.pi)
    assert sg.rms(x) == pytest.approx(3 / math.sqrt(2), rel=1e-14)
    assert sg.crest_factor(x) == pytest.approx(math.sqrt(2), rel=1e-14)
    assert sg.kurtosis(x) == pytest.approx(1.5, rel=1e-13)


def test_square_wave_and_constant():
    x = np.where(np.arange(100) % 2, 2.0, -2.0)
    assert (sg.kurtosis(x), sg.crest_factor(x), sg.rms(x)) == pytest.approx((1.0, 1.0, 2.0))
    assert math.isnan(sg.kurtosis(np.full(10, 4.0))) and math.isnan(sg.crest_factor(np.zeros(10)))


def test_kurtosis_of_two_lines():
    """x = cos a + cos b: mean x⁴ = 2·3/8 + 6·1/4 = 9/4, mean x² = 1."""
    theta = angle()
    assert sg.kurtosis(np.cos(5 * theta) + np.cos(11 * theta + 1)) == pytest.approx(2.25, rel=1e-13)


def test_order_spectrum_is_exact_on_whole_revolutions():
    theta = angle(REVS)
    x = 0.7 + 2.0 * np.cos(3 * theta + 1) + 0.5 * np.sin(Z * theta) + 1e-3 * np.cos(1.5 * theta)
    for window in sg.WINDOWS:
        orders, amp = sg.order_spectrum(x, REVS, window)
        assert orders[1] == pytest.approx(1 / REVS) and orders[-1] == pytest.approx(N / 2)
        expected = np.zeros_like(amp)
        expected[[0, 3 * REVS, Z * REVS]] = 0.7, 2.0, 0.5
        expected[int(1.5 * REVS)] = 1e-3
        if window == "hann":  # each line spreads onto its neighbour bins, at half amplitude
            for k, a in ((3 * REVS, 2.0), (Z * REVS, 0.5), (int(1.5 * REVS), 1e-3)):
                expected[[k - 1, k + 1]] = a / 2
        np.testing.assert_allclose(amp, expected, atol=1e-12)


def test_record_integer_orders_equal_the_revolution_average():
    x = damaged_signal(angle(REVS)) + 0.05 * np.cos(0.5 * angle(REVS))  # a non-synchronous line
    _, amp = sg.order_spectrum(x, REVS)
    _, avg = sg.order_spectrum(sg.revolution_average(x, REVS))
    np.testing.assert_allclose(amp[::REVS], avg, atol=1e-13)


def test_hann_needs_two_revolutions_and_refusals():
    x = mesh_signal(angle())
    with pytest.raises(ValueError, match="Hann"):
        sg.order_spectrum(x, 1, "hann")
    with pytest.raises(ValueError, match="window"):
        sg.order_spectrum(x, 1, "flattop")
    with pytest.raises(ValueError, match="whole revolutions"):
        sg.order_spectrum(x[:-1], 2)
    with pytest.raises(ValueError, match="whole revolutions"):
        sg.revolution_average(x[:-1], 2)
    with pytest.raises(ValueError, match="mesh order 400"):
        sg.fm0(x, 400)
    with pytest.raises(ValueError, match="sidebands = 10"):
        sg.sideband_ratio(x, Z, sidebands=10)
    with pytest.raises(ValueError, match="finite"):
        sg.rms([1.0, math.nan])


def test_fm0_of_pure_mesh_harmonics():
    """a1 cos u + a2 cos 2u (a2 > a1/4): max a1 + a2 at u = 0, min −a1²/(8 a2) − a2 where
    cos u = −a1/(4 a2); FM0 = peak-to-peak / (a1 + a2). One harmonic: FM0 = 2."""
    a1, a2 = 1.0, 0.5  # the minimum at cos u = −1/2, u = 2π/3: a sample (48 per mesh period)
    theta = 2 * np.pi * np.arange(Z * 48) / (Z * 48)
    x = a1 * np.cos(Z * theta) + a2 * np.cos(2 * Z * theta)
    assert sg.fm0(x, Z) == pytest.approx((a1 + 2 * a2 + a1**2 / (8 * a2)) / (a1 + a2), rel=1e-13)
    assert sg.fm0(5 * np.cos(Z * angle()) + 1, Z) == pytest.approx(2.0, rel=1e-14)  # the mean is no harmonic
    assert sg.fm0(np.cos(Z * angle()), Z) == pytest.approx(2.0, rel=1e-14)


def test_residual_and_difference_remove_the_regular_orders():
    theta = angle()
    x = 1 + np.cos(theta) + damaged_signal(theta) + 0.2 * np.cos(3 * Z * theta)
    r = sg.residual_signal(x, Z)
    d = sg.difference_signal(x, Z)
    m = sum(c * np.cos(k * (theta - DIP_ANGLE)) for k, c in enumerate(DIP, 1))
    side = -np.cos(Z * theta) * m  # the sidebands: z ± k, amplitude c_k / 2
    first = -DIP[0] / 2 * (np.cos((Z + 1) * theta - DIP_ANGLE) + np.cos((Z - 1) * theta + DIP_ANGLE))
    broadband = 0.01 * (np.cos(5 * theta) + np.cos(11 * theta + 1))
    np.testing.assert_allclose(r, side + broadband, atol=1e-13)
    np.testing.assert_allclose(d, side - first + broadband, atol=1e-13)
    assert np.abs(sg.residual_signal(x, Z, shaft_harmonics=0) - r).max() == pytest.approx(1.0, rel=1e-12)


def test_damage_gives_sidebands_and_raises_fm4():
    healthy, damaged = mesh_signal(angle()), damaged_signal(angle())
    orders, amp = sg.order_spectrum(damaged)
    for k, c in enumerate(DIP, 1):
        assert amp[Z - k] == pytest.approx(c / 2, rel=1e-12) and amp[Z + k] == pytest.approx(c / 2, rel=1e-12)
    assert sg.order_spectrum(healthy)[1][[Z - 1, Z + 1]] == pytest.approx([0, 0], abs=1e-14)
    assert sg.fm4(healthy, Z) == pytest.approx(2.25, rel=1e-12)  # the two lines 5 and 11 alone
    assert sg.fm4(damaged, Z) > 2 * sg.fm4(healthy, Z)
    b = sg.SIDEBANDS
    ratio = np.sum(DIP[:b] ** 2 / 2) / (1 + 0.3**2)  # 2 (c_k/2)² per k over a1² + a2²
    assert sg.sideband_ratio(damaged, Z) == pytest.approx(ratio, rel=1e-12)
    assert sg.sideband_ratio(healthy, Z) == pytest.approx(0, abs=1e-28)


def test_fm4_undefined_without_a_difference_signal():
    assert math.isnan(sg.fm4(np.cos(Z * angle()) + np.cos(angle()), Z))
    assert np.isnan(sg.na4([np.cos(Z * angle())], Z)).all()


def test_na4_over_a_run():
    """One record: the kurtosis of its residual. Then the residual doubled: NA4 = N Σ (2r)⁴ /
    [(v + 4v)/2]² = 16/6.25 of the kurtosis; a zero residual first counts in the mean variance."""
    healthy, damaged = mesh_signal(angle()), damaged_signal(angle())
    k = sg.kurtosis(sg.residual_signal(damaged, Z))
    twice = damaged + sg.residual_signal(damaged, Z)
    np.testing.assert_allclose(sg.na4([damaged, twice], Z), [k, 16 / 6.25 * k], rtol=1e-12)
    pure = np.cos(Z * angle())
    trend = sg.na4([pure, damaged], Z)
    assert math.isnan(trend[0]) and trend[1] == pytest.approx(4 * k, rel=1e-12)
    assert sg.na4([healthy], Z)[0] == pytest.approx(sg.kurtosis(sg.residual_signal(healthy, Z)))


@pytest.mark.parametrize("scale", [1e-7, 3.5e4, -2.0])
def test_indicators_do_not_change_with_the_scale(scale):
    x = damaged_signal(angle()) + 0.4
    same = {
        "kurtosis": sg.kurtosis,
        "crest_factor": sg.crest_factor,
        "fm0": lambda v: sg.fm0(v, Z),
        "fm4": lambda v: sg.fm4(v, Z),
        "na4": lambda v: sg.na4([v, 2 * v], Z)[-1],
        "sideband_ratio": lambda v: sg.sideband_ratio(v, Z),
    }
    for name, f in same.items():
        assert f(scale * x) == pytest.approx(f(x), rel=1e-12), name
    assert sg.rms(scale * x) == pytest.approx(abs(scale) * sg.rms(x), rel=1e-14)


# -- the signatures of a response -------------------------------------------------------------
def healthy_at(damaged, samples_per_period: int = 64):
    """The chen2026 pair's healthy P-1 response at Ω = 0.9 (of `damaged` without its damage)."""
    import geardyn as gd

    system = damaged.with_(damage=[])
    z1 = system.pair.pinion.z
    run = {"transient": 20 * z1, "periods": 2 * z1, "samples_per_period": samples_per_period}
    ds = gd.simulate(system, omega=0.9, signal=True, **run)
    assert ds.attrs["motion"] == "P-1"
    return system, ds


@pytest.fixture(scope="module")
def healthy():
    import geardyn as gd

    return healthy_at(gd.GearBearingSystem.from_preset("chen2026-chord"))


def test_healthy_response_has_mesh_harmonics_only(healthy):
    system, ds = healthy
    z1 = system.pair.pinion.z
    r = sg.of_response(system, ds)
    assert (r.attrs["revolutions"], r.sizes["angle"], r.attrs["mesh_order"]) == (2, 64 * z1, z1)
    assert float(r.dte_rms) == pytest.approx(ds.attrs["dte_rms_m"], rel=1e-6)  # the exact one
    assert r.dte_rms.attrs["units"] == "m" and r.acceleration_gear_rms.attrs["units"] == "m/s²"
    for name in sg.SIGNALS:
        amp, orders = r[f"{name}_spectrum"].values, r.order.values
        mesh = np.isclose(np.mod(orders, z1), 0) & (orders > 0)
        assert amp[~mesh][1:].max() < 1e-9 * amp[mesh].max(), name  # mesh-periodic: round-off
        assert math.isnan(r[f"{name}_fm4"]) and math.isnan(r[f"{name}_na4"])
        assert float(r[f"{name}_sideband_ratio"]) < 1e-18
        assert r[f"{name}_fm0"].attrs["units"] == "1"


def test_bearing_accelerations_are_the_derivative_of_the_velocities():
    """Integrated over the record (trapezoids) they give the recorded velocity changes; on a
    smooth stiffness (fttvms) to O(h²), while the DTVMS's jumps would smear a differentiation."""
    import geardyn as gd

    system = gd.GearBearingSystem.from_preset("chen2026-chord", stiffness="fttvms")
    ds = gd.simulate(
        system, omega=0.9, transient=100, periods=19, samples_per_period=256, rtol=1e-11, atol=1e-13
    )
    t = ds.time.values
    for name, v in sg.bearing_accelerations(system, ds).items():
        velocity = ds[{"acceleration_pinion": "y1_dot", "acceleration_gear": "y2_dot"}[name]].values
        integral = np.concatenate([[0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
        assert np.abs(integral - (velocity - velocity[0])).max() < 2e-4 * np.ptp(velocity), name


def test_response_signatures_need_whole_revolutions(healthy):
    import geardyn as gd

    system, _ = healthy
    ds = gd.simulate(system, omega=0.9, transient=100, periods=20, samples_per_period=8)
    with pytest.raises(ValueError, match=r"whole pinion revolutions \(a multiple of 19 mesh periods"):
        sg.of_response(system, ds)
    with pytest.raises(ValueError, match="multiple of 48"):
        sg.of_response(system, ds, shaft="gear")
    with pytest.raises(ValueError, match="shaft must be"):
        sg.of_response(system, ds, shaft="wheel")


def test_torsional_response_has_the_dte_alone():
    import geardyn as gd

    system = gd.GearBearingSystem.from_preset("ks1991")
    z1 = system.pair.pinion.z
    ds = gd.simulate(system, omega=1.2, transient=200 * z1, periods=z1, samples_per_period=16)
    r = sg.of_response(system, ds)
    assert [v for v in r.data_vars if v.endswith("_rms")] == ["dte_rms"]
    with pytest.raises(ValueError, match="rigid bearings"):
        sg.bearing_accelerations(system, ds)


@pytest.fixture(scope="module")
def cracked():
    """A 1 mm root crack on pinion tooth 0: the mesh repeats once per pinion revolution."""
    import geardyn as gd

    system = gd.GearBearingSystem.from_preset("chen2026-chord").with_(
        damage=[gd.Crack(gear="pinion", tooth=0, depth=1e-3)]
    )
    z1 = system.pair.pinion.z
    assert system.revolution_period == z1
    run = {"omega": 0.9, "periods": 8 * z1, "samples_per_period": 32}
    return system, [gd.simulate(system, transient=40 * z1 + shift, **run) for shift in (0, 5)]


def test_a_cracked_tooth_gives_sidebands_at_the_shaft_orders(cracked, healthy):
    system, (ds, _) = cracked
    assert ds.attrs["motion"] == "P-1 (revolution)" and ds.attrs["settled"] == "settled"
    z1 = system.pair.pinion.z
    r, h = sg.of_response(system, ds), sg.of_response(*healthy)
    for name in sg.SIGNALS:
        amp = r[f"{name}_spectrum"]
        side = amp.sel(order=[z1 + k for k in (-3, -2, -1, 1, 2, 3)]).values
        assert np.all(side > 1e-4 * float(amp.sel(order=z1))), name  # measured: 3e-3 … 4e-3 (DTE)
        between = amp.values[np.mod(amp.order.values, 1) != 0]
        assert between.max() < 1e-9 * amp.values.max(), name  # revolution-periodic: whole orders only
        assert float(r[f"{name}_fm4"]) > 3 and math.isnan(h[f"{name}_fm4"])
        assert float(r[f"{name}_sideband_ratio"]) > 1e6 * float(h[f"{name}_sideband_ratio"])
    with pytest.raises(ValueError, match="same number of samples"):  # 64 samples per period, not 32
        sg.of_response(system, ds, [h])
    first = sg.of_response(*healthy_at(system, samples_per_period=32))
    run = sg.of_response(system, ds, [first])  # NA4 over the run healthy → cracked
    assert float(run.dte_na4) == pytest.approx(4 * float(r.dte_na4), rel=1e-9)  # healthy residual: 0


def test_the_revolution_average_starts_at_the_shaft_angle_zero(cracked):
    """Recorded from 5 mesh periods later, the average over the pinion angle is the same: angle 0
    is where tooth 0 enters contact, whatever the record's start."""
    system, (a, b) = cracked
    ra, rb = sg.of_response(system, a), sg.of_response(system, b)
    for name in sg.SIGNALS:
        x, y = ra[f"{name}_average"].values, rb[f"{name}_average"].values
        assert np.abs(x - y).max() < 1e-9 * np.ptp(x), name
        assert np.abs(x - np.roll(y, 5 * 32)).max() > 1e-3 * np.ptp(x)  # it is not mesh-periodic


def test_gear_damage_is_seen_in_gear_orders():
    import geardyn as gd

    system = gd.GearBearingSystem.from_preset("chen2026-chord").with_(
        damage=[gd.Crack(gear="gear", tooth=0, depth=1e-3)]
    )
    z2 = system.pair.gear.z
    ds = gd.simulate(system, omega=0.9, transient=10 * z2, periods=8 * z2, samples_per_period=8)
    r = sg.of_response(system, ds, shaft="gear")
    assert (r.attrs["mesh_order"], r.attrs["revolutions"], r.sizes["angle"]) == (z2, 8, 8 * z2)
    amp = r.dte_spectrum
    assert float(amp.sel(order=z2 - 1)) > 1e-4 * float(amp.sel(order=z2))
    with pytest.raises(ValueError, match="multiple of 912"):  # pinion turns of the whole hunting period
        sg.of_response(system, ds)
