"""Output directories: whose results they hold, files that are complete or absent, one writer.

* `fingerprint(...)` names a run's inputs (the geardyn version, the system, grid and options);
  sweep checkpoints and map stores carry it and are only continued by a run of the same one.
* Every result file is written under a temporary name beside its final one and renamed when
  complete (`atomic`), so a command that fails leaves the previous file or none, never a
  partial file under the final name. While a command holds its directory (`staged`, the CLI's
  every --out), the renames wait until the whole command has succeeded: an interrupted or
  failed command leaves none of its result files, and the previous run's stay whole.
  Checkpoints (`atomic(..., checkpoint=True)`: what --resume reads) take their names at once.
* `lock(directory)` / `lock_store(store)`: while a run writes there, a second run refuses with
  the holder's pid. The lock is an advisory `flock` on a small file holding that pid: the kernel
  drops it when the holder dies, so the lock of a killed run is simply taken over.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import json
import os
import shutil
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

LOCK_NAME = ".geardyn.lock"  # inside a locked output directory


# -- fingerprint ----------------------------------------------------------------------------
def fingerprint(*parts: Any) -> str:
    """16 hex digits naming a run: the geardyn version and `parts` (str, numpy arrays or
    JSON-able values, dict keys sorted), each length-framed so that no two inputs collide."""
    from geardyn._core import __version__

    h = hashlib.sha256()
    for part in (__version__, *parts):
        data = _canonical(part)
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)
    return h.hexdigest()[:16]


def _canonical(part: Any) -> bytes:
    if isinstance(part, str):
        return part.encode()
    if isinstance(part, np.ndarray):
        return f"{part.dtype.str}{part.shape}".encode() + np.ascontiguousarray(part).tobytes()
    return json.dumps(part, sort_keys=True, default=str).encode()


def in_use_error(place: Path, kind: str, *, same: bool, resume: bool) -> ValueError:
    """The refusal when `place` already holds a `kind` (sweep checkpoint, map) of a run that
    was interrupted (a finished one is replaced) or, to resume, one of other inputs: of the
    same inputs (`same`) or of others."""
    if same:
        return ValueError(
            f"{place} holds an interrupted {kind} of these inputs: resume=True (--resume) continues "
            "it, overwrite=True (--overwrite) recomputes it"
        )
    why = "; resume needs the inputs it was started with" if resume else ""
    return ValueError(
        f"{place} holds a {kind} of other inputs (system, grid or options){why}: "
        f"overwrite=True (--overwrite) replaces it, or write elsewhere"
    )


def reuse_kept(place: Path, kind: str, *, same: bool, complete: bool, resume: bool, overwrite: bool) -> bool:
    """The rule for the work a run keeps in `place` (a sweep's checkpoint, a map's store, a basin
    map's checkpoint): True, continue it (`resume`, and it is these inputs', `same`); False,
    clear it (`overwrite`, or a `complete` result, which a new run replaces as every result is);
    else refused (`in_use_error`): neither silent reuse nor silent loss."""
    if same and resume:
        return True
    if overwrite or (complete and not resume):
        return False
    raise in_use_error(place, kind, same=same, resume=resume)


# -- atomic files ---------------------------------------------------------------------------
@contextlib.contextmanager
def atomic(path: str | Path, checkpoint: bool = False) -> Iterator[Path]:
    """A temporary path beside `path` (same suffix, so writers that go by it still work) that
    replaces `path` when the block completes (inside a `staged` directory: when the command
    completes; a `checkpoint` file at once); if the block raises, it is removed instead."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}-{uuid.uuid4().hex[:8]}.tmp{path.suffix}")
    try:
        yield tmp
        fd = os.open(tmp, os.O_RDONLY)  # on disk before it takes the final name
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        staging = None if checkpoint else _staging_of(path)
        if staging is None:
            os.replace(tmp, path)
        else:
            staging.hold(path, tmp)
            tmp = None
    except Exception as exc:
        # A writer interrupted by Ctrl-C can fail again while it unwinds (zipfile: "can't close
        # the ZIP file while there is an open writing handle"): that is still the interrupt.
        if _raised_while_interrupted(exc):
            raise KeyboardInterrupt from exc
        raise
    finally:
        if tmp is not None:
            tmp.unlink(missing_ok=True)


def _raised_while_interrupted(exc: BaseException) -> bool:
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__context__
    return False


def write_text(path: str | Path, text: str, checkpoint: bool = False) -> Path:
    with atomic(path, checkpoint) as tmp:
        tmp.write_text(text)
    return Path(path)


def copy_file(source: str | Path, path: str | Path) -> Path:
    """A copy of `source` at `path`, written atomically."""
    with atomic(path) as tmp:
        shutil.copyfile(source, tmp)
    return Path(path)


def write_csv(path: str | Path, header: list[str], rows) -> Path:
    with atomic(path) as tmp, tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    return Path(path)


def result_files(directory: Path, tree: bool = False) -> list[str]:
    """Names of the result files in `directory` (with `tree`, the paths relative to it of those
    in its subfolders too), those written by the running command (`staged`) included; not the
    lock, not a temporary file."""
    root = Path(directory).resolve()
    found = root.rglob("*") if tree else root.iterdir()
    held = (p for s in _STAGINGS for p in s.pending)
    names = {
        p.relative_to(root).as_posix()
        for p in (*(p for p in found if p.is_file()), *held)
        if not p.name.startswith(".") and (p.parent == root or (tree and p.is_relative_to(root)))
    }
    return sorted(names)


# -- staging --------------------------------------------------------------------------------
class Staging:
    """The result files a command has written under `root`: final path → its complete
    temporary file, renamed into place by `commit` (or removed by `discard`)."""

    def __init__(self, root: Path):
        self.root = Path(root).resolve()
        self.pending: dict[Path, Path] = {}

    def covers(self, path: Path) -> bool:
        return path.resolve().is_relative_to(self.root)

    def hold(self, path: Path, tmp: Path) -> None:
        path = path.resolve()
        previous = self.pending.pop(path, None)  # a file written twice: the last one counts
        if previous is not None:
            previous.unlink(missing_ok=True)
        self.pending[path] = tmp

    def commit(self) -> None:
        while self.pending:
            path, tmp = next(iter(self.pending.items()))
            os.replace(tmp, path)
            del self.pending[path]

    def discard(self) -> None:
        for tmp in self.pending.values():
            tmp.unlink(missing_ok=True)
        self.pending.clear()


_STAGINGS: list[Staging] = []  # the directories of the running command (the CLI's --out)


def _staging_of(path: Path) -> Staging | None:
    return next((s for s in reversed(_STAGINGS) if s.covers(path)), None)


def current(path: str | Path) -> Path:
    """Where the result file `path` can be read now: its held temporary file while the command
    that wrote it runs (`staged`), else `path`."""
    path = Path(path)
    staging = _staging_of(path)
    return staging.pending.get(path.resolve(), path) if staging is not None else path


@contextlib.contextmanager
def staged(directory: str | Path) -> Iterator[Staging]:
    """Hold back the result files written under `directory` until the block completes: then
    they all take their names; if it raises (an error, Ctrl-C), none does."""
    staging = Staging(directory)
    _STAGINGS.append(staging)
    try:
        yield staging
    except BaseException:
        staging.discard()
        raise
    else:
        staging.commit()
    finally:
        _STAGINGS.remove(staging)


# -- the lock -------------------------------------------------------------------------------
class DirectoryBusy(ValueError):
    """Another running process writes this output directory or store."""


class Lock:
    """Exclusive use of `target` by this process while held (`with lock(...)`)."""

    def __init__(self, target: Path, lockfile: Path):
        self.target, self.lockfile = Path(target), Path(lockfile)
        self.fd: int | None = None
        self.created: list[Path] = []  # the folders the lock made, deepest first

    def __enter__(self) -> Lock:
        where = self.lockfile.parent
        try:
            self.created = [p for p in (where, *where.parents) if not p.exists()]
            where.mkdir(parents=True, exist_ok=True)
            self.fd = self._acquire()
        except (FileExistsError, NotADirectoryError):
            raise ValueError(f"cannot write to {where}: it (or a folder above it) is a file") from None
        except OSError as exc:
            raise ValueError(f"cannot write to {where}: {exc.strerror or exc}") from None
        return self

    def __exit__(self, *exc) -> None:
        if self.fd is not None:
            self.lockfile.unlink(missing_ok=True)  # while still held: no one locks a removed file
            os.close(self.fd)
            self.fd = None
            # a run that wrote nothing (a refused input) leaves no folder behind
            for folder in self.created:
                with contextlib.suppress(OSError):  # not empty, or not ours to remove
                    folder.rmdir()

    def _acquire(self) -> int:
        import fcntl  # POSIX; imported here so that the rest of geardyn imports anywhere

        while True:
            fd = os.open(self.lockfile, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _holder(fd)
                os.close(fd)
                raise DirectoryBusy(
                    f"{self.target} is being written by another geardyn run (pid {holder}); "
                    "wait until it ends or write elsewhere"
                ) from None
            except BaseException:
                os.close(fd)
                raise
            # the previous holder removes the file on release: if it did so between our open and
            # our flock, we hold a lock on a removed file; open the new one instead
            if _same_file(fd, self.lockfile):
                try:
                    os.ftruncate(fd, 0)
                    os.write(fd, f"{os.getpid()}\n".encode())
                except BaseException:
                    os.close(fd)
                    raise
                return fd
            os.close(fd)


def _same_file(fd: int, path: Path) -> bool:
    try:
        return os.stat(path).st_ino == os.fstat(fd).st_ino
    except FileNotFoundError:
        return False


def _holder(fd: int) -> str:
    """The pid in a held lock file (the holder writes it just after locking: wait briefly)."""
    for _ in range(20):
        text = os.pread(fd, 32, 0).decode(errors="replace").strip()
        if text:
            return text
        time.sleep(0.01)
    return "unknown"


def lock(directory: str | Path) -> Lock:
    """The lock of an output directory (created if needed): a file inside it."""
    directory = Path(directory)
    return Lock(directory, directory / LOCK_NAME)


def lock_store(store: str | Path) -> Lock:
    """The lock of a store: a file beside it (the store itself may not exist yet)."""
    store = Path(store)
    return Lock(store, store.parent / f".{store.name}.lock")
