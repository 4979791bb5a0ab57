"""The options the `geardyn` subcommands share (their types, each with its flag and help), and
the parsing of a sweep's --omega."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

import geardyn.config as cfg
from geardyn.cli.app import _fail

Preset = Annotated[str | None, typer.Option("--preset", help="built-in preset name (default chen2026)")]
Config = Annotated[Path | None, typer.Option("--config", help="TOML config file")]
Sets = Annotated[list[str] | None, typer.Option("--set", help="override a field: key=value (repeatable)")]
Out = Annotated[Path, typer.Option("--out", help="output directory for figures and data")]
Json = Annotated[bool, typer.Option("--json", help="print a machine-readable summary on stdout")]
Scheduler = Annotated[
    str | None, typer.Option("--scheduler", help="address of a running dask scheduler, tcp://host:8786")
]
Workers = Annotated[
    int | None, typer.Option("--workers", help="start a local Dask cluster of N worker processes")
]
Threads = Annotated[int | None, typer.Option("--threads", min=1, help="worker threads (default: all cores)")]
Resume = Annotated[
    bool, typer.Option("--resume", help="continue the interrupted sweep in --out (same inputs)")
]
Overwrite = Annotated[
    bool, typer.Option("--overwrite", help="discard the sweep checkpoints in --out and start anew")
]


StiffnessOpt = Annotated[
    str | None,
    typer.Option(
        "--stiffness", help="dtvms | fttvms | fttvms_free | rectangular | constant (default: the preset's)"
    ),
]
Omega = Annotated[float, typer.Option("--omega", help="dimensionless mesh frequency Ω = ω_h/ω_n")]
Rtol = Annotated[float, typer.Option("--rtol", help="relative tolerance (dimensionless states)")]
MethodOpt = Annotated[
    str,
    typer.Option(
        "--method",
        help="dop853 | dopri5 (event-driven Dormand–Prince 8th / 5th order) | rk4 (the paper's, "
        "blind to events) | rk4-events",
    ),
]


def _omega_grid(text: str):
    """The Ω values of a sweep's --omega (start:stop:count or a list): at least two, increasing
    (the sweep's direction is its own option); else exit 2."""
    from geardyn.analysis.intervals import parse_range

    try:
        grid = parse_range(text)
    except ValueError as exc:
        _fail(f"--omega: {exc}")
    if len(grid) < 2:
        _fail(f"--omega {text}: a sweep needs at least 2 values of Ω (one Ω: geardyn response or orbit)")
    _increasing(f"--omega {text}", grid, "a sweep's direction is --direction up, down or both")
    return grid


def _increasing(shown: str, grid, why: str) -> None:
    """Exit 2 unless the values of a grid (`shown`: the option as typed) increase, each once:
    a reversed grid or a repeated value is refused, never reordered or computed twice."""
    import numpy as np

    if np.any(np.diff(grid) <= 0):
        _fail(f"{shown}: the values must increase, each once (give them from low to high; {why})")


def options_model(model, given: dict):
    """`model` built from the options `given` (those not None), or exit 2 naming the first option
    out of range with its value, the reason and what it is (the model field's description)."""
    from pydantic import ValidationError

    try:
        return model(**{k: v for k, v in given.items() if v is not None})
    except ValidationError as exc:
        err = exc.errors()[0]
        field = err["loc"][0]
        value = err["input"]
        shown = (
            f"{value:g}" if isinstance(value, int | float) and not isinstance(value, bool) else repr(value)
        )
        what = model.model_fields[field].description
        _fail(f"--{field.replace('_', '-')} {shown}: {cfg.reason(err)} ({what})")
