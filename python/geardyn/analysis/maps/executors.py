"""Where a study's chunks run: threads of this process or a dask.distributed cluster, behind one
interface (submit, cancel, close). A study is a plan (picklable, with `fingerprint`) and the
function that computes one of its chunks, `compute(plan, chunk, threads)`: a map's
(`compute_chunk`) by default, a basin map's (geardyn.analysis.basins) too."""

from __future__ import annotations

import asyncio
import concurrent.futures
import os
import uuid

from geardyn.analysis.maps.axes import _check_int
from geardyn.analysis.maps.chunks import compute_chunk

_CANCELLED = (concurrent.futures.CancelledError, asyncio.CancelledError)


class _Local:
    """Chunks on `threads` threads of this process, each chunk on one core thread."""

    def __init__(self, plan, threads: int, compute=compute_chunk):
        self.plan, self.compute = plan, compute
        self.pool = concurrent.futures.ThreadPoolExecutor(threads, thread_name_prefix="geardyn-map")
        self.name = "local"

    def submit(self, chunk: int, attempt: int):
        return self.pool.submit(self.compute, self.plan, chunk, 1)

    def cancel(self, futures) -> None:
        for f in futures:
            f.cancel()

    def close(self, wait: bool) -> None:
        self.pool.shutdown(wait=wait, cancel_futures=True)


class _Dask:
    """Chunks as tasks of a dask.distributed cluster; the plan is scattered to every worker."""

    def __init__(self, client, plan, threads: int, compute=compute_chunk):
        if getattr(client, "asynchronous", False):
            raise ValueError("executor: an asynchronous dask Client is not supported; use a synchronous one")
        self.client, self.plan, self.threads, self.compute = client, plan, threads, compute
        self.token = uuid.uuid4().hex[:8]
        self.plan_future = client.scatter(plan, broadcast=True, hash=False)
        self.name = str(client.scheduler.address) if client.scheduler is not None else "dask"

    def submit(self, chunk: int, attempt: int):
        if self.plan_future.status != "finished":  # every replica lost (all workers died): again
            self.plan_future = self.client.scatter(self.plan, broadcast=True, hash=False)
        return self.client.submit(
            self.compute,
            self.plan_future,
            chunk,
            self.threads,
            key=f"geardyn-map-{self.plan.fingerprint[:8]}-{self.token}-c{chunk}-a{attempt}",
            pure=False,
        )

    def cancel(self, futures) -> None:
        futures = list(futures)
        if futures:
            self.client.cancel(futures)

    def close(self, wait: bool) -> None:
        self.plan_future.release()


def _executor(executor, plan, threads: int | None, compute=compute_chunk):
    if isinstance(executor, str):
        if executor != "local":
            raise ValueError(f"executor must be 'local' or a dask.distributed.Client, got {executor!r}")
        n = threads or os.cpu_count() or 1
        return _Local(plan, _check_int("threads", n, 1), compute)
    try:
        from distributed import Client
    except ImportError:
        raise ValueError(
            "executor must be 'local' or a dask.distributed.Client (pip install -e .[distributed])"
        ) from None
    if not isinstance(executor, Client):
        raise ValueError(
            f"executor must be 'local' or a dask.distributed.Client, got {type(executor).__name__}"
        )
    return _Dask(executor, plan, _check_int("threads", threads or 1, 1), compute)
