"""A Dask client for the jobs that can use a cluster: a LocalCluster of N worker processes
(`--workers N`), a running scheduler (`--scheduler ADDRESS`), or none (threads of this process)."""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Iterator

#: How long a --scheduler has to answer (the import of dask.distributed comes on top, ~1 s).
SCHEDULER_TIMEOUT = "3s"


@contextlib.contextmanager
def cluster_client(scheduler: str | None, workers: int | None) -> Iterator:
    """The client of the cluster asked for (None: no cluster), closed (with its LocalCluster)
    when the block ends."""
    if scheduler is not None and workers is not None:
        raise ValueError("give --scheduler ADDRESS or --workers N, not both")
    if workers is not None and workers < 1:
        raise ValueError(f"--workers must be ≥ 1, got {workers}")
    if scheduler is None and workers is None:
        yield None
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ValueError(
            "--scheduler/--workers need dask.distributed: pip install -e .[distributed]"
        ) from None
    cluster = client = None
    try:
        if workers is not None:
            cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",
                silence_logs=logging.ERROR,
            )
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout=SCHEDULER_TIMEOUT)
            except OSError as exc:
                raise ValueError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        yield client
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
