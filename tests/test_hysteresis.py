"""analysis.hysteresis_bands: where the up and down sweeps settle on different attractors (a
different class, or for periodic motion of one period a different set of section points)."""

import json

import numpy as np
import pytest
import xarray as xr

import geardyn as gd
from geardyn.analysis.intervals import SEPARATION_GAP, HysteresisBand, hysteresis_bands, same_section_set
from geardyn.analysis.sweep import bifurcation, motion_name

TOL = 1e-5
A, B = np.array([1.0, 0.5, -0.2]), np.array([0.7, 0.9, 0.1])  # two distinct P-1 fixed points


def sweep_dataset(omega, up, down, tol=TOL, separated=(0.0, 0.0)):
    """A bifurcation-like dataset: `up`, `down` are per value (motion code, section points);
    `separated`: the share of time separated of each direction (every value)."""
    n, rows = len(omega), max(len(p) for _, p in up + down)
    codes = np.zeros((2, n), dtype=np.int32)
    section = np.full((2, n, rows, 3), np.nan)
    for d, values in enumerate((up, down)):
        for i, (code, points) in enumerate(values):
            codes[d, i] = code
            section[d, i, : len(points)] = points
    names = np.vectorize(motion_name, otypes=[object])(codes).astype(str)
    ds = xr.Dataset(
        {
            "motion_code": (("direction", "omega"), codes),
            "motion": (("direction", "omega"), names),
            "section_state": (("direction", "omega", "sample", "state"), section),
            "disengagement_ratio": (("direction", "omega"), np.repeat(np.array(separated)[:, None], n, 1)),
        },
        coords={"direction": ["up", "down"], "omega": np.asarray(omega, dtype=float)},
    )
    ds.attrs.update(parameter="omega", parameters_json=json.dumps({"period_tol": tol}))
    return ds


def p1(point, rows=8):
    return (1, np.tile(point, (rows, 1)))


def p2(a, b, rows=8):
    return (2, np.array([a, b] * (rows // 2)))


def chaotic(seed, rows=8):
    return (-2, np.random.default_rng(seed).normal(size=(rows, 3)))


def test_a_known_band_of_each_kind():
    omega = np.linspace(0.90, 0.99, 10)
    up = [p1(A)] * 10
    down = [p1(A)] * 3 + [p2(A, B)] * 3 + [p1(A)] + [p1(B)] * 2 + [p1(A)]
    bands = hysteresis_bands(sweep_dataset(omega, up, down))
    assert bands == [
        HysteresisBand(omega[3], omega[5], 3, ("P-1",), ("P-2",)),  # the class differs
        HysteresisBand(omega[7], omega[8], 2, ("P-1",), ("P-1",)),  # P-1 both, another orbit
    ]


def test_both_directions_chaotic_is_no_band():
    omega = np.linspace(0.90, 0.99, 10)
    up = [chaotic(k) for k in range(10)]
    down = [chaotic(100 + k) for k in range(10)]  # other points, same class and time separated: one attractor
    assert hysteresis_bands(sweep_dataset(omega, up, down)) == []


def test_aperiodic_motions_apart_in_time_separated_and_in_points_are_a_band():
    """Both chaotic, one sweep's teeth separated 27 % of the time and the other's 70 %, their
    section points in other regions (two coexisting attractors, e.g. 1 against 2 impacts per
    period): a band. Either sign alone is one attractor's records: the shares within
    SEPARATION_GAP of each other, or the points drawn from one distribution."""
    omega = np.linspace(0.90, 0.93, 4)
    up = [chaotic(k, rows=100) for k in range(4)]
    same = [chaotic(100 + k, rows=100) for k in range(4)]
    apart = [(code, points + 2.0) for code, points in same]
    (band,) = hysteresis_bands(sweep_dataset(omega, up, apart, separated=(0.27, 0.70)))
    assert (band.start, band.end, band.up, band.down) == (0.90, 0.93, ("chaotic",), ("chaotic",))
    near = (0.75, 0.75 + 0.9 * SEPARATION_GAP)
    assert hysteresis_bands(sweep_dataset(omega, up, apart, separated=near)) == []
    assert hysteresis_bands(sweep_dataset(omega, up, same, separated=(0.27, 0.70))) == []


def test_unresolved_values_are_no_band():
    omega = np.linspace(0.90, 0.93, 4)
    up = [p1(A), (0, np.full((8, 3), np.nan)), p1(A), p1(A)]
    down = [p1(A), p1(B), (0, np.full((8, 3), np.nan)), p1(A)]
    assert hysteresis_bands(sweep_dataset(omega, up, down)) == []


def test_periodic_sets_are_compared_order_free_within_the_tolerance():
    omega = [0.9, 0.91, 0.92]
    shifted = B * (1 + 0.1 * TOL)  # inside the tolerance
    moved = B * (1 + 10 * TOL)  # outside it
    up = [p2(A, B), p2(A, B), p2(A, B)]
    down = [p2(B, A), p2(shifted, A), p2(moved, A)]  # other phase of the same orbit; …
    bands = hysteresis_bands(sweep_dataset(omega, up, down))
    assert [(b.start, b.end) for b in bands] == [(0.92, 0.92)]
    assert same_section_set(np.array([A, B]), np.array([B, A, B]), TOL)  # multiplicity does not matter
    assert not same_section_set(np.array([A, B]), np.array([A]), TOL)  # a point without partner


def test_tolerance_defaults_to_the_sweeps_own():
    omega = [0.9]
    ds = sweep_dataset(omega, [p1(A)], [p1(A * (1 + 10 * TOL))], tol=TOL)
    assert len(hysteresis_bands(ds)) == 1
    assert hysteresis_bands(ds, tol=100 * TOL) == []
    ds.attrs["parameters_json"] = json.dumps({"period_tol": 100 * TOL})
    assert hysteresis_bands(ds) == []


def test_a_real_p1_region_swept_both_ways_has_no_band():
    system = gd.GearBearingSystem.from_preset("chen2026-chord")
    ds = bifurcation(
        system, np.linspace(0.86, 0.89, 7), transient=500, record=48, direction="both", lyapunov_periods=0
    )
    assert set(ds.motion.values.ravel()) == {"P-1"}  # the same orbit reached from both sides
    assert hysteresis_bands(ds) == []


def test_one_direction_is_refused():
    ds = sweep_dataset([0.9], [p1(A)], [p1(A)]).sel(direction=["up"])
    with pytest.raises(ValueError, match="both directions"):
        hysteresis_bands(ds)
