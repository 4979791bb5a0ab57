"""Where a basin map keeps its finished chunks: in memory, or in a checkpoint folder (one file per
chunk, written atomically, beside a manifest naming the inputs) that an interrupted call resumes."""

from __future__ import annotations

import json
import pickle
import shutil
from pathlib import Path

from geardyn.io.outdir import atomic, reuse_kept, write_text

MANIFEST = "basins.json"


class BasinSink:
    """The chunks of one basin map as they arrive (`write`), and those a checkpoint already
    holds (`done`). A checkpoint belongs to one plan (its fingerprint): reused only by
    `resume`, replaced by `overwrite` or when complete, else refused."""

    def __init__(self, plan, folder: Path | None, resume: bool, overwrite: bool):
        self.plan, self.folder, self.chunks = plan, folder, {}
        if folder is None:
            if resume:
                raise ValueError("resume=True needs the checkpoint folder of the interrupted basin map")
            return
        if resume and overwrite:
            raise ValueError("resume=True continues a checkpoint and overwrite=True discards it: give one")
        held = _manifest(folder)
        if held is not None:
            same, complete = held.get("fingerprint") == plan.fingerprint, held.get("complete") is True
            if reuse_kept(
                folder, "basin map", same=same, complete=complete, resume=resume, overwrite=overwrite
            ):
                self.chunks = _load(folder, plan)
            else:
                shutil.rmtree(folder)
        elif resume and folder.exists() and any(folder.iterdir()):
            raise ValueError(f"{folder} holds no basin map to resume (no {MANIFEST})")
        self._manifest(complete=False)

    def done(self) -> set[int]:
        return set(self.chunks)

    def write(self, chunk: int, slices, result: dict) -> None:
        self.chunks[chunk] = result
        if self.folder is not None:
            with atomic(self.folder / f"chunk_{chunk:06d}.pkl", checkpoint=True) as tmp:
                tmp.write_bytes(pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL))

    def finish(self) -> None:
        if self.folder is not None:
            self._manifest(complete=True)

    def _manifest(self, complete: bool) -> None:
        text = json.dumps(
            {"fingerprint": self.plan.fingerprint, "chunks": self.plan.n_chunks, "complete": complete}
        )
        write_text(self.folder / MANIFEST, text, checkpoint=True)


def _manifest(folder: Path) -> dict | None:
    try:
        return json.loads((folder / MANIFEST).read_text())
    except FileNotFoundError:
        return None
    except (OSError, ValueError):
        raise ValueError(
            f"{folder / MANIFEST} is damaged (not the manifest of a basin map): overwrite=True "
            "(--overwrite) starts anew"
        ) from None


def _load(folder: Path, plan) -> dict[int, dict]:
    """The intact chunk files of the plan; a damaged or foreign one is recomputed."""
    chunks = {}
    for f in sorted(folder.glob("chunk_*.pkl")):
        try:
            k = int(f.stem.split("_")[1])
            res = pickle.loads(f.read_bytes())
            n = plan.chunk_slices(k)[0]
            if len(res["data"]["label"]) == n.stop - n.start:
                chunks[k] = res
        except Exception:  # noqa: BLE001  (any damage: the chunk is computed again)
            continue
    return chunks
