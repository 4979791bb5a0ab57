"""`geardyn` command line: one subcommand per job, each with --out DIR and --json.

Parameters come from --preset NAME or --config FILE.toml; any field can be overridden with
--set key=value (dotted keys, e.g. --set pair.pinion.bore_radius=0.012). While a command runs
it holds the lock on its --out (`geardyn map`: on its --store): a second run writing there
refuses, naming the pid of the first.

This module is the console entry (`main`): it gathers the subcommands of the sibling modules on
the app of geardyn.cli.app, in the order `geardyn --help` lists them, and runs the app so that
every error ends in a short message and an exit code.
"""

from __future__ import annotations

import gc
import os
import signal
import sys
import warnings

import typer

from geardyn.cli import basins, dynamics, replot, stiffness, studies, sweeps, train
from geardyn.cli import map as parameter_map
from geardyn.cli.app import (
    _INTERRUPT_REPORTED,
    _INVOCATION,
    EXIT_INTERRUPTED,
    _echo_error,
    _quiet_cleanup,
    _user_error,
    app,
)

#: The modules whose subcommands register on `app` as they are imported.
COMMAND_MODULES = (stiffness, dynamics, sweeps, replot, studies, parameter_map, basins, train)

#: The subcommands in the order `geardyn --help` lists them (docs/cli.md follows it, with the
#: examples of cli/reference.py): not the modules' order, tvms and damage share cli/stiffness.py.
HELP_ORDER = (
    "tvms",
    "response",
    "disengagement",
    "bifurcation",
    "frequency-response",
    "damage",
    "plot",
    "compare",
    "paper",
    "calibrate",
    "orbit",
    "continue",
    "map",
    "basins",
    "modes",
)

# a subcommand missing from HELP_ORDER fails here, at import
app.registered_commands.sort(key=lambda info: HELP_ORDER.index(info.name))


def main(argv: list[str] | None = None) -> int:
    """The console entry: the app, with every user error, failed computation and interrupt
    ending in a short message and its exit code (EXIT_*), never a traceback. The process ends
    with it, so what is left is frozen out of the garbage collector: the interpreter's final
    collections over the objects of every library loaded (xarray, dask, matplotlib) took 0.2 s at
    the end of each run, for memory the OS takes back at once. An interrupted console run ends
    at once after its message: the interpreter's shutdown (every module torn down) took as long
    again as the interrupt itself, and a slow machine made the whole more than a second."""
    try:
        code = _command(argv)
    finally:
        gc.freeze()
    if argv is None:  # the console's run, not a caller's
        sys.stdout.flush()
        sys.stderr.flush()
        if code == EXIT_INTERRUPTED:
            os._exit(code)
        # The command has ended, its results complete or its message said; only the
        # interpreter's shutdown is left. A Ctrl-C now ends the process at once with the
        # command's code: as a KeyboardInterrupt inside the shutdown it printed "Exception
        # ignored in threading._shutdown" with a traceback and exited 0 or −2 by the timing.
        signal.signal(signal.SIGINT, lambda *_: os._exit(code))
    return code


def _one_line_warnings():
    """warnings.showwarning for one command: each warning as one line on stderr, like the errors
    (no source file, line or code), and each distinct one once (a report builds its system many
    times, each saying the same)."""
    shown: set[str] = set()

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        text = f"warning: {message}"
        if text not in shown:
            shown.add(text)
            typer.echo(text, err=True)

    return show


def _command(argv: list[str] | None) -> int:
    """Run the app; with --json, a command that fails prints {"error": …} on stdout too."""
    args = sys.argv[1:] if argv is None else list(argv)
    _INVOCATION.start(next((a for a in args if not a.startswith("-")), ""))  # refused before it runs
    code = _dispatch(argv)
    if code and "--json" in args:
        from geardyn.io.datasets import to_json

        errors = _INVOCATION.errors or ["interrupted" if code == EXIT_INTERRUPTED else f"exit code {code}"]
        sys.stdout.write(to_json(error_json(_INVOCATION.command, "\n".join(errors), code)) + "\n")
    return code


def error_json(command: str, message: str, exit_code: int) -> dict:
    """The --json summary of a command that failed (docs/cli.md, "The --json summary")."""
    return {"command": command, "error": message, "exit_code": exit_code}


def _dispatch(argv: list[str] | None) -> int:
    # usage errors (unknown option, bad value type): click's, vendored by recent typer
    usage = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "ClickException")
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _one_line_warnings()
            code = app(args=argv, standalone_mode=False)  # click returns an Exit's code here
    except typer.Exit as e:
        return e.exit_code
    except usage as e:
        e.show()
        _INVOCATION.errors.append(e.format_message())
        return e.exit_code
    except (KeyboardInterrupt, typer.Abort):
        _quiet_cleanup()
        typer.echo("interrupted", err=True)
        return EXIT_INTERRUPTED
    except Exception as exc:
        known = _user_error(exc)
        if known is None:
            raise
        _echo_error(known[0])
        return known[1]
    if code == EXIT_INTERRUPTED and not _INTERRUPT_REPORTED:  # typer turns Ctrl-C into Exit(130)
        typer.echo("interrupted", err=True)
    return code if isinstance(code, int) else 0
