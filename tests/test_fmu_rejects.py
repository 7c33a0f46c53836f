"""FMUs railval must refuse, each with a clear message and exit code 2."""

from __future__ import annotations

import re
import shutil
import zipfile
from pathlib import Path

import pytest
from typer.testing import CliRunner

from railval.cli import app
from railval.errors import FmuError
from railval.fmu import Fmu

runner = CliRunner()


def rezip(folder: Path, target: Path) -> Path:
    with zipfile.ZipFile(target, "w") as archive:
        for path in sorted(folder.rglob("*")):
            if path.is_file():
                archive.write(path, path.relative_to(folder).as_posix())
    return target


def variant(
    msd_fmu: Path,
    tmp_path: Path,
    edit_xml=None,
    drop_binaries: bool = False,
    drop_sources: bool = False,
) -> Path:
    folder = tmp_path / "unpacked"
    with zipfile.ZipFile(msd_fmu) as archive:
        archive.extractall(folder)
    if edit_xml is not None:
        xml = folder / "modelDescription.xml"
        xml.write_text(edit_xml(xml.read_text()))
    if drop_binaries:
        shutil.rmtree(folder / "binaries")
    if drop_sources:
        shutil.rmtree(folder / "sources")
    return rezip(folder, tmp_path / "variant.fmu")


def simulate_cli(path: Path) -> tuple[int, str]:
    result = runner.invoke(app, ["fmu", "simulate", str(path), "-t", "1"])
    return result.exit_code, result.output


def test_not_a_zip(tmp_path: Path) -> None:
    bad = tmp_path / "bad.fmu"
    bad.write_bytes(b"this is not an FMU")
    with pytest.raises(FmuError, match="not a zip archive"):
        Fmu(bad)
    code, output = simulate_cli(bad)
    assert code == 2
    assert "bad.fmu: not a valid FMU: the file is not a zip archive" in output


def test_truncated_archive(tmp_path: Path, msd_fmu: Path) -> None:
    bad = tmp_path / "truncated.fmu"
    data = msd_fmu.read_bytes()
    bad.write_bytes(data[: len(data) // 2])
    code, output = simulate_cli(bad)
    assert code == 2
    assert "truncated.fmu: not a valid FMU" in output


def test_missing_model_description(tmp_path: Path) -> None:
    folder = tmp_path / "empty"
    (folder / "binaries").mkdir(parents=True)
    (folder / "binaries" / "x.txt").write_text("x")
    code, output = simulate_cli(rezip(folder, tmp_path / "nomd.fmu"))
    assert code == 2
    assert "modelDescription.xml is missing" in output


def test_invalid_model_description(tmp_path: Path, msd_fmu: Path) -> None:
    broken = variant(
        msd_fmu, tmp_path, edit_xml=lambda s: s.replace("<ModelVariables>", "<ModelVars>", 1)
    )
    code, output = simulate_cli(broken)
    assert code == 2
    assert "modelDescription.xml is invalid" in output


def test_missing_binary_without_sources(tmp_path: Path, msd_fmu: Path) -> None:
    fmu = variant(msd_fmu, tmp_path, drop_binaries=True, drop_sources=True)
    code, output = simulate_cli(fmu)
    assert code == 2
    assert "no binary for this platform" in output
    assert "no sources to build one" in output


def test_missing_binary_with_sources_points_to_build(tmp_path: Path, msd_fmu: Path) -> None:
    fmu = variant(msd_fmu, tmp_path, drop_binaries=True)
    code, output = simulate_cli(fmu)
    assert code == 2
    assert "railval fmu build" in output


def _windows_only(msd_fmu: Path, tmp_path: Path, keep_c_files: bool) -> Path:
    """The test FMU as a vendor ships it for Windows: binaries for win64 (and an empty
    folder for linux64, which counts for nothing), sources/ kept or emptied of C files."""
    folder = tmp_path / "unpacked"
    with zipfile.ZipFile(msd_fmu) as archive:
        archive.extractall(folder)
    shutil.rmtree(folder / "binaries")
    dll = folder / "binaries" / ("x86_64-windows" if "3.0" in _version(folder) else "win64")
    dll.mkdir(parents=True)
    (dll / "MassSpringDamper.dll").write_bytes(b"MZ not really a DLL")
    (folder / "binaries" / "darwin64").mkdir()
    (folder / "binaries" / "darwin64" / "MassSpringDamper.dylib").write_bytes(b"\xcf\xfa")
    (folder / "binaries" / "linux64").mkdir()
    if not keep_c_files:
        for file in (folder / "sources").glob("*.c"):
            file.unlink()
    return rezip(folder, tmp_path / "windows.fmu")


def _version(folder: Path) -> str:
    found = re.search(r'fmiVersion="([^"]+)"', (folder / "modelDescription.xml").read_text())
    assert found
    return found.group(1)


def test_a_windows_only_fmu_names_its_platforms_and_the_routes_there_are(
    tmp_path: Path, msd_fmu: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """No binary for this platform, win64 and darwin64 present, sources declared but
    emptied (MapleSim's pattern), on a machine without Wine: the message names the
    missing library, the platforms the FMU has, that its sources cannot build it and which
    files are missing, and the Windows route: for FMI 2.0 the Wine bridge and what to
    install for it, for FMI 3.0 that the bridge runs FMI 2.0 only; it does not suggest
    `railval fmu build`, which would fail. With its C files kept, `railval fmu build` is
    the route it names."""
    monkeypatch.setenv("RAILVAL_WINE", str(tmp_path / "no-wine"))
    code, output = simulate_cli(_windows_only(msd_fmu, tmp_path / "a", keep_c_files=False))
    text = " ".join(output.split())
    assert code == 2
    windows = "x86_64-windows" if "fmi3" in msd_fmu.name else "win64"
    assert f"it has binaries for {', '.join(sorted(['darwin64', windows]))} only" in text
    assert "its sources cannot build one: the declared source files are missing" in text
    assert "sources/model.c" in text
    if windows == "win64":
        assert "railval runs its win64 DLL under Wine, but this machine lacks Wine" in text
        assert "apt install wine64 gcc-mingw-w64-x86-64" in text
    else:
        assert "a Windows FMU runs on Windows; here railval's Wine bridge runs only the " in text
        assert "FMI 2.0 FMUs on Linux x86-64 (this one: FMI 3.0, x86_64-windows)" in text
    assert "railval fmu build" not in text
    info = runner.invoke(app, ["fmu", "info", str(tmp_path / "a" / "windows.fmu")])
    assert info.exit_code == 0
    assert re.search(rf"binaries\W+darwin64, {windows} \(none for this platform, ", info.output)
    code, output = simulate_cli(_windows_only(msd_fmu, tmp_path / "b", keep_c_files=True))
    assert code == 2
    assert "build it with 'railval fmu build'" in " ".join(output.split())


def test_needs_execution_tool(tmp_path: Path, msd_fmu: Path) -> None:
    def needs_tool(xml: str) -> str:
        return re.sub(
            r'(<(ModelExchange|CoSimulation) modelIdentifier="MassSpringDamper")',
            r'\1 needsExecutionTool="true"',
            xml,
        )

    fmu = variant(msd_fmu, tmp_path, edit_xml=needs_tool)
    with pytest.raises(FmuError, match="needsExecutionTool"):
        Fmu(fmu)
    code, output = simulate_cli(fmu)
    assert code == 2
    assert 'needsExecutionTool="true"' in output and "authoring tool" in output


def test_guid_mismatch(tmp_path: Path, msd_fmu: Path) -> None:
    fmu = variant(
        msd_fmu,
        tmp_path,
        edit_xml=lambda s: re.sub(
            r'(guid|instantiationToken)="[^"]*"', r'\1="{00000000-0000-0000-0000-000000000000}"', s
        ),
    )
    code, output = simulate_cli(fmu)
    text = " ".join(output.split())
    assert code == 2
    assert "does not match the binary's" in text  # the FMU's own log message is shown
    assert "its log says why" in text
    assert "usual causes" not in text  # no guess where the FMU said why


def test_a_refusal_the_fmu_does_not_explain_names_the_usual_causes(
    tmp_path: Path, faulty_fmu: Path
) -> None:
    """The faulty test FMU returns NULL on a GUID mismatch without a word: then, and only
    then, the message names the usual causes."""
    fmu = variant(
        faulty_fmu,
        tmp_path,
        edit_xml=lambda s: re.sub(r'guid="[^"]*"', f'guid="{{{"0" * 8}-0000}}"', s),
    )
    code, output = simulate_cli(fmu)
    text = " ".join(output.split())
    assert code == 2
    assert "it logged nothing; the usual causes are a GUID/instantiation-token mismatch" in text


def test_a_licence_bound_fmu_is_named_as_such_with_its_own_log(quirk_fmus: dict[str, Path]) -> None:
    """An FMU whose instantiation fails with a licence checkout error in its log (the
    licence quirk, in FlexNet's words): `fmu simulate` (exit 2) and `fmu check` (exit 1)
    show the FMU's line and call it licence-bound, with the assessor's options."""
    for command, expected in ((["simulate", "-t", "1"], 2), (["check"], 1)):
        result = runner.invoke(app, ["fmu", command[0], str(quirk_fmus["Licence"]), *command[1:]])
        text = " ".join(result.output.split())
        assert result.exit_code == expected, result.output
        assert "License checkout failed for feature QUIRK_SOLVER" in text
        assert "the FMU is licence-bound" in text
        assert "run it where that licence is available" in text
        assert "usual causes" not in text
        assert "Traceback" not in result.output


def test_fmu_check_lists_problems_and_exits_1(tmp_path: Path, msd_fmu: Path) -> None:
    fmu = variant(msd_fmu, tmp_path, drop_binaries=True, drop_sources=True)
    result = runner.invoke(app, ["fmu", "check", str(fmu)])
    assert result.exit_code == 1
    # one problem per interface, both listed
    assert "ModelExchange: no binary" in result.output
    assert "CoSimulation: no binary" in result.output


def test_fmu_check_of_missing_path_exits_2(tmp_path: Path) -> None:
    result = runner.invoke(app, ["fmu", "check", str(tmp_path / "nothing.fmu")])
    assert result.exit_code == 2
    assert "no such file" in result.output
