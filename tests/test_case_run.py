"""Case folders end to end: synthesis, check, run, Method 2 verdicts, bad cases."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from case_helpers import RECIPE, ROOT, copy_of, outputs, record_of, temp_leftovers
from conftest import SharedRun
from railval.case import check_case, load_case
from railval.cli import app
from railval.pipeline import run_case
from railval.record import RunSettings
from railval.simulation import prepare_fmu
from railval.synth import synthesize_case

runner = CliRunner()


@pytest.mark.slow
def test_synthetic_case_says_so(cases: dict[str, Path]) -> None:
    case = load_case(cases["nominal"])
    assert case.synthetic
    assert "sections_per_zone" in case.recipe["recipe"]
    assert "NOT real" in (cases["nominal"] / "case.toml").read_text()


@pytest.mark.parametrize("comment", ["# plain", "# ''' quoted \\ and \"tabs\"\t"])
def test_synth_case_toml_reads_back_whatever_the_recipe_says(tmp_path: Path, comment: str) -> None:
    """A recipe's name and description with quotes, backslashes and non-ASCII letters, a
    model parameter whose FMU name holds a dot, and a recipe text holding a triple quote
    (or not): case.toml reads back as exactly what the recipe said (before, such a
    description made case.toml invalid TOML and a dotted name became a table)."""
    import tomllib

    from railval.synth import _case_toml, read_recipe

    recipe_file = tmp_path / "tricky.toml"
    recipe_file.write_text(
        RECIPE.format(name="tricky", fmu="fmu", truth="")
        .replace(
            'description = "test case"', 'description = "the \\"close\\" truth: C:\\\\x, Zürich"'
        )
        .replace("mu_flange = 0.45", 'mu_flange = 0.45\n"body.mass" = 1.5')
        + comment
        + "\n",
        encoding="utf-8",
    )
    recipe = read_recipe(recipe_file)
    text = recipe_file.read_text(encoding="utf-8")
    written = tomllib.loads(_case_toml(recipe, "../fmus/a 'b'", text))
    assert written["case"]["description"] == 'the "close" truth: C:\\x, Zürich'
    assert written["fmu"]["path"] == "../fmus/a 'b'"
    assert written["fmu"]["start_values"] == {"mu_tread": 0.45, "mu_flange": 0.45, "body.mass": 1.5}
    assert written["synthetic"]["recipe"] == text
    assert tomllib.loads(written["synthetic"]["recipe"]) == tomllib.loads(text)


@pytest.mark.slow
def test_nominal_truth_validates_with_vanishing_normalised_values(
    nominal_run: SharedRun,
) -> None:
    """Truth = model, no sensor noise: simulated and measured signals are the same
    numbers, so every difference is rounding (about 1e-14 of the limits)."""
    assert nominal_run.exit_code == 0, nominal_run.output
    assert "verdict: validated" in nominal_run.output
    result = json.loads((outputs(nominal_run.run) / "method2.json").read_text())
    assert result["verdict"] == "validated"
    assert len(result["quantities"]) == 12
    for s in result["quantities"]:
        assert abs(s["normalised_mean"]) < 1e-9 and s["normalised_std"] < 1e-9, s


@pytest.mark.slow
def test_lubricated_truth_fails_on_y_q(cases: dict[str, Path]) -> None:
    with copy_of(cases["lubricated"], "lubricated-run") as folder:
        result = runner.invoke(app, ["run", str(folder), "--workers", "2"], env={"COLUMNS": "80"})
        assert result.exit_code == 1, result.output
        assert "verdict: not validated" in result.output
        assert "beyond the validation limits: (Y/Q)" in result.output  # the table says which
        # the table fits an 80-column terminal: nothing cut short
        assert "…" not in result.output
        for row in ("ΣY_max [kN]", "(Y/Q)_qst", "z̈*_rms [m/s2]"):
            assert row in result.output
        (run,) = list((folder / "runs").iterdir())
        scores = json.loads((outputs(run) / "method2.json").read_text())["quantities"]
    failing = {s["quantity"] for s in scores if not s["passed"]}
    assert failing & {"y_q_max", "y_q_qst"}
    assert failing <= {"y_q_max", "y_q_qst", "sum_y_qst", "sum_y_max", "q_qst", "q_max"}


def test_run_writes_a_complete_bag(nominal_run: SharedRun) -> None:
    # the FMU unpacked for the workers is removed when the pool ends
    assert not nominal_run.leftovers_after - nominal_run.leftovers_before  # nothing new
    run = nominal_run.run
    assert run.name.startswith("20") and len(run.name.split("-")[-1]) == 8  # stamp-id
    for name in ("bagit.txt", "bag-info.txt", "manifest-sha256.txt", "tagmanifest-sha256.txt"):
        assert (run / name).is_file(), name
    data = run / "data"
    for name in (
        "provenance.json",
        "inputs/case.toml",
        "inputs/sections.csv",
        "inputs/profile.toml",
        "inputs/fmu/RailCoach_fmi2.fmu",
        "outputs/method2.json",
        "outputs/method2.csv",
        "outputs/characteristic_values.csv",
        "outputs/characteristic_values.parquet",
        "outputs/robustness.json",
        "outputs/report.html",
    ):
        assert (data / name).is_file(), name
    assert len(list((data / "inputs" / "track").iterdir())) == 12
    assert len(list((data / "inputs" / "measured").iterdir())) == 12
    assert len(list((data / "outputs" / "simulated").glob("*.parquet"))) == 12
    info = (run / "bag-info.txt").read_text()
    assert "Railval-Case: nominal" in info and "Railval-Verdict: validated" in info
    # units travel with the simulated signals, as the FMU declares them
    units = json.loads((data / "outputs" / "simulated" / "units.json").read_text())
    assert units["time"] == "s" and units["Q.ws1.right"] == "N"
    assert units["carbody.ay.bogie1"] == "m/s2"
    # 3 sections per zone: the one balanced selection is the case itself, so the
    # robustness share is 1 exactly when the verdict is "validated"
    meta = record_of(run)
    (robust,) = meta["robustness"]
    assert robust["combinations"] == 1 and robust["exact"]
    assert robust["share_validated"] == (1.0 if meta["verdict"] == "validated" else 0.0)
    assert "robustness: 100.0 % of the 1 selections of 3 sections per zone" in nominal_run.output
    # the solver as run: engine native, Model Exchange, every section with the same
    # settings; the largest step the input sample interval (inputs at the output rate)
    (solver,) = json.loads((data / "provenance.json").read_text())["fmu"]["solver"]["as_run"]
    case = load_case(nominal_run.folder)
    assert solver["sections"] == [s.id for s in case.sections]
    assert (solver["engine"], solver["interface"]) == ("native", "ModelExchange")
    assert solver["max_step_s"] == pytest.approx(1.0 / case.output_rate_hz, rel=1e-9)
    assert solver["relative_tolerance"] == solver["absolute_tolerance"] == 1e-6
    # --workers 2 on the local pool: two worker processes, each stage's duration
    assert meta["executor"] == "local" and meta["workers"] == 2
    stages = {"simulation_s", "processing_s", "scoring_s", "robustness_s", "fmu_wall_s"}
    assert set(meta["timings_s"]) == stages
    assert all(math.isfinite(t) and t >= 0 for t in meta["timings_s"].values())
    assert meta["timings_s"]["simulation_s"] > 0 and meta["timings_s"]["fmu_wall_s"] > 0
    # no absolute path of this machine anywhere in the provenance
    text = (data / "provenance.json").read_text()
    assert str(ROOT) not in text and str(nominal_run.folder) not in text
    assert "/tmp" not in text and "/root" not in text
    provenance = json.loads(text)
    assert provenance["fmu"]["file"] == "inputs/fmu/RailCoach_fmi2.fmu"
    assert len(provenance["fmu"]["sha256"]) == 64
    assert provenance["software"]["dependencies"]["fmpy"]
    assert provenance["command"][1:3] == ["run", "CASE"] or provenance["command"]
    assert (
        provenance["profile"]["values"]["quantities.carbody_vertical_max.limits.mean"]["status"]
        == "seed"
    )
    assert meta["settings"]["workers"] == 2
    from railval.record import RunRecord, RunSettings

    assert RunRecord.from_dict(meta).to_dict() == meta  # the record round-trips
    assert RunSettings.from_dict(meta["settings"]) == RunSettings(workers=2)
    assert f"run archived as the BagIt bag {run}" in nominal_run.output
    table = pd.read_csv(data / "outputs" / "characteristic_values.csv")
    assert set(table.columns) >= {
        "section",
        "zone",
        "quantity",
        "signal",
        "simulated",
        "measured",
        "unit",
    }


@pytest.mark.slow
@pytest.mark.parametrize(
    ("engine", "interface"),
    [("fmpy", "ModelExchange"), ("native", "CoSimulation"), ("fmpy", "CoSimulation")],
)
def test_a_section_run_records_the_solver_it_ran_with(
    cases: dict[str, Path], engine: str, interface: str
) -> None:
    """Each engine reports what it integrated with, resolved for the run: FMPy's CVode
    takes the run's length / 50 as its largest step (FMPy's choice), engine native the
    input sample interval (above); in Co-Simulation the communication step is the output
    interval. Not the class defaults of railval's run specification."""
    import dataclasses

    from railval.fmu import Fmu
    from railval.simulation import simulate_section

    case = load_case(cases["nominal"])
    case = dataclasses.replace(case, engine=engine, interface=interface)  # type: ignore[arg-type]
    section = min(case.sections, key=lambda s: s.duration_s)
    with Fmu(prepare_fmu(case), **case.fmu_options()) as fmu:
        run = simulate_section(case, section, fmu)
    solver = run.solver
    assert (solver["engine"], solver["interface"]) == (engine, interface)
    if interface == "CoSimulation":
        assert solver["communication_step_s"] == pytest.approx(1.0 / case.output_rate_hz)
    else:
        length = run.time[-1] - run.time[0]  # the run's, lead-in and lead-out included
        assert solver["max_step_s"] == pytest.approx(length / 50.0, rel=1e-12)
        assert solver["relative_tolerance"] == 1e-6
        assert "nominal" in solver["absolute_tolerance"]


@pytest.mark.slow
def test_reset_reuse_from_case_toml_is_recorded_and_changes_nothing(
    cases: dict[str, Path], nominal_run: SharedRun
) -> None:
    """reuse = "reset": the first section's self-test passes for the example coach, the
    characteristic values equal those of fresh instances, run.json records the setting."""
    with copy_of(cases["nominal"], "with-reset") as folder:
        text = (folder / "case.toml").read_text()
        (folder / "case.toml").write_text(text.replace("[fmu]\n", '[fmu]\nreuse = "reset"\n'))
        result = runner.invoke(app, ["run", str(folder), "--workers", "1"])
        assert result.exit_code == 0, result.output
        (run,) = list((folder / "runs").iterdir())
        meta = record_of(run)
        assert meta["fmu_options"]["reuse"] == "reset"
        assert meta["engine_used"].startswith("native")
        assert not any("reset() is not used" in w for w in meta["warnings"])
        with_reset = pd.read_parquet(outputs(run) / "characteristic_values.parquet")
    pd.testing.assert_frame_equal(with_reset, nominal_run.values, check_exact=True)


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, (path, old)
    path.write_text(text.replace(old, new, 1))


USER_PROFILES = {
    "profile key typo": "[quantities.sum_y_max.limit]\nmean = { value = 1.0 }\n",
    "profile design typo": "[design]\nmin_sections_per_zon = { value = 3 }\n",
    "band-pass order 2": "[quantities.carbody_lateral_rms.filter]\norder = { value = 2 }\n",
}


def _break(folder: Path, how: str) -> None:
    first = "Z1S01"
    toml = folder / "case.toml"
    if how == "missing track file":
        (folder / "track" / f"{first}.parquet").unlink()
    elif how in ("missing column", "NaN", "coarse sampling"):
        path = folder / "measured" / f"{first}.parquet"
        frame = pd.read_parquet(path)
        if how == "missing column":
            frame = frame.drop(columns=["Q_ws1_outer"])
        elif how == "NaN":
            # inside the section (samples before time 0 are the filters' margin)
            inside = int(np.searchsorted(frame["time_s"].to_numpy(), 1.0))
            frame.loc[inside, "carbody_az_front"] = np.nan
        else:
            frame = frame.iloc[::3].reset_index(drop=True)  # 33 Hz
        frame.to_parquet(path, index=False)
    elif how == "missing track column":  # also the source of vertical_level_slope
        path = folder / "track" / f"{first}.parquet"
        pd.read_parquet(path).drop(columns=["vertical_level"]).to_parquet(path, index=False)
    elif how == "track channel typo":
        _edit(toml, "[track_inputs]\n", '[track_inputs]\nvertical_level_slop = "t.{ws}.dz"\n')
    elif how in ("non-monotonic distance", "gap"):
        path = folder / "track" / f"{first}.parquet"
        frame = pd.read_parquet(path)
        if how == "gap":
            frame = frame.drop(index=range(200, 400)).reset_index(drop=True)
        else:
            frame.loc[50, "distance_m"] = frame.loc[40, "distance_m"]
        frame.to_parquet(path, index=False)
    elif how == "reuse":
        _edit(toml, "[fmu]\n", '[fmu]\nreuse = "sometimes"\n')
    elif how == "allow_execution_tool":
        _edit(toml, "[fmu]\n", '[fmu]\nallow_execution_tool = "yes"\n')
    elif how == "speed parameter":
        _edit(toml, "[fmu]\n", '[fmu]\nspeed_parameter = "velocity"\n')
    elif how == "unit":
        _edit(
            toml,
            'measured_column = "Q_ws1_outer"\nmeasured_unit = "N"',
            'measured_column = "Q_ws1_outer"\nmeasured_unit = "m/s2"',
        )
    elif how == "unit against the FMU":
        _edit(
            toml,
            'fmu_output = "SumY.ws1"\nfmu_unit = "N"',
            'fmu_output = "SumY.ws1"\nfmu_unit = "kN"',
        )
    elif how == "unknown variable":
        _edit(toml, 'fmu_output = "Q.ws1.right"', 'fmu_output = "Q.ws1.rigth"')
    elif how == "lead-in as text":
        _edit(toml, "lead_in_m = 120.0", 'lead_in_m = "long"')
    elif how == "misspelt key":
        _edit(toml, "lead_in_m = 120.0", "lead_inm = 120.0")
    elif how == "misspelt table":
        _edit(toml, "[simulation]", "[simulaton]")
    elif how == "interface typo":
        _edit(toml, 'interface = "ModelExchange"', 'interface = "ModelExchang"')
    elif how == "interface Foo":
        _edit(toml, 'interface = "ModelExchange"', 'interface = "Foo"')
    elif how == "negative output rate":
        _edit(toml, "output_rate_hz = 100.0", "output_rate_hz = -200.0")
    elif how == "sign":
        _edit(toml, "sign = -1.0", "sign = -2.0")
    elif how == "unknown profile":
        _edit(toml, 'profile = "en14363-2016-method2"', 'profile = "en14363-2016-methd2"')
    elif how in USER_PROFILES:
        (folder / "mine.toml").write_text(USER_PROFILES[how])
        _edit(toml, 'profile = "en14363-2016-method2"', 'profile = "mine.toml"')
    elif how == "escaping section id":
        sections = pd.read_csv(folder / "sections.csv", dtype={"id": str})
        sections.loc[0, "id"] = "../../PWN"
        sections.to_csv(folder / "sections.csv", index=False)
    elif how in ("zone radius", "cant deficiency"):
        sections = pd.read_csv(folder / "sections.csv", dtype={"id": str})
        if how == "zone radius":
            sections.loc[sections["zone"] == 3, "radius_m"] = 1000.0
        else:
            sections.loc[sections["zone"] == 4, "cant_deficiency_mm"] += 40.0
        sections.to_csv(folder / "sections.csv", index=False)
    else:
        raise AssertionError(how)


@pytest.mark.parametrize(
    ("how", "message"),
    [
        ("missing track file", "track/Z1S01.csv: file not found"),
        ("missing column", "missing column(s) Q_ws1_outer"),
        ("missing track column", "track/Z1S01.parquet: missing column(s) vertical_level\n"),
        ("track channel typo", "did you mean 'vertical_level_slope'"),
        ("unit", "cannot convert m/s2 (acceleration) to N (force)"),
        (
            "unit against the FMU",
            "signal SumY_ws1: unit mismatch: case.toml says 'kN' but the FMU declares 'N' "
            "for SumY.ws1",
        ),
        ("non-monotonic distance", "distance_m is not strictly increasing"),
        ("gap", "gap of"),
        ("NaN", "column carbody_az_front has 1 missing or non-finite value(s)"),
        ("coarse sampling", "too coarse for the 20 Hz filter"),
        ("zone radius", "is outside zone 3"),
        ("unknown variable", "did you mean 'Q.ws1.right'"),
        ("cant deficiency", "mm in sections.csv, but speed, radius and cant give"),
        ("reuse", "fmu.reuse: must be one of fresh, reset, not 'sometimes'"),
        ("allow_execution_tool", "fmu.allow_execution_tool: expected true or false, got 'yes'"),
        ("speed parameter", "fmu.speed_parameter: no FMU parameter 'velocity'"),
        ("lead-in as text", "simulation.lead_in_m: expected a number, got 'long'"),
        ("misspelt key", "simulation.lead_inm: unknown key; did you mean 'lead_in_m'?"),
        ("misspelt table", "simulaton: unknown key; did you mean 'simulation'?"),
        (
            "interface typo",
            "fmu.interface: must be one of ModelExchange, CoSimulation, not "
            "'ModelExchang'; did you mean 'ModelExchange'?",
        ),
        ("interface Foo", "fmu.interface: must be one of ModelExchange, CoSimulation, not 'Foo'"),
        ("negative output rate", "simulation.output_rate_hz: must be positive, got -200.0"),
        ("sign", "signals.YQ_ws1_outer.sign: must be 1 or -1, got -2.0"),
        ("unknown profile", "'en14363-2016-methd2' is neither a profile shipped with railval"),
        ("profile key typo", "quantities.sum_y_max.limit: unknown key; did you mean 'limits'?"),
        (
            "profile design typo",
            "design.min_sections_per_zon: unknown key; did you mean 'min_sections_per_zone'?",
        ),
        ("band-pass order 2", "filter.order: order 2 cannot be realised for a zero-phase bandpass"),
        ("escaping section id", "id '../../PWN' is not a safe file name"),
    ],
)
def test_bad_case_is_reported_and_not_run(cases: dict[str, Path], how: str, message: str) -> None:
    """Each mistake: case check and run both refuse it with exit 2 and the same message,
    no traceback, nothing written (case check and run agree)."""
    with copy_of(cases["nominal"], f"broken-{how.replace(' ', '-')}") as folder:
        _break(folder, how)
        check = runner.invoke(app, ["case", "check", str(folder)])
        assert check.exit_code == 2, check.output
        assert message in check.output, check.output
        assert "Traceback" not in check.output
        run = runner.invoke(app, ["run", str(folder), "--workers", "1"])
        assert run.exit_code == 2, run.output
        assert message in run.output
        assert not (folder / "runs").exists()
        assert not (folder.parent / "PWN.parquet").exists()


@pytest.mark.slow
def test_case_check_passes_on_the_demo_case() -> None:
    result = runner.invoke(app, ["case", "check", str(ROOT / "cases" / "coach-demo")])
    assert result.exit_code == 0, result.output
    assert "synthetic" in result.output


@pytest.mark.slow
def test_measured_mdf4_gives_the_same_values(
    cases: dict[str, Path], nominal_run: SharedRun
) -> None:
    from asammdf import MDF, Signal

    with copy_of(cases["nominal"], "mdf") as folder:
        section = "Z3S01"
        parquet = folder / "measured" / f"{section}.parquet"
        frame = pd.read_parquet(parquet)
        # absolute recorder time; the file holds the samples recorded before the section
        # starts (the filters' margin) as a recording does
        assert frame["time_s"].iloc[0] < -2.0
        t = frame["time_s"].to_numpy() + 1000.0
        frame = frame.set_index(t)
        mdf = MDF(version="4.10")
        mdf.append([Signal(frame[c].to_numpy(), t, name=c) for c in frame.columns if c != "time_s"])
        mdf.save(folder / "measured" / f"{section}.mf4", overwrite=True)
        parquet.unlink()
        sections = pd.read_csv(folder / "sections.csv", dtype={"id": str})
        sections["measured_t0_s"] = np.where(sections["id"] == section, 1000.0, np.nan)
        sections.to_csv(folder / "sections.csv", index=False)
        case = load_case(folder)
        assert check_case(case).problems == []
        mdf_values = run_case(case, prepare_fmu(case), RunSettings(workers=2)).characteristic
        # asammdf stores float64 samples, read on their own time axis: the same numbers
        pd.testing.assert_frame_equal(mdf_values, nominal_run.values, rtol=1e-9)


def test_worker_fmu_failure_is_reported_not_a_traceback(cases: dict[str, Path]) -> None:
    with copy_of(cases["nominal"], "bad-start-value") as folder:
        text = (folder / "case.toml").read_text()
        # a physically impossible vehicle: the FMU refuses to initialise in every worker
        text = text.replace(
            "start_values = { mu_tread = 0.45",
            "start_values = { wheel_radius = -1.0, mu_tread = 0.45",
        )
        (folder / "case.toml").write_text(text)
        result = runner.invoke(app, ["run", str(folder), "--workers", "2"])
        assert result.exit_code == 3, result.output
        assert "ExitInitializationMode" in result.output
        assert not (folder / "runs").exists()


@pytest.mark.slow
def test_csv_and_parquet_files_give_the_same_values(
    cases: dict[str, Path], nominal_run: SharedRun
) -> None:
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
        # %.17g round-trips every float64 exactly
        pd.testing.assert_frame_equal(csv_values, nominal_run.values, rtol=1e-12)


@pytest.mark.slow
def test_per_section_draws_give_one_case_whatever_the_workers(tmp_path: Path) -> None:
    """A recipe with draws = "per-section", scatter and sensor noise: its truth runs on
    the local pool give the same case, bit for bit, on 1 worker (sections in order) and
    on 2 (interleaved); its measurements differ from the same recipe's sequential draws
    (other random numbers, the same tracks), and the case checks clean."""
    recipe = RECIPE.format(name="drawn", fmu=ROOT / "fmus" / "RailCoach" / "fmi2", truth="")
    recipe = recipe.replace("seed = 7\n", 'seed = 7\ndraws = "per-section"\n')
    recipe += "[scatter]\nmu_tread = 0.08\n\n[sensor]\nnoise_fraction = 0.03\n"
    (tmp_path / "per-section.toml").write_text(recipe)
    (tmp_path / "sequential.toml").write_text(recipe.replace('draws = "per-section"\n', ""))
    one = synthesize_case(tmp_path / "per-section.toml", tmp_path / "w1", workers=1).root
    two = synthesize_case(tmp_path / "per-section.toml", tmp_path / "w2", workers=2).root
    seq = synthesize_case(tmp_path / "sequential.toml", tmp_path / "seq").root
    assert check_case(load_case(two)).problems == []
    names = sorted(p.name for p in (one / "measured").glob("*.parquet"))
    assert len(names) == 12
    differs = 0
    for name in names:
        a = pd.read_parquet(one / "measured" / name)
        pd.testing.assert_frame_equal(a, pd.read_parquet(two / "measured" / name), check_exact=True)
        differs += not a.equals(pd.read_parquet(seq / "measured" / name))
        pd.testing.assert_frame_equal(
            pd.read_parquet(one / "track" / name), pd.read_parquet(seq / "track" / name)
        )
    assert differs == len(names)


@pytest.mark.slow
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


def test_interrupted_writing_of_the_run_folder_leaves_nothing(
    cases: dict[str, Path], nominal_run: SharedRun, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Ctrl-C while the run folder is being written (after the values, before method2.csv):
    exit 130, no run folder, no partial folder beside it."""
    import railval.pipeline
    from railval.method2 import score
    from railval.method2.result import Method2Result
    from railval.pipeline import RunResult

    written: list[str] = []

    def fake_run(case: object, fmu_path: Path, *_args: object, **_kw: object) -> RunResult:
        table = nominal_run.values
        return RunResult(case, table, score(table, case.profile), {}, fmu_path=fmu_path)  # type: ignore[arg-type,attr-defined]

    def interrupted_csv(self: Method2Result, path: Path) -> None:
        written.extend(p.name for p in Path(path).parent.iterdir())
        raise KeyboardInterrupt  # as Ctrl-C in the middle of the writing

    monkeypatch.setattr(railval.pipeline, "run_case", fake_run)
    monkeypatch.setattr(Method2Result, "to_csv", interrupted_csv)
    with copy_of(cases["nominal"], "interrupted") as folder:
        result = runner.invoke(app, ["run", str(folder)])
        assert result.exit_code == 130, result.output
        assert "interrupted" in result.output
        assert "Traceback" not in result.output
        assert "characteristic_values.parquet" in written  # it was inside the writing
        assert list((folder / "runs").iterdir()) == []  # no bag, no partial folder


@pytest.mark.slow
def test_interrupt_during_the_simulations_stops_the_workers_and_leaves_nothing(
    cases: dict[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Ctrl-C arriving while a 2-worker pool simulates: exit 130, the pending sections are
    dropped, no run folder and no unpacked FMU left in the temporary directory."""
    from railval.execution.local import LocalExecutor

    original = LocalExecutor._outcomes

    def interrupted(self: LocalExecutor, *args: Any) -> Any:
        stream = original(self, *args)
        yield next(stream)
        raise KeyboardInterrupt

    monkeypatch.setattr(LocalExecutor, "_outcomes", interrupted)
    before = temp_leftovers()
    with copy_of(cases["nominal"], "interrupted-sim") as folder:
        result = runner.invoke(app, ["run", str(folder), "--workers", "2"])
        assert result.exit_code == 130, result.output
        assert "Traceback" not in result.output
        assert not (folder / "runs").exists()
    assert not temp_leftovers() - before  # nothing new (other sessions may remove theirs)


@pytest.mark.slow
def test_dead_worker_costs_its_section_only(
    cases: dict[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A worker killed by its FMU (here: it exits abruptly in one section) fails that
    section with the reason; the others are scored, the verdict is incomplete, exit 3,
    never a traceback; the run record names the section; nothing is left in the temp
    directory."""
    import railval.execution.worker

    real = railval.execution.worker.simulate_section

    def crashing(case: Any, section: Any, fmu: Any, track: Any = None) -> Any:
        if section.id == "Z2S01":
            os._exit(70)  # as a crash in the FMU's native code would end the worker
        return real(case, section, fmu, track)

    monkeypatch.setattr(railval.execution.worker, "simulate_section", crashing)
    before = temp_leftovers()
    with copy_of(cases["nominal"], "dead-worker") as folder:
        result = runner.invoke(app, ["run", str(folder), "--workers", "2"], env={"COLUMNS": "300"})
        assert result.exit_code == 3, result.output
        assert (
            "section Z2S01 could not be simulated: the FMU ended its process (exit status 70)"
            in result.output
        )
        assert "verdict: incomplete" in result.output
        assert "Traceback" not in result.output
        (run,) = list((folder / "runs").iterdir())
        record = record_of(run)
        assert list(record["failed_sections"]) == ["Z2S01"]
        values = pd.read_parquet(outputs(run) / "characteristic_values.parquet")
        assert len(set(values["section"])) == 11 and "Z2S01" not in set(values["section"])
    assert not temp_leftovers() - before  # nothing new (other sessions may remove theirs)


def test_fmu_larger_than_the_extraction_limit_is_refused(
    cases: dict[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("RAILVAL_FMU_MAX_MB", "0.01")
    before = temp_leftovers()
    with copy_of(cases["nominal"], "big-fmu") as folder:
        for command in (["case", "check", str(folder)], ["run", str(folder)]):
            result = runner.invoke(app, command)
            assert result.exit_code == 2, result.output
            assert "more than railval unpacks (0.01 MiB; set RAILVAL_FMU_MAX_MB" in result.output
        assert not (folder / "runs").exists()
    assert not temp_leftovers() - before  # nothing new (other sessions may remove theirs)


@pytest.mark.slow
def test_section_shorter_than_its_zone_is_a_warning_kept_as_evidence(
    cases: dict[str, Path],
) -> None:
    """Rule section_length is a warning in the shipped profile: case check shows it and
    passes, the run prints it and keeps it in run.json (the same text both times)."""
    message = "section Z1S01: 120 m long; zone 1 requires at least 250 m (rule section_length)"
    with copy_of(cases["nominal"], "short-section") as folder:
        sections = pd.read_csv(folder / "sections.csv", dtype={"id": str})
        sections.loc[0, "end_m"] = sections.loc[0, "start_m"] + 120.0
        sections.to_csv(folder / "sections.csv", index=False)
        check = runner.invoke(app, ["case", "check", str(folder)], env={"COLUMNS": "200"})
        assert check.exit_code == 0, check.output
        assert f"standard compliance: {message}" in check.output
        run = runner.invoke(app, ["run", str(folder), "--workers", "2"], env={"COLUMNS": "200"})
        assert run.exit_code == 0, run.output
        assert f"standard compliance: {message}" in run.output
        (record,) = list((folder / "runs").iterdir())
        assert message in record_of(record)["warnings"]


@pytest.mark.slow
def test_user_profile_is_used_whatever_its_file_name(cases: dict[str, Path]) -> None:
    """A profile file named myprofile.TOML (strict limits) is the profile of the run: the
    nominal case (differences about 1e-14) is then not validated, exit 1; never the
    shipped default in its place."""
    strict = "".join(
        f"[quantities.{q}.limits]\nmean = {{ value = 1e-30 }}\nstd = {{ value = 1e-30 }}\n"
        for q in ("y_q_max", "q_qst")
    )
    with copy_of(cases["nominal"], "strict-profile") as folder:
        (folder / "myprofile.TOML").write_text(strict)
        _edit(
            folder / "case.toml", 'profile = "en14363-2016-method2"', 'profile = "myprofile.TOML"'
        )
        case = load_case(folder)
        assert case.profile.quantities["q_qst"].limit_mean.value == 1e-30
        assert case.profile.quantities["q_qst"].limit_mean.status == "user"
        result = runner.invoke(app, ["run", str(folder), "--workers", "2", "--no-save"])
        assert result.exit_code == 1, result.output
        assert "verdict: not validated" in result.output


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            ("sections_per_zone = [3, 3, 3, 3]\n", ""),
            "recipe.sections_per_zone: missing (required)",
        ),
        (
            ("sections_per_zone =", "sectons_per_zone ="),
            "recipe.sectons_per_zone: unknown key; did you mean 'sections_per_zone'?",
        ),
        (("[truth]", "[truht]"), "truht: unknown key; did you mean 'truth'?"),
        (
            ("cant_mm = [0.0, 100.0, 130.0, 150.0]", "cant_mm = [0.0, 100.0]"),
            "recipe.cant_mm: 2 value(s) for 4 zones",
        ),
    ],
)
def test_bad_recipe_is_reported_and_writes_nothing(
    tmp_path: Path, edit: tuple[str, str], message: str
) -> None:
    from case_helpers import RECIPE

    text = RECIPE.format(name="bad", fmu=ROOT / "fmus" / "RailCoach" / "fmi2", truth="")
    assert edit[0] in text
    (tmp_path / "bad.toml").write_text(text.replace(edit[0], edit[1]))
    result = runner.invoke(
        app, ["synth", str(tmp_path / "bad.toml"), "--out", str(tmp_path / "out")]
    )
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert "Traceback" not in result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


@pytest.mark.slow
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
