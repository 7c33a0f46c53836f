"""Audit evidence: every run an immutable BagIt bag that anyone can verify and reproduce.

A run folder ``CASE/runs/<UTC timestamp>-<short id>/`` is a BagIt bag (RFC 8493, written
with the ``bagit`` library; ``docs/evidence.md``)::

    bagit.txt  bag-info.txt  manifest-sha256.txt  tagmanifest-sha256.txt
    data/provenance.json           what ran, with what, where, when (no absolute path)
    data/inputs/case.toml          the case as used, verbatim
    data/inputs/sections.csv, track/, measured/
    data/inputs/profile.toml       the effective profile (every value, status, source)
    data/inputs/fmu/<name>.fmu     the FMU file that ran
    data/outputs/characteristic_values.csv/.parquet, method2.json/.csv, robustness.json
    data/outputs/simulated/<section>.parquet, simulated/units.json
    data/outputs/report.html       the self-contained report

It is written under a temporary name and renamed when complete; an earlier run is never
touched. :func:`verify` checks every checksum itself and names each modified, missing or
extra file, then runs the bagit library's own validation; :func:`reproduce` runs the
bag's own inputs again and compares.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import sys
import tempfile
import tomllib
import uuid
import zipfile
from dataclasses import dataclass, field
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

from railval import __version__
from railval.errors import InputError
from railval.io import atomic_directory, json_safe
from railval.record import sha256
from railval.runfolder import values_file

if TYPE_CHECKING:
    from railval.pipeline import RunResult

MANIFEST = "manifest-sha256.txt"
TAG_MANIFEST = "tagmanifest-sha256.txt"
PROVENANCE = "data/provenance.json"


# -- writing ---------------------------------------------------------------------------


def write_bag(
    result: RunResult, *, command: list[str] | None = None, zip_copy: bool = False
) -> Path:
    """Archive a run as a new bag ``CASE/runs/<UTC timestamp>-<short id>``.

    Returns
    -------
    Path
        The bag (also set as ``result.folder``); with ``zip_copy``, a single-file copy
        ``<bag>.zip`` is written beside it.
    """
    import bagit  # type: ignore[import-untyped]

    from railval.report import write_report
    from railval.runfolder import run_record

    case = result.case
    ended = datetime.now(UTC)
    stamp = ended.strftime("%Y%m%dT%H%M%S%fZ")
    name = f"{stamp}-{uuid.uuid4().hex[:8]}"
    runs = case.root / "runs"
    if runs.is_symlink():
        raise InputError("a symbolic link; run folders are written only inside the case", path=runs)
    target = runs / name
    with atomic_directory(target) as partial:
        inputs = partial / "inputs"
        outputs = partial / "outputs"
        _copy_inputs(result, inputs)
        _write_outputs(result, outputs)
        record = run_record(result, stamp)
        provenance = _provenance(result, record.to_dict(), command or sys.argv, ended)
        (partial / "provenance.json").write_text(
            json.dumps(json_safe(provenance), indent=2, ensure_ascii=False) + "\n",
            encoding="utf-8",
        )
        write_report(partial, outputs / "report.html")
        bagit.make_bag(
            str(partial),
            bag_info={
                "Source-Organization": "railval",
                "External-Description": f"railval {__version__} run of case {case.name}",
                "External-Identifier": name,
                "Railval-Case": case.name,
                "Railval-Verdict": result.method2.verdict_text,
                "Railval-Synthetic": "yes" if case.synthetic else "no",
            },
            checksums=["sha256"],
            processes=1,
        )
    result.folder = target
    if zip_copy:
        pack(target)
    return target


def _copy_inputs(result: RunResult, inputs: Path) -> None:
    case = result.case
    inputs.mkdir()
    shutil.copy2(case.root / "case.toml", inputs / "case.toml")
    shutil.copy2(case.root / "sections.csv", inputs / "sections.csv")
    (inputs / "track").mkdir()
    (inputs / "measured").mkdir()
    for section in case.sections:
        source = case.track_file(section)
        shutil.copy2(source, inputs / "track" / source.name)
        if section.recording is None:
            source = case.measured_file(section)
            shutil.copy2(source, inputs / "measured" / source.name)
    for name in sorted({s.recording for s in case.sections if s.recording is not None}):
        source = case.recordings[name].path  # inside the case folder (checked on loading)
        target = inputs / source.relative_to(case.root.resolve())
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(source, target)
    (inputs / "profile.toml").write_text(case.profile.to_toml(), encoding="utf-8")
    fmu = result.fmu_path or case.fmu_path
    (inputs / "fmu").mkdir()
    if fmu.is_file():
        shutil.copy2(fmu, inputs / "fmu" / fmu.name)
    else:  # an unpacked FMU folder: archived as the .fmu it is
        from railval.execution.dask import fmu_bytes

        (inputs / "fmu" / f"{fmu.name}.fmu").write_bytes(fmu_bytes(fmu))


def _write_outputs(result: RunResult, outputs: Path) -> None:
    (outputs / "simulated").mkdir(parents=True)
    result.characteristic.to_csv(outputs / "characteristic_values.csv", index=False)
    result.characteristic.to_parquet(outputs / "characteristic_values.parquet", index=False)
    for sid, frame in result.simulated.items():
        frame.to_parquet(outputs / "simulated" / f"{sid}.parquet")
    units = {"time": "s"} | {
        c: result.units.get(c, "") for f in result.simulated.values() for c in f.columns
    }
    (outputs / "simulated" / "units.json").write_text(
        json.dumps(units, indent=2, ensure_ascii=False) + "\n", encoding="utf-8"
    )
    result.method2.to_json(outputs / "method2.json")
    result.method2.to_csv(outputs / "method2.csv")
    from railval.runfolder import robustness_dict

    (outputs / "robustness.json").write_text(
        json.dumps(json_safe([robustness_dict(r) for r in result.robustness]), indent=2) + "\n",
        encoding="utf-8",
    )


def _dependencies() -> dict[str, str]:
    """Versions of railval's dependencies and of what they pull in, as installed."""
    versions: dict[str, str] = {}
    for dist in metadata.distributions():
        name = dist.metadata["Name"]
        if name:
            versions[name.lower()] = dist.version
    return dict(sorted(versions.items()))


def _relative_command(argv: list[str], case_root: Path) -> list[str]:
    """The command line with paths of this machine replaced by bag-relative names."""
    out = [Path(argv[0]).name] if argv else []
    root = case_root.resolve()
    for arg in argv[1:]:
        path = Path(arg)
        if path.is_absolute() or os.sep in arg:
            resolved = path.resolve()
            out.append("CASE" if resolved == root else path.name)
        else:
            out.append(arg)
    return out


def _provenance(
    result: RunResult, record: dict[str, Any], argv: list[str], ended: datetime
) -> dict[str, Any]:
    from railval.pipeline import fmu_description

    case = result.case
    fmu = result.fmu_path or case.fmu_path
    description = fmu_description(fmu)
    started = ended.timestamp() - sum(
        v for k, v in result.timings.items() if k.endswith("_s") and k != "fmu_wall_s"
    )
    fmu_file = fmu.name if fmu.is_file() else f"{fmu.name}.fmu"
    return {
        "format": "railval provenance 1",
        "record": record,
        "software": {
            "railval": __version__,
            "python": sys.version.split()[0],
            "implementation": platform.python_implementation(),
            "os": platform.platform(),
            "machine": platform.machine(),
            "processor": platform.processor() or platform.machine(),
            "cpu_count": os.cpu_count(),
            "dependencies": _dependencies(),
        },
        "fmu": {
            "file": f"inputs/fmu/{fmu_file}",
            "sha256": record["fmu"]["sha256"],
            "fmi_version": description.fmi_version,
            "model_name": description.model_name,
            "guid_or_token": description.guid,
            "generation_tool": description.generation_tool,
            "interfaces": list(description.interfaces),
            "interface_requested": case.interface,
            "engine_requested": case.engine,
            "engine_used": result.engine_used,
            "options": record["fmu_options"],
            "solver": _solver_settings(),
        },
        "profile": {
            "id": case.profile.id,
            "file": "inputs/profile.toml",
            "origin": record["profile_origin"],
            "values": {
                k: {"value": v.value, "status": v.status, "source": v.source}
                for k, v in case.profile.all_values().items()
            },
        },
        "command": _relative_command(argv, case.root),
        "seeds": {"robustness": result.settings.robustness_seed},
        "started_utc": datetime.fromtimestamp(started, UTC).isoformat(),
        "ended_utc": ended.isoformat(),
        "warnings": list(result.warnings),
        "findings": [
            {"severity": f.severity, "code": f.code, "message": f.message}
            for f in result.method2.findings
        ],
        "failed_sections": dict(result.failed_sections),
        "synthetic": case.synthetic,
    }


def _solver_settings() -> dict[str, Any]:
    from railval.fmu.engine import RunSpec
    from railval.fmu.native_engine import ME_SOLVER_OPTIONS

    spec = RunSpec.__dataclass_fields__
    return {
        "model_exchange": "SUNDIALS CVODE (BDF, dense Newton; railval native engine)",
        "relative_tolerance": spec["relative_tolerance"].default,
        "absolute_tolerance": spec["absolute_tolerance"].default,
        "cvode_options": dict(ME_SOLVER_OPTIONS),
        "co_simulation": "the FMU's own solver, one doStep per output interval",
    }


def pack(bag: Path) -> Path:
    """A single-file copy ``<bag>.zip`` of a bag (for sending); written atomically."""
    from railval.io import atomic_path

    target = bag.with_name(bag.name + ".zip")
    with atomic_path(target) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as archive:
        for file in sorted(p for p in bag.rglob("*") if p.is_file()):
            archive.write(file, f"{bag.name}/{file.relative_to(bag).as_posix()}")
    return target


# -- verifying -------------------------------------------------------------------------


@dataclass
class Verification:
    """What :func:`verify` found: ``problems`` name each file (empty: intact)."""

    bag: str
    files: int = 0
    problems: list[str] = field(default_factory=list)
    bagit_error: str | None = None

    @property
    def intact(self) -> bool:
        """True when every checksum matches and nothing is missing or extra."""
        return not self.problems and self.bagit_error is None


def _manifest(path: Path) -> dict[str, str]:
    entries: dict[str, str] = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.strip():
            digest, name = line.split(None, 1)
            entries[name.strip()] = digest
    return entries


def verify(path: str | Path) -> Verification:
    """Check a bag (folder or zip): every file of its manifests by its own checksum,
    files missing, files added; then the bagit library's validation.

    Raises
    ------
    InputError
        ``path`` is not a bag (or a zip of one).
    """
    path = Path(path)
    if path.is_file() and zipfile.is_zipfile(path):
        with tempfile.TemporaryDirectory(prefix="railval-verify-") as tmp:
            bag = unzip(path, Path(tmp))
            result = verify(bag)
            result.bag = str(path)
            return result
    if not (path / "bagit.txt").is_file() or not (path / MANIFEST).is_file():
        raise InputError(f"not a railval run bag: bagit.txt or {MANIFEST} is missing", path=path)
    result = Verification(bag=str(path))
    listed = _manifest(path / MANIFEST)
    tags = _manifest(path / TAG_MANIFEST) if (path / TAG_MANIFEST).is_file() else {}
    for name, digest in sorted({**listed, **tags}.items()):
        file = path / name
        if not file.is_file():
            result.problems.append(f"missing: {name}")
        elif sha256(file) != digest:
            result.problems.append(f"modified: {name} (SHA-256 differs from the manifest)")
    present = {p.relative_to(path).as_posix() for p in (path / "data").rglob("*") if p.is_file()}
    for name in sorted(present - set(listed)):
        result.problems.append(f"added: {name} (not in the manifest)")
    result.files = len(listed)
    import bagit

    try:
        bagit.Bag(str(path)).validate(processes=1)
    except bagit.BagError as exc:
        result.bagit_error = str(exc).splitlines()[0]
    return result


BAG_MAX_MB = 16384.0  # default limit on a bag zip's unpacked size [MiB]
BAG_MAX_FILES = 1_000_000  # and on its number of files


def unzip(archive: Path, into: Path) -> Path:
    """Unpack a bag's zip (members confined to ``into``, within 16 GiB and a million
    files: ``RAILVAL_BAG_MAX_MB`` / ``RAILVAL_BAG_MAX_FILES``); returns the bag folder."""
    from railval.io import check_zip_limits

    with zipfile.ZipFile(archive) as z:
        check_zip_limits(z, archive, "bag", BAG_MAX_MB, BAG_MAX_FILES)
        names = z.namelist()
        tops = {n.split("/", 1)[0] for n in names}
        for member in names:
            if not (into / member).resolve().is_relative_to(into.resolve()):
                raise InputError(f"zip member {member!r} leads outside", path=archive)
        z.extractall(into)
    if len(tops) != 1:
        raise InputError("not a zipped bag: more than one top-level folder", path=archive)
    return into / tops.pop()


# -- reproducing -----------------------------------------------------------------------

REPRODUCE_TOLERANCE = 1e-9  # of each quantity's std limit: a different CPU or library


@dataclass
class Reproduction:
    """What :func:`reproduce` found."""

    outcome: str  # identical, within tolerance, different
    verdict_archived: str
    verdict_now: str
    largest: list[dict[str, Any]] = field(default_factory=list)
    tolerance: float = REPRODUCE_TOLERANCE


def reproduce(path: str | Path, workers: int = 0) -> Reproduction:
    """Run a bag again from its own payload only (copied to a temporary case folder),
    and compare the characteristic values and the verdict with the archived ones.

    ``identical``: every value equal bit for bit; ``within tolerance``: every difference
    at most 1e-9 of its quantity's std limit (what a different CPU or library build can
    change in floating point; far below any verdict's margin); else ``different``, with
    the largest deviations by quantity, signal and section.
    """
    import pandas as pd

    from railval.pipeline import load_and_check, run_case
    from railval.record import RunSettings

    path = Path(path)
    with tempfile.TemporaryDirectory(prefix="railval-reproduce-") as tmp:
        bag = unzip(path, Path(tmp) / "bag") if path.is_file() else path
        check = verify(bag)
        if not check.intact:
            raise InputError("the bag is not intact; run 'railval verify' for the list", path=path)
        case_dir = Path(tmp) / "case"
        shutil.copytree(bag / "data" / "inputs", case_dir)
        config = tomllib.loads((case_dir / "case.toml").read_text(encoding="utf-8"))
        fmu_file = next((case_dir / "fmu").iterdir())
        config.setdefault("fmu", {})["path"] = f"fmu/{fmu_file.name}"
        config.setdefault("case", {})["profile"] = "profile.toml"
        import tomli_w

        (case_dir / "case.toml").write_text(tomli_w.dumps(config), encoding="utf-8")
        provenance = json.loads((bag / PROVENANCE).read_text(encoding="utf-8"))
        record = provenance["record"]
        archived = pd.read_parquet(values_file(bag))
        case, fmu, checked = load_and_check(case_dir)
        settings = RunSettings.from_dict(record.get("settings", {}))
        settings = RunSettings(
            workers=workers,
            robustness_samples=settings.robustness_samples,
            robustness_seed=settings.robustness_seed,
            save=False,
            section_timeout_s=settings.section_timeout_s,
        )
        now = run_case(case, fmu, settings, check=checked)
    return _compare(archived, now.characteristic, record["verdict"], now.method2.verdict, case)


def _compare(old: Any, new: Any, verdict_old: str, verdict_new: str, case: Any) -> Reproduction:
    import numpy as np

    keys = ["section", "quantity", "signal"]
    merged = old.merge(new, on=keys, how="outer", suffixes=("_archived", "_now"), indicator=True)
    rows = []
    worst_relative = 0.0
    identical = bool((merged["_merge"] == "both").all())
    for _, r in merged.iterrows():
        limit = case.profile.quantities[r["quantity"]].limit_std.value
        for column in ("simulated", "measured"):
            a, b = r.get(f"{column}_archived"), r.get(f"{column}_now")
            same = (a == b) or (np.isnan(a) and np.isnan(b)) if r["_merge"] == "both" else False
            if not same:
                identical = False
                delta = abs(b - a) if r["_merge"] == "both" else float("inf")
                worst_relative = max(worst_relative, delta / limit)
                rows.append(
                    {
                        "quantity": r["quantity"],
                        "signal": r["signal"],
                        "section": r["section"],
                        "value": column,
                        "archived": a,
                        "now": b,
                        "difference": delta,
                        "of_std_limit": delta / limit,
                    }
                )
    rows.sort(key=lambda x: -x["of_std_limit"])
    if identical and verdict_old == verdict_new:
        outcome = "identical"
    elif worst_relative <= REPRODUCE_TOLERANCE and verdict_old == verdict_new:
        outcome = "within tolerance"
    else:
        outcome = "different"
    return Reproduction(outcome, verdict_old, verdict_new, rows[:10])
