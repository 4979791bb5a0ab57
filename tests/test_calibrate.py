"""geardyn calibrate: deterministic for a seed and budget, resumable; the preset holds its objective."""

import json
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import geardyn as gd
from geardyn.config import preset_path
from geardyn.studies import calibrate as cal

sys.path.insert(0, str(Path(__file__).parent))
import bearing_reference  # noqa: E402
from bearing_reference import Bearing3Reference, paper_table2  # noqa: E402
from ks1991_reference import periodic_orbit  # noqa: E402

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
@pytest.mark.parametrize("preset", ["chen2026", "chen2026-chord", "chen2026-paper-stiffness"])
def test_each_calibrated_preset_reproduces_its_objective(preset):
    """A calibrated preset's values, re-evaluated with the current core, give the objective its
    [calibration] records (`route_objective` or the sweep `objective`, by its method).
    Route: the located bifurcations to 1e-5 in Ω (6 digits recorded, located to 1e-6), P-1 / P-2
    disengagement to 1e-3; the chaotic mean moves with round-off (observed 0.0068 between two
    builds of the core), hence 0.02 there and 0.4 in J (0.02 / 0.05). Sweep: the periodic parts
    are fixed by the integration tolerance (1e-3), the chaotic mean to 0.02 as above, and so J.
    (Re-running the search itself need not land on the same point: its path depends on the last
    bits of every objective; docs/calibration.md.)"""
    base = gd.GearBearingSystem.from_preset(preset)
    c = tomllib.loads(preset_path(preset).read_text())["calibration"]
    if c["method"] == "route":
        # (a record written before --bounds and --fold has them unset: the search had their defaults)
        settings = cal.route_settings_of(c)
        got = cal.route_objective(base, settings)
        for name in settings.targets():  # the fold too, where it was scored
            recorded, now = c.get(f"omega_{name}"), got[f"omega_{name}"]
            assert (recorded is None) == (now is None), name
            if now is not None:
                assert now == pytest.approx(recorded, abs=1e-5), name
        j_tol = 0.4
    else:
        record = cal.CalibrationRecord(**c)
        got = cal.objective(base, cal.Settings(**{k: getattr(record, k) for k in cal.Settings.model_fields}))
        assert got["sequence_score"] == pytest.approx(c["sequence_score"], abs=1e-6)
        j_tol = 0.02
    assert got["d_p1"] == pytest.approx(c["d_p1"], abs=1e-3)
    assert got["d_p2"] == pytest.approx(c["d_p2"], abs=1e-3)
    assert got["d_chaos"] == pytest.approx(c["d_chaos"], abs=0.02)
    assert got["objective"] == pytest.approx(c["objective"], abs=j_tol)


# -- the route objective (continuation) and its search ------------------------------------------
#: A paper-stiffness candidate whose P-1 orbit doubles at Ω ≈ 0.956 and undoubles at ≈ 0.970 (found
#: by the route search's first generations): a cheap case with bifurcations to locate.
DOUBLING = {
    "load_torque": 7.21434,
    "te_amplitude": 6.60619e-6,
    "te_ratio2": 0.0377116,
    "te_phase2": 0.927617,
    "mesh_damping_ratio": 0.125967,
    "inertia_pinion": 2.19634e-4,
    "inertia_gear": 4.87857e-3,
}
TINY_ROUTE = cal.RouteSettings(seed=3, budget=14, popsize=1, transient=20, record=8)


@pytest.fixture(scope="module")
def paper_base():
    return gd.GearBearingSystem.from_preset("chen2026-paper-stiffness")


def test_a_failing_candidate_scores_a_finite_penalty(paper_base, monkeypatch):
    """Every failure of the core inside the route ends a branch; the objective stays finite and
    counts every bifurcation as missing."""
    from geardyn.analysis import route

    def broken(*args, **kwargs):
        raise gd.IntegrationError("step budget exhausted")

    monkeypatch.setattr(route, "flow", broken)
    got = cal.route_objective(cal.apply(paper_base, DOUBLING), TINY_ROUTE)
    assert np.isfinite(got["objective"])
    assert all(got[f"omega_{k}"] is None for k in cal.ROUTE_TARGETS)
    missing = cal.route_terms(dict.fromkeys(cal.ROUTE_TARGETS), {})
    assert {k: got["terms"][k] for k in missing} == missing
    assert got["branches"][0]["ended"].startswith("no orbit to start from")


def series_candidate() -> dict:
    """The DOUBLING candidate on the paper's stiffness as its Table 2 prints it, the series read
    from the data file with w = z1, and without friction: an SI config that an independent
    reference (tests/bearing_reference.py) can be built from as well as geardyn. (The preset's
    pair table is Table 2 inverted by geardyn, and friction needs geardyn's load shares.)"""
    w, a, b = paper_table2()
    config = tomllib.loads(preset_path("chen2026-paper-stiffness").read_text())
    config["stiffness"]["mu"] = 0.0
    system = config["system"]
    del system["pair_table"]
    amplitude = DOUBLING["te_amplitude"]
    system.update(
        stiffness="fourier",
        fourier_coefficients={"a0": float(a[0]), "a": a[1:].tolist(), "b": b[1:].tolist(), "w": "z1"},
        te=[  # A cos(Ωτ) + r₂A cos(2Ωτ + ψ₂)
            {"order": 1, "amplitude": amplitude, "phase": 0.0},
            {"order": 2, "amplitude": DOUBLING["te_ratio2"] * amplitude, "phase": DOUBLING["te_phase2"]},
        ],
        **{k: DOUBLING[k] for k in ("load_torque", "mesh_damping_ratio", "inertia_pinion", "inertia_gear")},
    )
    return config


def test_route_points_are_located_inside_the_range():
    """The first doubling of the P-1 branch, located by the route to `tol`, is where the P-1
    orbit of an independent reference built from the same SI values (tests/bearing_reference.py,
    at the same pinion speed) has a real multiplier −1: above −1 at 2 tol before the route's
    point, below it at 2 tol after, and the root of that multiplier + 1 by the secant through
    the two (μ is linear in Ω to ~1e-12 over 4e-6: dμ/dΩ ≈ −8.5, μ″ small) within tol of it.
    The reference's multipliers (central differences of its period map at rtol 1e-12) are good
    to ~1e-8, 1e-9 in Ω: the test measures the route's own accuracy. Every located point lies in
    [0.95, 1.0]."""
    from geardyn.analysis.route import follow

    config = series_candidate()
    system = gd.GearBearingSystem.from_config(config)
    got = cal.route_objective(system, TINY_ROUTE)
    lo, hi = cal.ROUTE_RANGE
    points = [p for b in got["branches"] for p in b["points"]]
    assert points and all(lo <= p["omega"] <= hi for p in points)
    pd, tol = got["omega_pd_p1"], TINY_ROUTE.tol
    assert lo < pd < hi
    ref = bearing_reference.from_config(config)
    # a start near the branch: geardyn's orbit just before, in SI, in the reference's units
    x = follow(system, 1, lo, cal._start_state(system, lo, TINY_ROUTE), pd - 1e-3).orbits[-1].state
    si = x * system.scale_length * np.repeat([1.0, system.natural_frequency], 3)
    guess = si / (system.half_backlash * np.repeat([1.0, ref.natural_frequency], 3))
    least = {}
    for w in (pd - 2 * tol, pd + 2 * tol):
        orbit = periodic_orbit(
            ref, ref.omega(float(system.rpm(w))), guess, reference=Bearing3Reference, central=True
        )
        mu = orbit.multipliers
        least[w] = float(np.min(mu[np.abs(mu.imag) < 1e-9].real))
        guess = orbit.state
    (w0, m0), (w1, m1) = least.items()
    assert m0 > -1 > m1, least
    assert abs(w0 + (-1 - m0) * (w1 - w0) / (m1 - m0) - pd) <= tol


def test_route_search_is_deterministic_and_resumes(paper_base, tmp_path):
    log = tmp_path / "log.jsonl"
    a = cal.search_route(paper_base, TINY_ROUTE, log=log, threads=1)
    b = cal.search_route(paper_base, TINY_ROUTE, threads=2)
    assert a["best"]["x"] == b["best"]["x"] and a["best"]["objective"] == b["best"]["objective"]
    assert a["evaluations"] == 14 and len(log.read_text().splitlines()) == 14
    # interrupted after 5 evaluations: the rerun replays them and computes the other 9
    log.write_text("\n".join(log.read_text().splitlines()[:5]) + "\n")
    c = cal.search_route(paper_base, TINY_ROUTE, log=log, threads=1)
    assert c["best"]["x"] == a["best"]["x"] and c["evaluations"] == 14
    assert len(log.read_text().splitlines()) == 14


def test_route_search_on_a_cluster_equals_the_local_one(paper_base, tmp_path):
    """The candidates of each generation on a 2-process LocalCluster: the same evaluations, the
    same best and the same log as on threads (each objective is a pure function of its
    candidate)."""
    import logging

    distributed = pytest.importorskip("distributed")
    local = cal.search_route(paper_base, TINY_ROUTE, log=tmp_path / "local.jsonl", threads=1)
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=logging.ERROR
    )
    with cluster, distributed.Client(cluster) as client:
        remote = cal.search_route(paper_base, TINY_ROUTE, log=tmp_path / "cluster.jsonl", client=client)
    assert (
        remote["best"]["x"] == local["best"]["x"]
        and remote["best"]["objective"] == local["best"]["objective"]
    )
    assert remote["evaluations"] == local["evaluations"]
    lines = {name: (tmp_path / name).read_text().splitlines() for name in ("local.jsonl", "cluster.jsonl")}
    strip = [{k: v for k, v in json.loads(line).items() if k != "seconds"} for line in lines["local.jsonl"]]
    got = [{k: v for k, v in json.loads(line).items() if k != "seconds"} for line in lines["cluster.jsonl"]]
    assert got == strip


def test_inertia_bounds_hold_every_blank(paper_base):
    """From a solid disc to the root circle up to a ring at the tip circle plus the shaft: the
    solid disc at the pitch circle (geardyn's default) lies inside."""
    for gear, mass in (("pinion", paper_base.mass_pinion), ("gear", paper_base.mass_gear)):
        lo, hi = cal.inertia_bounds(paper_base, gear)
        tooth = paper_base.pair.tooth(gear)
        assert lo == pytest.approx(0.5 * mass * tooth.root_radius**2)
        assert mass * tooth.tip_radius**2 < hi < 1.2 * mass * tooth.tip_radius**2
        assert lo < 0.5 * mass * tooth.pitch_radius**2 < hi


def test_write_preset_of_a_route_result(paper_base, tmp_path):
    """A route result writes its two-harmonic TE as the te list (replacing te_amplitude), both
    inertias, and a [calibration] record of method route that the schema accepts."""
    params = dict(DOUBLING)
    best = {"params": params, **cal.route_objective(cal.apply(paper_base, params), TINY_ROUTE)}
    result = {"best": best, "evaluations": 14, "settings": TINY_ROUTE.model_dump(), "method": "route"}
    path = tmp_path / "p.toml"
    path.write_text(preset_path("chen2026-paper-stiffness").read_text())
    cal.write_preset(path, result)
    cal.write_preset(path, result)
    written = tomllib.loads(path.read_text())
    assert "te_amplitude" not in written["system"]
    system = gd.GearBearingSystem.from_config(written)
    expect = cal.apply(paper_base, params)
    for k in ("load_torque", "te", "mesh_damping_ratio", "inertia_pinion", "inertia_gear"):
        assert getattr(system, k) == getattr(expect, k), k
    c = written["calibration"]
    assert c["method"] == "route" and c["popsize"] == 1 and "sequence_score" not in c
    assert c["omega_pd_p1"] == pytest.approx(best["omega_pd_p1"], abs=1e-6)  # 6 digits
    assert set(c["calibrated"]) == {
        "load_torque",
        "te",
        "mesh_damping_ratio",
        "inertia_pinion",
        "inertia_gear",
    }


def test_the_backlash_is_redundant_with_the_load_and_the_te_even_with_back_contact(paper_base):
    """Why b is not an unknown of the search: (b, T1, e) and (2b, 2T1, 2e) give the same
    dimensionless response bit for bit, here with back impacts in every record."""
    from geardyn.engine.simulate import simulate

    a = paper_base.with_(load_torque=20.0, te_amplitude=15e-6, mesh_damping_ratio=0.03)
    b = a.with_(half_backlash=2 * a.half_backlash, load_torque=40.0, te_amplitude=30e-6)
    kw = dict(omega=0.985, transient=200, periods=50, samples_per_period=16, lyapunov_periods=0)
    ra, rb = simulate(a, **kw), simulate(b, **kw)
    assert ra.attrs["back_impact_count"] > 0
    np.testing.assert_array_equal(ra.delta.values / a.half_backlash, rb.delta.values / b.half_backlash)


def test_a_stable_branch_that_folds_jumps_and_goes_on(paper_base):
    """Where the stable P-1 orbit folds, the motion jumps (as in an up sweep) to another stable
    P-1 orbit, which the branch follows on to the end of the range."""
    from geardyn.analysis.route import JUMP_OFFSET, follow

    params = {
        "load_torque": 53.0487,
        "te_amplitude": 1.71247e-06,
        "te_ratio2": 0.356846,
        "te_phase2": 0.822837,
        "mesh_damping_ratio": 0.0334104,
        "inertia_pinion": 8.27786e-05,
        "inertia_gear": 0.0037189,
    }
    system = cal.apply(paper_base, params)
    branch = follow(system, 1, 0.95, cal._start_state(system, 0.95, TINY_ROUTE), 1.0)
    kinds = [p.kind for p in branch.points]
    assert kinds == ["fold", "jump"] and branch.ended == "reached Ω = 1"
    fold = branch.points[0].omega
    after = [o for o in branch.orbits if o.omega > fold]
    assert after[0].omega == pytest.approx(fold + JUMP_OFFSET) and all(o.stable for o in after)
    before = next(o for o in reversed(branch.orbits) if o.omega <= fold)
    assert np.max(np.abs(after[0].state - before.state)) > 0.01  # another orbit, not the same one


# -- geardyn calibrate through the real executable ------------------------------------------------
#: A tiny route search on the paper's stiffness whose best candidate has a P-2 branch with no orbit
#: (its Ω values are not numbers): 2 × 7 = 14 evaluations, one generation of differential evolution.
TINY_CLI = ["--preset", "chen2026-paper-stiffness", "--seed", "3", "--budget", "6", "--popsize", "2"]
GENERATION = 2 * len(cal.route_unknowns(gd.GearBearingSystem.from_preset("chen2026-paper-stiffness")))


def calibrate_cli(*args, threads: int = 1):
    return subprocess.run(
        [sys.executable, "-m", "geardyn", "calibrate", *args, "--threads", str(threads)],
        capture_output=True,
        text=True,
        timeout=600,
    )


def strict_json(path: Path):
    def refuse(constant):
        raise ValueError(f"{path.name} holds {constant}: not strict JSON")

    return json.loads(path.read_text(), parse_constant=refuse)


@pytest.fixture(scope="module")
def tiny_search(tmp_path_factory):
    out = tmp_path_factory.mktemp("calibrate") / "out"
    r = calibrate_cli(*TINY_CLI, "--out", str(out))
    assert r.returncode == 0, r.stderr
    return out, r


def test_calibrate_writes_strict_json_and_reads_its_worst_term_honestly(tiny_search):
    out, r = tiny_search
    best = strict_json(out / "best.json")  # its P-2 branch without orbits has no Ω: null, never NaN
    assert any(b["start"] is None for b in best["best"]["branches"])
    for line in (out / "evaluations.jsonl").read_text().splitlines():
        json.loads(line, parse_constant=lambda c: pytest.fail(f"evaluations.jsonl holds {c}"))
    worst = best["best"]["terms"][best["best"]["worst_term"]]
    assert worst > 1  # this candidate misses its worst point by more than the tolerance
    line = next(x for x in r.stdout.splitlines() if "worst term" in x)
    assert "within" not in line and "outside its tolerance" in line
    assert best["warnings"] == []  # the paper's pair


def test_calibrate_says_its_budget_runs_whole_generations(tiny_search):
    out, r = tiny_search
    assert f"after {GENERATION} evaluations" in r.stdout
    assert "--budget 6: differential evolution evaluates whole generations" in r.stdout
    assert len((out / "evaluations.jsonl").read_text().splitlines()) == GENERATION


def test_calibrate_gives_the_same_j_across_runs_and_threads(tiny_search, tmp_path):
    out, _ = tiny_search
    r = calibrate_cli(*TINY_CLI, "--out", str(tmp_path / "again"), threads=2)
    assert r.returncode == 0, r.stderr
    first = strict_json(out / "best.json")["best"]
    again = strict_json(tmp_path / "again" / "best.json")["best"]
    assert (again["objective"], again["x"]) == (first["objective"], first["x"])  # bit for bit


def interrupted_copy(tiny_search, where: Path, keep: int = 3) -> Path:
    """The tiny search's --out as an interrupted run leaves it: its first `keep` evaluations in
    the log, the result of the finished run before it beside them."""
    import shutil

    out = where / "out"
    shutil.copytree(tiny_search[0], out)
    log = out / "evaluations.jsonl"
    log.write_text("".join(line + "\n" for line in log.read_text().splitlines()[:keep]))
    return out


def test_calibrate_refuses_the_interrupted_log_of_another_search(tiny_search, tmp_path):
    """A new seed, or another config, into an --out with an interrupted search: refused (exit 2)
    before any evaluation, naming what differs and the remedies, the log untouched. Replaying
    another config's log would give that config's J as this one's."""
    out = interrupted_copy(tiny_search, tmp_path)
    log = (out / "evaluations.jsonl").read_text()
    other_seed = [*TINY_CLI[:3], "4", *TINY_CLI[4:]]
    other_config = ["--preset", "chen2026", *TINY_CLI[2:]]
    for args, why in ((other_seed, "seed 3 there, 4 here"), (other_config, "another config")):
        for resume in ([], ["--resume"]):
            r = calibrate_cli(*args, *resume, "--out", str(out))
            assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
            assert why in r.stderr and "--overwrite" in r.stderr and "another --out" in r.stderr, r.stderr
            assert (out / "evaluations.jsonl").read_text() == log


def test_calibrate_reruns_by_the_rule_of_every_subcommand(tiny_search, tmp_path):
    """As a sweep's checkpoint or a map's store: an interrupted search's log is refused without
    --resume or --overwrite (never silently continued, never lost), continued with --resume (the
    result of the uninterrupted search), discarded with --overwrite; a finished search's log is
    replaced by a new search, another seed's too, never appended to."""
    first = strict_json(tiny_search[0] / "best.json")["best"]
    out = interrupted_copy(tiny_search, tmp_path / "a")
    log = out / "evaluations.jsonl"
    kept = log.read_text()
    r = calibrate_cli(*TINY_CLI, "--out", str(out))
    assert r.returncode == 2 and "--resume" in r.stderr and "--overwrite" in r.stderr, r.stderr
    assert log.read_text() == kept
    r = calibrate_cli(*TINY_CLI, "--resume", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert log.read_text().startswith(kept) and len(log.read_text().splitlines()) == GENERATION
    assert strict_json(out / "best.json")["best"]["objective"] == first["objective"]
    out = interrupted_copy(tiny_search, tmp_path / "b")
    r = calibrate_cli(*TINY_CLI, "--overwrite", "--json", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert len(out.joinpath("evaluations.jsonl").read_text().splitlines()) == GENERATION
    other_seed = [*TINY_CLI[:3], "4", *TINY_CLI[4:]]
    r = calibrate_cli(*other_seed, "--out", str(out))  # into a finished search: replaced
    assert r.returncode == 0, r.stderr
    records = [json.loads(line) for line in out.joinpath("evaluations.jsonl").read_text().splitlines()]
    assert len(records) == GENERATION and len({rec["search"] for rec in records}) == 1


def test_calibrate_warns_that_another_pair_is_held_to_the_papers_targets(tmp_path):
    r = calibrate_cli("--preset", "ks1991", "--budget", "1", "--popsize", "1", "--out", str(tmp_path / "ks"))
    assert r.returncode == 0, r.stderr
    assert "warning: config 'ks1991' is not the paper's pair" in r.stderr
    (warning,) = strict_json(tmp_path / "ks" / "best.json")["warnings"]
    assert "targets are the paper's" in warning


def test_calibrate_on_a_local_cluster_from_the_command_line(tmp_path):
    cmd = [sys.executable, "-m", "geardyn", "calibrate", "--budget", "1", "--popsize", "1", "--json"]
    local = subprocess.run(
        [*cmd, "--threads", "1", "--out", str(tmp_path / "a")], capture_output=True, text=True
    )
    cluster = subprocess.run(
        [*cmd, "--workers", "2", "--out", str(tmp_path / "b")], capture_output=True, text=True
    )
    assert local.returncode == 0 and cluster.returncode == 0, cluster.stderr
    a, b = json.loads(local.stdout), json.loads(cluster.stdout)
    assert a["best"]["x"] == b["best"]["x"] and a["best"]["objective"] == b["best"]["objective"]
    sweep = subprocess.run(
        [*cmd, "--objective", "sweep", "--workers", "2", "--out", str(tmp_path / "c")],
        capture_output=True,
        text=True,
    )
    assert sweep.returncode == 2 and "route objective" in sweep.stderr and not (tmp_path / "c").exists()
