"""The [calibration] record: a search result written into a preset TOML file, its calibrated
[system] values marked, and the warnings on what its J means."""

from __future__ import annotations

import json
from pathlib import Path

from geardyn.config import REPLACES, schema
from geardyn.config.calibration import CalibrationRecord
from geardyn.io.outdir import write_text
from geardyn.model.system import GearBearingSystem
from geardyn.studies.calibrate.candidates import apply, te_harmonics


def target_warnings(config: dict) -> list[str]:
    """Why a calibration's J may not mean what it says: the targets are the paper's outcomes, on
    the paper's pair (`reference.is_paper_config`)."""
    from geardyn.io.paper import is_paper_config

    if is_paper_config(config):
        return []
    name = (config.get("meta") or {}).get("name") or "unnamed"
    return [
        f"config {name!r} is not the paper's pair (chen2026): the targets are the paper's route and "
        "disengagement ratios, so J measures how far this pair's outcomes are from the paper's, "
        "not how well its unknowns are identified"
    ]


CALIBRATED = "calibrated (geardyn calibrate, see [calibration])"


def _toml_value(value, exact: bool = False) -> str:
    """A value as TOML: floats exact (repr) or to 6 digits, and always with a point or exponent."""
    if isinstance(value, list | str | bool):
        return json.dumps(value, ensure_ascii=False)
    if not isinstance(value, float):
        return str(value)
    text = repr(value) if exact else f"{value:.6g}"
    return text if any(c in text for c in ".en") else text + ".0"


def _toml_line(key: str, text: str, unit: str, note: str) -> str:
    """`key = value  # unit  note`: every number in a preset names its unit."""
    return f"{key} = {text}  # {unit + '  ' if unit else ''}{note}"


def record_lines(result: dict) -> list[str]:
    """The [calibration] table of a search result, one commented line per CalibrationRecord
    field that it sets (a field of the other objective is left out)."""
    best = result["best"]
    record = CalibrationRecord(
        method=result.get("method", "sweep"),
        **{k: v for k, v in result["settings"].items() if k in CalibrationRecord.model_fields},
        **{k: best[k] for k in CalibrationRecord.model_fields if best.get(k) not in (None, [])},
        evaluations=result["evaluations"],
        calibrated=list(best["params"]),
    )
    keys = schema()["calibration"].keys
    return [
        "[calibration]",
        "# written by `geardyn calibrate --write-preset`: the values above marked calibrated",
        *[
            _toml_line(k, _toml_value(v), keys[k].unit, keys[k].info.description)
            for k, v in record.model_dump(exclude_none=True).items()
        ],
    ]


def system_values(config: dict, params: dict) -> dict:
    """The [system] values of a search result: its unknowns as the fields of the candidate
    system (inertia_factor → both inertias, a second TE harmonic → the te list)."""
    values = {k: v for k, v in params.items() if k not in ("inertia_factor", "te_ratio2", "te_phase2")}
    if "te_ratio2" in params:
        del values["te_amplitude"]
        values["te"] = te_harmonics(params)
    if "inertia_factor" in params:
        system = apply(GearBearingSystem.from_config(config), params)
        values.update(inertia_pinion=system.inertia_pinion, inertia_gear=system.inertia_gear)
    return values


def _te_toml(harmonics: list[dict]) -> str:
    """The te list as an inline TOML array of tables, floats exact."""
    return (
        "["
        + ", ".join(
            "{ " + ", ".join(f"{k} = {_toml_value(v, exact=True)}" for k, v in h.items()) + " }"
            for h in harmonics
        )
        + "]"
    )


def write_preset(path: Path, result: dict) -> None:
    """Put the calibrated values and the search record into a preset TOML file, in place."""
    import tomllib

    text = path.read_text()
    values = system_values(tomllib.loads(text), result["best"]["params"])
    dropped = {old for k in values for old in REPLACES.get(k, ())}
    lines, out, in_system, seen = text.splitlines(), [], False, set()
    keys = schema()["system"].keys

    def line(k):
        if k == "te":
            return _toml_line(k, _te_toml(values[k]), "m, rad", CALIBRATED)
        return _toml_line(k, _toml_value(float(values[k]), exact=True), keys[k].unit, CALIBRATED)

    def missing():  # calibrated keys the [system] table did not have yet
        return [line(k) for k in values if k not in seen]

    for raw in lines:
        stripped = raw.strip()
        if stripped.startswith("["):
            if in_system:  # before the blank and comment lines that introduce the next table
                cut = len(out)
                while cut and (not out[cut - 1].strip() or out[cut - 1].lstrip().startswith("#")):
                    cut -= 1
                out[cut:cut] = missing()
                seen |= set(values)
            in_system = stripped == "[system]"
        key = stripped.split("=")[0].strip() if "=" in stripped and not stripped.startswith("#") else None
        if in_system and key in dropped:
            continue
        if in_system and key in values:
            raw = line(key)
            seen.add(key)
        if stripped == "[calibration]":
            break
        out.append(raw)
    if in_system:
        out += missing()
    while out and not out[-1].strip():  # two blank lines before the table, however often rewritten
        out.pop()
    best = {**result["best"], "params": values}
    out += ["", "", *record_lines({**result, "best": best}), ""]
    write_text(path, "\n".join(out))
