"""``railval verify``, ``railval reproduce``, ``railval report``, ``railval pack``."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.markup import escape

from railval.cli.common import ExitCode, console, err_console, exit_on_error


def verify(
    run: Path = typer.Argument(..., help="A run folder (a BagIt bag) or its .zip."),
) -> None:
    """Check that an archived run is intact: every file against its SHA-256 in the bag's
    manifest, each modified, missing or added file named; then the bagit library's own
    validation. Exit 0 intact, 1 not intact, 2 not a bag. (RUN: a run folder's name.)

    Example: railval verify cases/coach-demo/runs/RUN
    """
    with exit_on_error():
        from railval.evidence import verify as check

        result = check(run)
    for problem in result.problems:
        console.print(f"[red]{escape(problem)}[/]", highlight=False)
    if result.bagit_error and not result.problems:
        console.print(f"[red]bagit: {escape(result.bagit_error)}[/]", highlight=False)
    if result.intact:
        console.print(
            f"[bold green]{escape(str(run))}: intact[/] ({result.files} files, SHA-256; "
            "bagit validation passed)"
        )
        raise typer.Exit(ExitCode.OK)
    console.print(f"[bold red]{escape(str(run))}: NOT intact[/] ({len(result.problems)} file(s))")
    raise typer.Exit(ExitCode.FAILED)


def reproduce(
    run: Path = typer.Argument(..., help="A run folder (a BagIt bag) or its .zip."),
    workers: int = typer.Option(
        0,
        "--workers",
        "-w",
        help="Worker processes (0: one per core) [default: 0].",
        show_default=False,
    ),
) -> None:
    """Run an archived run again from the bag's own payload only (its case.toml, data,
    effective profile and FMU, copied to a temporary folder) and compare: identical,
    within tolerance (1e-9 of each quantity's std limit: floating point on another CPU or
    library build), or different with the largest deviations. Exit 0 identical or within
    tolerance with the same verdict, 1 otherwise.

    Example: railval reproduce cases/coach-demo/runs/RUN
    """
    with exit_on_error():
        from railval.evidence import reproduce as again

        result = again(run, workers)
    console.print(
        f"archived verdict: {escape(result.verdict_archived)}; now: {escape(result.verdict_now)}",
        highlight=False,
    )
    for row in result.largest:
        console.print(
            f"  {escape(row['quantity'])} {escape(row['signal'])} section "
            f"{escape(row['section'])} ({row['value']}): archived {row['archived']!r}, now "
            f"{row['now']!r} ({row['of_std_limit']:.2e} of the std limit)",
            highlight=False,
        )
    color = {"identical": "green", "within tolerance": "green", "different": "red"}
    console.print(
        f"[bold {color[result.outcome]}]reproduced: {result.outcome}[/]"
        + (
            f" (tolerance {result.tolerance:g} of each quantity's std limit)"
            if result.outcome != "identical"
            else " (every characteristic value equal bit for bit, same verdict)"
        )
    )
    raise typer.Exit(ExitCode.OK if result.outcome != "different" else ExitCode.FAILED)


def report(
    run: Path = typer.Argument(..., help="A run folder (a BagIt bag)."),
    out: Path | None = typer.Option(
        None, "--out", "-o", help="HTML file to write [default: the bag's own report, printed]."
    ),
) -> None:
    """Write the run's self-contained HTML report (verdict, Method 2 table and chart,
    sections, simulated vs measured signals, robustness, provenance; no external
    resources).

    Example: railval report cases/coach-demo/runs/RUN --out report.html
    """
    with exit_on_error():
        from railval.errors import InputError
        from railval.report import write_report

        if not (run / "data" / "provenance.json").is_file():
            raise InputError("not a railval run bag: data/provenance.json is missing", path=run)
        if out is None:
            console.print(str(run / "data" / "outputs" / "report.html"))
            raise typer.Exit(ExitCode.OK)
        write_report(run / "data", out)
    console.print(f"report written to [bold]{escape(str(out))}[/]")


def pack(run: Path = typer.Argument(..., help="A run folder (a BagIt bag).")) -> None:
    """Write a single-file copy RUN.zip of an archived run, for sending (verify accepts it).

    Example: railval pack cases/coach-demo/runs/RUN
    """
    with exit_on_error():
        from railval.evidence import pack as zip_bag
        from railval.evidence import verify as check

        if not check(run).intact:
            err_console.print("[bold red]the bag is not intact[/]: run 'railval verify'")
            raise typer.Exit(ExitCode.FAILED)
        target = zip_bag(run)
    console.print(f"wrote [bold]{escape(str(target))}[/]")
