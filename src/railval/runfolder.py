"""Run folders (``CASE/runs/<UTC timestamp>-<id>/``): reading runs back for the study.

Each run folder is a BagIt bag written by :mod:`railval.evidence` (layout there and in
``docs/evidence.md``); its ``data/provenance.json`` holds the run record under
``record``. Run folders of the flat layout written before (``run.json`` and the outputs
at the top) are still read.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import pandas as pd

from railval.errors import InputError
from railval.profile import Profile, load_profile

if TYPE_CHECKING:
    pass

VALUES = "characteristic_values.parquet"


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
