"""The planetary set's linear model (docs/model.md §8) against what the theory of the field says
of it and against an independent assembly:

* Lin & Parker (1999): with identical, equally spaced planets every mode is rotational (6, simple),
  translational (6 pairs) or a planet mode (3 of multiplicity N − 3), for N = 3 … 6;
* the stiffness matrix is the Hessian of the potential energy written out here from the
  deflections of docs/model.md §8, in code of its own (to 1e-12 of its largest entry);
* the kinematics: with no torsional support two zero modes (a differential) whose span holds the
  whole set turning as one body, and with the ring held the zero mode is the carrier turning
  z_s / (z_s + z_r) as fast as the sun (Willis), both to 1e-9 — a check of every sign of the
  deflections;
* unequally spaced planets break the degeneracies (so the counts can fail)."""

import collections
import math
import re

import numpy as np
import pytest
import scipy.linalg

import geardyn as gd

BODIES = dict(
    module=0.002,
    sun_mass=0.4,
    ring_mass=2.4,
    carrier_mass=1.6,
    planet_mass=0.66,
    sun_inertia=2.5e-4,
    ring_inertia=2.0e-2,
    carrier_inertia=7e-3,
    planet_inertia=5.5e-4,
    sun_planet_stiffness=5e8,
    ring_planet_stiffness=6e8,
    planet_bearing_stiffness=1e8,
    sun_bearing_stiffness=1e8,
    ring_bearing_stiffness=2e8,
    carrier_bearing_stiffness=1.5e8,
    ring_torsional_stiffness=1e9,
    carrier_torsional_stiffness=2e6,
    sun_torsional_stiffness=1e5,
)
#: (z_s, z_p, z_r, N): each set can be assembled with N equally spaced planets ((z_s + z_r)/N whole).
SETS = [(21, 30, 81, 3), (20, 30, 80, 4), (20, 30, 80, 5), (21, 30, 81, 6)]


def planetary(zs, zp, zr, n, **kw):
    return gd.PlanetarySet(sun_teeth=zs, planet_teeth=zp, ring_teeth=zr, planets=n, **{**BODIES, **kw})


@pytest.mark.parametrize("zs, zp, zr, n", SETS)
def test_the_modes_fall_in_lin_and_parkers_three_classes(zs, zp, zr, n):
    modes = planetary(zs, zp, zr, n).modes()
    counts = collections.Counter(zip(modes["kind"], modes["multiplicity"]))
    expected = {("rotational", 1): 6, ("translational", 2): 12}
    if n >= 4:
        expected[("planet", n - 3)] = 3 * (n - 3)
    assert counts == expected
    assert len(modes["kind"]) == 3 * n + 9


def _energy(s: gd.PlanetarySet, q: np.ndarray) -> float:
    """The potential energy written from docs/model.md §8, body by body."""
    a = s.pressure_angle
    (xc, yc, uc), (xr, yr, ur), (xs, ys, us) = q[0:3], q[3:6], q[6:9]
    e = 0.0
    for n in range(s.planets):
        psi = 2 * math.pi * n / s.planets
        zeta, eta, un = q[9 + 3 * n : 12 + 3 * n]
        d_sun = -xs * math.sin(psi - a) + ys * math.cos(psi - a)
        d_sun += -zeta * math.sin(a) - eta * math.cos(a) + us + un
        d_ring = -xr * math.sin(psi + a) + yr * math.cos(psi + a)
        d_ring += zeta * math.sin(a) - eta * math.cos(a) + ur - un
        d_radial = xc * math.cos(psi) + yc * math.sin(psi) - zeta
        d_tangential = -xc * math.sin(psi) + yc * math.cos(psi) + uc - eta
        e += s.sun_planet_stiffness * d_sun**2 + s.ring_planet_stiffness * d_ring**2
        e += s.planet_bearing_stiffness * (d_radial**2 + d_tangential**2)
    radius = {"carrier": s.module * (s.sun_teeth + s.planet_teeth) / 2}
    for body, z in (("ring", s.ring_teeth), ("sun", s.sun_teeth)):
        radius[body] = s.module * z * math.cos(a) / 2
    for body, (x, y, u) in zip(("carrier", "ring", "sun"), (q[0:3], q[3:6], q[6:9])):
        e += getattr(s, f"{body}_bearing_stiffness") * (x**2 + y**2)
        e += getattr(s, f"{body}_torsional_stiffness") / radius[body] ** 2 * u**2
    return 0.5 * e


@pytest.mark.parametrize("zs, zp, zr, n", SETS[1:3])
def test_the_stiffness_matrix_is_the_hessian_of_the_energy(zs, zp, zr, n):
    """K_ij = E(e_i + e_j) − E(e_i) − E(e_j) for a quadratic energy (exact up to round-off), and
    the frequencies of the generalised eigenproblem K φ = ω² M φ (scipy) to 1e-9."""
    s = planetary(zs, zp, zr, n)
    size = 9 + 3 * n
    unit = np.eye(size)
    single = [_energy(s, unit[i]) for i in range(size)]
    hessian = np.array(
        [[_energy(s, unit[i] + unit[j]) - single[i] - single[j] for j in range(size)] for i in range(size)]
    )
    k = s.stiffness_matrix()
    np.testing.assert_allclose(k, hessian, rtol=0, atol=1e-12 * np.abs(hessian).max())
    omega2 = scipy.linalg.eigh(hessian, s.mass_matrix(), eigvals_only=True)
    np.testing.assert_allclose(
        s.modes()["frequency_Hz"], np.sqrt(np.maximum(omega2, 0)) / (2 * math.pi), rtol=1e-9
    )


def test_without_torsional_supports_the_set_turns_freely_as_a_differential():
    """Sun, ring and carrier all free: two zero modes (a differential's two degrees of freedom,
    one Willis constraint among three rotations), and the whole set turning as one body lies in
    their span (M-orthogonal projection 1 to 1e-9)."""
    free = dict(ring_torsional_stiffness=0.0, carrier_torsional_stiffness=0.0, sun_torsional_stiffness=0.0)
    s = planetary(20, 30, 80, 4, **free)
    modes, m = s.modes(), s.mass_matrix()
    zero = modes["shapes"][:, [j for j, kind in enumerate(modes["kind"]) if kind == "rigid"]]
    assert zero.shape[1] == 2
    theta = 1e-3  # every body turned by θ: u = r θ (the carrier's r: its pin radius), η_n = r_c θ
    r = {b: s.base_radius(b) for b in ("carrier", "ring", "sun", "planet")}
    rigid = np.zeros(len(m))
    for j, body in enumerate(("carrier", "ring", "sun")):
        rigid[3 * j + 2] = r[body] * theta
    for n in range(s.planets):
        rigid[9 + 3 * n + 1], rigid[9 + 3 * n + 2] = r["carrier"] * theta, r["planet"] * theta
    rigid /= np.sqrt(rigid @ m @ rigid)
    assert np.linalg.norm(zero.T @ m @ rigid) == pytest.approx(1.0, abs=1e-9)
    k = s.stiffness_matrix()
    assert np.abs(k @ rigid).max() < 1e-9 * np.abs(k).max() * np.abs(rigid).max()


def test_with_the_ring_held_the_carrier_turns_at_the_willis_ratio():
    """Ring held (its torsional support the only one): the zero mode keeps the ring still and
    turns the carrier by θ_c = θ_s z_s / (z_s + z_r), θ read from u = r θ."""
    zs, zp, zr = 20, 30, 80
    s = planetary(zs, zp, zr, 4, carrier_torsional_stiffness=0.0, sun_torsional_stiffness=0.0)
    modes = s.modes()
    (j,) = [j for j, kind in enumerate(modes["kind"]) if kind == "rigid"]
    shape = modes["shapes"][:, j]
    theta_s = shape[8] / s.base_radius("sun")
    theta_c = shape[2] / s.base_radius("carrier")
    assert abs(shape[5]) < 1e-9 * np.abs(shape).max()  # the ring stays
    assert theta_c / theta_s == pytest.approx(zs / (zs + zr), rel=1e-9)


def test_unequal_spacing_breaks_the_degeneracies():
    """Planets at 0, 35 and 68 of the 102 assembly steps (equal: 0, 34, 68): no pair is left."""
    step = 2 * math.pi / 102
    s = planetary(21, 30, 81, 3, planet_angles=[0.0, 35 * step, 68 * step])
    modes = s.modes()
    assert set(modes["multiplicity"]) == {1}
    assert "other" in modes["kind"]


@pytest.mark.parametrize(
    "change, message",
    [
        ({"ring_teeth": 82}, "ring_teeth = 82: standard gears need z_r = z_s + 2 z_p = 81"),
        ({"planets": 4}, "planet 2 at ψ = 90.0000° cannot mesh with sun and ring at once"),
        ({"planet_angles": [0.0, 1.0]}, "planet_angles has 2 angles for 3 planets"),
    ],
)
def test_a_set_that_cannot_be_built_is_refused(change, message):
    args = {"zs": 21, "zp": 30, "zr": 81, "n": 3}
    kw = {k: v for k, v in change.items() if k not in ("ring_teeth", "planets")}
    with pytest.raises(ValueError, match=re.escape(message)):
        zr, n = change.get("ring_teeth", args["zr"]), change.get("planets", args["n"])
        planetary(args["zs"], args["zp"], zr, n, **kw)


#: Central members held in place by stiff bearings, the ring and the carrier by torsional supports:
#: the hand calculation of the load sharing below takes the centres as fixed.
STIFF_CENTRES = dict(
    sun_bearing_stiffness=1e13,
    ring_bearing_stiffness=1e13,
    carrier_bearing_stiffness=1e13,
    sun_torsional_stiffness=0.0,
)


def test_equally_spaced_planets_share_the_load_exactly():
    s = planetary(20, 30, 80, 5, sun_torsional_stiffness=0.0)  # the sun carries only the input
    loads = s.static_loads(25.0)
    assert loads["load_sharing_factor"] == pytest.approx(1.0, abs=1e-12)
    share = 25.0 / s.base_radius("sun") / s.planets  # the sun's torque balance
    for n in range(s.planets):
        assert loads["forces"][f"sun-planet{n + 1}"] == pytest.approx(share, rel=1e-12)


@pytest.mark.parametrize("error", [-10e-6, 4e-6])
def test_a_pin_error_shifts_the_load_as_the_hand_calculation_says(error):
    """Centres fixed: each planet's torque balance makes its sun and ring forces equal (F_n), its
    radial balance keeps ζ_n = 0, and its tangential balance with the pin gives
    F_n = k_path (u_s + u_r − 2 cos α (u_c + e_n)), k_path = 1/(1/k_sp + 1/k_rp + 4 cos²α / k_p).
    The sun's torque balance fixes Σ F_n, so F_n = F̄ − 2 cos α k_path (e_n − ē): an error e on
    planet 1 moves it by −2 cos α k_path e (1 − 1/N) and the others by +2 cos α k_path e / N.
    To 1e-4 of the shift: the bearings are stiff (1e13 N/m), not rigid."""
    s = planetary(20, 30, 80, 4, **STIFF_CENTRES)
    errors = [error, 0.0, 0.0, 0.0]
    loads = s.static_loads(25.0, errors)
    a, n = s.pressure_angle, s.planets
    k_path = 1 / (
        1 / s.sun_planet_stiffness
        + 1 / s.ring_planet_stiffness
        + 4 * math.cos(a) ** 2 / s.planet_bearing_stiffness
    )
    mean = 25.0 / s.base_radius("sun") / n
    expected = [mean - 2 * math.cos(a) * k_path * (e - np.mean(errors)) for e in errors]
    for i, f in enumerate(expected):
        got = loads["forces"][f"sun-planet{i + 1}"]
        assert got == pytest.approx(f, abs=1e-4 * abs(f - mean)), i
        assert loads["forces"][f"ring-planet{i + 1}"] == pytest.approx(got, rel=1e-4)
    assert loads["load_sharing_factor"] == pytest.approx(max(expected) / mean, rel=1e-5)


def test_a_set_free_to_turn_cannot_carry_a_torque():
    s = planetary(20, 30, 80, 4, ring_torsional_stiffness=0.0, carrier_torsional_stiffness=0.0)
    with pytest.raises(ValueError, match="the set is free to turn"):
        s.static_loads(10.0)
    with pytest.raises(ValueError, match="pin_errors: give 4 finite values"):
        planetary(20, 30, 80, 4).static_loads(10.0, [1e-6])
