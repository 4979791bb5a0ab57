"""Output directories: the run fingerprint, atomic result files, the lock; and through the real
`geardyn` executable: resume after another run into the same --out, two runs on one --out at
once, `disengagement --out`."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import dask.array as da
import numpy as np
import pytest
import xarray as xr

from geardyn.figures import plots
from geardyn.io import outdir
from geardyn.io.datasets import read_netcdf, write_netcdf
from tests.test_bad_input import SIGINT_DEFAULT

GEARDYN = str(Path(sys.executable).with_name("geardyn"))


# -- fingerprint ----------------------------------------------------------------------------
def test_fingerprint_names_the_inputs_and_the_version(monkeypatch):
    import geardyn._core

    key = outdir.fingerprint("system", np.array([0.9, 1.0]), {"b": 1, "a": 2})
    assert key == outdir.fingerprint("system", np.array([0.9, 1.0]), {"a": 2, "b": 1})
    assert len(key) == 16
    assert outdir.fingerprint("ab", "c") != outdir.fingerprint("a", "bc")  # parts are framed
    assert key != outdir.fingerprint("system", np.array([0.9, 1.0], dtype=np.float32), {"b": 1, "a": 2})
    monkeypatch.setattr(geardyn._core, "__version__", "9.9.9")  # the version that computed
    assert key != outdir.fingerprint("system", np.array([0.9, 1.0]), {"b": 1, "a": 2})


# -- atomic files ---------------------------------------------------------------------------
def test_a_write_that_fails_midway_leaves_no_file(tmp_path):
    target = tmp_path / "result.csv"
    with pytest.raises(RuntimeError), outdir.atomic(target) as tmp:
        tmp.write_text("half a ")
        raise RuntimeError("disk full")
    assert list(tmp_path.iterdir()) == []  # neither the result nor the temporary file
    outdir.write_text(target, "old\n")
    with pytest.raises(RuntimeError), outdir.atomic(target) as tmp:
        tmp.write_text("new, but incomplete")
        raise RuntimeError("killed")
    assert target.read_text() == "old\n" and list(tmp_path.iterdir()) == [target]


def test_netcdf_and_figures_are_written_atomically(tmp_path):
    def lost(block):
        raise RuntimeError("worker lost")

    failing = da.map_blocks(lost, da.zeros(6, chunks=3), dtype=float)  # fails once the file is open
    bad = xr.Dataset({"a": ("t", np.arange(6.0)), "x": ("t", failing)})
    with pytest.raises(RuntimeError, match="worker lost"):
        write_netcdf(bad, tmp_path / "bad.nc")
    good = xr.Dataset({"x": ("t", np.arange(3.0))})
    write_netcdf(good, tmp_path / "good.nc")
    np.testing.assert_array_equal(read_netcdf(tmp_path / "good.nc").x, good.x)
    fig, ax = plots.figure()
    ax.plot([0, 1], [0, 1])

    def broken(path, **kw):
        Path(path).write_bytes(b"\x89PNG half")
        raise OSError("no space left on device")

    fig.savefig = broken
    with pytest.raises(OSError, match="no space"):
        plots.save(fig, tmp_path / "fig.png")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["good.nc"]


# -- the lock -------------------------------------------------------------------------------
def test_lock_refuses_a_second_writer_and_is_released(tmp_path):
    out = tmp_path / "out"
    with outdir.lock(out):
        assert (out / outdir.LOCK_NAME).read_text() == f"{os.getpid()}\n"
        with pytest.raises(outdir.DirectoryBusy, match=rf"{out} is being written .*\(pid {os.getpid()}\)"):
            outdir.lock(out).__enter__()
        assert outdir.result_files(out) == []  # the lock is not a result
    assert not (out / outdir.LOCK_NAME).exists()
    with outdir.lock(out):  # free again
        pass


def test_the_lock_of_a_dead_run_is_taken_over(tmp_path):
    out = tmp_path / "out"
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time; from geardyn.io.outdir import lock\n"
            "lock(sys.argv[1]).__enter__(); print('held', flush=True); time.sleep(60)",
            str(out),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(outdir.DirectoryBusy, match=rf"\(pid {holder.pid}\)"):
            outdir.lock(out).__enter__()
    finally:
        holder.kill()  # SIGKILL: no clean-up, the lock file stays with its pid
        holder.wait()
    assert (out / outdir.LOCK_NAME).read_text().strip() == str(holder.pid)
    with outdir.lock(out):
        assert (out / outdir.LOCK_NAME).read_text().strip() == str(os.getpid())


# -- the command line, as a user runs it ------------------------------------------------------
SWEEP = ["bifurcation", "--omega", "0.95:1.0:96", "--transient", "100", "--record", "32"]
SWEEP += ["--lyapunov", "0", "--threads", "1", "--json"]  # 6 segments of 16 values, ≈ 0.2 s each
TORQUE_25 = ["--set", "system.load_torque=25"]


def geardyn(*args, timeout=120):
    return subprocess.run([GEARDYN, *args], capture_output=True, text=True, timeout=timeout)


def geardyn_at_once(*commands, timeout=120) -> list[tuple[int, str]]:
    """(exit code, stderr) of each command, run concurrently."""
    runs = [
        subprocess.Popen([GEARDYN, *c], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        for c in commands
    ]
    return [(p.wait(timeout=timeout), p.stderr.read()) for p in runs]


def chain_of_other_run(folder: Path, owner: str) -> Path | None:
    """The first chain file in `folder` written by a run other than `owner`."""
    f = folder / "up_00000.npz"
    try:
        with np.load(f) as z:
            return f if str(z["fingerprint"]) != owner else None
    except (OSError, ValueError, KeyError, EOFError):
        return None


def test_resume_after_another_run_in_the_same_out_returns_this_run(tmp_path):
    """Run A completes into --out; run B (another load torque) is refused there with --resume;
    without it B replaces A's finished result and is interrupted (SIGINT) once its first chain
    is written; then B and A are refused without --resume/--overwrite (the interrupted work is
    never silently lost), and `B --resume` equals an uninterrupted B, not A."""
    out, clean = tmp_path / "out", tmp_path / "clean"
    uninterrupted = subprocess.Popen(
        [GEARDYN, *SWEEP, *TORQUE_25, "--out", str(clean)], stdout=subprocess.PIPE
    )
    a = geardyn(*SWEEP, "--out", str(out))
    assert a.returncode == 0, a.stderr
    assert uninterrupted.wait(timeout=120) == 0
    run_a = read_netcdf(out / "bifurcation_dtvms.nc")
    folder = out / "checkpoint_dtvms"
    r = geardyn(*SWEEP, *TORQUE_25, "--resume", "--out", str(out))
    assert r.returncode == 2 and f"{folder} holds a sweep checkpoint of other inputs" in r.stderr
    assert "Traceback" not in r.stderr
    owner_a = json.loads((folder / "manifest.json").read_text())["fingerprint"]
    b = subprocess.Popen(
        [GEARDYN, *SWEEP, *TORQUE_25, "--out", str(out)],
        stderr=subprocess.PIPE,
        text=True,
        **SIGINT_DEFAULT,
    )
    deadline = time.monotonic() + 60
    while chain_of_other_run(folder, owner_a) is None and b.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    b.send_signal(signal.SIGINT)
    assert b.wait(timeout=60) == 130, b.stderr.read()
    assert "--resume" in b.stderr.read()
    kept = len(list(folder.glob("up_*.npz")))
    assert 1 <= kept < 6, kept  # interrupted after its first chain, A's chains discarded
    refusals = ((TORQUE_25, "an interrupted sweep checkpoint of these"), ([], "a sweep checkpoint of other"))
    for inputs, held in refusals:
        r = geardyn(*SWEEP, *inputs, "--out", str(out))
        assert r.returncode == 2 and f"{folder} holds {held} inputs" in r.stderr, r.stderr
    r = geardyn(*SWEEP, *TORQUE_25, "--resume", "--out", str(out))
    assert r.returncode == 0, r.stderr
    resumed, whole = read_netcdf(out / "bifurcation_dtvms.nc"), read_netcdf(clean / "bifurcation_dtvms.nc")
    for v in whole.data_vars:
        np.testing.assert_array_equal(resumed[v].values, whole[v].values, err_msg=v)
    same_as_a = np.all(resumed.final_state.values == run_a.final_state.values, axis=-1)
    assert not same_as_a.any()  # none of A's values


def test_two_runs_on_one_out_the_second_refuses_with_the_pid(tmp_path):
    out = tmp_path / "out"
    first = subprocess.Popen(
        [GEARDYN, *SWEEP[:2], "0.95:1.0:4000", *SWEEP[3:], "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        lock = out / outdir.LOCK_NAME
        deadline = time.monotonic() + 60
        while not (lock.exists() and lock.read_text().strip()) and time.monotonic() < deadline:
            time.sleep(0.01)
        busy = f"{out} is being written by another geardyn run (pid {first.pid})"
        response = ["response", "--periods", "4", "--transient", "4", "--out", str(out)]
        for code, err in geardyn_at_once([*SWEEP, "--out", str(out)], response):
            assert code == 2 and busy in err
            assert "Traceback" not in err and "BlockingIOError" not in err
    finally:
        first.send_signal(signal.SIGINT)
        first.wait(timeout=60)
    assert not lock.exists()  # released on Ctrl-C


def test_disengagement_writes_its_result_to_out(tmp_path):
    out = tmp_path / "d"
    r = geardyn(
        "disengagement",
        "--omega",
        "0.97",
        "--periods",
        "200",
        "--transient",
        "20",
        "--out",
        str(out),
        "--json",
    )
    assert r.returncode == 0, r.stderr
    printed = json.loads(r.stdout)
    written = json.loads((out / "disengagement.json").read_text())
    assert printed["files"] == ["disengagement.json"] == sorted(p.name for p in out.iterdir())
    assert written == {
        k: v for k, v in printed.items() if k not in ("command", "out", "files", "wall_time_s")
    }
    assert written["periods"] == 200 and 0 <= written["disengagement_ratio"] <= 1
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    r = geardyn("disengagement", "--periods", "4", "--transient", "4", "--out", str(a_file))
    assert r.returncode == 2 and f"cannot write to {a_file}: it (or a folder above it) is a file" in r.stderr
    assert "Traceback" not in r.stderr


def test_an_interrupted_write_stays_an_interrupt(tmp_path):
    """Ctrl-C inside a writer that fails again while it unwinds (np.savez's zipfile: "can't close
    the ZIP file while there is an open writing handle") is a KeyboardInterrupt for the caller
    (the CLI's exit 130), not that second error; the half-written file is gone and the target
    untouched."""
    import zipfile

    from geardyn.io.outdir import atomic

    target = tmp_path / "chain.npz"
    with pytest.raises(KeyboardInterrupt), atomic(target) as tmp:
        with zipfile.ZipFile(tmp, "w") as z:
            handle = z.open("a", "w")  # open when the interrupt comes, as inside np.savez
            handle.write(b"x")
            raise KeyboardInterrupt
    assert not target.exists() and list(tmp_path.iterdir()) == []
    with pytest.raises(ValueError, match="plain"), atomic(target):
        raise ValueError("plain")  # any other failure stays what it is


def assert_runs_preloading(tmp_path, code: str, slow: dict[str, float]) -> None:
    """Run `code` in a fresh process that can import the modules `slow` (name → seconds its
    import sleeps, then READY = True), written to `tmp_path`; it must exit 0."""
    for name, seconds in slow.items():
        (tmp_path / f"{name}.py").write_text(f"import time\ntime.sleep({seconds})\nREADY = True\n")
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=60)
    assert r.returncode == 0, r.stderr


def test_the_dataset_modules_are_imported_once_the_preloads_are_awaited(tmp_path):
    """A preload's imports are finished before this thread imports the same package
    (`io.await_preloads`, called before a dataset is built): a module whose import takes 0.5 s,
    preloaded in a fresh process, is complete when the wait returns, and no thread is left."""
    slow = {"slow_module": 0.5}
    code = (
        "import sys, threading\n"
        "from geardyn.io.datasets import await_preloads, preload, _PRELOADING\n"
        "preload(['slow_module'])\n"
        "assert 'slow_module' not in sys.modules or not getattr(sys.modules['slow_module'], 'READY', False)\n"
        "await_preloads()\n"
        "assert sys.modules['slow_module'].READY and not _PRELOADING\n"
        "assert not [t for t in threading.enumerate() if t.name == 'geardyn-preload']\n"
    )
    assert_runs_preloading(tmp_path, code, slow)


def test_an_interrupted_run_does_not_wait_for_a_slow_preload(tmp_path):
    """The wait of an interrupted run is bounded (`await_preloads(timeout)`): a preload still
    importing (a module whose import takes 3 s) is reported as such after the timeout, not
    joined; waiting without a timeout then finds it complete."""
    slow = {"slower_module": 3.0}
    code = (
        "import sys, time\n"
        "from geardyn.io.datasets import await_preloads, preload, _PRELOADING\n"
        "preload(['slower_module'])\n"
        "t = time.monotonic()\n"
        "assert await_preloads(0.2) is False and _PRELOADING\n"
        "assert time.monotonic() - t < 1.0, time.monotonic() - t\n"
        "assert await_preloads() is True and sys.modules['slower_module'].READY and not _PRELOADING\n"
    )
    assert_runs_preloading(tmp_path, code, slow)


def test_threads_can_wait_for_the_preloads_at_once(tmp_path):
    """Several threads waiting at once (sweeps building datasets on threads) all return once the
    preload is done, none fails (the list of preloads is joined, not popped, by each)."""
    slow = {"slowest_module": 0.5}
    code = (
        "import sys, threading\n"
        "from geardyn.io.datasets import await_preloads, preload, _PRELOADING\n"
        "preload(['slowest_module'])\n"
        "got = []\n"
        "ts = [threading.Thread(target=lambda: got.append(await_preloads())) for _ in range(8)]\n"
        "[t.start() for t in ts]; [t.join() for t in ts]\n"
        "assert got == [True] * 8 and sys.modules['slowest_module'].READY and not _PRELOADING, got\n"
    )
    assert_runs_preloading(tmp_path, code, slow)
