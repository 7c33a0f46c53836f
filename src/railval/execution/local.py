"""The local executor: isolated worker processes, one FMU opened per worker.

Every section runs in a worker process (``pebble``'s process pool), never in railval's
own process, so that the FMU's native code cannot take the run down with it:

* a worker that dies (a segmentation fault in the FMU, an out-of-memory kill) fails the
  one section it was running, with the signal or exit code as reason; the pool starts a
  new worker, which opens the FMU again, and the other sections go on;
* a section that runs past its timeout (:func:`.worker.section_timeout`) is failed and its
  worker stopped and replaced;
* a worker that ends without a signal (the FMU calls ``exit()``) fails its section at
  once, naming the exit status (:func:`.worker.collect`);
* an FMI error or non-finite outputs fail that section with the FMU's message;
* what the FMU writes to stdout and stderr is captured per section, bounded, and kept
  with the section's outcome (:mod:`.capture`), never mixed into railval's output;
* each worker leads a process group: processes the FMU starts end with their worker
  (:func:`.worker.end_fmu_processes`).

The parent unpacks the FMU once into a temporary folder that the workers share (they
never unpack anything themselves) and removes it at the end, also after a failure or
an interruption. Workers ignore Ctrl-C (the parent decides) and, on Linux, are killed by
the kernel when the parent dies, however it dies. Workers are forked where the platform
allows it (cheap and safe: each opens its own FMU after the fork, and the parent holds no
FMU instance), else spawned.
"""

from __future__ import annotations

import multiprocessing
import shutil
import tempfile
from collections.abc import Generator, Sequence
from pathlib import Path
from typing import Any

import pebble

from railval.errors import RailvalError
from railval.execution import (
    Job,
    SectionOutcome,
    every_section_failed,
    shared_options,
    start_method,
)
from railval.execution.worker import (
    Task,
    collect,
    death_reason,
    end_fmu_processes,
    init_worker,
    run_section,
    section_timeout,
)
from railval.interrupts import uninterrupted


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
        self.start_method = start_method()  # refused here, before any section runs

    def run(
        self, fmu_path: Path, jobs: Sequence[Job]
    ) -> Generator[tuple[int, SectionOutcome], None, None]:
        """Yield one outcome per section of every job (with the job's index), in
        completion order; all jobs' sections are queued at once on one pool."""
        from railval.fmu import FmuPackage, precompile

        options = shared_options(jobs)
        try:
            package = FmuPackage(fmu_path, validate=options["validate"])
        except RailvalError as exc:
            yield from every_section_failed(jobs, exc)
            return
        # the engine's compiled code once here, inherited by the forked workers (spawned
        # ones load it from numba's cache while they start): never inside a section's timeout
        precompile(package, **options)
        capture = Path(tempfile.mkdtemp(prefix="railval-out-"))
        pool = pebble.ProcessPool(
            max_workers=self.workers,
            initializer=init_worker,
            initargs=(str(package.root), options, str(capture)),
            context=multiprocessing.get_context(self.start_method),
        )
        try:
            yield from self._outcomes(pool, jobs, capture)
        except BaseException:
            # Ctrl-C, SIGTERM or a failure here: drop what is pending and stop the
            # workers now (a plain close would wait for every queued section)
            with uninterrupted():
                pool.stop()
            raise
        finally:
            # whole, even when Ctrl-C comes meanwhile (it is raised after it)
            with uninterrupted():
                pool.close()
                pool.join(timeout=10)
                end_fmu_processes(capture, all_workers=True)
                package.close()
                shutil.rmtree(capture, ignore_errors=True)

    def _outcomes(
        self, pool: pebble.ProcessPool, jobs: Sequence[Job], capture: Path
    ) -> Generator[tuple[int, SectionOutcome], None, None]:
        futures: dict[Any, Task] = {}
        for j, job in enumerate(jobs):
            for s in job.sections:
                task = Task(j, s.id, section_timeout(job.case, s, self.timeout_s))
                future = pool.schedule(
                    run_section, args=(job.case, s, None, task.key), timeout=task.limit_s
                )
                futures[future] = task
        yield from collect(futures, capture)


__all__ = ["LocalExecutor", "death_reason", "section_timeout"]
