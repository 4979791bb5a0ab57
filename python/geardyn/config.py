"""Configuration files: built-in presets, TOML configs, and `--set key=value` overrides.

A config is a nested dict with the tables [meta], [pair] (+ [pair.pinion], [pair.gear]),
[stiffness] and, for the dynamics, [system]. Presets live in python/geardyn/presets/.
"""

from __future__ import annotations

import copy
import json
import tomllib
from pathlib import Path
from typing import Any

PRESET_DIR = Path(__file__).parent / "presets"


def preset_path(name: str) -> Path:
    """Path of a built-in preset; the error lists the ones that exist."""
    path = PRESET_DIR / f"{name}.toml"
    if not path.is_file():
        known = sorted(p.stem for p in PRESET_DIR.glob("*.toml"))
        raise ValueError(f"unknown preset {name!r}; available: {', '.join(known)}")
    return path


def load_config(path: str | Path) -> dict[str, Any]:
    """Parse a geardyn TOML config file (same schema as the presets)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"config file {path} does not exist")
    with path.open("rb") as fh:
        try:
            return tomllib.load(fh)
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"config file {path} is not valid TOML: {exc}") from None


def parse_value(text: str) -> Any:
    """A --set value: JSON/TOML scalar (number, true/false, quoted string, list) or a bare string."""
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        try:
            return tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            return text


def apply_overrides(config: dict[str, Any], sets: list[str]) -> dict[str, Any]:
    """Return a copy of config with each 'dotted.key=value' applied (e.g. pair.pinion.z=20)."""
    out = copy.deepcopy(config)
    for item in sets:
        if "=" not in item:
            raise ValueError(f"--set expects key=value, got {item!r}")
        key, value = item.split("=", 1)
        parts = key.strip().split(".")
        node = out
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise ValueError(f"--set {key}: {p!r} is not a table")
        node[parts[-1]] = parse_value(value.strip())
    return out


def resolve(
    preset: str | None = None, config: str | Path | None = None, sets: list[str] | None = None
) -> dict[str, Any]:
    """The config a command runs on: a preset or a file (not both), then the overrides."""
    if preset and config:
        raise ValueError("give --preset or --config, not both")
    base = load_config(config) if config else load_config(preset_path(preset or "chen2026"))
    return apply_overrides(base, sets or [])
