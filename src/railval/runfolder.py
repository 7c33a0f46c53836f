"""Reading archived run folders (``CASE/runs/<timestamp>/``) back."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from railval.errors import InputError
from railval.profile import Profile, load_profile

VALUES = "characteristic_values.parquet"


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
