"""The checkpoint folder of a sweep: claiming it for one sweep (its manifest and the inputs'
fingerprint), writing each finished chain and the partial dataset as the sweep goes, reading
them back on resume (each chain verified) and clearing them."""

from __future__ import annotations

import json
import re
import warnings
import zipfile
from pathlib import Path

import numpy as np

from geardyn.analysis.sweep.chains import CHAIN_KEYS, DIRECTIONS, SEGMENT_KEYS, TEXT_KEYS
from geardyn.io.outdir import atomic, reuse_kept, write_text

_STORED = "stored"  # a chain dict's flag: its file in the checkpoint is this run's, verified

#: The checkpoint file that keeps a sweep's start (its lead-in), so that a resume reuses it.
START_FILE = "start.json"
#: A checkpoint's partial dataset: what the sweep has finished, in one NetCDF file.
PARTIAL_DATASET = "partial.nc"
#: Seconds between rewrites of a checkpoint's partial dataset (`partial.nc`): the chains are
#: written as they finish (what resume needs); the dataset, a whole NetCDF file, is rewritten at
#: most this often, and always when the sweep ends or is interrupted.
PARTIAL_EVERY_S = 5.0
#: The most values (× directions) whose checkpoint work is done in the middle of a sweep or after
#: an interrupt: the partial dataset (and, after Ctrl-C, the chains not yet written) of a
#: larger sweep would take seconds to build and write, uninterruptibly, so a larger sweep writes
#: its partial dataset only when it ends, and an interrupt keeps the chains already on disk.
BOUNDED_VALUES = 20_000


def _open_checkpoint(checkpoint, key: str, directions: list[str], resume: bool, overwrite: bool) -> dict:
    """Claim the checkpoint folder for the sweep `key`; the chains it may reuse (on resume).

    A completed checkpoint is a finished result: a new run replaces it, as every result is
    replaced by a rerun (`resume` reuses it if it is this sweep's). An interrupted one is
    unfinished work: continued with `resume` (this sweep's only), discarded with `overwrite`,
    else refused: neither silent reuse nor silent loss."""
    done: dict[str, dict[int, dict]] = {d: {} for d in directions}
    if checkpoint is None:
        if resume:
            raise ValueError("resume=True needs the checkpoint folder of the interrupted sweep")
        return done
    if resume and overwrite:
        raise ValueError("resume=True continues a checkpoint and overwrite=True discards it: give one")
    folder = Path(checkpoint)
    held = _manifest(folder)
    if held == {}:
        _refuse_damaged(folder, overwrite)
    if held is not None:
        same, complete = held.get("fingerprint") == key, held.get("complete") is True
        if reuse_kept(
            folder, "sweep checkpoint", same=same, complete=complete, resume=resume, overwrite=overwrite
        ):
            done = _load_chains(folder, key, directions)
        else:
            _clear_checkpoint(folder)
    _write_manifest(folder, key, complete=False)
    return done


def _finish_checkpoint(checkpoint, key: str) -> None:
    if checkpoint is not None:
        _write_manifest(Path(checkpoint), key, complete=True)


def _write_manifest(folder: Path, key: str, complete: bool) -> None:
    write_text(
        folder / "manifest.json", json.dumps({"fingerprint": key, "complete": complete}), checkpoint=True
    )


_CHAIN_FILE = re.compile(rf"({'|'.join(DIRECTIONS)})_(\d+)\.npz")  # direction_chain.npz


def _chain_files(folder: Path) -> list[tuple[str, int, Path]]:
    """(direction, chain, file) of the chain files in `folder`."""
    found = ((_CHAIN_FILE.fullmatch(f.name), f) for f in sorted(folder.glob("*.npz")))
    return [(m[1], int(m[2]), f) for m, f in found if m]


def _manifest(folder: Path) -> dict | None:
    """The manifest of the checkpoint in `folder`; None if it holds none. Chain files without a
    readable manifest are a checkpoint of unknown inputs: {} (refused but for overwrite)."""
    f = folder / "manifest.json"
    if f.is_file():
        try:
            held = json.loads(f.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            return {}
        return held if isinstance(held, dict) else {}
    return {} if _chain_files(folder) or (folder / PARTIAL_DATASET).exists() else None


def _refuse_damaged(folder: Path, overwrite: bool) -> None:
    """A checkpoint whose manifest is lost or unreadable: of unknown inputs, so never continued;
    refused but for `overwrite`."""
    if not overwrite:
        raise ValueError(
            f"{folder} holds a damaged sweep checkpoint ({folder / 'manifest.json'} is missing or "
            "unreadable): overwrite=True (--overwrite) discards it and starts anew, or write elsewhere"
        )


def _clear_checkpoint(folder: Path) -> None:
    """Remove a checkpoint's files (and only those: the folder may hold the user's own)."""
    files = (folder / PARTIAL_DATASET, folder / START_FILE, folder / "manifest.json")
    for f in (*(f for _, _, f in _chain_files(folder)), *files):
        f.unlink(missing_ok=True)


def _bounded(n: int, directions) -> bool:
    """Whether a sweep of `n` values in `directions` is small enough for bounded checkpoint work."""
    return n * len(directions) <= BOUNDED_VALUES


def _save_checkpoint(folder: Path, key: str, done: dict, dataset=None) -> None:
    """Every finished chain as it came from the core (exact), stamped with the sweep's
    fingerprint, plus the partial dataset `dataset()` unless None (`_Work.saved` throttles it)."""
    from geardyn.io.datasets import write_netcdf

    for d, chains in done.items():
        for c, ch in chains.items():
            if ch.get(_STORED):
                continue
            arrays = {k: np.asarray(ch[k], dtype=str if k in TEXT_KEYS else None) for k in CHAIN_KEYS}
            arrays.update({k: np.asarray(ch[k]) for k in SEGMENT_KEYS if k in ch})
            with atomic(folder / f"{d}_{c:05d}.npz", checkpoint=True) as tmp:
                np.savez(tmp, fingerprint=np.array(key), **arrays)
            ch[_STORED] = True
    if dataset is not None:
        write_netcdf(dataset(), folder / PARTIAL_DATASET, checkpoint=True)


def _load_chains(folder: Path, key: str, directions: list[str]) -> dict:
    """The chains in `folder`, each verified: another sweep's file is refused, a damaged one is
    removed (with a warning) so that its chain is recomputed."""
    done: dict[str, dict[int, dict]] = {d: {} for d in directions}
    for d, c, f in _chain_files(folder):
        if d not in done:
            continue
        ch = _read_chain(f, key)
        if ch is None:
            warnings.warn(f"{f} is damaged (unreadable): its chain is recomputed", stacklevel=4)
            f.unlink()
        else:
            done[d][c] = ch
    return done


def _read_chain(f: Path, key: str) -> dict | None:
    """One chain file, if it decodes (None if not) and belongs to the sweep `key`."""
    try:
        with np.load(f) as z:
            owner = str(z["fingerprint"]) if "fingerprint" in z.files else "none"
            if owner == key:
                ch = {k: z[k] for k in (*CHAIN_KEYS, *(k for k in SEGMENT_KEYS if k in z.files))}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return None
    if owner != key:
        raise ValueError(
            f"{f} belongs to another sweep (fingerprint {owner}, this sweep {key}): "
            "overwrite=True (--overwrite) discards the checkpoint"
        )
    for k in TEXT_KEYS:
        ch[k] = [str(e) for e in ch[k]]
    ch[_STORED] = True
    return ch
