"""A Dask client for the jobs that can use a cluster: a LocalCluster of N worker processes
(`--workers N`), a running scheduler (`--scheduler ADDRESS`), or none (threads of this process)."""

from __future__ import annotations

import contextlib
import logging
import time
from collections.abc import Iterator

#: Seconds a --scheduler has to answer, counted from the command's start (after Python's own
#: start-up, ~0.6 s): a plain TCP connect to its address first, before dask.distributed is
#: imported (seconds under load), so that a refused address fails at once and one that does not
#: answer within this; then the import and dask's handshake in what is left (at least
#: SCHEDULER_LEAST_S).
SCHEDULER_WAIT_S, SCHEDULER_LEAST_S = 4.0, 0.5


def check_cluster(scheduler: str | None, workers: int | None) -> None:
    """Refuse a request for both kinds of cluster, or for a LocalCluster of no workers."""
    if scheduler is not None and workers is not None:
        raise ValueError("give --scheduler ADDRESS or --workers N, not both")
    if workers is not None and workers < 1:
        raise ValueError(f"--workers must be ≥ 1, got {workers}")


def scheduler_wait(started: float | None) -> float:
    """Seconds left for a --scheduler to answer: SCHEDULER_WAIT_S from `started` (the command's
    start, a time.perf_counter value; None: from now), at least SCHEDULER_LEAST_S."""
    spent = 0.0 if started is None else time.perf_counter() - started
    return max(SCHEDULER_LEAST_S, SCHEDULER_WAIT_S - spent)


def probe_scheduler(address: str, timeout: float) -> None:
    """Refuse a --scheduler whose address takes no TCP connection within `timeout` seconds (a
    refused or unreachable one at once), before dask.distributed is imported. Addresses of other
    protocols than tcp/tls are left to dask."""
    import socket
    from urllib.parse import urlsplit

    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    if parts.scheme not in ("tcp", "tls"):
        return
    try:
        host, port = parts.hostname, parts.port or 8786
    except ValueError:  # a port that is not a number
        raise ValueError(f"--scheduler {address}: not an address tcp://host:port") from None
    if not host:
        raise ValueError(f"--scheduler {address}: not an address tcp://host:port")
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except TimeoutError:
        raise ValueError(f"--scheduler {address}: cannot connect (no answer after {timeout:.2g} s)") from None
    except OSError as exc:
        raise ValueError(f"--scheduler {address}: cannot connect ({exc.strerror or exc})") from None


@contextlib.contextmanager
def cluster_client(scheduler: str | None, workers: int | None, started: float | None = None) -> Iterator:
    """The client of the cluster asked for (None: no cluster), closed (with its LocalCluster)
    when the block ends. A --scheduler is probed first and has until SCHEDULER_WAIT_S after
    `started` to answer."""
    check_cluster(scheduler, workers)
    if scheduler is None and workers is None:
        yield None
        return
    if scheduler is not None:
        probe_scheduler(scheduler, scheduler_wait(started))  # before the imports of dask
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
                client = Client(scheduler, timeout=f"{scheduler_wait(started):.2f}s")
            except OSError as exc:
                raise ValueError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        yield client
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
