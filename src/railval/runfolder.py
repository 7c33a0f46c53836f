"""Run folders (``CASE/runs/<UTC timestamp>/``): writing a run's results, reading them back.

A run folder is written under a temporary name beside its final one and renamed when
complete (:func:`railval.io.atomic_directory`), so that an interrupted or failed run
leaves nothing behind::

    run.json                        the RunRecord (railval.record)
    characteristic_values.csv/.parquet
    method2.json, method2.csv
    simulated/<section>.parquet     FMU outputs over the section proper (time [s])
    simulated/units.json            unit of every simulated column, as the FMU declares it
"""

from __future__ import annotations

import json
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pandas as pd

from railval import __version__
from railval.errors import InputError
from railval.io import atomic_directory
from railval.profile import Profile, load_profile
from railval.record import RunRecord, relative_name, sha256

if TYPE_CHECKING:
    from railval.pipeline import RunResult

VALUES = "characteristic_values.parquet"


def run_record(result: RunResult, stamp: str) -> RunRecord:
    """The :class:`~railval.record.RunRecord` of a run (no absolute path in it)."""
    case = result.case
    fmu = result.fmu_path or case.fmu_path
    origin = [
        o if o.startswith("railval:") else relative_name(Path(o), case.root)
        for o in case.profile.origin
    ]
    return RunRecord(
        railval_version=__version__,
        case=case.name,
        synthetic=case.synthetic,
        fmu={"file": relative_name(fmu, case.root), "sha256": sha256(fmu)},
        interface=case.interface,
        engine=case.engine,
        engine_used=result.engine_used,
        fmu_options={
            k: v for k, v in case.fmu_options().items() if k not in ("interface", "engine")
        }
        | {"speed_parameter": case.speed_parameter},
        profile=case.profile.id,
        profile_origin=origin,
        provisional_limits=list(result.method2.provisional_limits),
        verdict=result.method2.verdict,
        robustness=[_robustness(r) for r in result.robustness],
        warnings=list(result.warnings),
        failed_sections=dict(result.failed_sections),
        executor=result.executor,
        settings=result.settings.to_dict(),
        timings_s=dict(result.timings),
        created_utc=stamp,
    )


def _robustness(r: Any) -> dict[str, Any]:
    return {
        "per_zone": r.per_zone,
        "combinations": r.combinations,
        "evaluated": r.evaluated,
        "exact": r.exact,
        "seed": r.seed,
        "share_validated": r.share,
        "ci95": [r.ci_low, r.ci_high],
    }


def write_run_folder(result: RunResult) -> Path:
    """Write the run's results into a new ``CASE/runs/<UTC timestamp>``, atomically;
    an earlier run folder is never touched."""
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S%fZ")
    target = result.case.root / "runs" / stamp
    with atomic_directory(target) as partial:
        (partial / "simulated").mkdir()
        result.characteristic.to_csv(partial / "characteristic_values.csv", index=False)
        result.characteristic.to_parquet(partial / VALUES, index=False)
        for sid, frame in result.simulated.items():
            frame.to_parquet(partial / "simulated" / f"{sid}.parquet")
        units = {"time": "s"} | {
            c: result.units.get(c, "") for f in result.simulated.values() for c in f.columns
        }
        (partial / "simulated" / "units.json").write_text(
            json.dumps(units, indent=2, ensure_ascii=False) + "\n", encoding="utf-8"
        )
        result.method2.to_json(partial / "method2.json")
        result.method2.to_csv(partial / "method2.csv")
        record = run_record(result, stamp)
        (partial / "run.json").write_text(
            json.dumps(record.to_dict(), indent=2, ensure_ascii=False) + "\n", encoding="utf-8"
        )
    result.folder = target
    return target


def newest_run(case_folder: Path) -> Path:
    """The newest complete run folder of a case (names are UTC time stamps)."""
    runs = sorted(
        p for p in (case_folder / "runs").glob("*") if p.is_dir() and (p / VALUES).is_file()
    )
    if not runs:
        raise InputError(
            "the case has no run folder yet: run 'railval run' on it first", path=case_folder
        )
    return runs[-1]


def characteristic_values(path: str | Path) -> tuple[str, pd.DataFrame, Profile]:
    """A run's name, characteristic values and validation profile.

    ``path`` is a run folder, or a case folder (its newest run). The profile is the
    case's (``case.toml``), else the shipped one named in ``run.json``.

    Raises
    ------
    InputError
        No such folder, no run, or unreadable files.
    """
    path = Path(path)
    if not path.is_dir():
        raise InputError("no such run or case folder", path=path)
    run = newest_run(path) if (path / "case.toml").is_file() else path
    if not (run / VALUES).is_file():
        raise InputError(f"not a run folder: {VALUES} is missing", path=run)
    try:
        table = pd.read_parquet(run / VALUES)
        meta = json.loads((run / "run.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read the run folder: {exc}", path=run) from exc
    case_folder = run.parent.parent
    if (case_folder / "case.toml").is_file():
        from railval.case import load_case

        profile = load_case(case_folder).profile
    else:
        profile = load_profile(base=str(meta.get("profile", "en14363-2016-method2")))
    return str(meta.get("case", run.name)), table, profile
