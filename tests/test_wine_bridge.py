"""Windows-only FMUs on Linux through railval's Wine bridge (railval/fmu/wine.py).

The FMUs are the project's own, cross-compiled for win64 with MinGW-w64 and packed
without a Linux binary; each is compared with the linux64 build of the same source (and
the mass-spring-damper also with its closed form). The tests that run Wine are skipped,
with the reason, where Wine or the cross compiler is missing (``.ci/run`` installs
``wine64`` and ``gcc-mingw-w64-x86-64``); the messages for a machine without them are
tested everywhere.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import time
import zipfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from case_helpers import make_faulty_case, outputs, record_of, temp_leftovers
from msd_closed_form import STIFFNESS, response
from railval.cli import app
from railval.errors import FmuError
from railval.fmu import Fmu, build_fmu
from railval.fmu.wine import find_wine, missing_tools

runner = CliRunner()
SOURCES = Path(__file__).parent / "fmus"
MISSING = missing_tools()
needs_wine = pytest.mark.skipif(
    bool(MISSING),
    reason=f"the Wine bridge needs {', '.join(MISSING)} (.ci/run installs wine64 and "
    "gcc-mingw-w64-x86-64 with apt)",
)
X0, V0, F0, RAMP = 0.1, 0.2, 2.0, 1.0  # [m], [m/s], [N], [N/s]


@pytest.fixture(scope="session")
def bridge_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """The session's railval cache folder: the bridge is compiled and Wine's prefix set
    up there once, not in the user's cache; Wine's server for the prefix is stopped at
    the end (before pytest removes the folder under it)."""
    folder = tmp_path_factory.mktemp("railval-cache")
    yield folder
    prefix = folder / "wine-bridge" / "prefix"
    wine = find_wine()
    server = shutil.which("wineserver") or (wine and str(Path(wine).with_name("wineserver")))
    if prefix.is_dir() and server and Path(server).is_file():
        env = {**os.environ, "WINEPREFIX": str(prefix)}
        for option in ("-k", "-w"):  # stop it, and wait until it has
            subprocess.run([server, option], env=env, check=False, timeout=60)


@pytest.fixture
def bridged(bridge_cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("RAILVAL_CACHE_DIR", str(bridge_cache))


@pytest.fixture(scope="session")
def win64_fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """win64-only builds of the mass-spring-damper, the faulty FMU, the licence quirk, the
    time-event FMU and the variable-types quirk."""
    if MISSING:
        pytest.skip(f"the Wine bridge needs {', '.join(MISSING)}")
    out = tmp_path_factory.mktemp("win64")
    sources = {
        "msd": "MassSpringDamper_fmi2",
        "faulty": "Faulty_fmi2",
        "licence": "QuirkLicence_fmi2",
        "switch": "TimeSwitch_fmi2",
        "types": "QuirkTypes_fmi2",
    }
    return {
        name: build_fmu(SOURCES / folder, out / f"{folder}_win64.fmu", target="win64").fmu
        for name, folder in sources.items()
    }


def _inputs() -> pd.DataFrame:
    t = np.linspace(0.0, 5.0, 51)
    return pd.DataFrame({"force": F0 + RAMP * t}, index=pd.Index(t, name="time"))


def _simulate(path: Path, interface: str) -> tuple[pd.DataFrame, Fmu]:
    with Fmu(path, interface=interface) as fmu:  # type: ignore[arg-type]
        result = fmu.simulate(
            _inputs(),
            start_values={"mass.position": X0, "mass.velocity": V0},
            stop_time=5.0,
            output_interval=1e-3,
            relative_tolerance=1e-8,
        )
    return result.signals, fmu


@needs_wine
@pytest.mark.parametrize("interface", ["ModelExchange", "CoSimulation"])
def test_win64_only_fmu_runs_as_its_linux_build(
    interface: str, bridged: None, win64_fmus: dict[str, Path], built_fmus: dict[str, Path]
) -> None:
    """The win64 DLL under Wine gives the linux64 build's signals (same source, same
    engine; tolerance 1e-12 of the signal's scale: the two C libraries may round their
    maths differently; here they agree bit for bit) and the closed form's."""
    with zipfile.ZipFile(win64_fmus["msd"]) as archive:
        assert not [n for n in archive.namelist() if n.startswith("binaries/linux64")]
    windows, fmu = _simulate(win64_fmus["msd"], interface)
    linux, native = _simulate(built_fmus["fmi2"], interface)
    assert fmu.bridged and not native.bridged
    assert "win64 binary under Wine through railval's bridge (wine-" in fmu.engine_detail
    assert list(windows.columns) == list(linux.columns)
    np.testing.assert_array_equal(windows.index, linux.index)
    for column in linux.columns:
        scale = max(1.0, float(np.abs(linux[column]).max()))
        assert float(np.abs(windows[column] - linux[column]).max()) <= 1e-12 * scale, column
    x, _ = response(windows.index.to_numpy(), x0=X0, v0=V0, force=F0, ramp=RAMP)
    # Model Exchange: CVode at rtol 1e-8; Co-Simulation holds the ramp over each 1 ms
    # step: force error <= RAMP dt, static response / k, factor 2 for the start transient
    bound = 1e-6 if interface == "ModelExchange" else 2 * RAMP * 1e-3 / STIFFNESS
    assert np.abs(windows["mass.position"] - x).max() < bound


@needs_wine
@pytest.mark.parametrize("interface", ["ModelExchange", "CoSimulation"])
def test_events_and_an_early_end_through_the_bridge(
    interface: str, bridged: None, win64_fmus: dict[str, Path], switch_fmus: dict[str, Path]
) -> None:
    """The time-event FMU asks to end at t_stop = 0.3 s (Model Exchange: its event
    update; Co-Simulation: fmi2Discard, then the status queries): through the bridge the
    run ends where the linux64 build's does, with its samples and warning."""
    results = {}
    for name, path in (("windows", win64_fmus["switch"]), ("linux", switch_fmus["fmi2"])):
        with Fmu(path, interface=interface) as fmu:  # type: ignore[arg-type]
            results[name] = fmu.simulate(
                start_values={"t_stop": 0.3}, stop_time=1.0, output_interval=0.01, strict=False
            )
    windows, linux = results["windows"], results["linux"]
    assert windows.terminated_at == linux.terminated_at == pytest.approx(0.3, abs=1e-9)
    pd.testing.assert_frame_equal(windows.signals, linux.signals, check_exact=True)
    assert any("ended the run" in w for w in windows.warnings)


@needs_wine
def test_fmu_commands_name_the_route(
    tmp_path: Path, bridged: None, win64_fmus: dict[str, Path], built_fmus: dict[str, Path]
) -> None:
    """info, check and simulate say the FMU runs under Wine; simulate's CSV equals the
    linux64 build's; check's self-tests (instantiation, smoke run, reset with moving
    inputs) pass through the bridge."""
    fmu = str(win64_fmus["msd"])
    info = runner.invoke(app, ["fmu", "info", fmu], env={"COLUMNS": "200"})
    assert info.exit_code == 0, info.output
    assert "win64 (none for this platform, linux64)" in info.output
    assert "runs as" in info.output and "under Wine through railval's bridge" in info.output
    check = runner.invoke(app, ["fmu", "check", fmu], env={"COLUMNS": "200"})
    text = " ".join(check.output.split())
    assert check.exit_code == 0, check.output
    for interface in ("ModelExchange", "CoSimulation"):
        assert f"ok {interface}: no binary for this platform: its win64 binary under Wine" in text
        assert f"ok {interface}: a run after reset() equals a fresh run bit for bit" in text
    outs = {}
    for name, path in (("windows", fmu), ("linux", str(built_fmus["fmi2"]))):
        outs[name] = tmp_path / f"{name}.csv"
        result = runner.invoke(
            app,
            ["fmu", "simulate", path, "-t", "2", "-d", "0.01", "--set", "mass.position=0.1",
             "--out", str(outs[name])],
            env={"COLUMNS": "200"},
        )  # fmt: skip
        assert result.exit_code == 0, result.output
        assert ("binary: win64 binary under Wine" in result.output) == (name == "windows")
    windows, linux = (pd.read_csv(outs[n], comment="#") for n in ("windows", "linux"))
    assert len(windows) == 201 and windows.shape == linux.shape
    assert float((windows - linux).abs().max().max()) <= 1e-12


@needs_wine
def test_run_of_a_case_through_the_bridge(
    tmp_path: Path,
    bridged: None,
    win64_fmus: dict[str, Path],
    faulty_fmu: Path,
    machine_factor: float,
) -> None:
    """`railval run` of a small case (12 sections, 2 workers) with the win64 build scores
    the linux64 build's values; a DLL that segfaults, aborts or calls exit() fails its
    section alone (its Windows process ends, the worker lives), one that hangs is stopped
    by the section timeout with its worker, the FMU's own log line comes through, the
    record and report name the route, and nothing is left behind (files or processes)."""
    faults = {"Z1S02": 1, "Z2S02": 2, "Z2S03": 7, "Z3S02": 3, "Z3S03": 5, "Z4S02": 4}
    timeout = f"{8.0 * machine_factor:.1f}"  # the hanging section's; the others take < 1 s
    before = temp_leftovers()
    runs = {}
    for name, fmu in (("windows", win64_fmus["faulty"]), ("linux", faulty_fmu)):
        folder = make_faulty_case(tmp_path / name, faults, fmu=fmu)
        result = runner.invoke(
            app,
            ["run", str(folder), "--workers", "2", "--section-timeout", timeout],
            env={"COLUMNS": "300"},
        )
        assert result.exit_code == 3, result.output
        assert "verdict: incomplete" in result.output and "Traceback" not in result.output
        (runs[name],) = list((folder / "runs").iterdir())
        if name == "windows":
            text = " ".join(result.output.split())
            for sid in ("Z1S02", "Z2S03", "Z3S03"):
                assert f"section {sid} could not be simulated: FMI call failed" in text
            assert "stopped answering (it ended with exit status 3" in text  # segfault, abort
            assert "(it ended with exit status 0: an exit() call inside the FMU" in text
            assert "fault 3: the model diverged at t = 0.5 s" in text  # the FMU's own log
            assert "section Z2S02 could not be simulated: no result within its timeout" in text
    windows, linux = (
        pd.read_parquet(outputs(runs[n]) / "characteristic_values.parquet")
        for n in ("windows", "linux")
    )
    assert len(windows) == len(linux) > 0
    assert set(windows["section"]) == {
        f"Z{z}S{k:02d}" for z in range(1, 5) for k in (1, 2, 3)
    } - set(faults)
    pd.testing.assert_frame_equal(windows, linux, check_exact=False, rtol=1e-12, atol=1e-12)
    records = {n: record_of(runs[n]) for n in runs}
    assert set(records["windows"]["failed_sections"]) == set(records["linux"]["failed_sections"])
    assert "under Wine through railval's bridge (wine-" in records["windows"]["engine_used"]
    assert "Wine" not in records["linux"]["engine_used"]
    report = (outputs(runs["windows"]) / "report.html").read_text()
    assert "engine</dt><dd>native (native supports this FMU); win64 binary under Wine" in report
    assert not temp_leftovers() - before
    deadline = time.monotonic() + 30.0
    while _bridge_servers() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not _bridge_servers()


def _bridge_servers() -> list[int]:
    """Processes of the bridge's server (Wine shows the Windows program's path)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                command = (entry / "cmdline").read_bytes()
            except OSError:
                continue
            if b"railval-bridge-server" in command:
                found.append(int(entry.name))
    return found


@needs_wine
def test_licence_log_comes_through_the_bridge(bridged: None, win64_fmus: dict[str, Path]) -> None:
    """The FMU's log lines from a refused instantiation reach `fmu check` through the
    bridge: it classifies the FMU licence-bound, as for the linux64 build."""
    check = runner.invoke(app, ["fmu", "check", str(win64_fmus["licence"])])
    text = " ".join(check.output.split())
    assert check.exit_code == 1
    assert "License checkout failed for feature QUIRK_SOLVER" in text
    assert "tool dependency: licence-bound (its log names a licence)" in text


def _fake_win64_fmu(tmp_path: Path, dll: bytes) -> Path:
    """The mass-spring-damper's description with ``dll`` as its only binary (win64)."""
    folder = tmp_path / "fake"
    folder.mkdir()
    shutil.copyfile(
        SOURCES / "MassSpringDamper_fmi2" / "modelDescription.xml", folder / "modelDescription.xml"
    )
    (folder / "binaries" / "win64").mkdir(parents=True)
    (folder / "binaries" / "win64" / "MassSpringDamper.dll").write_bytes(dll)
    return folder


def test_without_wine_the_messages_name_what_to_install(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """No Wine here (RAILVAL_WINE names a file that does not exist): check and simulate
    name the platforms the FMU has, what is missing and the install command; exit 1 and
    2; `fmu info` says the route and what this machine lacks."""
    fmu = str(_fake_win64_fmu(tmp_path, b"MZ"))
    monkeypatch.setenv("RAILVAL_WINE", str(tmp_path / "no-wine"))
    install = "apt install wine64 gcc-mingw-w64-x86-64"
    simulate = runner.invoke(app, ["fmu", "simulate", fmu], env={"COLUMNS": "300"})
    text = " ".join(simulate.output.split())
    assert simulate.exit_code == 2, simulate.output
    assert "it has binaries for win64 only" in text
    assert (
        "railval runs its win64 DLL under Wine, but this machine lacks Wine "
        f"(RAILVAL_WINE={tmp_path / 'no-wine'} does not exist)" in text
    )
    assert install in text
    check = runner.invoke(app, ["fmu", "check", fmu], env={"COLUMNS": "300"})
    assert check.exit_code == 1 and install in " ".join(check.output.split())
    info = runner.invoke(app, ["fmu", "info", fmu], env={"COLUMNS": "300"})
    assert info.exit_code == 0 and "this machine lacks Wine" in info.output


@needs_wine
@pytest.mark.slow  # compiles the bridge and sets up Wine's prefix: seconds
def test_a_file_that_is_not_a_windows_dll_is_refused_by_name(tmp_path: Path, bridged: None) -> None:
    fmu = _fake_win64_fmu(tmp_path, b"MZ not a DLL")
    with pytest.raises(FmuError, match="not a Windows DLL") as raised:
        Fmu(fmu).instantiate()
    assert "MassSpringDamper.dll" in str(raised.value)
    result = runner.invoke(app, ["fmu", "simulate", str(fmu)])
    assert result.exit_code == 2 and "not a Windows DLL" in result.output


@needs_wine
def test_a_failing_set_call_is_named_by_the_call_it_travelled_with(
    bridged: None, win64_fmus: dict[str, Path]
) -> None:
    """Set calls travel with the next call (one round trip per derivative evaluation);
    one that fails (the faulty FMU refuses fmi2SetInteger) returns fmi2OK at once, and
    the next call returns its error with a log message naming it; a set that succeeds is
    applied before the call after it (the next fmi2GetReal sees it)."""
    from railval.fmu import FmuPackage, binding

    messages: list[str] = []

    def logger(env: object, name: bytes, status: int, category: bytes, message: bytes) -> None:
        messages.append(message.decode())

    with FmuPackage(win64_fmus["faulty"]) as package:
        fmu = binding.load_library(package, "CoSimulation")
        binding.instantiate(fmu, "CoSimulation", logger)
        try:
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            fmu.setReal([2], [0.002])  # curvature input, sent with the next call
            fmu.doStep(0.0, 0.01)
            assert fmu.getReal([4])[0] == pytest.approx(1000 * 0.002 + 10.0)  # y1
            assert (
                fmu.fmi2SetInteger(fmu.component, (ctypes.c_uint * 1)(0), 1, (ctypes.c_int * 1)(1))
                == 0
            )  # fmi2OK: deferred
            with pytest.raises(Exception, match="fmi2DoStep failed with status 3"):
                fmu.doStep(0.01, 0.01)
            assert any(
                "fmi2SetInteger (sent with the call after it) returned status 3" in m
                for m in messages
            ), messages
        finally:
            binding.free_instance(fmu)
            fmu.freeLibrary()


@needs_wine
@pytest.mark.slow  # cross-compiles two DLLs and runs Wine
def test_a_dll_whose_runtime_is_missing_is_named(tmp_path: Path, bridged: None) -> None:
    """A vendor DLL that imports a runtime DLL the FMU does not ship: check and
    simulate name the import (warning) and Windows' refusal (error 126, with what it
    means); with the runtime DLL beside it, it runs and the warning is gone."""
    from railval.fmu.build import WIN64_COMPILER, fmi_headers_dir

    (tmp_path / "vendor.c").write_text(
        "__declspec(dllexport) double vendor_gain(double x) { return 2 * x; }\n"
    )
    (tmp_path / "use.c").write_text(
        "double vendor_gain(double);\n"
        "double railval_uses_vendor(double x) { return vendor_gain(x); }\n"
    )
    runtime = tmp_path / "vendorruntime.dll"
    subprocess.run(
        [WIN64_COMPILER, "-shared", str(tmp_path / "vendor.c"), "-o", str(runtime),
         f"-Wl,--out-implib,{tmp_path / 'libvendorruntime.a'}"],
        check=True,
    )  # fmt: skip
    fmu = _fake_win64_fmu(tmp_path, b"")
    sources = SOURCES / "MassSpringDamper_fmi2" / "sources"
    subprocess.run(
        [WIN64_COMPILER, "-std=c99", "-O2", "-shared", f"-I{sources}", f"-I{fmi_headers_dir()}",
         *map(str, sorted(sources.glob("*.c"))), str(tmp_path / "use.c"), f"-L{tmp_path}",
         "-lvendorruntime", "-o", str(fmu / "binaries" / "win64" / "MassSpringDamper.dll")],
        check=True,
    )  # fmt: skip
    warning = (
        "its win64 DLL imports vendorruntime.dll, found neither beside it nor among Wine's "
        "system DLLs"
    )
    check = runner.invoke(app, ["fmu", "check", str(fmu)], env={"COLUMNS": "300"})
    text = " ".join(check.output.split())
    assert check.exit_code == 1, check.output
    assert warning in text
    assert "failed: error 126" in text and "(the DLL or a DLL it imports is missing)" in text
    simulate = runner.invoke(app, ["fmu", "simulate", str(fmu), "-t", "0.1"])
    assert simulate.exit_code == 2 and "error 126" in simulate.output, simulate.output
    shutil.copyfile(runtime, fmu / "binaries" / "win64" / "vendorruntime.dll")
    simulate = runner.invoke(app, ["fmu", "simulate", str(fmu), "-t", "0.1"])
    assert simulate.exit_code == 0, simulate.output
    assert "binary: win64 binary under Wine" in simulate.output
    assert "vendorruntime.dll" not in simulate.output


@needs_wine
def test_integer_boolean_and_string_values_through_the_bridge(
    bridged: None, win64_fmus: dict[str, Path], quirk_fmus: dict[str, Path]
) -> None:
    """The variable-types quirk after a 0.7 s step, read with FMPy's getters through the
    bridge: Integer, Enumeration, Boolean and String values equal the linux64 build's (a
    String stays valid after the next fmi2GetString, as FMI requires)."""
    from railval.fmu import FmuPackage, binding

    def values(path: Path) -> tuple[object, ...]:
        with FmuPackage(path) as package:
            fmu = binding.load_library(package, "CoSimulation")
            binding.instantiate(fmu, "CoSimulation", None)
            try:
                fmu.setupExperiment(startTime=0.0)
                fmu.enterInitializationMode()
                fmu.exitInitializationMode()
                fmu.doStep(0.0, 0.7)
                first = fmu.getString([0])
                again = fmu.getString([0])
                return (
                    fmu.getReal([2, 4]),
                    fmu.getInteger([0, 1]),
                    fmu.getBoolean([0]),
                    first,
                    again,
                )
            finally:
                binding.free_instance(fmu)
                fmu.freeLibrary()

    windows, linux = values(win64_fmus["types"]), values(quirk_fmus["Types"])
    assert windows == linux
    assert linux[1] == [7, 3] and linux[2] == [True]  # n counts 0.1 s steps; mode 3 after 0.6 s
    assert linux[3] == linux[4] == [b"late"]  # "late" from 0.5 s on
