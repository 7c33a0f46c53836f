"""The pipeline of ``railval run``: check -> execute -> characteristic values -> score.

1. :func:`load_and_check`: the case converted once (:mod:`railval.case`), the FMU
   prepared (:mod:`railval.simulation`), every problem of data and mapping collected;
2. execute: each section through the FMU on an executor (:mod:`railval.execution`),
   one outcome per section;
3. characteristic values of simulated and measured signals, the same EN 14363 chain
   (:mod:`railval.characteristic`), each section's as soon as its simulation arrives
   (while the executor's workers simulate the others);
4. Method 2 (:mod:`railval.method2`) and the verdict's robustness to the choice of
   sections (:mod:`railval.robustness`);
5. the :class:`RunResult`; :mod:`railval.evidence` archives it.
"""

from __future__ import annotations

import contextlib
import json
import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from railval.case import Case, CaseCheck, CaseError, check_case, load_case, read_measured
from railval.characteristic import SectionTraces, SectionValues, assemble, section_values
from railval.display import section_display
from railval.errors import InputError, SimulationError
from railval.execution import (
    Executor,
    Job,
    SectionLog,
    SectionOutcome,
    make_executor,
    section_log,
)
from railval.method2 import Method2Result, score
from railval.record import RunSettings
from railval.simulation import SectionRun, prepare_fmu

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Timings:
    """Wall-clock durations of a run's stages. [s]"""

    # the executor's stage, with the processing of the sections that arrived meanwhile
    simulation_s: float = 0.0
    # every section's processing, most of it while others were simulated
    processing_s: float = 0.0
    scoring_s: float = 0.0
    robustness_s: float = 0.0
    # the sections' FMU wall times, summed over the workers
    fmu_wall_s: float = 0.0

    def as_dict(self) -> dict[str, float]:
        """Plain values for the run record (``timings_s``)."""
        return asdict(self)

    @property
    def stages_s(self) -> float:
        """The four stages' durations summed (processing partly overlaps the simulation,
        so at least the run's wall time from the first section to the score)."""
        return self.simulation_s + self.processing_s + self.scoring_s + self.robustness_s


@dataclass(frozen=True)
class RunResult:
    """Everything one run produced (frozen: the bag archives it as it is)."""

    case: Case
    characteristic: pd.DataFrame
    method2: Method2Result
    simulated: dict[str, pd.DataFrame]
    warnings: tuple[str, ...] = ()
    timings: Timings = field(default_factory=Timings)
    engine_used: str = ""
    robustness: tuple[Any, ...] = ()  # railval.robustness.Setting
    units: dict[str, str] = field(default_factory=dict)  # FMU output -> declared unit
    fmu_path: Path | None = None
    settings: RunSettings = field(default_factory=RunSettings)
    failed_sections: dict[str, str] = field(default_factory=dict)  # id -> reason
    executor: str = ""
    # the executor's number of worker processes (1 for the serial executor)
    workers: int = 1
    # how the executor started its worker processes (fork, spawn, forkserver; "" where
    # it did not decide: serial, an existing Dask cluster's workers)
    start_method: str = ""
    # section id -> the report's plot data (railval.display), built while processing a
    # saved run (settings.save); empty otherwise
    display: dict[str, dict[str, Any]] = field(default_factory=dict)
    # section id -> what the section's run said (FMU log, process output, failure)
    section_logs: dict[str, SectionLog] = field(default_factory=dict)
    # what the FMU's engine integrated with, as run: one entry per distinct setting, with
    # the sections that ran with it (railval.simulation.SectionRun.solver)
    solver: tuple[dict[str, Any], ...] = ()


def fmu_description(fmu_path: Path) -> Any:
    """The FMU's declarations (:class:`railval.fmu.FmuDescription`)."""
    from railval.fmu import FmuPackage

    with FmuPackage(fmu_path) as package:
        return package.description


def load_and_check(folder: Path) -> tuple[Case, Path, CaseCheck]:
    """Read the case, prepare its FMU, check data files and mapping.

    Raises
    ------
    CaseError
        Every problem at once; exactly what ``railval case check`` reports.
    """
    case = load_case(folder)
    fmu_path = prepare_fmu(case)
    check = check_case(case, fmu_description(fmu_path))
    if check.problems:
        raise CaseError(f"{len(check.problems)} problem(s)", path=folder, problems=check.problems)
    return case, fmu_path, check


def settle(
    case: Case, outcomes: dict[str, SectionOutcome]
) -> tuple[dict[str, SectionRun], dict[str, str], dict[str, SectionLog]]:
    """A case's runs, the reason of each section that failed and every section's log
    (:class:`~railval.execution.SectionLog`), from its sections' outcomes.

    A run goes on past failed sections (their reasons become findings of the verdict,
    which is then ``incomplete``), but not when no section could run at all.

    Raises
    ------
    InputError
        No section ran and every failure was an input problem (e.g. an FMU that refuses
        a start value); one message when they all had the same reason.
    SimulationError
        No section ran (all failures listed).
    """
    failures = [o for o in outcomes.values() if not o.ok]
    for o in failures:
        if o.failure == "unexpected" and o.error is not None:
            raise o.error
    runs = {sid: o.run for sid, o in outcomes.items() if o.run is not None}
    if failures and not runs:
        lines = [o.cause for o in sorted(failures, key=lambda o: o.section)]
        if all(o.failure == "input" for o in failures) and failures[0].error is not None:
            if len({o.reason for o in failures}) == 1:
                raise failures[0].error
            raise InputError(f"{len(failures)} section(s) could not run", problems=lines)
        if len({o.reason for o in failures}) == 1 and failures[0].error is not None:
            raise failures[0].error  # the same failure in every section: say it once
        raise SimulationError(
            f"none of the {len(case.sections)} sections could be simulated:\n"
            + "\n".join(f"  - {line}" for line in lines)
        )
    logs = {s.id: section_log(outcomes[s.id]) for s in case.sections if s.id in outcomes}
    return runs, {o.section: o.cause for o in failures}, logs


def log_summary(logs: dict[str, SectionLog], saved: bool) -> list[str]:
    """The run's warnings about its sections' logs: how many FMU log warnings and errors
    in how many sections, and where the FMU's process wrote to stdout/stderr (one line
    each, none when there is nothing)."""
    lines = []
    where = (
        "each section's log is kept in the run folder (outputs/logs/)"
        if saved
        else "not kept: --no-save"
    )
    warned = [g for g in logs.values() if g.warnings]
    erred = [g for g in logs.values() if g.errors]
    counted = [
        f"{sum(getattr(g, kind) for g in group):,} {kind[:-1]}(s) in {len(group)}"
        for kind, group in (("warnings", warned), ("errors", erred))
        if group
    ]
    if counted:
        lines.append(f"FMU log: {' and '.join(counted)} of the {len(logs)} sections; {where}")
    spoke = sorted(sid for sid, g in logs.items() if g.output)
    if spoke:
        shown = ", ".join(spoke[:5]) + (f" and {len(spoke) - 5} more" if len(spoke) > 5 else "")
        lines.append(
            f"FMU output: the FMU's process wrote to stdout/stderr in {len(spoke)} section(s) "
            f"({shown}); {where}"
        )
    return lines


def run_case(
    case: Case,
    fmu_path: Path,
    settings: RunSettings | None = None,
    progress: Callable[[str], None] | None = None,
    *,
    executor: Executor | None = None,
    check: CaseCheck | None = None,
) -> RunResult:
    """Simulate, process and score a checked case (see :func:`load_and_check`)."""
    tell = None if progress is None else (lambda _job, section: progress(section))
    return run_cases([case], fmu_path, settings, tell, executor=executor, checks=[check])[0]


def run_cases(
    cases: Sequence[Case],
    fmu_path: Path,
    settings: RunSettings | None = None,
    progress: Callable[[int, str], None] | None = None,
    *,
    executor: Executor | None = None,
    checks: Sequence[CaseCheck | None] | None = None,
    on_result: Callable[[int, RunResult], RunResult] | None = None,
) -> list[RunResult]:
    """Simulate, process and score checked cases that share an FMU and its options (a
    sweep's variants: the case with other start values), every case's sections on one
    executor at once; each case's result equals its own :func:`run_case`.

    ``progress(i, section)`` as each section of case ``i`` arrives; ``on_result(i,
    result)`` as soon as case ``i``'s last section is processed (while the workers go
    on with the others' sections), returning what to keep of it (a sweep archives the
    result and keeps it without its signals). ``checks``: each case's
    :class:`~railval.case.CaseCheck`, whose warnings the result keeps.

    Raises
    ------
    InputError, SimulationError
        As :func:`settle`, for the first case none of whose sections ran.
    """
    settings = settings or RunSettings()
    executor = executor or make_executor(settings, sum(len(c.sections) for c in cases))
    runs = [_CaseRun(case, settings) for case in cases]
    results: list[RunResult | None] = [None] * len(cases)
    began = time.perf_counter()

    def finish(i: int) -> None:
        check = checks[i] if checks is not None else None
        result = runs[i].result(fmu_path, executor, began, check)
        results[i] = on_result(i, result) if on_result is not None else result
        runs[i] = _CaseRun(cases[i], settings)  # its signals no longer held here

    jobs = [Job(case, case.sections) for case in cases]
    # closing: an interruption here stops the executor's workers at once
    with contextlib.closing(executor.run(fmu_path, jobs)) as stream:
        for i, outcome in stream:
            if results[i] is not None:
                continue  # a second outcome of a finished case's section: not counted
            runs[i].take(outcome)
            if progress:
                progress(i, outcome.section)
            if len(runs[i].outcomes) == len(cases[i].sections):
                finish(i)
    for i, case in enumerate(cases):
        if results[i] is None:
            # the executor ended without some of the case's sections: each failed, named,
            # never left out without a word
            for s in case.sections:
                if s.id not in runs[i].outcomes:
                    reason = f"section {s.id}: the executor ended without its outcome"
                    runs[i].take(SectionOutcome(s.id, failure="worker", reason=reason))
            finish(i)
    return [r for r in results if r is not None]


class _CaseRun:
    """One case's sections as they arrive: each processed at once (in railval's process,
    while the workers simulate the next), then scored as a whole (:meth:`result`)."""

    def __init__(self, case: Case, settings: RunSettings) -> None:
        self.case = case
        self.settings = settings
        self.sections = {s.id: s for s in case.sections}
        self.outcomes: dict[str, SectionOutcome] = {}
        self.values: dict[str, SectionValues] = {}
        self.display: dict[str, dict[str, Any]] = {}
        self.processing_s = 0.0

    def take(self, outcome: SectionOutcome) -> None:
        """Keep a section's outcome and process its run (a processing error, e.g. a
        measured file's problem, stops the run)."""
        self.outcomes[outcome.section] = outcome
        run = outcome.run
        if run is None:
            return
        began = time.perf_counter()
        section = self.sections[run.section]
        # the report's plot data only where a report will be written (a saved run)
        traces = SectionTraces() if self.settings.save else None
        self.values[run.section] = section_values(
            self.case, section, run, read_measured(self.case, section), traces
        )
        if traces is not None:
            self.display[run.section] = section_display(traces)
        self.processing_s += time.perf_counter() - began

    def result(
        self, fmu_path: Path, executor: Executor, began: float, check: CaseCheck | None
    ) -> RunResult:
        """Score the case once every section has arrived (``began``: when the executor
        started)."""
        case, settings = self.case, self.settings
        simulated_at = time.perf_counter()
        runs, failed, logs = settle(case, self.outcomes)
        table, messages = assemble(case, self.values)
        processed_at = time.perf_counter()
        result = score(table, case.profile, failed)
        scored_at = time.perf_counter()
        # with sections missing, every selection would be incomplete: no robustness line
        robust = verdict_robustness(table, case.profile, settings) if not failed else []
        robust_at = time.perf_counter()
        simulated = {
            sid: pd.DataFrame(r.outputs, index=pd.Index(r.time, name="time"))
            for sid, r in runs.items()
        }
        units: dict[str, str] = {}
        for r in runs.values():
            units.update(r.units)
        fmu_messages = [w for s in case.sections if s.id in runs for w in runs[s.id].warnings]
        check_messages = check.warnings if check is not None else []
        messages = list(
            dict.fromkeys(
                [*fmu_messages, *log_summary(logs, settings.save), *check_messages, *messages]
            )
        )
        return RunResult(
            case,
            table,
            result,
            simulated,
            tuple(messages),
            Timings(
                simulation_s=simulated_at - began,
                processing_s=self.processing_s + processed_at - simulated_at,
                scoring_s=scored_at - processed_at,
                robustness_s=robust_at - scored_at,
                fmu_wall_s=sum(r.wall_s for r in runs.values()),
            ),
            engine_used=", ".join(sorted({r.engine for r in runs.values()})),
            robustness=tuple(robust),
            units=units,
            fmu_path=fmu_path,
            settings=settings,
            failed_sections=failed,
            executor=executor.name,
            workers=int(getattr(executor, "workers", 1)),
            start_method=getattr(executor, "start_method", ""),
            display=self.display,
            section_logs=logs,
            solver=solver_groups([runs[s.id] for s in case.sections if s.id in runs]),
        )


def solver_groups(runs: list[SectionRun]) -> tuple[dict[str, Any], ...]:
    """The sections' solver settings as run, one entry per distinct setting with the
    sections (in ``runs``' order) that ran with it; numbers to 12 significant digits
    (a largest step of 0.004999999999999005 s, the input samples' spacing as summed, is
    0.005 s: sections then differ by their settings, not by rounding)."""
    groups: dict[str, dict[str, Any]] = {}
    for run in runs:
        settings = _rounded(dict(run.solver))
        key = json.dumps(settings, sort_keys=True, default=str)
        groups.setdefault(key, {**settings, "sections": []})["sections"].append(run.section)
    return tuple(groups.values())


def _rounded(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, float) and math.isfinite(value):
        return float(f"{value:.12g}")
    return value


def verdict_robustness(
    table: pd.DataFrame, profile: Any, settings: RunSettings | None = None
) -> list[Any]:
    """How robust the verdict is to the choice of sections: the share of balanced
    selections that validate, 3 per zone (Method 2's minimum), and, when the zones have
    unequal counts, also the smallest zone's count per zone; exact up to
    ``settings.robustness_samples`` combinations, else sampled. Empty when the values
    cannot be used (the verdict is then incomplete anyway)."""
    from railval.robustness import balanced_setting, build_pool, run_setting

    settings = settings or RunSettings()
    try:
        pool = build_pool(table, profile)
    except InputError:
        return []
    smallest = min(pool.sizes, default=0)
    if smallest == 0:
        return []
    choices = [balanced_setting(pool)]
    if len(set(pool.sizes)) > 1 and smallest != next(iter(choices[0].values())):
        choices.append(balanced_setting(pool, smallest))
    return [
        run_setting(
            pool,
            setting,
            samples=settings.robustness_samples,
            seed=settings.robustness_seed,
            exact_limit=settings.robustness_samples,
            box=False,
        )
        for setting in choices
    ]
