"""Executors give the same results; the Dask executor isolates faults like the local one."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from case_helpers import FAULTY_SECTIONS, make_faulty_case, outputs, record_of
from railval.cli import app
from railval.pipeline import load_and_check, run_case

runner = CliRunner()


@pytest.mark.slow
def test_dask_local_cluster_gives_the_serial_values(
    cases: dict[str, Path], dask_available: None
) -> None:
    """The nominal coach case on a 2-worker LocalCluster: characteristic values identical
    (bit for bit) to a serial run in this process."""
    from railval.execution.dask import DaskExecutor
    from railval.execution.serial import SerialExecutor

    case, fmu, _ = load_and_check(cases["nominal"])
    serial = run_case(case, fmu, executor=SerialExecutor())
    dask = run_case(case, fmu, executor=DaskExecutor(local_workers=2))
    assert dask.executor == "dask" and serial.executor == "serial"
    assert dask.workers == 2 and serial.workers == 1
    assert not dask.failed_sections
    pd.testing.assert_frame_equal(dask.characteristic, serial.characteristic, check_exact=True)


@pytest.mark.slow
def test_faults_are_isolated_on_dask_too(
    tmp_path: Path, faulty_fmu: Path, dask_available: None
) -> None:
    """`railval run --dask-local 2` on the faulty case: the crash, the hang, the FMI error
    and the NaN each fail their section only, in the Dask workers' isolated children."""
    folder = make_faulty_case(tmp_path / "faulty", fmu=faulty_fmu)
    result = runner.invoke(
        app,
        ["run", str(folder), "--dask-local", "2", "--section-timeout", "3"],
        env={"COLUMNS": "300"},
    )
    assert result.exit_code == 3, result.output
    for sid, cause in {
        "Z1S02": "the worker process died with signal 11 (SIGSEGV)",
        "Z2S02": "no result within its timeout of 3 s",
        "Z3S02": "FMI call failed, in fmi2DoStep",
        "Z4S02": "non-finite output, variable 'y1'",
    }.items():
        assert f"section {sid} could not be simulated: {cause}" in result.output, sid
    (run,) = list((folder / "runs").iterdir())
    record = record_of(run)
    assert record["executor"] == "dask" and record["settings"]["dask_local"] == 2
    assert record["workers"] == 2
    assert set(record["failed_sections"]) == set(FAULTY_SECTIONS)
    values = pd.read_parquet(outputs(run) / "characteristic_values.parquet")
    assert len(set(values["section"])) == 8


def test_scheduler_and_local_cluster_together_is_a_usage_error(
    cases: dict[str, Path], tmp_path: Path
) -> None:
    both = ["--dask-local", "2", "--scheduler", "tcp://x:1"]
    result = runner.invoke(app, ["run", str(cases["nominal"]), *both])
    assert result.exit_code == 2
    assert "give --scheduler or --dask-local, not both" in result.output
    # the robustness study names the two options the same way, before reading any run
    result = runner.invoke(app, ["robustness", str(tmp_path / "no-such-run"), *both])
    assert result.exit_code == 2
    assert "give --scheduler or --dask-local, not both" in result.output


@pytest.mark.slow
def test_robustness_settings_on_dask_equal_the_local_study(dask_available: None) -> None:
    """The seeds' study split over a 2-worker LocalCluster, one setting per task: the
    same shares, intervals and box statistics as in this process (the combinations
    depend on the seed only)."""
    from railval.execution.dask import dask_map
    from railval.robustness import study
    from test_robustness import PROFILE, pool_table

    table = pool_table({1: 6, 2: 6, 3: 6, 4: 6}, seed=5, spread=0.8)
    settings = [{1: k, 2: k, 3: k, 4: k} for k in (3, 4, 5)] + [{1: 5, 2: 3, 3: 3, 4: 3}]
    options = dict(samples=20_000, seed=11, exact_limit=100_000)
    here = study(table, PROFILE, settings, name="pool", **options)  # type: ignore[arg-type]
    with dask_map(local_workers=2) as mapper:
        there = study(table, PROFILE, settings, name="pool", mapper=mapper, **options)  # type: ignore[arg-type]
    assert there.to_dict() == here.to_dict()
    assert {s.exact for s in here.settings} == {True, False}  # both kinds compared


@pytest.mark.parametrize(("count", "workers"), [(100, 2), (16, 2), (65, 2), (1000, 4), (3, 8)])
def test_dask_batches_cover_every_section_and_end_one_by_one(count: int, workers: int) -> None:
    """Every section in exactly one task, at most 4 a task, and (with batches at all) the
    last four per worker one a task: no worker left running a batch at the end."""
    from railval.execution.dask import batches

    sizes = batches(count, workers)
    assert sum(sizes) == count and all(1 <= size <= 4 for size in sizes)
    assert len(sizes) >= min(count, 16 * workers)
    assert sizes[-min(count, 4 * workers) :] == [1] * min(count, 4 * workers)


@pytest.mark.slow
def test_dask_local_run_logs_as_verbose_as_railval(
    tmp_path: Path, faulty_fmu: Path, dask_available: None
) -> None:
    """`railval run --dask-local 2` prints none of Dask's INFO records (some 60 lines of
    cluster start-up and shut-down before); with -v they are there, as asked."""
    folder = make_faulty_case(tmp_path / "healthy", faults={}, fmu=faulty_fmu)
    printed = {}
    for verbose in ([], ["-v"]):
        command = [sys.executable, "-m", "railval.cli", *verbose, "run", str(folder)]
        done = subprocess.run(
            [*command, "--dask-local", "2", "--no-save"],
            capture_output=True,
            text=True,
            timeout=300,
            check=False,
        )
        # 2 of the 12 quantities mapped: not validated, exit 1 (as with the local pool)
        assert done.returncode == 1, done.stdout + done.stderr
        printed[bool(verbose)] = done.stdout + done.stderr
    assert "distributed" not in printed[False], printed[False]
    assert "INFO distributed.scheduler" in printed[True]


@pytest.mark.slow  # starts Dask LocalClusters: about 3 s
@pytest.mark.parametrize("dispatch_only", [True, False])
def test_local_cluster_listens_on_this_machine_only(
    dispatch_only: bool, dask_available: None
) -> None:
    """railval's LocalCluster opens no dashboard, and the HTTP servers Dask starts anyway
    (health, metrics, info pages) listen on the loopback interface only, never on the
    machine's network address (before: the scheduler's on 0.0.0.0:8787)."""
    import psutil

    from railval.execution.dask import connect

    with connect(None, 2, dispatch_only=dispatch_only):
        processes = [psutil.Process(), *psutil.Process().children(recursive=True)]
        listening = [
            c.laddr
            for p in processes
            for c in p.net_connections(kind="inet")
            if c.status == psutil.CONN_LISTEN
        ]
    assert listening
    assert all(address.ip in ("127.0.0.1", "::1") for address in listening), listening


@pytest.mark.slow  # waits for a scheduler file that never comes: about 1 s
def test_a_scheduler_file_is_refused_with_the_other_cluster_options_or_when_it_is_none(
    cases: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """--scheduler-file alone or not at all; a file that is not Dask's, or none within
    the wait: exit 2 naming the file (the wait shortened here)."""
    import railval.execution.dask as dask_executor

    monkeypatch.setattr(dask_executor, "SCHEDULER_FILE_WAIT_S", 0.3)
    nominal = str(cases["nominal"])
    for other in (["--scheduler", "tcp://x:1"], ["--dask-local", "2"]):
        result = runner.invoke(app, ["run", nominal, "--scheduler-file", "f.json", *other])
        assert result.exit_code == 2
        assert "give --scheduler-file alone, not with --scheduler or --dask-local" in result.output
    missing = tmp_path / "missing.json"
    result = runner.invoke(app, ["run", nominal, "--scheduler-file", str(missing)])
    assert result.exit_code == 2
    assert f"{missing}: no Dask scheduler file appeared within 0.3 s" in " ".join(
        result.output.split()
    )
    for text in ("{not json", '{"id": "Scheduler-1"}', '["tcp://x:1"]'):
        bad = tmp_path / "bad.json"
        bad.write_text(text)
        result = runner.invoke(app, ["robustness", str(tmp_path), "--scheduler-file", str(bad)])
        assert result.exit_code == 2, result.output
        assert "not a Dask scheduler file" in result.output
        assert "Traceback" not in result.output


@pytest.mark.slow
def test_a_run_and_a_study_on_a_cluster_named_by_its_scheduler_file(
    cases: dict[str, Path], tmp_path: Path, dask_available: None
) -> None:
    """A scheduler and a worker started with Dask's own command line, handing over by
    --scheduler-file (as SLURM and dask-mpi set-ups do): `railval run --scheduler-file`
    gives the characteristic values of a serial run bit for bit and records the
    scheduler's address; `railval robustness --scheduler-file` gives the local study's
    JSON."""
    import json
    import os
    import shutil

    from railval.execution.serial import SerialExecutor

    address_file = tmp_path / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}

    def dask_cli(program: str, *args: str) -> subprocess.Popen[bytes]:
        command = [sys.executable, "-m", f"distributed.cli.{program}", *args]
        command += ["--scheduler-file", str(address_file), "--no-dashboard"]
        return subprocess.Popen(
            command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )

    folder = tmp_path / "case"
    shutil.copytree(cases["nominal"], folder, ignore=shutil.ignore_patterns("runs"))
    cluster = [dask_cli("dask_scheduler", "--host", "127.0.0.1", "--port", "0")]
    try:
        cluster.append(dask_cli("dask_worker", "--nworkers", "2", "--nthreads", "1"))
        result = runner.invoke(
            app, ["run", str(folder), "--scheduler-file", str(address_file)], env={"COLUMNS": "200"}
        )
        assert result.exit_code == 0, result.output
        address = json.loads(address_file.read_text())["address"]
        (run,) = list((folder / "runs").iterdir())
        record = record_of(run)
        assert record["executor"] == "dask"
        assert record["settings"]["scheduler"] == address
        values = pd.read_parquet(outputs(run) / "characteristic_values.parquet")
        case, fmu, _ = load_and_check(folder)
        serial = run_case(case, fmu, executor=SerialExecutor())
        pd.testing.assert_frame_equal(
            values.reset_index(drop=True)[serial.characteristic.columns],
            serial.characteristic.reset_index(drop=True),
            check_exact=True,
            check_dtype=False,
        )
        studies = {}
        for name, options in (("dask", ["--scheduler-file", str(address_file)]), ("local", [])):
            out = tmp_path / f"{name}.json"
            study = runner.invoke(
                app, ["robustness", str(run), "--per-zone", "2", "--json", str(out), *options]
            )
            assert study.exit_code == 0, study.output
            studies[name] = json.loads(out.read_text())
        assert studies["dask"] == studies["local"]
    finally:
        for process in reversed(cluster):
            process.terminate()
        for process in cluster:
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                process.kill()


@pytest.mark.slow
def test_spawned_workers_give_the_forked_values(
    cases: dict[str, Path], tmp_path: Path, dask_available: None
) -> None:
    """RAILVAL_START_METHOD=spawn (the default on Windows and macOS): `railval run` on the
    local pool (2 workers) and on a 2-worker LocalCluster starts its workers and their
    isolated children by spawning, records so, and gives the characteristic values of the
    default forked run bit for bit; the robustness study on a LocalCluster of spawned
    processes gives the local study's JSON; a method the platform lacks is refused before
    any section runs (exit 2, no run folder)."""
    import json
    import os
    import shutil

    folder = tmp_path / "case"
    shutil.copytree(cases["nominal"], folder, ignore=shutil.ignore_patterns("runs"))
    values = {}
    for method, executor in (
        ("", ["--workers", "2"]),
        ("spawn", ["--workers", "2"]),
        ("spawn", ["--dask-local", "2"]),
    ):
        env = {k: v for k, v in os.environ.items() if k != "RAILVAL_START_METHOD"}
        if method:
            env["RAILVAL_START_METHOD"] = method
        before = set((folder / "runs").glob("*")) if (folder / "runs").exists() else set()
        done = subprocess.run(
            [sys.executable, "-m", "railval.cli", "run", str(folder), *executor],
            env={**env, "COLUMNS": "200"},
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert done.returncode == 0, done.stdout + done.stderr
        (run,) = set((folder / "runs").glob("*")) - before
        record = record_of(run)
        assert record["start_method"] == (method or "fork"), record["start_method"]
        values[method, executor[0]] = pd.read_parquet(
            outputs(run) / "characteristic_values.parquet"
        )
    reference = values["", "--workers"]
    for key, table in values.items():
        pd.testing.assert_frame_equal(table, reference, check_exact=True, obj=str(key))
    # the robustness study on a LocalCluster of spawned worker processes: the local study
    studies = {}
    for method, options in (("spawn", ["--dask-local", "2"]), ("", [])):
        env = {k: v for k, v in os.environ.items() if k != "RAILVAL_START_METHOD"}
        if method:
            env["RAILVAL_START_METHOD"] = method
        out = tmp_path / f"study-{method or 'local'}.json"
        study = [sys.executable, "-m", "railval.cli", "robustness", str(run), "--per-zone", "2,3"]
        done = subprocess.run(
            [*study, "--json", str(out), *options],
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert done.returncode == 0, done.stdout + done.stderr
        studies[method] = json.loads(out.read_text())
    assert studies["spawn"] == studies[""]
    runs_before = set((folder / "runs").glob("*"))
    refused = subprocess.run(
        [sys.executable, "-m", "railval.cli", "run", str(folder)],
        env={**os.environ, "RAILVAL_START_METHOD": "threads"},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert refused.returncode == 2
    assert "RAILVAL_START_METHOD='threads': this platform offers" in refused.stdout + refused.stderr
    assert set((folder / "runs").glob("*")) == runs_before
