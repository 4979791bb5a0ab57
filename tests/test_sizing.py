"""Every request sized before it runs (memory, disk, time), and Ctrl-C within a second at any size.

Through the real executable in a subprocess: the sizes are refused or announced before --out
exists, and an interrupt is a signal to the process, as a terminal sends it."""

import glob
import json
import math
import os
import select
import signal
import subprocess
import sys
import time

import pytest

from geardyn import config
from geardyn.engine.options import RESPONSE_TRANSIENT
from geardyn.jobs import commands as jobs

GEARDYN = [sys.executable, "-m", "geardyn"]
#: A child that receives Ctrl-C as from a terminal (a runner may start the tests ignoring it).
SIGINT_DEFAULT = {"preexec_fn": lambda: signal.signal(signal.SIGINT, signal.SIG_DFL)}
#: Seconds a refused request may take: the imports and the sizing itself (a skeleton of the
#: result), on a loaded machine; a request that starts instead runs for hours and times out.
REFUSAL_S = 60


def first_line(stream, timeout: float = REFUSAL_S) -> str:
    """The first stderr line of a run that is not one of its config's warnings (chen2026 warns of
    its extrapolated fillet), or "" if none came within timeout seconds."""
    deadline = time.monotonic() + timeout
    while True:
        ready, _, _ = select.select([stream], [], [], max(0.0, deadline - time.monotonic()))
        line = stream.readline() if ready else ""
        if not line.startswith("warning: "):
            return line


def geardyn(*args, memory="100M", timeout=REFUSAL_S):
    env = {**os.environ, "GEARDYN_MEMORY_LIMIT": memory}
    return subprocess.run([*GEARDYN, *args], capture_output=True, text=True, env=env, timeout=timeout)


@pytest.mark.parametrize(
    "args",
    [
        ["bifurcation", "--omega", "0.9:1.0:1000000"],
        ["frequency-response", "--omega", "0.9:1.0:1000000"],
        ["damage", "--crack-depth", "0:0.002:1000000"],
        ["response", "--periods", "20000"],
        ["compare", "chen2026", "ks1991", "--omega", "0.9:1.0:1000000"],
    ],
    ids=lambda a: a[0],
)
def test_request_above_the_memory_limit_is_refused_before_out_exists(tmp_path, args):
    out = tmp_path / "out"
    r = geardyn(*args, "--out", str(out))
    assert r.returncode == 2, r.stderr
    assert "GEARDYN_MEMORY_LIMIT = 100M" in r.stderr and "of memory" in r.stderr
    assert "Traceback" not in r.stderr
    assert not out.exists()


@pytest.mark.parametrize(
    "args, what",
    [
        (["orbit", "--omega", "0.9"], "the P-1 orbit at Ω = 0.9"),
        (["continue", "--from", "0.9", "--to", "0.95"], "the P-1 branch from Ω = 0.9 to 0.95"),
        (["calibrate", "--budget", "1", "--popsize", "1"], "7 evaluations"),
        (["paper", "--quick", "--one-basis"], "the report"),
    ],
    ids=lambda a: a[0] if isinstance(a, list) else "",
)
def test_orbits_and_studies_are_sized_too(tmp_path, args, what):
    """`orbit`, `continue`, `calibrate` and `paper` are sized before they run, as the others:
    above the limit (here 1 kB), refused with their estimate and no --out."""
    out = tmp_path / "out"
    r = geardyn(*args, "--out", str(out), memory="1K")
    assert r.returncode == 2, r.stderr
    assert what in r.stderr and "of memory" in r.stderr and "GEARDYN_MEMORY_LIMIT = 1K" in r.stderr, r.stderr
    assert not out.exists()


@pytest.mark.parametrize(
    "args",
    [["orbit", "--omega", "0.001", "--period", "256"], ["continue", "--from", "0.001", "--to", "0.01"]],
)
def test_a_long_orbit_or_branch_is_announced_at_once(tmp_path, args):
    """At Ω = 0.001 a mesh period spans 1000 natural periods: minutes, announced before any work."""
    p = subprocess.Popen(
        [*GEARDYN, *args, "--out", str(tmp_path / "o")], stderr=subprocess.PIPE, text=True, **SIGINT_DEFAULT
    )
    try:
        line = first_line(p.stderr)
        assert line.startswith("estimate: the P-") and " min" in line, line
    finally:
        p.send_signal(signal.SIGINT)
        p.communicate(timeout=30)


def test_map_above_the_memory_limit_is_refused_naming_the_store(tmp_path):
    store = tmp_path / "maps" / "m.zarr"
    r = geardyn("map", "--axis", "omega=0.9:1.0:10000000", "--axis", "mu=0:0.1:3", "--store", str(store))
    assert r.returncode == 2, r.stderr
    assert "30000000 points" in r.stderr and "GEARDYN_MEMORY_LIMIT" in r.stderr
    assert not store.parent.exists()


def test_disk_above_the_free_space_is_refused(monkeypatch, tmp_path):
    from geardyn.jobs import sizing

    monkeypatch.setattr(sizing, "free_space", lambda place: 10**6)
    big = sizing.Estimate("a request", memory=1, disk=2 * 10**6, seconds=1)
    why = sizing.refusal(big, tmp_path / "o")
    assert "2 MB on disk" in why and "1 MB free at --out" in why
    assert sizing.refusal(sizing.Estimate("a request", 1, 10**5, 1), tmp_path / "o") is None


def test_long_request_is_announced_at_once(tmp_path):
    """10^9 periods (hours): the estimate is on stderr before any work, and Ctrl-C ends it."""
    out = tmp_path / "d"
    p = subprocess.Popen(
        [*GEARDYN, "disengagement", "--periods", "1000000000", "--out", str(out)],
        stderr=subprocess.PIPE,
        text=True,
        **SIGINT_DEFAULT,
    )
    try:
        line = first_line(p.stderr)  # (it printed nothing before but warnings)
        periods = 1_000_000_000 + RESPONSE_TRANSIENT  # the record and the default transient
        assert line.startswith(f"estimate: {periods} periods") and " h" in line, line
    finally:
        p.send_signal(signal.SIGINT)
        p.communicate(timeout=30)
    assert p.returncode == 130


def test_response_estimate_is_the_size_of_its_files(tmp_path):
    """The estimate from the dataset's layout against the files of a small run: the NetCDF file
    within 10 % (its header and attributes on top), the CSV within a factor 1.5 (numbers print
    shorter or longer than the average field)."""
    from geardyn.jobs import sizing

    out = tmp_path / "r"
    periods, samples, stride = 200, 64, 2
    r = geardyn(
        "response",
        "--periods",
        str(periods),
        "--samples",
        str(samples),
        "--csv-stride",
        str(stride),
        "--transient",
        "50",
        "--out",
        str(out),
        memory="8G",
    )
    assert r.returncode == 0, r.stderr
    system = jobs.system_of(config.resolve(None, None, None))
    parts = sizing.response(system, 0.992, 50, periods, samples, stride).parts
    assert (out / "response.nc").stat().st_size == pytest.approx(parts["response.nc"], rel=0.1)
    csv = (out / "time_series.csv").stat().st_size
    assert 1 / 1.5 < csv / parts["time_series.csv"] < 1.5
    rows = (out / "time_series.csv").read_text().count("\n")
    assert rows == 1 + math.ceil(periods * samples / stride)  # the header, every other sample


@pytest.mark.parametrize("preset", ["chen2026", "ks1991"])  # the 3-DOF form, the torsional one
def test_the_known_layout_of_a_response_is_its_datasets(preset):
    """Sizing counts a response's bytes from its layout (engine.simulate.RESPONSE_LAYOUT), no
    response built: the numbers of a built one, byte for byte, and its table's columns."""
    from geardyn.engine.simulate import response_bytes, response_columns, simulate
    from geardyn.io.datasets import table_of

    system = jobs.system_of(config.resolve(preset, None, None))
    ds = simulate(system, omega=0.9, transient=20, periods=30, samples_per_period=8)
    numbers = {k: v for k, v in {**ds.coords, **ds.data_vars}.items() if v.dtype.kind in "fiub"}
    n_state = ds.sizes["state"]
    assert response_bytes(n_state, dict(ds.sizes)) == sum(v.nbytes for v in numbers.values())
    assert response_columns(n_state) == len(table_of(ds, "time")[0])


def test_the_api_and_the_cli_refuse_a_response_by_one_estimate(tmp_path):
    """`gd.simulate`'s memory check (engine.options.check_memory) and the CLI's sizing use one
    estimate (engine.options.response_memory): refused by both above it, by neither at it."""
    from geardyn.engine.simulate import simulate
    from geardyn.jobs import sizing

    system = jobs.system_of(config.resolve(None, None, None))
    estimate = sizing.response(system, 0.9, 10, 400, 64, None)
    with pytest.raises(MemoryError, match="record fewer periods or samples"):
        simulate(
            system,
            omega=0.9,
            transient=10,
            periods=400,
            samples_per_period=64,
            memory_limit=estimate.memory - 1,
        )
    simulate(
        system, omega=0.9, transient=10, periods=400, samples_per_period=64, memory_limit=estimate.memory
    )
    r = geardyn(
        "response",
        "--omega",
        "0.9",
        "--transient",
        "10",
        "--periods",
        "400",
        "--samples",
        "64",
        "--no-csv",
        "--out",
        str(tmp_path / "r"),
        memory=str(estimate.memory - 1),
    )
    assert r.returncode == 2 and "more memory than the limit" in r.stderr, r.stderr
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize(
    "estimate",
    [
        lambda s, om: sizing_of().response(s, om, 100, 100_000, 2, None),
        lambda s, om: sizing_of().disengagement(om, 100, 1000),
        lambda s, om: sizing_of().bifurcation([s], [om, om * 1.01], 1, 900, 200),
        lambda s, om: sizing_of().frequency_response(s, [om, om * 1.01], 2, 500, 100),
        lambda s, om: sizing_of().damage(om, 3, 19, 20, 8, 64),
        lambda s, om: sizing_of().parameter_map(100, 900, None, [om, om * 1.01]),
    ],
    ids=["response", "disengagement", "bifurcation", "frequency-response", "damage", "map"],
)
def test_the_time_of_a_period_grows_as_omega_falls(estimate):
    """A mesh period spans 1/Ω natural periods, and the solver's steps follow the natural
    dynamics: the estimated time of a period at Ω = 0.3 is about twice that at Ω = 1 (measured
    2.25 for a plain period, 2.5 in a sweep; less for a response, whose files cost the same at any
    Ω), at Ω = 2 about 0.7 of it (0.63, 0.71); the constant
    cost per period of before gave 1."""
    system = jobs.system_of(config.resolve(None, None, None))
    low, mid, high = (estimate(system, om).seconds for om in (0.3, 1.0, 2.0))
    assert 1.4 < low / mid < 2.6 and 1.1 < mid / high < 1.6, (low, mid, high)  # (response: its files)


def sizing_of():
    from geardyn.jobs import sizing

    return sizing


@pytest.mark.slow
@pytest.mark.parametrize("omega", [0.3, 0.5, 1.0, 2.0])
def test_the_time_estimate_is_about_right_across_omega(omega, tmp_path):
    """The estimate of a long trajectory against its core time, within a factor of 3 either way
    (measured within 1.4: 19.6, 17.9, 8.7, 5.5 µs per period at Ω = 0.3, 0.5, 1, 2, estimated 18,
    13.3, 9.5, 7.2 µs)."""
    from geardyn.jobs import sizing

    periods = 50_000
    r = geardyn(
        "disengagement",
        "--omega",
        str(omega),
        "--periods",
        str(periods),
        "--transient",
        "100",
        "--json",
        "--out",
        str(tmp_path / "d"),
        memory="8G",
    )
    assert r.returncode == 0, r.stderr
    took = json.loads(r.stdout)["core_time_s"]
    estimated = sizing.disengagement(omega, 100, periods).seconds
    assert 1 / 3 < estimated / took < 3, (estimated, took)


def test_response_no_csv_writes_no_time_series(tmp_path):
    out = tmp_path / "r"
    r = geardyn(
        "response", "--periods", "20", "--transient", "10", "--no-csv", "--out", str(out), memory="8G"
    )
    assert r.returncode == 0, r.stderr
    assert (out / "response.nc").exists() and not (out / "time_series.csv").exists()


def test_csv_stride_below_one_is_refused(tmp_path):
    r = geardyn("response", "--csv-stride", "0", "--out", str(tmp_path / "r"), memory="8G")
    assert r.returncode == 2 and "--csv-stride" in r.stderr and "≥ 1" in r.stderr
    assert not (tmp_path / "r").exists()


#: Ctrl-C must end a command within a second; the test allows half a second more for a CI
#: machine shared with other jobs (the interpreter's exit alone takes ~0.1 s there).
INTERRUPT_S = 1.5


@pytest.mark.parametrize("command", ["bifurcation", "frequency-response"])
def test_interrupt_of_a_large_sweep_ends_within_a_second(tmp_path, command):
    """10^6 values: large enough that its partial dataset takes seconds to build and write
    (9 s after Ctrl-C before), allowed: a record of 8 periods keeps it to ~1 GB, and the memory
    limit is raised (only a small part of the estimate is held when the interrupt comes)."""
    out = tmp_path / "s"
    args = [*GEARDYN, command, "--omega", "0.9:1.0:1000000", "--record", "8", "--out", str(out)]
    env = {**os.environ, "GEARDYN_MEMORY_LIMIT": "64G"}
    p = subprocess.Popen(
        args, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env, **SIGINT_DEFAULT
    )
    deadline = time.monotonic() + 120
    while not glob.glob(f"{out}/checkpoint*/manifest.json") and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(1.0)  # inside the sweep
    sent = time.monotonic()
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    took = time.monotonic() - sent
    assert p.returncode == 130, err
    assert "interrupted: finished chains are kept" in err
    assert took < INTERRUPT_S, f"{took:.2f} s after SIGINT"


#: A --scheduler that does not answer fails within this, from the command's start to its exit.
SCHEDULER_S = 5.0


@pytest.fixture
def silent_address():
    """The address of a port that takes no connection: a listener whose backlog is full, so
    that a connect waits unanswered, as on an unroutable or firewalled host."""
    import socket

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(0)
    port = server.getsockname()[1]
    queued = []
    for _ in range(4):
        c = socket.socket()
        c.setblocking(False)
        try:
            c.connect(("127.0.0.1", port))
        except BlockingIOError:
            pass
        queued.append(c)
    time.sleep(0.2)
    yield f"tcp://127.0.0.1:{port}"
    for c in [*queued, server]:
        c.close()


@pytest.mark.parametrize("which", ["refused", "silent"])
def test_scheduler_that_does_not_answer_fails_within_5_s(tmp_path, which, request):
    """A plain TCP connect to the address comes before dask.distributed's import (seconds under
    load): a refused address fails at once (within a second of the start-up; it waited for dask's
    3 s before, 5.2 s in all on a loaded machine), one that does not answer when the wait is up;
    exit 2, the address named, no store."""
    address = "tcp://127.0.0.1:9" if which == "refused" else request.getfixturevalue("silent_address")
    store = tmp_path / "maps" / "m.zarr"
    started = time.monotonic()
    geardyn("--version")
    startup = time.monotonic() - started
    started = time.monotonic()
    r = geardyn("map", "--axis", "omega=0.9:1.0:4", "--store", str(store), "--scheduler", address)
    took = time.monotonic() - started
    assert r.returncode == 2 and f"--scheduler {address}: cannot connect" in r.stderr, r.stderr
    assert took < (startup + 1.0 if which == "refused" else SCHEDULER_S), (
        f"{took:.2f} s ({startup:.2f} s start-up)"
    )
    assert not store.parent.exists()


def test_sweep_estimate_is_the_size_of_its_dataset(tmp_path):
    """The sweep's estimate from its skeleton against bifurcation_dtvms.nc of a small run:
    within 15 % (the variables' storage was within 1 % of it; the file adds ~0.1 MB of HDF5
    headers, string heaps and attributes)."""
    from geardyn.jobs import sizing

    n, record = 1000, 16
    r = geardyn(
        "bifurcation",
        "--omega",
        f"0.9:1.0:{n}",
        "--transient",
        "20",
        "--record",
        str(record),
        "--lyapunov",
        "0",
        "--out",
        str(tmp_path),
        memory="8G",
    )
    assert r.returncode == 0, r.stderr
    system = jobs.system_of(config.resolve(None, None, None))
    expected = sizing.sweep_dataset_bytes(system, n, 1, record)
    assert (tmp_path / "bifurcation_dtvms.nc").stat().st_size == pytest.approx(expected, rel=0.15)
