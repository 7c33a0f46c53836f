"""Typed exceptions of railval.

The CLI maps them to exit codes at its edge (see ``railval.cli``):

* :class:`InputError` and its subclasses: bad input from the user, exit code 2;
* :class:`SimulationError`: an FMU failed while running, exit code 3.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any


class RailvalError(Exception):
    """Base class of every error railval raises on purpose."""


class InputError(RailvalError):
    """A file, setting or argument given by the user cannot be used.

    Parameters
    ----------
    message
        What is wrong, in one sentence.
    path
        The file or folder concerned, if any.
    problems
        Every problem found, when several were collected at once.
    """

    def __init__(
        self, message: str, *, path: str | Path | None = None, problems: Sequence[str] = ()
    ) -> None:
        self.path = Path(path) if path is not None else None
        self.problems = tuple(problems)
        self.message = message
        super().__init__(self._render())

    def _render(self) -> str:
        head = f"{self.path}: {self.message}" if self.path is not None else self.message
        if not self.problems:
            return head
        return head + "\n" + "\n".join(f"  - {p}" for p in self.problems)


class FmuError(InputError):
    """An FMU cannot be opened, built or used as asked."""


class UnknownVariableError(FmuError):
    """Names that are not variables of the FMU (or not of the right kind)."""


class SimulationError(RailvalError):
    """An FMU run failed: a failing FMI call, a solver failure or non-finite values.

    Parameters
    ----------
    message
        What went wrong.
    function
        The FMI (or solver) function that failed, e.g. ``"fmi2DoStep"``.
    time
        Simulation time of the failure or of the last successful step. [s]
    variable
        The variable whose value was not finite, if that was the failure.
    status
        The FMI status code returned, if any.
    log
        The FMU's last log messages (shown in the message).
    fmu_log
        Everything the FMU logged in the failed run (a :class:`railval.fmu.log.LogRecord`).
    """

    def __init__(
        self,
        message: str,
        *,
        function: str | None = None,
        time: float | None = None,
        variable: str | None = None,
        status: int | None = None,
        log: Sequence[str] = (),
        fmu_log: Any = None,
    ) -> None:
        self.function = function
        self.fmu_log = fmu_log
        self.time = time
        self.variable = variable
        self.status = status
        self.log = tuple(log)
        parts = [message]
        if variable is not None:
            parts.append(f"variable '{variable}'")
        if function is not None:
            parts.append(f"in {function}")
        if time is not None:
            parts.append(f"at t = {time:.6g} s")
        text = ", ".join(parts)
        if self.log:
            text += "\nFMU log:\n" + "\n".join(f"  {line}" for line in self.log)
        super().__init__(text)


class StandardComplianceWarning(UserWarning):
    """An input leaves the validity domain of EN 14363 (the rule is named in the message)."""


def suggest(name: str, candidates: Iterable[str], n: int = 3) -> list[str]:
    """Close matches of ``name`` among ``candidates``, best first (case differences first)."""
    pool = list(candidates)
    same_but_case = [c for c in pool if c.lower() == name.lower() and c != name]
    close = difflib.get_close_matches(name, pool, n=n, cutoff=0.6)
    return list(dict.fromkeys(same_but_case + close))[:n]


def unknown_name_message(kind: str, name: str, candidates: Iterable[str]) -> str:
    """``no output 'Y.ws1.lft'; did you mean 'Y.ws1.left'?`` style message."""
    matches = suggest(name, candidates)
    if not matches:
        return f"no {kind} '{name}'"
    alternatives = " or ".join(f"'{m}'" for m in matches)
    return f"no {kind} '{name}'; did you mean {alternatives}?"
