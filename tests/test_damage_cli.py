"""`geardyn damage` run as a user runs it (the real executable in a subprocess): indicator curves,
spectra and mesh stiffness per crack depth or spall length, strict --json, refusals that name
the option, unit and range, and Ctrl-C."""

import csv
import math
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from geardyn.io.datasets import read_netcdf
from tests.test_bad_input import GEARDYN, SIGINT_DEFAULT, assert_clean_refusal, geardyn, strict_json

SMALL = ["--samples", "16"]  # the default transient and record: settled and classified
FILES = {"damage.nc", "indicators.csv", "indicators.png", "spectra.png"}


@pytest.fixture(scope="module")
def crack_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("damage")
    r = geardyn(
        "damage",
        "--preset",
        "chen2026-chord",
        "--crack-depth",
        "0:0.002:3",
        *SMALL,
        "--json",
        "--out",
        out,
        cwd=out,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    return out, strict_json(r.stdout)


def test_damage_writes_curves_spectra_and_stiffness(crack_run):
    out, s = crack_run
    assert FILES <= set(s["files"]) and all((out / f).stat().st_size > 0 for f in FILES)
    assert s["crack_depth_m"] == pytest.approx([0, 0.001, 0.002])
    mean, low = s["mean_mesh_stiffness_N_per_m"], s["min_mesh_stiffness_N_per_m"]
    assert mean[0] > mean[1] > mean[2] and low[0] > low[1] > low[2]  # the crack softens the mesh
    sbr = s["dte_sideband_ratio"]
    assert sbr[0] < 1e-15 < sbr[1] < sbr[2]  # healthy: mesh harmonics only
    assert s["dte_fm4"][0] is None and s["dte_fm4"][2] > 0  # no difference signal when healthy


def test_damage_files_hold_the_numbers_printed(crack_run):
    out, s = crack_run
    study = read_netcdf(out / "damage.nc")
    np.testing.assert_allclose(study.dte_rms.values, s["dte_rms_m"], rtol=1e-15)
    np.testing.assert_allclose(study.mean_mesh_stiffness.values, s["mean_mesh_stiffness_N_per_m"], rtol=1e-15)
    with open(out / "indicators.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["crack_depth_m"]) for r in rows] == pytest.approx(s["crack_depth_m"])
    assert [float(r["acceleration_pinion_rms_m_per_s2"]) for r in rows] == pytest.approx(
        s["acceleration_pinion_rms_m_per_s2"], rel=1e-12
    )
    assert math.isnan(float(rows[0]["dte_fm4"]))
    z1 = s["shaft_order_of_mesh"]
    spectrum = study.dte_spectrum.isel(severity=2)
    side = spectrum.sel(order=[z1 - 1, z1 + 1]).values
    assert np.all(side > 1e-6 * float(spectrum.sel(order=z1)))  # sidebands at the shaft order


#: A made-up reducer whose cases at Ω = 0.6 settle only after a longer transient than 5 revolutions.
SLOW_PAIR = Path(__file__).parent / "data" / "reducer_z21_z62.toml"


def test_the_table_and_figure_say_which_cases_are_not_settled(tmp_path):
    from geardyn.figures.plots import NOT_SETTLED_LINE, plot_damage_indicators

    (tmp_path / "pair.toml").write_text(SLOW_PAIR.read_text())
    out = tmp_path / "out"
    args = ["--config", "pair.toml", "--crack-depth", "0:0.002:3", "--omega", "0.6", "--transient", "5"]
    r = geardyn("damage", *args, "--out", out, cwd=tmp_path, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    study = read_netcdf(out / "damage.nc")
    settled = [str(v) for v in study.settled.values]
    assert "not settled" in settled  # the transient is short
    lines = r.stdout.splitlines()
    header = next(i for i, line in enumerate(lines) if "motion" in line)
    words = lines[header].split()
    assert words[words.index("motion") + 1] == "settled"
    for i, line in enumerate(lines[header + 1 : header + 4]):
        assert f" {study.motion.values[i]:>16} {settled[i]:>11} " in line
    n = settled.count("not settled")
    assert f"{n} of 3 cases not settled; their records' halves disagree: a longer --transient" in lines
    ax = plot_damage_indicators(study).axes[0]
    dotted = [ln for ln in ax.lines if ln.get_linestyle() == NOT_SETTLED_LINE["ls"]]
    assert len(dotted) == n


BAD = [
    (["--revolutions", "1"], "give one of --crack-depth or --spall-length"),
    (["--crack-depth", "0:1e-3:2", "--spall-length", "0:1e-3:2"], "give one of"),
    (["--crack-depth", "0.002:0:3"], "--crack-depth"),
    (["--crack-depth", "-1e-3"], "[m] must be finite, ≥ 0"),
    (["--crack-depth", "0:x:3"], "--crack-depth: expected start:stop:count"),
    (["--crack-depth", "0.01"], "allowed: 0 m ≤ depth <"),
    (["--crack-depth", "1e-3", "--tooth", "19"], "--tooth 19: must be an integer in [0, 18]"),
    (["--crack-depth", "1e-3", "--gear", "wheel"], "--gear 'wheel'"),
    (["--crack-depth", "1e-3", "--samples", "2"], "--samples = 2: must be an integer in [4, 1048576]"),
    (["--crack-depth", "1e-3", "--revolutions", "0"], "--revolutions = 0"),
    (["--crack-depth", "1e-3", "--omega", "0"], "--omega"),
    (["--crack-depth", "1e-3", "--crack-angle", "95"], "--crack-angle = 95.0°"),
    (["--crack-depth", "1e-3", "--spall-width", "0.3"], "--spall-width describes a spall"),
    (["--crack-depth", "1e-3", "--set", "system.stiffness=fttvms"], "needs stiffness = dtvms"),
    (["--spall-length", "1e-3", "--spall-width", "1.5"], "--spall-width = 1.5: must be less than 1"),
    (["--spall-length", "0.02"], "allowed: 0 m ≤ start, start + length ≤"),
]


@pytest.mark.parametrize("args,message", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_damage_input_is_refused_naming_the_option(args, message, tmp_path):
    r = geardyn("damage", *args, "--out", tmp_path / "out", cwd=tmp_path)
    assert_clean_refusal(r)
    assert message in r.stderr, r.stderr
    out = tmp_path / "out"
    assert not out.exists() or not [p for p in out.iterdir() if not p.name.startswith(".")]


def test_spall_lengths_run(tmp_path):
    r = geardyn("damage", "--spall-length", "0,0.002", *SMALL, "--json", "--out", tmp_path, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    s = strict_json(r.stdout)
    assert s["quantity"] == "spall_length" and s["spall_length_m"] == [0, 0.002]
    assert s["mean_mesh_stiffness_N_per_m"][1] < s["mean_mesh_stiffness_N_per_m"][0]


def test_gear_damage_is_studied_over_gear_revolutions(tmp_path):
    args = ["--crack-depth", "0,0.001", "--gear", "gear", "--tooth", "47", "--samples", "8"]
    args += ["--transient", "8"]
    r = geardyn("damage", *args, "--json", "--out", tmp_path, cwd=tmp_path, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    s = strict_json(r.stdout)
    assert (s["gear"], s["tooth"], s["shaft_order_of_mesh"]) == ("gear", 47, 48)
    assert s["motion"][1] == "P-1 (revolution)" and s["dte_sideband_ratio"][1] > 1e-6


def test_ctrl_c_ends_a_damage_run_saying_what_was_done(tmp_path):
    p = subprocess.Popen(  # 200 cases of 3800 transient mesh periods: minutes
        [str(GEARDYN), "damage", "--crack-depth", "0:0.002:200", "--transient", "200", "--out", tmp_path],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
        **SIGINT_DEFAULT,
    )
    try:
        time.sleep(6)  # past the imports, into the cases
        assert p.poll() is None, p.communicate()
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=10)
        assert p.returncode == 130 and "Traceback" not in err, err
        assert "of 200 cases were done; no result of this run was written" in err, err
        assert not (tmp_path / "damage.nc").exists()
    finally:
        p.kill()


def on_a_terminal(args: list, cwd: Path) -> tuple[int, str, float]:
    """Run geardyn on a pseudo-terminal (the progress bars and status lines are drawn only on a
    terminal): exit code, what the terminal showed, and when it showed its last output."""
    import os
    import pty

    master, slave = pty.openpty()
    run = subprocess.Popen(
        [str(GEARDYN), *map(str, args)],
        stdout=slave,
        stderr=slave,
        stdin=subprocess.DEVNULL,
        cwd=cwd,
    )
    os.close(slave)
    shown, last = b"", time.monotonic()
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:  # EIO: the child closed the terminal
            break
        if not data:
            break
        shown, last = shown + data, time.monotonic()
    os.close(master)
    code = run.wait(timeout=300)
    return code, shown.decode(errors="replace"), last


def test_damage_says_what_it_does_after_its_bar(tmp_path):
    """After the last case the study is assembled, written and drawn (over a second of silence
    before): a status line says so in place of the full bar."""
    code, shown, _ = on_a_terminal(
        ["damage", "--crack-depth", "0,0.001", "--revolutions", "2", "--transient", "2", "--out", "d"],
        tmp_path,
    )
    assert code == 0, shown[-2000:]
    assert "2/2 cases" in shown and "writing damage.nc, indicators.csv and the figures" in shown, shown[
        -2000:
    ]
    assert shown.rindex("writing damage.nc") > shown.rindex("2/2 cases")


def test_a_response_of_a_cracked_pair_records_enough_revolutions_to_be_judged(tmp_path):
    """`geardyn response` on a config with a [[system.damage]] table: the section is once per
    revolution (z1 = 19 mesh periods), so the default record is SETTLE_MIN_POINTS revolutions,
    not 100 mesh periods (5 points, "unknown")."""
    from geardyn.config import preset_path
    from geardyn.engine.options import SETTLE_MIN_POINTS

    config = tmp_path / "cracked.toml"
    config.write_text(
        preset_path("chen2026-chord").read_text()
        + '\n[[system.damage]]\nkind = "crack"\ngear = "pinion"\ntooth = 0\ndepth = 1.5e-3\n'
    )
    args = ["response", "--config", config, "--omega", "0.9", "--samples", "8", "--json"]
    s = strict_json(geardyn(*args, "--out", tmp_path / "a", cwd=tmp_path, timeout=300).stdout)
    assert s["periods"] == SETTLE_MIN_POINTS * 19
    assert (s["motion"], s["settled"]) == ("P-1 (revolution)", "settled")
    s = strict_json(
        geardyn(*args, "--periods", "40", "--out", tmp_path / "b", cwd=tmp_path, timeout=300).stdout
    )
    assert s["periods"] == 40 and s["settled"] == "unknown"  # as asked: too few revolutions to judge


@pytest.mark.parametrize(
    ("table", "message"),
    [
        (
            'kind = "crack"\ngear = "pinion"\ntooth = 0\ndepht = 1.5e-3\n',
            "[system] damage[0]: Crack.depth: missing (m, 0 m ≤ depth); Crack.depht: unknown key "
            "(did you mean 'depth'?); valid keys: gear, tooth, kind, depth, angle_deg",
        ),
        (
            'kind = "crack"\ngear = "pinion"\ntooth = 0\ndepth = -1e-3\n',
            "[system] damage[0]: Crack.depth = -0.001 m: must be greater than or equal to 0",
        ),
    ],
)
def test_a_bad_damage_table_is_refused_by_its_place_and_key(table, message, tmp_path):
    """A [[system.damage]] table with a misspelt or out-of-range key: one line naming the table's
    place and the key, its unit and range (not the table's whole contents), exit 2."""
    from geardyn.config import preset_path

    config = tmp_path / "bad.toml"
    config.write_text(preset_path("chen2026-chord").read_text() + "\n[[system.damage]]\n" + table)
    r = geardyn("response", "--config", config, "--omega", "0.9", "--out", tmp_path / "o", cwd=tmp_path)
    assert_clean_refusal(r)
    assert message in r.stderr and "{" not in r.stderr, r.stderr
