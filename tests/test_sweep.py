"""railval sweep: variants of a case's FMU parameters, each equal to a plain run of the
case with those start values, the known direction of a quantity, and the bisection for
the value where the verdict changes."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from case_helpers import copy_of, outputs, record_of
from conftest import SharedRun
from railval.cli import app

runner = CliRunner()


def _sweep(*args: str) -> tuple[int, dict]:  # type: ignore[type-arg]
    result = runner.invoke(app, ["sweep", *args, "--json"], env={"COLUMNS": "200"})
    assert "Traceback" not in result.output, result.output
    return result.exit_code, json.loads(result.output) if result.exit_code in (0, 3) else {}


@pytest.fixture(scope="module")
def swept(cases: dict[str, Path]) -> Iterator[tuple[Path, int, dict]]:  # type: ignore[type-arg]
    """mu_tread 0.3 and 0.45 (the case's own) swept on a copy of the nominal case, 2
    workers, archived: the copy, the exit code and the --json output."""
    with copy_of(cases["nominal"], "sweep-mu") as folder:
        code, got = _sweep(str(folder), "--set", "mu_tread=0.3,0.45", "--workers", "2")
        yield folder, code, got


@pytest.mark.slow
def test_lower_tread_friction_lowers_y_q_and_each_variant_is_a_plain_run(
    cases: dict[str, Path],
    nominal_run: SharedRun,
    swept: tuple,  # type: ignore[type-arg]
) -> None:
    """mu_tread 0.3 and 0.45 (the case's own) on the nominal case: the curving wheels'
    quasi-static Y/Q falls with the lower tread friction (the creep forces that steer
    the leading wheelset are smaller; the vehicle tests show the same trend); the 0.45
    variant's values equal the session's plain run bit for bit, the 0.3 variant's equal a
    plain `railval run` of a copy whose case.toml says 0.3 (both variants ran on one
    pool, their sections side by side), and its bag holds 0.3."""
    folder, code, got = swept
    assert code == 0, got
    low, same = got["variants"]
    assert low["values"] == {"mu_tread": 0.3} and same["values"] == {"mu_tread": 0.45}
    bags = {v["values"]["mu_tread"]: Path(v["bag"]) for v in got["variants"]}
    sweep_bag = Path(got["sweep_bag"])
    assert sweep_bag.parent == folder / "runs" and "-sweep-" in sweep_bag.name
    assert [p.parent for p in bags.values()] == [sweep_bag / "data" / "variants"] * 2
    assert sorted(p.name for p in (folder / "runs").iterdir()) == [sweep_bag.name]
    values = {
        mu: pd.read_parquet(outputs(bag) / "characteristic_values.parquet")
        for mu, bag in bags.items()
    }
    pd.testing.assert_frame_equal(values[0.45], nominal_run.values, check_exact=True)
    # and what it archives beside the values: the same warnings as a plain run
    assert record_of(bags[0.45])["warnings"] == record_of(nominal_run.run)["warnings"]
    y_q = {
        mu: frame[(frame["quantity"] == "y_q_qst") & (frame["zone"] >= 3)]["simulated"]
        for mu, frame in values.items()
    }
    assert y_q[0.3].mean() < y_q[0.45].mean() - 0.01
    assert "mu_tread = 0.3" in (bags[0.3] / "data" / "inputs" / "case.toml").read_text()
    with copy_of(cases["nominal"], "plain-mu") as plain_folder:
        toml = plain_folder / "case.toml"
        toml.write_text(toml.read_text().replace("mu_tread = 0.45", "mu_tread = 0.3", 1))
        plain = runner.invoke(app, ["run", str(plain_folder), "--workers", "2"])
        assert plain.exit_code in (0, 1), plain.output
        (run,) = list((plain_folder / "runs").iterdir())
        expected = pd.read_parquet(outputs(run) / "characteristic_values.parquet")
    pd.testing.assert_frame_equal(values[0.3], expected, check_exact=True)


@pytest.mark.slow
def test_the_sweep_bag_verifies_reproduces_and_holds_its_table(
    swept: tuple,  # type: ignore[type-arg]
) -> None:
    """The sweep's one bag: intact; reproduced identically, variant by variant; each
    variant's folder a run bag that verifies on its own; its table (sweep.json, .csv)
    and the report's chart data equal what each variant's own method2.json says."""
    from railval.evidence.sweep_bag import chart_series

    _, code, got = swept
    assert code == 0, got
    bag = Path(got["sweep_bag"])
    checked = runner.invoke(app, ["verify", str(bag)])
    assert checked.exit_code == 0, checked.output
    assert ": intact" in checked.output
    for v in got["variants"]:
        alone = runner.invoke(app, ["verify", v["bag"]])
        assert alone.exit_code == 0, alone.output
    again = runner.invoke(app, ["reproduce", str(bag)])
    assert again.exit_code == 0, again.output
    assert again.output.count("identical") == 3, again.output  # two variants and the whole
    assert "reproduced: identical (2 variants of the sweep)" in again.output
    table = json.loads((bag / "data" / "sweep.json").read_text())
    assert table["format"] == "railval sweep 1" and table["synthetic"] is True
    assert [v["bag"] for v in table["variants"]] == ["variants/01", "variants/02"]
    csv = pd.read_csv(bag / "data" / "sweep.csv")
    x_name, series = chart_series(table)
    assert x_name == "mu_tread"
    for v in table["variants"]:
        method2 = json.loads((bag / "data" / v["bag"] / "data/outputs/method2.json").read_text())
        mu = v["values"]["mu_tread"]
        for q in method2["quantities"]:
            row = csv[(csv["variant"] == v["bag"]) & (csv["quantity"] == q["quantity"])]
            assert float(row["normalised_mean"].iloc[0]) == q["normalised_mean"]
            assert float(row["normalised_std"].iloc[0]) == q["normalised_std"]
            (point,) = [p for p in series[q["symbol"]][""] if p[0] == mu]
            assert point[1:] == (q["normalised_mean"], q["normalised_std"])
    report = (bag / "data" / "report.html").read_text()
    assert report.count("<svg") == len(series) and "SYNTHETIC" in report
    # what takes a run names a sweep's bag as such
    refused = runner.invoke(app, ["diagnose", str(bag)])
    assert refused.exit_code == 2, refused.output
    assert "a sweep's bag, not a run's" in refused.output


def _rehash(bag: Path) -> None:
    import bagit  # type: ignore[import-untyped]

    bagit.Bag(str(bag)).save(manifests=True)


@pytest.mark.slow
def test_an_edited_sweep_bag_is_named_even_re_hashed(
    swept: tuple,  # type: ignore[type-arg]
    tmp_path: Path,
) -> None:
    """Edits made after the sweep, each on a fresh copy, with every manifest re-hashed
    (so checksums alone would pass): each is named and the bag is not intact."""
    import shutil

    _, _, got = swept
    source = Path(got["sweep_bag"])

    def edited(name: str, edit) -> str:  # type: ignore[no-untyped-def]
        bag = tmp_path / name
        shutil.copytree(source, bag)
        inner = edit(bag)
        if inner is not None:
            _rehash(inner)
        _rehash(bag)
        result = runner.invoke(app, ["verify", str(bag)], env={"COLUMNS": "300"})
        assert result.exit_code == 1, result.output
        assert "NOT intact" in result.output
        return result.output

    def table(change):  # type: ignore[no-untyped-def]
        """An edit of sweep.json: ``change(table)`` on its parsed JSON."""

        def edit(bag: Path) -> None:
            path = bag / "data" / "sweep.json"
            parsed = json.loads(path.read_text())
            change(parsed)
            path.write_text(json.dumps(parsed))

        return edit

    def mean(t: dict) -> None:  # type: ignore[type-arg]
        t["variants"][0]["quantities"][2]["normalised_mean"] = 0.5

    out = edited("table", table(mean))
    assert "variant variants/01: y_q_max.normalised_mean is 0.5" in out

    def verdict(t: dict) -> None:  # type: ignore[type-arg]
        t["variants"][1]["verdict"] = "not validated"

    out = edited("verdict", table(verdict))
    assert "verdict 'not validated', its run says 'validated'" in out

    def variant_method2(bag: Path) -> Path:
        inner = bag / "data" / "variants" / "02"
        path = inner / "data" / "outputs" / "method2.json"
        result = json.loads(path.read_text())
        result["quantities"][0]["mean"] = 123.0
        path.write_text(json.dumps(result))
        return inner

    out = edited("variant", variant_method2)
    assert "data/variants/02: data/outputs/method2.json: sum_y_max.mean is 123.0" in out

    def added(bag: Path) -> None:
        (bag / "data" / "notes.txt").write_text("added later")

    assert "data/notes.txt: neither a variant's file nor one" in edited("added", added)

    def csv_value(bag: Path) -> None:
        path = bag / "data" / "sweep.csv"
        frame = pd.read_csv(path)
        frame.loc[3, "normalised_std"] = 0.01
        frame.to_csv(path, index=False)

    assert "data/sweep.csv row 5: normalised_std is 0.01" in edited("csv", csv_value)

    def removed(bag: Path) -> None:
        shutil.rmtree(bag / "data" / "variants" / "01")

    assert "data/variants/01: the variant's run bag is missing" in edited("removed", removed)

    def outside(t: dict) -> None:  # type: ignore[type-arg]
        t["variants"][0]["bag"] = "../../.."

    out = edited("outside", table(outside))
    assert "variant 1 names no folder variants/NN ('../../..')" in out

    def not_a_table(t: dict) -> None:  # type: ignore[type-arg]
        t["variants"] = ["x", 1]

    assert "variant 1 names no folder variants/NN (None)" in edited("shape", table(not_a_table))


@pytest.mark.slow
def test_the_boundary_found_lies_between_its_two_verdicts(cases: dict[str, Path]) -> None:
    """Bisection of mu_tread over 0.15 .. 0.45 to 0.05: the verdicts at both ends differ;
    the two values it ends with are at most 0.05 apart and, run again as a plain sweep,
    give the verdicts it stated."""
    with copy_of(cases["nominal"], "sweep-boundary") as folder:
        code, got = _sweep(
            str(folder),
            "--find-boundary",
            "mu_tread=0.15..0.45",
            "--tolerance",
            "0.05",
            "--no-save",
        )
        assert code == 0, got
        b = got["boundary"]
        assert b["found"], b
        assert b["verdict_low"] != b["verdict_high"]
        assert 0.15 <= b["low"] < b["high"] <= 0.45 and b["high"] - b["low"] <= 0.05
        assert len(got["variants"]) <= 2 + 3  # both ends and log2(0.3 / 0.05) steps
        assert not (folder / "runs").exists()  # --no-save
        values = f"mu_tread={b['low']!r},{b['high']!r}"
        code, again = _sweep(str(folder), "--set", values, "--no-save")
        assert code == 0, again
        verdicts = [v["verdict"] for v in again["variants"]]
        assert verdicts == [b["verdict_low"], b["verdict_high"]]


REFUSALS = [
    (["--set", "mu_tred=0.3"], "mu_tred: no FMU parameter 'mu_tred'; did you mean 'mu_tread'"),
    (["--set", "mu_tread=-0.3"], "mu_tread = -0.3: -0.3 is outside the range the FMU declares"),
    (["--set", "mu_tread=nan"], "mu_tread = nan: nan is not a finite number"),
    (["--set", "mu_tread=inf,0.3"], "mu_tread = inf: inf is not a finite number"),
    (["--set", "mu_tread=abc"], "--set mu_tread: 'abc' is not a number or true/false"),
    (["--set", "mu_tread=0.3,0.3"], "--set mu_tread: a value is given twice"),
    (["--set", "mu_tread="], "--set mu_tread: a comma-separated list of values is needed"),
    (["--set", "mu_tread"], "--set 'mu_tread': expected NAME=V1,V2,..."),
    (["--set", "speed=10"], "speed: the speed parameter takes each section's speed"),
    (
        ["--set", "mu_tread=0.3,0.4", "--set", "mu_flange=0.3", "--zip"],
        "--zip needs lists of one length (mu_tread: 2, mu_flange: 1)",
    ),
    ([], "give at least one --set NAME=V1,V2,..."),
    (["--set", "mu_tread=0.3", "--grid", "--zip"], "give --grid or --zip, not both"),
    (["--find-boundary", "mu_tread=0.4..0.2"], "LO and HI must be finite with LO < HI"),
    (["--find-boundary", "mu_tread=0..inf"], "LO and HI must be finite with LO < HI"),
    (["--find-boundary", "mu_tread=0.1..0.4", "--tolerance", "0"], "a positive, finite width"),
    (
        ["--find-boundary", "mu_tread=0.1..0.4", "--set", "mu_flange=0.3,0.4"],
        "with --find-boundary each --set gives one value",
    ),
    (["--find-boundary", "mu_tread=-1..0.4"], "mu_tread = -1: -1 is outside the range"),
    (["--set", "mu_tread=0.3", "--tolerance", "0.1"], "--tolerance goes with --find-boundary"),
    (
        ["--set", "mu_tread=0.3", "--dask-local", "2", "--scheduler", "tcp://x:1"],
        "give --scheduler or --dask-local, not both",
    ),
    (
        ["--find-boundary", "mu_tread=0.1..0.4", "--set", "mu_tread=0.3"],
        "--find-boundary mu_tread: also given with --set",
    ),
]


@pytest.mark.parametrize(("args", "message"), REFUSALS, ids=[" ".join(a) for a, _ in REFUSALS])
def test_what_a_sweep_cannot_set_is_refused_before_anything_runs(
    cases: dict[str, Path], args: list[str], message: str
) -> None:
    with copy_of(cases["nominal"], "sweep-refused") as folder:
        result = runner.invoke(app, ["sweep", str(folder), *args], env={"COLUMNS": "300"})
        assert result.exit_code == 2, result.output
        assert message in result.output, result.output
        assert "Traceback" not in result.output
        assert not (folder / "runs").exists()


def test_a_parameter_the_sections_set_is_refused(cases: dict[str, Path]) -> None:
    with copy_of(cases["nominal"], "sweep-per-section") as folder:
        table = pd.read_csv(folder / "sections.csv")
        table["start:mu_flange"] = 0.4
        table.to_csv(folder / "sections.csv", index=False)
        result = runner.invoke(app, ["sweep", str(folder), "--set", "mu_flange=0.3"])
        assert result.exit_code == 2, result.output
        assert "mu_flange: set per section in sections.csv (start:mu_flange)" in result.output


@pytest.mark.slow
def test_a_sweep_on_a_dask_local_cluster_gives_the_pool_s_values(
    cases: dict[str, Path],
    nominal_run: SharedRun,
    swept: tuple,  # type: ignore[type-arg]
    dask_available: None,
) -> None:
    """mu_tread 0.3 and 0.45 (the case's own) swept on a Dask LocalCluster of 2 workers,
    both variants' sections submitted together: the 0.45 variant's values are the
    session's plain run's on the local pool, the 0.3 variant's the pool sweep's, bit
    for bit."""
    pool = {v["values"]["mu_tread"]: Path(v["bag"]) for v in swept[2]["variants"]}
    with copy_of(cases["nominal"], "sweep-dask") as folder:
        code, got = _sweep(str(folder), "--set", "mu_tread=0.3,0.45", "--dask-local", "2")
        assert code == 0, got
        bags = {v["values"]["mu_tread"]: Path(v["bag"]) for v in got["variants"]}
        values = {
            mu: pd.read_parquet(outputs(bag) / "characteristic_values.parquet")
            for mu, bag in bags.items()
        }
        assert {record_of(bag)["executor"] for bag in bags.values()} == {"dask"}
    pd.testing.assert_frame_equal(values[0.45], nominal_run.values, check_exact=True)
    expected = pd.read_parquet(outputs(pool[0.3]) / "characteristic_values.parquet")
    pd.testing.assert_frame_equal(values[0.3], expected, check_exact=True)


def test_each_variant_runs_with_the_case_check_and_its_own_start_values(
    cases: dict[str, Path], nominal_run: SharedRun, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The pipeline as the sweep calls it (run_cases replaced by a recorder): all
    variants in one call, each the case with the variant's start values and the other
    start values as case.toml has them, each with the case's check (whose warnings a
    plain run archives), in order."""
    import railval.sweep
    from railval.case import CaseCheck
    from railval.method2 import score
    from railval.pipeline import RunResult

    calls: list[list[tuple[dict, object]]] = []  # type: ignore[type-arg]

    def recorder(cases, fmu_path, settings, progress=None, *, executor, checks, on_result):  # type: ignore[no-untyped-def]
        calls.append([(dict(c.start_values), k) for c, k in zip(cases, checks, strict=True)])
        table = nominal_run.values
        return [
            on_result(i, RunResult(c, table, score(table, c.profile), {}, fmu_path=fmu_path))
            for i, c in enumerate(cases)
        ]

    monkeypatch.setattr(railval.sweep, "run_cases", recorder)
    with copy_of(cases["nominal"], "sweep-recorded") as folder:
        code, got = _sweep(str(folder), "--set", "mu_tread=0.3,0.35", "--no-save")
    assert code == 0, got
    (call,) = calls
    assert [c[0]["mu_tread"] for c in call] == [0.3, 0.35]
    assert all(c[0]["mu_flange"] == 0.45 for c in call)
    assert all(isinstance(c[1], CaseCheck) for c in call)
