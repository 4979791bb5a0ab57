"""Basins of attraction (`gd.basins`, `geardyn basins`) on the classic bistable case: the
ks1991 preset at Ω = 0.7, inside the jump band of Kahraman & Singh's frequency response, where a
non-impacting and an impacting P-1 orbit coexist.

References, none of them geardyn's basins code:
* the frequency response swept up and down (continuation, another code path of the core): its
  two branches at 0.7 are the two attractors; each attractor's RMS DTE must equal one of them to
  1e-6 (relative; both are settled periodic orbits integrated at rtol 1e-8, whose RMS agree far
  closer — measured 4e-12);
* an independent integrator (tests/ks1991_reference.py: scipy's DOP853, event by event, written
  from docs/model.md alone) run from grid points for 100 periods (ζ = 0.05: a disturbance decays
  by e^-45): the attractor it ends on must be the one the basin map labels the point with.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import geardyn as gd
from geardyn.analysis.basins import NOT_SETTLED, attractor_table, basins, merged, plan_basins, seeded
from geardyn.io.presets import load_config, preset_path

sys.path.insert(0, str(Path(__file__).parent))
from ks1991_reference import Reference, from_config  # noqa: E402

OMEGA = 0.7
GRID = 24  # 576 initial states: both basins, about a second of core time


@pytest.fixture(scope="module")
def ks():
    return gd.GearBearingSystem.from_preset("ks1991")


@pytest.fixture(scope="module")
def bistable(ks):
    return basins(ks, OMEGA, resolution=GRID, threads=2)


def test_the_two_p1_attractors_of_the_jump_band(bistable):
    table = attractor_table(bistable)
    assert [a["motion"] for a in table] == ["P-1", "P-1"]
    assert all(a["settled"] for a in table)
    ratios = sorted(a["disengagement_ratio"] for a in table)
    assert ratios[0] == 0.0 and ratios[1] > 0.3  # one never separates, the other impacts
    assert bistable.attrs["not_settled_points"] == 0 and bistable.attrs["failed_points"] == 0
    assert sum(a["basin_fraction"] for a in table) == pytest.approx(1.0, abs=1e-15)
    assert all(0.1 < a["basin_fraction"] < 0.9 for a in table)  # both basins are large at 0.7


def test_each_attractor_is_a_branch_of_the_frequency_response(ks, bistable):
    fr = gd.frequency_response(ks, direction="both")
    at = fr.sel(omega=OMEGA)
    branches = sorted(float(v) for v in at.dte_rms.values)
    assert branches[1] > 3 * branches[0]  # 0.7 is inside the jump band: the sweeps differ
    ours = sorted(float(v) for v in bistable.attractor_dte_rms.values)
    np.testing.assert_allclose(ours, branches, rtol=1e-6)


def reference_attractor(params, state) -> np.ndarray:
    """(x, x′) at the start of the period after 100 periods of the independent reference."""
    ref = Reference(params, OMEGA, rtol=1e-9, atol=1e-11)
    return ref.run(state, 100, 1, samples=0).section[0]


@pytest.mark.parametrize("count", [pytest.param(4, id="4-states"), pytest.param(20, marks=pytest.mark.slow)])
def test_labels_agree_with_an_independent_integrator(bistable, count):
    params = from_config(load_config(preset_path("ks1991")))
    plan = plan_basins(
        gd.GearBearingSystem.from_preset("ks1991"),
        OMEGA,
        {d: bistable[d].values for d in ("delta", "delta_dot")},
    )
    rng = np.random.default_rng(7)
    flat = rng.choice(plan.points, size=count, replace=False)
    ends = bistable.attractor_representative_state.values
    labels = bistable.attractor.values.ravel()
    for i, y0 in zip(flat, plan.initial_states(flat)):
        end = reference_attractor(params, y0)
        nearest = int(np.argmin(np.linalg.norm(ends - end, axis=1)))
        assert np.linalg.norm(ends[nearest] - end) < 1e-6, (i, y0, end)
        assert labels[i] == nearest, (i, y0)


def test_the_plane_sets_delta_and_its_rate_through_x(ks):
    plan = plan_basins(ks, OMEGA, {"delta": [0.5, 1.5], "delta_dot": [-0.2, 0.3]})
    y = plan.initial_states(np.arange(4))
    e0, e_rate = plan.te_at_start
    # torsional: δ = x − e, so x = δ + e(0) and x′ = δ′ + e′(0)
    np.testing.assert_allclose(y[:, 0], np.array([0.5, 0.5, 1.5, 1.5]) + e0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(y[:, 1], np.array([-0.2, 0.3, -0.2, 0.3]) + e_rate, rtol=0, atol=1e-15)
    te = ks.dimensionless()["te"]
    assert e0 == pytest.approx(sum(a for _, a, _ in te)) and e_rate == 0.0  # cosines: no rate at 0


def test_the_3dof_plane_keeps_the_bearings_at_their_static_state():
    paper = gd.GearBearingSystem.from_preset("chen2026")
    plan = plan_basins(paper, 0.9, {"delta": [1.0, 2.0], "y1_dot": [0.0, 0.1]})
    y = plan.initial_states(np.arange(4))
    static = paper.static_state()
    e0 = plan.te_at_start[0]
    delta = y[:, 2] + y[:, 0] - y[:, 1] - e0  # δ = x + y1 − y2 − e
    np.testing.assert_allclose(delta, [1.0, 1.0, 2.0, 2.0], rtol=0, atol=1e-14)
    np.testing.assert_allclose(y[:, 0:2], np.tile(static[0:2], (4, 1)))
    np.testing.assert_allclose(y[:, 3], [0.0, 0.1, 0.0, 0.1])


def test_results_do_not_depend_on_threads_or_chunk_order(ks, bistable):
    one = basins(ks, OMEGA, resolution=GRID, threads=1)
    np.testing.assert_array_equal(one.attractor.values, bistable.attractor.values)
    np.testing.assert_array_equal(one.attractor_representative_state, bistable.attractor_representative_state)
    # merging the chunks in grid order is what numbers the attractors: any completion order
    plan = seeded(plan_basins(ks, OMEGA, {d: bistable[d].values for d in ("delta", "delta_dot")}), 1)
    from geardyn.analysis.basins.points import compute_chunk

    chunks = {k: compute_chunk(plan, k) for k in reversed(range(plan.n_chunks))}
    labels, found = merged(plan, chunks)
    np.testing.assert_array_equal(labels, bistable.attractor.values)


def test_an_interrupted_map_resumes_from_its_checkpoint(ks, bistable, tmp_path):
    folder = tmp_path / "ck"
    first = basins(ks, OMEGA, resolution=GRID, checkpoint=folder)
    assert first.attrs["chunks_computed"] == first.attrs["chunks_total"] > 1
    chunk_files = sorted(folder.glob("chunk_*.pkl"))
    chunk_files[0].unlink()  # as if interrupted before the first chunk was written
    chunk_files[1].write_bytes(b"damaged")
    from geardyn.analysis.basins.store import MANIFEST

    manifest = json.loads((folder / MANIFEST).read_text())
    (folder / MANIFEST).write_text(json.dumps({**manifest, "complete": False}))
    with pytest.raises(ValueError, match="interrupted basin map of these inputs"):
        basins(ks, OMEGA, resolution=GRID, checkpoint=folder)
    again = basins(ks, OMEGA, resolution=GRID, checkpoint=folder, resume=True)
    assert again.attrs["chunks_computed"] == 2  # the missing and the damaged one
    np.testing.assert_array_equal(again.attractor.values, bistable.attractor.values)
    with pytest.raises(ValueError, match="other inputs"):
        basins(ks, OMEGA, resolution=GRID + 1, checkpoint=folder, resume=True)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"axes": {"delta": [0, 1]}}, "two plane coordinates"),
        ({"axes": {"delta": [0, 1], "theta": [0, 1]}}, "'theta' is not one of delta, delta_dot, x, x_dot"),
        ({"axes": {"delta": [1, 0], "delta_dot": [0, 1]}}, "increasing order"),
        ({"axes": {"delta": [0, 1], "x": [0, 1]}}, "one of each pair"),
        ({"record": 4}, "record must be"),
        ({"match_tol": 2.0}, r"match_tol must be a number in \(0, 1\)"),
        ({"attractor_record": 2}, "attractor_record must be"),
    ],
)
def test_bad_input_is_refused_naming_the_argument(ks, kwargs, match):
    with pytest.raises(ValueError, match=match):
        basins(ks, OMEGA, **{"resolution": 4, **kwargs})


def test_the_4dof_form_is_refused_with_the_reason():
    paper = gd.GearBearingSystem.from_preset("chen2026").with_(form="4dof")
    with pytest.raises(ValueError, match="form='3dof'"):
        basins(paper, 0.9, resolution=4)


def test_a_point_that_cannot_settle_is_labelled_so(ks):
    # rounds of 8 periods capped at 8: the slowest points cannot show two agreeing halves in time
    ds = basins(ks, OMEGA, resolution=8, record=8, max_periods=8)
    assert ds.attrs["not_settled_points"] > 0
    assert int((ds.attractor == NOT_SETTLED).sum()) == ds.attrs["not_settled_points"]
    fractions = float(ds.attractor_basin_fraction.sum()) + ds.attrs["not_settled_fraction"]
    assert fractions == pytest.approx(1.0, abs=1e-15)


def test_cli_basins_json_and_files(tmp_path):
    out = tmp_path / "b"
    cmd = [sys.executable, "-m", "geardyn", "basins", "--preset", "ks1991", "--omega", "0.7"]
    r = subprocess.run(
        [*cmd, "--resolution", "12", "--out", str(out), "--json"], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert [a["motion"] for a in s["attractors"]] == ["P-1", "P-1"]
    assert s["basin_fraction_sum"] == pytest.approx(1.0) and s["points"] == 144
    assert {"basins.nc", "basins.png", "attractors.csv", "basins.json"} <= set(s["files"])
    again = subprocess.run([*cmd, "--resolution", "12", "--out", str(out)], capture_output=True, text=True)
    assert again.returncode == 0, again.stderr  # a finished map is replaced by a rerun
    bad = subprocess.run(
        [*cmd, "--axis", "delta=0:1:4", "--out", str(tmp_path / "c")], capture_output=True, text=True
    )
    assert bad.returncode == 2 and "--axis: give two" in bad.stderr
    assert not (tmp_path / "c").exists()


def test_a_dask_cluster_gives_the_local_result(ks, bistable):
    distributed = pytest.importorskip("distributed")
    import logging

    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=logging.ERROR
    )
    with cluster, distributed.Client(cluster) as client:
        ds = basins(ks, OMEGA, resolution=GRID, executor=client)
    assert ds.attrs["executor"].startswith("tcp://")
    np.testing.assert_array_equal(ds.attractor.values, bistable.attractor.values)
    np.testing.assert_array_equal(ds.attractor_dte_rms.values, bistable.attractor_dte_rms.values)


def test_records_on_one_orbit_are_one_attractor_whatever_period_they_showed():
    from geardyn.analysis.basins.attractors import Attractor, same

    def periodic(*points, code=None):
        rows = np.array(points, dtype=float)
        return Attractor(code or len(rows), rows, rows[-1], 0)

    p1 = periodic([1.0, 0.2, 3.0])
    still_converging = periodic([1.0, 0.2, 3.0], [1.0 + 1e-7, 0.2, 3.0], [1.0, 0.2 - 1e-7, 3.0])  # "P-3"
    p2 = periodic([1.0, 0.2, 3.0], [1.4, -0.1, 2.5])
    assert same(p1, still_converging, 1e-3, 0.05)
    assert not same(p1, p2, 1e-3, 0.05) and not same(p2, p1, 1e-3, 0.05)
    assert not same(p1, periodic([1.0 + 2e-3, 0.2, 3.0]), 1e-3, 0.05)
    rng = np.random.default_rng(1)
    cloud = rng.normal(size=(200, 3))
    a = Attractor(-2, cloud, cloud[-1], 0)
    b = Attractor(-2, cloud[::-1] + 1e-3, cloud[0], 1)
    far = Attractor(-2, cloud + [10.0, 0.0, 0.0], cloud[-1], 2)
    assert same(a, b, 1e-3, 0.05) and not same(a, far, 1e-3, 0.05) and not same(a, p1, 1e-3, 0.05)


def test_capture_labels_points_as_their_own_settling_does(ks, bistable):
    # capture off (a tolerance no record meets): every point settles on its own
    own = basins(ks, OMEGA, resolution=GRID, capture_tol=1e-14)
    assert not own.captured.any() and bistable.captured.mean() > 0.5
    np.testing.assert_array_equal(own.attractor.values, bistable.attractor.values)
    assert own.periods.mean() > 2 * bistable.periods.mean()  # what capture saves
