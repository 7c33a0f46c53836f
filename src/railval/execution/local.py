"""The local executor: isolated worker processes, one FMU opened per worker.

Every section runs in a worker process (``pebble``'s process pool), never in railval's
own process, so that the FMU's native code cannot take the run down with it:

* a worker that dies (a segmentation fault in the FMU, an out-of-memory kill) fails the
  one section it was running, with the signal or exit code as reason; the pool starts a
  new worker, which opens the FMU again, and the other sections go on;
* a section that runs past its timeout (:func:`.worker.section_timeout`) is failed and its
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
import multiprocessing
from collections.abc import Generator, Sequence
from pathlib import Path
from typing import Any

import pebble

from railval.case import Case, Section
from railval.errors import RailvalError
from railval.execution import SectionOutcome, failed
from railval.execution.worker import (
    death_reason,
    init_worker,
    outcome_of,
    run_section,
    section_timeout,
)

MP_START = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"


class LocalExecutor:
    """Runs the sections in ``workers`` isolated local processes.

    Parameters
    ----------
    workers
        Worker processes (at least 1: even one section at a time runs isolated).
    timeout_s
        Fixed section timeout [s]; ``None``: :func:`.worker.section_timeout`.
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
            initializer=init_worker,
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
            pool.schedule(run_section, args=(case, s), timeout=limits[s.id]): s.id for s in sections
        }
        for future in concurrent.futures.as_completed(futures):
            yield outcome_of(futures[future], future, limits[futures[future]])


__all__ = ["LocalExecutor", "death_reason", "section_timeout"]
