"""Measured files as the data acquisition writes them: channels with their own units and
time bases, read without resampling (``docs/case-format.md``, "Recordings").

* CSV and Parquet: a time column [s] and one column per channel, all on the time
  column's axis; a header ``name [unit]`` declares the column's unit (the form railval
  writes), a plain header declares none (the case says it).
* ASAM MDF4 (asammdf, the extra ``railval[mdf]``): every channel group has its own time
  base (master channel); each channel's unit is read from the file.
* NI TDMS (npTDMS, the extra ``railval[tdms]``): waveform channels, whose time axis is
  ``wf_start_offset + k * wf_increment``, or a channel named like the time column in the
  same group; units from ``unit_string``.

A channel is addressed by its name, or as ``group:name`` where several groups hold the
name (MDF: the group's number as ``railval channels`` lists it, or its acquisition name;
TDMS: the group's name). A name found in several groups and not addressed so is refused,
never renamed. Nothing here resamples or cuts: :mod:`railval.case.measured` does both,
explicitly.
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from railval.errors import InputError, unknown_name_message
from railval.io import decode_text, require_file

MDF_SUFFIXES = (".mf4", ".mdf")
TDMS_SUFFIXES = (".tdms",)
TABLE_SUFFIXES = (".csv", ".parquet")
SUFFIXES = (*TABLE_SUFFIXES, *MDF_SUFFIXES, *TDMS_SUFFIXES)
_HEADER_UNIT = re.compile(r"^(?P<name>.*\S)\s*\[(?P<unit>[^\[\]]*)\]$")


@dataclass(frozen=True)
class Channel:
    """One recorded channel.

    Attributes
    ----------
    name, group
        As the file names them (``group`` is ``""`` in CSV and Parquet files).
    unit
        The unit the file declares; ``""`` where the format has units but the channel's
        is blank, ``None`` where the format has none (a plain CSV header).
    time
        Time stamps as recorded. [s]
    values
        Samples as recorded (physical values: MDF conversions applied).
    """

    name: str
    group: str
    unit: str | None
    time: np.ndarray
    values: np.ndarray

    @property
    def address(self) -> str:
        """``group:name``, or ``name`` outside groups."""
        return f"{self.group}:{self.name}" if self.group else self.name


@dataclass(frozen=True)
class ChannelInfo:
    """What ``railval channels`` lists of a channel: no samples, only their extent."""

    name: str
    group: str
    group_name: str
    unit: str | None
    samples: int
    rate_hz: float
    t_first_s: float
    t_last_s: float
    jitter: float  # largest |step - median step| / median step

    def as_dict(self) -> dict[str, object]:
        """JSON form (non-finite numbers as ``None``)."""
        from railval.io import json_safe

        return json_safe(asdict(self))


def time_axis_stats(t: np.ndarray) -> tuple[float, float]:
    """(rate [Hz] from the median step, jitter: largest |step - median| / median);
    NaN for fewer than two samples or a time axis that is not increasing."""
    if t.size < 2:
        return math.nan, math.nan
    dt = np.diff(t)
    median = float(np.median(dt))
    if not (median > 0 and math.isfinite(median)):
        return math.nan, math.nan
    return 1.0 / median, float(np.max(np.abs(dt - median)) / median)


def kind_of(path: Path) -> str:
    """``table``, ``mdf`` or ``tdms`` by the file's suffix; InputError for another."""
    suffix = path.suffix.lower()
    if suffix in TABLE_SUFFIXES:
        return "table"
    if suffix in MDF_SUFFIXES:
        return "mdf"
    if suffix in TDMS_SUFFIXES:
        return "tdms"
    raise InputError(
        f"not a measured-data file railval reads (suffix '{path.suffix}'; it reads "
        f"{', '.join(SUFFIXES)})",
        path=path,
    )


# ---------------------------------------------------------------------------------------
# CSV and Parquet


def split_header(header: str) -> tuple[str, str | None]:
    """``"SumY [kN]"`` -> ``("SumY", "kN")``; a plain header has no unit (``None``)."""
    match = _HEADER_UNIT.match(header.strip())
    if match is None:
        return header.strip(), None
    return match["name"], match["unit"].strip()


def read_table_file(path: Path, time_column: str = "time_s") -> list[Channel]:
    """Every column of a CSV or Parquet file as a channel on the time column's axis.

    Raises
    ------
    InputError
        Naming what is wrong: not UTF-8, another separator than ``,``, duplicate or
        missing columns, a value that is not a number (with its line), fewer than two
        rows.

    Long by reason: one refusal per way a file can be wrong, in the order they are
    found.
    """
    require_file(path)
    if path.suffix.lower() == ".parquet":
        try:
            frame = pd.read_parquet(path)
        except Exception as exc:  # pyarrow raises many types for unreadable files
            raise InputError(f"cannot read Parquet: {exc}", path=path) from exc
        headers = [str(c) for c in frame.columns]
        first_line = 2  # no lines in Parquet: data row k is reported as "row k"
    else:
        with path.open("rb") as handle:
            head = handle.read(1 << 16)
        # the encoding and the separator from the file's head; pandas reads the rest
        first = decode_text(head.split(b"\n", 1)[0], path, "CSV file", bom_ok=True)
        headers = csv_headers(first, path)
        try:
            frame = pd.read_csv(path, encoding="utf-8-sig", low_memory=False)
        except UnicodeDecodeError as exc:
            raise InputError(
                f"CSV file is not UTF-8 text ({exc.reason} at byte {exc.start} of a block): "
                "save it as UTF-8",
                path=path,
            ) from exc
        except (ValueError, pd.errors.ParserError) as exc:
            raise InputError(f"cannot read CSV: {exc}", path=path) from exc
        first_line = 2
    names_units = [split_header(h) for h in headers]
    names = [n for n, _ in names_units]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise InputError(
            f"column name(s) {', '.join(duplicates)} appear more than once (railval "
            "renames nothing: give each column its own name)",
            path=path,
        )
    if time_column not in names:
        raise InputError(
            unknown_name_message("time column", time_column, names)
            + " (the time axis [s] of the signals)",
            path=path,
        )
    if len(frame) < 2:
        raise InputError(
            f"{len(frame)} data row(s): a time series needs at least 2 (and its section's "
            "duration)",
            path=path,
        )
    numeric = {}
    for header, name in zip(frame.columns, names, strict=True):
        numeric[name] = _numeric(frame[header], path, name, first_line, path.suffix == ".csv")
    time_unit = dict(names_units)[time_column]
    time = numeric[time_column]
    if time_unit not in (None, "", "s"):
        from railval.units import factor

        try:
            time = time * factor(time_unit, "s")
        except InputError as exc:
            raise InputError(f"time column {time_column}: {exc.message}", path=path) from exc
    return [
        Channel(name, "", unit, time, numeric[name])
        for name, unit in names_units
        if name != time_column
    ]


def csv_headers(text: str, path: Path) -> list[str]:
    """The column names of a CSV's first line; InputError for an empty first line or
    columns separated by ``;``, tabs or ``|`` instead of ``,`` (named)."""
    first = text.split("\n", 1)[0].rstrip("\r").lstrip("\ufeff")
    if not first.strip():
        raise InputError("the first line (the column names) is empty", path=path)
    headers = next(csv.reader([first]))
    if len(headers) == 1:
        for sep, name in ((";", "semicolons"), ("\t", "tabs"), ("|", "bars")):
            if sep in first:
                raise InputError(
                    f"the columns are separated by {name}; railval reads comma-separated "
                    "CSV with '.' as the decimal point",
                    path=path,
                )
    return headers


def _numeric(column: pd.Series, path: Path, name: str, first_line: int, csv_: bool) -> np.ndarray:
    """A column as float64; an empty cell, ``nan`` or ``inf`` stays a (non-finite) value
    for the checks to report, any other text is an error naming its line."""
    if pd.api.types.is_bool_dtype(column):
        raise InputError(f"column {name}: true/false values, not numbers", path=path)
    if pd.api.types.is_numeric_dtype(column):
        return column.to_numpy(dtype=float)
    missing = column.isna().to_numpy()
    text = column.astype(str).str.strip()
    values = pd.to_numeric(text.where(~missing & (text != ""), "nan"), errors="coerce")
    blank = missing | text.str.lower().isin(["", "nan", "na", "-nan", "+nan"]).to_numpy()
    bad = np.flatnonzero(values.isna().to_numpy() & ~blank)
    if bad.size:
        i = int(bad[0])
        where = f"line {i + first_line}" if csv_ else f"row {i + 1}"
        raise InputError(
            f"column {name}, {where}: {text.iloc[i][:40]!r} is not a number"
            + (f" ({bad.size} such value(s))" if bad.size > 1 else ""),
            path=path,
        )
    return values.to_numpy(dtype=float)


# ---------------------------------------------------------------------------------------
# MDF4


def _open_mdf(path: Path):  # type: ignore[no-untyped-def]
    try:
        from asammdf import MDF
    except ImportError as exc:
        raise InputError(
            "reading MDF needs asammdf: pip install 'railval[mdf]'", path=path
        ) from exc
    require_file(path)
    try:
        return MDF(str(path))
    except Exception as exc:  # asammdf raises many types for unreadable files
        raise InputError(f"cannot read MDF: {exc}", path=path) from exc


def _mdf_groups(mdf) -> list[tuple[str, str, list[tuple[int, str, str]]]]:  # type: ignore[no-untyped-def]
    """(group number, acquisition name, [(channel index, name, unit)]) of each group,
    master channels left out."""
    out = []
    for gi, group in enumerate(mdf.groups):
        master = mdf.masters_db.get(gi)
        name = str(getattr(group.channel_group, "acq_name", "") or "")
        channels = [
            (ci, str(c.name), str(c.unit or ""))
            for ci, c in enumerate(group.channels)
            if ci != master
        ]
        out.append((str(gi), name, channels))
    return out


def _list_mdf(path: Path) -> list[ChannelInfo]:
    infos = []
    with _open_mdf(path) as mdf:
        for gi, acq, channels in _mdf_groups(mdf):
            t = np.asarray(mdf.get_master(int(gi)), dtype=float)
            rate, jitter = time_axis_stats(t)
            first, last = (float(t[0]), float(t[-1])) if t.size else (math.nan, math.nan)
            for _, name, unit in channels:
                infos.append(ChannelInfo(name, gi, acq, unit, t.size, rate, first, last, jitter))
    return infos


def _read_mdf(path: Path, addresses: Sequence[str]) -> tuple[dict[str, Channel], list[str]]:
    found: dict[str, Channel] = {}
    problems: list[str] = []
    with _open_mdf(path) as mdf:
        groups = _mdf_groups(mdf)
        where: dict[str, list[tuple[str, str, int, str]]] = {}
        for gi, acq, channels in groups:
            for ci, name, unit in channels:
                where.setdefault(name, []).append((gi, acq, ci, unit))
        for address in addresses:
            hits = _resolve(address, where, problems, path, "MDF")
            if hits is None:
                continue
            gi, _, ci, unit = hits
            try:
                signal = mdf.get(group=int(gi), index=ci)
            except Exception as exc:  # asammdf raises many types
                problems.append(f"channel {address}: cannot read: {exc}")
                continue
            found[address] = Channel(
                signal.name,
                gi,
                unit,
                np.asarray(signal.timestamps, dtype=float),
                np.asarray(signal.samples, dtype=float),
            )
    return found, problems


def _resolve(
    address: str,
    where: dict[str, list[tuple[str, str, int, str]]],
    problems: list[str],
    path: Path,
    kind: str,
) -> tuple[str, str, int, str] | None:
    """The one (group, group name, index, unit) that ``address`` (``name`` or
    ``group:name``) names; a problem (and ``None``) for none or several."""
    name, group = address, None
    if address not in where and ":" in address:
        group, name = address.split(":", 1)
    hits = where.get(name, [])
    if group is not None:
        hits = [h for h in hits if group in (h[0], h[1])]
    if not hits:
        problems.append(
            unknown_name_message(f"{kind} channel", address, list(where))
            + f" (railval channels {path.name} lists them)"
        )
        return None
    if len(hits) > 1:
        listing = ", ".join(f"'{h[0]}:{name}'" for h in hits)
        problems.append(
            f"channel {address} appears in {len(hits)} groups: address one of them as "
            f"group:channel ({listing}); railval does not pick or rename one"
        )
        return None
    return hits[0]


# ---------------------------------------------------------------------------------------
# TDMS


def _open_tdms(path: Path):  # type: ignore[no-untyped-def]
    try:
        from nptdms import TdmsFile
    except ImportError as exc:
        raise InputError(
            "reading TDMS needs npTDMS: pip install 'railval[tdms]'", path=path
        ) from exc
    require_file(path)
    try:
        return TdmsFile.read(str(path))
    except Exception as exc:  # npTDMS raises many types for unreadable files
        raise InputError(f"cannot read TDMS: {exc}", path=path) from exc


def _tdms_time(group, channel, time_column: str) -> np.ndarray | None:  # type: ignore[no-untyped-def]
    props = channel.properties
    if "wf_increment" in props:
        n = len(channel)
        start = float(props.get("wf_start_offset", 0.0))
        return start + np.arange(n) * float(props["wf_increment"])
    for other in group.channels():
        if other.name == time_column:
            return np.asarray(other[:], dtype=float)
    return None


def _tdms_channels(tdms, time_column: str) -> Iterable[tuple[str, Any, Any]]:  # type: ignore[no-untyped-def]
    for group in tdms.groups():
        for channel in group.channels():
            if channel.name != time_column:
                yield group.name, group, channel


def _list_tdms(path: Path, time_column: str) -> list[ChannelInfo]:
    tdms = _open_tdms(path)
    infos = []
    for gname, group, channel in _tdms_channels(tdms, time_column):
        t = _tdms_time(group, channel, time_column)
        unit = str(channel.properties.get("unit_string", ""))
        if t is None:
            t = np.full(len(channel), math.nan)
        rate, jitter = time_axis_stats(t)
        first, last = (float(t[0]), float(t[-1])) if t.size else (math.nan, math.nan)
        infos.append(
            ChannelInfo(
                str(channel.name),
                gname,
                gname,
                unit,
                t.size,
                rate,
                first,
                last,
                jitter,
            )
        )
    return infos


def _read_tdms(
    path: Path, addresses: Sequence[str], time_column: str
) -> tuple[dict[str, Channel], list[str]]:
    tdms = _open_tdms(path)
    where: dict[str, list[tuple[str, str, int, str]]] = {}
    objects: list[tuple[Any, Any]] = []
    for gname, group, channel in _tdms_channels(tdms, time_column):
        unit = str(channel.properties.get("unit_string", ""))
        where.setdefault(str(channel.name), []).append((gname, gname, len(objects), unit))
        objects.append((group, channel))
    found: dict[str, Channel] = {}
    problems: list[str] = []
    for address in addresses:
        hit = _resolve(address, where, problems, path, "TDMS")
        if hit is None:
            continue
        gname, _, k, unit = hit
        group, channel = objects[k]
        t = _tdms_time(group, channel, time_column)
        if t is None:
            problems.append(
                f"channel {address}: no time axis (neither wf_increment nor a channel "
                f"'{time_column}' in group {gname})"
            )
            continue
        found[address] = Channel(
            str(channel.name),
            gname,
            unit,
            t,
            np.asarray(channel[:], dtype=float),
        )
    return found, problems


# ---------------------------------------------------------------------------------------
# any file


def list_channels(path: str | Path, time_column: str = "time_s") -> list[ChannelInfo]:
    """Every channel of a measured-data file with its unit, rate and time range."""
    path = Path(path)
    kind = kind_of(path)
    if kind == "mdf":
        return _list_mdf(path)
    if kind == "tdms":
        return _list_tdms(path, time_column)
    infos = []
    for c in read_table_file(path, time_column):
        rate, jitter = time_axis_stats(c.time)
        infos.append(
            ChannelInfo(c.name, "", "", c.unit, c.time.size, rate, c.time[0], c.time[-1], jitter)
        )
    return infos


def read_channels(
    path: str | Path, addresses: Sequence[str], time_column: str = "time_s"
) -> tuple[dict[str, Channel], list[str]]:
    """The channels ``addresses`` names (``name`` or ``group:name``) of a file, by
    address, and the problems (a channel missing, or in several groups unaddressed).

    Raises
    ------
    InputError
        The file cannot be read at all.
    """
    path = Path(path)
    kind = kind_of(path)
    if kind == "mdf":
        return _read_mdf(path, addresses)
    if kind == "tdms":
        return _read_tdms(path, addresses, time_column)
    channels = {c.name: c for c in read_table_file(path, time_column)}
    missing = [a for a in addresses if a not in channels]
    problems = [f"missing column(s) {', '.join(missing)}"] if missing else []
    return {a: channels[a] for a in addresses if a in channels}, problems
