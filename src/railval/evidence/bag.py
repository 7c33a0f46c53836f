"""Writing a run's evidence: every run an immutable BagIt bag.

A run folder ``CASE/runs/<UTC timestamp>-<short id>/`` is a BagIt bag (RFC 8493, written
with the ``bagit`` library; ``docs/evidence.md``)::

    bagit.txt  bag-info.txt  manifest-sha256.txt  tagmanifest-sha256.txt
    data/provenance.json           what ran, with what, where, when (no absolute path)
    data/inputs/case.toml          the case as used (fmu.path and case.profile: the bag's copies)
    data/inputs/sections.csv, track/, measured/
    data/inputs/profile.toml       the effective profile (every value, status, source)
    data/inputs/fmu/<name>.fmu     the FMU file that ran
    data/outputs/characteristic_values.csv/.parquet, method2.json/.csv, robustness.json
    data/outputs/simulated/<section>.parquet, simulated/units.json
    data/outputs/logs/<section>.log   what a section's run said: the FMU's log lines,
                                   its process's stdout/stderr, the failure (where any)
    data/outputs/report.html       the self-contained report

It is written under a temporary name and renamed when complete; an earlier run is never
touched; with a key it is signed before the rename (:mod:`railval.evidence.sign`). The
bag's ``data/inputs`` is itself a case folder that loads and runs as it is.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import sys
import tomllib
import uuid
import zipfile
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

from railval import __version__
from railval.errors import InputError
from railval.io import atomic_directory, json_safe
from railval.record import RunRecord, relative_name, sha256

if TYPE_CHECKING:
    from railval.case import Case
    from railval.pipeline import RunResult


# -- writing ---------------------------------------------------------------------------


def write_bag(
    result: RunResult,
    *,
    command: list[str] | None = None,
    zip_copy: bool = False,
    sign_key: Path | None = None,
    parent: Path | None = None,
    name: str | None = None,
) -> Path:
    """Archive a run as a new bag ``CASE/runs/<UTC timestamp>-<short id>`` (``parent``,
    ``name``: another folder and name, e.g. a variant's inside a sweep's bag).

    Returns
    -------
    Path
        The bag; with ``sign_key`` (a private key of
        ``railval keygen``) signed; with ``zip_copy``, a single-file copy ``<bag>.zip``
        is written beside it.
    """
    import bagit  # type: ignore[import-untyped]

    from railval.evidence.report import write_report
    from railval.evidence.sign import _private_key, sign_bag

    if sign_key is not None:
        _private_key(Path(sign_key))  # an unusable key is refused before anything is written

    case = result.case
    ended = datetime.now(UTC)
    stamp = utc_stamp(ended)
    name = name or f"{stamp}-{uuid.uuid4().hex[:8]}"
    runs = parent or case.root / "runs"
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
        # every payload file, so that verify can tell one added later (and re-hashed)
        provenance["files"] = sorted(
            [p.relative_to(partial).as_posix() for p in partial.rglob("*") if p.is_file()]
            + ["outputs/report.html"]
        )
        (partial / "provenance.json").write_text(
            json.dumps(json_safe(provenance), indent=2, ensure_ascii=False) + "\n",
            encoding="utf-8",
        )
        write_report(partial, outputs / "report.html", result.display or None)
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
        if sign_key is not None:
            sign_bag(partial, Path(sign_key))
    if zip_copy:
        pack(target)
    return target


def utc_stamp(when: datetime | None = None) -> str:
    """``when`` (default now) as a run folder's name starts: UTC, to the microsecond."""
    return (when or datetime.now(UTC)).strftime("%Y%m%dT%H%M%S%fZ")


def _copy_inputs(result: RunResult, inputs: Path) -> None:
    case = result.case
    inputs.mkdir()
    fmu = result.fmu_path or case.fmu_path
    fmu_name = fmu.name if fmu.is_file() else f"{fmu.name}.fmu"
    (inputs / "case.toml").write_text(_bag_case_toml(case, fmu_name), encoding="utf-8")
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
    (inputs / "fmu").mkdir()
    if fmu.is_file():
        shutil.copy2(fmu, inputs / "fmu" / fmu.name)
    else:  # an unpacked FMU folder: archived as the .fmu it is
        from railval.fmu.package import fmu_bytes

        (inputs / "fmu" / fmu_name).write_bytes(fmu_bytes(fmu))


def _bag_case_toml(case: Case, fmu_name: str) -> str:
    """The case's case.toml with ``fmu.path`` and ``case.profile`` pointing to the bag's
    own FMU and effective profile (no path of this machine in the bag; the bag's inputs
    load as a case) and ``fmu.start_values`` the ones the run used (a sweep's variant
    sets its own). The rest as written (comments and layout are not kept)."""
    import tomli_w

    config = tomllib.loads((case.root / "case.toml").read_text(encoding="utf-8"))
    config.setdefault("fmu", {})["path"] = f"fmu/{fmu_name}"
    config.setdefault("case", {})["profile"] = "profile.toml"
    if case.start_values or "start_values" in config["fmu"]:
        config["fmu"]["start_values"] = dict(case.start_values)
    recipe = config.get("synthetic", {}).get("recipe")
    if isinstance(recipe, str):  # a recipe may name its FMU by an absolute path
        import re

        config["synthetic"]["recipe"] = re.sub(
            r"([\"'])((?:/|[A-Za-z]:[\\/])[^\"'\n]*)\1",
            lambda m: m[1] + Path(m[2]).name + m[1],
            recipe,
        )
    return (
        "# the case as run, written by railval into its run's bag: fmu.path and "
        "case.profile name the bag's copies\n" + tomli_w.dumps(config)
    )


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
        start_method=result.start_method,
        settings=result.settings.to_dict(),
        workers=result.workers,
        timings_s=result.timings.as_dict(),
        created_utc=stamp,
        relaxed_design_rules=list(result.method2.relaxed_design_rules),
        section_logs={
            sid: {
                "fmu_log": g.fmu_counts,
                "warnings": g.warnings,
                "errors": g.errors,
                "output_chars": len(g.output),
            }
            for sid, g in result.section_logs.items()
            if g.fmu_counts or g.output
        },
    )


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
    logs = [g for g in result.section_logs.values() if not g.empty]
    if logs:
        (outputs / "logs").mkdir()
        for g in logs:
            (outputs / "logs" / f"{g.section}.log").write_text(g.text(), encoding="utf-8")
    result.method2.to_json(outputs / "method2.json")
    result.method2.to_csv(outputs / "method2.csv")
    (outputs / "robustness.json").write_text(
        json.dumps(json_safe([robustness_dict(r) for r in result.robustness]), indent=2) + "\n",
        encoding="utf-8",
    )


def robustness_dict(r: Any) -> dict[str, Any]:
    """A robustness line of a run as JSON-ready values."""
    return {
        "per_zone": r.per_zone,
        "combinations": r.combinations,
        "evaluated": r.evaluated,
        "exact": r.exact,
        "seed": r.seed,
        "share_validated": r.share,
        "ci95": [r.ci_low, r.ci_high],
    }


def _dependencies() -> dict[str, str]:
    """Versions of railval's dependencies and of what they pull in, as installed."""
    versions: dict[str, str] = {}
    for dist in metadata.distributions():
        name = dist.metadata["Name"]
        if name:
            versions[name.lower()] = dist.version
    return dict(sorted(versions.items()))


def relative_command(argv: list[str], case_root: Path) -> list[str]:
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
    started = ended.timestamp() - result.timings.stages_s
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
            "solver": _solver_settings(result),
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
        "command": relative_command(argv, case.root),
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


def _solver_settings(result: RunResult) -> dict[str, Any]:
    """The solver as run (``as_run``: each distinct setting the engines reported, with its
    sections) and the track inputs' interpolation."""
    input_interpolation = result.case.input_interpolation
    return {
        "as_run": [dict(group) for group in result.solver],
        "input_interpolation": input_interpolation
        + (
            " (monotone cubic Hermite through the samples, PCHIP slopes: C1)"
            if input_interpolation == "cubic"
            else " between samples"
        ),
    }


def pack(bag: Path) -> Path:
    """A single-file copy ``<bag>.zip`` of a bag (for sending); written atomically."""
    from railval.io import atomic_path

    target = bag.with_name(bag.name + ".zip")
    with atomic_path(target) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as archive:
        for file in sorted(p for p in bag.rglob("*") if p.is_file()):
            archive.write(file, f"{bag.name}/{file.relative_to(bag).as_posix()}")
    return target
