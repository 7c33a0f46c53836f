"""The pipeline with several jobs on one executor (a sweep's variants), against each job
run alone, on a fake executor (tests/fake_executor.py) that serves the session's nominal
run's archived signals: no FMU, so these test the pipeline's routing, processing,
failure handling and scoring by themselves."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pandas as pd
import pytest

from conftest import SharedRun
from fake_executor import FakeExecutor, archived_runs
from railval.pipeline import load_and_check, run_case, run_cases


@pytest.fixture(scope="module")
def checked(nominal_run: SharedRun):  # type: ignore[no-untyped-def]
    case, fmu, check = load_and_check(nominal_run.folder)
    return case, fmu, check, archived_runs(nominal_run.run, case.output_rate_hz)


def test_the_archived_signals_give_the_run_s_values(nominal_run: SharedRun, checked: tuple) -> None:  # type: ignore[type-arg]
    """The fake executor's sections, processed and scored: the characteristic values of
    the run that archived them, bit for bit (the processing sees only the signals)."""
    case, fmu, check, runs = checked
    result = run_case(case, fmu, executor=FakeExecutor(runs), check=check)
    pd.testing.assert_frame_equal(result.characteristic, nominal_run.values, check_exact=True)
    assert result.executor == "fake"


def test_each_job_s_result_equals_its_own_run_whatever_the_order_of_arrival(
    checked: tuple,
) -> None:  # type: ignore[type-arg]
    """Three jobs with their outputs scaled by 1, 1.1 and 0.9, their sections arriving
    interleaved: each job's characteristic values, Method 2 and robustness equal the
    job's own run (one job, the same scaling) bit for bit, and the scaled jobs differ
    from the unscaled one (a mix-up of jobs would show); one call with all three jobs;
    ``on_result`` once per job, with its index, each with that job's result."""
    case, fmu, check, runs = checked
    factors = [1.0, 1.1, 0.9]
    cases = [
        dataclasses.replace(case, start_values={**case.start_values, "mu_tread": 0.3 + 0.05 * i})
        for i in range(3)
    ]
    fake = FakeExecutor(runs, factors)
    told: list[tuple[int, float]] = []

    def on_result(i: int, result):  # type: ignore[no-untyped-def]
        told.append((i, result.case.start_values["mu_tread"]))
        return result

    together = run_cases(cases, fmu, executor=fake, checks=[check] * 3, on_result=on_result)
    assert len(fake.calls) == 1 and len(fake.calls[0]) == 3
    assert [len(job.sections) for job in fake.calls[0]] == [len(case.sections)] * 3
    assert sorted(told) == [(i, 0.3 + 0.05 * i) for i in range(3)]
    for i, got in enumerate(together):
        alone = run_case(cases[i], fmu, executor=FakeExecutor(runs, [factors[i]]), check=check)
        pd.testing.assert_frame_equal(got.characteristic, alone.characteristic, check_exact=True)
        assert got.method2.to_dict() == alone.method2.to_dict()
        assert [r.share for r in got.robustness] == [r.share for r in alone.robustness]
        assert got.case.start_values == cases[i].start_values
    base = together[0].characteristic["simulated"]
    for got in together[1:]:
        assert not got.characteristic["simulated"].equals(base)


def test_a_failed_section_costs_its_job_only(checked: tuple) -> None:  # type: ignore[type-arg]
    """Section failed in the second of two jobs: that job's verdict is incomplete and
    names the section; the first job is complete and equals its own run."""
    case, fmu, check, runs = checked
    lost = case.sections[4].id
    fake = FakeExecutor(runs, failing={(1, lost): "the FMU failed (fake)"})
    first, second = run_cases([case, case], fmu, executor=fake, checks=[check, check])
    assert second.failed_sections == {lost: "the FMU failed (fake)"}
    assert second.method2.verdict == "incomplete"
    assert first.failed_sections == {}
    alone = run_case(case, fmu, executor=FakeExecutor(runs), check=check)
    pd.testing.assert_frame_equal(first.characteristic, alone.characteristic, check_exact=True)
    assert first.method2.verdict == alone.method2.verdict != "incomplete"


def test_a_section_the_executor_never_delivers_is_failed_and_named(checked: tuple) -> None:  # type: ignore[type-arg]
    """An executor that ends without one section of the second job (a fault of the
    executor): both results come back, the second incomplete naming that section, never
    scored as if the section did not exist; the first equals its own run."""
    case, fmu, check, runs = checked
    lost = case.sections[2].id
    fake = FakeExecutor(runs, dropped=frozenset({(1, lost)}))
    first, second = run_cases([case, case], fmu, executor=fake, checks=[check, check])
    assert second.failed_sections == {lost: "the executor ended without its outcome"}
    assert second.method2.verdict == "incomplete"
    alone = run_case(case, fmu, executor=FakeExecutor(runs), check=check)
    pd.testing.assert_frame_equal(first.characteristic, alone.characteristic, check_exact=True)


def test_a_job_none_of_whose_sections_ran_stops_the_runs(checked: tuple) -> None:  # type: ignore[type-arg]
    """Every section of one job failed: the error a plain run gives (SimulationError
    naming them), not a result."""
    from railval.errors import SimulationError

    case, fmu, _, runs = checked
    failing = {(1, s.id): f"broken {k}" for k, s in enumerate(case.sections)}
    with pytest.raises(SimulationError, match="none of the"):
        run_cases([case, case], fmu, executor=FakeExecutor(runs, failing=failing))


def test_fmu_options_must_agree(checked: tuple, tmp_path: Path) -> None:  # type: ignore[type-arg]
    """Jobs on one executor share one FMU per worker: different FMU options are a
    programming error, refused before anything runs."""
    from railval.execution import Job, shared_options

    case = checked[0]
    other = dataclasses.replace(case, engine="fmpy" if case.engine != "fmpy" else "native")
    with pytest.raises(ValueError, match="different FMU options"):
        shared_options([Job(case, case.sections), Job(other, other.sections)])
    with pytest.raises(ValueError, match="at least one job"):
        shared_options([])
