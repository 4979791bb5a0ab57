"""geardyn calibrate: deterministic for a seed and budget, resumable; the preset holds its objective."""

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
    once = path.read_text()
    cal.write_preset(path, result)
    assert path.read_text() == once  # rewriting is idempotent (no growing blank lines)
    written = tomllib.loads(once)
    system = gd.GearBearingSystem.from_config(written)
    expect = cal.apply(base, result["best"]["params"])
    for k in ("load_torque", "te", "mesh_damping_ratio", "inertia_pinion", "inertia_gear"):
        assert getattr(system, k) == getattr(expect, k), k
    assert written["calibration"]["evaluations"] == SMALL.budget


@pytest.mark.slow
def test_the_preset_reproduces_its_calibration_objective(base):
    """The preset's calibrated values, re-evaluated with the current core, give the objective the
    calibration recorded. The periodic parts are fixed by the integration tolerance (1e-3); the
    mean disengagement over the chaotic range moves with round-off (observed 0.0068 between two
    builds of the core), hence 0.02 there and in J. (Re-running the search itself need not land on
    the same point: its path depends on the last bits of every objective; docs/calibration.md.)"""
    c = tomllib.loads(preset_path("chen2026").read_text())["calibration"]
    settings = cal.Settings(
        seed=c["seed"],
        budget=c["budget"],
        initial=c["initial"],
        points=c["points"],
        transient=c["transient"],
        record=c["record"],
        rtol=c["rtol"],
    )
    got = cal.objective(base, settings)
    assert got["sequence_score"] == pytest.approx(c["sequence_score"], abs=1e-6)
    assert got["d_p1"] == pytest.approx(c["d_p1"], abs=1e-3)
    assert got["d_p2"] == pytest.approx(c["d_p2"], abs=1e-3)
    assert got["d_chaos"] == pytest.approx(c["d_chaos"], abs=0.02)
    assert got["objective"] == pytest.approx(c["objective"], abs=0.02)
