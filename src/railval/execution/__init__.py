"""Executors: where the sections of a run are simulated.

An :class:`Executor` takes the FMU file and one or more :class:`Job` (a case and its
sections: one for a run, one per variant for a sweep, all on the same workers at once)
and yields one :class:`SectionOutcome` per section with its job's index, as each
finishes: ``ok`` with its :class:`~railval.simulation.SectionRun`, or failed with the
reason. What to do with
failures is the pipeline's decision (:mod:`railval.pipeline`), not the executor's.

Backends: :class:`~railval.execution.local.LocalExecutor` (isolated local worker
processes, one FMU per worker, section timeouts; the default, also for one worker),
:class:`~railval.execution.serial.SerialExecutor` (this process, no isolation: for
embedding and debugging), :class:`~railval.execution.dask.DaskExecutor` (a Dask cluster,
each section isolated in a child process of its Dask worker).
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, Protocol

from railval.case import Case, Section
from railval.record import RunSettings
from railval.simulation import SectionRun

if TYPE_CHECKING:
    from railval.fmu.log import LogRecord

Failure = Literal["input", "simulation", "worker", "timeout", "unexpected"]


@dataclass(frozen=True)
class SectionOutcome:
    """What became of one section.

    Attributes
    ----------
    section
        Section id.
    run
        The simulated outputs, or ``None`` when the section failed.
    failure
        ``None`` when ok; else ``input`` (the case or FMU cannot be used as asked),
        ``simulation`` (the FMU failed while running: an FMI error, non-finite outputs),
        ``worker`` (the worker process died, e.g. the FMU crashed it), ``timeout`` (no
        result within the section timeout) or ``unexpected`` (an exception railval did
        not expect).
    reason
        Why it failed, in one message naming the section.
    error
        The exception, where one could be kept.
    output
        What the FMU's process wrote to stdout and stderr during the section (bounded:
        :data:`railval.execution.capture.LIMIT_BYTES`), ``""`` when nothing or not
        captured (the serial executor).
    """

    section: str
    run: SectionRun | None = None
    failure: Failure | None = None
    reason: str = ""
    error: BaseException | None = None
    output: str = ""

    @property
    def ok(self) -> bool:
        """True when the section was simulated."""
        return self.run is not None

    @property
    def cause(self) -> str:
        """The reason without its ``section ID: `` prefix (``""`` when ok)."""
        return self.reason.removeprefix(f"section {self.section}: ")


@dataclass(frozen=True)
class SectionLog:
    """What a section's run said besides its outputs: the FMU's log (FMI logger), what
    its process wrote to stdout/stderr, and the failure's reason. Kept for every section
    in the run folder (``outputs/logs/<section>.log``) and counted in the run's summary.

    Attributes
    ----------
    section
        Section id.
    fmu_log
        What the FMU logged (:class:`railval.fmu.log.LogRecord`), ``None`` when not known
        (a worker that died).
    output
        The captured stdout/stderr (bounded, with a note where more was written).
    failure
        The failure's reason, ``""`` when the section ran.
    """

    section: str
    fmu_log: LogRecord | None = None
    output: str = ""
    failure: str = ""

    @property
    def fmu_counts(self) -> dict[str, int]:
        """FMI status -> lines the FMU logged with it (all of them)."""
        return dict(self.fmu_log.counts) if self.fmu_log is not None else {}

    @property
    def warnings(self) -> int:
        """FMU log lines with status WARNING."""
        return self.fmu_log.warnings if self.fmu_log is not None else 0

    @property
    def errors(self) -> int:
        """FMU log lines with status DISCARD, ERROR or FATAL."""
        return self.fmu_log.errors if self.fmu_log is not None else 0

    @property
    def empty(self) -> bool:
        """Nothing to keep."""
        return not (self.fmu_counts or self.output or self.failure)

    def text(self) -> str:
        """The section's log file."""
        parts = [
            f"section {self.section}: " + (f"failed: {self.failure}" if self.failure else "ran")
        ]
        counts = ", ".join(f"{n} {status}" for status, n in sorted(self.fmu_counts.items()))
        parts.append(f"\n== FMU log (FMI logger): {counts or 'nothing'} ==")
        parts.extend(self.fmu_log.lines if self.fmu_log is not None else ())
        parts.append("\n== FMU process output (stdout and stderr) ==")
        parts.append(self.output.rstrip("\n") if self.output else "(nothing)")
        return "\n".join(parts) + "\n"


def section_log(outcome: SectionOutcome) -> SectionLog:
    """The :class:`SectionLog` of an outcome."""
    record = outcome.run.fmu_log if outcome.run is not None else None
    if record is None and outcome.error is not None:
        record = getattr(outcome.error, "fmu_log", None)
    return SectionLog(outcome.section, record, outcome.output, outcome.cause)


Progress = Callable[[str], None]


@dataclass(frozen=True)
class Job:
    """Sections of one case for an executor. A run is one job; a sweep gives the
    executor one job per variant (the case with other start values), all at once, so
    that every variant's sections share the workers."""

    case: Case
    sections: Sequence[Section]


def shared_options(jobs: Sequence[Job]) -> dict[str, Any]:
    """The FMU options (:meth:`railval.case.Case.fmu_options`) of every job: one FMU
    opened per worker serves them all, so they must agree (variants differ in start
    values only).

    Raises
    ------
    ValueError
        No job, or jobs whose FMU options differ (a programming error, not a user's).
    """
    if not jobs:
        raise ValueError("an executor needs at least one job")
    options = jobs[0].case.fmu_options()
    for job in jobs[1:]:
        if job.case.fmu_options() != options:
            raise ValueError(
                f"jobs with different FMU options: {options} and {job.case.fmu_options()}"
            )
    return options


class Executor(Protocol):
    """Runs the sections of one or more jobs and yields each section's outcome with its
    job's index, in completion order."""

    name: str

    def run(
        self, fmu_path: Path, jobs: Sequence[Job]
    ) -> Generator[tuple[int, SectionOutcome], None, None]:
        """Simulate every job's sections with the FMU at ``fmu_path``."""
        ...


def failed(section: str, exc: BaseException) -> SectionOutcome:
    """The outcome of a section whose simulation raised ``exc``."""
    from railval.errors import InputError, SimulationError

    failure: Failure
    if isinstance(exc, SimulationError):
        failure = "simulation"
    elif isinstance(exc, InputError):
        failure = "input"
    else:
        failure = "unexpected"
    text = str(exc) if failure != "unexpected" else f"{type(exc).__name__}: {exc}"
    return SectionOutcome(section, failure=failure, reason=text, error=exc)


def every_section_failed(
    jobs: Sequence[Job], exc: BaseException
) -> Generator[tuple[int, SectionOutcome], None, None]:
    """Every section of every job failed with ``exc`` (an FMU that cannot be opened)."""
    for j, job in enumerate(jobs):
        for section in job.sections:
            yield j, failed(section.id, exc)


START_METHOD_VARIABLE = "RAILVAL_START_METHOD"


def start_method() -> str:
    """How railval starts its worker processes (local pool, a Dask worker's isolated
    child, railval's LocalCluster workers): ``RAILVAL_START_METHOD`` (fork, spawn or
    forkserver) where set, else fork where the platform has it (Linux: the workers
    inherit the imported numerical layer) and spawn elsewhere (Windows, macOS's default).

    Raises
    ------
    InputError
        When ``RAILVAL_START_METHOD`` names a method this platform does not offer.
    """
    import multiprocessing
    import os

    from railval.errors import InputError

    available = multiprocessing.get_all_start_methods()
    asked = os.environ.get(START_METHOD_VARIABLE, "").strip()
    if asked:
        if asked not in available:
            raise InputError(
                f"{START_METHOD_VARIABLE}={asked!r}: this platform offers {', '.join(available)}"
            )
        return asked
    return "fork" if "fork" in available else "spawn"


def make_executor(settings: RunSettings, sections: int) -> Executor:
    """The executor of a run, from its settings whole: a Dask cluster when
    ``settings.scheduler`` or ``settings.dask_local`` is given, else
    ``settings.workers`` isolated local processes (0: one per core), never more than
    ``sections``; ``settings.section_timeout_s`` fixes the section timeout."""
    import os

    if settings.scheduler is not None or settings.dask_local is not None:
        from railval.execution.dask import DaskExecutor

        return DaskExecutor(settings.scheduler, settings.dask_local, settings.section_timeout_s)
    from railval.execution.local import LocalExecutor

    count = max(1, min(settings.workers or os.cpu_count() or 1, sections))
    return LocalExecutor(count, settings.section_timeout_s)


__all__ = [
    "Executor",
    "Failure",
    "Job",
    "Progress",
    "SectionLog",
    "SectionOutcome",
    "every_section_failed",
    "failed",
    "make_executor",
    "section_log",
    "shared_options",
    "start_method",
]
