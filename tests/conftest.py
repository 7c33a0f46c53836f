"""Shared fixtures: the test FMUs, built once per session with the system C compiler.

The session runs in a temporary directory of its own (``TMPDIR`` and ``tempfile``'s
default, inherited by worker processes), so that what railval leaves in the temporary
directory is this session's alone: another process creating ``railval-*`` folders beside
it (a second test run, a user's run) can no longer fail a test.
"""

from __future__ import annotations

import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import pytest

from railval.fmu import build_fmu

_SESSION_TMP: dict[str, str] = {}


SESSION_TMP_VARIABLE = "RAILVAL_TEST_SESSION_TMP"  # the session's folder, for tests that
# check that none of a bag's files names it


def pytest_configure(config: pytest.Config) -> None:
    root = tempfile.mkdtemp(prefix="rvtest-")
    _SESSION_TMP.update(root=root, previous=os.environ.get("TMPDIR", ""))
    os.environ["TMPDIR"] = root
    os.environ[SESSION_TMP_VARIABLE] = root
    tempfile.tempdir = root


def pytest_unconfigure(config: pytest.Config) -> None:
    root = _SESSION_TMP.get("root")
    if root:
        tempfile.tempdir = None
        if _SESSION_TMP["previous"]:
            os.environ["TMPDIR"] = _SESSION_TMP["previous"]
        else:
            os.environ.pop("TMPDIR", None)
        shutil.rmtree(root, ignore_errors=True)


# -- tiers ----------------------------------------------------------------------------

# Session and module fixtures that cost a run or more: a test that uses one is slow, so
# the fast tier (``uv run pytest -m "not slow"``) does not set them up at all. The other
# slow tests carry ``@pytest.mark.slow`` themselves (0.5 s or more of their own on 2
# cores, measured in a full run's junit times).
SLOW_FIXTURES = {
    "nominal_run": "one `railval run --workers 2` of the nominal case (about 30 s)",
    "outlier_run": "a run of the nominal case with an outlier section",
    "demo_runs": "the demo case's ten sections simulated (about 6 s)",
    "win64_fmus": "three test FMUs cross-compiled for win64, run under Wine (about 20 s)",
}


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if SLOW_FIXTURES.keys() & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)


# -- hermetic tests -------------------------------------------------------------------


@pytest.fixture(autouse=True)
def _own_temporary_folder(
    tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Each test runs with a temporary directory of its own (``TMPDIR`` and
    ``tempfile``'s default, inherited by the processes it starts), inside the session's:
    what a test finds there (railval's extracted FMUs, capture files, Dask's scratch) is
    its own, whatever other tests or their leftover processes do. Session and module
    fixtures are set up before it and keep the session's folder."""
    folder = tmp_path_factory.mktemp("tmpdir")
    monkeypatch.setenv("TMPDIR", str(folder))
    monkeypatch.setattr(tempfile, "tempdir", str(folder))


@pytest.fixture(autouse=True)
def _signal_handlers_restored() -> Iterator[None]:
    """Each test leaves SIGINT and SIGTERM as it found them, and railval's record of a
    stop request empty: an in-process CLI test that ends in a stop would otherwise leave
    railval's handlers behind, and Ctrl-C would no longer stop the test session."""
    from railval.cli import common

    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    yield
    common.STOPPED.clear()
    for s, handler in saved.items():
        if signal.getsignal(s) is not handler and handler is not None:
            signal.signal(s, handler)


CALIBRATION = "s = 0\nfor i in range(3_000_000):\n    s += i * i % 7\n"
# wall time of two CALIBRATION processes side by side (best of three) on this project's
# 2-core machine when quiet: measured 0.44-0.74 s in 8 tries on 2026-12-22 (median 0.63);
# with a second CPU-bound process beside them 1.29-1.45 s
CALIBRATION_QUIET_S = 0.6


def _calibrate() -> float:
    """Wall time of two CALIBRATION processes side by side (the best of three)."""
    best = math.inf
    for _ in range(3):
        began = time.perf_counter()
        procs = [subprocess.Popen([sys.executable, "-c", CALIBRATION]) for _ in range(2)]
        for proc in procs:
            proc.wait()
        best = min(best, time.perf_counter() - began)
    return best


@pytest.fixture(scope="session")
def machine_factor() -> float:
    """How much slower than this project's quiet 2-core machine this one runs now (at
    least 1): two CPU-bound processes side by side, timed against their quiet time. A
    test's time budget is its quiet budget times this factor, so a loaded or slower
    machine does not fail a test that only ran slowly."""
    return max(1.0, _calibrate() / CALIBRATION_QUIET_S)


FMU_SOURCES = Path(__file__).parent / "fmus"
VERSIONS = ("fmi2", "fmi3")


def _build_all(out: Path, model: str) -> dict[str, Path]:
    return {
        v: build_fmu(FMU_SOURCES / f"{model}_{v}", out / f"{model}_{v}.fmu").fmu for v in VERSIONS
    }


@pytest.fixture(scope="session")
def built_fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """``{"fmi2": path, "fmi3": path}`` of the mass-spring-damper test FMU."""
    return _build_all(tmp_path_factory.mktemp("fmus"), "MassSpringDamper")


@pytest.fixture(scope="session")
def lag16_fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The 16-input first-order-lag test FMU, FMI 2.0 and 3.0."""
    return _build_all(tmp_path_factory.mktemp("lag16"), "Lag16")


@pytest.fixture(scope="session")
def switch_fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The time-event test FMU, FMI 2.0 and 3.0."""
    return _build_all(tmp_path_factory.mktemp("switch"), "TimeSwitch")


@pytest.fixture(scope="session")
def ball_fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The bouncing-ball test FMU (a state event), FMI 2.0 and 3.0."""
    return _build_all(tmp_path_factory.mktemp("ball"), "BouncingBall")


@pytest.fixture(scope="session")
def staircase_fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The event test FMU (time events, state events, a discrete input), FMI 2.0 and
    3.0, and ``fixed``: its FMI 2.0 build that cannot vary its communication step."""
    out = tmp_path_factory.mktemp("staircase")
    fmus = _build_all(out, "Staircase")
    source = FMU_SOURCES / "StaircaseFixedStep_fmi2"
    fmus["fixed"] = build_fmu(source, out / "StaircaseFixedStep_fmi2.fmu").fmu
    return fmus


@pytest.fixture(params=VERSIONS)
def msd_fmu(request: pytest.FixtureRequest, built_fmus: dict[str, Path]) -> Path:
    """The test FMU, once for FMI 2.0 and once for FMI 3.0."""
    return built_fmus[request.param]


VEHICLE_SOURCES = Path(__file__).parents[1] / "fmus"


@pytest.fixture(scope="session")
def vehicle_fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[str, str], Path]:
    """``{(vehicle, "fmi2" | "fmi3"): path}`` of the example vehicle FMUs."""
    out = tmp_path_factory.mktemp("vehicles")
    return {
        (vehicle, v): build_fmu(VEHICLE_SOURCES / vehicle / v, out / f"{vehicle}_{v}.fmu").fmu
        for vehicle in ("RailCoach", "FreightWagon")
        for v in VERSIONS
    }


QUIRKS = (
    "CsOnly",
    "MeOnly",
    "Types",
    "BadReset",
    "NeedsTool",
    "SchemaError",
    "Licence",
    "InputReset",
    "NoTolerance",
)


@pytest.fixture(scope="session")
def quirk_fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The exporter-quirk test FMUs (hand-written C, tests/fmus/quirks), by pattern name;
    ``"Array"`` is the FMI 3 one, ``"Fmi1"`` the FMI 1.0 one."""
    out = tmp_path_factory.mktemp("quirks")
    fmus = {
        name: build_fmu(FMU_SOURCES / f"Quirk{name}_fmi2", out / f"Quirk{name}_fmi2.fmu").fmu
        for name in QUIRKS
    }
    fmus["Array"] = build_fmu(FMU_SOURCES / "QuirkArray_fmi3", out / "QuirkArray_fmi3.fmu").fmu
    fmus["Fmi1"] = build_fmu(FMU_SOURCES / "QuirkFmi1_fmi1", out / "QuirkFmi1_fmi1.fmu").fmu
    return fmus


@pytest.fixture(scope="session")
def faulty_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The deliberately faulty test FMU (tests/fmus/faulty/faulty_fmi2.c), built once."""
    out = tmp_path_factory.mktemp("faulty")
    return build_fmu(FMU_SOURCES / "Faulty_fmi2", out / "Faulty_fmi2.fmu").fmu


CASE_TRUTHS = {"nominal": "", "lubricated": "mu_flange = 0.15"}


class SessionCases(Mapping[str, Path]):
    """The small synthetic coach cases (tests/case_helpers.py), each synthesised on first
    use (a truth simulation each: the fast tier needs the nominal one only)."""

    def __init__(self, base: Path) -> None:
        self._base = base
        self._made: dict[str, Path] = {}

    def __getitem__(self, name: str) -> Path:
        from case_helpers import make_case

        if name not in self._made:
            self._made[name] = make_case(self._base, name, CASE_TRUTHS[name])
        return self._made[name]

    def __iter__(self) -> Iterator[str]:
        return iter(CASE_TRUTHS)

    def __len__(self) -> int:
        return len(CASE_TRUTHS)


@pytest.fixture(scope="session")
def cases(tmp_path_factory: pytest.TempPathFactory) -> SessionCases:
    """``nominal`` (truth = the model) and ``lubricated`` (flange friction 0.15 in the
    truth), in one folder of the session."""
    return SessionCases(tmp_path_factory.mktemp("cases"))


@dataclass(frozen=True)
class SharedRun:
    """The one nominal run of the session: ``railval run --workers 2`` on a copy."""

    folder: Path
    run: Path
    output: str
    exit_code: int
    values: pd.DataFrame
    leftovers_before: set[Path]
    leftovers_after: set[Path]


@pytest.fixture(scope="session")
def nominal_run(cases: dict[str, Path]) -> SharedRun:
    folder = cases["nominal"].parent / "shared-run"
    shutil.copytree(cases["nominal"], folder)
    from case_helpers import outputs, temp_leftovers

    before = temp_leftovers()
    from typer.testing import CliRunner

    from railval.cli import app

    result = CliRunner().invoke(app, ["run", str(folder), "--workers", "2"], env={"COLUMNS": "200"})
    after = temp_leftovers()
    runs = list((folder / "runs").iterdir()) if (folder / "runs").is_dir() else []
    assert len(runs) == 1, result.output
    values = pd.read_parquet(outputs(runs[0]) / "characteristic_values.parquet")
    return SharedRun(folder, runs[0], result.output, result.exit_code, values, before, after)


@pytest.fixture(scope="session")
def dask_available() -> None:
    """Skip (with the reason) only when distributed cannot start a cluster here."""
    try:
        import dask
        import distributed
    except ImportError as exc:
        pytest.skip(f"dask[distributed] is not installed: {exc}")
    try:
        with dask.config.set({"distributed.worker.daemon": False}):
            cluster = distributed.LocalCluster(
                n_workers=1, threads_per_worker=1, dashboard_address=None, silence_logs=40
            )
        cluster.close()
    except Exception as exc:  # any reason a local cluster cannot start on this machine
        pytest.skip(f"distributed cannot start a LocalCluster on this machine: {exc}")
