"""Case folders: reading a case into railval's own shape, and checking all of it at once.

A case is one vehicle model, its test sections, the measured track of each section and
the measured signals (``docs/case-format.md``)::

    case.toml          configuration
    sections.csv       id, zone, start_m, end_m, speed_kmh, radius_m, cant_mm, ...
    track/<id>.csv     distance-indexed track channels covering lead-in and section
    measured/<id>.csv  time-indexed measured signals of the section proper

``.parquet`` may replace ``.csv`` for track and measured files; measured files may also
be MDF4 (``.mf4``, read with asammdf: ``pip install railval[mdf]``).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from railval.errors import InputError
from railval.profile import Profile, load_profile
from railval.track import CHANNELS
from railval.units import factor

SECTION_COLUMNS = ("id", "zone", "start_m", "end_m", "speed_kmh", "radius_m", "cant_mm")
START_PREFIX = "start:"  # sections.csv columns giving per-section FMU start values


class CaseError(InputError):
    """A case folder cannot be used; ``problems`` lists every problem found."""


@dataclass(frozen=True)
class SignalSpec:
    """How one signal is obtained from the FMU and from the measurement.

    The simulated value is ``sign * fmu_output [/ fmu_divide_by]`` in ``fmu_unit``; the
    measured value is column ``measured_column`` in ``measured_unit``.
    """

    id: str
    fmu_output: str
    fmu_unit: str
    measured_column: str
    measured_unit: str
    sign: float = 1.0
    fmu_divide_by: str | None = None

    def simulated(self, outputs: Mapping[str, np.ndarray]) -> np.ndarray:
        """The simulated signal from FMU output arrays, in ``fmu_unit``."""
        values = self.sign * outputs[self.fmu_output]
        if self.fmu_divide_by:
            values = values / outputs[self.fmu_divide_by]
        return values


@dataclass(frozen=True)
class Section:
    """One test section. Distances [m], speed [m/s], radius [m] (inf = straight)."""

    id: str
    zone: int
    start_m: float
    end_m: float
    speed: float
    radius_m: float
    cant_mm: float
    start_values: Mapping[str, Any] = field(default_factory=dict)
    measured_t0_s: float | None = None  # MDF: time of the section start in the file [s]
    stated_cant_deficiency_mm: float | None = None  # as written in sections.csv [mm]

    @property
    def length_m(self) -> float:
        """Section length. [m]"""
        return self.end_m - self.start_m

    @property
    def cant_deficiency_mm(self) -> float:
        """11.8 V² / R - D (DOMAIN.md §5). [mm]"""
        if math.isinf(self.radius_m):
            return 0.0
        return 11.8 * (self.speed * 3.6) ** 2 / abs(self.radius_m) - self.cant_mm


@dataclass(frozen=True)
class Case:
    """A case folder read and checked."""

    root: Path
    name: str
    description: str
    vehicle: str
    synthetic: bool
    recipe: Mapping[str, Any]
    profile: Profile
    fmu_path: Path
    interface: str | None
    engine: str
    start_values: Mapping[str, Any]
    lead_in_m: float
    output_rate_hz: float
    mdf_raster_s: float | None
    wheelsets: Mapping[str, float]
    track_inputs: Mapping[str, str]
    signals: Mapping[str, SignalSpec]
    quantities: Mapping[str, tuple[str, ...]]
    sections: tuple[Section, ...]
    reuse: str = "fresh"
    allow_execution_tool: bool = False
    validate_fmu: bool = True

    def fmu_options(self) -> dict[str, Any]:
        """Keyword arguments of :class:`railval.fmu.Fmu` for this case."""
        return {
            "interface": self.interface,
            "engine": self.engine,
            "reuse": self.reuse,
            "allow_execution_tool": self.allow_execution_tool,
            "validate": self.validate_fmu,
        }

    def track_file(self, section: Section) -> Path:
        """The section's track file."""
        return _data_file(self.root / "track", section.id)

    def measured_file(self, section: Section) -> Path:
        """The section's measured-signal file."""
        return _data_file(self.root / "measured", section.id)

    def read_measured(self, section: Section) -> pd.DataFrame:
        """The section's measured signals indexed by ``time_s`` from the section start."""
        path = self.measured_file(section)
        if path.suffix.lower() in (".mf4", ".mdf"):
            return read_mdf(path, self.mdf_raster_s, section.measured_t0_s)
        return read_table(path, "time_s")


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


def _data_file(folder: Path, stem: str) -> Path:
    for suffix in (".parquet", ".csv", ".mf4"):
        path = folder / f"{stem}{suffix}"
        if path.is_file():
            return path
    return folder / f"{stem}.csv"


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


def _get(
    table: Mapping[str, Any],
    key: str,
    kind: type | tuple[type, ...],
    where: str,
    problems: list[str],
    default: Any = None,
) -> Any:
    if key not in table:
        if default is None:
            problems.append(f"case.toml: {where}{key} is missing")
        return default
    value = table[key]
    if kind in (float, (int, float)) and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if not isinstance(value, kind):
        problems.append(f"case.toml: {where}{key} has an unexpected value {value!r}")
        return default
    return value


def load_case(root: str | Path) -> Case:
    """Read ``case.toml`` and ``sections.csv`` (not the data files; see :func:`check_case`).

    Raises
    ------
    CaseError
        Every problem of the configuration at once.
    """
    root = Path(root)
    problems: list[str] = []
    config_path = root / "case.toml"
    if not config_path.is_file():
        raise CaseError("not a case folder: case.toml is missing", path=root)
    try:
        config = tomllib.loads(config_path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"case.toml is not valid TOML: {exc}", path=root) from exc
    head = config.get("case", {})
    fmu = config.get("fmu", {})
    sim = config.get("simulation", {})
    name = _get(head, "name", str, "case.", problems, "")
    profile_ref = head.get("profile", "en14363-2016-method2")
    try:
        profile_file = root / profile_ref if profile_ref.endswith(".toml") else None
        profile = load_profile(profile_file)
    except InputError as exc:
        raise CaseError(f"profile: {exc}", path=root) from exc
    fmu_rel = _get(fmu, "path", str, "fmu.", problems, "")
    engine = _get(fmu, "engine", str, "fmu.", problems, "auto")
    if engine not in ("auto", "native", "fmpy"):
        problems.append(f"case.toml: fmu.engine must be auto, native or fmpy, not {engine!r}")
    reuse = _get(fmu, "reuse", str, "fmu.", problems, "fresh")
    if reuse not in ("fresh", "reset"):
        problems.append(f"case.toml: fmu.reuse must be fresh or reset, not {reuse!r}")
    allow_tool = _get(fmu, "allow_execution_tool", bool, "fmu.", problems, False)
    validate_fmu = _get(fmu, "validate", bool, "fmu.", problems, True)
    wheelsets = {str(k): float(v) for k, v in config.get("wheelsets", {}).items()}
    if not wheelsets:
        problems.append("case.toml: [wheelsets] lists no wheelset offsets")
    track_inputs = {str(k): str(v) for k, v in config.get("track_inputs", {}).items()}
    for channel in track_inputs:
        if channel not in CHANNELS:
            problems.append(
                f"case.toml: [track_inputs] unknown channel '{channel}' "
                f"(channels: {', '.join(CHANNELS)})"
            )
    signals: dict[str, SignalSpec] = {}
    for sid, spec in config.get("signals", {}).items():
        where = f"signals.{sid}."
        signals[sid] = SignalSpec(
            id=sid,
            fmu_output=_get(spec, "fmu_output", str, where, problems, ""),
            fmu_unit=_get(spec, "fmu_unit", str, where, problems, ""),
            measured_column=_get(spec, "measured_column", str, where, problems, ""),
            measured_unit=_get(spec, "measured_unit", str, where, problems, ""),
            sign=float(spec.get("sign", 1.0)),
            fmu_divide_by=spec.get("fmu_divide_by"),
        )
    quantities: dict[str, tuple[str, ...]] = {}
    for qid, ids in config.get("quantities", {}).items():
        if qid not in profile.quantities:
            problems.append(
                f"case.toml: [quantities] '{qid}' is not a quantity of profile {profile.id}"
            )
            continue
        unknown = [s for s in ids if s not in signals]
        if unknown:
            problems.append(f"case.toml: quantity {qid} uses undefined signal(s) {unknown}")
        quantities[qid] = tuple(ids)
        q = profile.quantities[qid]
        for sid in ids:
            if sid in signals:
                for unit in (signals[sid].fmu_unit, signals[sid].measured_unit):
                    try:
                        factor(unit, q.signal_unit)
                    except InputError as exc:
                        problems.append(f"case.toml: signal {sid} for {qid}: {exc}")
    sections = _read_sections(root / "sections.csv", problems)
    if problems:
        raise CaseError("invalid case", path=root, problems=problems)
    return Case(
        root=root,
        name=name,
        description=str(head.get("description", "")),
        vehicle=str(head.get("vehicle", "")),
        synthetic=bool(head.get("synthetic", False)),
        recipe=config.get("synthetic", {}),
        profile=profile,
        fmu_path=(root / fmu_rel).resolve(),
        interface=fmu.get("interface"),
        engine=engine,
        start_values=dict(fmu.get("start_values", {})),
        lead_in_m=float(sim.get("lead_in_m", 150.0)),
        output_rate_hz=float(sim.get("output_rate_hz", 200.0)),
        mdf_raster_s=config.get("measured", {}).get("mdf_raster_s"),
        wheelsets=wheelsets,
        track_inputs=track_inputs,
        signals=signals,
        quantities=quantities,
        sections=tuple(sections),
        reuse=reuse,
        allow_execution_tool=allow_tool,
        validate_fmu=validate_fmu,
    )


def _read_sections(path: Path, problems: list[str]) -> list[Section]:
    if not path.is_file():
        problems.append(f"{path.name} is missing")
        return []
    try:
        table = pd.read_csv(path, dtype={"id": str})
    except Exception as exc:
        problems.append(f"{path.name}: cannot read: {exc}")
        return []
    missing = [c for c in SECTION_COLUMNS if c not in table.columns]
    if missing:
        problems.append(f"{path.name}: missing column(s) {', '.join(missing)}")
        return []
    sections = []
    for i, (_, row) in enumerate(table.iterrows()):
        where = f"{path.name} row {i + 2} (section {row['id']})"
        try:
            radius = (
                float(row["radius_m"])
                if str(row["radius_m"]).strip() not in ("", "inf")
                else math.inf
            )
            section = Section(
                id=str(row["id"]),
                zone=int(row["zone"]),
                start_m=float(row["start_m"]),
                end_m=float(row["end_m"]),
                speed=float(row["speed_kmh"]) / 3.6,
                radius_m=radius,
                cant_mm=float(row["cant_mm"]),
                start_values={
                    c[len(START_PREFIX) :]: _scalar(row[c])
                    for c in table.columns
                    if c.startswith(START_PREFIX) and not pd.isna(row[c])
                },
                stated_cant_deficiency_mm=(
                    float(row["cant_deficiency_mm"])
                    if "cant_deficiency_mm" in table.columns
                    and not pd.isna(row["cant_deficiency_mm"])
                    else None
                ),
                measured_t0_s=(
                    float(row["measured_t0_s"])
                    if "measured_t0_s" in table.columns and not pd.isna(row["measured_t0_s"])
                    else None
                ),
            )
        except (TypeError, ValueError) as exc:
            problems.append(f"{where}: {exc}")
            continue
        if not section.end_m > section.start_m:
            problems.append(f"{where}: end_m must exceed start_m")
        if not section.speed > 0:
            problems.append(f"{where}: speed must be positive")
        sections.append(section)
    ids = [s.id for s in sections]
    for dup in sorted({x for x in ids if ids.count(x) > 1}):
        problems.append(f"{path.name}: section id {dup} appears more than once")
    return sections


def _scalar(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    return value


def design_table(case: Case) -> pd.DataFrame:
    """The comparison the case sets up, one row per section, quantity and signal
    (``section``, ``zone``, ``quantity``, ``signal``), before anything is simulated:
    what :func:`railval.method2.design_findings` checks."""
    rows = [
        (section.id, section.zone, qid, sid)
        for section in case.sections
        for qid, signal_ids in case.quantities.items()
        if section.zone in case.profile.quantities[qid].zones.value
        for sid in signal_ids
    ]
    return pd.DataFrame(rows, columns=["section", "zone", "quantity", "signal"])


def check_case(case: Case, fmu_names: Mapping[str, set[str]] | None = None) -> list[str]:
    """Every problem of the case's data files and its mapping to the FMU.

    Parameters
    ----------
    case
        The case read by :func:`load_case`.
    fmu_names
        ``{"input": {...}, "output": {...}, "parameter": {...}}``: the FMU's variable
        names by causality, to check the mapping (suggestions come from
        :mod:`railval.errors`).

    Returns
    -------
    list of str
        Problems, each naming the file, section, column or variable.
    """
    from railval.errors import unknown_name_message

    problems: list[str] = []
    profile = case.profile
    for section in case.sections:
        zone = profile.zones.get(section.zone)
        where = f"section {section.id}"
        if zone is None:
            problems.append(f"{where}: zone {section.zone} is not a zone of profile {profile.id}")
        elif not zone.contains(section.radius_m):
            problems.append(
                f"{where}: radius {section.radius_m:g} m is outside zone {section.zone} "
                f"({zone.min_radius_m.value:g} .. {zone.max_radius_m.value:g} m)"
            )
        if zone is not None and section.length_m < zone.min_section_length_m.value:
            problems.append(
                f"{where}: {section.length_m:g} m long; zone {section.zone} "
                f"requires at least {zone.min_section_length_m.value:g} m"
            )
        stated = section.stated_cant_deficiency_mm
        if stated is not None and abs(stated - section.cant_deficiency_mm) > 5.0:
            problems.append(
                f"{where}: cant deficiency {stated:g} mm in sections.csv, but speed, radius "
                f"and cant give {section.cant_deficiency_mm:.1f} mm (11.8 V^2/R - D)"
            )
        problems.extend(_check_track(case, section))
        problems.extend(_check_measured(case, section))
    if fmu_names is not None:
        inputs, outputs, settable = (
            fmu_names.get(k, set()) for k in ("input", "output", "parameter")
        )
        for ws in case.wheelsets:
            for channel, pattern in case.track_inputs.items():
                name = pattern.format(ws=ws)
                if name not in inputs:
                    problems.append(
                        f"case.toml: track input {channel} of {ws}: "
                        + unknown_name_message("FMU input", name, inputs)
                    )
        for spec in case.signals.values():
            for name in filter(None, (spec.fmu_output, spec.fmu_divide_by)):
                if name not in outputs:
                    problems.append(
                        f"case.toml: signal {spec.id}: "
                        + unknown_name_message("FMU output", name, outputs)
                    )
        names = set(case.start_values) | {k for s in case.sections for k in s.start_values}
        for name in sorted(names):
            if name not in settable:
                problems.append(
                    "case.toml/sections.csv: start value: "
                    + unknown_name_message("FMU parameter", name, settable)
                )
    return problems


def _check_track(case: Case, section: Section) -> list[str]:
    path = case.track_file(section)
    where = f"section {section.id}, {path.relative_to(case.root)}"
    try:
        track = read_table(path, "distance_m")
    except InputError as exc:
        return [f"{where}: {exc.message}"]
    problems = []
    missing = [c for c in case.track_inputs if c not in track.columns]
    if missing:
        problems.append(f"{where}: missing column(s) {', '.join(missing)}")
    x = track.index.to_numpy(dtype=float)
    if x.size < 2 or np.any(np.diff(x) <= 0):
        problems.append(f"{where}: distance_m is not strictly increasing")
    else:
        gaps = np.diff(x)
        if gaps.max() > 5 * np.median(gaps):
            k = int(np.argmax(gaps))
            problems.append(f"{where}: gap of {gaps[k]:g} m in distance_m at {x[k]:g} m")
        need = (
            section.start_m - case.lead_in_m - max(case.wheelsets.values(), default=0.0),
            section.end_m,
        )
        if x[0] > need[0] + 1e-6 or x[-1] < need[1] - 1e-6:
            problems.append(
                f"{where}: covers {x[0]:g} .. {x[-1]:g} m but lead-in and section "
                f"need {need[0]:g} .. {need[1]:g} m"
            )
    problems.extend(_non_finite(where, track, case.track_inputs, "m"))
    return problems


def _non_finite(where: str, frame: pd.DataFrame, columns: Any, unit: str) -> list[str]:
    """Columns with missing or non-finite samples, each with the first position [unit]."""
    problems = []
    axis = frame.index.to_numpy(dtype=float)
    for column in (c for c in columns if c in frame.columns):
        values = pd.to_numeric(frame[column], errors="coerce").to_numpy(dtype=float)
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            problems.append(
                f"{where}: column {column} has {bad.size} missing or non-finite "
                f"value(s), first at {axis[bad[0]]:g} {unit}"
            )
    return problems


def _check_measured(case: Case, section: Section) -> list[str]:
    path = case.measured_file(section)
    where = f"section {section.id}, {path.relative_to(case.root)}"
    try:
        measured = case.read_measured(section)
    except InputError as exc:
        return [f"{where}: {exc.message}"]
    problems = []
    columns = {
        s.measured_column
        for sid in {x for q in case.quantities.values() for x in q}
        if (s := case.signals.get(sid)) is not None
    }
    missing = sorted(c for c in columns if c not in measured.columns)
    if missing:
        problems.append(f"{where}: missing column(s) {', '.join(missing)}")
    t = measured.index.to_numpy(dtype=float)
    if t.size < 2 or np.any(np.diff(t) <= 0):
        problems.append(f"{where}: time_s is not strictly increasing")
        return problems
    dt = np.diff(t)
    if dt.max() > 1.5 * np.median(dt):
        k = int(np.argmax(dt))
        problems.append(f"{where}: gap of {dt[k]:g} s in time_s at {t[k]:g} s")
    rate = 1.0 / float(np.median(dt))
    for qid in case.quantities:
        highest = max(case.profile.quantities[qid].filter.cutoff_hz.value)
        if rate < 4 * highest:
            problems.append(
                f"{where}: sampled at {rate:g} Hz, too coarse for the {highest:g} Hz "
                f"filter of {qid} (needs at least {4 * highest:g} Hz)"
            )
            break
    duration = section.length_m / section.speed
    if t[0] > 1e-6 or t[-1] < duration - 1.5 / rate:
        problems.append(
            f"{where}: covers {t[0]:g} .. {t[-1]:g} s; the section takes "
            f"{duration:.3f} s at {section.speed * 3.6:g} km/h"
        )
    problems.extend(_non_finite(where, measured, sorted(columns), "s"))
    return problems
