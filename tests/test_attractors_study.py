"""Every attractor at named states (geardyn.studies.attractors): the attractors of a basin map at
each state with their ratios over a long record, the one closest to a printed ratio, and the
P-1 branch's fold located by continuation — against an independent reference: the fold of the
impacting P-1 branch of the ks1991 preset, found by the reference's own shooting and arclength
parametrisation (tests/ks1991_reference.py `fold`, scipy's DOP853 event by event).
"""

import sys
from pathlib import Path

import numpy as np
import pytest

import geardyn as gd
from geardyn.io.presets import load_config, preset_path
from geardyn.studies.attractors import attractors_by_state, closest, p1_branch

sys.path.insert(0, str(Path(__file__).parent))
from ks1991_reference import Reference, fold, follow, from_config, periodic_orbit  # noqa: E402


@pytest.fixture(scope="module")
def ks():
    return gd.GearBearingSystem.from_preset("ks1991")


def test_every_attractor_of_a_state_and_the_closest_to_a_printed_ratio(ks):
    rows = attractors_by_state(ks, {"jump band": 0.7, "below": 0.3}, resolution=10, periods=1000)
    at = [r for r in rows if r.state == "jump band"]
    assert [r.motion for r in at] == ["P-1", "P-1"] and all(r.periods == 1000 for r in at)
    assert sum(r.basin_fraction for r in at) == pytest.approx(1.0)
    picked = closest(rows, {"jump band": 0.5, "below": 0.0})
    assert picked["jump band"].disengagement_ratio == max(r.disengagement_ratio for r in at)
    assert picked["below"].state == "below"
    assert set(picked["jump band"].row()) >= {"basin_fraction", "disengagement_ratio", "dte_rms_m"}


def test_the_p1_branch_fold_is_the_independent_reference_fold(ks):
    branch = p1_branch(ks, (1.0, 0.4))
    folds = [p["omega"] for p in branch["bifurcations"] if p["kind"] == "fold"]
    assert branch["fold"] and len(folds) == 1
    # the reference: the impacting orbit the reference settles on from rest at Ω = 1, followed
    # down by its own shooting, and the extremum of Ω along the branch
    params = from_config(load_config(preset_path("ks1991")))
    y = np.array([1.0 + params.load + sum(params.te), 0.0])
    ref = Reference(params, 1.0)
    for _ in range(100):
        y = ref.period_map(y)[0]
    start = periodic_orbit(params, 1.0, y)
    high = [start, *follow(params, start, 1.0 - 0.01 * np.arange(1, 60), to_fold=True)]
    lower = fold(params, high[-1], high[-1].state[0] + 0.3, "min")
    # both locate the fold to ~1e-9 (geardyn: bisection to 1e-8 in Ω along the branch)
    assert folds[0] == pytest.approx(lower, abs=1e-7)
