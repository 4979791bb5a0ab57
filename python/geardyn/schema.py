"""The TOML tables of a config derived from the models they feed, and every problem of a config
as one line naming its TOML location, the value and the allowed range with its unit.

Generic over the tables (`Tables`, name → `Table`): a model reads its own tables with it
(`GearPair.from_config`), and geardyn.config checks a whole config with every table
(`geardyn.config.schema`).
"""

from __future__ import annotations

import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ValidationError
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined

from geardyn.fields import ConfigError, Key, did_you_mean, number_text, range_text, show_value


@dataclass(frozen=True)
class Table:
    """One TOML table: its keys, its sub-tables and the fields of its model set elsewhere."""

    name: str
    model: type[BaseModel]
    keys: dict[str, Key]
    children: dict[str, str] = field(default_factory=dict)  # field → table name
    moved: dict[str, tuple[str, str]] = field(default_factory=dict)  # field → (table, key)
    array: bool = False  # [[name]]: a list of such tables

    @property
    def valid(self) -> list[str]:
        """The keys a config may write in this table."""
        return [*self.keys, *(f for f in self.children if _own_child(self, f))]


#: The tables of a config by name (dotted for sub-tables, e.g. "pair.pinion"), in file order.
Tables = dict[str, Table]


def _submodel(annotation: Any) -> tuple[type[BaseModel], bool] | None:
    """(model, is_list) when a field holds a sub-model (optional or a list of them)."""
    args = typing.get_args(annotation)
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation, False
    if typing.get_origin(annotation) is list and args and _submodel(args[0]):
        return _submodel(args[0])[0], True
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        subs = [_submodel(a) for a in args if a is not type(None)]
        return subs[0] if len(subs) == 1 else None
    return None


def derive(
    name: str,
    model: type[BaseModel],
    array: bool = False,
    links: dict[str, str] | None = None,
    moved: dict[str, tuple[str, str]] | None = None,
) -> dict[str, Table]:
    """The table of a model and, recursively, the tables of its sub-models."""
    links, moved = links or {}, moved or {}
    keys, children, tables = {}, {}, {}
    for fname, info in model.model_fields.items():
        if fname in links:
            children[fname] = links[fname]
        elif fname in moved:
            continue
        elif sub := _submodel(info.annotation):
            children[fname] = f"{name}.{fname}"
            tables |= derive(f"{name}.{fname}", sub[0], array=sub[1])
        else:
            keys[fname] = Key(fname, info, (fname,))
    for alias, (target, note) in getattr(model, "config_aliases", {}).items():
        path = tuple(target.split("."))
        info = model.model_fields[path[0]]
        for part in path[1:]:
            info = _submodel(info.annotation)[0].model_fields[part]
        keys = _insert_after(keys, path[0], Key(alias, info, path, degrees=alias.endswith("_deg"), note=note))
    return {name: Table(name, model, keys, children, moved, array), **tables}


def _insert_after(keys: dict[str, Key], after: str, key: Key) -> dict[str, Key]:
    """keys with `key` placed after `after` (at the end when `after` is not a key)."""
    items = list(keys.items())
    at = next((i + 1 for i, (k, _) in enumerate(items) if k == after), len(items))
    return dict([*items[:at], (key.name, key), *items[at:]])


def suggest(tables: Tables, word: str, candidates: list[str], fmt: str = "{!r}") -> str:
    """`did_you_mean`, or where else among `tables` the word is a key."""
    close = did_you_mean(word, candidates, fmt)
    if close:
        return close
    homes = [t.name for t in tables.values() if word in t.keys and not t.array]
    return f" (did you mean [{homes[0]}] {word}?)" if homes else ""


def _unknown_key(tables: Tables, table: Table, key: str, label: str) -> str:
    """The message for a key `table` does not have (`label` names it): where it belongs, or a
    close match, and the valid keys."""
    if key in table.moved:
        t, k = table.moved[key]
        return f"{label}: set it as [{t}] {k} (one value for `geardyn tvms` and the dynamics)"
    return f"{label}: unknown key{suggest(tables, key, table.valid)}; valid keys: {', '.join(table.valid)}"


def _numeric(info: FieldInfo) -> str | None:
    """'a number' / 'an integer' for a numeric field (pydantic would take true for 1)."""
    kinds = {info.annotation, *typing.get_args(info.annotation)}
    return "an integer" if int in kinds else "a number" if float in kinds else None


def _own_child(table: Table, key: str) -> bool:
    """A sub-table written inside this table (not a link such as [system] → [pair])."""
    return table.children.get(key, "").startswith(table.name + ".")


def _table_problems(tables: Tables, table: Table, data: dict, prefix: str | None = None) -> list[str]:
    """Unknown keys (with a suggestion) and booleans given for numbers, in one table and below;
    `prefix` labels the keys of an array item ('[system] te[0].')."""
    prefix = prefix or f"[{table.name}] "
    out = []
    for k, v in data.items():
        if k in table.keys:
            kind = _numeric(table.keys[k].info)
            if isinstance(v, bool) and kind:
                out.append(f"{prefix}{k} = {show_value(v)}: must be {kind}")
        elif _own_child(table, k):
            child = tables[table.children[k]]
            if child.array and isinstance(v, list):
                for i, item in enumerate(v):
                    if isinstance(item, dict):
                        out += _table_problems(tables, child, item, f"{prefix}{k}[{i}].")
            elif isinstance(v, dict):
                out += _table_problems(tables, child, v)
        else:
            out.append(_unknown_key(tables, table, k, f"{prefix}{k}"))
    return out


def key_problems(tables: Tables, config: dict) -> list[str]:
    """Every unknown table or key of a config, each with a suggestion and the valid ones."""
    tops, out = [n for n in tables if "." not in n], []
    for name, value in config.items():
        if name not in tops:
            hint = suggest(tables, name, tops, "[{}]")
            out.append(f"[{name}]: unknown table{hint}; tables: {', '.join(tops)}")
        elif not isinstance(value, dict):
            out.append(f"[{name}]: must be a table, got {show_value(value)}")
        else:
            out += _table_problems(tables, tables[name], value)
    return out


def set_key_problem(tables: Tables, parts: list[str]) -> str | None:
    """Why a dotted --set key does not name a value of the schema (None: it does)."""
    tops = [n for n in tables if "." not in n]
    if parts[0] not in tops:
        hint = suggest(tables, parts[0], tops, "[{}]")
        return f"[{parts[0]}]: unknown table{hint}; tables: {', '.join(tops)}"
    table = tables[parts[0]]
    for j, part in enumerate(parts[1:], start=1):
        last = j == len(parts) - 1
        if part in table.keys:
            return None if last else f"[{table.name}] {part} is a value, not a table"
        if not _own_child(table, part):
            return _unknown_key(tables, table, part, f"[{table.name}] {part}")
        if last:
            return None  # a whole sub-table, given inline
        table = tables[table.children[part]]
        if table.array:
            return f"[[{table.name}]] is a list of tables: edit it in the config file"
    return f"[{table.name}] is a table: give one of its keys ({', '.join(table.valid)})"


_TYPE_WORDS = {
    "int_type": "must be an integer",
    "int_parsing": "must be an integer",
    "int_from_float": "must be an integer",
    "float_type": "must be a number",
    "float_parsing": "must be a number",
    "finite_number": "must be finite",
    "string_type": "must be a string",
    "list_type": "must be a list",
    "tuple_type": "must be a list",
    "model_type": "must be a table",
    "model_attributes_type": "must be a table",
    "dict_type": "must be a table",
    "extra_forbidden": "unknown key",
}
_BOUNDS = {
    "greater_than": ("gt", "above"),
    "greater_than_equal": ("ge", "at least"),
    "less_than": ("lt", "below"),
    "less_than_equal": ("le", "at most"),
}


@dataclass
class _Place:
    """Where a model error sits in the config file."""

    table: str
    key: str | None = None  # None: the table itself
    spec: Key | None = None
    value: Any = PydanticUndefined  # the value as written, when it differs from the model input

    @property
    def label(self) -> str:
        return f"[{self.table}] {self.key}" if self.key else f"[{self.table}]"


def table_data(config: dict, name: str) -> dict:
    """The keys a config gives in table `name` (dotted, e.g. "pair.pinion"); {} if none."""
    node: Any = config
    for part in name.split("."):
        node = node.get(part, {}) if isinstance(node, dict) else {}
    return node if isinstance(node, dict) else {}


def _locate(tables: Tables, root: str, loc: tuple, config: dict) -> _Place:
    """Map a pydantic error location (relative to the model of table `root`) to the config."""
    table, shown, rel, key = tables[root], root, [], ""
    for i, part in enumerate(loc):
        if isinstance(part, int):
            key += f"[{part}]"
            continue
        if not key and part in table.moved:
            t, k = table.moved[part]
            return _Place(t, k + "".join(f"[{p}]" for p in loc[i + 1 :]), tables[t].keys[k])
        rel.append(part)
        if part in table.children:
            table = tables[table.children[part]]
            if not table.array and not key:
                shown, rel = table.name, []
                continue
        key += f".{part}" if key else part
    if not key:
        return _Place(shown)
    spec = table.keys.get(rel[-1]) if rel else None
    data = table_data(config, shown)
    for alias in tables[shown].keys.values():  # reported under the alias the config used
        if alias.target != (alias.name,) and alias.target == tuple(rel) and alias.name in data:
            return _Place(shown, alias.name, alias, data[alias.name])
    return _Place(shown, key, spec)


def _reason(err: dict, spec: Key | None) -> str:
    kind, ctx = err["type"], err.get("ctx") or {}
    allowed = f" (allowed: {range_text(spec)})" if spec and range_text(spec) else ""
    if kind in _BOUNDS:
        name, word = _BOUNDS[kind]
        limit = spec.shown(ctx[name]) if spec else ctx[name]
        return f"must be {word} {number_text(limit, spec.unit if spec else '')}{allowed}"
    if kind == "finite_number":
        return "must be finite" + allowed
    if kind in _TYPE_WORDS:
        return _TYPE_WORDS[kind]
    if kind == "literal_error":
        return f"must be one of {ctx['expected']}"
    if kind in ("too_short", "too_long"):
        n = ctx.get("min_length" if kind == "too_short" else "max_length")
        return f"must have {'at least' if kind == 'too_short' else 'at most'} {n} items"
    if kind in ("value_error", "assertion_error"):
        return str(ctx.get("error", err["msg"]))
    return str(err["msg"])


def reason(err: dict) -> str:
    """Why a model outside the config refused a value (one pydantic error), e.g. 'must be at most 12'."""
    return _reason(err, None)


def field_reason(tables: Tables, err: dict, root: str) -> str:
    """Why the model of table `root` refused a value given outside a config file (a CLI option),
    with its unit and allowed range, e.g. 'must be at most 0.5 (allowed: 0 ≤ mu ≤ 0.5)'."""
    return _reason(err, _locate(tables, root, tuple(err["loc"]), {}).spec)


def describe(tables: Tables, err: dict, root: str, config: dict) -> str:
    """One pydantic error as a config line, e.g. '[pair] pressure_angle_deg = 45: must be below 35°
    (allowed: 10° < pressure_angle_deg < 35°)' or '[system] mass_pinion: missing (kg)'."""
    place = _locate(tables, root, tuple(err["loc"]), config)
    if err["type"] == "missing":
        if place.key is None:
            return f"{place.label}: missing table"
        unit = place.spec.unit if place.spec else ""
        return f"{place.label}: missing" + (f" ({unit})" if unit not in ("", "1") else "")
    if place.key is None:
        if err["type"] in ("value_error", "assertion_error"):
            return f"{place.label} {_reason(err, None)}"
        return f"{place.label}: {_reason(err, None)}, got {show_value(err.get('input'))}"
    value = place.value if place.value is not PydanticUndefined else err.get("input")
    if isinstance(value, dict) and err["type"] == "value_error":
        # a table (e.g. one [[system.damage]]) whose model explained its own fields: the table's
        # place, not its whole contents; a union's tag in the location (crack) is not a key
        label = place.label.removesuffix(f".{value.get('kind')}") if "kind" in value else place.label
        return f"{label}: {_reason(err, None)}"
    return f"{place.label} = {show_value(value)}: {_reason(err, place.spec)}"


def _admits_text(annotation: Any) -> bool:
    """Whether a field's type takes a string somewhere (str, a Literal of strings, a str Enum, a
    path), looking through unions, lists and Annotated."""
    if annotation is str or annotation is Path:
        return True
    if isinstance(annotation, type) and issubclass(annotation, str):
        return True
    if typing.get_origin(annotation) is Literal:
        return any(isinstance(a, str) for a in typing.get_args(annotation))
    return any(_admits_text(a) for a in typing.get_args(annotation))


def _quoted_numbers(tables: Tables, table: Table, data: dict, shown: str) -> list[str]:
    """Numbers written as strings where a key takes numbers only (`z = "29"`): pydantic would read
    them as the number; docs/config.md says wrong types are refused. One line each, sub-tables too
    (other strings fall to the models' own "must be a number")."""
    problems = []
    for name, value in data.items():
        if name in table.children and isinstance(value, dict | list):
            child = tables[table.children[name]]
            items = value if isinstance(value, list) else [value]
            for item in (i for i in items if isinstance(i, dict)):
                problems += _quoted_numbers(tables, child, item, child.name if not child.array else shown)
            continue
        spec = table.keys.get(name)
        quoted = [v for v in (value if isinstance(value, list) else [value]) if _numeric_text(v)]
        if spec and quoted and not _admits_text(spec.info.annotation):
            problems.append(
                f"[{shown}] {name} = {show_value(value)}: must be a number, not a string "
                f"(write {quoted[0].strip()} without quotes)"
            )
    return problems


def _numeric_text(v: Any) -> bool:
    """A string pydantic would read as a number ("29", " 1.5e3")."""
    if not isinstance(v, str):
        return False
    try:
        float(v)
    except ValueError:
        return False
    return True


def validated(tables: Tables, root: str, data: dict, config: dict) -> BaseModel:
    """The model of table `root` validated from data; errors become a ConfigError, one line each."""
    quoted = _quoted_numbers(tables, tables[root], data, root)
    if quoted:
        raise ConfigError(quoted)
    try:
        return tables[root].model.model_validate(data)
    except ValidationError as exc:
        raise ConfigError([describe(tables, e, root, config) for e in exc.errors()]) from None


#: The commands a gear train ([train] in place of [pair] and [system]) runs so far.
TRAIN_COMMANDS = "geardyn modes"


def table_of(config: dict, name: str, needed_by: str) -> dict:
    if name not in config and "train" in config:
        raise ConfigError(
            [
                f"[{name}]: missing table (needed by {needed_by}); this config is a gear train ([train]), "
                f"which only `{TRAIN_COMMANDS}` runs so far (the dynamics of trains are not built yet)"
            ]
        )
    if name not in config:
        raise ConfigError([f"[{name}]: missing table (needed by {needed_by})"])
    if not isinstance(config[name], dict):
        raise ConfigError([f"[{name}]: must be a table, got {show_value(config[name])}"])
    return config[name]


def part_read(tables: Tables, config: dict) -> dict:
    """The tables of `config` that `tables` hold: what a model reading only its own tables checks
    for unknown keys (the config layer, with every table, checks the whole config)."""
    return {k: v for k, v in config.items() if k in tables}


def raise_unknown(tables: Tables, config: dict) -> None:
    problems = key_problems(tables, config)
    if problems:
        raise ConfigError(problems)
