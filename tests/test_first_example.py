"""The first examples a user runs (docs/getting-started.md): `geardyn response --omega 0.95` and
the default `geardyn disengagement` on the chen2026 preset report the motion that shooting and
Floquet multipliers (`geardyn orbit`) find stable there, and their headline ratios are the
settled orbit's, not a mixture with the chaotic transient the start from rest goes through."""

import json
import subprocess
import sys

import numpy as np
import pytest

import geardyn as gd
from geardyn.io.datasets import read_netcdf

OMEGA = 0.95


def _geardyn(*args) -> dict:
    r = subprocess.run([sys.executable, "-m", "geardyn", *args, "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def stable_orbit(preset: str, out) -> dict:
    """The P-1 orbit at Ω = 0.95 by shooting (the CLI), and one period run from its state: the
    orbit's own disengagement ratio and stroboscopic δ, with no transient at all."""
    s = _geardyn("orbit", "--preset", preset, "--omega", str(OMEGA), "--out", str(out))
    assert s["stable"] and max(s["multipliers_abs"]) < 1
    system = gd.GearBearingSystem.from_preset(preset)
    one = gd.simulate(
        system, omega=OMEGA, transient=0, periods=1, initial_state=s["state"], samples_per_period=0
    )
    return {"disengagement_ratio": one.attrs["disengagement_ratio"], "delta": float(one.strobe_delta[0])}


@pytest.fixture(scope="module")
def orbit(tmp_path_factory):
    return stable_orbit("chen2026", tmp_path_factory.mktemp("orbit"))


def test_the_first_response_is_the_stable_orbit(orbit, tmp_path):
    s = _geardyn("response", "--omega", str(OMEGA), "--out", str(tmp_path))
    assert s["motion"] == "P-1" and s["settled"] == "settled"
    strobe = read_netcdf(tmp_path / "response.nc").strobe_delta.values
    np.testing.assert_allclose(strobe, orbit["delta"], rtol=1e-6)  # every section point on the orbit
    assert s["disengagement_ratio"] == pytest.approx(orbit["disengagement_ratio"], abs=1e-6)


def test_the_default_disengagement_is_the_settled_orbits(orbit, tmp_path):
    s = _geardyn("disengagement", "--out", str(tmp_path))
    assert s["motion"] == "P-1" and s["settled"] == "settled"
    # the headline over the settled part, the whole record's value beside it: both the orbit's here
    assert s["disengagement_ratio"] == pytest.approx(orbit["disengagement_ratio"], abs=1e-6)
    assert s["disengagement_ratio_whole_record"] == pytest.approx(orbit["disengagement_ratio"], abs=1e-6)
    assert s["settled_part_periods"] >= s["periods"] // 2 - 64  # the second half's batches
    written = json.loads((tmp_path / "disengagement.json").read_text())
    assert written["disengagement_ratio"] == s["disengagement_ratio"]


def test_the_headline_ratio_leaves_a_transient_in_the_record_out(tmp_path):
    """On chen2026-chord, from rest with no transient the record starts in the chaotic wandering
    (1869 periods at Ω = 0.95) and ends on the orbit: the headline (second half) is the orbit's,
    the whole record's value is not. (chen2026 settles from rest within a few hundred periods.)"""
    orbit = stable_orbit("chen2026-chord", tmp_path)
    system = gd.GearBearingSystem.from_preset("chen2026-chord")
    ds = gd.simulate(system, omega=OMEGA, transient=0, periods=8000, samples_per_period=0)
    a = ds.attrs
    assert a["settled"] == "not settled"  # the first half's batches disagree with the second's
    assert a["disengagement_ratio"] == pytest.approx(orbit["disengagement_ratio"], abs=1e-6)
    assert a["disengagement_ratio_whole_record"] > orbit["disengagement_ratio"] + 0.05
