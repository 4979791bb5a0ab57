"""What a run leaves in its --out, through the real `geardyn` executable: an interrupted run
none of its result files (only the work --resume continues), a refused one no --out at all, a
rerun the same behaviour in every subcommand, a damaged store a message naming it and the
remedy; every saved dataset re-plots and says where it came from."""

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from geardyn.io.datasets import read_netcdf

GEARDYN = [sys.executable, "-m", "geardyn"]
#: Popen arguments for a child that Ctrl-C must reach (a background shell ignores SIGINT).
SIGINT_DEFAULT = {"preexec_fn": lambda: signal.signal(signal.SIGINT, signal.SIG_DFL)}
SWEEP = ["--transient", "16", "--record", "16", "--lyapunov", "0"]
GRID = ["--omega", "0.95:0.96:3"]

#: Per subcommand: a small run (its --out appended) whose writing takes long enough to be
#: interrupted midway. `plot` re-plots the response of `response_nc`.
RUNS = {
    "tvms": ["tvms", "--mu", "0", "--mu", "0.05", "--mu", "0.1", "--mu", "0.15"],
    "response": ["response", "--periods", "20000"],
    "disengagement": ["disengagement", "--periods", "2000000"],
    "bifurcation": ["bifurcation", *GRID, *SWEEP, "--stiffness", "dtvms", "--stiffness", "fttvms"],
    "frequency-response": ["frequency-response", *GRID, "--transient", "16", "--record", "16"],
    "orbit": ["orbit", "--omega", "0.9"],
    "continue": ["continue", "--from", "0.9", "--to", "0.91", "--step", "0.005"],
    "damage": ["damage", "--crack-depth", "0,0.001", "--revolutions", "2", "--transient", "2"],
    "compare": ["compare", "chen2026", "chen2026-paper-stiffness", *GRID],
    "plot": ["plot"],
    "paper": ["paper", "--quick", "--one-basis"],
    "calibrate": ["calibrate", "--budget", "400"],
    "map": ["map", "--axis", "omega=0.95:0.96:3", "--axis", "mu=0:0.1:4", *SWEEP],
    "basins": ["basins", "--preset", "ks1991", "--omega", "0.7", "--resolution", "100"],
}
#: What an interrupted run may keep in --out: the work its --resume (or rerun) continues.
KEPT = {"calibrate": {"evaluations.jsonl"}}  # (and every command's checkpoint folders)
#: The runs that write one result file, when they end: interrupted once this file is there.
SINGLE = {
    "disengagement": ".geardyn.lock",
    # their files appear together within the last half second (a race to catch them there)
    "damage": ".geardyn.lock",
    "continue": ".geardyn.lock",
    "calibrate": "evaluations.jsonl",
    "basins": "checkpoint_basins/basins.json",  # its files are written once the map is done
}


def geardyn(*args, timeout=300) -> subprocess.CompletedProcess:
    return subprocess.run([*GEARDYN, *map(str, args)], capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def response_nc(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("response")
    r = geardyn("response", "--periods", "400", "--out", out)
    assert r.returncode == 0, r.stderr
    return out / "response.nc"


def where_of(command: str, out: Path) -> list:
    """Where a run writes: its --out (`map`: its --store inside, and the figure's --out)."""
    return ["--store", out / "m.zarr", "--out", out] if command == "map" else ["--out", out]


def args_of(command: str, out: Path, response_nc: Path) -> list:
    extra = [response_nc] if command == "plot" else []
    return [*RUNS[command], *extra, *where_of(command, out)]


def written(out: Path) -> list[Path]:
    """Every file under `out` but the lock (temporary files and checkpoints included)."""
    return [p for p in out.rglob("*") if p.is_file() and p.name != ".geardyn.lock"] if out.exists() else []


def outputs(out: Path) -> list[Path]:
    """The files of results begun under `out`, under their names or temporary ones."""
    return [p for p in written(out) if not any(part.startswith("checkpoint") for part in p.parts)]


def results(out: Path) -> list[str]:
    """The files under `out` that look like results: named, outside the checkpoints."""
    return sorted(str(p.relative_to(out)) for p in outputs(out) if not p.name.startswith("."))


@pytest.mark.parametrize("command", list(RUNS))
def test_an_interrupted_run_leaves_no_result_file(command, tmp_path, response_nc):
    """SIGINT once the run has written its first result file whole and begun another (for
    `disengagement`, `damage` and `continue`, whose files appear at the end, a second into its
    computation;
    `calibrate`, one at the end, once its log is there): exit 130, no result file, no temporary
    file, and the console says so."""
    out = tmp_path / "out"
    run = subprocess.Popen(
        [*GEARDYN, *map(str, args_of(command, out, response_nc))],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        **SIGINT_DEFAULT,
    )
    deadline = time.monotonic() + 120
    while run.poll() is None and time.monotonic() < deadline:
        if command in SINGLE and (out / SINGLE[command]).exists():
            time.sleep(1.0)
            break
        if len(outputs(out)) >= 2:
            break
        time.sleep(0.002)
    run.send_signal(signal.SIGINT)
    code, err = run.wait(timeout=60), run.stderr.read()
    assert code == 130, (code, err[-2000:])
    assert "Traceback" not in err
    assert not [r for r in results(out) if not kept(command, r)], results(out)
    assert not [p for p in written(out) if ".tmp" in p.name], "temporary files are removed"
    assert f"no result of this run was written to {out}" in err, err


#: Per long-running subcommand: a request estimated above sizing.ANNOUNCE_S (so that its first
#: line, the estimate, comes at once) that runs for tens of seconds or more, its --out appended
#: (map: its --store, in --out).
LONG = {
    "response": ["response", "--transient", "2000000", "--periods", "100"],
    "disengagement": ["disengagement", "--periods", "2000000"],
    "bifurcation": ["bifurcation", "--omega", "0.9:1.0:4000"],
    "frequency-response": ["frequency-response", "--omega", "0.5:1.5:4000"],
    "orbit": ["orbit", "--omega", "0.005", "--period", "128"],
    "continue": ["continue", "--from", "0.9", "--to", "1.2", "--step", "0.0005"],
    "damage": ["damage", "--crack-depth", "0:0.002:400", "--transient", "200"],
    "map": ["map", "--axis", "omega=0.9:1.0:400", "--axis", "mu=0:0.1:10"],
    "compare": ["compare", "chen2026", "ks1991", "--omega", "0.5:1.5:3000"],
    "calibrate": ["calibrate", "--budget", "400"],
    "paper": ["paper", "--quick", "--one-basis"],
    "basins": ["basins", "--omega", "0.96", "--resolution", "200"],
}


def interrupted(cmd: list[str], ready, stdout=subprocess.DEVNULL) -> tuple[int, float, str]:
    """Run cmd, wait for `ready(run)`, send SIGINT: (exit code, seconds from SIGINT to exit,
    stderr). Its stderr is a pipe, its stdout `stdout` (`ready` reads them)."""
    run = subprocess.Popen(cmd, stdout=stdout, stderr=subprocess.PIPE, text=True, **SIGINT_DEFAULT)
    try:
        ready(run)
        sent = time.monotonic()
        run.send_signal(signal.SIGINT)
        code = run.wait(timeout=30)
        took = time.monotonic() - sent
    finally:
        run.kill()
    return code, took, run.stderr.read()


@pytest.mark.parametrize("command", list(LONG))
def test_ctrl_c_ends_every_long_run_within_a_second(command, tmp_path):
    """Every subcommand that can run long, at a size that runs for tens of seconds: SIGINT a
    second after its first line (the estimate, at once): exit 130 within INTERRUPT_S (a second,
    and half a second for a shared machine), a message, and no result file (only the work
    --resume continues: checkpoints, the map's store, the calibration log)."""
    from tests.test_sizing import INTERRUPT_S, first_line

    out = tmp_path / "out"

    def ready(run):
        first = first_line(run.stderr)
        assert first.startswith("estimate: "), first
        time.sleep(1.0)  # inside its work
        assert run.poll() is None, run.stderr.read()

    code, took, err = interrupted([*GEARDYN, *map(str, [*LONG[command], *where_of(command, out)])], ready)
    assert code == 130 and "interrupted" in err and "Traceback" not in err, (code, err[-2000:])
    assert took < INTERRUPT_S, f"{took:.2f} s after SIGINT"
    assert not [r for r in results(out) if not kept(command, r)], results(out)
    assert not [p for p in written(out) if ".tmp" in p.name], "temporary files are removed"


#: A console run whose interpreter shutdown waits 5 s for a thread, as any run's can wait for a
#: library's threads: the window where a Ctrl-C used to land in the shutdown.
SLOW_SHUTDOWN = """
import sys, threading, time
threading.Thread(target=time.sleep, args=(5,)).start()  # not a daemon: the shutdown joins it
sys.argv = ["geardyn", "tvms", "--mu", "0.1", "--out", sys.argv[1]]
from geardyn.cli.main import main
code = main()
print("ended", flush=True)
sys.exit(code)
"""


def test_ctrl_c_after_the_command_ended_exits_with_its_code_at_once(tmp_path):
    """SIGINT once the command has ended (results written), during the interpreter's shutdown:
    the process exits at once with the command's code (0), no traceback ("Exception ignored in
    threading._shutdown … KeyboardInterrupt" and exit 0 or −2 before)."""

    def ready(run):
        assert "ended\n" in iter(run.stdout.readline, "")  # (after the command's own output)

    cmd = [sys.executable, "-c", SLOW_SHUTDOWN, str(tmp_path / "out")]
    code, took, err = interrupted(cmd, ready, stdout=subprocess.PIPE)
    assert code == 0 and "Traceback" not in err and "Exception ignored" not in err, (code, err[-2000:])
    assert took < 1.0, f"{took:.2f} s after SIGINT"
    assert (tmp_path / "out" / "tvms.nc").is_file()


def kept(command: str, result: str) -> bool:
    """Whether a file an interrupted run left in its --out is work its --resume continues."""
    return result in KEPT.get(command, set()) or (command == "map" and result.startswith("m.zarr/"))


def test_an_interrupted_rerun_leaves_the_earlier_results_whole(tmp_path):
    out = tmp_path / "out"
    first = geardyn("response", "--periods", "200", "--out", out)
    assert first.returncode == 0, first.stderr
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    run = subprocess.Popen(
        [*GEARDYN, "response", "--periods", "20000", "--out", str(out)],
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
        **SIGINT_DEFAULT,
    )
    while run.poll() is None and not any(".tmp" in p.name for p in out.iterdir()):
        time.sleep(0.002)
    run.send_signal(signal.SIGINT)
    code, err = run.wait(timeout=60), run.stderr.read()
    assert code == 130, (code, err[-2000:])  # (a rare other code seen once: its message kept)
    assert f"the {len(before)} files there are an earlier run's" in err
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before


# -- refused input: no --out ------------------------------------------------------------------
REFUSED = {
    "tvms": ["tvms", "--order", "0"],
    "response": ["response", "--periods", "-1"],
    "disengagement": ["disengagement", "--periods", "0"],
    "bifurcation": ["bifurcation", "--omega", "0.95,0.96", "--record", "2"],
    "frequency-response": ["frequency-response", "--omega", "0.95,0.96", "--record", "2"],
    "orbit": ["orbit", "--period", "0"],
    "continue": ["continue", "--from", "0.9", "--to", "0.9"],
    "damage": ["damage", "--crack-depth", "0,0.001", "--samples", "2"],
    "compare": ["compare", "chen2026", "ks1991", "--what", "nosuch"],
    "plot": ["plot", "missing.nc"],
    "paper": ["paper", "--set", "system.nosuch=1"],
    "calibrate": ["calibrate", "--budget", "0"],
}


@pytest.mark.parametrize("command", list(REFUSED))
def test_a_refused_run_creates_no_out(command, tmp_path):
    out = tmp_path / "a" / "out"
    r = geardyn(*REFUSED[command], "--out", out)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert not (tmp_path / "a").exists()


# -- rerunning into the same --out ------------------------------------------------------------
SMALL = {
    "tvms": ["tvms", "--mu", "0.05"],
    "response": ["response", "--periods", "64", "--transient", "16"],
    "disengagement": ["disengagement", "--periods", "64", "--transient", "16"],
    "bifurcation": ["bifurcation", *GRID, *SWEEP],
    "frequency-response": ["frequency-response", *GRID, "--transient", "16", "--record", "16"],
    "orbit": ["orbit", "--omega", "0.9"],
    "continue": ["continue", "--from", "0.9", "--to", "0.905", "--step", "0.005"],
    "damage": ["damage", "--crack-depth", "0,0.001", "--revolutions", "1", "--transient", "1"],
    "compare": ["compare", "chen2026", "chen2026-paper-stiffness", *GRID, "--what", "bifurcation"],
    "plot": ["plot"],
    "calibrate": ["calibrate", "--budget", "1", "--popsize", "1"],
}


@pytest.fixture(scope="module")
def first_runs(tmp_path_factory, response_nc) -> dict[str, tuple[Path, float]]:
    """Each SMALL run once: command → (its --out, when it ended)."""
    runs = {}
    for command, args in SMALL.items():
        out = tmp_path_factory.mktemp(command)
        r = geardyn(*args, *([response_nc] if command == "plot" else []), "--out", out)
        assert r.returncode == 0, (command, r.stderr)
        runs[command] = out, time.time()
    return runs


@pytest.mark.parametrize("command", list(SMALL))
def test_a_rerun_into_the_same_out_replaces_the_finished_result(command, first_runs, response_nc):
    """Every subcommand, run again into its --out without --resume/--overwrite: the second run
    succeeds and its files are new (written after the first run ended)."""
    out, ended = first_runs[command]
    extra = [response_nc] if command == "plot" else []
    again = geardyn(*SMALL[command], *extra, "--out", out, "--json")
    assert again.returncode == 0, again.stderr
    files = [out / f for f in json.loads(again.stdout).get("files", []) if f != "evaluations.jsonl"]
    files = files or [out / "best.json"]
    assert files and all(f.stat().st_mtime >= ended for f in files), files


def test_a_map_rerun_replaces_a_finished_store(tmp_path):
    store = tmp_path / "m.zarr"
    args = ["map", "--axis", "omega=0.95:0.96:2", "--axis", "mu=0,0.1", *SWEEP, "--store", store, "--json"]
    assert geardyn(*args).returncode == 0
    again = geardyn(*args)
    assert again.returncode == 0, again.stderr
    s = json.loads(again.stdout)
    assert s["chunks_computed"] == s["chunks_total"] and s["chunks_reused"] == 0


# -- a damaged store: its name and the remedy ----------------------------------------------------
def damage_bytes(f: Path) -> None:
    f.write_bytes(b"\x28\xb5\x2f\xfd garbage, not what was written")


def assert_names_the_remedy(r: subprocess.CompletedProcess, store: Path, remedy: str) -> None:
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    assert "Traceback" not in r.stderr and "damaged" in r.stderr, r.stderr
    assert str(store) in r.stderr and remedy in r.stderr, r.stderr


@pytest.fixture(scope="module")
def map_store(tmp_path_factory) -> Path:
    store = tmp_path_factory.mktemp("map") / "m.zarr"
    r = geardyn(*MAP, "--store", store)
    assert r.returncode == 0, r.stderr
    return store


MAP = ["map", "--axis", "omega=0.95:0.96:2", "--axis", "mu=0,0.1", *SWEEP]


@pytest.mark.parametrize("damaged", ["zarr.json", "chunk_checksum/c/0", "chunk_wall_time_s/c/0"])
def test_a_damaged_map_store_is_named_with_the_remedy(damaged, map_store, tmp_path):
    store = tmp_path / "m.zarr"
    shutil.copytree(map_store, store)
    damage_bytes(store / damaged)
    assert_names_the_remedy(geardyn(*MAP, "--store", store, "--resume"), store, "--overwrite")
    assert geardyn(*MAP, "--store", store, "--overwrite").returncode == 0


@pytest.mark.parametrize("command", ["bifurcation", "frequency-response", "compare"])
def test_a_damaged_sweep_manifest_is_named_with_the_remedy(command, first_runs, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(first_runs[command][0], out)
    manifest = sorted(out.glob("checkpoint*/manifest.json"))[0]
    manifest.write_text("")
    args = [*SMALL[command], "--out", out]
    assert_names_the_remedy(geardyn(*args, "--resume"), manifest.parent, "--overwrite")
    assert geardyn(*args, "--overwrite").returncode == 0


def test_a_damaged_calibration_log_is_named_and_a_cut_last_line_redone(tmp_path):
    out = tmp_path / "out"
    args = ["calibrate", "--budget", "2", "--popsize", "1", "--out", out, "--json"]
    first = geardyn(*args)
    assert first.returncode == 0, first.stderr
    log = out / "evaluations.jsonl"
    lines = log.read_text().splitlines()
    log.write_text("\n".join([*lines[:-1], lines[-1][: len(lines[-1]) // 2]]))  # an append cut short
    again = geardyn(*args, "--resume")  # the log of an interrupted search: continued on request
    assert again.returncode == 0, again.stderr

    def best(run):  # (its wall time aside)
        return {k: v for k, v in json.loads(run.stdout)["best"].items() if k != "seconds"}

    assert best(again) == best(first)
    assert len(log.read_text().splitlines()) == len(lines)
    log.write_text("{ not json\n" + log.read_text())
    assert_names_the_remedy(geardyn(*args), log, "remove it")


# -- every saved dataset re-plots and carries its provenance ------------------------------------
PROVENANCE = ("geardyn_version", "created", "python", "config_json")


def test_every_saved_dataset_replots_and_names_its_origin(first_runs, tmp_path):
    """Each subcommand's NetCDF results (checkpoints aside): `geardyn plot FILE` draws it, and
    its attributes carry the version, the creation time, the config and the model's JSON."""
    saved = sorted(f for out, _ in first_runs.values() for f in out.glob("*.nc"))
    made_by = {f.parent.name.rstrip("0123456789") for f in saved}
    assert made_by >= {"tvms", "response", "bifurcation", "frequency-response", "orbit", "continue", "damage"}
    for k, f in enumerate(saved):
        attrs = read_netcdf(f).attrs
        missing = [a for a in PROVENANCE if a not in attrs]
        assert not missing, (f, missing)
        assert any(a in attrs for a in ("GearBearingSystem_json", "GearPair_json")), f
        r = geardyn("plot", f, "--out", tmp_path / f"plot{k}")
        assert r.returncode == 0, (f, r.stderr)
