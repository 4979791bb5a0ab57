"""gd.parameter_map: layout and validation, rows against gd.sweep.bifurcation, the Zarr store,
interrupt + resume (chunks counted), and a real dask.distributed.LocalCluster of 2 worker
processes: identical to the local executor cell by cell, also when a worker is killed mid-study."""

import json
import logging
import os
import re
import signal

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

import geardyn as gd
from geardyn.analysis import maps
from geardyn.analysis.intervals import parse_range
from geardyn.analysis.sweep import bifurcation
from geardyn.cli.main import app
from geardyn.figures import maps as map_figure
from geardyn.io.outdir import DirectoryBusy, lock_store

#: The Ω axis of CLI_AXES as the CLI reads it (the floats of the exact decimals, not linspace's)
OMEGA = parse_range("0.94:1.0:8")
MU = [0.0, 0.05, 0.1]
SMALL = dict(transient=50, record=32, chunk_points=8)  # 3 chunks of 8 Ω values at one μ
VARS = [k for k in maps.VARIABLES if k not in ("steps", "rhs_evals")] + ["steps", "rhs_evals", "motion"]


@pytest.fixture(scope="module")
def system():
    return gd.GearBearingSystem.from_preset("chen2026-chord")


@pytest.fixture(scope="module")
def reference(system):
    """The small map on the local executor, in memory."""
    return maps.parameter_map(system, {"omega": OMEGA, "mu": MU}, **SMALL)


def assert_same_map(a, b):
    a, b = a.drop_dims("chunk").load(), b.drop_dims("chunk").load()
    assert a.sizes == b.sizes
    for d in a.dims:
        np.testing.assert_array_equal(a[d].values, b[d].values)
    for k in VARS:
        assert a[k].dims == b[k].dims, k
        assert np.array_equal(a[k].values, b[k].values, equal_nan=a[k].dtype.kind == "f"), k


# -- layout and validation -----------------------------------------------------------------
def test_layout_is_a_function_of_the_inputs(system):
    plan = maps.plan_map(system, {"omega": np.linspace(0.9, 1.05, 301), "mu": np.linspace(0, 0.15, 31)})
    assert plan.dims == ("omega", "mu") and plan.shape == (301, 31) and plan.chain_dim == 0
    # whole chains of 64 Ω values: 64 × (500 + 200 + 200) = 57 600 ≈ 60 000 mesh periods
    assert plan.chunks == (64, 1)
    sl = [plan.chunk_slices(c) for c in range(plan.n_chunks)]
    covered = np.zeros(plan.shape, dtype=int)
    for s in sl:
        covered[s] += 1
    assert np.all(covered == 1)  # the chunks tile the map
    again = maps.plan_map(system, {"omega": np.linspace(0.9, 1.05, 301), "mu": np.linspace(0, 0.15, 31)})
    assert again.fingerprint == plan.fingerprint and again.chunks == plan.chunks
    other = maps.plan_map(
        system, {"omega": np.linspace(0.9, 1.05, 301), "mu": np.linspace(0, 0.15, 31)}, record=50
    )
    assert other.fingerprint != plan.fingerprint
    assert maps.plan_map(system, {"omega": OMEGA, "mu": MU}, chunk_points=8).chunks == (8, 1)


@pytest.mark.parametrize(
    "axes, kwargs, message",
    [
        ({"omega": OMEGA, "friction": MU}, {}, "unknown axis 'friction'"),
        ({"omega": OMEGA, "pair": MU}, {}, "unknown axis 'pair'"),
        ({"omega": [], "mu": MU}, {}, "axis 'omega': needs a non-empty"),
        ({"omega": OMEGA, "mu": [0.0, 0.7]}, {}, "axis 'mu' = 0.7: must be at most 0.5 (allowed: 0 ≤ mu"),
        ({"omega": OMEGA, "mu": [0.1, 0.0, 0.05]}, {}, "strictly increasing or strictly decreasing"),
        ({"omega": [0.9, -1.0]}, {}, "axis 'omega' = -1 is outside"),
        ({"omega": [0.9, np.nan]}, {}, "must be finite"),
        ({"mu": MU}, {}, "'omega' is not an axis: give omega="),
        ({"omega": OMEGA}, {"omega": 0.9}, "omega is an axis"),
        ({}, {}, "axes must be a non-empty dict"),
        ({"omega": OMEGA}, {"record": 2}, "record must be an integer ≥ 4"),
        ({"omega": np.linspace(0.9, 1, 100)}, {"chunk_omega": 10}, "multiple of the continuation chain"),
        ({"omega": OMEGA}, {"executor": "dask"}, "executor must be 'local' or a dask.distributed.Client"),
        ({"omega": OMEGA}, {"executor": object()}, "executor must be 'local' or a dask.distributed.Client"),
        ({"omega": OMEGA}, {"resume": True}, "resume=True needs the store"),
    ],
)
def test_bad_input_is_refused_with_the_field_named(system, axes, kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        maps.parameter_map(system, axes, **kwargs)


def test_te_amplitude_axis_keeps_the_harmonic(system):
    s = maps._apply(
        system.with_(te=[{"order": 1.0, "amplitude": 2e-6, "phase": 0.3}]), {"te_amplitude": 5e-6}
    )
    assert s.te[0].amplitude == 5e-6 and s.te[0].phase == 0.3
    assert "te_amplitude" in maps.axis_names() and "pair" not in maps.axis_names()


# -- results -------------------------------------------------------------------------------
def test_a_row_is_the_bifurcation_sweep_at_that_mu(system):
    """Same chains, warm-up and initial state: bit-identical to gd.sweep.bifurcation."""
    omega = np.linspace(0.94, 1.0, 20)
    ds = maps.parameter_map(
        system,
        {"omega": omega, "mu": [0.0, 0.1]},
        transient=300,
        record=32,
        lyapunov_periods=20,
        chain_length=8,
    )
    ref = bifurcation(
        system.with_(mu=0.1), omega, transient=300, record=32, lyapunov_periods=20, chain_length=8, warmup=8
    ).sel(direction="up")
    row = ds.sel(mu=0.1)
    assert len(set(row.motion.values)) > 1  # the test sees more than one class
    np.testing.assert_array_equal(row.motion_code, ref.motion_code)
    for k in ("disengagement_ratio", "back_side_ratio", "impacts_per_period", "line_fraction", "steps"):
        np.testing.assert_array_equal(row[k], ref[k], err_msg=k)
    np.testing.assert_array_equal(row.delta_max, ref.section_delta.max("sample"))
    np.testing.assert_array_equal(row.delta_min, ref.section_delta.min("sample"))


def test_results_do_not_depend_on_chunking_or_threads(system):
    axes = {"omega": np.linspace(0.94, 1.0, 16), "mu": MU}
    kw = dict(transient=50, record=32, chain_length=4)
    whole = maps.parameter_map(system, axes, chunk_points=48, threads=1, **kw)  # one chunk
    split = maps.parameter_map(system, axes, chunk_omega=4, chunk_points=4, threads=2, **kw)
    assert (whole.attrs["chunks_total"], split.attrs["chunks_total"]) == (1, 12)
    assert_same_map(whole, split)


def test_a_parameter_as_the_continuation_axis(system):
    """Without an Ω axis the last axis carries the continuation: a bifurcation in load_torque."""
    load = [4.0, 6.0, 8.5, 11.0]
    ds = maps.parameter_map(
        system, {"mu": [0.0, 0.1], "load_torque": load}, omega=0.97, transient=50, record=32
    )
    assert ds.attrs["chain_axis"] == "load_torque"
    ref = bifurcation(
        system.with_(mu=0.1),
        0.97,
        parameter=("load_torque", load),
        transient=50,
        record=32,
        lyapunov_periods=0,
    ).sel(direction="up")
    np.testing.assert_array_equal(ds.sel(mu=0.1).disengagement_ratio, ref.disengagement_ratio)
    np.testing.assert_array_equal(ds.sel(mu=0.1).motion_code, ref.motion_code)


# -- the store and resume ------------------------------------------------------------------
def test_store_is_chunked_zarr_that_xarray_opens(system, reference, tmp_path):
    store = tmp_path / "m.zarr"
    ds = maps.parameter_map(system, {"omega": OMEGA, "mu": MU}, store=store, **SMALL)
    assert_same_map(ds, reference)
    raw = xr.open_zarr(store)  # plain xarray, no geardyn
    assert raw.disengagement_ratio.dims == ("omega", "mu")
    assert raw.disengagement_ratio.encoding["chunks"] == (8, 1)
    np.testing.assert_array_equal(raw.mu, MU)
    assert raw.attrs["inputs_fingerprint"] == ds.attrs["inputs_fingerprint"]
    assert "GearBearingSystem_json" in raw.attrs and raw.attrs["chain_axis"] == "omega"
    assert raw.computed.all() and np.isfinite(raw.chunk_wall_time_s).all()
    with pytest.raises(ValueError, match="other inputs .*resume needs the inputs it was started with"):
        maps.parameter_map(
            system, {"omega": OMEGA, "mu": MU}, store=store, resume=True, transient=60, record=32
        )
    # a finished map is a result: a new run replaces it (as overwrite does), computing it anew
    for kw in ({}, {"overwrite": True}):
        again = maps.parameter_map(system, {"omega": OMEGA, "mu": MU}, store=store, **kw, **SMALL)
        assert again.attrs["chunks_computed"] == 3
        assert_same_map(again, reference)


class Interrupt(Exception):
    pass


def interrupt_after(n):
    def progress(done, total):
        if done >= n:
            raise Interrupt

    return progress


def test_interrupt_then_resume_skips_finished_chunks(system, reference, tmp_path):
    store = tmp_path / "m.zarr"
    axes = {"omega": OMEGA, "mu": MU}
    with pytest.raises(Interrupt):
        maps.parameter_map(system, axes, store=store, threads=1, progress=interrupt_after(2), **SMALL)
    part = maps.open_map(store).load()
    done = set(np.flatnonzero(np.isfinite(part.chunk_wall_time_s.values)).tolist())
    assert len(done) == 2 and int(part.computed.sum()) == 16  # the two chunks, kept
    assert set(part.motion.values[~part.computed.values]) == {""}
    ds = maps.parameter_map(system, axes, store=store, resume=True, **SMALL)
    assert ds.attrs["chunks_reused"] == 2 and ds.attrs["chunks_computed"] == 1
    assert set(json.loads(ds.attrs["computed_chunks"])) == {0, 1, 2} - done  # none recomputed
    for c in done:  # their marker (core time) is the one written before the interruption
        assert ds.chunk_wall_time_s.values[c] == part.chunk_wall_time_s.values[c]
    assert_same_map(ds, reference)
    again = maps.parameter_map(system, axes, store=store, resume=True, **SMALL)
    assert again.attrs["chunks_computed"] == 0 and again.attrs["chunks_reused"] == 3


def test_lost_or_damaged_chunk_is_recomputed_on_resume(system, reference, tmp_path):
    """A chunk marked done whose data is gone or garbled is not trusted: resume recomputes it."""
    store = tmp_path / "m.zarr"
    axes = {"omega": OMEGA, "mu": MU}
    maps.parameter_map(system, axes, store=store, **SMALL)
    (store / "disengagement_ratio" / "c" / "0" / "1").unlink()  # chunk 1: a file lost
    garbled = store / "motion_code" / "c" / "0" / "2"  # chunk 2: a file damaged
    garbled.write_bytes(bytes(b ^ 0xFF for b in garbled.read_bytes()))
    with pytest.warns(
        UserWarning, match=r"2 chunk\(s\) marked done have lost or damaged data \(chunks 1, 2\)"
    ):
        ds = maps.parameter_map(system, axes, store=store, resume=True, **SMALL)
    assert json.loads(ds.attrs["computed_chunks"]) == [1, 2] and ds.attrs["chunks_reused"] == 1
    assert_same_map(ds, reference)


def test_a_store_being_written_is_refused(system, tmp_path):
    store = tmp_path / "m.zarr"
    with lock_store(store), pytest.raises(DirectoryBusy, match=rf"{store} .*\(pid {os.getpid()}\)"):
        maps.parameter_map(system, {"omega": OMEGA, "mu": MU}, store=store, **SMALL)
    assert not store.exists()


# -- the command line ----------------------------------------------------------------------
CLI_AXES = ["--axis", "omega=0.94:1.0:8", "--axis", "mu=0,0.05,0.1"]
CLI_SMALL = ["--transient", "50", "--record", "32", "--chunk-points", "8"]


def test_cli_resumes_an_interrupted_study(system, reference, tmp_path):
    store = tmp_path / "maps" / "x.zarr"
    with pytest.raises(Interrupt):
        maps.parameter_map(
            system, {"omega": OMEGA, "mu": MU}, store=store, threads=1, progress=interrupt_after(1), **SMALL
        )
    runner = CliRunner()
    args = ["map", "--preset", "chen2026-chord", *CLI_AXES, *CLI_SMALL, "--store", str(store), "--json"]
    r = runner.invoke(app, args)
    assert r.exit_code == 2 and "--resume" in r.output
    r = runner.invoke(app, [*args, "--resume"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert (s["chunks_reused"], s["chunks_computed"], s["chunks_total"]) == (1, 2, 3)
    assert s["points"] == 24 and sum(s["motion_counts"].values()) == 24
    assert (tmp_path / "maps" / "x.png").stat().st_size > 0 and "x.png" in s["files"]
    assert_same_map(maps.open_map(store), reference)
    r = runner.invoke(app, [*args, "--overwrite"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["chunks_computed"] == 3
    assert_same_map(maps.open_map(store), reference)


def test_plot_of_an_incomplete_map_says_so(system, tmp_path):
    store = tmp_path / "x.zarr"
    with pytest.raises(Interrupt):
        maps.parameter_map(
            system, {"omega": OMEGA, "mu": MU}, store=store, threads=1, progress=interrupt_after(1), **SMALL
        )
    r = CliRunner().invoke(app, ["plot", str(store), "--out", str(tmp_path / "p")])
    assert r.exit_code == 0, r.output
    assert "incomplete: 2 of 3 chunks are not done" in r.output


def test_cli_refuses_bad_axes(tmp_path):
    runner = CliRunner()
    base = ["map", "--preset", "chen2026-chord", "--store", str(tmp_path / "y.zarr")]
    r = runner.invoke(app, [*base, "--axis", "omega=0.9:1:4", "--axis", "friction=0:0.1:3"])
    assert r.exit_code == 2 and "unknown axis 'friction'" in r.output
    r = runner.invoke(app, [*base, "--axis", "omega0.9:1:4"])
    assert r.exit_code == 2 and "NAME=start:stop:count" in r.output
    r = runner.invoke(app, [*base, "--axis", "omega=0.9:1:4", "--workers", "2", "--scheduler", "tcp://x:1"])
    assert r.exit_code == 2 and "not both" in r.output
    assert not (tmp_path / "y.zarr").exists()


AFTER_OMEGA = ["--axis", "omega=0.6:0.9:8", "--axis"]  # then the axis under test


@pytest.mark.parametrize(
    "args, message",
    [
        ([*AFTER_OMEGA, "mu=0:0.9:3"], "--axis mu = 0.9: must be at most 0.5 (allowed: 0 ≤ mu ≤ 0.5)"),
        (
            [*AFTER_OMEGA, "half_backlash=-1e-5:1e-4:3"],
            "--axis half_backlash = -1e-05: must be above 0 m (allowed: 0 m <",
        ),
        ([*AFTER_OMEGA, "te_amplitude=0,2e-3"], "--axis te_amplitude = 0.002: must be at most 0.001 m"),
        (["--axis", "mu=0,0.1", "--omega", "5000"], "--omega = 5000 is outside [0.001, 1000]"),
    ],
)
def test_cli_refuses_an_axis_value_out_of_range_in_one_line(tmp_path, args, message):
    store = tmp_path / "m.zarr"
    r = CliRunner().invoke(app, ["map", *args, "--store", str(store)])
    assert r.exit_code == 2
    assert r.output.startswith(f"error: {message}") and r.output.count("\n") == 1, r.output  # no progress bar
    assert not store.exists()


def test_cli_counts_the_points_not_settled(reference, tmp_path):
    n = int(maps.not_settled(reference).sum())
    assert n > 0  # the small map's transient is short: some of its records are not settled
    args = ["map", "--preset", "chen2026-chord", *CLI_AXES, *CLI_SMALL, "--store", str(tmp_path / "m.zarr")]
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0, r.output
    assert f"{n} of 24 points not settled; their records' halves disagree: a longer --transient" in r.output
    r = CliRunner().invoke(app, [*args, "--resume", "--json"])
    assert json.loads(r.stdout)["not_settled_points"] == n


def test_plot_parameter_map_hatches_points_not_settled(reference):
    fig = map_figure.plot_parameter_map(reference, x="omega", y="mu")
    unsettled = maps.not_settled(reference).values
    for ax in fig.axes[:2]:
        hatched = [p for p in ax.patches if p.get_hatch() == map_figure.NOT_SETTLED_HATCH]
        assert len(hatched) == unsettled.sum()
        om, mu = np.nonzero(unsettled)  # dims (omega, mu)
        expected = zip(reference.omega.values[om], reference.mu.values[mu], strict=True)

        def covers(p, x, y):  # (a cell at the edge of the allowed range is clipped: not centred)
            (x0, y0), (x1, y1) = p.get_xy(), (p.get_x() + p.get_width(), p.get_y() + p.get_height())
            return x0 <= x <= x1 and y0 <= y <= y1

        assert all(any(covers(p, x, y) for p in hatched) for x, y in expected)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert f"not settled ({unsettled.sum()} of {unsettled.size}): class uncertain" in labels


def test_map_cells_stay_inside_the_allowed_range(reference):
    """μ = 0 is the first row: its cell starts at μ = 0, not below (nor a torque below 0)."""
    assert map_figure.axis_limits("mu") == (0.0, 0.5) and map_figure.axis_limits("load_torque")[0] == 0.0
    fig = map_figure.plot_parameter_map(reference, x="omega", y="mu")
    for ax in fig.axes[:2]:
        lo, hi = ax.get_ylim()
        assert lo == 0.0 and hi == pytest.approx(0.125)
    np.testing.assert_allclose(map_figure.cell_edges([0.0, 1.0, 3.0], (0.0, 2.5)), [0.0, 0.5, 2.0, 2.5])
    np.testing.assert_allclose(map_figure.cell_edges([3.0, 1.0], (0.0, 10.0)), [4.0, 2.0, 0.0])


def test_plot_parameter_map_marks_the_papers_mu(reference):
    fig = map_figure.plot_parameter_map(reference, x="omega", y="mu", mark_y=0.1)
    ax1, ax2 = fig.axes[:2]
    assert ax1.get_xlabel().startswith("dimensionless mesh frequency") and "μ" in ax1.get_ylabel()
    dashed = [ln for ln in ax1.lines if ln.get_linestyle() == "--" and list(ln.get_ydata()) == [0.1, 0.1]]
    assert dashed
    labels = [t.get_text() for t in ax1.get_legend().get_texts()]
    assert set(reference.motion.values.ravel()) <= set(labels) and "paper: μ = 0.1" in labels
    assert fig.axes[-1].get_ylabel() == "disengagement ratio (%)"  # the colour bar


@pytest.mark.parametrize(
    "sets, mark",
    [([], 0.1), (["meta.name=mine"], None), (["pair.pinion.z=25", "pair.gear.z=31"], None)],
    ids=["paper", "renamed", "own-pair"],
)
def test_map_marks_the_papers_mu_only_for_the_papers_config(tmp_path, monkeypatch, sets, mark):
    from geardyn.cli.map import run_map
    from geardyn.config import resolve

    drawn = []

    def spy(ds, **kw):
        drawn.append(kw["mark_y"])
        return plot(ds, **kw)

    plot = map_figure.plot_parameter_map
    monkeypatch.setattr(map_figure, "plot_parameter_map", spy)
    axes = {"omega": np.linspace(0.96, 0.97, 2), "mu": [0.05, 0.1]}
    run_map(resolve("chen2026-chord", sets=sets), tmp_path / "m.zarr", axes, transient=10, record=8)
    assert drawn == [mark]


# -- a real cluster ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def client():
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=logging.ERROR
    )
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_cluster_map_is_identical_to_local(system, reference, client, tmp_path):
    ds = maps.parameter_map(
        system, {"omega": OMEGA, "mu": MU}, executor=client, store=tmp_path / "c.zarr", **SMALL
    )
    assert ds.attrs["executor"].startswith("tcp://") and ds.attrs["chunks_computed"] == 3
    workers = json.loads(ds.attrs["chunk_workers"])
    assert all(w.split(":")[-1] != str(os.getpid()) for w in workers)  # computed in the workers
    assert_same_map(ds, reference)


def test_inputs_are_scattered_once_not_sent_per_task(system, client):
    plan = maps.plan_map(system, {"omega": OMEGA, "mu": MU}, **SMALL)
    runner = maps._Dask(client, plan, 1)
    try:
        assert len(client.who_has(runner.plan_future)[runner.plan_future.key]) == 2  # on every worker
        futures = [runner.submit(c, 0) for c in range(plan.n_chunks)]
        client.gather(futures)

        def dependencies(dask_scheduler, keys):
            return [[d.key for d in dask_scheduler.tasks[k].dependencies] for k in keys]

        deps = client.run_on_scheduler(dependencies, keys=[f.key for f in futures])
        assert deps == [[runner.plan_future.key]] * plan.n_chunks  # each task names the plan only
    finally:
        runner.close(wait=True)


HEAVY = dict(transient=1000, record=32, chunk_points=16)  # 6 chunks of ≈ 0.8 s
HEAVY_AXES = {"omega": np.linspace(0.94, 1.0, 16), "mu": np.linspace(0.0, 0.15, 6)}


def test_killing_a_worker_mid_study_loses_nothing(system, client, tmp_path):
    local = maps.parameter_map(system, HEAVY_AXES, **HEAVY)
    killed = []

    def progress(done, total):
        if done == 1 and not killed:  # one chunk in: the other worker is busy with the next
            busy = [w for w, tasks in client.processing().items() if tasks]
            pid = client.run(os.getpid, workers=[busy[0]])[busy[0]]
            os.kill(pid, signal.SIGKILL)  # the process dies with its chunk; its nanny restarts it
            killed.append(busy[0])

    ds = maps.parameter_map(
        system, HEAVY_AXES, executor=client, store=tmp_path / "k.zarr", progress=progress, **HEAVY
    )
    assert killed and killed[0] not in client.scheduler_info()["workers"]  # it really died
    assert ds.attrs["chunks_computed"] == ds.attrs["chunks_total"] == 6
    assert bool(ds.computed.all())
    assert_same_map(ds, local)


def test_cli_with_a_local_cluster(reference, tmp_path):
    store = tmp_path / "w.zarr"
    args = [
        "map",
        "--preset",
        "chen2026-chord",
        *CLI_AXES,
        *CLI_SMALL,
        "--store",
        str(store),
        "--workers",
        "2",
    ]
    r = CliRunner().invoke(app, [*args, "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["executor"].startswith("tcp://") and s["chunks_computed"] == 3
    assert_same_map(maps.open_map(store), reference)


def test_map_and_bifurcation_classify_alike_by_default(system):
    """One set of classification defaults (transient, record, Lyapunov periods, tolerance) for
    every sweep: a default map row and a default bifurcation sweep give the same classes."""
    import inspect

    from geardyn.engine.options import CLASSIFICATION

    for fn in (maps.parameter_map, maps.plan_map, bifurcation):
        params = inspect.signature(fn).parameters
        assert {k: params[k].default for k in CLASSIFICATION} == CLASSIFICATION, fn.__name__
    omega = [0.955, 0.96, 0.975, 0.99]
    row = maps.parameter_map(system, {"omega": omega, "mu": [system.mu]}).isel(mu=0)
    bif = bifurcation(system, omega, chain_length=64, warmup=8).sel(direction="up")  # the map's layout
    np.testing.assert_array_equal(row.motion_code.values, bif.motion_code.values)
    assert set(bif.motion.values) & {"chaotic", "P-2"}, bif.motion.values  # not "aperiodic"
