"""Ctrl-C and SIGTERM as exceptions, and cleanups they cannot cut short.

The CLI turns the first SIGINT or SIGTERM into :class:`KeyboardInterrupt` or
:class:`Terminated` where the program is (``railval.cli.common.stoppable``); a second
one takes the signal's default action at once. A cleanup that must run whole (stopping
workers, removing temporary folders) runs inside :func:`uninterrupted`: a signal that
arrives meanwhile is held and raised when the cleanup is done, so that it can neither
leave a temporary folder behind nor a worker running.
"""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator


class _Held:
    """Cleanups running (nesting depth) and the signals held meanwhile."""

    depth = 0
    signals: list[int] = []  # noqa: RUF012 - one process-wide list, by design


class Interrupted(KeyboardInterrupt):
    """Ctrl-C (SIGINT), raised where the program is.

    A subclass, not ``KeyboardInterrupt`` itself: CPython marks a ``KeyboardInterrupt``
    (exactly that type) that passes out of code a library runs through ``PyRun_*`` as
    unhandled, even when railval catches it afterwards, and then ends the process by
    SIGINT at exit instead of with railval's exit code 130 (seen: 1 run in 4 stopped
    1 s in)."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the program is (the same clean stop as Ctrl-C)."""


def _exception(signum: int) -> KeyboardInterrupt:
    return Terminated() if signum == signal.SIGTERM else Interrupted()


def interrupt(signum: int) -> None:
    """Raise the exception of signal ``signum`` now, or hold it while a cleanup runs."""
    if _Held.depth:
        _Held.signals.append(signum)
        return
    raise _exception(signum)


@contextlib.contextmanager
def uninterrupted() -> Iterator[None]:
    """Run the block whole: a signal held meanwhile is raised at its end, also when an
    exception leaves the block (the user's stop decides the exit; the exception is its
    context)."""
    _Held.depth += 1
    try:
        yield
    finally:
        _Held.depth -= 1
        if not _Held.depth and _Held.signals:
            signum = _Held.signals[0]
            _Held.signals.clear()
            raise _exception(signum)


__all__ = ["Interrupted", "Terminated", "interrupt", "uninterrupted"]
