"""``railval channels FILE``: what a measured-data file holds, to write a signal mapping."""

from __future__ import annotations

import json
import math
from pathlib import Path

import typer
from rich.markup import escape

from railval.cli.common import compact_table, console, exit_on_error


def _number(x: float, spec: str) -> str:
    return format(x, spec) if math.isfinite(x) else "-"


def channels(
    file: Path = typer.Argument(..., help="A measured-data file: MDF4, TDMS, CSV or Parquet."),
    time_column: str = typer.Option(
        "time_s", "--time-column", help="CSV/Parquet: the time column [s]; TDMS: a time channel."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print JSON instead of a table."),
) -> None:
    """List every channel of a measured-data file: name, group, unit, native sampling
    rate, number of samples and time range, as recorded (nothing resampled), so that the
    signals of case.toml can name them (measured_column: the name, or group:name where
    several groups hold it). A rate marked '~' has steps more than 1 % apart.

    Example: railval channels cases/coach-demo/measured/Z1S01.parquet
    """
    from railval.case.measured import JITTER_TOLERANCE
    from railval.recordings import list_channels

    with exit_on_error():
        infos = list_channels(file, time_column)
    if as_json:
        console.print_json(json.dumps([i.as_dict() for i in infos]))
        return
    names = [i.name for i in infos]
    table = compact_table(f"{file}: {len(infos)} channel(s)")
    for column, justify in (
        ("channel", "left"),
        ("group", "left"),
        ("unit", "left"),
        ("rate [Hz]", "right"),
        ("samples", "right"),
        ("from [s]", "right"),
        ("to [s]", "right"),
    ):
        table.add_column(column, justify=justify)  # type: ignore[arg-type]
    for i in infos:
        group = i.group + (f" {i.group_name}" if i.group_name and i.group_name != i.group else "")
        unit = "(none)" if i.unit is None else (i.unit or "(blank)")
        rate = _number(i.rate_hz, "g")
        if math.isfinite(i.jitter) and i.jitter > JITTER_TOLERANCE:
            rate = "~" + rate
        name = i.name + (" *" if names.count(i.name) > 1 else "")
        table.add_row(
            escape(name),
            escape(group) or "-",
            escape(unit),
            rate,
            f"{i.samples:,}",
            _number(i.t_first_s, ".6g"),
            _number(i.t_last_s, ".6g"),
        )
    console.print(table)
    if len(set(names)) < len(names):
        console.print(
            "* in several groups: address it as group:channel in case.toml", highlight=False
        )
