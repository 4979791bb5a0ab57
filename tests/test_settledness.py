"""Settledness of aperiodic records without a Lyapunov exponent (docs/model.md §5.8): a record
converging onto a periodic orbit says so, at the rate its Floquet multiplier gives; one that shows
nothing is "unknown", never "settled" (a chaotic transient looks settled to every test of the
record); the frequency response, which computes no exponent by default, counts such values in
its console, JSON, dataset and figure."""

import json
import re
import subprocess
import sys

import numpy as np
import pytest

import geardyn as gd
from geardyn.analysis.floquet import flow, periodic_orbit
from geardyn.analysis.intervals import parse_range
from geardyn.engine.options import FREQUENCY_DEFAULTS

#: Ω = 0.945 exactly as the frequency response's default grid has it (0.2 + 149 · 0.005).
OMEGA = float(parse_range(FREQUENCY_DEFAULTS["omega"])[149])
#: Where the default frequency response's down sweep stood at Ω = 0.95 (the final state of its
#: record there): the chain state the value Ω = 0.945 starts from. A state, not a result: the
#: test below checks from it what it needs (that the motion goes on to converge).
CHAIN_STATE = [
    0.03955921496492408,
    -0.018589028505869413,
    1.1150855606324916,
    0.04189152562782671,
    -0.004824676876609518,
    0.009256069159043935,
]
#: Near the stable P-1 orbit at Ω = 0.945 (an up sweep's state there): Newton's guess.
P1_GUESS = [0.0836, 0.0159, 1.0648, 0.00142, -0.00328, 0.0187]
THRESHOLD = 5e-3  # the classification's exponent threshold per mesh period (docs/model.md §5.8)


@pytest.fixture(scope="module")
def system():
    return gd.GearBearingSystem.from_preset("chen2026-chord")


def _run(system, state, transient, lyapunov_periods=0, periods=100):
    return gd.simulate(
        system,
        omega=OMEGA,
        transient=transient,
        periods=periods,
        initial_state=np.asarray(state),
        samples_per_period=0,
        lyapunov_periods=lyapunov_periods,
    ).attrs


def test_a_record_converging_onto_its_orbit_is_not_settled_at_the_floquet_rate(system):
    """Started next to the stable P-1 orbit along its least stable Floquet direction, the record
    contracts onto the orbit as |μ|^k: without an exponent it is "not settled" (today's main
    called it "aperiodic / settled"), and the rate the record shows is ln |μ| of the multiplier
    of the monodromy matrix (an independent computation: shooting), to 10 %."""
    orbit = periodic_orbit(system, OMEGA, 1, np.asarray(P1_GUESS))
    assert orbit.stable
    _, monodromy, _ = flow(system, OMEGA, orbit.state, 1)
    mu, vectors = np.linalg.eig(monodromy)
    k = int(np.argmax(np.abs(mu)))
    expected = float(np.log(np.abs(mu[k])))  # ≈ −0.059 per mesh period
    assert expected < -THRESHOLD
    v = np.real(vectors[:, k]) / np.linalg.norm(np.real(vectors[:, k]))
    # 60 mesh periods before the record: longer than 3 decay times of the slowest mode, so that
    # only the convergence can make the record unsettled
    a = _run(system, orbit.state + 1e-2 * v, transient=60)
    assert a["motion"] == "aperiodic" and a["settled"] == "not settled", a["settled_note"]
    note = a["settled_note"]
    assert "contracting onto a P-1 repetition" in note and "still converging" in note
    rate = float(re.search(r"\((-?\d+\.\d+) per section point\)", note).group(1))
    assert rate == pytest.approx(expected, rel=0.1)
    # and a record long after is the orbit itself
    later = _run(system, orbit.state + 1e-2 * v, transient=1000, periods=20)
    assert (later["motion"], later["settled"]) == ("P-1", "settled")


def _convergence_period(system, start, periods=5000):
    """The first mesh period from which the section points of a run from `start` repeat to
    1e-6 (the motion has reached its P-1 orbit), or None."""
    ds = gd.simulate(
        system,
        omega=OMEGA,
        transient=0,
        periods=periods,
        initial_state=np.asarray(start),
        samples_per_period=0,
    )
    points = ds.strobe_state.values
    close = np.linalg.norm(np.diff(points, axis=0), axis=1) < 1e-6
    return int(np.argmax(close)) if close.any() else None


def test_a_chaotic_transient_that_converges_later_is_never_called_settled(system):
    """Ω = 0.945 wanders chaotically before it converges onto its P-1 orbit; how long depends
    on the start and on the integrator's every digit (a chaotic transient's length is sensitive to
    both), so the test finds where this build's run converges instead of assuming it: from the
    first of three starts (the static state, rest, the frequency response's chain state) whose
    section points repeat within 5000 periods, records are taken at transients stepping up to that
    period. Where the Lyapunov exponent over the 200 periods after a record says the motion still
    converges (λ1 < −5e-3), the record without an exponent must not be called settled (main before
    this check called such a record "aperiodic / settled"); no aperiodic record is. A run past the
    convergence is P-1 and settled."""
    starts = {"static": system.static_state(), "rest": np.zeros(6), "chain": CHAIN_STATE}
    found = {name: _convergence_period(system, start) for name, start in starts.items()}
    name = next((n for n, k in found.items() if k is not None), None)
    assert name is not None, f"no start converged within 5000 periods: {found}"
    start, converged = starts[name], found[name]
    converging = []
    for transient in range(max(100, converged - 700), converged, 100):
        plain = _run(system, start, transient)
        if plain["motion"] != "aperiodic":
            continue
        assert plain["settled"] != "settled", (name, transient, plain["settled_note"])
        exponent = _run(system, start, transient, lyapunov_periods=200)["lyapunov"]
        if exponent < -THRESHOLD:
            converging.append(transient)
            assert plain["settled"] in ("not settled", "unknown")
            if plain["settled"] == "unknown":
                assert "no Lyapunov exponent" in plain["settled_note"]
                assert plain["motion_headline"] == "aperiodic (settledness unknown)"
    assert converging, f"no record from {name} before its convergence at {converged} was converging"
    later = _run(system, start, transient=converged + 200)
    assert (later["motion"], later["settled"]) == ("P-1", "settled"), name


def test_the_frequency_response_counts_values_of_unknown_settledness(tmp_path):
    """No exponent by default: an aperiodic value is "unknown" or "not settled", never
    "settled"; the JSON lists the unknown ones (`settledness_unknown`), the console counts them
    with what to do, the dataset holds −1 for them and the figure ticks each on the Ω axis."""
    from geardyn.io.datasets import read_netcdf

    out = tmp_path / "fr"
    args = ["frequency-response", "--preset", "chen2026-chord", "--omega", "0.95:1.05:11", "--out", str(out)]
    r = subprocess.run(
        [sys.executable, "-m", "geardyn", *args, "--json"], capture_output=True, text=True, timeout=600
    )
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    fr = read_netcdf(out / "frequency_response.nc")
    aperiodic = fr.motion.values == "aperiodic"
    assert aperiodic.any()
    assert not (fr.settled.values[aperiodic] == 1).any()
    for d in ("up", "down"):
        unknown = fr.omega.values[fr.settled.sel(direction=d).values == -1].tolist()
        assert s["settledness_unknown"][d] == unknown
    assert sum(len(v) for v in s["settledness_unknown"].values()) > 0
    text = subprocess.run(
        [sys.executable, "-m", "geardyn", *args[:-1], str(tmp_path / "again")],
        capture_output=True,
        text=True,
        timeout=600,
    ).stdout
    for d in ("up", "down"):
        n = len(s["settledness_unknown"][d])
        if n:
            assert f"{n} of 11 values of unknown settledness (Ω = " in text
    assert "without a Lyapunov exponent" in text and "--lyapunov N" in text
    from geardyn.figures import plots

    fig = plots.plot_frequency_response({"": fr})
    ticks = [line for line in fig.axes[0].lines if line.get_marker() == "|"]
    assert sum(len(line.get_xdata()) for line in ticks) == int((fr.settled == -1).sum())
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "settledness unknown (ticks on the Ω axis)" in labels
