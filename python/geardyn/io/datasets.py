"""Provenance attributes and NetCDF round-trips for result datasets."""

from __future__ import annotations

import contextlib
import datetime as _dt
import importlib
import json
import math
import platform
import threading
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from geardyn.io.outdir import atomic


def provenance(*models: Any, **extra: Any) -> dict[str, str]:
    """attrs recording who made a dataset and from what (strings only: NetCDF-safe)."""
    from geardyn._core import __version__

    attrs = {
        "geardyn_version": __version__,
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "python": platform.python_version(),
    }
    for m in models:
        attrs[f"{type(m).__name__}_json"] = m.model_dump_json()
        notes = getattr(m, "stiffness_notes", None)  # what its stiffness cannot vouch for
        if notes is not None:
            attrs["stiffness_notes_json"] = to_json(list(notes), indent=None)
    if extra:
        attrs["parameters_json"] = json.dumps(extra, default=json_default)
    return attrs


def config_summary(config: dict) -> dict[str, str]:
    """The configuration a result was computed from: its [meta] name and source."""
    meta = config.get("meta") or {}
    return {"name": str(meta.get("name") or "unnamed"), "source": str(meta.get("source") or "")}


def config_attrs(config: dict) -> dict[str, str]:
    """Dataset attrs saying which configuration made it (`config_summary`), with the whole
    resolved config (strict JSON, overrides applied) to recompute it from."""
    named = {f"config_{k}": v for k, v in config_summary(config).items()}
    return {**named, "config_json": to_json(config, indent=None)}


def json_default(obj):
    """JSON of what json cannot encode itself: the core's option objects (their dicts), numpy
    scalars and arrays."""
    if hasattr(obj, "as_dict"):
        return obj.as_dict()
    if hasattr(obj, "tolist"):
        return obj.tolist()
    return float(obj)


#: What building and writing a dataset imports on first use: xarray, the dask modules xarray
#: looks up when it builds or writes one (when dask is installed), and the NetCDF engine.
DATASET_MODULES = ("xarray", "dask.array", "dask.distributed", "h5netcdf")


def preload(modules: Iterable[str]) -> threading.Thread:
    """Import `modules` on a background thread (returned, started) while the caller computes in
    the core, which releases the GIL: about a second of imports that would otherwise hold the
    whole process after the computation. Only a head start: a module that fails to import is
    skipped here, and whoever needs it meets the failure on its own import."""
    names = tuple(modules)

    def load() -> None:
        for name in names:
            with contextlib.suppress(Exception):
                importlib.import_module(name)

    thread = threading.Thread(target=load, name="geardyn-preload", daemon=True)
    thread.start()
    _PRELOADING.append(thread)
    return thread


#: The preload threads started and not yet waited for (imports are process-wide, so is this).
_PRELOADING: list[threading.Thread] = []


def await_preloads(timeout: float | None = None) -> bool:
    """Wait for every preload to finish before importing what it imports on this thread: two
    threads importing the same package at once can meet each other's half-initialised modules
    (dask's submodules import one another; the second import then fails). With a `timeout` [s]
    (an interrupted run, which must end within a second), give up after it: False when a
    preload is still importing."""
    deadline = None if timeout is None else time.monotonic() + timeout
    for thread in list(_PRELOADING):  # joined, not popped: threads may wait at once
        thread.join(None if deadline is None else max(0.0, deadline - time.monotonic()))
        if thread.is_alive():
            return False
    _PRELOADING[:] = [t for t in _PRELOADING if t.is_alive()]
    return True


def write_netcdf(ds, path: str | Path, checkpoint: bool = False) -> Path:
    """Write with h5netcdf (the engine geardyn depends on), atomically: the file appears under
    `path` only once complete (a result file: once its command is, `geardyn.io.outdir.atomic`)."""
    with atomic(path, checkpoint) as tmp:
        ds.to_netcdf(tmp, engine="h5netcdf")
    return Path(path)


def read_netcdf(path: str | Path):
    import xarray as xr

    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()


def strict(obj):
    """`obj` as strict JSON values: numpy scalars and arrays as Python numbers and lists, the
    core's option objects as dicts, and non-finite floats (NaN, ±∞: "not computed" or "never")
    as None, so that every JSON geardyn writes parses with a strict parser."""
    if isinstance(obj, dict):
        return {str(k): strict(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple | set):
        return [strict(v) for v in obj]
    if hasattr(obj, "as_dict"):
        return strict(obj.as_dict())
    if hasattr(obj, "tolist"):  # numpy arrays and scalars
        return strict(obj.tolist())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, str | int | float | bool) or obj is None:
        return obj
    if isinstance(obj, Path):
        return str(obj)
    return str(obj)


def to_json(obj, indent: int | None = 2) -> str:
    """Strict JSON text of `obj` (see `strict`)."""
    return json.dumps(strict(obj), indent=indent, allow_nan=False, ensure_ascii=False)


def column_name(name: str, units: str | None) -> str:
    """A CSV column / JSON key with its unit, in ASCII: delta_m, delta_dot_m_per_s,
    mesh_stiffness_N_per_m, acceleration_m_per_s2."""
    if not units or units == "1":
        return name
    ascii_units = units.replace("²", "2").replace("³", "3").replace("/", "_per_").replace(" ", "_")
    return f"{name}_{ascii_units}"


def table_of(ds, dim: str) -> tuple[list[str], list]:
    """The coordinates and variables of `ds` along `dim` alone, as (column names with units,
    columns): the flat table of a dataset's records (e.g. a response's time series)."""
    names, cols = [], []
    for k, v in {**ds.coords, **ds.data_vars}.items():
        if v.dims == (dim,) and v.dtype.kind in "fiub":
            names.append(column_name(str(k), v.attrs.get("units")))
            cols.append(v.values)
    return names, cols


def write_table(
    ds, dim: str, path: str | Path, parquet: bool = True, stride: int = 1, progress=None
) -> list[Path]:
    """`table_of(ds, dim)` as CSV at `path`, and beside it as Parquet (same stem) when pyarrow
    is installed and `parquet`; every `stride`-th record; the files written. `progress(done,
    total)` is told the CSV rows written, every TABLE_BLOCK rows."""
    import numpy as np

    from geardyn.io.outdir import write_csv

    names, cols = table_of(ds, dim)
    cols = [c[::stride] for c in cols]
    path = Path(path)
    table = np.column_stack(cols) if cols else np.empty((0, 0))
    written = [write_csv(path, names, _blocks(table, progress))]
    if parquet and _has_pyarrow():
        import pandas as pd

        target = path.with_suffix(".parquet")
        with atomic(target) as tmp:
            pd.DataFrame(dict(zip(names, cols))).to_parquet(tmp, index=False)
        written.append(target)
    return written


#: Rows of a table written between two progress reports.
TABLE_BLOCK = 100_000


def _blocks(table, progress):
    """The rows of `table`, reporting each block of TABLE_BLOCK written to `progress`."""
    for a in range(0, len(table), TABLE_BLOCK):
        yield from table[a : a + TABLE_BLOCK]
        if progress is not None:
            progress(min(a + TABLE_BLOCK, len(table)), len(table))


def _has_pyarrow() -> bool:
    import importlib.util

    return importlib.util.find_spec("pyarrow") is not None
