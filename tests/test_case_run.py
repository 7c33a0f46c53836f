"""Case folders end to end: synthesis, check, run, Method 2 verdicts, bad cases."""

from __future__ import annotations

import contextlib
import json
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from railval.case import check_case, load_case
from railval.cli import app
from railval.pipeline import run_case
from railval.record import RunSettings
from railval.simulation import prepare_fmu
from railval.synth import synthesize_case

ROOT = Path(__file__).parents[1]
runner = CliRunner()

RECIPE = """
[recipe]
name = "{name}"
description = "test case"
vehicle = "RailCoach"
fmu = "{fmu}"
seed = 7
sections_per_zone = [3, 3, 3, 3]
radius_m = [[inf, inf], [700.0, 1200.0], [400.0, 500.0], [250.0, 300.0]]
cant_mm = [0.0, 100.0, 130.0, 150.0]
cant_deficiency_mm = [0.0, 130.0, 130.0, 130.0]
speed_kmh_zone1 = 160.0
section_length_m = [250.0, 250.0, 100.0, 100.0]
lead_in_m = 120.0
output_rate_hz = 100.0
irregularity = "low"

[model]
mu_tread = 0.45
mu_flange = 0.45

[truth]
{truth}
"""


@contextlib.contextmanager
def copy_of(case: Path, name: str) -> Iterator[Path]:
    """A throw-away copy of a case beside it (its FMU path is relative to the folder)."""
    folder = case.parent / name
    shutil.rmtree(folder, ignore_errors=True)
    shutil.copytree(case, folder, ignore=shutil.ignore_patterns("runs"))
    try:
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def make_case(base: Path, name: str, truth: str) -> Path:
    recipe = base / f"{name}.toml"
    recipe.write_text(
        RECIPE.format(name=name, fmu=ROOT / "fmus" / "RailCoach" / "fmi2", truth=truth)
    )
    return synthesize_case(recipe, base / name).root


@pytest.fixture(scope="session")
def cases(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("cases")
    return {
        "nominal": make_case(base, "nominal", ""),  # truth = the model: no discrepancy
        "lubricated": make_case(base, "lubricated", "mu_flange = 0.15"),
    }


def test_synthetic_case_says_so(cases: dict[str, Path]) -> None:
    case = load_case(cases["nominal"])
    assert case.synthetic
    assert "sections_per_zone" in case.recipe["recipe"]
    assert "NOT real" in (cases["nominal"] / "case.toml").read_text()


def test_nominal_truth_validates_with_small_normalised_values(cases: dict[str, Path]) -> None:
    case = load_case(cases["nominal"])
    fmu = prepare_fmu(case)
    assert check_case(case).problems == []
    result = run_case(case, fmu, RunSettings(workers=1))
    assert result.method2.verdict == "validated"
    assert len(result.method2.quantities) == 12
    for s in result.method2.quantities:
        assert s.normalised_mean < 0.05 and s.normalised_std < 0.05, s


def test_lubricated_truth_fails_on_y_q(cases: dict[str, Path]) -> None:
    result = runner.invoke(
        app,
        ["run", str(cases["lubricated"]), "--workers", "2", "--no-save"],
        env={"COLUMNS": "80"},
    )
    assert result.exit_code == 1, result.output
    assert "verdict: not validated" in result.output
    assert "beyond the validation limits: (Y/Q)" in result.output  # the table says which
    # the table fits an 80-column terminal: nothing cut short
    assert "…" not in result.output
    for row in ("ΣY_max [kN]", "(Y/Q)_qst", "z̈*_rms [m/s2]"):
        assert row in result.output
    case = load_case(cases["lubricated"])
    scores = run_case(case, prepare_fmu(case), RunSettings(workers=1)).method2
    failing = {s.quantity for s in scores.quantities if not s.passed}
    assert failing & {"y_q_max", "y_q_qst"}
    assert failing <= {"y_q_max", "y_q_qst", "sum_y_qst", "sum_y_max", "q_qst", "q_max"}


def test_run_writes_a_complete_run_folder(cases: dict[str, Path]) -> None:
    extracted = set(Path(tempfile.gettempdir()).glob("railval-fmu-*"))
    with copy_of(cases["nominal"], "with-run-folder") as folder:
        result = runner.invoke(app, ["run", str(folder), "--workers", "2"], env={"COLUMNS": "200"})
        assert result.exit_code == 0, result.output
        # the workers' extracted FMU folders are removed when the pool ends
        assert set(Path(tempfile.gettempdir()).glob("railval-fmu-*")) == extracted
        (run,) = list((folder / "runs").iterdir())
        for name in (
            "method2.json",
            "method2.csv",
            "characteristic_values.csv",
            "characteristic_values.parquet",
            "run.json",
        ):
            assert (run / name).is_file(), name
        assert len(list((run / "simulated").glob("*.parquet"))) == 12
        # 3 sections per zone: the one balanced selection is the case itself, so the
        # robustness share is 1 exactly when the verdict is "validated"
        meta = json.loads((run / "run.json").read_text())
        (robust,) = meta["robustness"]
        assert robust["combinations"] == 1 and robust["exact"]
        assert robust["share_validated"] == (1.0 if meta["verdict"] == "validated" else 0.0)
        assert "robustness: 100.0 % of the 1 selections of 3 sections per zone" in result.output
        table = pd.read_csv(run / "characteristic_values.csv")
        assert set(table.columns) >= {
            "section",
            "zone",
            "quantity",
            "signal",
            "simulated",
            "measured",
            "unit",
        }


def test_reset_reuse_from_case_toml_is_recorded_and_changes_nothing(
    cases: dict[str, Path],
) -> None:
    """reuse = "reset": the first section's self-test passes for the example coach, the
    characteristic values equal those of fresh instances, run.json records the setting."""
    with copy_of(cases["nominal"], "with-reset") as folder:
        text = (folder / "case.toml").read_text()
        (folder / "case.toml").write_text(text.replace("[fmu]\n", '[fmu]\nreuse = "reset"\n'))
        result = runner.invoke(app, ["run", str(folder), "--workers", "1"])
        assert result.exit_code == 0, result.output
        (run,) = list((folder / "runs").iterdir())
        meta = json.loads((run / "run.json").read_text())
        assert meta["fmu_options"]["reuse"] == "reset"
        assert meta["engine_used"].startswith("native")
        assert not any("reset() is not used" in w for w in meta["warnings"])
        with_reset = pd.read_parquet(run / "characteristic_values.parquet")
    case = load_case(cases["nominal"])
    fresh = run_case(case, prepare_fmu(case), RunSettings(workers=1)).characteristic
    pd.testing.assert_frame_equal(with_reset, fresh, check_exact=True)


def _break(folder: Path, how: str) -> None:
    first = "Z1S01"
    if how == "missing track file":
        (folder / "track" / f"{first}.parquet").unlink()
    elif how in ("missing column", "NaN", "coarse sampling"):
        path = folder / "measured" / f"{first}.parquet"
        frame = pd.read_parquet(path)
        if how == "missing column":
            frame = frame.drop(columns=["Q_ws1_outer"])
        elif how == "NaN":
            frame.loc[10, "carbody_az_front"] = np.nan
        else:
            frame = frame.iloc[::3].reset_index(drop=True)  # 33 Hz
        frame.to_parquet(path, index=False)
    elif how in ("non-monotonic distance", "gap"):
        path = folder / "track" / f"{first}.parquet"
        frame = pd.read_parquet(path)
        if how == "gap":
            frame = frame.drop(index=range(200, 400)).reset_index(drop=True)
        else:
            frame.loc[50, "distance_m"] = frame.loc[40, "distance_m"]
        frame.to_parquet(path, index=False)
    elif how in ("unit", "unknown variable", "reuse", "allow_execution_tool"):
        text = (folder / "case.toml").read_text()
        if how == "reuse":
            text = text.replace("[fmu]\n", '[fmu]\nreuse = "sometimes"\n')
        elif how == "allow_execution_tool":
            text = text.replace("[fmu]\n", '[fmu]\nallow_execution_tool = "yes"\n')
        elif how == "unit":
            text = text.replace(
                'measured_column = "Q_ws1_outer"\nmeasured_unit = "N"',
                'measured_column = "Q_ws1_outer"\nmeasured_unit = "m/s2"',
            )
        else:
            text = text.replace('fmu_output = "Q.ws1.right"', 'fmu_output = "Q.ws1.rigth"')
        (folder / "case.toml").write_text(text)
    elif how in ("short section", "zone radius", "cant deficiency"):
        sections = pd.read_csv(folder / "sections.csv", dtype={"id": str})
        if how == "short section":
            sections.loc[0, "end_m"] = sections.loc[0, "start_m"] + 120.0
        elif how == "zone radius":
            sections.loc[sections["zone"] == 3, "radius_m"] = 1000.0
        else:
            sections.loc[sections["zone"] == 4, "cant_deficiency_mm"] += 40.0
        sections.to_csv(folder / "sections.csv", index=False)


@pytest.mark.parametrize(
    ("how", "message"),
    [
        ("missing track file", "track/Z1S01.csv: file not found"),
        ("missing column", "missing column(s) Q_ws1_outer"),
        ("unit", "cannot convert m/s2 (acceleration) to N (force)"),
        ("non-monotonic distance", "distance_m is not strictly increasing"),
        ("gap", "gap of"),
        ("NaN", "column carbody_az_front has 1 missing or non-finite value(s)"),
        ("coarse sampling", "too coarse for the 20 Hz filter"),
        ("short section", "requires at least 250 m"),
        ("zone radius", "is outside zone 3"),
        ("unknown variable", "did you mean 'Q.ws1.right'"),
        ("cant deficiency", "mm in sections.csv, but speed, radius and cant give"),
        ("reuse", "fmu.reuse must be fresh or reset, not 'sometimes'"),
        ("allow_execution_tool", "fmu.allow_execution_tool has an unexpected value 'yes'"),
    ],
)
def test_bad_case_is_reported_and_not_run(cases: dict[str, Path], how: str, message: str) -> None:
    with copy_of(cases["nominal"], f"broken-{how.replace(' ', '-')}") as folder:
        _break(folder, how)
        check = runner.invoke(app, ["case", "check", str(folder)])
        assert check.exit_code == 2, check.output
        assert message in check.output
        assert "Traceback" not in check.output
        run = runner.invoke(app, ["run", str(folder), "--workers", "1"])
        assert run.exit_code == 2
        assert not (folder / "runs").exists()


def test_case_check_passes_on_the_demo_case() -> None:
    result = runner.invoke(app, ["case", "check", str(ROOT / "cases" / "coach-demo")])
    assert result.exit_code == 0, result.output
    assert "synthetic" in result.output


def test_measured_mdf4_gives_the_same_values(cases: dict[str, Path]) -> None:
    from asammdf import MDF, Signal

    with copy_of(cases["nominal"], "mdf") as folder:
        section = "Z3S01"
        parquet = folder / "measured" / f"{section}.parquet"
        frame = pd.read_parquet(parquet)
        # absolute recorder time, with 2 s recorded before the section starts
        t = frame["time_s"].to_numpy() + 1000.0
        lead = np.arange(998.0, 1000.0, 0.01)
        frame = pd.concat(
            [
                pd.DataFrame({c: frame[c].iloc[0] for c in frame.columns}, index=lead),
                frame.set_index(t),
            ]
        )
        t = frame.index.to_numpy()
        mdf = MDF(version="4.10")
        mdf.append([Signal(frame[c].to_numpy(), t, name=c) for c in frame.columns if c != "time_s"])
        mdf.save(folder / "measured" / f"{section}.mf4", overwrite=True)
        parquet.unlink()
        sections = pd.read_csv(folder / "sections.csv", dtype={"id": str})
        sections["measured_t0_s"] = np.where(sections["id"] == section, 1000.0, np.nan)
        sections.to_csv(folder / "sections.csv", index=False)
        text = (folder / "case.toml").read_text()
        (folder / "case.toml").write_text(
            text.replace("[simulation]", "[measured]\nmdf_raster_s = 0.01\n\n[simulation]")
        )
        case = load_case(folder)
        assert check_case(case).problems == []
        mdf_values = run_case(case, prepare_fmu(case), RunSettings(workers=1)).characteristic
        reference = load_case(cases["nominal"])
        ref_values = run_case(
            reference, prepare_fmu(reference), RunSettings(workers=1)
        ).characteristic
        pd.testing.assert_frame_equal(mdf_values, ref_values, rtol=1e-9)


def test_worker_fmu_failure_is_reported_not_a_traceback(cases: dict[str, Path]) -> None:
    with copy_of(cases["nominal"], "bad-start-value") as folder:
        text = (folder / "case.toml").read_text()
        # a physically impossible vehicle: the FMU refuses to initialise in every worker
        text = text.replace(
            "start_values = { mu_tread = 0.45",
            "start_values = { carbody_mass = -1.0, mu_tread = 0.45",
        )
        (folder / "case.toml").write_text(text)
        result = runner.invoke(app, ["run", str(folder), "--workers", "2"])
        assert result.exit_code == 3, result.output
        assert "ExitInitializationMode" in result.output
        assert not (folder / "runs").exists()


def test_csv_and_parquet_files_give_the_same_values(cases: dict[str, Path]) -> None:
    with copy_of(cases["nominal"], "csv") as folder:
        for kind in ("track", "measured"):
            for parquet in (folder / kind).glob("*.parquet"):
                pd.read_parquet(parquet).to_csv(
                    parquet.with_suffix(".csv"), index=False, float_format="%.17g"
                )
                parquet.unlink()
        case = load_case(folder)
        assert case.track_file(case.sections[0]).suffix == ".csv"
        assert check_case(case).problems == []
        csv_values = run_case(case, prepare_fmu(case), RunSettings(workers=2)).characteristic
        reference = load_case(cases["nominal"])
        ref_values = run_case(
            reference, prepare_fmu(reference), RunSettings(workers=2)
        ).characteristic
        pd.testing.assert_frame_equal(csv_values, ref_values, rtol=1e-12)


def test_committed_demo_case_is_what_its_recipe_writes(tmp_path: Path) -> None:
    """cases/coach-demo must be reproducible from cases/recipes/coach-demo.toml: a model
    change that is not followed by `railval synth ... --force` fails here."""
    committed = ROOT / "cases" / "coach-demo"
    fresh = synthesize_case(ROOT / "cases" / "recipes" / "coach-demo.toml", tmp_path / "demo").root
    pd.testing.assert_frame_equal(
        pd.read_csv(fresh / "sections.csv"), pd.read_csv(committed / "sections.csv")
    )
    for folder in ("track", "measured"):
        names = sorted(p.name for p in (committed / folder).glob("*.parquet"))
        assert names == sorted(p.name for p in (fresh / folder).glob("*.parquet"))
        for name in names:
            old = pd.read_parquet(committed / folder / name)
            new = pd.read_parquet(fresh / folder / name)
            assert list(new.columns) == list(old.columns), name
            for column in old.columns:  # to 1e-6 of each signal's spread (other CPUs)
                scale = max(float(old[column].std()), 1e-12)
                error = float(np.abs(new[column] - old[column]).max())
                assert error <= 1e-6 * scale, (folder, name, column, error)


def test_interrupted_run_exits_130_and_writes_nothing(
    cases: dict[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    import railval.run

    def interrupted(*_args: object, **_kw: object) -> None:
        raise KeyboardInterrupt  # as Ctrl-C in the middle of the simulations

    monkeypatch.setattr(railval.run, "run_case", interrupted)
    with copy_of(cases["nominal"], "interrupted") as folder:
        result = runner.invoke(app, ["run", str(folder)])
        assert result.exit_code == 130, result.output
        assert "interrupted" in result.output
        assert "Traceback" not in result.output
        assert not (folder / "runs").exists() or not any((folder / "runs").iterdir())


def test_case_check_reports_what_would_make_the_verdict_incomplete(
    cases: dict[str, Path],
) -> None:
    """A zone left with 2 sections: case check says so before simulating (exit 1) and the
    run ends incomplete (exit 1), each naming the zone."""
    with copy_of(cases["nominal"], "two-in-zone-2") as folder:
        sections = pd.read_csv(folder / "sections.csv", dtype={"id": str})
        drop = sections.index[sections["zone"] == 2][0]
        sections.drop(index=drop).to_csv(folder / "sections.csv", index=False)
        check = runner.invoke(app, ["case", "check", str(folder)])
        assert check.exit_code == 1, check.output
        assert "zone 2 has 2 section(s); Method 2 requires at least 3" in check.output
        assert "verdict would be incomplete" in check.output
        run = runner.invoke(app, ["run", str(folder), "--workers", "1", "--no-save"])
        assert run.exit_code == 1 and "verdict: incomplete" in run.output
        assert "zone 2 has 2 section(s)" in run.output
