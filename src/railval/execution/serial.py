"""The serial executor: every section in this process, one FMU opened once."""

from __future__ import annotations

from collections.abc import Generator, Sequence
from pathlib import Path

from railval.errors import RailvalError
from railval.execution import Job, SectionOutcome, every_section_failed, failed, shared_options
from railval.simulation import simulate_section


class SerialExecutor:
    """Runs the sections one after the other in the calling process.

    A failing section (an FMU error, non-finite outputs) becomes its outcome and the
    next section runs; an FMU that cannot be opened fails every section with the same
    reason. A crash of the FMU's native code takes this process down with it: use the
    process-pool executor to isolate it.
    """

    name = "serial"
    workers = 1

    def run(
        self, fmu_path: Path, jobs: Sequence[Job]
    ) -> Generator[tuple[int, SectionOutcome], None, None]:
        """Yield one outcome per section of every job (with the job's index), in order."""
        from railval.fmu import Fmu

        try:
            fmu = Fmu(fmu_path, **shared_options(jobs))
        except RailvalError as exc:
            yield from every_section_failed(jobs, exc)
            return
        with fmu:
            for j, job in enumerate(jobs):
                for section in job.sections:
                    try:
                        run = simulate_section(job.case, section, fmu)
                    except RailvalError as exc:
                        yield j, failed(section.id, exc)
                    else:
                        yield j, SectionOutcome(section.id, run)
