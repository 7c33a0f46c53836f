"""Reading a case folder: ``case.toml`` and ``sections.csv`` converted and checked once.

Every key of ``case.toml`` is typed and range-checked, unknown keys are errors with
close-match suggestions, section ids must be safe file names, and every problem is
collected before :class:`~railval.case.CaseError` is raised (``docs/case-format.md``).
The data files of the sections are read by :func:`read_table` and :func:`read_measured`.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from railval.case.model import SECTION_COLUMNS as SECTION_COLUMNS
from railval.case.model import START_PREFIX, Case, CaseError, Section, SignalSpec, inside
from railval.errors import InputError
from railval.profile import DEFAULT_PROFILE, load_profile, shipped_profiles
from railval.schema import Key, safe_id, unknown_key
from railval.schema import read_table as read_keys
from railval.track import CHANNELS
from railval.units import factor

INTERFACES = ("ModelExchange", "CoSimulation")
ENGINES = ("auto", "native", "fmpy")


def _is_sign(value: float) -> str | None:
    return None if value in (1.0, -1.0) else f"must be 1 or -1, got {value!r}"


CASE_SCHEMA: dict[str, dict[str, Key]] = {
    "case": {
        "name": Key(str),
        "description": Key(str, ""),
        "vehicle": Key(str, ""),
        "synthetic": Key(bool, False),
        "profile": Key(str, DEFAULT_PROFILE),
    },
    "fmu": {
        "path": Key(str),
        "interface": Key(str, None, choices=INTERFACES),
        "engine": Key(str, "auto", choices=ENGINES),
        "reuse": Key(str, "fresh", choices=("fresh", "reset")),
        "allow_execution_tool": Key(bool, False),
        "validate": Key(bool, True),
        "start_values": Key(dict, {}),
        "speed_parameter": Key(str, "speed"),
    },
    "simulation": {
        "lead_in_m": Key(float, 150.0, minimum=0.0),
        "lead_out_m": Key(float, 0.0, minimum=0.0),
        "output_rate_hz": Key(float, 200.0, positive=True),
    },
    "measured": {"mdf_raster_s": Key(float, None, positive=True)},
    "wheelsets": {},  # free keys: wheelset name -> offset behind the first one [m]
    "track_inputs": {},  # channel -> FMU input name pattern with {ws}
    "signals": {},  # signal id -> SIGNAL_SCHEMA
    "quantities": {},  # profile quantity id -> list of signal ids
    "synthetic": {"recipe": Key(str, "")},
}

SIGNAL_SCHEMA = {
    "fmu_output": Key(str),
    "fmu_unit": Key(str),
    "measured_column": Key(str),
    "measured_unit": Key(str),
    "sign": Key(float, 1.0, check=_is_sign),
    "fmu_divide_by": Key(str, None),
}


def load_case(root: str | Path) -> Case:
    """Read and check ``case.toml`` and ``sections.csv`` (the data files are checked by
    :func:`railval.case.check_case`).

    Raises
    ------
    CaseError
        Every problem of the configuration at once, each naming the file and key.
    """
    root = Path(root)
    problems: list[str] = []
    config_path = root / "case.toml"
    if not config_path.is_file():
        raise CaseError("not a case folder: case.toml is missing", path=root)
    try:
        config = tomllib.loads(config_path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise CaseError(f"case.toml is not valid TOML: {exc}", path=root) from exc
    for table in config:
        if table not in CASE_SCHEMA:
            problems.append(unknown_key(table, "case.toml: ", list(CASE_SCHEMA)))
    t = {
        name: read_keys(config.get(name, {}), keys, f"case.toml: {name}.", problems)
        for name, keys in CASE_SCHEMA.items()
        if keys
    }
    if "case" not in config:
        problems.append("case.toml: [case] is missing (name = ... is required)")
    profile_ref = t["case"]["profile"]
    try:
        profile = load_profile(**resolve_profile(root, profile_ref))
    except InputError as exc:
        raise CaseError(f"case.toml: case.profile: {exc}", path=root) from exc
    wheelsets = _wheelsets(config.get("wheelsets", {}), problems)
    track_inputs = _track_inputs(config.get("track_inputs", {}), problems)
    signals = _signals(config.get("signals", {}), problems)
    quantities = _quantities(config.get("quantities", {}), signals, profile, problems)
    start_values = _start_values(t["fmu"]["start_values"], "case.toml: fmu.start_values", problems)
    sections = _read_sections(root / "sections.csv", problems)
    if problems:
        raise CaseError("invalid case", path=root, problems=problems)
    return Case(
        root=root,
        name=t["case"]["name"],
        description=t["case"]["description"],
        vehicle=t["case"]["vehicle"],
        synthetic=t["case"]["synthetic"],
        recipe=_recipe(t["synthetic"]["recipe"]),
        profile=profile,
        fmu_path=(root / t["fmu"]["path"]).resolve(),
        interface=t["fmu"]["interface"],
        engine=t["fmu"]["engine"],
        start_values=start_values,
        lead_in_m=t["simulation"]["lead_in_m"],
        lead_out_m=t["simulation"]["lead_out_m"],
        output_rate_hz=t["simulation"]["output_rate_hz"],
        mdf_raster_s=t["measured"]["mdf_raster_s"],
        wheelsets=wheelsets,
        track_inputs=track_inputs,
        signals=signals,
        quantities=quantities,
        sections=tuple(sections),
        reuse=t["fmu"]["reuse"],
        allow_execution_tool=t["fmu"]["allow_execution_tool"],
        validate_fmu=t["fmu"]["validate"],
        speed_parameter=t["fmu"]["speed_parameter"],
        profile_ref=profile_ref,
    )


def resolve_profile(root: Path, ref: str) -> dict[str, Any]:
    """Arguments of :func:`railval.profile.load_profile` for ``case.profile = ref``: a
    profile shipped with railval by name, or a profile file inside the case folder
    (any name). Anything else is an error, never a silent fallback to the default."""
    shipped = shipped_profiles()
    if ref in shipped:
        return {"base": ref}
    candidate = root / ref
    if candidate.is_file():
        inside(candidate, root)
        return {"path": candidate}
    matches = [m for m in shipped if m.lower() == ref.lower()]
    hint = f"; did you mean '{matches[0]}'?" if matches else ""
    raise InputError(
        f"'{ref}' is neither a profile shipped with railval ({', '.join(shipped)}) nor a "
        f"file in the case folder{hint}"
    )


def _recipe(text: str) -> Mapping[str, Any]:
    if not text:
        return {}
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return {"text": text}


def _wheelsets(table: Any, problems: list[str]) -> dict[str, float]:
    out: dict[str, float] = {}
    if not isinstance(table, Mapping) or not table:
        problems.append("case.toml: [wheelsets] lists no wheelset offsets")
        return out
    for name, value in table.items():
        where = f"case.toml: wheelsets.{name}"
        if not safe_id(str(name)):
            problems.append(f"{where}: not a usable wheelset name (letters, digits, _ . + -)")
        if isinstance(value, bool) or not isinstance(value, int | float):
            problems.append(f"{where}: expected an offset in m, got {value!r}")
        elif not (math.isfinite(value) and value >= 0):
            problems.append(f"{where}: offset behind the first wheelset must be >= 0 m")
        else:
            out[str(name)] = float(value)
    return out


def _track_inputs(table: Any, problems: list[str]) -> dict[str, str]:
    out: dict[str, str] = {}
    if not isinstance(table, Mapping):
        problems.append("case.toml: [track_inputs] must be a table")
        return out
    for channel, pattern in table.items():
        if channel not in CHANNELS:
            problems.append(unknown_key(str(channel), "case.toml: track_inputs.", list(CHANNELS)))
        elif not isinstance(pattern, str) or "{ws}" not in pattern:
            problems.append(
                f"case.toml: track_inputs.{channel}: expected an FMU input name with "
                f"{{ws}} for the wheelset, got {pattern!r}"
            )
        else:
            out[str(channel)] = pattern
    return out


def _signals(table: Any, problems: list[str]) -> dict[str, SignalSpec]:
    signals: dict[str, SignalSpec] = {}
    if not isinstance(table, Mapping):
        problems.append("case.toml: [signals] must be a table of signal tables")
        return signals
    for sid, spec in table.items():
        where = f"case.toml: signals.{sid}."
        if not safe_id(str(sid)):
            problems.append(
                f"{where.rstrip('.')}: not a usable signal id (letters, digits, _ . + -)"
            )
        v = read_keys(spec, SIGNAL_SCHEMA, where, problems)
        signals[str(sid)] = SignalSpec(
            id=str(sid),
            fmu_output=v["fmu_output"] or "",
            fmu_unit=v["fmu_unit"] or "",
            measured_column=v["measured_column"] or "",
            measured_unit=v["measured_unit"] or "",
            sign=v["sign"],
            fmu_divide_by=v["fmu_divide_by"],
        )
    return signals


def _quantities(
    table: Any, signals: Mapping[str, SignalSpec], profile: Any, problems: list[str]
) -> dict[str, tuple[str, ...]]:
    quantities: dict[str, tuple[str, ...]] = {}
    if not isinstance(table, Mapping):
        problems.append("case.toml: [quantities] must be a table")
        return quantities
    for qid, ids in table.items():
        where = f"case.toml: quantities.{qid}"
        if qid not in profile.quantities:
            problems.append(
                unknown_key(str(qid), "case.toml: quantities.", list(profile.quantities))
                + f" (quantities of profile {profile.id})"
            )
            continue
        if not isinstance(ids, list) or not all(isinstance(s, str) for s in ids):
            problems.append(f"{where}: expected a list of signal ids, got {ids!r}")
            continue
        unknown = [s for s in ids if s not in signals]
        if unknown:
            problems.append(f"{where}: undefined signal(s) {unknown}")
        quantities[str(qid)] = tuple(ids)
        q = profile.quantities[qid]
        for sid in ids:
            if sid in signals:
                for unit in (signals[sid].fmu_unit, signals[sid].measured_unit):
                    try:
                        factor(unit, q.signal_unit)
                    except InputError as exc:
                        problems.append(f"case.toml: signal {sid} for {qid}: {exc}")
    return quantities


def _start_values(table: Mapping[str, Any], where: str, problems: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, value in table.items():
        if isinstance(value, bool | int | float | str):
            out[str(name)] = value
        else:
            problems.append(f"{where}.{name}: expected a number, true/false or text, got {value!r}")
    return out


def _read_sections(path: Path, problems: list[str]) -> list[Section]:
    if not path.is_file():
        problems.append(f"{path.name} is missing")
        return []
    try:
        table = pd.read_csv(path, dtype={"id": str})
    except Exception as exc:  # pandas raises many types for unreadable files
        problems.append(f"{path.name}: cannot read: {exc}")
        return []
    missing = [c for c in SECTION_COLUMNS if c not in table.columns]
    if missing:
        problems.append(f"{path.name}: missing column(s) {', '.join(missing)}")
        return []
    sections = []
    for i, (_, row) in enumerate(table.iterrows()):
        where = f"{path.name} row {i + 2} (section {row['id']})"
        if not isinstance(row["id"], str) or not safe_id(row["id"]):
            problems.append(
                f"{where}: id {row['id']!r} is not a safe file name (letters, digits, "
                "_ . + -, not starting with a dot; it names the section's data files)"
            )
            continue
        try:
            section = _section(row, table.columns)
        except (TypeError, ValueError) as exc:
            problems.append(f"{where}: {exc}")
            continue
        for key, value in (
            ("start_m", section.start_m),
            ("end_m", section.end_m),
            ("speed_kmh", section.speed),
            ("cant_mm", section.cant_mm),
        ):
            if not math.isfinite(value):
                problems.append(f"{where}: {key} must be a finite number")
        if not section.end_m > section.start_m:
            problems.append(f"{where}: end_m must exceed start_m")
        if not section.speed > 0:
            problems.append(f"{where}: speed must be positive")
        if not abs(section.radius_m) > 0:
            problems.append(f"{where}: radius_m must not be 0 (inf for straight track)")
        sections.append(section)
    ids = [s.id for s in sections]
    for dup in sorted({x for x in ids if ids.count(x) > 1}):
        problems.append(f"{path.name}: section id {dup} appears more than once")
    return sections


def _section(row: Any, columns: Any) -> Section:
    def optional(column: str) -> float | None:
        return float(row[column]) if column in columns and not pd.isna(row[column]) else None

    radius_text = str(row["radius_m"]).strip()
    zone = float(row["zone"])
    if not zone.is_integer():
        raise ValueError(f"zone must be a whole number (a zone of the profile), got {zone:g}")
    return Section(
        id=str(row["id"]),
        zone=int(zone),
        start_m=float(row["start_m"]),
        end_m=float(row["end_m"]),
        speed=float(row["speed_kmh"]) / 3.6,
        radius_m=float(row["radius_m"]) if radius_text not in ("", "inf") else math.inf,
        cant_mm=float(row["cant_mm"]),
        start_values={
            c[len(START_PREFIX) :]: _scalar(row[c])
            for c in columns
            if c.startswith(START_PREFIX) and not pd.isna(row[c])
        },
        stated_cant_deficiency_mm=optional("cant_deficiency_mm"),
        measured_t0_s=optional("measured_t0_s"),
    )


def _scalar(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    return value


def read_table(path: Path, index: str) -> pd.DataFrame:
    """A CSV or Parquet table indexed by column ``index``; InputError naming the file."""
    if not path.is_file():
        raise InputError("file not found", path=path)
    try:
        frame = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    except Exception as exc:  # pandas and pyarrow raise many types for unreadable files
        raise InputError(f"cannot read: {exc}", path=path) from exc
    if index not in frame.columns:
        raise InputError(f"no column '{index}'", path=path)
    return frame.set_index(index)


def read_mdf(path: Path, raster_s: float | None, t0_s: float | None) -> pd.DataFrame:
    """An MDF file resampled on an explicit raster [s], time kept absolute, then shifted
    so that ``t0_s`` (default: the first time stamp) becomes 0."""
    try:
        from asammdf import MDF
    except ImportError as exc:
        raise InputError(
            "reading MDF needs asammdf: pip install 'railval[mdf]'", path=path
        ) from exc
    if raster_s is None:
        raise InputError(
            "MDF needs an explicit raster: set [measured] mdf_raster_s in case.toml", path=path
        )
    try:
        with MDF(str(path)) as mdf:
            # an explicit raster, and no silent shift of the time axis to zero
            frame = mdf.to_dataframe(raster=raster_s, time_from_zero=False)
    except Exception as exc:  # asammdf raises many types for unreadable files
        raise InputError(f"cannot read MDF: {exc}", path=path) from exc
    t = frame.index.to_numpy(dtype=float)
    frame.index = pd.Index(t - (t[0] if t0_s is None else t0_s), name="time_s")
    return frame


def read_track(case: Case, section: Section) -> pd.DataFrame:
    """The section's track channels indexed by ``distance_m``. [m]"""
    return read_table(case.track_file(section), "distance_m")


def read_measured(case: Case, section: Section) -> pd.DataFrame:
    """The section's measured signals indexed by ``time_s`` from the section start."""
    path = case.measured_file(section)
    if path.suffix.lower() in (".mf4", ".mdf"):
        return read_mdf(path, case.mdf_raster_s, section.measured_t0_s)
    return read_table(path, "time_s")
