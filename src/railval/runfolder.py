"""Run folders (``CASE/runs/<UTC timestamp>-<id>/``): the run record, and reading runs back.

Each run folder is a BagIt bag written by :mod:`railval.evidence` (layout there and in
``docs/evidence.md``); its ``data/provenance.json`` holds the :class:`RunRecord` under
``record``. Run folders of the flat layout written before (``run.json`` and the outputs
at the top) are still read.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pandas as pd

from railval import __version__
from railval.errors import InputError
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
        robustness=[robustness_dict(r) for r in result.robustness],
        warnings=list(result.warnings),
        failed_sections=dict(result.failed_sections),
        executor=result.executor,
        settings=result.settings.to_dict(),
        timings_s=dict(result.timings),
        created_utc=stamp,
        relaxed_design_rules=list(result.method2.relaxed_design_rules),
    )


def robustness_dict(r: Any) -> dict[str, Any]:
    return {
        "per_zone": r.per_zone,
        "combinations": r.combinations,
        "evaluated": r.evaluated,
        "exact": r.exact,
        "seed": r.seed,
        "share_validated": r.share,
        "ci95": [r.ci_low, r.ci_high],
    }


def write_run_folder(
    result: RunResult, *, command: list[str] | None = None, zip_copy: bool = False
) -> Path:
    """Archive the run as a new BagIt bag in ``CASE/runs/`` (:func:`railval.evidence.write_bag`);
    an earlier run folder is never touched."""
    from railval.evidence import write_bag

    return write_bag(result, command=command, zip_copy=zip_copy)


def values_file(run: Path) -> Path:
    """A run folder's characteristic values (a bag's ``data/outputs/``, or the flat
    layout of runs written before railval archived bags)."""
    bagged = run / "data" / "outputs" / VALUES
    return bagged if bagged.is_file() else run / VALUES


def newest_run(case_folder: Path) -> Path:
    """The newest complete run folder of a case (names start with UTC time stamps)."""
    runs = sorted(
        p
        for p in (case_folder / "runs").glob("*")
        if p.is_dir() and not p.name.startswith(".") and values_file(p).is_file()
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
    if not values_file(run).is_file():
        raise InputError(f"not a run folder: {VALUES} is missing", path=run)
    bagged = (run / "data" / "provenance.json").is_file()
    try:
        table = pd.read_parquet(values_file(run))
        if bagged:
            meta = json.loads((run / "data" / "provenance.json").read_text(encoding="utf-8"))
            meta = meta["record"]
        else:
            meta = json.loads((run / "run.json").read_text(encoding="utf-8"))
    except (OSError, ValueError, KeyError) as exc:
        raise InputError(f"cannot read the run folder: {exc}", path=run) from exc
    if bagged:  # the effective profile the run used, archived with it
        profile = load_profile(run / "data" / "inputs" / "profile.toml")
    elif (run.parent.parent / "case.toml").is_file():
        from railval.case import load_case

        profile = load_case(run.parent.parent).profile
    else:
        profile = load_profile(base=str(meta.get("profile", "en14363-2016-method2")))
    return str(meta.get("case", run.name)), table, profile
