"""The Dask executor: sections on a Dask cluster, each isolated in a child process.

Install with ``pip install 'railval[dask]'`` (``dask[distributed]``). Either an existing
cluster (``scheduler="tcp://HOST:PORT"``) or a :class:`distributed.LocalCluster` started
for the run (``local_workers=N``).

* **The FMU travels as bytes**: the ``.fmu`` file (an unpacked folder is zipped in
  memory) is scattered once to every worker, identified by its SHA-256; no shared file
  system is needed.
* **Each Dask worker keeps its FMU**: on its first section a worker unpacks the FMU into
  its temporary directory and starts one isolated child process (the local executor's
  worker: a fresh FMU instance per section), reused for its later sections.
* **Fault isolation as locally**: the section runs in that child, so a segfault kills
  the child, not the Dask worker; a hang past the section timeout stops it; either fails
  that section alone with its reason, and the next section gets a new child.

Dask workers must be allowed to start child processes: railval's LocalCluster sets
``distributed.worker.daemon = False``; an existing cluster's workers need the same
setting (``docs/scale-out.md``).
"""

from __future__ import annotations

import atexit
import hashlib
import io
import multiprocessing
import tempfile
import uuid
import zipfile
from collections.abc import Generator, Sequence
from pathlib import Path
from typing import Any

from railval.case import Case, Section
from railval.errors import InputError
from railval.execution import SectionOutcome
from railval.execution.local import _init_worker, _outcome, _worker_task, section_timeout

_ON_WORKER: dict[str, Any] = {}  # per Dask worker process: sha256 -> (package, pool)


def _distributed() -> Any:
    try:
        import distributed
    except ImportError as exc:
        raise InputError(
            "the Dask executor needs dask[distributed]: pip install 'railval[dask]'"
        ) from exc
    return distributed


def fmu_bytes(path: Path) -> bytes:
    """The FMU as ``.fmu`` bytes (an unpacked folder zipped in memory)."""
    if path.is_file():
        return path.read_bytes()
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for file in sorted(p for p in path.rglob("*") if p.is_file()):
            archive.write(file, file.relative_to(path).as_posix())
    return buffer.getvalue()


def _runner(data: bytes, digest: str, options: dict[str, Any]) -> Any:
    """This Dask worker's isolated child for the FMU ``digest`` (started once)."""
    import pebble

    from railval.fmu import FmuPackage

    if digest not in _ON_WORKER:
        folder = Path(tempfile.mkdtemp(prefix="railval-dask-"))
        path = folder / f"{digest[:16]}.fmu"
        path.write_bytes(data)
        package = FmuPackage(path, validate=options.get("validate", True))
        # spawn, not fork: a Dask worker runs several threads
        pool = pebble.ProcessPool(
            max_workers=1,
            initializer=_init_worker,
            initargs=(str(package.root), options),
            context=multiprocessing.get_context("spawn"),
        )
        _ON_WORKER[digest] = (package, pool, folder)
        if len(_ON_WORKER) == 1:
            atexit.register(_close_all)
    return _ON_WORKER[digest][1]


def _close_all() -> None:
    import shutil

    for package, pool, folder in _ON_WORKER.values():
        pool.stop()
        pool.join(timeout=5)
        package.close()
        shutil.rmtree(folder, ignore_errors=True)
    _ON_WORKER.clear()


def _dask_task(
    case: Case, section: Section, data: bytes, digest: str, limit_s: float
) -> SectionOutcome:
    """Run on a Dask worker: one section in the worker's isolated child process."""
    try:
        pool = _runner(data, digest, case.fmu_options())
    except Exception as exc:  # the FMU cannot be opened there: that section's failure
        from railval.execution import failed

        return failed(section.id, exc)
    future = pool.schedule(_worker_task, args=(case, section), timeout=limit_s)
    return _outcome(section.id, future, limit_s)


class DaskExecutor:
    """Runs the sections on a Dask cluster.

    Parameters
    ----------
    scheduler
        Address of an existing scheduler (``tcp://HOST:PORT``).
    local_workers
        Start a LocalCluster of this many single-threaded worker processes instead.
    timeout_s
        Fixed section timeout [s]; ``None``: :func:`railval.execution.local.section_timeout`.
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

    def run(
        self, case: Case, fmu_path: Path, sections: Sequence[Section]
    ) -> Generator[SectionOutcome, None, None]:
        """Yield one outcome per section, in completion order."""
        distributed = _distributed()
        import dask

        data = fmu_bytes(fmu_path)
        digest = hashlib.sha256(data).hexdigest()
        cluster = None
        with dask.config.set({"distributed.worker.daemon": False}):
            try:
                if self.scheduler is None:
                    cluster = distributed.LocalCluster(
                        n_workers=self.workers,
                        threads_per_worker=1,
                        processes=True,
                        dashboard_address=None,
                        silence_logs=40,  # logging.ERROR
                    )
                    client = distributed.Client(cluster)
                else:
                    client = distributed.Client(self.scheduler, timeout=30)
            except OSError as exc:
                if cluster is not None:
                    cluster.close()
                raise InputError(f"cannot reach the Dask scheduler: {exc}") from exc
        try:
            if self.scheduler is not None:
                self.workers = len(client.scheduler_info().get("workers", {}))
            shared = client.scatter(data, broadcast=True)
            run_id = uuid.uuid4().hex[:8]
            futures = {
                client.submit(
                    _dask_task,
                    case,
                    s,
                    shared,
                    digest,
                    section_timeout(case, s, self.timeout_s),
                    key=f"railval-{run_id}-{s.id}",
                    pure=False,
                    retries=0,
                ): s.id
                for s in sections
            }
            for future in distributed.as_completed(futures):
                yield future.result()
        except BaseException:
            client.cancel(list(futures) if "futures" in locals() else [])
            raise
        finally:
            client.close()
            if cluster is not None:
                cluster.close()


__all__ = ["DaskExecutor", "fmu_bytes"]
