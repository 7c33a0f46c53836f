"""What every worker of railval's executors does, local pool or Dask: open the FMU once
per worker process (:func:`init_worker`, Ctrl-C left to the parent, SIGTERM's default
action, killed with the parent on Linux, its own process group, its stdout and stderr
captured per section by :mod:`railval.execution.capture`), simulate one section with
it (:func:`run_section`); and on the parent's side: the sections' outcomes as their
pool futures end (:func:`collect`, naming a timeout or a worker that ended, by signal
or exit status, at once, with what the FMU wrote meanwhile), the end of the processes
an FMU started (:func:`end_fmu_processes`) and the section timeout
(:func:`section_timeout`).
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import ctypes
import dataclasses
import faulthandler
import multiprocessing.util
import os
import signal
import sys
import threading
import time
from collections.abc import Generator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pebble

from railval.case import Case, Section
from railval.errors import RailvalError
from railval.execution import SectionOutcome, failed
from railval.execution.capture import OutputCapture, read_output, section_worker
from railval.simulation import SectionRun, simulate_section

TIMEOUT_BASE_S = 30.0  # section timeout: this much ...
TIMEOUT_PER_SIMULATED_S = 10.0  # ... plus this much per second of simulated time
# a worker seen gone while its section's future is still pending: after this long
# without the pool's word (which comes at once for a signal or a non-zero exit status),
# it ended with exit status 0
SILENT_EXIT_GRACE_S = 1.0
POLL_S = 0.25  # how often the parent looks for such workers

_WORKER: dict[str, Any] = {}


def section_timeout(case: Case, section: Section, fixed_s: float | None = None) -> float:
    """Wall-clock limit of one section's run [s]: ``fixed_s`` when given, else 30 s plus
    10 s per simulated second (lead-in and lead-out included), generous for FMUs that
    run slower than real time, and finite for one that never returns."""
    if fixed_s is not None:
        return fixed_s
    simulated = (case.lead_in_m + section.length_m + case.lead_out_m) / section.speed
    return TIMEOUT_BASE_S + TIMEOUT_PER_SIMULATED_S * simulated


def _die_with_parent() -> None:
    """Linux: the kernel kills this worker when its parent dies (PR_SET_PDEATHSIG)."""
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):  # not glibc: the parent's cleanup still applies
            pass


def init_worker(path: str, options: dict[str, Any], capture: str | None = None) -> None:
    """A pool's initializer: open the FMU at ``path`` (``options``: :class:`Fmu`'s) once
    for this worker process; an error is kept and raised by each section it runs.
    ``capture``: the folder of the run's output capture (:mod:`.capture`) and of its
    worker register (``worker.<pid>``, for :func:`end_fmu_processes`)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is for the parent to handle
    # stopping a worker must work inside the FMU's native code too: the default action,
    # not a Python handler that would wait for the FMU to return
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with_parent()
    faulthandler.disable()  # a crash inside the FMU is reported by the parent, by section
    if capture is not None:
        folder = Path(capture)
        if hasattr(os, "setpgid"):
            # a process group of its own, which the processes the FMU starts inherit:
            # the parent ends them with the worker (end_fmu_processes)
            with contextlib.suppress(OSError):
                os.setpgid(0, 0)
        (folder / f"worker.{os.getpid()}").touch()
        _WORKER["capture"] = OutputCapture(folder)
    from railval.fmu import Fmu

    try:
        fmu = Fmu(path, **options)
        # a pool's workers end without Python's atexit, but run multiprocessing's
        # finalizers: free the instance there
        multiprocessing.util.Finalize(fmu, fmu.close, exitpriority=10)
        fmu.instantiate()
        _WORKER["fmu"] = fmu
    except Exception as exc:
        _WORKER["error"] = exc  # an initializer error would only break the pool


@dataclass(frozen=True)
class Task:
    """A section scheduled on a pool: its job (the index of its case among those the
    executor runs at once: a sweep's variants) and its timeout [s]."""

    job: int
    section: str
    limit_s: float

    @property
    def key(self) -> str:
        """The section's name in the output capture (:mod:`.capture`): its id in the
        first job, ``ID@J`` in job J (two variants run sections of one id; ``@`` is in
        no section id)."""
        return self.section if self.job == 0 else f"{self.section}@{self.job}"


def run_section(case: Case, section: Section, track: Any = None, key: str = "") -> SectionRun:
    """One section with this worker's FMU (:func:`init_worker`); ``key``: its name in the
    output capture (:attr:`Task.key`; default the section id)."""
    capture: OutputCapture | None = _WORKER.get("capture")
    if capture is not None:
        capture.begin(key or section.id)
    try:
        if "error" in _WORKER:
            raise _WORKER["error"]
        return simulate_section(case, section, _WORKER["fmu"], track)
    finally:
        if capture is not None:
            capture.end()


_SIGNAL_CAUSES = {
    "SIGSEGV": "the FMU's native code crashed",
    "SIGBUS": "the FMU's native code crashed",
    "SIGILL": "the FMU's native code crashed",
    "SIGFPE": "the FMU's native code crashed (an arithmetic trap)",
    "SIGABRT": "the FMU's code aborted: abort(), a failed assertion or an uncaught C++ exception",
    "SIGKILL": "killed, typically by the system running out of memory",
}


def _signal_name(signum: int) -> str:
    try:
        return signal.Signals(signum).name
    except ValueError:
        return "unknown signal"


def death_reason(exitcode: int | None) -> str:
    """``signal 11 (SIGSEGV)`` or ``exit code 70``: how a worker process ended."""
    if exitcode is not None and exitcode < 0:
        return f"signal {-exitcode} ({_signal_name(-exitcode)})"
    return f"exit code {exitcode}"


def ended_reason(sid: str, exitcode: int | None) -> str:
    """Why section ``sid`` failed when its worker ended with ``exitcode`` (negative: the
    signal), in the words an engineer needs: a crash by signal, or the FMU ending its
    process (``exit()`` inside the FMU, which no FMU may call)."""
    if exitcode is not None and exitcode < 0:
        cause = _SIGNAL_CAUSES.get(_signal_name(-exitcode), "")
        return (
            f"section {sid}: the worker process died with {death_reason(exitcode)} while "
            "simulating it"
            + (f" ({cause})" if cause else "")
            + "; a new worker took over the other sections"
        )
    status = "unknown" if exitcode is None else str(exitcode)
    cause = "an exit() call inside the FMU, which FMI does not allow" + (
        "" if exitcode == 0 else ", or a fatal error of the worker process"
    )
    return (
        f"section {sid}: the FMU ended its process (exit status {status}) while simulating "
        f"it ({cause}); a new worker took over the other sections"
    )


def outcome_of(sid: str, future: Any, limit_s: float) -> SectionOutcome:
    """The outcome of section ``sid`` from its ended pool future: its run, or failed with
    the reason (a timeout, a dead worker named by signal or exit status, an FMU error)."""
    try:
        return SectionOutcome(sid, future.result(timeout=0))
    except concurrent.futures.TimeoutError:
        return SectionOutcome(
            sid,
            failure="timeout",
            reason=(
                f"section {sid}: no result within its timeout of {limit_s:g} s (the FMU "
                "hangs or is far slower than expected); its worker was stopped and replaced"
            ),
        )
    except pebble.ProcessExpired as exc:
        return SectionOutcome(sid, failure="worker", reason=ended_reason(sid, exc.exitcode))
    except concurrent.futures.CancelledError:
        return SectionOutcome(
            sid, failure="worker", reason=f"section {sid}: its worker was stopped before it ended"
        )
    except RailvalError as exc:
        return failed(sid, exc)


def _gone(pid: int) -> bool:
    """True when process ``pid`` has ended (a zombie counts as ended)."""
    if sys.platform.startswith("linux"):
        try:
            return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] in ("Z", "X")
        except (OSError, IndexError):
            return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    return False


def with_output(outcome: SectionOutcome, capture: Path | None, key: str) -> SectionOutcome:
    """``outcome`` with what its worker wrote to stdout/stderr during the section
    (``key``: its name in the capture, :attr:`Task.key`)."""
    output = read_output(capture, key)
    return dataclasses.replace(outcome, output=output) if output else outcome


def collect(
    futures: Mapping[Any, Task],
    capture: Path | None,
    stop: threading.Event | None = None,
) -> Generator[tuple[int, SectionOutcome], None, None]:
    """The outcomes of the sections whose pool futures are ``futures`` (future -> its
    :class:`Task`), in completion order, each with its job and the FMU's output
    (``capture``: the folder of :mod:`.capture`, ``None`` when not captured).

    A worker seen gone while its section's future is pending, without the pool's word
    after :data:`SILENT_EXIT_GRACE_S`, ended with exit status 0 (the pool reports only
    other endings, and would otherwise leave the section to its timeout): the section
    fails at once, its future is cancelled and the pool starts a new worker.

    ``stop``: set when the pool is being stopped (the run interrupted): the sections
    still pending are then cancelled and nothing more is yielded."""
    pending = set(futures)
    gone_since: dict[Any, float] = {}
    while pending:
        if stop is not None and stop.is_set():
            for future in pending:
                future.cancel()
            return
        done, _ = concurrent.futures.wait(
            pending, timeout=POLL_S, return_when=concurrent.futures.FIRST_COMPLETED
        )
        for future in done:
            pending.discard(future)
            gone_since.pop(future, None)
            task = futures[future]
            outcome = outcome_of(task.section, future, task.limit_s)
            if outcome.failure in ("worker", "timeout") and capture is not None:
                end_fmu_processes(capture)
            yield task.job, with_output(outcome, capture, task.key)
        if capture is None:
            continue
        now = time.monotonic()
        for future in list(pending):
            task = futures[future]
            pid = section_worker(capture, task.key)
            if pid is None or not _gone(pid):
                continue
            if now - gone_since.setdefault(future, now) < SILENT_EXIT_GRACE_S:
                continue
            if future.done():  # the pool's word came after all
                continue
            future.cancel()
            pending.discard(future)
            end_fmu_processes(capture)
            outcome = SectionOutcome(
                task.section, failure="worker", reason=ended_reason(task.section, 0)
            )
            yield task.job, with_output(outcome, capture, task.key)


def end_fmu_processes(capture: Path, *, all_workers: bool = False) -> None:
    """End the processes that the FMU started in workers that have ended (all
    registered workers with ``all_workers``, once the pool is closed): each worker leads
    a process group (:func:`init_worker`), which the FMU's children inherit; the group
    is sent SIGKILL. (A process that
    left the group, with setsid(), is beyond this; on platforms without process groups
    nothing is done.)"""
    if not hasattr(os, "killpg"):
        return
    for entry in capture.glob("worker.*"):
        try:
            pid = int(entry.name.split(".", 1)[1])
        except ValueError:
            continue
        if not all_workers and not _gone(pid):
            continue
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(pid, signal.SIGKILL)
        with contextlib.suppress(OSError):
            entry.unlink()
