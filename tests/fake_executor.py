"""A fake executor for pipeline tests: no FMU, no worker process.

It serves every section of every job from a run bag's archived simulated signals (the
Parquet files railval wrote for that run: float64, bit for bit what the FMU gave), in
an order of its own (the jobs interleaved, the sections of each backwards), with a
factor per job applied to every output (to tell the jobs' results apart, as variants'
are), chosen sections failed and chosen ones never yielded (a faulty executor).
"""

from __future__ import annotations

import json
from collections.abc import Generator, Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from railval.execution import Job, SectionOutcome
from railval.simulation import SectionRun


def archived_runs(bag: Path, rate_hz: float) -> dict[str, SectionRun]:
    """The sections' runs as the bag archived them."""
    folder = bag / "data" / "outputs" / "simulated"
    units = json.loads((folder / "units.json").read_text())
    runs = {}
    for path in sorted(folder.glob("*.parquet")):
        frame = pd.read_parquet(path)
        runs[path.stem] = SectionRun(
            section=path.stem,
            time=frame.index.to_numpy(dtype=float),
            rate_hz=rate_hz,
            outputs={c: frame[c].to_numpy(dtype=float) for c in frame.columns},
            wall_s=0.0,
            engine="fake",
            units={c: units.get(c, "") for c in frame.columns},
        )
    return runs


class FakeExecutor:
    """Yields archived runs (see the module), recording the jobs it was given."""

    name = "fake"
    workers = 1

    def __init__(
        self,
        runs: Mapping[str, SectionRun],
        factors: Sequence[float] = (),
        failing: Mapping[tuple[int, str], str] | None = None,
        dropped: frozenset[tuple[int, str]] = frozenset(),
    ) -> None:
        self.runs = runs
        self.factors = factors
        self.failing = dict(failing or {})
        self.dropped = dropped  # (job, section) never yielded: a faulty executor
        self.calls: list[list[Job]] = []

    def scaled(self, job: int, section: str) -> SectionRun:
        """Section ``section``'s run as job ``job`` gets it."""
        run = self.runs[section]
        k = self.factors[job] if job < len(self.factors) else 1.0
        if k == 1.0:
            return run
        return SectionRun(
            section=run.section,
            time=run.time,
            rate_hz=run.rate_hz,
            outputs={n: np.asarray(x) * k for n, x in run.outputs.items()},
            wall_s=0.0,
            engine=run.engine,
            units=dict(run.units),
        )

    def run(
        self, fmu_path: Path, jobs: Sequence[Job]
    ) -> Generator[tuple[int, SectionOutcome], None, None]:
        self.calls.append(list(jobs))
        queues = [[s.id for s in reversed(job.sections)] for job in jobs]
        while any(queues):
            for j, queue in enumerate(queues):
                if not queue:
                    continue
                sid = queue.pop(0)
                if (j, sid) in self.dropped:
                    continue
                if (j, sid) in self.failing:
                    reason = f"section {sid}: {self.failing[(j, sid)]}"
                    yield j, SectionOutcome(sid, failure="simulation", reason=reason)
                else:
                    yield j, SectionOutcome(sid, self.scaled(j, sid))
