"""Where a map's chunks go: a dataset in memory or a Zarr store written by the client, each chunk
with its checksum and marker, so that an interrupted study resumes on the chunks intact."""

from __future__ import annotations

import hashlib
import json
import shutil
import warnings
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from geardyn.analysis.maps.plan import MapPlan
from geardyn.analysis.maps.variables import AXIS_LABELS, AXIS_UNITS, CHECKSUM, MARKER, STORE_FORMAT, VARIABLES
from geardyn.engine.options import plain
from geardyn.io.outdir import reuse_kept
from geardyn.model.system import GearBearingSystem


def _template(plan: MapPlan, attrs: dict, lazy: bool):
    """The map's dataset before any chunk is done: fill values (dask-backed when lazy)."""
    import xarray as xr

    coords = {
        d: (d, np.asarray(v), {"units": AXIS_UNITS.get(d, ""), "long_name": AXIS_LABELS.get(d, d)})
        for d, v in zip(plan.dims, plan.values)
    }
    if lazy:
        import dask.array as da

        def full(shape, fill, dtype, chunks):
            return da.full(shape, fill, dtype=dtype, chunks=chunks)
    else:

        def full(shape, fill, dtype, chunks):
            return np.full(shape, fill, dtype=dtype)

    data = {
        k: (plan.dims, full(plan.shape, fill, dt, plan.chunks), dict(a))
        for k, (dt, fill, a) in VARIABLES.items()
    }
    per_chunk = (min(plan.n_chunks, 1024),)
    data[MARKER] = (
        ("chunk",),
        full((plan.n_chunks,), np.nan, "float64", per_chunk),
        {"units": "s", "long_name": "core wall time of each chunk on one worker thread (NaN: not done)"},
    )
    data[CHECKSUM] = (
        ("chunk",),
        full((plan.n_chunks,), 0, "int64", per_chunk),
        {"long_name": "digest of each done chunk's data (verified when the store is resumed)"},
    )
    return xr.Dataset(data, coords=coords, attrs=attrs)


def _attrs(plan: MapPlan) -> dict:
    from geardyn.io.datasets import provenance

    system = GearBearingSystem.model_validate_json(plan.system_json)
    options = plain(plan.options)
    attrs = provenance(system, **options)
    attrs.update(
        {
            "geardyn_map": STORE_FORMAT,
            "inputs_fingerprint": plan.fingerprint,
            "stiffness_model": system.stiffness,
            "stiffness_scale_N_per_m": system.mean_stiffness,
            "stiffness_scale": system.stiffness_scale_source,
            "axes": json.dumps(list(plan.dims)),
            "chain_axis": plan.dims[plan.chain_dim],
            "chunk_shape": json.dumps(list(plan.chunks)),
            "chain_length": options["chain_length"],
            "warmup": options["warmup"],
            "continuation": int(options["continuation"]),
            "max_min_delta": "over the stroboscopic section points of each point",
            # the axes are scalar fields: the teeth, hence the revolution, are the same everywhere
            "revolution_period": system.revolution_period,
        }
    )
    if plan.omega is not None:
        attrs["omega"] = plan.omega
    return attrs


class _MemorySink:
    def __init__(self, plan: MapPlan, attrs: dict):
        self.ds = _template(plan, {**_attrs(plan), **attrs}, lazy=False)

    def done(self) -> set[int]:
        return set()

    def write(self, chunk: int, sl: tuple[slice, ...], result: dict) -> None:
        for k, v in result["data"].items():
            self.ds[k].data[sl] = v
        self.ds[CHECKSUM].data[chunk] = _checksum(result["data"])
        self.ds[MARKER].data[chunk] = result["wall_time_s"]


def _checksum(block: Mapping[str, np.ndarray]) -> int:
    """Digest of one chunk's data, every variable in its stored dtype."""
    h = hashlib.blake2b(digest_size=8)
    for k, (dtype, _, _) in VARIABLES.items():
        h.update(np.ascontiguousarray(block[k], dtype=dtype).tobytes())
    return int.from_bytes(h.digest(), "little", signed=True)


def _store_attrs(path: Path) -> dict:
    """The attributes of the geardyn map store at `path` (any store format)."""
    import zarr

    try:
        attrs = dict(zarr.open_group(path, mode="r").attrs)
    except Exception:  # whatever zarr raises for a path that is no Zarr group
        if (path / "zarr.json").is_file():
            raise DamagedStore(_damaged(path, "its metadata zarr.json cannot be read")) from None
        raise ValueError(f"{path} exists and is not a Zarr store") from None
    if "geardyn_map" not in attrs:
        raise ValueError(f"{path} is not a geardyn parameter-map store")
    return attrs


class DamagedStore(ValueError):
    """A map store whose metadata or chunk markers cannot be read."""


def _damaged(path: Path, what: str) -> str:
    return f"store {path} is damaged ({what}): overwrite=True (--overwrite) replaces it, or write elsewhere"


def _done_markers(group, path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(marker, checksum) per chunk of a store's group: what says which chunks are done."""
    try:
        return group[MARKER][:], group[CHECKSUM][:]
    except Exception as exc:  # whatever the codec raises for a damaged file
        raise DamagedStore(_damaged(path, f"its chunk markers cannot be read: {exc}")) from None


class _ZarrSink:
    """A Zarr (format 3) store: xarray-openable, one Zarr chunk per map chunk, client-written."""

    def __init__(self, path: Path, plan: MapPlan, resume: bool, overwrite: bool, attrs: dict):
        try:
            import zarr
        except ImportError:
            raise ImportError("a map store needs zarr>=3 and dask: pip install -e .[distributed]") from None
        if int(zarr.__version__.split(".")[0]) < 3:
            raise ImportError(f"a map store needs zarr>=3 (Zarr format 3), found zarr {zarr.__version__}")
        if resume and overwrite:
            raise ValueError("resume=True continues a store and overwrite=True replaces it: give one")
        self.path, self.plan = path, plan
        if path.exists():
            try:
                held = _store_attrs(path)
                readable = held["geardyn_map"] == STORE_FORMAT  # a store of this format
                same = readable and held.get("inputs_fingerprint") == plan.fingerprint
                marker = _done_markers(zarr.open_group(path, mode="r"), path)[0] if readable else None
            except DamagedStore:
                if not overwrite:
                    raise
                same, marker = False, None
            complete = marker is not None and bool(np.isfinite(marker).all())
            if not reuse_kept(path, "map", same=same, complete=complete, resume=resume, overwrite=overwrite):
                shutil.rmtree(path)
        if not path.exists():
            with warnings.catch_warnings():  # consolidated metadata is a zarr-python extension to v3
                warnings.filterwarnings("ignore", message="Consolidated metadata", category=UserWarning)
                _template(plan, {**_attrs(plan), **attrs}, lazy=True).to_zarr(
                    path, mode="w-", compute=False, zarr_format=3, consolidated=True
                )
        group = self.group = zarr.open_group(path, mode="r+")
        self.arrays = {k: group[k] for k in VARIABLES}
        self.marker, self.checksum = group[MARKER], group[CHECKSUM]

    def done(self) -> set[int]:
        """The chunks marked done whose data on disk is intact (checksum): a chunk with a lost
        or damaged file is recomputed, with a warning."""
        marker, expected = _done_markers(self.group, self.path)
        marked = [int(i) for i in np.flatnonzero(np.isfinite(marker))]
        if not marked:
            return set()
        intact = [self._intact(c, expected[c]) for c in marked]  # ≈ 6 ms per chunk
        lost = [c for c, ok in zip(marked, intact) if not ok]
        if lost:
            shown = ", ".join(map(str, lost[:10])) + (", …" if len(lost) > 10 else "")
            warnings.warn(
                f"store {self.path}: {len(lost)} chunk(s) marked done have lost or damaged data "
                f"(chunks {shown}): they are recomputed",
                stacklevel=3,
            )
        return {c for c, ok in zip(marked, intact) if ok}

    def _intact(self, chunk: int, checksum: int) -> bool:
        sl = self.plan.chunk_slices(chunk)
        try:
            block = {k: a[sl] for k, a in self.arrays.items()}
        except Exception:  # a damaged chunk file: whatever its codec raises
            return False
        return _checksum(block) == checksum

    def write(self, chunk: int, sl: tuple[slice, ...], result: dict) -> None:
        # zarr's local store replaces each chunk file atomically; checksum and marker go last,
        # so a chunk counts as done only once all its data is on disk
        for k, v in result["data"].items():
            self.arrays[k][sl] = v
        self.checksum[chunk] = _checksum(result["data"])
        self.marker[chunk] = result["wall_time_s"]
