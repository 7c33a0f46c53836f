"""The FMU's own log: the lines it sends through the FMI logger callback during a run.

Every line is counted by its FMI status (``OK``, ``WARNING``, ``DISCARD``, ``ERROR``,
``FATAL``); the first :data:`HEAD` and the last :data:`TAIL` lines of a run are kept
word for word, the ones between only counted, so that a model that logs at every step
costs bounded memory and a bounded section log, and what it said first and last is
never lost.
"""

from __future__ import annotations

import collections
from collections.abc import Mapping
from dataclasses import dataclass, field

HEAD = 200  # lines kept from the start of a run
TAIL = 200  # lines kept from its end
STATUSES = ("OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING")
ERRORS = ("DISCARD", "ERROR", "FATAL")  # the statuses counted as errors


def error_count(counts: Mapping[str, int]) -> int:
    """Lines logged with an error status (:data:`ERRORS`) in ``counts`` (status -> lines)."""
    return sum(counts.get(s, 0) for s in ERRORS)


@dataclass(frozen=True)
class LogRecord:
    """What the FMU logged in one run.

    Attributes
    ----------
    lines
        The kept lines (``[STATUS] category: message``), in order; where lines were
        dropped between the first and the last ones, a ``[railval] ...`` line says how many.
    counts
        Status -> number of lines logged with it (all of them, kept or not).
    """

    lines: tuple[str, ...] = ()
    counts: Mapping[str, int] = field(default_factory=dict)

    @property
    def total(self) -> int:
        """Lines logged in all."""
        return sum(self.counts.values())

    @property
    def warnings(self) -> int:
        """Lines logged with status WARNING."""
        return self.counts.get("WARNING", 0)

    @property
    def errors(self) -> int:
        """Lines logged with status DISCARD, ERROR or FATAL."""
        return error_count(self.counts)


class FmuLog:
    """Collects an FMU's log lines for the current run (:meth:`take` ends it)."""

    def __init__(self) -> None:
        self._head: list[str] = []
        self._tail: collections.deque[str] = collections.deque(maxlen=TAIL)
        self._counts: collections.Counter[str] = collections.Counter()

    def append(self, status: int, line: str) -> None:
        """Add one line logged with FMI status code ``status``."""
        label = STATUSES[status] if 0 <= status < len(STATUSES) else str(status)
        self._counts[label] += 1
        if len(self._head) < HEAD:
            self._head.append(line)
        else:
            self._tail.append(line)

    def last(self, n: int = 8) -> list[str]:
        """The last ``n`` lines (for an error message)."""
        return [*self._head, *self._tail][-n:]

    def record(self) -> LogRecord:
        """The run's log so far."""
        dropped = sum(self._counts.values()) - len(self._head) - len(self._tail)
        lines = [*self._head]
        if dropped:
            lines.append(f"[railval] {dropped} line(s) between these not kept (all are counted)")
        return LogRecord((*lines, *self._tail), dict(self._counts))

    def take(self) -> LogRecord:
        """The run's log, and a clean log for the next run."""
        record = self.record()
        self.clear()
        return record

    def clear(self) -> None:
        """Forget everything logged so far."""
        self._head.clear()
        self._tail.clear()
        self._counts.clear()

    def __len__(self) -> int:
        return sum(self._counts.values())
