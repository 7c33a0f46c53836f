"""``railval diagnose``: what drives each quantity's Method 2 score in an archived run."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import typer
from rich.markup import escape

from railval.cli.common import (
    ExitCode,
    compact_table,
    console,
    err_console,
    exit_on_error,
    quantity_label,
)


def _n(x: float | None, digits: int = 3) -> str:
    """A number for the tables: significant digits below 1e-3, else method2's fixed
    display (exponent form beyond 1e6, no "-0.000"); "not finite" in red."""
    from railval.method2.result import display_fixed

    if x is None or not math.isfinite(x):
        return "[bold red]not finite[/]"
    return f"{x:.{digits}g}" if abs(x) < 1e-3 and x != 0 else display_fixed(x, digits)


def _signed(x: float | None) -> str:
    if x is None or not math.isfinite(x):
        return "n/a"
    return f"{x:+.3f}" if abs(x) < 1e6 else f"{x:+.3e}"


def diagnose(
    run: Path = typer.Argument(..., help="A run folder (a BagIt bag) or its .zip."),
    quantity: str | None = typer.Option(
        None,
        "--quantity",
        "-q",
        help="One quantity (profile id, e.g. y_q_max, or symbol): its set of differences, "
        "breakdowns and influence in full.",
    ),
    top: int = typer.Option(3, "--top", min=1, help="Sections named per quantity."),
    as_json: bool = typer.Option(False, "--json", help="Everything as JSON on stdout."),
) -> None:
    """Say what drives each quantity: per quantity the differences simulation -
    measurement per section and signal, their mean and std by zone and by signal
    (normalised by the limits), and the influence of each section: the normalised mean
    and std with its values left out (exact, closed form), largest change first. The
    bag's checksums are checked first; exit 1 when it is not intact (the numbers then
    come from modified files), else 0.

    Example: railval diagnose cases/coach-demo/runs/RUN --quantity y_q_max
    """
    with exit_on_error():
        from railval.diagnosis import diagnose as run_diagnosis
        from railval.errors import InputError
        from railval.evidence import verify as check
        from railval.evidence.archive import ArchivedRun, BagFiles

        with BagFiles(run) as files:
            archived = ArchivedRun.read(files, data="data/")
        intact = check(run).intact
        profile = archived.profile()
        found = run_diagnosis(archived.values, profile)
        if quantity is not None:
            chosen = [d for d in found if quantity in (d.quantity, d.symbol)]
            if not chosen:
                known = ", ".join(d.quantity for d in found)
                raise InputError(f"--quantity {quantity}: not a quantity of this run ({known})")
            found = chosen
    verdict = archived.record.get("verdict", "?")
    if as_json:
        payload = {
            "run": str(run),
            "case": archived.record.get("case"),
            "verdict": verdict,
            "intact": intact,
            "quantities": [d.as_dict() for d in found],
        }
        typer.echo(json.dumps(payload, indent=1, allow_nan=False))
        raise typer.Exit(ExitCode.OK if intact else ExitCode.FAILED)
    if not intact:
        err_console.print(
            "[bold red]the bag is NOT intact[/] (railval verify names what changed): the "
            "numbers below come from modified files"
        )
    if quantity is None:
        _overview(str(archived.record.get("case", "")), verdict, found, top)
    else:
        (d,) = found
        _one_quantity(d, top)
    raise typer.Exit(ExitCode.OK if intact else ExitCode.FAILED)


def _overview(case: str, verdict: str, found: list[Any], top: int) -> None:
    """Every quantity with the ``top`` sections that change it most."""
    table = compact_table(
        f"{case}: what drives each quantity (verdict: {verdict}); per quantity the {top} "
        "sections that change it most: Δ, the change with the section left out"
    )
    for column in (
        "quantity",
        "|mean|/lim",
        "std/lim",
        "section",
        "zone",
        "Δ|mean|/lim",
        "Δstd/lim",
    ):
        table.add_column(
            escape(column), justify="left" if column in ("quantity", "section") else "right"
        )
    for d in found:
        for k, i in enumerate(d.influence[:top]):
            first = k == 0
            table.add_row(
                quantity_label(d.symbol, d.unit) if first else "",
                _n(d.normalised_mean) if first else "",
                _n(d.normalised_std) if first else "",
                i.section,
                str(i.zone),
                _signed(i.change_mean),
                _signed(i.change_std),
                end_section=k == min(top, len(d.influence)) - 1,
            )
    console.print(table)
    for d in found:
        for line in d.warnings():
            console.print(f"[bold red]{escape(line)}[/]", highlight=False)
    console.print(
        "details of one quantity: railval diagnose RUN --quantity ID; the report shows "
        "them as charts",
        highlight=False,
    )


def _one_quantity(d: Any, top: int) -> None:
    """One quantity in full: its differences, by zone and by signal, its influence."""
    label = quantity_label(d.symbol, d.unit)
    console.print(
        f"[bold]{label}[/]: |mean|/limit {_n(d.normalised_mean)}, std/limit "
        f"{_n(d.normalised_std)} over {d.n} values (limits {d.limit_mean:g}, {d.limit_std:g})",
        highlight=False,
    )
    for line in d.warnings():
        console.print(f"[bold red]{escape(line)}[/]", highlight=False)
    unit = "" if d.unit in ("", "-", "1") else f" [{d.unit}]"
    diff = compact_table(f"set of differences{unit}")
    for column in ("section", "zone", "signal", "simulated", "measured", "difference"):
        diff.add_column(
            escape(column), justify="left" if column in ("section", "signal") else "right"
        )
    for r in d.differences:
        diff.add_row(
            r.section,
            str(r.zone),
            escape(r.signal),
            _n(r.simulated, 4),
            _n(r.measured, 4),
            _n(r.difference, 4),
        )
    console.print(diff)
    for title, groups in (("by zone", d.by_zone), ("by signal", d.by_signal)):
        t = compact_table(title)
        for column in ("", "n", f"mean{unit}", f"std{unit}", "|mean|/limit", "std/limit"):
            t.add_column(escape(column), justify="left" if not column else "right")
        for g in groups:
            t.add_row(
                escape(g.key),
                str(g.n),
                _n(g.mean, 4),
                _n(g.std, 4),
                _n(g.normalised_mean),
                _n(g.normalised_std),
            )
        console.print(t)
    infl = compact_table(f"influence: the {top} sections that change it most when left out")
    for column in (
        "section",
        "zone",
        "values",
        "|mean|/limit",
        "std/limit",
        "change mean",
        "change std",
    ):
        infl.add_column(escape(column), justify="left" if column == "section" else "right")
    for i in d.influence[:top]:
        infl.add_row(
            i.section,
            str(i.zone),
            str(i.values),
            _n(i.normalised_mean),
            _n(i.normalised_std),
            _signed(i.change_mean),
            _signed(i.change_std),
        )
    console.print(infl)
