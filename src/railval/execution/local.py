"""The local executor: isolated worker processes, one FMU opened per worker.

Every section runs in a worker process (``pebble``'s process pool), never in railval's
own process, so that the FMU's native code cannot take the run down with it:

* a worker that dies (a segmentation fault in the FMU, an out-of-memory kill) fails the
  one section it was running, with the signal or exit code as reason; the pool starts a
  new worker, which opens the FMU again, and the other sections go on;
* a section that runs past its timeout (:func:`section_timeout`) is failed and its
  worker stopped and replaced;
* an FMI error or non-finite outputs fail that section with the FMU's message.

The parent unpacks the FMU once into a temporary folder that the workers share (they
never unpack anything themselves) and removes it at the end, also after a failure or
an interruption. Workers ignore Ctrl-C (the parent decides) and, on Linux, are killed by
the kernel when the parent dies, however it dies. Workers are forked where the platform
allows it (cheap and safe: each opens its own FMU after the fork, and the parent holds no
FMU instance), else spawned.
"""

from __future__ import annotations

import concurrent.futures
import ctypes
import faulthandler
import multiprocessing
import multiprocessing.util
import signal
import sys
from collections.abc import Generator, Sequence
from pathlib import Path
from typing import Any

import pebble

from railval.case import Case, Section
from railval.errors import RailvalError
from railval.execution import SectionOutcome, failed
from railval.simulation import SectionRun, simulate_section

MP_START = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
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


def _init_worker(path: str, options: dict[str, Any]) -> None:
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


def _worker_task(case: Case, section: Section, track: Any = None) -> SectionRun:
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


class LocalExecutor:
    """Runs the sections in ``workers`` isolated local processes.

    Parameters
    ----------
    workers
        Worker processes (at least 1: even one section at a time runs isolated).
    timeout_s
        Fixed section timeout [s]; ``None``: :func:`section_timeout`.
    """

    name = "local"

    def __init__(self, workers: int, timeout_s: float | None = None) -> None:
        self.workers = max(1, workers)
        self.timeout_s = timeout_s

    def run(
        self, case: Case, fmu_path: Path, sections: Sequence[Section]
    ) -> Generator[SectionOutcome, None, None]:
        """Yield one outcome per section, in completion order."""
        from railval.fmu import FmuPackage, precompile

        try:
            package = FmuPackage(fmu_path, validate=case.validate_fmu)
        except RailvalError as exc:
            for section in sections:
                yield failed(section.id, exc)
            return
        # the engine's compiled code once here, inherited by the forked workers (spawned
        # ones load it from numba's cache while they start): never inside a section's timeout
        precompile(package, **case.fmu_options())
        pool = pebble.ProcessPool(
            max_workers=self.workers,
            initializer=_init_worker,
            initargs=(str(package.root), case.fmu_options()),
            context=multiprocessing.get_context(MP_START),
        )
        try:
            yield from self._outcomes(pool, case, sections)
        except BaseException:
            # Ctrl-C, SIGTERM or a failure here: drop what is pending and stop the
            # workers now (a plain close would wait for every queued section)
            pool.stop()
            raise
        finally:
            pool.close()
            pool.join(timeout=10)
            package.close()

    def _outcomes(
        self, pool: pebble.ProcessPool, case: Case, sections: Sequence[Section]
    ) -> Generator[SectionOutcome, None, None]:
        limits = {s.id: section_timeout(case, s, self.timeout_s) for s in sections}
        futures: dict[Any, str] = {
            pool.schedule(_worker_task, args=(case, s), timeout=limits[s.id]): s.id
            for s in sections
        }
        for future in concurrent.futures.as_completed(futures):
            yield _outcome(futures[future], future, limits[futures[future]])


def _outcome(sid: str, future: Any, limit_s: float) -> SectionOutcome:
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


__all__ = ["LocalExecutor", "death_reason", "section_timeout"]
