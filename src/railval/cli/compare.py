"""``railval compare``: two archived runs of a case, value by value and score by score."""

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


def _n(x: float | None) -> str:
    """A normalised value or a characteristic value, as method2 displays them."""
    from railval.method2.result import display_fixed

    if x is None or not math.isfinite(x):
        return "n/a"
    return f"{x:.3g}" if abs(x) < 1e-3 and x != 0 else display_fixed(x, 3)


def _delta(x: float | None) -> str:
    if x is None:
        return "[yellow]n/a[/]"
    if x == 0:
        return "0"
    return f"{x:+.3g}" if abs(x) < 1e-3 or abs(x) >= 1e6 else f"{x:+.3f}"


def _passed(p: bool | None) -> str:
    return {True: "[green]yes[/]", False: "[red]no[/]", None: "-"}[p]


def compare(
    run_a: Path = typer.Argument(..., help="Run A: a run folder (a BagIt bag) or its .zip."),
    run_b: Path = typer.Argument(..., help="Run B, compared against A (differences B - A)."),
    top: int = typer.Option(10, "--top", min=1, help="Characteristic values listed."),
    as_json: bool = typer.Option(False, "--json", help="Everything as JSON on stdout."),
) -> None:
    """Compare two runs of a case (two FMU versions, a changed parameter): per quantity
    the normalised mean and std of both runs and their change, the verdicts side by
    side, and the characteristic values that changed most (B - A, also per the
    quantity's mean limit). A value only one run has, one not finite, a unit, zone or
    measured value that differs and a different profile are named, never subtracted.
    Both bags' checksums are checked first; exit 1 when either is not intact (the
    numbers then come from modified files), else 0.

    Example: railval compare cases/coach-demo/runs/RUN cases/coach-demo/runs/RUN
    """
    with exit_on_error():
        from railval.comparison import compare_runs
        from railval.evidence import verify as check
        from railval.evidence.archive import ArchivedRun, BagFiles

        archived = []
        for path in (run_a, run_b):
            with BagFiles(path) as files:
                archived.append(ArchivedRun.read(files, data="data/"))
        intact = {"A": check(run_a).intact, "B": check(run_b).intact}
        result = compare_runs(*archived)
    broken = [name for name, ok in intact.items() if not ok]
    code = ExitCode.FAILED if broken else ExitCode.OK
    if as_json:
        payload = {"runs": {"a": str(run_a), "b": str(run_b)}, "intact": intact}
        typer.echo(json.dumps(payload | result.as_dict(), indent=1, allow_nan=False))
        raise typer.Exit(code)
    for name in broken:
        err_console.print(
            f"[bold red]run {name} is NOT intact[/] (railval verify names what changed): its "
            "numbers come from modified files"
        )
    _render(result, run_a, run_b, top)
    raise typer.Exit(code)


def _render(result: Any, run_a: Path, run_b: Path, top: int) -> None:
    """The comparison's tables and lines in the terminal.

    Long by reason: the tables and lines are printed in reading order, each from the
    comparison's own fields."""
    fmu = [
        f"{r.get('file', '?')} (SHA-256 {r.get('sha256', '?')[:12]})"
        for r in (result.fmu_a, result.fmu_b)
    ]
    console.print(
        f"A: {escape(str(run_a))}, case {escape(result.case_a)}, FMU {escape(fmu[0])}\n"
        f"B: {escape(str(run_b))}, case {escape(result.case_b)}, FMU {escape(fmu[1])}",
        highlight=False,
    )
    scores = compact_table(
        "Method 2 in both runs (normalised by the limits; Δ: B - A)",
        caption=f"verdict A: {result.verdict_a}; verdict B: {result.verdict_b}",
        caption_justify="left",
    )
    for column in (
        "quantity",
        "|mean|/lim\nA",
        "\nB",
        "\nΔ",
        "std/lim\nA",
        "\nB",
        "\nΔ",
        "passed\nA, B",
    ):
        scores.add_column(escape(column), justify="left" if column == "quantity" else "right")
    for q in result.quantities:
        scores.add_row(
            quantity_label(q.symbol, q.unit),
            _n(q.normalised_mean_a),
            _n(q.normalised_mean_b),
            _delta(q.delta_mean),
            _n(q.normalised_std_a),
            _n(q.normalised_std_b),
            _delta(q.delta_std),
            f"{_passed(q.passed_a)}, {_passed(q.passed_b)}",
        )
    console.print(scores)
    changed = [v for v in result.values if v.delta_simulated != 0.0 or v.problem]
    if changed:
        values = compact_table(
            f"The {min(top, len(changed))} of {len(changed)} changed characteristic values "
            "with the largest change per limit (simulated; Δ: B - A)"
        )
        for column in ("section", "quantity", "signal", "A", "B", "Δ", "Δ/limit", "measured"):
            values.add_column(
                escape(column),
                justify="left" if column in ("section", "quantity", "signal") else "right",
            )
        symbol = {q.quantity: q.symbol for q in result.quantities}
        for v in changed[:top]:
            values.add_row(
                v.section,
                quantity_label(symbol.get(v.quantity, v.quantity), v.unit),
                escape(v.signal),
                _n(v.simulated_a),
                _n(v.simulated_b),
                _delta(v.delta_simulated),
                _delta(v.delta_per_limit),
                "same" if v.measured_equal else "[red]differs[/]",
            )
        console.print(values)
    for note in result.notes:
        console.print(f"[yellow]note[/]: {escape(note)}", highlight=False)
    if result.identical:
        console.print(
            "[bold green]identical[/]: every value equal bit for bit, same verdict",
            highlight=False,
        )
    elif result.verdict_a != result.verdict_b:
        console.print(
            f"[bold]verdict changed[/]: {escape(result.verdict_a)} (A) -> "
            f"{escape(result.verdict_b)} (B); {len(changed)} value(s) changed",
            highlight=False,
        )
    else:
        console.print(
            f"same verdict ({escape(result.verdict_b)}); {len(changed)} value(s) changed",
            highlight=False,
        )
