"""Every subcommand's --json, run small through the real executable, against the one schema of
common keys (docs/cli.md, "The --json summary"): command, config, out, files, wall_time_s, units
as key suffixes; and a failed command's {"error": …} on stdout with its exit code unchanged."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

TINY_SWEEP = ["--transient", "4", "--record", "8"]

#: subcommand → its arguments (a small run), --out or --store added by `run`.
RUNS = {
    "tvms": ["tvms"],
    "response": ["response", "--transient", "4", "--periods", "4", "--samples", "8"],
    "disengagement": ["disengagement", "--transient", "4", "--periods", "64"],
    "bifurcation": ["bifurcation", "--omega", "0.95:0.96:3", *TINY_SWEEP, "--lyapunov", "8"],
    "frequency-response": ["frequency-response", "--omega", "0.95:0.96:3", *TINY_SWEEP, "--lyapunov", "0"],
    "orbit": ["orbit", "--omega", "0.9"],
    "continue": ["continue", "--from", "0.9", "--to", "0.905", "--step", "0.005"],
    "map": ["map", "--axis", "omega=0.95:0.96:2", "--axis", "mu=0:0.1:2", *TINY_SWEEP],
    "damage": ["damage", "--crack-depth", "0,0.001", "--transient", "1", "--revolutions", "1"],
    "calibrate": ["calibrate", "--budget", "1", "--popsize", "1"],
    "compare": ["compare", "chen2026", "ks1991", "--what", "tvms"],
    "basins": ["basins", "--preset", "ks1991", "--omega", "0.7", "--resolution", "6"],
}

#: Quantities with a unit that a summary must name with its unit suffix (…_m, …_N, …_N_per_m).
UNSUFFIXED = {
    "mean_stiffness",
    "min_stiffness",
    "max_stiffness",
    "pitch_step",
    "pitch_step_of_stiffness",
    "dte_rms",
    "dte_mean",
    "dte_ptp",
    "mesh_force_max",
}


def geardyn(*args, cwd, timeout=300) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "geardyn", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=cwd)


def strict_json(text: str):
    def refuse(token):
        raise ValueError(f"non-strict JSON constant {token}")

    return json.loads(text, parse_constant=refuse)


def keys_of(value) -> set[str]:
    """Every key of a JSON value, at any depth."""
    if isinstance(value, dict):
        return set(value).union(*(keys_of(v) for v in value.values()))
    if isinstance(value, list):
        return set().union(*(keys_of(v) for v in value))
    return set()


def check_config(config, label: bool = False) -> None:
    assert isinstance(config, dict) and isinstance(config["name"], str) and config["name"]
    assert isinstance(config["source"], str)
    assert not label or isinstance(config["label"], str)


def check_common_keys(s: dict, command: str, out: Path, cwd: Path) -> None:
    """The schema of the keys every successful --json summary has."""
    assert s["command"] == command
    if command == "compare":
        assert len(s["config"]) == 2
        for c in s["config"]:
            check_config(c, label=True)
    elif command == "plot" and s["config"] is None:
        pass  # a result that does not say which config made it
    else:
        check_config(s["config"])
    assert (cwd / s["out"]).resolve() == out.resolve()
    assert s["files"] and s["files"] == sorted(s["files"])
    for f in s["files"]:  # relative to out, no lock or temporary file, and there
        assert not Path(f).is_absolute() and not Path(f).name.startswith("."), f
        assert (out / f).exists(), f
    assert (
        isinstance(s["wall_time_s"], float) and 0 < s["wall_time_s"] < 300 and math.isfinite(s["wall_time_s"])
    )
    assert not keys_of(s) & UNSUFFIXED, keys_of(s) & UNSUFFIXED
    assert "lyapunov_per_period" not in keys_of(s)  # it is the largest exponent: one name for it
    assert "error" not in s


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict:
    """command → (summary, its out directory, the cwd) for every subcommand of RUNS and a plot."""
    cwd = tmp_path_factory.mktemp("json")
    done = {}
    for command, args in RUNS.items():
        out = cwd / command
        where = ["--store", out / "m.zarr"] if command == "map" else ["--out", out]
        r = geardyn(*args, *where, "--json", cwd=cwd)
        assert r.returncode == 0, (command, r.stderr[-3000:])
        done[command] = strict_json(r.stdout), out, cwd
    r = geardyn(
        "plot", cwd / "bifurcation" / "bifurcation_dtvms.nc", "--out", cwd / "plot", "--json", cwd=cwd
    )
    assert r.returncode == 0, r.stderr[-3000:]
    done["plot"] = strict_json(r.stdout), cwd / "plot", cwd
    return done


@pytest.mark.parametrize("command", [*RUNS, "plot"])
def test_every_subcommand_json_has_the_common_keys(runs, command):
    s, out, cwd = runs[command]
    check_common_keys(s, command, out, cwd)


def test_the_config_is_named_where_it_was_missing(runs):
    for command in ("map", "calibrate"):
        assert runs[command][0]["config"]["name"] == "chen2026"
    assert runs["plot"][0]["config"]["name"] == "chen2026"  # from the result's attributes
    assert [c["label"] for c in runs["compare"][0]["config"]] == ["chen2026", "ks1991"]
    assert "configs" not in runs["compare"][0]


def test_renamed_keys_carry_their_units_and_one_name(runs):
    tvms = runs["tvms"][0]
    assert tvms["min_stiffness_N_per_m"] < tvms["mean_stiffness_N_per_m"] < tvms["max_stiffness_N_per_m"]
    assert set(tvms["pitch_step_N_per_m"]) >= {"0", "0.1"}
    assert runs["compare"][0]["mean_stiffness_N_per_m"]["chen2026"] == tvms["mean_stiffness_N_per_m"]
    up = runs["frequency-response"][0]["curves"]["up"]
    assert {"dte_rms_m", "dte_mean_m", "dte_ptp_m", "mesh_force_max_N", "dynamic_factor"} <= set(up)
    for command in ("response", "disengagement", "orbit"):
        assert isinstance(runs[command][0]["largest_lyapunov_per_period"], float | None), command
    m = runs["map"][0]
    assert m["disengagement_ratio_min"] <= m["disengagement_ratio_mean"] <= m["disengagement_ratio_max"]
    assert sorted(m["files"]) == ["m.png", "m.zarr"]


def test_map_files_are_relative_to_out_when_the_figure_goes_elsewhere(runs, tmp_path):
    _, out, cwd = runs["map"]
    args = RUNS["map"]
    r = geardyn(*args, "--store", out / "m.zarr", "--out", tmp_path / "figs", "--resume", "--json", cwd=cwd)
    assert r.returncode == 0, r.stderr[-3000:]
    s = strict_json(r.stdout)
    check_common_keys(s, "map", tmp_path / "figs", cwd)
    assert sorted((tmp_path / "figs" / f).resolve() for f in s["files"]) == [
        (out / "m.zarr").resolve(),
        (tmp_path / "figs" / "m.png").resolve(),
    ]


@pytest.mark.parametrize(
    "args, code, words",
    [
        (["response", "--samples", "0"], 2, "--samples"),
        (["response", "--bogus-option"], 2, "--bogus-option"),
        (["bifurcation", "--omega", "1:0:x"], 2, "--omega"),
    ],
)
def test_a_failed_command_prints_its_error_as_json(args, code, words, tmp_path):
    r = geardyn(*args, "--out", tmp_path / "out", "--json", cwd=tmp_path, timeout=60)
    assert r.returncode == code, r.stderr
    s = strict_json(r.stdout)
    assert words in s["error"] and s["exit_code"] == code and s["command"] == args[0]


@pytest.mark.slow
def test_paper_json_has_the_common_keys_and_no_lock(tmp_path):
    out = tmp_path / "report"
    r = geardyn("paper", "--quick", "--one-basis", "--out", out, "--json", cwd=tmp_path, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    s = strict_json(r.stdout)
    check_common_keys(s, "paper", out, tmp_path)
    assert s["config"]["name"] == "chen2026" and "name" not in s
