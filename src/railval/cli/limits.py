"""``railval limits``: the active validation profile with the status of every value."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.markup import escape
from rich.table import Table

from railval.cli.common import compact_table, console, exit_on_error, quantity_label
from railval.profile import Profile, Sourced, load_profile

STATUS_STYLE = {"seed": "green", "user": "cyan", "provisional": "yellow"}


def _cell(value: Sourced | None, fmt: str = "{}", sep: str = "-") -> str:
    if value is None:
        return "-"
    shown = value.value
    if isinstance(shown, list):
        shown = sep.join(f"{v:g}" if isinstance(v, float) else str(v) for v in shown)
    elif isinstance(shown, float):
        shown = f"{shown:g}"
    return fmt.format(shown)


def _status(value: Sourced) -> str:
    style = STATUS_STYLE.get(value.status, "")
    return f"[{style}]{value.status}[/]"


def limits(
    profile: Path | None = typer.Option(
        None, "--profile", "-p", help="User profile TOML overriding the default profile."
    ),
    sources: bool = typer.Option(False, "--sources", help="Also list the source of every value."),
) -> None:
    """Show the active validation profile: the 12 quantities, their processing, limits
    and the status (seed, provisional, user) of every value.

    Example: railval limits --sources
    """
    with exit_on_error():
        prof = load_profile(profile)
    console.print(
        f"[bold]{escape(prof.title)}[/] ({escape(prof.id)}; from {escape(', '.join(prof.origin))})"
    )
    for table in (
        *_quantity_tables(prof),
        _plausibility_table(prof),
        _design_table(prof),
        _zones_table(prof),
        _rules_table(prof),
    ):
        console.print(table)
    provisional = prof.provisional_values()
    provisional_symbols = ", ".join(prof.quantities[q].symbol for q in prof.provisional_limits())
    if provisional:
        console.print(
            f"[yellow]{len(provisional)} of {len(prof.all_values())} values are provisional "
            "(not verified against EN 14363); limits provisional for: "
            f"{provisional_symbols or 'none'}[/]"
        )
    if sources:
        src = compact_table("Sources")
        for column in ("value", "status", "source"):
            src.add_column(column, overflow="fold")
        for key, value in prof.all_values().items():
            src.add_row(escape(key), _status(value), escape(str(value.source)))
        console.print(src)


def _quantity_tables(prof: Profile) -> tuple[Table, Table]:
    """The quantities with their limits, and their signal processing."""
    table = compact_table("Validation quantities")
    for column in ("quantity", "symbol", "zones", "limits\nmean, std", "limit\nstatus"):
        table.add_column(column, no_wrap=True)
    chain = compact_table("Signal processing")
    for column in ("symbol", "filter", "sliding mean\nwindow / step", "statistic"):
        chain.add_column(column)
    for q in prof.quantities.values():
        f = q.filter
        symbol = quantity_label(q.symbol, q.unit)
        filter_text = (
            f"{f.type.value} {_cell(f.cutoff_hz)} Hz, order {f.order.value}, "
            f"{'zero-phase' if f.zero_phase.value else 'causal'}"
        )
        sliding = (
            "-"
            if q.sliding_mean is None
            else (f"{q.sliding_mean.window_m.value:g} m / {q.sliding_mean.step_m.value:g} m")
        )
        stat = q.statistic.kind.value
        if q.statistic.percentiles is not None:
            stat += f" {_cell(q.statistic.percentiles)} %"
        statuses = {q.limit_mean.status, q.limit_std.status}
        status = (
            " / ".join(_status(s) for s in (q.limit_mean, q.limit_std))
            if len(statuses) > 1
            else _status(q.limit_mean)
        )
        table.add_row(
            escape(q.id),
            symbol,
            _cell(q.zones, sep=","),
            f"{q.limit_mean.value:g}, {q.limit_std.value:g}",
            status,
        )
        chain.add_row(symbol, escape(filter_text), sliding, escape(stat))
    return table, chain


def _plausibility_table(prof: Profile) -> Table:
    plausible = compact_table(
        "Plausibility bounds (outside: flagged and never validated; measured samples refused)"
    )
    for column in ("symbol", "characteristic value", "raw signal sample", "status"):
        plausible.add_column(column)
    for q in prof.quantities.values():
        if q.plausible is None and q.signal_plausible is None:
            continue
        low, high = q.plausible_range()
        s_low, s_high = q.signal_plausible_range()
        bounds = [v for v in (q.plausible, q.signal_plausible) if v is not None]
        worst = "provisional" if any(v.provisional for v in bounds) else bounds[0].status
        plausible.add_row(
            quantity_label(q.symbol, q.unit),
            f"{low:g} .. {high:g} {q.unit}",
            f"{s_low:g} .. {s_high:g} {q.signal_unit}",
            f"[{STATUS_STYLE[worst]}]{worst}[/]",
        )
    return plausible


def _design_table(prof: Profile) -> Table:
    design = compact_table("Design rules")
    for column in ("rule", "value", "status"):
        design.add_column(column)
    for name, value in vars(prof.design).items():
        design.add_row(escape(name), escape(_cell(value)), _status(value))
    return design


def _zones_table(prof: Profile) -> Table:
    zones = compact_table("Test zones (min radius <= R < max radius)")
    for column in ("zone", "name", "radius [m]", "min section\nlength [m]", "status"):
        zones.add_column(escape(column))
    for zone in prof.zones.values():
        values = (zone.min_radius_m, zone.max_radius_m, zone.min_section_length_m)
        worst = "provisional" if any(v.provisional for v in values) else values[0].status
        zones.add_row(
            str(zone.number),
            escape(zone.name),
            f"{zone.min_radius_m.value:g} .. {zone.max_radius_m.value:g}",
            f"{zone.min_section_length_m.value:g}",
            f"[{STATUS_STYLE[worst]}]{worst}[/]",
        )
    return zones


def _rules_table(prof: Profile) -> Table:
    rules = compact_table("Rules on the inputs (error: refused; warning: kept as evidence)")
    for column in ("rule", "value", "severity", "status"):
        rules.add_column(column)
    for rule in prof.rules.values():
        rules.add_row(
            escape(rule.id), escape(_cell(rule.value)), rule.severity, _status(rule.value)
        )
    return rules
