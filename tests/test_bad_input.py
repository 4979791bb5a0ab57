"""The command line under bad input, huge requests and interrupts, run as a user runs it: the
real `geardyn` executable in a subprocess. Every run ends with exit code 0, 2 (input refused)
or 3 (computation failed) and a short message: never a traceback, an abort or a hang."""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings

from geardyn.io.datasets import read_netcdf
from tests.test_config import broken_configs

GEARDYN = Path(sys.executable).with_name("geardyn")
CASE_TIMEOUT = 30  # s per command
TINY = ["--transient", "4", "--periods", "4"]


#: Popen arguments for a child that Ctrl-C must reach: a shell running the tests in the
#: background ignores SIGINT and the child would inherit that; give it a terminal's default.
SIGINT_DEFAULT = {"preexec_fn": lambda: signal.signal(signal.SIGINT, signal.SIG_DFL)}


def geardyn(*args, cwd, timeout=CASE_TIMEOUT, env=None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(GEARDYN), *map(str, args)], capture_output=True, text=True, timeout=timeout, cwd=cwd, env=env
    )


def assert_clean_refusal(r: subprocess.CompletedProcess, codes=(2,)) -> None:
    assert r.returncode in codes, (r.returncode, r.stderr[-2000:])
    assert "Traceback" not in r.stderr and "Traceback" not in r.stdout, r.stderr[-3000:]
    assert r.stderr.strip(), "a refusal says why"
    assert len(r.stderr) < 2500, r.stderr


def strict_json(text: str):
    """json.loads that refuses NaN/Infinity (what a strict parser does)."""

    def refuse(token):
        raise ValueError(f"non-strict JSON constant {token}")

    return json.loads(text, parse_constant=refuse)


# -- every subcommand's --json is strict JSON --------------------------------------------------
JSON_RUNS = {
    "tvms": [],
    "response": [*TINY, "--samples", "8", "--omega", "0.992"],
    "disengagement": ["--transient", "4", "--periods", "64"],
    "bifurcation": ["--omega", "0.95:0.96:3", "--transient", "4", "--record", "8", "--lyapunov", "8"],
    "orbit": ["--omega", "0.9"],
    "continue": ["--from", "0.9", "--to", "0.905", "--step", "0.005"],
    "map": ["--axis", "omega=0.95:0.96:2", "--axis", "mu=0:0.1:2", "--transient", "4", "--record", "8"],
    "calibrate": ["--budget", "1", "--popsize", "1"],
}


@pytest.mark.parametrize("command", list(JSON_RUNS))
def test_every_subcommand_prints_strict_json(command, tmp_path):
    args = [command, *JSON_RUNS[command], "--json"]
    args += ["--store", tmp_path / "m.zarr"] if command == "map" else ["--out", tmp_path / "out"]
    r = geardyn(*args, cwd=tmp_path, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    strict_json(r.stdout)


def test_orbit_json_has_null_where_no_contact_was_lost(tmp_path):
    r = geardyn(
        "orbit",
        "--preset",
        "chen2026-chord",
        "--omega",
        "0.9",
        "--json",
        "--out",
        tmp_path / "o",
        cwd=tmp_path,
        timeout=120,
    )
    s = strict_json(r.stdout)
    assert s["impacts"]["contact_loss"] == 0 and s["min_loss_speed"] is None


# -- refused before any work ---------------------------------------------------------------------
BAD = [
    ["response", "--samples", "0"],
    ["response", "--omega", "1e-9"],
    ["response", "--omega", "0"],
    ["response", "--omega", "abc"],
    ["response", "--periods", "-1"],
    ["response", "--rtol", "1"],
    ["response", "--method", "rk5"],
    ["response", "--stiffness", "splines"],
    ["response", "--preset", "nosuch"],
    ["response", "--config", "missing.toml"],
    ["response", "--set", "system.mas_pinion=1"],
    ["response", "--bogus-option"],
    ["disengagement", "--periods", "0"],
    ["bifurcation", "--omega", "1:0:x"],
    ["bifurcation", "--section", "sideways"],
    ["bifurcation", "--direction", "sideways"],
    ["bifurcation", "--method", "rk5"],
    ["bifurcation", "--omega", "0.95,0.96", "--record", "2"],
    ["bifurcation", "--omega", "0.95,0.96", "--threads", "0"],
    ["frequency-response", "--threads", "-1"],
    ["orbit", "--period", "0"],
    ["orbit", "--omega", "-1"],
    ["continue", "--from", "0.9", "--to", "0.9"],
    ["continue", "--step", "-1"],
    ["map", "--axis", "omega", "--store", "x.zarr"],
    ["map", "--axis", "nosuch=0:1:2", "--store", "x.zarr"],
    ["tvms", "--mu", "0.9"],
    ["tvms", "--order", "0"],
    ["calibrate", "--budget", "0"],
]


@pytest.mark.parametrize("args", BAD, ids=[" ".join(a) for a in BAD])
def test_bad_input_is_refused_with_a_message_and_no_traceback(args, tmp_path):
    if "--out" not in args and "--store" not in args:
        args = [*args, "--out", tmp_path / "out"]
    r = geardyn(*args, cwd=tmp_path)
    assert_clean_refusal(r, codes=(2, 3))
    out = tmp_path / "out"
    assert not out.exists() or not any(p for p in out.iterdir() if not p.name.startswith(".")), (
        "a refused command leaves no result"
    )


#: Refusals in the CLI's words: (arguments, words the message must have, words it must not).
IN_OPTION_WORDS = [
    (["frequency-response", "--grade", "20"], ["--grade 20", "at most 12"], ["validation error", "pydantic"]),
    (["frequency-response", "--f-pb", "-1"], ["--f-pb -1", "µm"], ["validation error", "f_pb"]),
    (["orbit", "--period", "0"], ["--period", "[1, 256]"], ["record"]),
    (["continue", "--period", "0"], ["--period", "[1, 256]"], ["record"]),
    (
        ["damage", "--crack-depth", "0.001", "--crack-angle", "120"],
        ["--crack-angle", "90"],
        ["--crack-depth"],
    ),
    (["damage", "--spall-length", "0.001", "--spall-width", "2"], ["--spall-width"], ["--spall-length"]),
    (["response", "--samples", "1"], ["--samples", "[2, 1048576]"], ["≥ 2"]),
    (["response", "--samples", "99999999"], ["--samples", "[2, 1048576]"], ["samples_per_period", "[0,"]),
    (["damage", "--crack-depth", "0.001", "--samples", "2"], ["--samples", "[4, 1048576]"], []),
    (["response", "--periods", "0"], ["--periods must"], []),
    (["bifurcation", "--omega", "0.9,0.91", "--lyapunov", "-1"], ["--lyapunov must"], ["lyapunov_periods"]),
    (
        ["bifurcation", "--omega", "0.9,0.91", "--resume", "--overwrite"],
        ["--resume", "--overwrite"],
        ["=True"],
    ),
    (["map", "--axis", "mu=0:0.1:2", "--store", "x.zarr"], ["give --omega"], ["omega="]),
    (
        ["map", "--axis", "omega=0.9:1:2", "--store", "x.zarr", "--resume", "--overwrite"],
        ["--resume"],
        ["=True"],
    ),
    (["continue", "--from", "0.9", "--to", "0.95", "--step", "0"], ["--step"], []),
    (["calibrate", "--popsize", "0"], ["--popsize 0", "at least 1"], ["validation error", "pydantic"]),
    (["calibrate", "--objective", "sweep", "--budget", "0"], ["--budget 0", "at least 1"], ["pydantic"]),
    (["calibrate", "--bounds", "huge"], ["--bounds 'huge'", "'paper' or 'wide'"], ["pydantic"]),
    (["calibrate", "--objective", "sweep", "--fold"], ["--bounds/--fold", "route"], []),
]


@pytest.mark.parametrize(
    "args, words, foreign", IN_OPTION_WORDS, ids=[" ".join(c[0]) for c in IN_OPTION_WORDS]
)
def test_refusals_name_the_option_the_user_typed(args, words, foreign, tmp_path):
    where = [] if "--store" in args else ["--out", tmp_path / "out"]
    r = geardyn(*args, *where, cwd=tmp_path)
    assert_clean_refusal(r)
    for w in words:
        assert w in r.stderr, (w, r.stderr)
    for w in foreign:
        assert w not in r.stderr, (w, r.stderr)
    assert r.stderr.count("error:") == 1, r.stderr  # one line, no dump


def test_response_samples_zero_is_refused_before_any_file(tmp_path):
    r = geardyn("response", "--samples", "0", "--out", tmp_path / "out", cwd=tmp_path)
    assert_clean_refusal(r)
    assert "--samples" in r.stderr and not (tmp_path / "out" / "response.nc").exists()


def cpu_seconds(*args, cwd) -> tuple[float, subprocess.CompletedProcess]:
    """CPU time (user + system) a geardyn command takes: unlike wall time, it does not grow
    with the load of a shared machine."""
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    r = geardyn(*args, cwd=cwd)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), r


def test_a_billion_period_response_is_refused_at_once(tmp_path):
    startup, _ = cpu_seconds("--version", cwd=tmp_path)
    took, r = cpu_seconds("response", "--periods", "1000000000", "--out", tmp_path / "out", cwd=tmp_path)
    assert_clean_refusal(r)
    assert "GB" in r.stderr and "GEARDYN_MEMORY_LIMIT" in r.stderr
    # within 0.5 s of CPU past start-up (0.1 s measured): sizing counts from the known layout of
    # a response, without building one (a 2-period response and xarray's import took 0.8 s),
    # and nothing of the billion periods runs
    assert took < startup + 0.5, (took, startup)


def test_the_memory_limit_is_configurable(tmp_path):
    env = {**os.environ, "GEARDYN_MEMORY_LIMIT": "1M"}
    args = ["response", "--periods", "64", "--samples", "512", "--out", tmp_path / "o"]
    r = geardyn(*args, cwd=tmp_path, env=env)
    assert_clean_refusal(r)
    assert "limit of 1.05 MB (GEARDYN_MEMORY_LIMIT = 1M)" in r.stderr


def test_ctrl_c_ends_a_billion_period_run_within_a_second(tmp_path):
    p = subprocess.Popen(
        [str(GEARDYN), "disengagement", "--periods", "1000000000", "--out", str(tmp_path / "out")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
        **SIGINT_DEFAULT,
    )
    try:
        time.sleep(4)  # past the imports, inside the core call
        assert p.poll() is None, p.communicate()
        t0 = time.monotonic()
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=10)
        assert time.monotonic() - t0 < 1.0
        assert p.returncode == 130 and "interrupted" in err and "Traceback" not in err, err
    finally:
        p.kill()  # never leave a 10⁹-period run behind, whatever failed


# -- answers that say what they are --------------------------------------------------------------
def test_orbit_reports_the_minimal_period(tmp_path):
    r = geardyn("orbit", "--omega", "0.9", "--period", "3", "--json", "--out", tmp_path / "o", cwd=tmp_path)
    s = strict_json(r.stdout)
    assert s["period"] == 1 and "repeats after 1" in s["warnings"][0]


def test_continue_stays_inside_its_range_and_says_why_it_ended(tmp_path):
    r = geardyn(
        "continue", "--from", "0.8", "--to", "0.81", "--step", "1", "--out", tmp_path / "c", cwd=tmp_path
    )
    assert r.returncode == 0, r.stderr
    assert "ended: reached the end of the range, Ω = 0.81" in r.stdout
    import xarray as xr

    with xr.open_dataset(tmp_path / "c" / "branch_0_P1.nc", engine="h5netcdf") as br:
        assert br.omega.min() >= 0.8 - 1e-12 and br.omega.max() <= 0.81 + 1e-12


def test_an_unsettled_response_says_so(tmp_path):
    """Ω = 0.9: from rest the response decays onto its P-1 orbit (largest Lyapunov exponent
    −0.062 per period, no chaotic transient on the way: rounding-insensitive); 20 periods in, the
    record still carries the decay; after the default transient it is the P-1 orbit."""
    args = ["response", "--preset", "chen2026-chord", "--omega", "0.9"]
    unsettled = [*args, "--transient", "20"]
    r = geardyn(*unsettled, "--json", "--out", tmp_path / "a", cwd=tmp_path, timeout=120)
    s = strict_json(r.stdout)
    assert s["settled"] == "not settled" and "converging" in s["settled_note"]
    r = geardyn(*unsettled, "--out", tmp_path / "b", cwd=tmp_path, timeout=120)
    assert "NOT SETTLED after a transient of 20 periods" in r.stdout and "--transient" in r.stdout
    r = geardyn(*args, "--json", "--out", tmp_path / "c", cwd=tmp_path, timeout=120)
    s = strict_json(r.stdout)
    assert (s["motion"], s["settled"]) == ("P-1", "settled")


def test_disengagement_from_rest_flags_its_chaotic_transient(tmp_path):
    """From rest at Ω = 0.95 the first 1869 periods are chaotic (68 % separated) before the P-1
    attractor (7.9 %): after a transient of 500 the batches of the record disagree, and the
    summary says so (the default transient, 5000, is past them: tests/test_first_example.py)."""
    args = ["disengagement", "--preset", "chen2026-chord", "--omega", "0.95", "--transient", "500", "--json"]
    r = geardyn(*args, "--out", tmp_path / "d", cwd=tmp_path, timeout=120)
    s = strict_json(r.stdout)
    assert s["motion"] == "P-1" and s["settled"] == "not settled"
    assert "disengagement ratio" in s["settled_note"] and "batch 1 of" in s["settled_note"]


# -- any broken config, through the CLI --------------------------------------------------------
def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v if x is not None) + "]"
    if isinstance(v, dict):
        items = (f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items() if x is not None)
        return "{" + ", ".join(items) + "}"
    raise TypeError(v)


SUBTABLES = {"pair": ("pinion", "gear")}  # the nested tables of the config schema


def to_toml(config: dict) -> str:
    """A config as TOML text (test helper): top-level dicts as tables, [pair.pinion] and
    [pair.gear] as sub-tables, any other dict inline; None values dropped."""

    def body(table: dict, sub: tuple = ()) -> tuple[str, list]:
        keep = {k: v for k, v in table.items() if v is not None and k not in sub}
        lines = [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in keep.items()]
        return "\n".join(lines) + "\n", [(k, table[k]) for k in sub if isinstance(table.get(k), dict)]

    text, _ = body({k: v for k, v in config.items() if not isinstance(v, dict)})
    for name, table in ((k, v) for k, v in config.items() if isinstance(v, dict)):
        lines, subs = body(table, SUBTABLES.get(name, ()))
        text += f"\n[{name}]\n{lines}"
        for sub, t in subs:
            text += f"\n[{name}.{sub}]\n" + body(t)[0]
    return text


@settings(
    max_examples=12,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(config=broken_configs())
def test_any_broken_config_ends_cleanly_through_the_cli(config, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("broken")
    path = tmp / "broken.toml"
    path.write_text(to_toml(config))
    r = geardyn("response", "--config", path, *TINY, "--samples", "4", "--out", tmp / "out", cwd=tmp)
    if r.returncode:
        assert_clean_refusal(r, codes=(2, 3))
    assert "Traceback" not in r.stderr, r.stderr[-3000:]


def test_a_warning_said_many_times_is_printed_once(capsys):
    """A command that builds its system many times (`geardyn paper` printed chen2026's fillet
    warning 11 times) says each distinct warning once, in the order first said."""
    import warnings

    from geardyn.cli.main import _one_line_warnings

    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = _one_line_warnings()
        for text in ("θ_f beyond the fit", "θ_f beyond the fit", "another", "θ_f beyond the fit"):
            warnings.warn(text, UserWarning, stacklevel=1)
    assert capsys.readouterr().err.splitlines() == ["warning: θ_f beyond the fit", "warning: another"]


def test_a_warning_is_one_line_and_the_result_records_it(tmp_path):
    """A pair outside the fillet fit's range: the command says so in one line per quantity (no
    source file or code line), and its dataset keeps the note."""
    big_bore = "pair.pinion.bore_radius=0.016"
    r = geardyn("tvms", "--preset", "chen2026", "--set", big_bore, "--out", "t", cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    warned = [line for line in r.stderr.splitlines() if line.strip()]
    assert warned == [
        "warning: pinion: Rf / bore_radius = 1.031 is outside the Sainsot fit range [1.4, 7.0]; "
        "fillet compliance extrapolated",
        "warning: pinion: fillet-foundation angle θ_f [rad] = 0.1586 is outside the Sainsot fit "
        "range [0.01, 0.12]; fillet compliance extrapolated",
    ], r.stderr
    notes = json.loads(read_netcdf(tmp_path / "t" / "tvms.nc").attrs["stiffness_notes_json"])
    assert notes == [w.removeprefix("warning: ") for w in warned]


# -- Ω grids: increasing, at least two values, printed as entered -----------------------------
@pytest.mark.parametrize(
    "command, grid, words",
    [
        ("bifurcation", "1.0:0.9:11", "must increase"),
        ("frequency-response", "0.95,0.95,0.96", "must increase"),
        ("bifurcation", "0.95:0.95:1", "at least 2 values"),
        ("bifurcation", "0.95", "at least 2 values"),
    ],
)
def test_reversed_single_and_repeated_omega_grids_are_refused(command, grid, words, tmp_path):
    r = geardyn(command, "--omega", grid, "--out", tmp_path / "out", cwd=tmp_path)
    assert_clean_refusal(r)
    assert f"--omega {grid}" in r.stderr and words in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("axis", ["omega=1.0:0.9:3", "omega=0.9,0.9,1.0", "mu=0.1:0:3"])
def test_reversed_and_repeated_map_axes_are_refused(axis, tmp_path):
    """As a sweep's --omega: a map's axis increases, each value once (a reversed Ω axis ran its
    chains down, unannounced); one value is an axis held fixed, allowed."""
    other = "mu=0,0.1" if axis.startswith("omega") else "omega=0.9:1:2"
    r = geardyn("map", "--axis", axis, "--axis", other, "--store", tmp_path / "m" / "m.zarr", cwd=tmp_path)
    assert_clean_refusal(r)
    assert f"--axis {axis}" in r.stderr and "must increase" in r.stderr, r.stderr
    assert not (tmp_path / "m").exists()


def test_omega_grid_values_are_the_decimals_entered(tmp_path):
    """0.9:1.0:11 holds 0.9, 0.91, …, 1.0: the floats of those decimals (np.linspace gives
    0.9400000000000001 there)."""
    args = ["bifurcation", "--omega", "0.9:1.0:11", "--transient", "4", "--record", "8", "--lyapunov", "0"]
    r = geardyn(*args, "--out", tmp_path / "out", "--json", cwd=tmp_path, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert strict_json(r.stdout)["omega"] == [0.9, 0.91, 0.92, 0.93, 0.94, 0.95, 0.96, 0.97, 0.98, 0.99, 1.0]


def test_chunk_omega_refusal_states_the_documented_rule(tmp_path):
    args = ["map", "--axis", "omega=0.9:1:200", "--axis", "mu=0,0.1", "--chunk-omega", "100"]
    r = geardyn(*args, "--store", tmp_path / "m.zarr", cwd=tmp_path)
    assert_clean_refusal(r)
    assert "--chunk-omega must be a multiple of" in r.stderr and "64" in r.stderr and "200" in r.stderr
    assert "chain_length" not in r.stderr
