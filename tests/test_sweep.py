"""gd.bifurcation: classification, a period-doubling cascade against shooting, the separation
onset against the closed-form linear response, coexisting attractors, determinism, resume."""

import contextlib
import json
import re

import numpy as np
import pytest
import xarray as xr

import geardyn as gd
from geardyn import _core
from geardyn.analysis.sweep import bifurcation, context, diagram, motion_name
from geardyn.analysis.sweep import speculative as speculative_run


@pytest.fixture(scope="module")
def paper():
    return gd.GearBearingSystem.from_preset("chen2026-chord")


@pytest.fixture(scope="module")
def cascade(paper):
    """Torsional backlash oscillator (constant stiffness, TE forcing) with a period-doubling
    cascade P-2 → P-4 → P-8 as Ω decreases through ≈ 1.18."""
    return paper.with_(
        stiffness="constant",
        form="torsional",
        mu=0.0,
        te_amplitude=3e-6,
        mesh_damping_ratio=0.03,
        load_torque=10.0,
    )


# -- classification of synthetic sections ---------------------------------------------------
def _classify(points, lyapunov=None):
    pts = np.asarray(points, dtype=float)
    code, _, _, _ = _core.assess(pts, np.zeros((0, len(_core.BATCH_COLUMNS))), lyapunov)
    return motion_name(code)


@pytest.mark.parametrize("n", [1, 2, 4])
def test_periodic_sections(n):
    k = np.arange(300) % n
    assert _classify(np.column_stack([np.sin(1.7 * k) + 3, np.cos(k)])) == f"P-{n}"


def test_quasi_periodic_and_chaotic_sections():
    k = np.arange(300)
    theta = 2 * np.pi * k * (np.sqrt(5) - 1) / 2  # an irrational rotation: a closed curve
    rotation = np.column_stack([np.cos(theta), np.sin(theta)])
    assert _classify(rotation, lyapunov=0.0) == "quasi-periodic"
    x = np.empty(300)
    x[0] = 0.3
    for i in range(1, 300):  # the logistic map at r = 4
        x[i] = 4 * x[i - 1] * (1 - x[i - 1])
    logistic = np.column_stack([x, x**2])
    assert _classify(logistic, lyapunov=np.log(2)) == "chaotic"
    # without a Lyapunov exponent: "aperiodic", no guess from the spectrum
    assert _classify(rotation) == _classify(logistic) == "aperiodic"


# -- the period-doubling cascade -----------------------------------------------------------
def _two_period_map(system, omega, x):
    ds = gd.simulate(
        system,
        omega=omega,
        transient=0,
        periods=2,
        samples_per_period=0,
        initial_state=x,
        rtol=1e-12,
        atol=1e-14,
        record_events=False,
    )
    return np.asarray(ds.attrs["final_state"])


def _p2_multipliers(system, omega, guess):
    """Shooting on the 2-period stroboscopic map with a finite-difference Jacobian (an
    independent reference: no classification, no sweep)."""
    x = np.asarray(guess, dtype=float)
    for _ in range(30):
        fx = _two_period_map(system, omega, x)
        jac = np.empty((2, 2))
        for i in range(2):
            h = np.zeros(2)
            h[i] = 1e-6
            jac[:, i] = (_two_period_map(system, omega, x + h) - _two_period_map(system, omega, x - h)) / 2e-6
        step = np.linalg.solve(jac - np.eye(2), fx - x)
        x = x - step
        if np.max(np.abs(step)) < 1e-11:
            break
    return np.sort(np.linalg.eigvals(jac).real), x


def test_period_doubling_located_within_1e3(cascade):
    # reference: the P-2 orbit's multiplier through −1, by bisection on Ω
    guess = bifurcation(cascade, [1.2], transient=1000, record=8, lyapunov_periods=0).final_state.values[0, 0]
    lo, hi = 1.176, 1.192
    _, x = _p2_multipliers(cascade, hi, guess)
    for _ in range(14):  # to ~1e-6
        mid = 0.5 * (lo + hi)
        mu, x_mid = _p2_multipliers(cascade, mid, x)
        if mu[0] < -1:
            lo = mid
        else:
            hi, x = mid, x_mid
    omega_pd = 0.5 * (lo + hi)
    # the sweep, down from the P-2 window, with continuation
    grid = np.round(np.arange(1.205, 1.165, -5e-4), 6)
    ds = bifurcation(
        cascade, grid, transient=2000, record=64, direction="down", lyapunov_periods=0, chain_length=1000
    )
    motion = ds.motion.sel(direction="down").values
    omegas = ds.omega.values
    assert set(motion[omegas > omega_pd + 1e-3]) == {"P-2"}
    first_p4 = omegas[np.flatnonzero(motion == "P-4").max()]
    assert abs(first_p4 - omega_pd) < 1e-3, (first_p4, omega_pd)


# -- separation onset of the linear response ------------------------------------------------
def test_up_sweep_separates_at_the_closed_form_onset(paper):
    from scipy.optimize import brentq

    from tests.test_dynamics import linear_response, static_part

    sys = paper.with_(stiffness="constant", mu=0.0, load_torque=10.0, te_amplitude=2e-6)
    f = sys.dimensionless()["load"]
    # always in contact while min(δ − b) = f − |Δ̂| > 0: onset where |Δ̂(Ω)| = f
    grid = np.linspace(0.3, 1.2, 91)
    amp = np.array([abs(linear_response(sys, w)[3]) for w in grid])
    i = np.flatnonzero(amp > f)[0]
    assert i > 0, "the grid must start below the onset"
    onset = brentq(lambda w: abs(linear_response(sys, w)[3]) - f, grid[i - 1], grid[i], xtol=1e-12)
    # start on the linear steady state at the first Ω, then continue up
    w0 = onset - 0.02
    y1, y2, x, _ = linear_response(sys, w0)
    s1, s2, sx = static_part(sys)
    y0 = [s1 + y1.real, s2 + y2.real, sx + x.real, -w0 * y1.imag, -w0 * y2.imag, -w0 * x.imag]
    omegas = np.concatenate([np.linspace(w0, onset - 1e-4, 9), [onset + 1e-3]])
    ds = bifurcation(
        sys,
        omegas,
        transient=300,
        record=50,
        lyapunov_periods=0,
        chain_length=100,
        initial_state=y0,
        rtol=1e-10,
        atol=1e-12,
    )
    ratio = ds.disengagement_ratio.sel(direction="up").values
    assert np.all(ratio[:-1] == 0.0) and ratio[-1] > 0.0


# -- coexistence, determinism, resume ----------------------------------------------------------
def test_up_and_down_keep_coexisting_attractors(cascade):
    # below the primary resonance: a non-impacting and an impacting P-1 coexist (softening)
    grid = np.round(np.linspace(0.38, 0.56, 19), 4)
    ds = bifurcation(
        cascade, grid, transient=500, record=64, direction="both", lyapunov_periods=0, chain_length=100
    )
    up, down = (ds.disengagement_ratio.sel(direction=d).values for d in ("up", "down"))
    differ = np.flatnonzero(np.abs(up - down) > 0.01)
    assert differ.size > 0, "expected a hysteresis band"
    # independent check at one Ω of the band: long runs from the two sweeps' final states
    i = differ[len(differ) // 2]
    runs = [
        gd.simulate(
            cascade,
            omega=float(grid[i]),
            transient=2000,
            periods=200,
            samples_per_period=0,
            initial_state=ds.final_state.sel(direction=d).values[i],
        )
        for d in ("up", "down")
    ]
    ratios = sorted(r.attrs["disengagement_ratio"] for r in runs)
    assert ratios[0] == 0.0 and ratios[1] > 0.1, ratios


def test_bit_identical_with_one_or_two_threads(paper):
    grid = np.linspace(0.95, 1.0, 12)
    kw = dict(transient=100, record=40, direction="both", chain_length=4, lyapunov_periods=50)
    a = bifurcation(paper, grid, threads=1, **kw)
    b = bifurcation(paper, grid, threads=2, **kw)
    for v in a.data_vars:
        np.testing.assert_array_equal(a[v].values, b[v].values, err_msg=v)


def test_interrupt_and_resume_equal_one_run(paper, tmp_path):
    grid = np.linspace(0.95, 1.0, 12)
    kw = dict(transient=100, record=40, direction="both", chain_length=3, lyapunov_periods=20, threads=1)
    whole = bifurcation(paper, grid, **kw)
    calls = []

    def stop_after_one(done, total):  # after the first core call: the up sweep's 4 chains
        calls.append(done)
        if len(calls) == 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        bifurcation(paper, grid, checkpoint=tmp_path / "cp", progress=stop_after_one, **kw)
    partial = xr.open_dataset(tmp_path / "cp" / "partial.nc", engine="h5netcdf").load()
    assert 0 < len(sum(__import__("json").loads(partial.attrs["completed_chains"]).values(), [])) < 8
    resumed = bifurcation(paper, grid, checkpoint=tmp_path / "cp", resume=True, **kw)
    for v in whole.data_vars:
        np.testing.assert_array_equal(whole[v].values, resumed[v].values, err_msg=v)


def test_parameter_sweep_and_contact_loss_section(paper):
    ds = bifurcation(
        paper,
        0.97,
        parameter=("mu", [0.0, 0.05, 0.1]),
        transient=100,
        record=40,
        section="contact_loss",
        lyapunov_periods=0,
    )
    assert list(ds.mu.values) == [0.0, 0.05, 0.1] and ds.attrs["parameter"] == "mu"
    b = paper.half_backlash
    d = ds.section_delta.values[np.isfinite(ds.section_delta.values)]
    assert d.size > 0 and np.allclose(d, b, rtol=1e-8)  # contact is lost at δ = b


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(omega=[]), "omega"),
        (dict(omega=[0.9, -1.0]), "omega"),
        (dict(omega=[1.0], section="x"), "section"),
        (dict(omega=[1.0], direction="sideways"), "direction"),
        (dict(omega=[1.0], record=1), "record"),
        (dict(omega=0.9, parameter=("wings", [1, 2])), "parameter"),
        (dict(omega=0.9, parameter=("mu", [0.1, 0.9])), "mu"),
        (dict(omega=[1.0], resume=True), "checkpoint"),
    ],
)
def test_bad_sweep_input_refused(paper, kwargs, match):
    with pytest.raises(ValueError, match=match):
        bifurcation(paper, **kwargs)


def test_unbroken_continuation_equals_one_chain_and_resumes(paper, tmp_path):
    """The serial continuation (one chain, up and then back down, run in segments) equals a single
    core chain bit for bit, with any segment size; an interrupted run, serial or speculative (the
    default), resumes to the same dataset as the uninterrupted one."""
    grid = np.linspace(0.95, 1.0, 11)
    kw = dict(transient=80, record=32, direction="both", lyapunov_periods=20, threads=2)
    one = bifurcation(paper, grid, segment=100, speculative=False, **kw)
    cut = bifurcation(paper, grid, segment=3, speculative=False, **kw)
    for v in ("section_state", "motion_code", "disengagement_ratio", "lyapunov", "final_state"):
        np.testing.assert_array_equal(one[v].values, cut[v].values, err_msg=v)
    # a single chain in the core, by hand, from where the sweep's chain starts, up and back down
    start = json.loads(one.attrs["chain_json"])["start"]["state"]
    raw = _core.sweep_points(
        [paper.core] * 22,
        [*grid, *grid[::-1]],
        paper.static_state().tolist(),
        _core.Sweep(run=_core.Run(transient=80, periods=32), chain_length=22, lyapunov_periods=20),
        initial_states=[start],
    )
    np.testing.assert_array_equal(one.final_state.sel(direction="up").values, raw["final_state"][:11])
    np.testing.assert_array_equal(one.final_state.sel(direction="down").values, raw["final_state"][:10:-1])
    for speculative in (False, True):
        whole = bifurcation(paper, grid, segment=3, speculative=speculative, **kw)
        cp = tmp_path / f"cp{speculative}"
        with interrupted_after(2):
            bifurcation(paper, grid, segment=3, speculative=speculative, checkpoint=cp, **kw)
        resumed = bifurcation(
            paper, grid, segment=3, speculative=speculative, checkpoint=cp, resume=True, **kw
        )
        for v in whole.data_vars:
            np.testing.assert_array_equal(whole[v].values, resumed[v].values, err_msg=f"{v} {speculative}")


# -- a checkpoint belongs to one sweep ---------------------------------------------------------
CP_GRID = np.linspace(0.95, 1.0, 12)
CP = dict(transient=60, record=24, lyapunov_periods=0, segment=3, threads=1)  # 4 segments


@contextlib.contextmanager
def interrupted_after(saves: int, then=None):
    """Ctrl-C right after a sweep's `saves`-th checkpoint (its verified chains written), as a
    user's would land there; `then()` runs as the interrupt is raised."""
    real, seen = context.RunContext.saved, []

    def saved(self, with_dataset=True):
        real(self, with_dataset)
        seen.append(1)
        if len(seen) == saves:
            if then is not None:
                then()
            raise KeyboardInterrupt

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(context.RunContext, "saved", saved)
        with pytest.raises(KeyboardInterrupt):
            yield


def assert_same_sweep(a, b):
    for v in a.data_vars:
        np.testing.assert_array_equal(a[v].values, b[v].values, err_msg=v)


def test_speculative_sweep_bit_identical_with_one_or_two_threads(paper):
    """The default sweep (segments started from the coarse continuation and their seams checked,
    all in one core call whose tasks start as their inputs are known) gives the same bits on 1
    and 2 threads, Lyapunov exponents included."""
    kw = dict(transient=100, record=40, direction="both", segment=3, lyapunov_periods=50)
    one = bifurcation(paper, CP_GRID, threads=1, **kw)
    assert np.isfinite(one.lyapunov.values).any()
    assert_same_sweep(one, bifurcation(paper, CP_GRID, threads=2, **kw))


def test_speculative_core_call_refuses_inconsistent_lines(paper):
    run = _core.Run(transient=10, periods=8)
    opts, coarse = _core.Sweep(run=run, chain_length=2), _core.Sweep(run=run, chain_length=4)
    y0 = paper.static_state().tolist()
    lines = [[paper.core] * 4], [[0.96, 0.97, 0.98, 0.99]]
    with pytest.raises(ValueError, match="kept"):  # 2 segments, 3 entries
        _core.speculative_points(*lines, y0, opts, coarse, [[None, None, None]])
    with pytest.raises(ValueError, match="lines"):
        _core.speculative_points(*lines, y0, opts, coarse, [])
    got = _core.speculative_points(*lines, y0, opts, coarse, [[None, y0]])  # segment 1 kept
    values, checks = got[0]
    assert len(values["final_state"]) == 2 and checks["continued"].tolist() == [2]
    with pytest.raises(ValueError, match="segments"):
        _core.speculative_points(*lines, y0, opts, coarse, [[None, None]], segments=[[0, 4]])


def test_unconfirmed_speculations_give_the_serial_chain(paper, monkeypatch):
    """A segment whose speculation is never confirmed is computed by the true chain itself: with
    no speculation ever confirmed the speculative sweep is the serial chain, bit for bit."""
    monkeypatch.setattr(speculative_run, "SEAM_TOL", -1.0)
    kw = dict(transient=60, record=24, direction="both", segment=3, lyapunov_periods=20, threads=2)
    assert_same_sweep(
        bifurcation(paper, CP_GRID, **kw).drop_vars("speculative"),
        bifurcation(paper, CP_GRID, speculative=False, **kw).drop_vars("speculative"),
    )


def test_verified_segments_write_the_partial_dataset_once(paper, tmp_path, monkeypatch, netcdf_writes):
    """The speculative sweep is one core call that verifies every segment: the partial dataset (a
    whole NetCDF file) is written when the sweep ends, not also as each segment's chain file is,
    whether the speculations were confirmed or not."""
    for seam_tol in (None, -1.0):
        monkeypatch.setattr(speculative_run, "SEAM_TOL", seam_tol)
        netcdf_writes.clear()
        bifurcation(paper, CP_GRID, checkpoint=tmp_path / f"cp{seam_tol}", **CP)
        assert netcdf_writes == ["partial.nc"], seam_tol
        assert len(list((tmp_path / f"cp{seam_tol}").glob("up_*.npz"))) == 4


def test_resume_after_another_run_continues_this_run(paper, tmp_path):
    """Run A completes into a folder; run B (another load torque) is refused there with resume,
    replaces A's finished sweep without, is interrupted, refused as A is, and resumed: B's
    sweep, none of A's values."""
    other = paper.with_(load_torque=25.0)
    cp = tmp_path / "cp"
    a = bifurcation(paper, CP_GRID, checkpoint=cp, **CP)
    b = bifurcation(other, CP_GRID, **CP)
    with pytest.raises(ValueError, match="resume needs the inputs it was started with"):
        bifurcation(other, CP_GRID, checkpoint=cp, resume=True, **CP)
    with interrupted_after(1):
        bifurcation(other, CP_GRID, checkpoint=cp, **CP)
    assert len(list(cp.glob("up_*.npz"))) == 1  # A's chains are gone, B's first one is kept
    with pytest.raises(ValueError, match=re.escape(f"{cp} holds a sweep checkpoint of other inputs")):
        bifurcation(paper, CP_GRID, checkpoint=cp, **CP)
    resumed = bifurcation(other, CP_GRID, checkpoint=cp, resume=True, **CP)
    assert_same_sweep(resumed, b)
    same_as_a = np.all(resumed.final_state.values == a.final_state.values, axis=-1)
    assert not same_as_a.any()


def test_fresh_run_of_the_same_inputs_is_refused_not_guessed(paper, tmp_path, monkeypatch):
    cp = tmp_path / "cp"
    whole = bifurcation(paper, CP_GRID, **CP)
    with interrupted_after(2):
        bifurcation(paper, CP_GRID, checkpoint=cp, **CP)
    with pytest.raises(ValueError, match="an interrupted sweep checkpoint of these inputs: resume=True"):
        bifurcation(paper, CP_GRID, checkpoint=cp, **CP)
    with pytest.raises(ValueError, match="give one"):
        bifurcation(paper, CP_GRID, checkpoint=cp, resume=True, overwrite=True, **CP)
    assert_same_sweep(bifurcation(paper, CP_GRID, checkpoint=cp, resume=True, **CP), whole)
    assert json.loads((cp / "manifest.json").read_text())["complete"] is True
    # a finished sweep is a result: a fresh run replaces it, as overwrite does
    assert_same_sweep(bifurcation(paper, CP_GRID, checkpoint=cp, **CP), whole)
    assert_same_sweep(bifurcation(paper, CP_GRID, checkpoint=cp, overwrite=True, **CP), whole)

    def no_core(*args):
        raise AssertionError("a completed checkpoint is reused, not recomputed")

    monkeypatch.setattr(_core, "sweep_points", no_core)
    monkeypatch.setattr(_core, "speculative_points", no_core)
    assert_same_sweep(bifurcation(paper, CP_GRID, checkpoint=cp, resume=True, **CP), whole)


def test_damaged_chain_is_recomputed_and_a_foreign_one_refused(paper, tmp_path):
    kw = {**CP, "direction": "both"}
    whole = bifurcation(paper, CP_GRID, **kw)
    cp = tmp_path / "cp"
    with interrupted_after(5):
        bifurcation(paper, CP_GRID, checkpoint=cp, **kw)
    chains = sorted(cp.glob("*_*.npz"))
    assert len(chains) == 5  # the chain's first 5 segments: up, then back down
    data = chains[1].read_bytes()
    chains[1].write_bytes(data[: len(data) // 2])  # truncated, as by a full disk
    with pytest.warns(UserWarning, match="damaged"):
        resumed = bifurcation(paper, CP_GRID, checkpoint=cp, resume=True, **kw)
    assert_same_sweep(resumed, whole)
    # a chain file of another sweep under this sweep's name: never used
    other = tmp_path / "other"
    bifurcation(paper.with_(load_torque=25.0), CP_GRID, checkpoint=other, **kw)
    (other / chains[0].name).replace(chains[0])
    with pytest.raises(ValueError, match=re.escape(f"{chains[0]} belongs to another sweep")):
        bifurcation(paper, CP_GRID, checkpoint=cp, resume=True, **kw)


def test_an_interrupt_stays_an_interrupt_when_the_partial_dataset_cannot_be_written(
    paper, tmp_path, monkeypatch
):
    """Ctrl-C can land inside a half-done import the partial dataset needs: the finished chains
    are kept and the caller sees the KeyboardInterrupt, not the failure of that write."""
    import geardyn.io.datasets

    cp = tmp_path / "cp"

    def broken(*args, **kwargs):
        raise ImportError("partially initialized module")

    with interrupted_after(2, then=lambda: monkeypatch.setattr(geardyn.io.datasets, "write_netcdf", broken)):
        bifurcation(paper, CP_GRID, checkpoint=cp, **CP)
    assert len(list(cp.glob("up_*.npz"))) >= 2  # the chains resume needs
    monkeypatch.undo()
    assert_same_sweep(
        bifurcation(paper, CP_GRID, checkpoint=cp, resume=True, **CP), bifurcation(paper, CP_GRID, **CP)
    )


def test_dominant_runs_drop_isolated_values():
    from geardyn.analysis.intervals import Interval, dominant

    runs = [
        Interval("P-1", 0.95, 0.955, 100),
        Interval("quasi-periodic", 0.9551, 0.9551, 1),
        Interval("P-1", 0.9552, 0.956, 10),
        Interval("P-2", 0.9561, 0.965, 80),
    ]
    assert [(r.motion, r.start, r.end, r.count) for r in dominant(runs)] == [
        ("P-1", 0.95, 0.956, 110),
        ("P-2", 0.9561, 0.965, 80),
    ]


@pytest.mark.slow
@pytest.mark.parametrize("model", ["dtvms", "fttvms"])
def test_parallel_continuation_is_the_serial_chain(paper, model):
    """The default sweep (segments in parallel, each later one taken from its speculation only
    from the value where the true chain lands on the speculation's periodic orbit) against one
    serial chain, both directions, on the preset: every value periodic in both is the same orbit
    (period and Poincaré set within the classification tolerance), every value taken from a
    speculation has the serial chain's class, and the classes agree but where the chain leaves a
    chaotic band for the coexisting P-2 orbit (docs/model.md §5.10): there the values, computed by
    the true chain itself, inherit a round-off-sized difference of state from a confirmed
    speculation upstream, and the chaos ends a few values elsewhere, as the serial chain's own does
    under a 1 % change of rtol (9 values of the down sweep, DTVMS and FTTVMS alike): within one
    band of at most 20 values per direction, none taken from a speculation, none periodic in
    both."""
    from geardyn.analysis.intervals import same_section_set

    grid = np.linspace(0.95, 1.0, 201)
    kw = dict(direction="both", lyapunov_periods=0, threads=2, stiffness=model)
    serial = bifurcation(paper, grid, speculative=False, **kw)
    parallel = bifurcation(paper, grid, **kw)
    tol = float(json.loads(serial.attrs["parameters_json"])["classify"]["period_tol"])
    for d in ("up", "down"):
        s, p = serial.sel(direction=d), parallel.sel(direction=d)
        same_class = s.motion.values == p.motion.values
        assert same_class[p.speculative.values == 1].all(), d
        differ = np.flatnonzero(~same_class)
        assert differ.size == 0 or differ[-1] - differ[0] < 20, (d, grid[differ])
        for i in differ:
            periodic = int(s.motion_code.values[i]) > 0, int(p.motion_code.values[i]) > 0
            assert not all(periodic), (d, grid[i], s.motion.values[i], p.motion.values[i])
        for i in np.flatnonzero(same_class & (s.motion_code.values > 0)):
            n = int(s.motion_code.values[i])
            a = s.section_state.values[i][: int(s.section_count.values[i])][-n:]
            b = p.section_state.values[i][: int(p.section_count.values[i])][-n:]
            assert same_section_set(a, b, 2 * tol), (d, grid[i])  # each within tol of the orbit


def test_zero_threads_is_refused_not_read_as_all_cores():
    system = gd.GearBearingSystem.from_preset("chen2026-chord")
    with pytest.raises(ValueError, match="threads must be a positive integer, got 0"):
        gd.bifurcation(system, [0.95], transient=1, record=4, threads=0)


def test_a_speculative_sweep_reports_progress_while_the_core_computes(monkeypatch):
    """The whole speculative sweep is one core call: its progress comes from the core's count
    of finished values while the call runs, not all at once after it (as it once did)."""
    running = {"now": False}
    speculative_points = _core.speculative_points

    def watched(*args, **kwargs):
        running["now"] = True
        try:
            return speculative_points(*args, **kwargs)
        finally:
            running["now"] = False

    monkeypatch.setattr(_core, "speculative_points", watched)
    calls = []
    system = gd.GearBearingSystem.from_preset("chen2026-chord")
    omega = np.linspace(0.95, 1.0, 101)
    bifurcation(
        system,
        omega,
        transient=300,
        record=100,
        lyapunov_periods=0,
        threads=1,
        progress=lambda done, total: calls.append((running["now"], done, total)),
    )
    total = calls[-1][2]
    assert calls[-1][1:] == (total, total)
    assert any(during and 0 < done < total for during, done, _ in calls), calls
    assert [c[1] for c in calls] == sorted(c[1] for c in calls)  # never backwards


def test_an_interrupt_from_progress_inside_the_core_call_stops_it_and_resume_completes(paper, tmp_path):
    """Ctrl-C in a progress callback while the speculative core call runs (e.g. inside a progress
    bar's redraw) stops the call: KeyboardInterrupt, and a resume gives the uninterrupted sweep."""
    omega = np.linspace(0.95, 1.0, 101)
    kw = dict(transient=300, record=100, lyapunov_periods=0, threads=1)

    def stop(done, total):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        bifurcation(paper, omega, checkpoint=tmp_path / "cp", progress=stop, **kw)
    resumed = bifurcation(paper, omega, checkpoint=tmp_path / "cp", resume=True, **kw)
    assert_same_sweep(resumed, bifurcation(paper, omega, **kw))


# -- what a sweep knows: the serial chain, its start, its restarts -----------------------------
def _serial_chain(system, omegas, start, transient=500, record=200, **run):
    """One continuation chain over `omegas` in the order given, computed by hand in the core
    (one core chain, no segments, no speculation), from `start`."""
    run = _core.Run(transient=transient, periods=record, **run)
    options = _core.Sweep(run=run, chain_length=len(omegas), lyapunov_periods=0)
    return _core.sweep_points([system.core] * len(omegas), list(omegas), list(start), options)


@pytest.mark.parametrize("model", ["dtvms", "fttvms"])
def test_the_default_sweep_is_the_serial_chain_where_chaos_and_p2_coexist(paper, model):
    """Down through Ω = 0.972 → 0.957 the chaotic attractor coexists with the P-2 orbit, and where
    a chain falls out of the chaos depends on its own history: the default sweep (speculative
    segments of 8 values) must give the class of one serial chain, computed by hand, at every
    value, and say that it ran as verified segments and how many seams it recomputed. (Before,
    a segment was kept when its first value agreed, chaotic with chaotic, and its speculation
    fell onto the P-2 orbit elsewhere than the chain did.)"""
    system = paper.with_(stiffness=model)
    grid = np.linspace(0.957, 0.972, 61)
    y0 = system.static_state()
    kw = dict(direction="down", lyapunov_periods=0, threads=2, segment=8, initial_state=y0)
    ds = bifurcation(system, grid, **kw).sel(direction="down")
    serial = _serial_chain(system, grid[::-1], y0)["motion_code"][::-1]
    assert (serial > 0).any() and (serial < 0).any(), "the band holds periodic and aperiodic values"
    differ = np.flatnonzero(ds.motion_code.values != serial)
    assert differ.size == 0, (grid[differ], ds.motion.values[differ])
    assert ds.attrs["chain_layout"] == "verified segments"
    chain = json.loads(ds.attrs["chain_json"])["down"]
    assert chain["segments"] == 8 and 1 <= chain["speculated"] <= 7
    assert 0 <= chain["seams_recomputed"] <= chain["speculated"]
    assert chain["values_continued"] + int(ds.speculative.sum()) <= 8 * chain["speculated"]
    assert ds.attrs["seams_recomputed"] == chain["seams_recomputed"]
    # a value taken from a speculation is periodic (where it was confirmed, and after)
    assert np.all(ds.motion_code.values[ds.speculative.values == 1] > 0)


def test_the_chain_starts_outside_the_band_and_does_not_flip_with_rtol(paper):
    """From rest at Ω = 0.95 the preset falls into chaos, though a chain swept up from where the
    gears stay in contact is on an impacting P-1 orbit there: a sweep from the low end of this grid
    followed whichever its start gave. Now it leads in from below the grid, where its first values
    are settled P-1 in full contact: its first value is the orbit of a chain swept up by hand from
    Ω = 0.85 (in steps of its own), and the classes stay the same when rtol changes by 1 %."""
    from geardyn.analysis.intervals import same_section_set

    grid = np.linspace(0.95, 0.952, 9)
    kw = dict(record=100, lyapunov_periods=0, threads=2)
    a = bifurcation(paper, grid, rtol=1e-8, **kw).sel(direction="up")
    b = bifurcation(paper, grid, rtol=1.01e-8, **kw).sel(direction="up")
    np.testing.assert_array_equal(a.motion.values, b.motion.values)
    assert json.loads(a.attrs["chain_json"])["start"]["kind"] == "lead-in"
    # by hand: in full contact at 0.85 (checked), then up in steps of 0.0025 to the grid's low end
    hand = _serial_chain(paper, np.linspace(0.85, 0.95, 41), paper.static_state(), record=100)
    assert hand["motion_code"][0] == 1 and hand["disengagement_ratio"][0] == 0 and hand["settled"][0] == 1
    assert hand["motion_code"][-1] == 1 and a.motion.values[0] == "P-1"
    tol = json.loads(a.attrs["parameters_json"])["classify"]["period_tol"]
    sweep_orbit = a.section_state.values[0][: int(a.section_count.values[0])][-1:]
    assert same_section_set(sweep_orbit, hand["section"][-1][-1:, 2:], 2 * tol)


def test_a_chain_whose_first_values_are_not_settled_warns():
    system = gd.GearBearingSystem.from_preset("chen2026-chord")
    with pytest.warns(UserWarning, match=r"first values of the down chain \(Ω = 0\.97"):
        ds = bifurcation(
            system,
            [0.968, 0.97, 0.972],
            direction="down",
            transient=5,
            record=40,
            lyapunov_periods=0,
            initial_state=system.static_state(),
        )
    assert (ds.settled.values[0, -2:] != 1).any()


def test_values_after_a_failed_one_are_marked_restarted(monkeypatch, tmp_path):
    """A failed value (a step budget too small for Ω = 0.2) restarts its chain from the initial
    state: the values after it are those of a chain from the initial state (computed by hand),
    marked `restarted` in the dataset, and named in the console's lines."""
    from geardyn import config
    from geardyn.engine import options
    from geardyn.jobs import commands as jobs

    system = gd.GearBearingSystem.from_preset("chen2026-chord")

    def small_budget(method, rtol, atol):
        return options.solver(method, rtol, atol, max_steps_per_period=40)

    monkeypatch.setattr(diagram, "solver", small_budget)
    grid = [0.2, 0.9, 0.91, 0.92]
    kw = dict(transient=100, record=40, lyapunov_periods=0, initial_state=system.static_state())
    for speculative in (True, False):
        up = bifurcation(system, grid, speculative=speculative, segment=2, **kw).sel(direction="up")
        assert up.failure.values.tolist()[0] > 0 and up.failure.values[1:].tolist() == [0, 0, 0]
        assert up.restarted.values.tolist() == [0, 1, 1, 1]
        hand = _serial_chain(system, grid[1:], system.static_state(), transient=100, record=40)
        np.testing.assert_array_equal(up.final_state.values[1:], hand["final_state"])
    conf = config.resolve("chen2026-chord", None, None)
    s = jobs.bifurcation(conf, tmp_path, np.asarray(grid), transient=100, record=40, lyapunov_periods=0)
    notes = jobs.sweep_notes(s["models"]["dtvms"], "up", grid)
    assert any(n.startswith("3 values restarted (Ω = 0.9000–0.9200)") for n in notes), notes
