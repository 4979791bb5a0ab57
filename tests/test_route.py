"""geardyn.analysis.route records what it could not do: a bifurcation whose bisection shooting could not
finish keeps the bracket it reached and why; a branch end is a fold only where the multiplier
nearest +1 approaches it as a turning point's does, and every end says where continuation failed,
over which bracket, with which multiplier; the calibration and the report carry both."""

import tomllib

import numpy as np
import pytest

import geardyn as gd
from geardyn.analysis import route
from geardyn.config import preset_path
from geardyn.studies import calibrate as cal
from tests.test_calibrate import DOUBLING, TINY_ROUTE

#: DOUBLING: a paper-stiffness candidate whose P-1 orbit doubles near Ω = 0.956 and folds near
#: 0.9769: a cheap branch with both.
TOL = TINY_ROUTE.tol


@pytest.fixture(scope="module")
def system():
    return cal.apply(gd.GearBearingSystem.from_preset("chen2026-paper-stiffness"), DOUBLING)


@pytest.fixture(scope="module")
def branch(system):
    """The P-1 branch from Ω = 0.95 up to its end, as the route follows it."""
    return route.follow(system, 1, 0.95, cal._start_state(system, 0.95, TINY_ROUTE), 1.0)


def _min_real(mu) -> float:
    return float(np.min(mu[np.abs(mu.imag) < 1e-9].real))


def _doubling_orbits(branch):
    """The two consecutive orbits of the branch between which its first doubling lies."""
    pd = next(p for p in branch.points if p.kind == "period_doubling")
    k = next(i for i, o in enumerate(branch.orbits) if o.omega > pd.omega)
    return branch.orbits[k - 1], branch.orbits[k]


def test_a_bisection_that_shooting_cannot_finish_keeps_its_bracket(system, branch, monkeypatch):
    """Shooting refused after 3 bisection steps: the point is not located, its bracket is the one
    reached, 1/2³ of the orbits' interval (closed form), and holds the doubling (a real multiplier
    through −1, found by shooting at the bracket's ends); the note names the Ω that failed, the
    width and the failure. Today's main returned the bracket's midpoint with nothing recorded."""
    a, b = _doubling_orbits(branch)
    full = route._locate(system, 1, a, b, "period_doubling", TOL, route.ROUTE_SOLVER)
    assert full.located and full.width <= TOL and full.note == ""
    for w, beyond in zip(full.bracket, (False, True), strict=True):
        mu = route.shoot(system, w, 1, a.state, route.ROUTE_SOLVER).multipliers
        assert (_min_real(mu) < -1) == beyond, w
    calls, real_shoot = [], route.shoot

    def failing(*args, **kwargs):
        calls.append(args[1])
        if len(calls) > 3:
            raise RuntimeError("shooting refused by the test")
        return real_shoot(*args, **kwargs)

    monkeypatch.setattr(route, "shoot", failing)
    p = route._locate(system, 1, a, b, "period_doubling", TOL, route.ROUTE_SOLVER)
    assert not p.located
    assert p.width == pytest.approx((b.omega - a.omega) / 2**3, rel=1e-9)
    assert p.bracket[0] <= full.omega <= p.bracket[1]
    assert p.omega == pytest.approx(0.5 * sum(p.bracket))
    assert f"shooting failed at Ω = {calls[-1]:.7f}" in p.note
    assert f"of width {p.width:.2e}" in p.note and "shooting refused by the test" in p.note
    s = p.summary()
    assert s["bracket"] == list(p.bracket) and s["located"] is False and s["note"] == p.note


def test_a_fold_is_where_the_multiplier_reaches_one_as_a_square_root(branch):
    """The branch's end is a turning point: the real multiplier nearest +1 goes to +1 as
    √(Ω_f − Ω). Through the two orbits before the last (the route uses the last two), 1.3e-4 from
    the end, (μ − 1)² extrapolates to the same Ω_f within the end's bracket; the end records the
    bracket (≤ tol), what failed beyond it and the multiplier."""
    end = branch.end_info
    assert end.reason == "fold" and branch.ended.startswith("fold in (")
    assert 0 < end.width <= TOL and end.failed_at == pytest.approx(end.omega + end.width)
    assert "no P-1 orbit found" in end.failure and 0.9 < end.multiplier < 1
    earlier = route.fold_extrapolation(branch.orbits[-3], branch.orbits[-2])
    assert branch.orbits[-1].omega - branch.orbits[-3].omega > 100 * TOL
    assert earlier == pytest.approx(end.fold_at, abs=2 * TOL)
    assert end.omega < end.fold_at <= end.omega + route.FOLD_REACH * end.width
    fold = next(p for p in branch.points if p.kind == "fold")
    assert fold.bracket == (end.omega, end.failed_at) and fold.note == branch.ended
    assert branch.summary()["end_info"] == end.summary()


def test_an_end_with_a_multiplier_near_one_that_is_not_a_fold_says_so(system, branch, monkeypatch):
    """Shooting refused from Ω = 0.97676 on, where the branch (the run above) still has orbits:
    that end cannot be a fold. The last orbit's multiplier nearest +1 is within 0.1 of it (today's
    main called such an end a fold); it does not extrapolate to +1 inside the bracket, so the end
    is "no orbit beyond", with the Ω that failed, the bracket, the failure and the multiplier."""
    cut = 0.97676
    assert branch.end > cut  # orbits exist beyond the cut: no fold there
    real_shoot = route.shoot

    def failing(system_, omega, *args, **kwargs):
        if omega > cut:
            raise RuntimeError("shooting refused by the test")
        return real_shoot(system_, omega, *args, **kwargs)

    monkeypatch.setattr(route, "shoot", failing)
    br = route.follow(system, 1, 0.95, cal._start_state(system, 0.95, TINY_ROUTE), 1.0)
    end = br.end_info
    assert end.reason == "no_orbit" and br.end <= cut
    assert abs(end.multiplier - 1) < 0.1
    assert not end.fold_at or end.fold_at - end.omega > route.FOLD_REACH * end.width
    assert end.failed_at > cut and 0 < end.width <= TOL
    assert br.ended.startswith(f"no orbit beyond Ω = {end.omega:.7f}: shooting failed at {end.failed_at:.7f}")
    assert "shooting refused by the test" in br.ended and f"{end.multiplier:.5f}" in br.ended
    assert "not a fold" in br.ended
    assert all(p.kind != "fold" for p in br.points)


def test_the_calibration_and_the_report_carry_the_brackets(system, tmp_path):
    """The route objective's result has each point's bracket and the notes of the imprecise ones;
    the preset's [calibration] record says that its P-8 doubling is known only to a 5e-4 bracket
    (shooting failed inside it), and the paper report's parameter table and the calibrate console
    repeat the notes and the branch ends."""
    from geardyn.cli.studies import _calibration_lines
    from geardyn.studies.report import Report, table1

    got = cal.route_objective(system, TINY_ROUTE)
    assert set(got["route_brackets"]) == set(cal.ROUTE_TARGETS)
    lo, hi = got["route_brackets"]["pd_p1"]
    assert lo <= got["omega_pd_p1"] <= hi and hi - lo <= TOL
    assert got["route_notes"] == []  # every point of this candidate located to tol
    ends = [b["end_info"] for b in got["branches"]]
    assert all(e is not None and e["reason"] in route.REASONS for e in ends)
    config = tomllib.loads(preset_path("chen2026-paper-stiffness").read_text())
    notes = config["calibration"]["route_notes"]
    assert len(notes) == 1 and notes[0].startswith("p8_end: Ω = 0.971894 only within (")
    assert cal.CalibrationRecord(**config["calibration"]).route_notes == notes
    assert notes[0] in table1(Report(out=tmp_path), config)
    result = {
        "best": {**got, "params": DOUBLING, "route_notes": notes},
        "evaluations": 1,
        "method": "route",
        "settings": {"budget": 1},
    }
    lines = _calibration_lines(result, 3, tmp_path, False)
    assert f"  imprecise {notes[0]}" in lines
    assert any(line.startswith("  P-1 branch from Ω = 0.950000: fold in (") for line in lines)


def test_the_fold_inside_p1_is_scored_when_asked_for(system, branch):
    """With `fold`, J gains the term of the P-1 branch's first fold: its distance to the paper's
    interval (0.950, 0.965) in units of the route tolerance; the fold is the one the branch
    records (here near 0.977, outside the interval); without it, J is the same but for that term."""
    fold = next(p for p in branch.points if p.kind == "fold")
    (lo, hi), _ = cal.FOLD_TARGET["p1_fold"]
    settings = TINY_ROUTE.model_copy(update={"fold": True})
    with_fold = cal.route_objective(system, settings)
    without = cal.route_objective(system, TINY_ROUTE)
    assert with_fold["omega_p1_fold"] == pytest.approx(fold.omega, abs=TOL)
    assert with_fold["terms"]["p1_fold"] == pytest.approx(
        max(lo - fold.omega, 0, fold.omega - hi) / 0.003, abs=1e-3
    )
    assert "p1_fold" not in without["terms"]
    assert with_fold["objective"] == pytest.approx(
        without["objective"] + with_fold["terms"]["p1_fold"], rel=1e-12
    )


def test_wide_bounds_widen_the_te_and_the_damping_only():
    base = gd.GearBearingSystem.from_preset("chen2026-paper-stiffness")
    paper, wide = cal.route_unknowns(base), cal.route_unknowns(base, "wide")
    assert wide["te_amplitude"][:2] == (0.2e-6, 50e-6) and wide["mesh_damping_ratio"][:2] == (0.005, 0.25)
    assert paper["te_amplitude"][:2] == (0.2e-6, 20e-6) and paper["mesh_damping_ratio"][:2] == (0.01, 0.15)
    assert {k: v for k, v in wide.items() if k not in cal.WIDE_BOUNDS} == {
        k: v for k, v in paper.items() if k not in cal.WIDE_BOUNDS
    }
    assert 5 * base.half_backlash == pytest.approx(wide["te_amplitude"][1])
