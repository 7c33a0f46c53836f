"""Reading a case folder: ``case.toml`` and ``sections.csv`` converted and checked once.

Every key of ``case.toml`` is typed and range-checked, unknown keys are errors with
close-match suggestions, section ids must be safe file names, and every problem is
collected before :class:`~railval.case.CaseError` is raised (``docs/case-format.md``).
The data files of the sections are read by :func:`read_table` and :func:`read_measured`.
"""

from __future__ import annotations

import io
import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from railval.case.model import (
    ENGINES,
    INPUT_INTERPOLATIONS,
    INTERFACES,
    START_PREFIX,
    Case,
    CaseError,
    RecordingSpec,
    Section,
    SignalSpec,
    inside,
)
from railval.case.model import SECTION_COLUMNS as SECTION_COLUMNS
from railval.case.plausible import PLAUSIBLE
from railval.errors import InputError, unknown_name_message
from railval.io import decode_text, read_toml, require_file
from railval.profile import DEFAULT_PROFILE, load_profile, shipped_profiles
from railval.recordings import csv_headers
from railval.schema import Key, safe_id, unknown_key
from railval.schema import read_table as read_keys
from railval.track import CHANNEL_UNITS, INPUT_CHANNELS
from railval.units import factor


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
        "input_interpolation": Key(str, "linear", choices=INPUT_INTERPOLATIONS),
    },
    "measured": {"resample_hz": Key(float, None, positive=True)},
    "recordings": {},  # recording name -> RECORDING_SCHEMA
    "wheelsets": {},  # free keys: wheelset name -> offset behind the first one [m]
    "track_inputs": {},  # channel -> FMU input name pattern with {ws}
    "signals": {},  # signal id -> SIGNAL_SCHEMA
    "quantities": {},  # profile quantity id -> list of signal ids
    "synthetic": {"recipe": Key(str, "")},
}

RECORDING_SCHEMA = {
    "path": Key(str),
    "position_channel": Key(str, None),
    "position_unit": Key(str, "m"),
    "time_column": Key(str, "time_s"),
}

SIGNAL_SCHEMA = {
    "fmu_output": Key(str),
    "fmu_unit": Key(str),
    "measured_column": Key(str),
    "measured_unit": Key(str),
    "sign": Key(float, 1.0, check=_is_sign),
    "fmu_divide_by": Key(str, None),
}


def load_case(root: str | Path, *, profile_file: Path | None = None) -> Case:
    """Read and check ``case.toml`` and ``sections.csv`` (the data files are checked by
    :func:`railval.case.check_case`); ``profile_file`` replaces case.profile (an archived
    run's effective profile).

    Raises
    ------
    CaseError
        Every problem of the configuration at once, each naming the file and key.

    Long by reason: every problem of the configuration is collected (one CaseError
    lists them all), so each key's reading adds to one list instead of returning.
    """
    root = Path(root)
    problems: list[str] = []
    config_path = root / "case.toml"
    if not root.is_dir():
        raise CaseError(
            "not a case folder: " + ("no such folder" if not root.exists() else "not a folder"),
            path=root,
        )
    if not config_path.exists():
        raise CaseError("not a case folder: case.toml is missing", path=root)
    try:
        config = read_toml(config_path, "case.toml")
    except InputError as exc:
        raise CaseError(exc.message, path=root) from exc
    for table in config:
        if table not in CASE_SCHEMA:
            problems.append(unknown_key(table, "case.toml: ", list(CASE_SCHEMA)))
    measured_table = config.get("measured", {})
    if isinstance(measured_table, Mapping) and "mdf_raster_s" in measured_table:
        problems.append(
            "case.toml: measured.mdf_raster_s: replaced by measured.resample_hz (= 1 / "
            "mdf_raster_s): MDF channels are read at their own rates, and resampled only "
            "where resample_hz asks for it"
        )
        config = {
            **config,
            "measured": {k: v for k, v in measured_table.items() if k != "mdf_raster_s"},
        }
    t = {
        name: read_keys(config.get(name, {}), keys, f"case.toml: {name}.", problems)
        for name, keys in CASE_SCHEMA.items()
        if keys
    }
    if "case" not in config:
        problems.append("case.toml: [case] is missing (name = ... is required)")
    profile_ref = t["case"]["profile"]
    try:
        profile = (
            load_profile(path=profile_file)
            if profile_file is not None
            else load_profile(**resolve_profile(root, profile_ref))
        )
    except InputError as exc:
        raise CaseError(f"case.toml: case.profile: {exc}", path=root) from exc
    wheelsets = _wheelsets(config.get("wheelsets", {}), problems)
    track_inputs = _track_inputs(config.get("track_inputs", {}), problems)
    signals = _signals(config.get("signals", {}), problems)
    quantities = _quantities(config.get("quantities", {}), signals, profile, problems)
    _column_units(signals, quantities, problems)
    start_values = _start_values(t["fmu"]["start_values"], "case.toml: fmu.start_values", problems)
    recordings = _recordings(root, config.get("recordings", {}), problems)
    sections = _read_sections(root / "sections.csv", problems, recordings)
    _plausible_simulation(t["simulation"], sections, wheelsets, problems)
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
        input_interpolation=t["simulation"]["input_interpolation"],
        resample_hz=t["measured"]["resample_hz"],
        recordings=recordings,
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
        if channel not in INPUT_CHANNELS:
            problems.append(
                unknown_key(str(channel), "case.toml: track_inputs.", list(INPUT_CHANNELS))
            )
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


def _column_units(
    signals: Mapping[str, SignalSpec],
    quantities: Mapping[str, tuple[str, ...]],
    problems: list[str],
) -> None:
    """Signals that read one measured column must read it in one unit."""
    seen: dict[str, SignalSpec] = {}
    for ids in quantities.values():
        for sid in ids:
            spec = signals.get(sid)
            if spec is None:
                continue
            first = seen.setdefault(spec.measured_column, spec)
            if first.measured_unit != spec.measured_unit:
                problems.append(
                    f"case.toml: signals {first.id} and {spec.id} read measured column "
                    f"{spec.measured_column} in different units ('{first.measured_unit}', "
                    f"'{spec.measured_unit}')"
                )


def _recordings(root: Path, table: Any, problems: list[str]) -> dict[str, RecordingSpec]:
    out: dict[str, RecordingSpec] = {}
    if not isinstance(table, Mapping):
        problems.append("case.toml: [recordings] must be a table of recording tables")
        return out
    for name, spec in table.items():
        where = f"case.toml: recordings.{name}."
        if not safe_id(str(name)):
            problems.append(f"{where.rstrip('.')}: not a usable name (letters, digits, _ . + -)")
        v = read_keys(spec, RECORDING_SCHEMA, where, problems)
        if not v["path"]:
            continue
        path = root / v["path"]
        try:
            resolved = inside(path, root)
        except InputError as exc:
            problems.append(f"{where}path: {exc.message}")
            continue
        if v["position_unit"]:
            try:
                factor(v["position_unit"], "m")
            except InputError as exc:
                problems.append(f"{where}position_unit: {exc.message}")
        out[str(name)] = RecordingSpec(
            name=str(name),
            path=resolved,
            position_channel=v["position_channel"],
            position_unit=v["position_unit"],
            time_column=v["time_column"],
        )
    return out


def _plausible_simulation(
    simulation: Mapping[str, Any],
    sections: list[Section],
    wheelsets: Mapping[str, float],
    problems: list[str],
) -> None:
    """Inputs outside their plausible ranges (:mod:`railval.case.plausible`)."""
    rate = simulation["output_rate_hz"]
    checks = [
        ("simulation.output_rate_hz", rate, PLAUSIBLE["output_rate_hz"]),
        ("simulation.lead_in_m", simulation["lead_in_m"], PLAUSIBLE["lead_m"]),
        ("simulation.lead_out_m", simulation["lead_out_m"], PLAUSIBLE["lead_m"]),
    ]
    for key, value, rule in checks:
        if isinstance(value, float) and math.isfinite(value) and not rule.holds(value):
            problems.append(
                f"case.toml: {key}: {value:g} {rule.unit} is outside the plausible range "
                f"{rule.describe()} ({rule.source})"
            )
    if not all(
        isinstance(simulation[k], float) and PLAUSIBLE[r].holds(simulation[k])
        for k, r in (
            ("output_rate_hz", "output_rate_hz"),
            ("lead_in_m", "lead_m"),
            ("lead_out_m", "lead_m"),
        )
    ):
        return
    budget = PLAUSIBLE["samples_per_run"]
    behind = max(wheelsets.values(), default=0.0)
    for section in sections:
        if not (section.speed > 0 and math.isfinite(section.speed)):
            continue
        distance = simulation["lead_in_m"] + section.length_m + simulation["lead_out_m"] + behind
        samples = distance / section.speed * rate
        if samples > budget.high:
            problems.append(
                f"sections.csv: section {section.id}: its run would have {samples:,.0f} "
                f"samples per output ({distance:g} m at {section.speed * 3.6:g} km/h and "
                f"{rate:g} Hz), more than {budget.high:,.0f} ({budget.source})"
            )


def _start_values(table: Mapping[str, Any], where: str, problems: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, value in table.items():
        if isinstance(value, bool | int | float | str):
            out[str(name)] = value
        else:
            problems.append(f"{where}.{name}: expected a number, true/false or text, got {value!r}")
    return out


def _read_sections(
    path: Path, problems: list[str], recordings: Mapping[str, RecordingSpec]
) -> list[Section]:
    """The sections of ``sections.csv``, every problem of every row collected (a row's
    problems do not hide the next row's).

    Long by reason: one check per column and rule, each naming the row and column."""
    if not path.exists():
        problems.append(f"{path.name} is missing")
        return []
    try:
        require_file(path, path.name)
        text = decode_text(path.read_bytes(), path, path.name, bom_ok=True)
        csv_headers(text, path)  # the separator named where it is not ','
        table = pd.read_csv(io.StringIO(text), dtype={"id": str}, keep_default_na=False)
    except InputError as exc:
        problems.append(f"{path.name}: {exc.message}")
        return []
    except Exception as exc:  # pandas raises many types for unreadable files
        problems.append(f"{path.name}: cannot read: {exc}")
        return []
    missing = [c for c in SECTION_COLUMNS if c not in table.columns]
    if missing:
        problems.append(f"{path.name}: missing column(s) {', '.join(missing)}")
        return []
    if table.empty:
        problems.append(f"{path.name}: no sections (the header has no rows below it)")
        return []
    sections = []
    for i, (_, row) in enumerate(table.iterrows()):
        sid = str(row["id"]).strip()
        where = f"{path.name} row {i + 2}" + (f" (section {sid})" if sid else "")
        if not sid:
            problems.append(f"{where}: id is empty (each section needs an id; it names its files)")
            continue
        if not safe_id(sid):
            problems.append(
                f"{where}: id {sid!r} is not a safe file name (letters, digits, "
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
        for key, value, rule in (
            ("speed_kmh", section.speed * 3.6, PLAUSIBLE["speed_kmh"]),
            ("radius_m", abs(section.radius_m), PLAUSIBLE["abs_radius_m"]),
            ("cant_mm", abs(section.cant_mm), PLAUSIBLE["abs_cant_mm"]),
        ):
            if math.isfinite(value) and value > 0 and not rule.holds(value):
                shown = "|" + key + "|" if rule.low == 0 or key != "speed_kmh" else key
                problems.append(
                    f"{where}: {key} = {value:g} {rule.unit}: {shown} outside the plausible "
                    f"range {rule.describe()} ({rule.source})"
                )
        problems.extend(_recording_columns(where, section, recordings))
        sections.append(section)
    ids = [s.id for s in sections]
    for dup in sorted({x for x in ids if ids.count(x) > 1}):
        problems.append(f"{path.name}: section id {dup} appears more than once")
    return sections


def _recording_columns(
    where: str, section: Section, recordings: Mapping[str, RecordingSpec]
) -> list[str]:
    """The recording a section is cut from, and how."""
    cut = (section.recording_start_m, section.recording_end_m, section.recording_start_s)
    if section.recording is None:
        if any(v is not None for v in cut):
            return [
                f"{where}: recording_start_m / recording_end_m / recording_start_s given "
                "without a recording"
            ]
        return []
    spec = recordings.get(section.recording)
    if spec is None:
        return [
            f"{where}: recording: "
            + unknown_name_message("recording", section.recording, list(recordings))
            + " ([recordings] of case.toml)"
        ]
    problems = []
    for key, value in zip(
        ("recording_start_m", "recording_end_m", "recording_start_s"), cut, strict=True
    ):
        if value is not None and not math.isfinite(value):
            problems.append(f"{where}: {key} must be a finite number")
    if section.recording_start_s is not None:
        if section.recording_start_m is not None or section.recording_end_m is not None:
            problems.append(
                f"{where}: give recording_start_s (cut by time) or recording_start_m / "
                "recording_end_m (cut by position), not both"
            )
    elif spec.position_channel is None:
        problems.append(
            f"{where}: recording {spec.name} has no position_channel: give the time of "
            "the section start in the recording (recording_start_s)"
        )
    elif (section.recording_start_m is None) != (section.recording_end_m is None):
        problems.append(
            f"{where}: give both recording_start_m and recording_end_m (or neither: "
            "start_m and end_m are then the positions in the recording)"
        )
    return problems


def _section(row: Any, columns: Any) -> Section:
    def optional(column: str) -> float | None:
        if column not in columns:
            return None
        text = str(row[column]).strip()
        return float(text) if text not in ("", "nan", "NaN") else None

    def number(column: str) -> float:
        text = str(row[column]).strip()
        try:
            return float(text)
        except ValueError:
            raise ValueError(f"{column}: {text!r} is not a number") from None

    radius_text = str(row["radius_m"]).strip()
    zone = number("zone")
    if not zone.is_integer():
        raise ValueError(f"zone must be a whole number (a zone of the profile), got {zone:g}")
    recording = str(row["recording"]).strip() if "recording" in columns else ""
    return Section(
        id=str(row["id"]).strip(),
        zone=int(zone),
        start_m=number("start_m"),
        end_m=number("end_m"),
        speed=number("speed_kmh") / 3.6,
        radius_m=number("radius_m") if radius_text not in ("", "inf") else math.inf,
        cant_mm=number("cant_mm"),
        start_values={
            c[len(START_PREFIX) :]: _start_scalar(row[c])
            for c in columns
            if c.startswith(START_PREFIX) and str(row[c]).strip() not in ("", "nan")
        },
        stated_cant_deficiency_mm=optional("cant_deficiency_mm"),
        measured_t0_s=optional("measured_t0_s"),
        recording=recording or None,
        recording_start_m=optional("recording_start_m"),
        recording_end_m=optional("recording_end_m"),
        recording_start_s=optional("recording_start_s"),
    )


def _start_scalar(value: Any) -> Any:
    """A start value from sections.csv (read as text): a number where it is one."""
    text = str(value).strip()
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    try:
        number = float(text)
    except ValueError:
        return text
    return (
        int(number)
        if number.is_integer() and "." not in text and "e" not in text.lower()
        else number
    )


def read_table(path: Path, index: str, units: Mapping[str, str] | None = None) -> pd.DataFrame:
    """A CSV or Parquet table indexed by column ``index`` (numbers only; clear errors for
    the encoding, the separator, duplicate columns, text where numbers belong and fewer
    than two rows, each naming the file). A header ``name [unit]`` is converted to
    ``units[name]`` where ``units`` gives one (else refused)."""
    from railval.recordings import read_table_file

    channels = read_table_file(path, index)
    data = {}
    for c in channels:
        values = c.values
        want = (units or {}).get(c.name)
        if c.unit not in (None, "") and want is not None:
            try:
                values = values * factor(c.unit, want)
            except InputError as exc:
                raise InputError(f"column {c.name}: {exc.message}", path=path) from exc
        data[c.name] = values
    time = channels[0].time if channels else np.empty(0)
    return pd.DataFrame(data, index=pd.Index(time, name=index))


def read_track(case: Case, section: Section) -> pd.DataFrame:
    """The section's track channels indexed by ``distance_m``. [m]"""
    return read_table(case.track_file(section), "distance_m", CHANNEL_UNITS)
