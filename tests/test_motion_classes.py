"""What a response says its motion is: the 4dof form classified on the coordinates that repeat (as
the 3dof one), settledness judged in natural time at high Ω, and the class of a record whose halves
disagree."""

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import geardyn as gd
from geardyn import config as cfg
from geardyn.analysis.intervals import run_option
from geardyn.analysis.sweep import bifurcation
from geardyn.cli.main import app
from geardyn.engine.options import Run
from geardyn.io.datasets import read_netcdf

runner = CliRunner()

#: A made-up z21/z62 m3 reducer: P-1 at Ω = 0.6 after 500 periods (P-2 decaying into P-1 before);
#: its gear's bearing mode is the slowest to decay (0.0055 per unit ω_n t).
REDUCER = Path(__file__).parent / "data" / "reducer_z21_z62.toml"


@pytest.fixture(scope="module")
def reducer_toml():
    return REDUCER


@pytest.fixture(scope="module")
def reducer(reducer_toml):
    return gd.GearBearingSystem.from_config(cfg.resolve(None, reducer_toml))


@pytest.fixture(scope="module")
def paper():
    return gd.GearBearingSystem.from_preset("chen2026-chord")


def _as_4dof(state3):
    """The 3dof state [y1, y2, x, rates] as a 4dof one: s1 = x, s2 = 0 (δ is the same)."""
    y1, y2, x, v1, v2, vx = state3
    return [y1, y2, x, 0.0, v1, v2, vx, 0.0]


def _largest_lyapunov(system, ds, periods=200):
    """λ1 per mesh period from the end of a record, as responses estimate it for aperiodic ones."""
    if "lyapunov" in ds.attrs:
        return ds.attrs["lyapunov"]
    start = int(run_option(ds, "transient")) + int(run_option(ds, "periods"))
    return system.core.largest_lyapunov(
        ds.attrs["omega"], ds.attrs["final_state"], start, periods, Run(periods=1)
    )


def _p2_state(paper):
    """A state on the P-2 orbit of the preset at Ω = 0.96 (reached by continuation from 0.954)."""
    sweep = bifurcation(paper, np.linspace(0.954, 0.96, 4), transient=500, record=64, lyapunov_periods=0)
    assert str(sweep.motion.sel(direction="up").values[-1]) == "P-2"
    return sweep.final_state.sel(direction="up").values[-1]


@pytest.mark.parametrize(
    "case, omega, motion",
    [("reducer", 0.6, "P-1"), ("paper", 0.9, "P-1"), ("paper-P2", 0.96, "P-2"), ("paper", 0.98, "chaotic")],
)
def test_4dof_is_classified_as_3dof(request, paper, case, omega, motion):
    """The 4dof form keeps the rigid-body rotation (s1, s2 drift together while δ repeats): its
    class, period, section δ points and the sign of λ1 are those of the 3dof form."""
    system = request.getfixturevalue("reducer") if case == "reducer" else paper
    start3 = _p2_state(paper) if case == "paper-P2" else None
    runs = {}
    for form, y0 in (("3dof", start3), ("4dof", None if start3 is None else _as_4dof(start3))):
        s = system.with_(form=form)
        # a chaotic record of 100 periods can hold an intermittent batch that fails the settledness
        # test by chance (the 3dof and 4dof trajectories part at round-off); 400 do not
        periods = 400 if motion == "chaotic" else 100
        # the sweeps' transient (500); the response's default of 5000 is the test below
        ds = gd.simulate(
            s, omega=omega, transient=500, periods=periods, samples_per_period=0, initial_state=y0
        )
        runs[form] = (s, ds)
    (s3, d3), (s4, d4) = runs["3dof"], runs["4dof"]
    assert d3.attrs["motion"] == d4.attrs["motion"] == motion
    assert d3.attrs["settled"] == d4.attrs["settled"] == "settled"
    l3, l4 = _largest_lyapunov(s3, d3), _largest_lyapunov(s4, d4)
    assert np.sign(l3) == np.sign(l4) == (1 if motion == "chaotic" else -1), (l3, l4)
    if motion != "chaotic":  # the same orbit: its δ points to integration tolerance
        np.testing.assert_allclose(d4.strobe_delta.values, d3.strobe_delta.values, rtol=0, atol=1e-11)
        assert abs(l4 - l3) < 0.05 * abs(l3)


def test_4dof_sweep_is_classified_as_3dof(reducer):
    sweeps = [
        bifurcation(reducer.with_(form=f), np.linspace(0.6, 0.7, 3), record=64, threads=1)
        for f in ("3dof", "4dof")
    ]
    assert [list(s.motion.values.ravel()) for s in sweeps] == [["P-1"] * 3] * 2


def test_4dof_sweeps_up_and_down_on_one_orbit_show_no_hysteresis(reducer):
    """Up and down on the same P-1 orbits: the same section points once the drifting rigid rotation
    is left out (it differs between the two directions' histories)."""
    from geardyn.analysis.intervals import hysteresis_mask

    for form in ("3dof", "4dof"):
        kw = {"direction": "both", "record": 64, "threads": 1}
        ds = bifurcation(reducer.with_(form=form), np.linspace(0.6, 0.7, 3), **kw)
        assert not hysteresis_mask(ds).any(), form


@pytest.mark.parametrize(
    "command", [["orbit", "--omega", "0.6"], ["continue", "--from", "0.6", "--to", "0.61"]]
)
def test_shooting_refuses_4dof_in_one_line(tmp_path, reducer_toml, command):
    args = [
        *command,
        "--config",
        str(reducer_toml),
        "--set",
        "system.form=4dof",
        "--out",
        str(tmp_path / "o"),
    ]
    r = runner.invoke(app, args)
    assert r.exit_code == 2, r.output
    assert r.output.count("\n") == 1 and 'system.form = "4dof"' in r.output and "3dof" in r.output


def _response(reducer_toml, tmp_path, *args):
    r = runner.invoke(
        app, ["response", "--config", str(reducer_toml), "--out", str(tmp_path), *args, "--json"]
    )
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout)


@pytest.mark.parametrize(
    "args",
    [
        ["--omega", "50"],  # 500 mesh periods are 10 natural periods: converging, λ1 = −0.0048
        ["--omega", "1000", "--transient", "10", "--periods", "10"],  # 0.01 natural periods
    ],
)
def test_high_omega_is_not_settled_before_the_slowest_mode_decays(tmp_path, reducer_toml, args):
    s = _response(reducer_toml, tmp_path, *args)
    assert s["settled"] == "not settled", s
    assert s["motion_headline"] == f"not settled (latest: {s['motion']})"
    assert "--transient" in s["settled_note"] or "converging" in s["settled_note"]


def test_high_omega_settles_after_enough_natural_time(reducer):
    ds = gd.simulate(reducer, omega=50, transient=20000, periods=100, samples_per_period=0)
    assert (ds.attrs["motion"], ds.attrs["settled"]) == ("P-1", "settled")


def test_record_whose_halves_differ_is_headlined_not_settled(tmp_path, reducer_toml):
    """P-2 in the first half, P-1 in the second: the class is the latest (P-1), and the headline,
    the JSON and the dataset say it is not settled."""
    s = _response(reducer_toml, tmp_path, "--omega", "0.6", "--transient", "200", "--periods", "60")
    assert (s["motion"], s["settled"]) == ("P-1", "not settled")
    assert "P-2 in the first half of the record, P-1 in the second" in s["settled_note"]
    assert s["motion_headline"] == "not settled (latest: P-1)"
    attrs = read_netcdf(tmp_path / "response.nc").attrs
    assert (attrs["motion"], attrs["motion_headline"]) == ("P-1", s["motion_headline"])
    r = runner.invoke(
        app,
        ["response", "--config", str(reducer_toml), "--out", str(tmp_path), "--omega", "0.6"]
        + ["--transient", "200", "--periods", "60"],
    )
    assert "motion               not settled (latest: P-1)" in r.output


def test_lyapunov_spectrum_refuses_4dof(reducer):
    from geardyn.analysis import floquet

    with pytest.raises(ValueError, match='system.form = "4dof": Lyapunov spectra need'):
        floquet.lyapunov(reducer.with_(form="4dof"), 0.6, periods=10)


def test_sweep_reads_the_latest_class_as_a_response_does(reducer):
    # from rest, as the response (a sweep's own start would lead in from where it is settled)
    y0 = reducer.static_state()
    ds = bifurcation(reducer, [0.6], transient=200, record=60, threads=1, initial_state=y0)
    assert (str(ds.motion.values.ravel()[0]), int(ds.settled.values.ravel()[0])) == ("P-1", 0)
    assert "P-2 in the first half of the record, P-1 in the second" in str(ds.settled_note.values.ravel()[0])


def test_map_judges_settledness_in_natural_time_too(reducer):
    """Quasi-periodic by its exponent after 10 mesh periods at Ω = 1000 (0.01 natural periods):
    not settled in a map, as in a sweep and a response."""
    from geardyn.analysis.maps import parameter_map

    kw = {"transient": 10, "record": 16, "continuation": False}
    m = parameter_map(reducer, {"omega": [1000.0]}, **kw)
    s = bifurcation(reducer, [1000.0], threads=1, **kw)
    assert int(m.settled.values.ravel()[0]) == int(s.settled.values.ravel()[0]) == 0


def test_the_4dof_form_keeps_its_class_over_a_long_transient(paper):
    """The P-2 orbit at Ω = 0.96 after the response's default transient (5000 periods): the 3dof
    form says P-2, settled; the 4dof form should say the same."""
    start3 = _p2_state(paper)
    for form, y0 in (("3dof", start3), ("4dof", _as_4dof(start3))):
        ds = gd.simulate(
            paper.with_(form=form), omega=0.96, periods=100, samples_per_period=0, initial_state=y0
        )
        assert (ds.attrs["motion"], ds.attrs["settled"]) == ("P-2", "settled"), form
