"""Configuration files: built-in presets, TOML configs, `--set key=value` overrides, their schema.

A config is a nested dict of TOML tables: [meta], [pair] (+ [pair.pinion], [pair.gear]),
[stiffness], for the dynamics [system] (+ [[system.te]], [system.fourier_coefficients]), and the
record [calibration]. Presets live in python/geardyn/presets/.

The schema (tables, keys, types, units, defaults, ranges) is derived from the pydantic models the
tables feed (`schema()`); the only hand-written parts are the table descriptions and the fact
that [stiffness] holds the settings the stiffness job and the dynamics share. Units are written
once, in each model field's metadata (`quantity(..., unit="m")`). Every problem of a config —
unknown table or key, wrong type, missing or out-of-range value, failed model check — becomes
one line of a `ConfigError` naming the TOML location, the value and the allowed range with its
unit. docs/config.md is generated from the same schema (geardyn.config.reference).

The models read their own tables (geardyn.schema, generic over the tables); this layer
assembles every table of a config ([meta] and [calibration] besides the models') and checks a
config as a whole, reporting each problem against all of them.

μ, the Fourier order and the Fourier window are set in [stiffness] only: `geardyn tvms` and
every dynamics job read them through `stiffness_settings`, so they cannot disagree; [system]
refuses them.
"""

from __future__ import annotations

import copy
import difflib
import functools
from pathlib import Path
from typing import Any

from pydantic import BaseModel, Field, field_validator

import geardyn.schema as sc
from geardyn.config.calibration import CalibrationRecord
from geardyn.fields import STRICT, ConfigError, Key, bounds, quantity, range_text, unit_of
from geardyn.io.presets import PRESET_DIR, load_config, parse_value, preset_path
from geardyn.model import geometry, system, train
from geardyn.model.system import STIFFNESS_FIELDS
from geardyn.schema import Table, reason, table_data

__all__ = [
    "PRESET_DIR",
    "STIFFNESS_FIELDS",
    "STRICT",
    "TABLE_DOCS",
    "ConfigError",
    "Key",
    "Table",
    "apply_overrides",
    "bounds",
    "check",
    "describe",
    "did_you_mean",
    "dotted_keys",
    "field_reason",
    "key_problems",
    "load_config",
    "pair_from_config",
    "parse_value",
    "preset_path",
    "quantity",
    "range_text",
    "reason",
    "resolve",
    "schema",
    "set_key_problem",
    "stiffness_settings",
    "system_from_config",
    "table_data",
    "top_tables",
    "unit_of",
    "validated",
]

TABLE_DOCS = {
    "meta": "What the configuration is and where its values come from (not used by computations).",
    "pair": "The external involute spur gear pair; gear 1 (pinion) drives gear 2 (gear).",
    "pair.pinion": "The pinion (gear 1, driving).",
    "pair.gear": "The gear (gear 2, driven).",
    "stiffness": "The mesh stiffness settings shared by `geardyn tvms` and the dynamics: the "
    "friction coefficient, the Fourier series of the fttvms models and the literature variant of "
    "the potential-energy TVMS. They are set here only "
    "(never in [system]), so every command uses the same values.",
    "stiffness.variant": "Literature forms of the ingredients of the potential-energy TVMS "
    "(docs/stiffness.md, Variants); the defaults are geardyn's model (docs/model.md §3).",
    "system": "The gear-bearing system with backlash and friction: masses, inertias, bearings, "
    "load, backlash, transmission error, mesh damping, the stiffness model and the form.",
    "system.te": "Harmonics of the static transmission error e(t) = Σ A cos(r ω_h t + ψ), one "
    "`[[system.te]]` table each (or the shorthand te_amplitude / te_phase in [system]).",
    "system.fourier_coefficients": 'The Fourier table of stiffness = "fourier": '
    "k(θ) = a0 + Σ a_i cos(i w θ) + b_i sin(i w θ), θ the pinion angle from a pair entering "
    'contact; inline, from a CSV file, or a table geardyn ships (source = "paper_table2").',
    "system.pair_table": 'The single-pair stiffness p(q) of stiffness = "pair_table", along the path '
    "of contact (q in base pitches from the start of contact): samples, a power series with a "
    "pitch-point step, or the inverse of a Fourier table; the mesh stiffness is assembled from the "
    "geometry.",
    "system.pair_table.from_fourier": "The Fourier table whose pair stiffness is solved for (a "
    "polynomial of the pair table's degree plus a step at the pitch point).",
    "system.mesh_table": 'Mesh stiffness samples over one mesh period for stiffness = "mesh_table", '
    "with the phases where it jumps; fitted by a Chebyshev series between the jumps.",
    "train": "A gear train of external spur meshes (docs/model.md §7), in place of [pair] and "
    "[system]: its form, the reference mesh whose frequency is Ω, the input and output shafts and "
    "the load torque. `geardyn modes` reads it; the other commands need a pair.",
    "train.shaft": "One shaft, `[[train.shaft]]` each: its bearings (lateral-torsional form) and, "
    "carrying two gears, its torsional stiffness and damping.",
    "train.gear": "One gear, `[[train.gear]]` each: its shaft, teeth and blank.",
    "train.mesh": "One external spur mesh, `[[train.mesh]]` each: the pair's geometry keys of "
    "[pair], its stiffness settings, backlash, transmission error and damping, and its layout angle.",
    "train.mesh.variant": "The literature variant of the mesh's potential-energy TVMS (as "
    "[stiffness.variant]).",
    "calibration": "The record `geardyn calibrate --write-preset` writes: the search settings and "
    "the objective of the values marked calibrated (read by the report, not by computations).",
}


class Meta(BaseModel):
    """The [meta] table."""

    model_config = STRICT
    name: str | None = Field(None, description="name of the configuration")
    source: str | None = Field(None, description="where the values come from")
    assumed: list[str] = Field(
        default_factory=list,
        description='keys whose values the source does not give, e.g. "pair.youngs_modulus" (the '
        "report marks them)",
    )

    @field_validator("assumed")
    @classmethod
    def _known(cls, keys: list[str]) -> list[str]:
        known = dotted_keys()
        for k in keys:
            if k not in known:
                hint = difflib.get_close_matches(k, sorted(known), n=1)
                raise ValueError(
                    f"{k!r} is not a config key" + (f"; did you mean {hint[0]!r}?" if hint else "")
                )
        return keys


#: A config is either a pair ([pair] + [system]) or a train ([train]).
TRAIN_OR_PAIR = "[train]: a config is a gear pair ([pair], [system]) or a gear train ([train]), not both"


@functools.cache
def schema() -> dict[str, Table]:
    """Every table of a config file, in file order, derived from the models that read it."""
    return {
        **sc.derive("meta", Meta),
        **system.system_tables(),
        **train.train_tables(),
        **sc.derive("calibration", CalibrationRecord),
    }


def top_tables() -> list[str]:
    return [n for n in schema() if "." not in n]


def dotted_keys() -> set[str]:
    """Every key as 'table.key' (e.g. 'pair.pinion.z', 'stiffness.mu'); an array of tables is
    one key (e.g. 'system.te')."""
    tables = schema().values()
    return {f"{t.name}.{k}" for t in tables if not t.array for k in t.keys} | {
        t.name for t in tables if t.array
    }


def did_you_mean(word: str, candidates: list[str], fmt: str = "{!r}") -> str:
    """' (did you mean X?)' for the closest candidate, or where else the word is a key."""
    return sc.suggest(schema(), word, candidates, fmt)


def key_problems(config: dict) -> list[str]:
    """Every unknown table or key of a config, each with a suggestion and the valid ones."""
    return sc.key_problems(schema(), config)


def set_key_problem(parts: list[str]) -> str | None:
    """Why a dotted --set key does not name a value of the schema (None: it does)."""
    return sc.set_key_problem(schema(), parts)


def validated(root: str, data: dict, config: dict) -> BaseModel:
    """The model of table `root` validated from data; errors become a ConfigError, one line each."""
    return sc.validated(schema(), root, data, config)


def describe(err: dict, root: str, config: dict) -> str:
    """One pydantic error as a config line (`geardyn.schema.describe` over every table)."""
    return sc.describe(schema(), err, root, config)


def field_reason(err: dict, root: str) -> str:
    """Why the model of table `root` refused a value given outside a config file (a CLI option),
    with its unit and allowed range, e.g. 'must be at most 0.5 (allowed: 0 ≤ mu ≤ 0.5)'."""
    return sc.field_reason(schema(), err, root)


def stiffness_settings(config: dict) -> Any:
    """The [stiffness] table: the one source of μ and of the Fourier settings."""
    return system.stiffness_settings(config, schema())


def pair_from_config(config: dict, **overrides: Any):
    """The GearPair of a config's [pair] table, problems reported against every table."""
    return geometry.pair_from_config(config, schema(), **overrides)


def system_from_config(config: dict, **overrides: Any):
    """The GearBearingSystem of a config, problems reported against every table."""
    return system.system_from_config(config, schema(), **overrides)


#: [system] keys that give the transmission error another way: setting one drops the others the
#: base config has (a TE is given as te_amplitude/te_phase or as the te list, never both).
REPLACES = {"te": ("te_amplitude", "te_phase"), "te_amplitude": ("te",)}


def apply_overrides(config: dict[str, Any], sets: list[str]) -> dict[str, Any]:
    """Return a copy of config with each 'dotted.key=value' applied (e.g. pair.pinion.z=20);
    keys the schema does not know are refused (all of them at once). A TE given one way replaces
    the base's other way (`REPLACES`); both ways in the overrides are refused as in a file."""
    out = copy.deepcopy(config)
    given = {item.split("=", 1)[0].strip() for item in sets if "=" in item}
    system_keys = {key.removeprefix("system.") for key in given if key.startswith("system.")}
    for old in {old for key in system_keys for old in REPLACES.get(key, ())} - system_keys:
        out.get("system", {}).pop(old, None)
    problems = []
    for item in sets:
        if "=" not in item:
            problems.append(f"--set expects key=value, got {item!r}")
            continue
        key, value = item.split("=", 1)
        parts = key.strip().split(".")
        problem = set_key_problem(parts)
        if problem:
            problems.append(f"--set {key.strip()}: {problem}")
            continue
        node = out
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                problems.append(f"--set {key}: {p!r} is not a table in the config")
                break
        else:
            node[parts[-1]] = parse_value(value.strip())
    if problems:
        raise ConfigError(problems)
    return out


def resolve(
    preset: str | None = None, config: str | Path | None = None, sets: list[str] | None = None
) -> dict[str, Any]:
    """The config a command runs on: a preset or a file (not both), then the overrides; checked
    as a whole (`check`) before any work."""
    if preset and config:
        raise ValueError("give --preset or --config, not both")
    base = load_config(config) if config else load_config(preset_path(preset or "chen2026"))
    out = apply_overrides(base, sets or [])
    check(out)
    return out


def check(config: dict) -> None:
    """Refuse a config with all its problems at once: unknown keys first (they would also show
    up as missing fields), then the values of every table present ([system] includes [pair])."""
    sc.raise_unknown(schema(), config)
    builders = {
        "meta": lambda: validated("meta", config["meta"], config),
        "calibration": lambda: validated("calibration", config["calibration"], config),
        "stiffness": lambda: stiffness_settings(config),
        "system": lambda: system_from_config(config),
        "pair": lambda: pair_from_config(config),
        "train": lambda: train.train_from_config(config, schema()),
    }
    if "system" in config:
        del builders["pair"]
    problems: list[str] = []
    if "train" in config and ("pair" in config or "system" in config):
        problems.append(TRAIN_OR_PAIR)
    for name, build in builders.items():
        if name in config:
            try:
                build()
            except ConfigError as exc:
                problems += [p for p in exc.problems if p not in problems]
    if problems:
        raise ConfigError(problems)
