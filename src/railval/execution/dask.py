"""The Dask executor: sections on a Dask cluster, each isolated in a child process.

Install with ``pip install 'railval[dask]'`` (``dask[distributed]``). Either an existing
cluster (``scheduler="tcp://HOST:PORT"``) or a :class:`distributed.LocalCluster` started
for the run (``local_workers=N``).

* **The FMU travels as bytes**: the ``.fmu`` file (an unpacked folder is zipped in
  memory) goes once to every worker in a worker plugin, identified by its SHA-256; each
  section's track is read here and sent with the section. No shared file system is
  needed. (railval's own LocalCluster shares this machine's files: there the isolated
  children read the tracks from the case folder, as the local executor's workers do,
  which keeps railval's process, whose threads dispatch every section, free of it.)
* **Each Dask worker keeps its FMU**: when the plugin is registered, every worker (and
  any that joins later) unpacks the FMU into its temporary directory and starts one
  isolated child process (the local executor's worker: a fresh FMU instance per
  section), reused for all its sections; unregistering it at the end removes both.
* **Fault isolation as locally**: the section runs in that child, so a segfault kills
  the child, not the Dask worker; a hang past the section timeout stops it; either fails
  that section alone with its reason, and the next section gets a new child.

Dask workers must be allowed to start child processes: an existing cluster's workers
need ``distributed.worker.daemon = False`` (``docs/scale-out.md``). railval's own
LocalCluster runs its workers as threads of railval's process (they only dispatch to
their isolated children and wait), which saves starting worker processes.
"""

from __future__ import annotations

import atexit
import contextlib
import dataclasses
import hashlib
import json
import logging
import multiprocessing
import sys
import tempfile
import threading
import time
import uuid
from collections.abc import Callable, Generator, Iterator, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from railval.case import Case, Section, read_track
from railval.errors import InputError, RailvalError
from railval.execution import Job, SectionOutcome, shared_options, start_method
from railval.execution.worker import (
    Task,
    collect,
    end_fmu_processes,
    init_worker,
    run_section,
    section_timeout,
)
from railval.interrupts import uninterrupted

# per Dask worker: (FMU digest, worker id) -> (package, isolated child pool, folder, stop
# event); a process may hold several workers (railval's LocalCluster runs them as threads)
_ON_WORKER: dict[tuple[str, str], Any] = {}
# the isolated child of a Dask worker: forked where possible (it inherits the imported
# FMU layer, a few seconds less per worker; the child runs only railval's worker loop),
# else spawned (railval.execution.start_method)


# a LocalCluster shares the machine with the simulations: none of Dask's sampling
# (the workers' statistical profiler every 10 ms, GIL and system monitors), which costs
# CPU the sections need and serves only Dask's dashboard (off here); the event loops'
# health check ("tick") every second instead of every 20 ms: with the scheduler and
# the workers in railval's process, the 20 ms ticks alone kept about 3 % of a core busy
# (measured: an idle 2-worker cluster 3.9 % -> 0.8 % of a core), and a blocked loop is
# still reported (after distributed.admin.tick.limit, 3 s)
LOCAL_CLUSTER_CONFIG: dict[str, Any] = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.system-monitor.gil.enabled": False,
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.tick.interval": "1s",
}


def _distributed() -> Any:
    try:
        import distributed
    except ImportError as exc:
        raise InputError(
            "the Dask executor needs dask[distributed]: pip install 'railval[dask]'"
        ) from exc
    return distributed


def _install(data: bytes, digest: str, options: dict[str, Any], worker_id: str) -> None:
    """On a Dask worker: unpack the FMU once and start its isolated child process."""
    import pebble

    from railval.fmu import FmuPackage, precompile

    if (digest, worker_id) in _ON_WORKER:
        return
    folder = Path(tempfile.mkdtemp(prefix="railval-dask-"))
    path = folder / f"{digest[:16]}.fmu"
    path.write_bytes(data)
    package = FmuPackage(path, validate=options.get("validate", True))
    precompile(package, **options)  # inherited by the forked child (see LocalExecutor.run)
    capture = folder / "output"  # the child's stdout/stderr by section (execution.capture)
    capture.mkdir()
    pool = pebble.ProcessPool(
        max_workers=1,
        initializer=init_worker,
        initargs=(str(package.root), options, str(capture)),
        context=multiprocessing.get_context(start_method()),
    )
    _ON_WORKER[(digest, worker_id)] = (package, pool, folder, threading.Event())
    if len(_ON_WORKER) == 1:
        atexit.register(_close_all)


def _precompile(fmu_path: Path, options: dict[str, Any]) -> None:
    from railval.fmu import FmuPackage, precompile

    try:
        package = FmuPackage(fmu_path, validate=options.get("validate", True))
    except RailvalError:  # reported by the workers, section by section
        return
    try:
        precompile(package, **options)
    finally:
        package.close()


def _uninstall(key: tuple[str, str]) -> None:
    """Stop the isolated child of one Dask worker (at once: a section it still runs is
    dropped) and remove its FMU copy."""
    import shutil

    entry = _ON_WORKER.pop(key, None)
    if entry is not None:
        package, pool, folder, stop = entry
        stop.set()  # the tasks waiting for this pool's sections end now
        pool.stop()
        pool.join(timeout=5)
        end_fmu_processes(folder / "output", all_workers=True)
        package.close()
        shutil.rmtree(folder, ignore_errors=True)


def _close_all(now: bool = True) -> None:
    """End the isolated children of every Dask worker of this process (railval's
    LocalCluster runs its workers as threads here), all together: with ``now`` (an
    interruption) they are killed at once, with the processes their FMUs started; else
    they end cleanly (their FMU instances freed) once they are idle.

    Together, not one after the other: the children are forked by several threads, so
    each may hold the pipe by which another one's end is seen (a fork between another's
    pipe creation and its close), and joining one while the next still runs waited for
    pebble's 3 s termination limit per child (measured: a 4 s stop, 3 s more per run)."""
    import shutil

    entries = [(key, _ON_WORKER.pop(key)) for key in list(_ON_WORKER)]
    for _, (_, pool, folder, stop) in entries:
        stop.set()
        if now:
            pool.stop()
            end_fmu_processes(folder / "output", all_workers=True)
        else:
            pool.close()
    for _, (package, pool, folder, _) in entries:
        pool.join(timeout=5)
        end_fmu_processes(folder / "output", all_workers=True)
        package.close()
        shutil.rmtree(folder, ignore_errors=True)


def _plugin(data: bytes, digest: str, options: dict[str, Any]) -> Any:
    """A Dask worker plugin that installs the FMU on every worker, present and future,
    and removes it when the run unregisters the plugin."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class FmuPlugin(WorkerPlugin):
        name = f"railval-fmu-{digest[:16]}"

        def setup(self, worker: Any) -> None:
            _install(data, digest, options, worker.id)

        def teardown(self, worker: Any) -> None:
            _uninstall((digest, worker.id))

    return FmuPlugin()


def _dask_task(
    case: Case, batch: list[tuple[Section, pd.DataFrame | None, float]], digest: str, job: int = 0
) -> list[SectionOutcome]:
    """Run on a Dask worker: a few sections of one job (with their tracks, or ``None``
    where the child reads it from the case folder, and timeouts), each in the worker's
    isolated child process, one after the other."""
    from distributed import get_worker

    from railval.execution import failed

    key = (digest, get_worker().id)
    if key not in _ON_WORKER:
        missing = InputError("the FMU is not installed on this Dask worker (plugin)")
        return [failed(section.id, missing) for section, _, _ in batch]
    _, pool, folder, stop = _ON_WORKER[key]
    # all queued at once: the child starts the next section as soon as one ends (each
    # section's timeout counts from its own start)
    futures = {}
    for section, track, limit_s in batch:
        task = Task(job, section.id, limit_s)
        args = (case, section, track, task.key)
        futures[pool.schedule(run_section, args=args, timeout=limit_s)] = task
    return [outcome for _, outcome in collect(futures, folder / "output", stop)]


def batches(count: int, workers: int) -> list[int]:
    """Sections per Dask task, in submission order: at most 4 a task and at least about
    sixteen tasks per worker (each task costs the scheduler and the transfers some ms;
    larger tasks leave more of a small machine's cores to the simulations), and the last
    four sections per worker one a task, so that no worker is still running a batch
    while the others have nothing left (the scheduler hands queued tasks to whichever
    worker is free)."""
    size = max(1, min(4, count // max(1, 16 * workers)))
    tail = min(count, 4 * max(1, workers)) if size > 1 else 0
    head = count - tail
    return [size] * (head // size) + ([head % size] if head % size else []) + [1] * tail


class DaskExecutor:
    """Runs the sections on a Dask cluster.

    Parameters
    ----------
    scheduler
        Address of an existing scheduler (``tcp://HOST:PORT``).
    local_workers
        Start a LocalCluster of this many single-threaded workers instead (threads of
        this process, each with its isolated child process for the sections).
    timeout_s
        Fixed section timeout [s]; ``None``: :func:`railval.execution.worker.section_timeout`.
    """

    name = "dask"

    def __init__(
        self,
        scheduler: str | None = None,
        local_workers: int | None = None,
        timeout_s: float | None = None,
    ) -> None:
        if (scheduler is None) == (local_workers is None):
            raise InputError("give either a Dask scheduler address or a local worker count")
        self.scheduler = scheduler
        self.workers = local_workers or 0
        self.timeout_s = timeout_s
        # how this machine starts the isolated children; on an existing cluster each
        # worker decides by its own environment (not known here)
        self.start_method = start_method() if scheduler is None else ""

    def run(
        self, fmu_path: Path, jobs: Sequence[Job]
    ) -> Generator[tuple[int, SectionOutcome], None, None]:
        """Yield one outcome per section of every job (with the job's index), in
        completion order; every job's sections are submitted at once."""
        distributed = _distributed()
        from railval.fmu.package import fmu_bytes

        options = shared_options(jobs)
        data = fmu_bytes(fmu_path)
        digest = hashlib.sha256(data).hexdigest()
        local = self.workers if self.scheduler is None else None
        if local is not None:
            # the LocalCluster's workers are threads of this process, which forks their
            # children: the engine's code compiled here, before Dask's event loop runs
            # (a first compilation in the plugin's setup would block that loop for seconds)
            _precompile(fmu_path, options)
        with connect(self.scheduler, local, dispatch_only=True) as client:
            yield from self._run(client, distributed, jobs, data, digest, options)

    def _run(
        self,
        client: Any,
        distributed: Any,
        jobs: Sequence[Job],
        data: bytes,
        digest: str,
        options: dict[str, Any],
    ) -> Generator[tuple[int, SectionOutcome], None, None]:
        futures: dict[Any, int] = {}
        plugin = _plugin(data, digest, options)
        try:
            if self.scheduler is not None:
                self.workers = len(client.scheduler_info().get("workers", {}))
            client.register_plugin(plugin)  # every worker unpacks the FMU once
            run_id = uuid.uuid4().hex[:8]
            for j, job in enumerate(jobs):
                futures.update(self._submit(client, job, j, digest, run_id))
            for future in distributed.as_completed(futures):
                for outcome in future.result():
                    yield futures[future], outcome
        except BaseException:
            # Ctrl-C, SIGTERM, a closed stream or a failure: the sections' processes
            # first (railval's LocalCluster: here, at once; they unblock the Dask
            # workers' threads, which would otherwise wait for their sections), then
            # railval's tasks cancelled and their futures released
            with uninterrupted():
                if self.scheduler is None:
                    _close_all(now=True)
                with contextlib.suppress(Exception):
                    client.cancel(list(futures), force=True)
                futures.clear()
            raise
        finally:
            with uninterrupted():
                if self.scheduler is None:
                    _close_all(now=False)  # this process's children, all together
                try:
                    client.unregister_worker_plugin(plugin.name)
                except Exception:  # the cluster may be gone already; its workers clean up
                    pass

    def _submit(self, client: Any, job: Job, j: int, digest: str, run_id: str) -> dict[Any, int]:
        """One job's tasks (future -> the job's index)."""
        case, sections = job.case, job.sections
        # the configuration once to every worker (without the section list, which a
        # section's run does not need)
        shared = client.scatter(dataclasses.replace(case, sections=()), broadcast=True)
        # a remote cluster's workers get each track read here (they need no case
        # folder); the LocalCluster's children read their own
        remote = self.scheduler is not None
        futures: dict[Any, int] = {}
        start = 0
        for size in batches(len(sections), max(1, self.workers)):
            batch = [
                (
                    s,
                    read_track(case, s) if remote else None,
                    section_timeout(case, s, self.timeout_s),
                )
                for s in sections[start : start + size]
            ]
            start += size
            future = client.submit(
                _dask_task,
                shared,
                batch,
                digest,
                j,
                key=f"railval-{run_id}-{j}-{batch[0][0].id}",
                pure=False,
                retries=0,
            )
            futures[future] = j
        return futures


SCHEDULER_FILE_WAIT_S = 60.0  # how long a scheduler file may take to appear


def scheduler_from_file(path: Path, wait_s: float | None = None) -> str:
    """The scheduler address in a Dask scheduler file (the JSON that ``dask scheduler
    --scheduler-file``, dask-mpi and dask-jobqueue set-ups write), waiting up to
    ``wait_s`` (default :data:`SCHEDULER_FILE_WAIT_S`) for the file to appear (a batch
    job starts scheduler and client together).

    Raises
    ------
    InputError
        When no file appears in time, or it holds no scheduler address.
    """
    wait_s = SCHEDULER_FILE_WAIT_S if wait_s is None else wait_s
    deadline = time.monotonic() + wait_s
    while not path.is_file():
        if time.monotonic() >= deadline:
            raise InputError(
                f"{path}: no Dask scheduler file appeared within {wait_s:g} s (start the "
                f"scheduler with --scheduler-file {path})"
            )
        time.sleep(0.2)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{path}: not a Dask scheduler file ({exc})") from exc
    address = data.get("address") if isinstance(data, dict) else None
    if not isinstance(address, str) or "://" not in address:
        raise InputError(f"{path}: not a Dask scheduler file (no scheduler 'address' in it)")
    return address


@contextlib.contextmanager
def dask_map(
    scheduler: str | None = None, local_workers: int | None = None
) -> Iterator[Callable[[Callable[[Any], Any], list[Any]], list[Any]]]:
    """A ``mapper(function, items)`` that runs each item on a Dask cluster (an existing
    one at ``scheduler``, or a LocalCluster of ``local_workers`` started here), e.g. the
    settings of a robustness study (:func:`railval.robustness.study`)."""
    with connect(scheduler, local_workers) as client:

        def mapper(function: Callable[[Any], Any], items: list[Any]) -> list[Any]:
            futures = client.map(function, items, pure=False)
            try:
                return list(client.gather(futures))
            except BaseException:
                client.cancel(futures)
                raise

        yield mapper


@contextlib.contextmanager
def connect(
    scheduler: str | None, local_workers: int | None, *, dispatch_only: bool = False
) -> Iterator[Any]:
    """A Dask client of the cluster at ``scheduler``, or of a LocalCluster of
    ``local_workers`` single-threaded workers started here (and closed after).

    ``dispatch_only``: the LocalCluster's workers only hand work to child processes of
    their own (the executor's isolated FMU children) and wait, so they run as threads of
    this process: no worker processes to start (about 1 s on 2 cores) and no transfers
    between processes beyond the children's. Otherwise (the robustness study's settings,
    computed in the workers themselves) they are processes, forked on Linux so that they
    inherit the imported numerical layer instead of importing it again (about 3 s less)."""
    distributed = _distributed()
    import dask

    if (scheduler is None) == (local_workers is None):
        raise InputError("give either a Dask scheduler address or a local worker count")
    cluster = None
    # workers may start child processes (railval isolates each section in one)
    config: dict[str, Any] = {"distributed.worker.daemon": False}
    scratch: Path | None = None
    if scheduler is None:
        config.update(LOCAL_CLUSTER_CONFIG)
        if not dispatch_only and sys.platform.startswith("linux"):
            config["distributed.worker.multiprocessing-method"] = start_method()
        # the workers' scratch space (Dask's default: dask-scratch-space in the temporary
        # directory, left there) in a folder of the run's, removed with the cluster
        scratch = Path(tempfile.mkdtemp(prefix="railval-dask-scratch-"))
        config["temporary-directory"] = str(scratch)
    with _dask_logs_as_verbose_as_railval(), _removed_after(scratch):
        client = None
        with dask.config.set(config):
            try:
                # whole: a signal while the cluster starts is raised once it exists, so
                # that it is closed (else it went on starting, and logging, while railval
                # exited)
                with uninterrupted():
                    if scheduler is None:
                        cluster = distributed.LocalCluster(
                            n_workers=local_workers,
                            threads_per_worker=1,
                            processes=not dispatch_only,
                            # no dashboard; the HTTP servers that Dask starts anyway
                            # (health, metrics, info pages) listen on this machine only,
                            # not on its network address
                            dashboard_address=None,
                            scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                            worker_dashboard_address="127.0.0.1:0",
                            silence_logs=40,  # logging.ERROR
                        )
                    client = distributed.Client(cluster or scheduler, timeout=30)
            except OSError as exc:
                _close_quietly(client, cluster)
                raise InputError(f"cannot reach the Dask scheduler: {exc}") from exc
            except BaseException:
                _close_quietly(client, cluster)
                raise
        stopped = False
        try:
            yield client
        except BaseException:
            stopped = True
            raise
        finally:
            with uninterrupted():
                if not stopped:
                    client.close()
                    if cluster is not None:
                        cluster.close()
                else:
                    _close_quietly(client, cluster)


def _close_quietly(client: Any, cluster: Any) -> None:
    """After an interruption or a failure: close what was started within seconds, and
    without Dask's complaints about what it had to cancel (shown with -v)."""
    with uninterrupted(), _quiet_unless_verbose(True):
        if client is not None:
            with contextlib.suppress(Exception):
                client.close(timeout=STOP_TIMEOUT_S)
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close(timeout=STOP_TIMEOUT_S)


@contextlib.contextmanager
def _removed_after(folder: Path | None) -> Iterator[None]:
    """``folder`` (if any) removed at the end, however it ends."""
    try:
        yield
    finally:
        if folder is not None:
            import shutil

            with uninterrupted():
                shutil.rmtree(folder, ignore_errors=True)


STOP_TIMEOUT_S = 3.0  # closing the client and the LocalCluster after an interruption [s]


@contextlib.contextmanager
def _quiet_unless_verbose(quiet: bool) -> Iterator[None]:
    """With ``quiet`` and railval not verbose (no ``-v``): Dask's loggers silenced
    meanwhile (shutting down a cluster with cancelled tasks logs warnings that say
    nothing to a user who pressed Ctrl-C)."""
    logger = logging.getLogger("distributed")
    before = logger.level
    if quiet and logging.getLogger().getEffectiveLevel() > logging.INFO:
        logger.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        logger.setLevel(before)


@contextlib.contextmanager
def _dask_logs_as_verbose_as_railval() -> Iterator[None]:
    """While railval uses Dask: Dask's loggers no more verbose than the application's.

    ``distributed`` sets its loggers to INFO when imported; its records then reach the
    handlers of the root logger (``railval``'s CLI configures one at WARNING, INFO with
    ``-v``), which printed some 60 lines of cluster start-up and shut-down with every
    ``--dask-local`` run. Restored afterwards; not after an interruption (Ctrl-C,
    SIGTERM): then, unless railval is verbose, Dask stays silent, since what is left of a
    cluster may still log while the process ends."""
    logger = logging.getLogger("distributed")
    before = logger.level
    wanted = logging.getLogger().getEffectiveLevel()
    if before < wanted:
        logger.setLevel(wanted)
    try:
        yield
    except KeyboardInterrupt:
        if wanted > logging.INFO:
            logger.setLevel(logging.CRITICAL + 1)
            raise
        logger.setLevel(before)
        raise
    except BaseException:
        logger.setLevel(before)
        raise
    else:
        logger.setLevel(before)


__all__ = ["DaskExecutor", "connect", "dask_map"]
