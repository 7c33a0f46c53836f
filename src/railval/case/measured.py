"""A section's measured signals: read at their own units and rates, cut from a whole-run
recording by position or time, checked, and resampled only where the case asks.

:func:`read_measured_data` is what ``case check`` checks and what the processing reads
(``docs/case-format.md``, "Measured data"):

1. the channels the case's signals name are read from the section's own file
   (``measured/ID.*``) or from its recording (``[recordings.NAME]``), with the units the
   file declares: converted to the unit case.toml reads the column in (a difference is
   a warning naming both), refused where they do not convert, a warning where the file
   leaves a channel's unit blank;
2. a recording is cut at the section start, found on its position channel
   (``recording_start_m``, default ``start_m``, by linear interpolation between the
   samples) or given as a time (``recording_start_s``); the cut keeps the profile's
   filter margin (``design.filter_margin_s``) before and after the section, so that the
   processing filters the continuous signal there and the section ends carry no filter
   edge. The position at the section end must agree with the section's speed and
   length within :data:`SPEED_TOLERANCE`;
3. each channel's own sampling rate (before any resampling) is what the profile's
   sampling rule is checked on; time axes must be uniform within
   :data:`JITTER_TOLERANCE` of their step and all channels on one axis, unless
   ``[measured] resample_hz`` asks for linear resampling onto a uniform grid through the
   section start, which is then recorded as a warning. Nothing drops a sample.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from railval.case.model import Case, Section
from railval.errors import InputError
from railval.recordings import Channel, kind_of, read_channels, time_axis_stats
from railval.units import factor, known

JITTER_TOLERANCE = 0.01  # largest |step - median step| / median step of a uniform time axis
SPEED_TOLERANCE = 0.02  # recording's time over the section against length / speed
SPAN_SLACK_S = 1.0  # a section's own file may reach this far beyond what the run needs [s]


@dataclass(frozen=True)
class MeasuredData:
    """One section's measured signals as the processing gets them.

    Attributes
    ----------
    frame
        Indexed by ``time_s`` from the section start [s]; one column per measured
        column of the case, in the unit case.toml reads it in. Empty when ``problems``.
    label
        The file (relative to the case folder), with the cut for a recording.
    rates_hz
        Each column's own sampling rate as recorded (before any resampling). [Hz]
    problems
        Why the data cannot be used; each names the file and the channel.
    notes
        Warnings the run keeps as evidence (unit conversions, blank units, resampling).
    resampled_hz
        The rate the channels were resampled to, if they were. [Hz]
    """

    frame: pd.DataFrame
    label: str
    rates_hz: Mapping[str, float] = field(default_factory=dict)
    problems: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    resampled_hz: float | None = None


def read_measured(case: Case, section: Section) -> pd.DataFrame:
    """The section's measured signals (:attr:`MeasuredData.frame`).

    Raises
    ------
    InputError
        Any problem :func:`read_measured_data` finds.
    """
    data = read_measured_data(case, section)
    if data.problems:
        raise InputError(f"section {section.id}: measured data", problems=data.problems)
    return data.frame


def read_measured_data(case: Case, section: Section) -> MeasuredData:
    """The section's measured signals, with the rates, problems and notes of reading them
    (see the module's description).

    Long by reason: each step (file, channels and units, the section's cut from a
    recording, time axes, coverage) refuses at once with every problem of that step and
    the notes so far, in the order they are read; a refusal never reports a later step
    that depends on the refused one."""
    try:
        path = case.measured_file(section)
    except InputError as exc:
        return _refused(f"measured/{section.id}", [f"section {section.id}: {exc}"])
    label = _relative(path, case.root)
    where = f"section {section.id}, {label}"
    recording = case.recordings.get(section.recording) if section.recording else None
    columns = case.measured_columns()
    addresses = list(columns)
    if recording is not None and recording.position_channel and section.recording_start_s is None:
        addresses.append(recording.position_channel)
    problems: list[str] = []
    notes: list[str] = []
    if recording is not None and (own := _own_file(case, section)) is not None:
        problems.append(
            f"section {section.id}: both {_relative(own, case.root)} and recording "
            f"{recording.name} hold its measured data: remove one"
        )
    try:
        kind = kind_of(path)
        channels, missing = read_channels(
            path, addresses, recording.time_column if recording else "time_s"
        )
    except InputError as exc:
        return _refused(label, [f"{where}: {exc.message}"])
    problems += [f"{where}: {m}" for m in missing]
    converted: dict[str, Channel] = {}
    # a recording's units are the file's: said once for the file, not for each section
    unit_where = label if recording is not None else where
    for column, unit in columns.items():
        if column in channels:
            channel, note, problem = _in_unit(channels[column], unit, column, unit_where)
            converted[column] = channel
            notes += [note] if note else []
            problems += [problem] if problem else []
    if problems:
        return _refused(label, problems, notes)
    if not converted:  # no quantity names a signal: the Method 2 design says so
        return MeasuredData(pd.DataFrame(index=pd.Index([], name="time_s")), label)

    # the section start on the recording's time axis
    duration = section.duration_s
    margin = float(case.profile.design.filter_margin_s.value)
    if recording is not None:
        position = None
        if recording.position_channel and section.recording_start_s is None:
            position, note, problem = _in_unit(
                channels[recording.position_channel],
                recording.position_unit,
                recording.position_channel,
                unit_where,
                to="m",
            )
            if problem:
                return _refused(label, [problem], notes)
            notes += [note] if note else []
        t0, cut_problems = _section_start(section, position, duration, where)
        if t0 is None:
            return _refused(label, cut_problems, notes)
        label = f"{label} from {_cut_text(section)}"
        where = f"section {section.id}, {label}"
        converted = {
            c: _cut(ch, t0 - margin, t0 + duration + margin) for c, ch in converted.items()
        }
        empty = [c for c, ch in converted.items() if ch.time.size < 2]
        if empty:
            return _refused(
                label,
                [
                    f"{where}: no samples of {', '.join(empty)} at the section (t = "
                    f"{t0:g} .. {t0 + duration:g} s in the recording)"
                ],
                notes,
            )
    else:
        t0 = _own_file_start(section, kind, converted)
        problems += _own_file_span(case, section, converted, t0, margin, where)

    rates, axis_problems = _time_axes(converted, where, resample=case.resample_hz is not None)
    problems += axis_problems
    if problems:
        return _refused(label, problems, notes, rates)
    if case.resample_hz is not None:
        t, values = _resample(converted, case.resample_hz, t0)
        slower = {c: r for c, r in rates.items() if r > case.resample_hz * (1 + 1e-9)}
        notes.append(
            f"{where}: {len(values)} channel(s) resampled by linear interpolation onto "
            f"{case.resample_hz:g} Hz from their own rates "
            f"({', '.join(sorted({f'{r:g} Hz' for r in rates.values()}))}; "
            "[measured] resample_hz)"
            + (f"; {', '.join(slower)} downsampled without an anti-alias filter" if slower else "")
        )
    else:
        first = next(iter(converted.values()))
        t, values = first.time, {c: ch.values for c, ch in converted.items()}
    frame = pd.DataFrame(values, index=pd.Index(t - t0, name="time_s"))
    coverage = _coverage(frame.index.to_numpy(), duration, section, where)
    if coverage:
        return _refused(label, coverage, notes)
    return MeasuredData(frame, label, rates, (), _noted(notes), case.resample_hz)


def _refused(
    label: str,
    problems: list[str],
    notes: list[str] | None = None,
    rates: Mapping[str, float] | None = None,
) -> MeasuredData:
    return MeasuredData(
        pd.DataFrame(), label, dict(rates or {}), tuple(problems), _noted(notes or [])
    )


NOTE = "measured data: "  # the prefix of MeasuredData.notes (the CLI shows them so)


def _noted(notes: list[str]) -> tuple[str, ...]:
    return tuple(NOTE + n for n in dict.fromkeys(notes))


def _relative(path: Path, root: Path) -> str:
    try:
        return str(path.relative_to(root.resolve()))
    except ValueError:
        try:
            return str(path.relative_to(root))
        except ValueError:
            return str(path)


def _own_file(case: Case, section: Section) -> Path | None:
    """The section's own measured file (``measured/ID.*``), where there is one."""
    from railval.case.model import data_file

    candidate = data_file(case.root / "measured", section.id)
    return candidate if candidate.exists() or candidate.is_symlink() else None


def _in_unit(
    channel: Channel, unit: str, column: str, where: str, to: str | None = None
) -> tuple[Channel, str | None, str | None]:
    """``channel`` converted from the unit its file declares to ``to`` (default: the unit
    case.toml reads the column in, ``unit``); a note or a problem where they differ."""
    target = to or unit
    declared = channel.unit
    if declared is None:  # the format has no units: the case's word holds
        scale = factor(unit, target) if to else 1.0
        return _scaled(channel, scale), None, None
    if declared == "":
        if unit in ("", "-", "1"):
            return _scaled(channel, factor(unit, target) if to else 1.0), None, None
        return (
            _scaled(channel, factor(unit, target) if to else 1.0),
            f"{where}: channel {column} has no unit in the file; read in {unit} as case.toml says",
            None,
        )
    name = _unit_alias(declared)
    if not known(name):
        return (
            channel,
            None,
            f"{where}: channel {column}: the file's unit '{declared}' is not one railval "
            "converts (railval.units); it cannot tell what the numbers mean",
        )
    try:
        scale = factor(name, target)
    except InputError as exc:
        return channel, None, f"{where}: channel {column}: the file declares '{declared}': {exc}"
    note = None
    if to is None and name != unit:
        same = math.isclose(scale, 1.0, rel_tol=1e-12)
        note = (
            f"{where}: channel {column}: the file declares {declared}, case.toml says {unit}: "
            + (
                "the same unit"
                if same
                else f"the file's unit is used (values x {scale:g} to {unit})"
            )
        )
    return _scaled(channel, scale), note, None


_ALIASES = {
    "m/s²": "m/s2",
    "m·s⁻²": "m/s2",
    "m s^-2": "m/s2",
    "m/sec^2": "m/s2",
    "m/sec2": "m/s2",
    "sec": "s",
}


def _unit_alias(unit: str) -> str:
    """A file's spelling of a unit in railval's table's spelling (``m/s²`` is ``m/s2``)."""
    text = unit.strip()
    return _ALIASES.get(text, text)


def _scaled(channel: Channel, scale: float) -> Channel:
    if scale == 1.0:
        return channel
    return Channel(channel.name, channel.group, channel.unit, channel.time, channel.values * scale)


def _section_start(
    section: Section, position: Channel | None, duration: float, where: str
) -> tuple[float | None, list[str]]:
    """The recording time of the section start (``None`` and the problems where it cannot
    be found or the recording's running through the section disagrees with its speed)."""
    if section.recording_start_s is not None or position is None:
        return section.recording_start_s, []
    start = section.recording_start_m if section.recording_start_m is not None else section.start_m
    end = section.recording_end_m if section.recording_end_m is not None else section.end_m
    t, p = position.time, position.values
    where = f"{where}, position channel {position.address}"
    t0, problem = _crossing(t, p, start, np.sign(end - start), where, "start")
    if t0 is None:
        return None, [problem]
    t1, problem = _crossing(t[t >= t0], p[t >= t0], end, np.sign(end - start), where, "end")
    if t1 is None:
        return None, [problem]
    if abs((t1 - t0) - duration) > SPEED_TOLERANCE * duration:
        speed = abs(end - start) / (t1 - t0) * 3.6 if t1 > t0 else math.inf
        return None, [
            f"{where}: runs from {start:g} to {end:g} m in {t1 - t0:.3f} s (mean "
            f"{speed:.1f} km/h), but sections.csv's {section.speed * 3.6:g} km/h over "
            f"{section.length_m:g} m takes {duration:.3f} s: more than "
            f"{SPEED_TOLERANCE:.0%} apart (a wrong position, unit or speed)"
        ]
    return t0, []


def _crossing(
    t: np.ndarray, p: np.ndarray, target: float, direction: float, where: str, which: str
) -> tuple[float | None, str]:
    """The one time ``p`` passes ``target`` moving in ``direction``, interpolated."""
    if p.size < 2:
        return None, f"{where}: fewer than two samples"
    d = np.diff(p) * direction
    a, b = (p[:-1] - target) * direction, (p[1:] - target) * direction
    hits = np.flatnonzero((a <= 0) & (b > 0) & (d > 0))
    if hits.size == 0:
        return None, (
            f"{where}: never passes the section {which} at {target:g} m (it covers "
            f"{np.nanmin(p):g} .. {np.nanmax(p):g} m)"
        )
    if hits.size > 1:
        times = ", ".join(f"{t[i]:g}" for i in hits[:4])
        return None, (
            f"{where}: passes the section {which} at {target:g} m {hits.size} times "
            f"(t = {times} s): give recording_start_s to say which"
        )
    i = int(hits[0])
    fraction = (target - p[i]) / (p[i + 1] - p[i])
    return float(t[i] + fraction * (t[i + 1] - t[i])), ""


def _cut_text(section: Section) -> str:
    if section.recording_start_s is not None:
        return f"t = {section.recording_start_s:g} s"
    start = section.recording_start_m if section.recording_start_m is not None else section.start_m
    return f"{start:g} m"


def _cut(channel: Channel, lo: float, hi: float) -> Channel:
    """The samples of ``lo`` .. ``hi`` and one either side (the filters' margins are cut
    by the processing itself, to the sample)."""
    t = channel.time
    i = max(int(np.searchsorted(t, lo, side="left")) - 1, 0)
    j = min(int(np.searchsorted(t, hi, side="right")) + 1, t.size)
    return Channel(channel.name, channel.group, channel.unit, t[i:j], channel.values[i:j])


def _own_file_start(section: Section, kind: str, channels: Mapping[str, Channel]) -> float:
    """Where a section's own file starts the section: at ``time_s`` 0 in a table; in MDF
    and TDMS at ``measured_t0_s`` (default: the first time stamp)."""
    if section.measured_t0_s is not None:
        return section.measured_t0_s
    if kind == "table":
        return 0.0
    return min(float(c.time[0]) for c in channels.values() if c.time.size)


def _own_file_span(
    case: Case,
    section: Section,
    channels: Mapping[str, Channel],
    t0: float,
    margin: float,
    where: str,
) -> list[str]:
    """A section's own file reaching far beyond its section (a whole-run recording put in
    the section's place, a wrong start time)."""
    before = case.lead_in_m / section.speed + margin + SPAN_SLACK_S
    after = section.duration_s + case.lead_out_m / section.speed + margin + SPAN_SLACK_S
    for channel in channels.values():
        t = channel.time - t0
        if t.size and np.all(np.isfinite(t[[0, -1]])) and (t[0] < -before or t[-1] > after):
            return [
                f"{where}: covers {t[0]:g} .. {t[-1]:g} s from the section start, far more "
                f"than its section needs ({-before:g} .. {after:g} s: lead-in, the "
                f"{section.duration_s:.3f} s of the section, lead-out and the filter "
                "margins); cut whole-run recordings through [recordings] (docs/case-format.md)"
            ]
    return []


def _time_axes(
    channels: Mapping[str, Channel], where: str, *, resample: bool
) -> tuple[dict[str, float], list[str]]:
    """Each channel's own rate, and the problems of the time axes (each axis once): not
    increasing, a gap, non-uniform beyond :data:`JITTER_TOLERANCE`, or several axes
    (unless resampled)."""
    axes: list[tuple[Channel, list[str]]] = []
    for column, channel in channels.items():
        for first, members in axes:
            t = first.time
            if t is channel.time or (
                t.shape == channel.time.shape and np.array_equal(t, channel.time)
            ):
                members.append(column)
                break
        else:
            axes.append((channel, [column]))
    rates: dict[str, float] = {}
    problems: list[str] = []
    for first, members in axes:
        t = first.time
        label = (
            f"time axis of group {first.group} ({', '.join(members)})" if first.group else "time_s"
        )
        if t.size < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            problems.append(f"{where}: {label} is not strictly increasing")
            continue
        rate, jitter = time_axis_stats(t)
        rates.update(dict.fromkeys(members, rate))
        if resample:
            continue
        dt = np.diff(t)
        if dt.max() > 1.5 / rate:
            k = int(np.argmax(dt))
            problems.append(f"{where}: gap of {dt[k]:g} s in {label} at {t[k]:g} s")
        elif jitter > JITTER_TOLERANCE:
            k = int(np.argmax(np.abs(dt - 1 / rate)))
            problems.append(
                f"{where}: {label} is not uniformly sampled: a step of {dt[k]:g} s at "
                f"{t[k]:g} s against the median {1 / rate:g} s ({jitter:.1%} off; "
                f"railval accepts {JITTER_TOLERANCE:.0%}): set [measured] resample_hz to "
                "resample explicitly"
            )
    if len(axes) > 1 and not resample:
        listing = "; ".join(
            f"{', '.join(m)} at {time_axis_stats(c.time)[0]:g} Hz "
            f"({c.time[0]:g} .. {c.time[-1]:g} s)"
            for c, m in axes
            if c.time.size
        )
        problems.append(
            f"{where}: the channels are on {len(axes)} different time axes ({listing}): "
            "set [measured] resample_hz to resample them onto one explicitly"
        )
    return rates, problems


def _resample(
    channels: Mapping[str, Channel], rate_hz: float, t0: float
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Every channel linearly interpolated onto the grid ``t0 + k / rate_hz`` over the
    time all channels cover (both ends included where they fall on the grid)."""
    lo = max(float(c.time[0]) for c in channels.values())
    hi = min(float(c.time[-1]) for c in channels.values())
    k0 = math.ceil((lo - t0) * rate_hz - 1e-9)
    k1 = math.floor((hi - t0) * rate_hz + 1e-9)
    t = t0 + np.arange(k0, k1 + 1) / rate_hz
    t = np.clip(t, lo, hi)
    return t, {c: np.interp(t, ch.time, ch.values) for c, ch in channels.items()}


def _coverage(t: np.ndarray, duration: float, section: Section, where: str) -> list[str]:
    if t.size < 2:
        return [f"{where}: fewer than two samples in the section"]
    rate = 1.0 / float(np.median(np.diff(t)))
    if t[0] > 1e-6 or t[-1] < duration - 1.5 / rate:
        return [
            f"{where}: covers {t[0]:g} .. {t[-1]:g} s; the section takes "
            f"{duration:.3f} s at {section.speed * 3.6:g} km/h"
        ]
    return []
