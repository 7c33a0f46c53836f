"""What every worker of railval's executors does, local pool or Dask: open the FMU once
per worker process (:func:`init_worker`, Ctrl-C left to the parent, SIGTERM's default
action, killed with the parent on Linux), simulate one section with it
(:func:`run_section`), and turn a pool future into the section's outcome, naming a
timeout or a dead worker (:func:`outcome_of`); and the section timeout both use
(:func:`section_timeout`).
"""

from __future__ import annotations

import concurrent.futures
import ctypes
import faulthandler
import multiprocessing.util
import signal
import sys
from typing import Any

import pebble

from railval.case import Case, Section
from railval.errors import RailvalError
from railval.execution import SectionOutcome, failed
from railval.simulation import SectionRun, simulate_section

TIMEOUT_BASE_S = 30.0  # section timeout: this much ...
TIMEOUT_PER_SIMULATED_S = 10.0  # ... plus this much per second of simulated time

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


def init_worker(path: str, options: dict[str, Any]) -> None:
    """A pool's initializer: open the FMU at ``path`` (``options``: :class:`Fmu`'s) once
    for this worker process; an error is kept and raised by each section it runs."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is for the parent to handle
    # stopping a worker must work inside the FMU's native code too: the default action,
    # not a Python handler that would wait for the FMU to return
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with_parent()
    faulthandler.disable()  # a crash inside the FMU is reported by the parent, by section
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


def run_section(case: Case, section: Section, track: Any = None) -> SectionRun:
    """One section with this worker's FMU (:func:`init_worker`)."""
    if "error" in _WORKER:
        raise _WORKER["error"]
    return simulate_section(case, section, _WORKER["fmu"], track)


def death_reason(exitcode: int | None) -> str:
    """``signal 11 (SIGSEGV)`` or ``exit code 70``: how a worker process ended."""
    if exitcode is not None and exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = "unknown signal"
        return f"signal {-exitcode} ({name})"
    return f"exit code {exitcode}"


def outcome_of(sid: str, future: Any, limit_s: float) -> SectionOutcome:
    """The outcome of section ``sid`` from its pool future: its run, or failed with the
    reason (a timeout, a dead worker named by signal or exit code, an FMU error)."""
    try:
        return SectionOutcome(sid, future.result())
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
        return SectionOutcome(
            sid,
            failure="worker",
            reason=(
                f"section {sid}: the worker process died with {death_reason(exc.exitcode)} "
                "while simulating it (the FMU's native code crashed, or the process ran out "
                "of memory); a new worker took over the other sections"
            ),
        )
    except RailvalError as exc:
        return failed(sid, exc)
