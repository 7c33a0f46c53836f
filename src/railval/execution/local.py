"""The local executor: a process pool, one FMU opened per worker.

The parent unpacks the FMU once into a temporary folder that the workers share (they
never unpack anything themselves) and removes it at the end, also after a failure, a
dead worker or Ctrl-C, so that nothing is left in the temporary directory. Workers are
forked where the platform allows it (cheap and safe here: each worker opens its own FMU
after the fork, and the parent holds no FMU instance or thread), else spawned. A worker
keeps its FMU across its sections (a fresh instance per section, as the FMU layer does
by default).
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import multiprocessing.util
from collections.abc import Generator, Sequence
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from railval.case import Case, Section
from railval.errors import RailvalError
from railval.execution import SectionOutcome, failed
from railval.simulation import SectionRun, simulate_section

MP_START = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"

_WORKER: dict[str, Any] = {}


def _init_worker(path: str, options: dict[str, Any]) -> None:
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


def _worker_task(case: Case, section: Section) -> SectionRun:
    if "error" in _WORKER:
        raise _WORKER["error"]
    return simulate_section(case, section, _WORKER["fmu"])


class LocalExecutor:
    """Runs the sections in ``workers`` local processes.

    A section whose FMU run fails becomes a failed outcome with the FMU's message; a
    worker that dies (a segfault in the FMU's native code) fails the sections that
    were still pending with reason ``worker``: never a traceback, never a verdict.
    """

    name = "local"

    def __init__(self, workers: int) -> None:
        self.workers = workers

    def run(
        self, case: Case, fmu_path: Path, sections: Sequence[Section]
    ) -> Generator[SectionOutcome, None, None]:
        """Yield one outcome per section, in completion order."""
        from railval.fmu import FmuPackage

        try:
            package = FmuPackage(fmu_path, validate=case.validate_fmu)
        except RailvalError as exc:
            for section in sections:
                yield failed(section.id, exc)
            return
        context = multiprocessing.get_context(MP_START)
        pool = concurrent.futures.ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=context,
            initializer=_init_worker,
            initargs=(str(package.root), case.fmu_options()),
        )
        try:
            yield from self._outcomes(pool, case, sections)
        except BaseException:
            # Ctrl-C or a failure here: drop what is pending and stop the workers now
            # (a plain shutdown would wait for every queued section)
            processes = list((getattr(pool, "_processes", None) or {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            for process in processes:
                process.terminate()
            raise
        finally:
            pool.shutdown(wait=True)
            package.close()

    def _outcomes(
        self,
        pool: concurrent.futures.ProcessPoolExecutor,
        case: Case,
        sections: Sequence[Section],
    ) -> Generator[SectionOutcome, None, None]:
        futures = {pool.submit(_worker_task, case, s): s.id for s in sections}
        for future in concurrent.futures.as_completed(futures):
            sid = futures[future]
            try:
                yield SectionOutcome(sid, future.result())
            except BrokenProcessPool:
                yield SectionOutcome(
                    sid,
                    failure="worker",
                    reason=(
                        f"section {sid}: a worker process died while the sections ran "
                        "(the FMU's native code crashed it, or it ran out of memory)"
                    ),
                )
            except RailvalError as exc:
                yield failed(sid, exc)
