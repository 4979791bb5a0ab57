"""What a `geardyn` subcommand does around its job: it holds the lock on its --out (its results
named only once it succeeds), sizes its request before anything is written, and shows a status
line or progress bars on stderr while it computes."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path

import typer

from geardyn.cli.app import _INVOCATION, _fail, _interrupted, _run
from geardyn.io import outdir


@contextlib.contextmanager
def _locked(out: Path) -> Iterator[None]:
    """Hold the lock on `out` while the command writes there (a busy or unwritable --out: exit 2).
    Its result files take their names only when the whole command succeeds (`outdir.staged`):
    a refused, failed or interrupted run leaves none, and no --out it had to create."""
    _INVOCATION.out = out
    with contextlib.ExitStack() as held:
        try:
            held.enter_context(outdir.lock(out))
        except ValueError as exc:
            _fail(f"--out: {exc}")
        held.enter_context(outdir.staged(out))
        try:
            yield
        except KeyboardInterrupt:
            _interrupted(_unwritten(out))


def _unwritten(out: Path, kept: tuple[str, ...] = ()) -> str:
    """What an interrupted command left in `out`: none of its results; an earlier run's, if any
    (not counting the files `kept` to continue from)."""
    # this run's files are still under their hidden temporary names
    earlier = [p for p in Path(out).glob("[!.]*") if p.is_file() and p.name not in kept]
    return f"no result of this run was written to {out}" + (
        f" (the {len(earlier)} files there are an earlier run's)" if earlier else ""
    )


def _sized(out: Path, estimate_of, *args, option: str = "--out") -> None:
    """Size the request before anything is written (geardyn.jobs.sizing): above the memory limit or
    the free space at `out` it is refused with the estimate (exit 2); one that takes longer
    than sizing.ANNOUNCE_S is announced at once on stderr."""
    from geardyn.jobs import sizing

    estimate = _run(estimate_of, *args)
    why = sizing.refusal(estimate, out, option)
    if why is not None:
        _fail(why)
    if estimate.seconds > sizing.ANNOUNCE_S:
        typer.echo(f"estimate: {estimate.text()}; Ctrl-C stops it", err=True)


@contextlib.contextmanager
def _status(as_json: bool, text: str) -> Iterator:
    """A status line on stderr while a step without a progress bar runs (none with --json);
    yields the function that ends it early (before a progress bar takes the terminal)."""
    from rich.console import Console

    if as_json:
        yield lambda: None
        return
    with Console(stderr=True).status(text) as status:
        yield status.stop


@contextlib.contextmanager
def _chain_progress(as_json: bool, unit: str = "chains", then: str | None = None) -> Iterator:
    """A progress bar per stiffness model over the chains of a sweep (or other `unit`s of work;
    none with --json); yields the callback progress(model, done, total). The bars start with
    the first report of work: a refusal before it prints none (not even a blank line). Once
    every bar is full, the status line `then` (what the command does after its work: writing
    its files) takes their place until the block ends."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn(f"{{task.completed}}/{{task.total}} {unit}"),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
    )
    bar = Progress(*columns, transient=as_json, disable=as_json)
    tasks: dict = {}
    after = []  # the status line `then`, once started

    def progress(model, done, total):
        if not tasks:
            bar.start()
        if model not in tasks:
            tasks[model] = bar.add_task(model, total=total)
        bar.update(tasks[model], completed=done, total=total)
        if then and not as_json and not after and all(t.finished for t in bar.tasks):
            bar.stop()
            after.append(Console(stderr=True).status(then))
            after[0].start()

    try:
        yield progress
    finally:
        if after:
            after[0].stop()
        elif tasks:
            bar.stop()


@contextlib.contextmanager
def _cluster(scheduler: str | None, workers: int | None) -> Iterator:
    """The Dask client of --scheduler/--workers for the block (None: neither given); a bad
    request or a scheduler that does not answer ends the command (exit 2)."""
    from geardyn.jobs.cluster import cluster_client

    with contextlib.ExitStack() as held:
        try:
            client = held.enter_context(cluster_client(scheduler, workers, _INVOCATION.started))
        except ValueError as exc:
            _fail(str(exc))
        yield client
