"""The serial executor: every section in this process, one FMU opened once."""

from __future__ import annotations

from collections.abc import Generator, Sequence
from pathlib import Path

from railval.case import Case, Section
from railval.errors import RailvalError
from railval.execution import SectionOutcome, failed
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
        self, case: Case, fmu_path: Path, sections: Sequence[Section]
    ) -> Generator[SectionOutcome, None, None]:
        """Yield one outcome per section, in order."""
        from railval.fmu import Fmu

        try:
            fmu = Fmu(fmu_path, **case.fmu_options())
        except RailvalError as exc:
            for section in sections:
                yield failed(section.id, exc)
            return
        with fmu:
            for section in sections:
                try:
                    run = simulate_section(case, section, fmu)
                except RailvalError as exc:
                    yield failed(section.id, exc)
                else:
                    yield SectionOutcome(section.id, run)
