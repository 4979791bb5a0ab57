"""geardyn calibrate: deterministic for a seed and budget, resumable, and its result is the preset."""

import json
import tomllib

import pytest

import geardyn as gd
from geardyn import calibrate as cal
from geardyn.config import preset_path

SMALL = cal.Settings(seed=7, budget=6, initial=4, points=11, transient=60, record=24)


@pytest.fixture(scope="module")
def base():
    return gd.GearBearingSystem.from_preset("chen2026")


def test_deterministic_and_resumable(base, tmp_path):
    a = cal.calibrate(base, SMALL, threads=1)
    b = cal.calibrate(base, SMALL, log=tmp_path / "log.jsonl", threads=2)
    assert a["best"] == b["best"]
    # interrupt: keep only the first 3 evaluations, then resume
    lines = (tmp_path / "log.jsonl").read_text().splitlines()
    (tmp_path / "log.jsonl").write_text("\n".join(lines[:3]) + "\n")
    c = cal.calibrate(base, SMALL, log=tmp_path / "log.jsonl", threads=1)
    assert c["best"] == a["best"] and c["evaluations"] == SMALL.budget


def test_write_preset_round_trips(base, tmp_path):
    result = cal.calibrate(base, SMALL, threads=2)
    path = tmp_path / "p.toml"
    path.write_text(preset_path("chen2026").read_text())
    cal.write_preset(path, result)
    written = tomllib.loads(path.read_text())
    system = gd.GearBearingSystem.from_config(written)
    expect = cal.apply(base, result["best"]["params"])
    for k in ("load_torque", "te", "mesh_damping_ratio", "inertia_pinion", "inertia_gear"):
        assert getattr(system, k) == getattr(expect, k), k
    assert written["calibration"]["evaluations"] == SMALL.budget


@pytest.mark.slow
def test_the_preset_holds_the_calibration_result(base, tmp_path):
    """Re-run the documented calibration (seed and budget of the preset): same best point."""
    preset = tomllib.loads(preset_path("chen2026").read_text())
    c = preset["calibration"]
    settings = cal.Settings(
        seed=c["seed"],
        budget=c["budget"],
        initial=c["initial"],
        points=c["points"],
        transient=c["transient"],
        record=c["record"],
        rtol=c["rtol"],
    )
    result = cal.calibrate(base, settings, log=tmp_path / "log.jsonl")
    best = result["best"]
    assert best["objective"] == pytest.approx(c["objective"], abs=1e-6)
    system = gd.GearBearingSystem.from_config(preset)
    expect = cal.apply(base, best["params"])
    for k in ("load_torque", "mesh_damping_ratio", "inertia_pinion", "inertia_gear"):
        assert getattr(system, k) == pytest.approx(getattr(expect, k), rel=1e-12), k
    json.dumps(result, default=float)
