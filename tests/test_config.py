"""Config files: a schema derived from the models, unknown tables and keys refused with a
suggestion, one source of μ and the Fourier settings, model errors as lines naming the TOML
location, the value and the unit, docs/config.md generated from the schema."""

import copy
import json
import math
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import geardyn as gd
from geardyn import config as cfg
from geardyn.config import ConfigError
from geardyn.config.reference import EXAMPLE, reference_markdown
from geardyn.jobs import commands as jobs
from geardyn.studies import calibrate as cal

ROOT = Path(__file__).resolve().parents[1]
GEARDYN = Path(sys.executable).parent / "geardyn"
PRESET = cfg.load_config(cfg.preset_path("chen2026-chord"))
NOISE = ("pydantic", "http", "Input should", "Value error", "Traceback")


def problems_of(mutate, base=PRESET) -> list[str]:
    """The problems `check` reports for the base config changed by `mutate`."""
    config = copy.deepcopy(base)
    mutate(config)
    with pytest.raises(ConfigError) as info:
        cfg.check(config)
    for p in info.value.problems:
        assert not any(n in p for n in NOISE), p
    return info.value.problems


def test_presets_and_the_example_are_valid():
    for path in cfg.PRESET_DIR.glob("*.toml"):
        cfg.check(cfg.load_config(path))
    example = tomllib.loads(EXAMPLE)
    cfg.check(example)
    system = gd.GearBearingSystem.from_config(example)
    assert system.pair.pinion.z == 25 and system.stiffness == "fttvms" and system.mu == 0.08
    assert 1.0 < system.pair.contact_ratio < 2.0


# -- unknown tables and keys ------------------------------------------------------------------
def test_unknown_table_is_refused_with_a_suggestion():
    (p,) = problems_of(lambda c: c.update(stiffnes={"mu": 0.2}))
    assert p == (
        "[stiffnes]: unknown table (did you mean [stiffness]?); "
        "tables: meta, pair, stiffness, system, train, calibration"
    )
    (p,) = problems_of(lambda c: c.update(mu=0.2))  # a key outside any table: where it belongs
    assert p.startswith("[mu]: unknown table (did you mean [stiffness] mu?)")


@pytest.mark.parametrize(
    "table, typo, meant",
    [
        ("stiffness", "muu", "mu"),
        ("pair", "modul", "module"),
        ("pair.pinion", "bore_radus", "bore_radius"),
        ("pair.gear", "profile_shfit", "profile_shift"),
        ("system", "mas_pinion", "mass_pinion"),
        ("meta", "nmae", "name"),
        ("calibration", "objectiv", "objective"),
    ],
)
def test_unknown_key_is_refused_with_a_suggestion_and_the_valid_keys(table, typo, meant):
    def mutate(c):
        node = c
        for part in table.split("."):
            node = node[part]
        node[typo] = 1.0

    (p,) = problems_of(mutate)
    valid = cfg.schema()[table].valid
    assert p == f"[{table}] {typo}: unknown key (did you mean '{meant}'?); valid keys: {', '.join(valid)}"
    assert meant in valid


def test_unknown_key_in_an_array_of_tables():
    def mutate(c):
        del c["system"]["te_amplitude"]
        c["system"]["te"] = [{"amplitude": 1e-6}, {"amplitud": 1e-6}]

    (p,) = problems_of(mutate)
    assert p.startswith("[system] te[1].amplitud: unknown key (did you mean 'amplitude'?)")


def test_unknown_set_keys_are_refused_with_a_suggestion():
    with pytest.raises(ConfigError) as info:
        cfg.resolve(sets=["system.mas_pinion=1", "stiffnes.mu=0.2", "system=3", "system.te.0.amplitude=1"])
    got = info.value.problems
    assert got[0].startswith(
        "--set system.mas_pinion: [system] mas_pinion: unknown key (did you mean 'mass_pinion'?)"
    )
    assert got[1].startswith("--set stiffnes.mu: [stiffnes]: unknown table (did you mean [stiffness]?)")
    assert got[2].startswith("--set system: [system] is a table: give one of its keys")
    assert (
        got[3] == "--set system.te.0.amplitude: [[system.te]] is a list of tables: edit it in the config file"
    )
    assert len(got) == 4


def test_set_reaches_every_table():
    c = cfg.resolve(
        sets=[
            "pair.pressure_angle_deg=22.5",
            "pair.pinion.z=20",
            "stiffness.mu=0.05",
            "system.te_amplitude=2e-6",
            'meta.name="mine"',
            'system.fourier_coefficients={"a0": 5e8, "a": [1e7], "b": [2e6], "w": 19}',
            'system.stiffness="fourier"',
        ]
    )
    system = gd.GearBearingSystem.from_config(c)
    assert system.pair.pressure_angle == pytest.approx(math.radians(22.5)) and system.pair.pinion.z == 20
    assert system.mu == 0.05 and system.te[0].amplitude == 2e-6 and system.fourier[0] == 5e8


def test_a_te_set_one_way_replaces_the_bases_other_way():
    """The chen2026 preset gives its TE as a list of harmonics, chen2026-chord as te_amplitude:
    an override in either form replaces the other; both forms in the overrides are refused."""
    c = cfg.resolve(sets=["system.te_amplitude=2e-6"])
    assert "te" not in c["system"]
    assert [(h.order, h.amplitude) for h in gd.GearBearingSystem.from_config(c).te] == [(1, 2e-6)]
    harmonics = '[{"order": 1, "amplitude": 3e-6}, {"order": 2, "amplitude": 1e-6, "phase": 0.5}]'
    c = cfg.resolve("chen2026-chord", sets=[f"system.te={harmonics}"])
    assert "te_amplitude" not in c["system"]
    assert [h.amplitude for h in gd.GearBearingSystem.from_config(c).te] == [3e-6, 1e-6]
    with pytest.raises(ConfigError, match="give te or te_amplitude, not both"):
        cfg.resolve(sets=["system.te_amplitude=2e-6", f"system.te={harmonics}"])


# -- one source of μ and the Fourier settings -------------------------------------------------
@pytest.mark.parametrize(
    "field, key", [("mu", "mu"), ("fourier_order", "order"), ("fourier_window_periods", "window_periods")]
)
def test_stiffness_settings_are_refused_in_system(field, key):
    (p,) = problems_of(lambda c: c["system"].update({field: 0.1}))
    assert (
        p == f"[system] {field}: set it as [stiffness] {key} (one value for `geardyn tvms` and the dynamics)"
    )
    with pytest.raises(ConfigError, match=re.escape(f"set it as [stiffness] {key}")):
        cfg.resolve(sets=[f"system.{field}=0.1"])


def test_the_dynamics_read_the_stiffness_table():
    c = copy.deepcopy(PRESET)
    c["stiffness"] = {"mu": 0.05, "order": 6, "window_periods": 3.0}
    system = gd.GearBearingSystem.from_config(c)
    st_ = cfg.stiffness_settings(c)
    assert (system.mu, system.fourier_order, system.fourier_window_periods) == (0.05, 6, 3.0)
    assert (st_.mu, st_.order, st_.window_periods) == (0.05, 6, 3.0)
    del c["stiffness"]  # the defaults are the model's
    system, st_ = gd.GearBearingSystem.from_config(c), cfg.stiffness_settings(c)
    fields = gd.GearBearingSystem.model_fields
    assert system.mu == st_.mu == fields["mu"].default
    assert system.fourier_order == st_.order == fields["fourier_order"].default


# -- data of one stiffness model --------------------------------------------------------------
COEFFS = {"a0": 5e8, "a": [1e7, 2e6], "b": [1e6, 3e5], "w": 19.0}


@pytest.mark.parametrize(
    "field, value, model",
    [
        ("fourier_coefficients", COEFFS, "dtvms"),
        ("fourier_coefficients", COEFFS, "constant"),
        ("rectangular_levels", [5.5e8, 4e8], "fttvms"),
        ("constant_stiffness", 5e8, "rectangular"),
    ],
)
def test_model_data_with_another_stiffness_model_is_refused(field, value, model):
    (p,) = problems_of(lambda c: c["system"].update({field: value, "stiffness": model}))
    assert p.startswith(f"[system] {field} is given but stiffness = '{model}' does not use it (only ")


def test_a_stiffness_override_leaves_the_configs_model_data_behind():
    c = copy.deepcopy(PRESET)
    c["system"].update(stiffness="fourier", fourier_coefficients=COEFFS)
    cfg.check(c)
    assert jobs.system_of(c).fourier[0] == 5e8
    assert jobs.system_of(c, "fttvms").fourier_coefficients is None  # the fit of our DTVMS
    dtvms = jobs.system_of(c, "dtvms")
    assert dtvms.stiffness == "dtvms" and dtvms.fourier_coefficients is None


# -- messages ---------------------------------------------------------------------------------
def _set(path: str, value):
    def mutate(c):
        *tables, key = path.split(".")
        node = c
        for t in tables:
            node = node[t]
        node[key] = value

    return mutate


def _drop(path: str):
    def mutate(c):
        *tables, key = path.split(".")
        node = c
        for t in tables:
            node = node[t]
        del node[key]

    return mutate


@pytest.mark.parametrize(
    "mutate, expected",
    [
        (
            _set("pair.pressure_angle_deg", 45),
            "[pair] pressure_angle_deg = 45: must be below 35° (allowed: 10° < pressure_angle_deg < 35°)",
        ),
        (
            _set("pair.pressure_angle_deg", 5.5),
            "[pair] pressure_angle_deg = 5.5: must be above 10° (allowed: 10° < pressure_angle_deg < 35°)",
        ),
        (
            _set("pair.module", -0.002),
            "[pair] module = -0.002: must be above 0 m (allowed: 0 m < module ≤ 0.1 m)",
        ),
        (_set("stiffness.mu", 0.9), "[stiffness] mu = 0.9: must be at most 0.5 (allowed: 0 ≤ mu ≤ 0.5)"),
        (
            _set("system.te_amplitude", 0.1),
            "[system] te_amplitude = 0.1: must be at most 0.001 m (allowed: 0 m ≤ te_amplitude ≤ 0.001 m)",
        ),
        (_drop("system.mass_pinion"), "[system] mass_pinion: missing (kg)"),
        (_drop("pair.pinion.z"), "[pair.pinion] z: missing"),
        (_drop("pair.gear"), "[pair.gear]: missing table"),
        (_set("pair.pinion.z", "abc"), "[pair.pinion] z = 'abc': must be an integer"),
        (_set("pair.pinion.z", 19.5), "[pair.pinion] z = 19.5: must be an integer"),
        (_set("system.half_backlash", True), "[system] half_backlash = true: must be a number"),
        (_set("pair.pinion.z", False), "[pair.pinion] z = false: must be an integer"),
        (_set("meta.source", True), "[meta] source = true: must be a string"),
        (
            _set("pair.pressure_angle_deg", "20"),
            "[pair] pressure_angle_deg = '20': must be a number, not a string (write 20 without quotes)",
        ),
        # numbers in quotes, which pydantic alone would read as the number
        (
            _set("pair.pinion.z", "29"),
            "[pair.pinion] z = '29': must be a number, not a string (write 29 without quotes)",
        ),
        (
            _set("system.mass_pinion", " 1.2"),
            "[system] mass_pinion = ' 1.2': must be a number, not a string (write 1.2 without quotes)",
        ),
        (_set("pair.pinion", 5), "[pair.pinion]: must be a table, got 5"),
        (
            _set("system.stiffness", "splines"),
            "[system] stiffness = 'splines': must be one of 'dtvms', 'fttvms', 'fttvms_free', "
            "'fourier', 'pair_table', 'mesh_table', 'rectangular' or 'constant'",
        ),
        (
            _set("system.mass_gear", math.nan),
            "[system] mass_gear = nan: must be finite (allowed: 0 kg < mass_gear ≤ 10000 kg)",
        ),
        (
            _set("pair.pressure_angle_deg", math.inf),
            "[pair] pressure_angle_deg = inf: must be finite (allowed: 10° < pressure_angle_deg < 35°)",
        ),
        (_set("stiffness.mu", -math.inf), "[stiffness] mu = -inf: must be finite (allowed: 0 ≤ mu ≤ 0.5)"),
        (
            _set("system.rectangular_levels", [1e8, "a"]),
            "[system] rectangular_levels[1] = 'a': must be a number",
        ),
        (
            _set("meta.assumed", ["system.bearing_preload"]),
            "[meta] assumed = ['system.bearing_preload']: 'system.bearing_preload' is not a config key; "
            "did you mean 'system.bearing_preload_gear'?",
        ),
    ],
)
def test_messages_name_the_location_the_value_and_the_unit(mutate, expected):
    assert problems_of(mutate) == [expected]


@pytest.mark.parametrize(
    "mutate, start",
    [
        (_set("pair.addendum_coefficient", 0.3), "[pair] contact ratio ε = 0.553382 < 1 (allowed: ε ≥ 1)"),
        (_set("pair.dedendum_coefficient", 0.9), "[pair] interference: the pinion tip circle cuts"),
        (_set("pair.pinion.z", 12), "[pair] pinion.z = 12 with profile_shift = 0 is undercut"),
        (_set("pair.pinion.bore_radius", 0.05), "[pair] pinion.bore_radius = 50 mm must be < root radius"),
        (
            _set("system.fourier_coefficients", {**COEFFS, "b": [1.0]}),
            "[system.fourier_coefficients] a has 2 terms, b has 1",
        ),
    ],
)
def test_model_validator_errors_name_the_table(mutate, start):
    def both(c):
        c["system"]["stiffness"] = "fttvms"
        mutate(c)

    (p,) = problems_of(both)
    assert p.startswith(start), p


def test_every_problem_is_reported_at_once():
    def mutate(c):
        del c["system"]["mass_pinion"]
        c["stiffness"]["mu"] = 0.9
        c["pair"]["pinion"]["z"] = "abc"

    assert problems_of(mutate) == [
        "[stiffness] mu = 0.9: must be at most 0.5 (allowed: 0 ≤ mu ≤ 0.5)",
        "[pair.pinion] z = 'abc': must be an integer",
        "[system] mass_pinion: missing (kg)",
    ]


def test_constructors_raise_config_errors():
    assert issubclass(ConfigError, ValueError)
    with pytest.raises(ConfigError, match=re.escape("[system]: missing table (needed by the dynamics)")):
        gd.GearBearingSystem.from_config({"pair": PRESET["pair"]})
    with pytest.raises(ConfigError, match=re.escape("[stiffness] mu = 0.9: must be at most 0.5")):
        gd.GearBearingSystem.from_config(PRESET, mu=0.9)  # an override is reported where it lives
    with pytest.raises(ConfigError, match=re.escape("[pair] module = 0: must be above 0 m")):
        gd.GearPair.from_config(PRESET, module=0)
    assert gd.GearPair.from_config(PRESET).pinion.z == 19


# -- units, presets, the reference ------------------------------------------------------------
def test_every_number_has_a_unit():
    for table in cfg.schema().values():
        for key in table.keys.values():
            annotation = str(key.info.annotation)
            if re.search(r"\b(float|int)\b", annotation):  # not the int of "printed"
                assert key.unit, f"[{table.name}] {key.name} has no unit"


def _numbers_without_their_unit(text: str) -> list[str]:
    """Lines `key = number` of a preset whose comment does not start with the key's unit."""
    tables, table, bad = cfg.schema(), None, []
    for line in text.splitlines():
        if m := re.match(r"^\[\[?([\w.]+)\]", line):  # [table] or [[array.of.tables]]
            table = m.group(1)
            continue
        m = re.match(r"^(\w+)\s*=\s*([^#]+?)\s*(?:#\s*(.*))?$", line)
        if not m or table is None:
            continue
        key, value, comment = m.groups()
        try:
            value = tomllib.loads(f"v = {value}")["v"]
        except tomllib.TOMLDecodeError:
            continue  # the first line of a multi-line array
        if isinstance(value, int | float) and not isinstance(value, bool):
            unit = tables[table].keys[key].unit
            if not (comment or "").startswith(unit):
                bad.append(line)
    return bad


def test_preset_comments_give_every_unit():
    for path in cfg.PRESET_DIR.glob("*.toml"):
        text = path.read_text()
        assert _numbers_without_their_unit(text) == [], path.name
        assert "default ½ m R²" not in text  # the inertias are calibrated, not the default


def test_write_preset_keeps_the_units_and_the_values(tmp_path):
    c, s = PRESET["calibration"], PRESET["system"]
    best = {k: c[k] for k in ("objective", "sequence_score", "d_p1", "d_p2", "d_chaos")}
    best["params"] = {k: s[k] for k in c["calibrated"]}
    result = {
        "best": best,
        "evaluations": c["evaluations"],
        "settings": {k: c[k] for k in cal.Settings.model_fields},
    }
    path = tmp_path / "p.toml"
    path.write_text(cfg.preset_path("chen2026-chord").read_text())
    cal.write_preset(path, result)
    assert path.read_text() == cfg.preset_path("chen2026-chord").read_text()  # the preset is what it writes
    assert _numbers_without_their_unit(path.read_text()) == []


def test_docs_config_md_is_the_generated_reference():
    generated = subprocess.run(
        [sys.executable, "-m", "geardyn.config.reference"], capture_output=True, text=True, check=True
    )
    assert generated.stderr == ""
    assert generated.stdout == reference_markdown()
    assert (ROOT / "docs" / "config.md").read_text() == generated.stdout, (
        "docs/config.md is stale: python -m geardyn.config.reference > docs/config.md"
    )


def test_the_reference_lists_every_key_with_its_unit():
    text = reference_markdown()
    for table in cfg.schema().values():
        heading = f"## [[{table.name}]]" if table.array else f"## [{table.name}]"
        section = text.split(heading + "\n", 1)[1].split("\n## ", 1)[0]
        for name, key in table.keys.items():
            row = next(r for r in section.splitlines() if r.startswith(f"| `{name}` |"))
            assert f"| {key.unit} |" in row or not key.unit, row


# -- any broken config: a ConfigError with short lines, nothing else --------------------------
def _leaves(config: dict, prefix=()) -> list[tuple]:
    out = []
    for k, v in config.items():
        out.append((*prefix, k))
        if isinstance(v, dict):
            out += _leaves(v, (*prefix, k))
    return out


BASES = [PRESET, tomllib.loads(EXAMPLE)]
ODD = st.one_of(
    st.sampled_from(
        [
            math.nan,
            math.inf,
            -math.inf,
            0,
            -1,
            0.0,
            1e300,
            -1e300,
            1e-300,
            True,
            "abc",
            "",
            [],
            [1.0, "x"],
            {},
            {"a": 1},
            None,
        ]
    ),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**20), 10**20),
    st.text(max_size=5),
)


@st.composite
def broken_configs(draw):
    config = copy.deepcopy(draw(st.sampled_from(BASES)))
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(_leaves(config)))
        node = config
        for part in path[:-1]:
            node = node[part]
        if not isinstance(node, dict) or path[-1] not in node:
            continue
        if draw(st.booleans()):
            del node[path[-1]]
        else:
            old = node[path[-1]]
            scale = draw(st.sampled_from([-1.0, 0.0, 1e-9, 1e9, 1e30]))
            numeric = isinstance(old, int | float) and not isinstance(old, bool)
            node[path[-1]] = old * scale if numeric and draw(st.booleans()) else draw(ODD)
    return config


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(config=broken_configs())
def test_any_broken_config_gives_a_config_error_with_short_lines(config):
    """Loading and validating (not the stiffness computation) end in a model or a ConfigError."""
    try:
        cfg.check(config)
        if "system" in config:
            assert all(i > 0 for i in gd.GearBearingSystem.from_config(config).inertias)
        gd.GearPair.from_config(config).summary()
        cfg.stiffness_settings(config)
    except ConfigError as exc:
        assert exc.problems
        for p in exc.problems:
            assert "\n" not in p and len(p) < 600, p  # [system] lists its 30 valid keys
            assert not any(n in p for n in NOISE), p


# -- the command line -------------------------------------------------------------------------
def _geardyn(*args, cwd) -> subprocess.CompletedProcess:
    return subprocess.run([str(GEARDYN), *args], capture_output=True, text=True, timeout=120, cwd=cwd)


@pytest.fixture(scope="module")
def example_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("cfg") / "mine.toml"
    path.write_text(EXAMPLE)
    return path


BAD_CLI = [
    (
        ["--set", "pair.pressure_angle_deg=45"],
        ["[pair] pressure_angle_deg = 45: must be below 35° (allowed: 10° < pressure_angle_deg < 35°)"],
    ),
    (
        ["--set", "system.mas_pinion=1"],
        ["--set system.mas_pinion: [system] mas_pinion: unknown key (did you mean 'mass_pinion'?)"],
    ),
    (
        ["--set", "stiffness.mu=nan", "--set", "pair.pinion.z=abc"],
        ["[stiffness] mu = nan: must be finite", "[pair.pinion] z = 'abc': must be an integer"],
    ),
    (["--set", "system.mu=0.2"], ["--set system.mu: [system] mu: set it as [stiffness] mu"]),
]
SUBCOMMANDS = {
    "tvms": [],
    "response": ["--periods", "2", "--transient", "2"],
    "bifurcation": ["--omega", "0.95:0.96:2", "--transient", "2", "--record", "4"],
}


@pytest.mark.parametrize("command", list(SUBCOMMANDS))
@pytest.mark.parametrize("args, lines", BAD_CLI, ids=["degrees", "set-typo", "two-problems", "mu-in-system"])
def test_cli_prints_one_line_per_problem_and_exits_2(command, args, lines, example_file, tmp_path):
    out = tmp_path / "out"
    r = _geardyn(
        command, "--config", str(example_file), *SUBCOMMANDS[command], *args, "--out", str(out), cwd=tmp_path
    )
    assert r.returncode == 2, r.stderr
    got = r.stderr.splitlines()
    assert len(got) == len(lines) and all(g.startswith(f"error: {want}") for g, want in zip(got, lines)), (
        r.stderr
    )
    assert not out.exists()  # refused before any work


def test_cli_names_an_unknown_table_of_a_config_file(tmp_path):
    path = tmp_path / "typo.toml"
    path.write_text(EXAMPLE.replace("[stiffness]", "[stiffnes]"))
    for command in SUBCOMMANDS:
        r = _geardyn(
            command, "--config", str(path), *SUBCOMMANDS[command], "--out", str(tmp_path / "o"), cwd=tmp_path
        )
        assert r.returncode == 2 and r.stderr.startswith(
            "error: [stiffnes]: unknown table (did you mean [stiffness]?)"
        ), r.stderr
        assert "Traceback" not in r.stderr


@pytest.mark.parametrize("command", ["response", "orbit"])
def test_cli_refuses_an_unknown_stiffness_model_without_a_traceback(command, tmp_path):
    r = _geardyn(command, "--stiffness", "splines", "--out", str(tmp_path), cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert r.stderr.startswith("error: [system] stiffness = 'splines': must be one of 'dtvms'"), r.stderr


def test_tvms_reads_the_stiffness_table_the_dynamics_read(example_file, tmp_path):
    sets = ["--set", "stiffness.mu=0.05", "--set", "stiffness.order=6", "--set", "stiffness.window_periods=3"]
    r = _geardyn("tvms", "--config", str(example_file), *sets, "--out", str(tmp_path), "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["mu"] == 0.05 and len(s["fourier_exact"]["a"]) == 6 and s["fourier_free"]["window_periods"] == 3
    system = gd.GearBearingSystem.from_config(cfg.resolve(config=example_file, sets=sets[1::2]))
    assert (system.mu, system.fourier_order, system.fourier_window_periods) == (0.05, 6, 3)


def test_an_unreadable_config_file_is_named_with_what_is_wrong(tmp_path):
    (tmp_path / "adir.toml").mkdir()
    with pytest.raises(ValueError, match=r"adir.toml is a directory, not a file"):
        cfg.load_config(tmp_path / "adir.toml")
    latin1 = tmp_path / "latin1.toml"
    latin1.write_bytes('[meta]\nname = "Zahnrad für Prüfstand"\n'.encode("latin-1"))
    with pytest.raises(ValueError, match=r"latin1.toml is not UTF-8 text \(byte \d+: "):
        cfg.load_config(latin1)
    with pytest.raises(ValueError, match=r"missing.toml does not exist"):
        cfg.load_config(tmp_path / "missing.toml")
