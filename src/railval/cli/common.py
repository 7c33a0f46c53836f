"""Shared pieces of the CLI: console, exit codes, and the error-to-exit-code edge."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from enum import IntEnum
from pathlib import Path
from typing import Any

import typer
from rich import box
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from railval.errors import InputError, SimulationError
from railval.interrupts import Terminated, interrupt

CONTEXT = {"help_option_names": ["-h", "--help"]}

console = Console(soft_wrap=True)
VERBOSITY = {"level": 0}  # -v count, set by the root callback
err_console = Console(stderr=True, soft_wrap=True)


def compact_table(title: str, **options: object) -> Table:
    """A table in railval's compact style (no frame, one rule under the header), so that
    the CLI's tables fit an 80-column terminal; ``title`` is shown literally."""
    return Table(
        title=escape(title),
        title_justify="left",
        box=box.SIMPLE_HEAD,
        show_edge=False,
        collapse_padding=True,
        **options,  # type: ignore[arg-type]
    )


def quantity_label(symbol: str, unit: str) -> str:
    """``ΣY_max [kN]``; dimensionless quantities without brackets (markup-escaped)."""
    return escape(symbol if unit in ("", "-", "1") else f"{symbol} [{unit}]")


class ExitCode(IntEnum):
    """railval's documented exit codes."""

    OK = 0
    FAILED = 1  # not validated, or problems found
    INPUT_ERROR = 2
    SIMULATION_ERROR = 3
    INTERNAL_ERROR = 4  # a bug of railval's (or an exception it did not expect)
    INTERRUPTED = 130  # Ctrl-C (128 + SIGINT), as shells report it
    TERMINATED = 143  # SIGTERM (128 + 15)


STOPPED: list[int] = []  # the signals that asked railval to stop (the first one first)


@contextlib.contextmanager
def stoppable(then: Callable[[], None] | None = None) -> Iterator[None]:
    """Ctrl-C and SIGTERM stop the work cleanly (workers stopped, nothing half-written
    left); a second one kills at once (the default action: on Linux the workers die with
    the process, see :mod:`railval.execution.local`). At the end the handlers before it
    come back (not after a signal: a second one still kills at once), or, given,
    ``then()`` installs others without a moment between."""
    import signal

    def stop(signum: int, _frame: object) -> None:
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        STOPPED.append(signum)
        interrupt(signum)  # raised here, or when a running cleanup is done

    try:
        previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        if then is not None:
            then()
        elif not STOPPED:
            for s, handler in previous.items():
                signal.signal(s, handler)


def stopped_code(code: object) -> object:
    """The exit code of a command that ended with ``code``: 130 / 143 when a signal
    asked railval to stop, wherever it was handled (click turns a KeyboardInterrupt it
    sees into "Aborted!" and exit 1, which would read as a verdict), else ``code``."""
    if not STOPPED or code in (ExitCode.INTERRUPTED, ExitCode.TERMINATED):
        return code
    import signal

    terminated = STOPPED[0] == signal.SIGTERM
    err_console.print(f"[bold yellow]{'terminated' if terminated else 'interrupted'}[/]")
    return ExitCode.TERMINATED if terminated else ExitCode.INTERRUPTED


def end_at_once_on_signal() -> None:
    """From now on (railval's work is done, its output written), SIGINT and SIGTERM end
    the process at once with 130 / 143, not with a traceback from the interpreter's
    shutdown. (After a first signal the default action stays: a second one kills.)"""
    if STOPPED:
        return
    import os
    import signal
    import sys

    def end(signum: int, _frame: object) -> None:
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        os._exit(128 + signum)

    with contextlib.suppress(ValueError):  # not the main thread
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, end)


@contextlib.contextmanager
def exit_on_error() -> Iterator[None]:
    """Turn railval's typed errors into a message and the documented exit code."""
    try:
        yield
    except InputError as exc:
        err_console.print("[bold red]error:[/]", end=" ")
        err_console.print(str(exc), highlight=False, markup=False)
        raise typer.Exit(ExitCode.INPUT_ERROR) from exc
    except SimulationError as exc:
        err_console.print("[bold red]simulation error:[/]", end=" ")
        err_console.print(str(exc), highlight=False, markup=False)
        raise typer.Exit(ExitCode.SIMULATION_ERROR) from exc
    except KeyboardInterrupt as exc:
        how = "terminated" if isinstance(exc, Terminated) else "interrupted"
        err_console.print(f"[bold yellow]{how}[/]: partial results were discarded")
        code = ExitCode.TERMINATED if isinstance(exc, Terminated) else ExitCode.INTERRUPTED
        raise typer.Exit(code) from exc
    except Exception as exc:
        if _is_cli_exit(exc):
            raise  # typer's own ways out (exit codes, usage errors)
        internal_error(exc)
        raise typer.Exit(ExitCode.INTERNAL_ERROR) from exc


def _is_cli_exit(exc: BaseException) -> bool:
    """typer's exit, abort and usage exceptions (typer vendors its click)."""
    return isinstance(exc, typer.Exit | typer.Abort) or type(exc).__module__.startswith(
        ("typer", "click")
    )


def internal_error(exc: BaseException) -> None:
    """One line for an exception railval did not expect (never a verdict's exit code); the
    traceback with ``-v``."""
    import traceback

    err_console.print(
        f"[bold red]internal error[/] (please report): {type(exc).__name__}: ",
        end="",
    )
    err_console.print(str(exc), highlight=False, markup=False)
    if VERBOSITY["level"] > 0:
        err_console.print("".join(traceback.format_exception(exc)), highlight=False, markup=False)
    else:
        err_console.print("run with -v for the traceback", style="dim")


SCHEDULER_FILE_HELP = (
    "Run on the Dask cluster whose scheduler wrote this file (dask scheduler "
    "--scheduler-file, dask-mpi, dask-jobqueue; waits up to 60 s for it to appear; "
    "needs railval[dask])."
)


def scheduler_option(what: str) -> Any:
    """``--scheduler ADDRESS`` of a command that runs its ``what`` on a Dask cluster."""
    return typer.Option(
        None,
        "--scheduler",
        help=f"Run the {what} on the Dask cluster at this address (tcp://HOST:PORT; "
        "needs railval[dask]).",
    )


def scheduler_file_option() -> Any:
    """``--scheduler-file FILE``: the cluster whose scheduler wrote that file."""
    return typer.Option(None, "--scheduler-file", help=SCHEDULER_FILE_HELP, show_default=False)


def dask_local_option(help: str) -> Any:
    """``--dask-local N``: a Dask LocalCluster of N workers (``help`` says for what)."""
    return typer.Option(None, "--dask-local", min=1, help=help)


def cluster_address(
    scheduler: str | None, scheduler_file: Path | None, dask_local: int | None
) -> str | None:
    """The scheduler address to use: ``--scheduler``, or the one in ``--scheduler-file``;
    at most one of the three cluster options may be given."""
    from railval.errors import InputError

    if scheduler is not None and dask_local is not None:
        raise InputError("give --scheduler or --dask-local, not both")
    if scheduler_file is not None:
        if scheduler is not None or dask_local is not None:
            raise InputError("give --scheduler-file alone, not with --scheduler or --dask-local")
        from railval.execution.dask import scheduler_from_file

        return scheduler_from_file(scheduler_file)
    return scheduler
