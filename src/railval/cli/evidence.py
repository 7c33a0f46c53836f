"""``railval verify``, ``keygen``, ``sign``, ``reproduce``, ``report``, ``pack``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer
from rich.markup import escape

from railval.cli.common import ExitCode, console, err_console, exit_on_error


def verify(
    run: Path = typer.Argument(..., help="A run folder (a BagIt bag) or its .zip."),
    key: Path | None = typer.Option(
        None,
        "--key",
        help="Trusted public key(s), PEM (railval keygen NAME writes NAME.pub; several "
        "keys may be concatenated): the bag must be signed by one of them.",
    ),
) -> None:
    """Check an archived run: every file against its SHA-256 in the bag's manifests
    (each modified, missing or added file named, an edited manifest as such); its
    signature, if any (any change after signing named, re-hashed or not; with --key, by
    a trusted key); and the bag against itself (verdict and Method 2 numbers re-derived
    from the archived values and profile, CSV against Parquet, the FMU's SHA-256, every
    file listed in provenance.json). A sweep's bag (railval sweep): every variant's run
    bag so, and the sweep table against the variants' runs. A zip is read member by
    member, within stated limits. Exit 0 intact, 1 not intact, 2 not a bag. (RUN: a run
    folder's name.)

    Example: railval verify cases/coach-demo/runs/RUN
    """
    with exit_on_error():
        from railval.evidence import verify as check

        result = check(run, key)
    for problem in result.problems:
        console.print(f"[red]{escape(problem)}[/]", highlight=False)
    for problem in result.signature.problems:
        console.print(f"[red]signature: {escape(problem)}[/]", highlight=False)
    for problem in result.inconsistencies:
        console.print(f"[red]inconsistent: {escape(problem)}[/]", highlight=False)
    if result.bagit_error and not result.problems:
        console.print(f"[red]bagit: {escape(result.bagit_error)}[/]", highlight=False)
    sig = result.signature
    if sig.status == "unsigned":
        signed = "unsigned"
    else:
        signed = f"signed by {sig.fingerprint} on {sig.signed_utc}" + (
            ", a trusted key" if sig.trusted else "" if sig.trusted is None else ", NOT trusted"
        )
        if sig.trusted is None and sig.status == "valid":
            signed += " (not checked against a trusted key: give --key)"
    if result.intact:
        console.print(
            f"[bold green]{escape(str(run))}: intact[/] ({result.files} files, SHA-256"
            + ("; bagit validation passed" if result.bagit_checked else "")
            + f"; consistent with itself; {escape(signed)})",
            highlight=False,
        )
        raise typer.Exit(ExitCode.OK)
    count = len(result.problems) + len(result.signature.problems) + len(result.inconsistencies)
    console.print(
        f"[bold red]{escape(str(run))}: NOT intact[/] ({count} finding(s); {escape(signed)})",
        highlight=False,
    )
    raise typer.Exit(ExitCode.FAILED)


def keygen(
    name: Path = typer.Argument(..., help="Path and name of the key pair: NAME.key, NAME.pub."),
) -> None:
    """Write a new Ed25519 key pair for signing run bags: NAME.key (private, readable by
    you only; keep it secret) and NAME.pub (public: give it to whoever verifies).
    Existing files are never overwritten.

    Example: railval keygen my-test-house
    """
    with exit_on_error():
        from railval.evidence import keygen as make

        private, public, fp = make(name)
    console.print(
        f"wrote [bold]{escape(str(private))}[/] (private) and [bold]{escape(str(public))}[/] "
        f"(public); fingerprint {fp}",
        highlight=False,
    )


def sign(
    run: Path = typer.Argument(..., help="A run folder (a BagIt bag)."),
    key: Path = typer.Option(..., "--key", help="The private key (NAME.key of railval keygen)."),
) -> None:
    """Sign an archived run: an Ed25519 signature over the SHA-256 of every file of the
    bag, with the time and the signer's public key, in the tag file
    railval-signature.json. The bag must be intact (railval verify) first.

    Example: railval sign cases/coach-demo/runs/RUN --key my-test-house.key
    """
    with exit_on_error():
        from railval.evidence import sign_bag
        from railval.evidence import verify as check

        if not check(run).intact:
            err_console.print("[bold red]the bag is not intact[/]: run 'railval verify'")
            raise typer.Exit(ExitCode.FAILED)
        fp = sign_bag(run, key)
    console.print(f"signed [bold]{escape(str(run))}[/] with {fp}", highlight=False)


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
    effective profile and FMU, copied to a temporary folder) and compare everything it
    archived: characteristic values, Method 2 (every number), the verdict wherever it is
    written, robustness and the simulated signals, each within its stated tolerance
    (docs/evidence.md). A sweep's bag (railval sweep): every variant's run so. Exit 0
    identical or within tolerance, 1 otherwise.

    Example: railval reproduce cases/coach-demo/runs/RUN
    """
    with exit_on_error():
        from railval.evidence import BagFiles, reproduce_sweep
        from railval.evidence import reproduce as again
        from railval.evidence.sweep_bag import is_sweep

        with BagFiles(run) as files:
            sweep = is_sweep(files)
        if sweep:
            results = reproduce_sweep(run, workers)
        else:
            results = [("", again(run, workers))]
    order = ["identical", "within tolerance", "different"]
    for folder, result in results:
        _print_reproduction(result, f"{folder}: " if folder else "")
    outcome = max((r.outcome for _, r in results), key=order.index, default="identical")
    color = {"identical": "green", "within tolerance": "green", "different": "red"}
    count = sum(len(r.differences) for _, r in results)
    console.print(
        f"[bold {color[outcome]}]reproduced: {outcome}[/]"
        + (
            f" ({len(results)} variant{'s' if len(results) != 1 else ''} of the sweep)"
            if sweep
            else ""
        )
        + (
            " (every archived number equal bit for bit, same verdict)"
            if outcome == "identical"
            else f" ({count} difference(s); tolerances in docs/evidence.md)"
        )
    )
    raise typer.Exit(ExitCode.OK if outcome != "different" else ExitCode.FAILED)


def _print_reproduction(result: Any, prefix: str) -> None:
    """One run's reproduction: the verdicts, the inconsistencies, the largest differences."""
    console.print(
        f"{escape(prefix)}archived verdict: {escape(result.verdict_archived)}; now: "
        f"{escape(result.verdict_now)}" + (f"; {result.outcome}" if prefix else ""),
        highlight=False,
    )
    for problem in result.inconsistencies:
        console.print(f"[red]inconsistent: {escape(problem)}[/]", highlight=False)
    for d in result.largest:
        console.print(
            f"  {escape(d['file'])}: {escape(str(d['what']))}: archived {d['archived']!r}, "
            f"now {d['now']!r}"
            + (
                f" ({d['of_tolerance']:.2g} x the tolerance)"
                if d["of_tolerance"] != float("inf")
                else ""
            ),
            highlight=False,
        )
    if len(result.differences) > 10:
        console.print(f"  ... {len(result.differences) - 10} more difference(s)")


def report(
    run: Path = typer.Argument(..., help="A run folder (a BagIt bag)."),
    out: Path | None = typer.Option(
        None,
        "--out",
        "-o",
        help="File to write (HTML, or PDF with --pdf) [default: the bag's own report, "
        "printed; with --pdf RUN.pdf beside the run folder].",
    ),
    pdf: bool = typer.Option(
        False,
        "--pdf",
        help="Print the report to PDF with headless Chromium (every quantity's diagnosis "
        "and every section's signals), for archives that keep PDFs.",
    ),
) -> None:
    """Write the run's self-contained HTML report (verdict, Method 2 table and chart,
    what drives each quantity, every section's simulated and measured signals as
    evaluated, robustness, provenance; plots drawn in the browser, no external
    resources), or print it to PDF.

    Example: railval report cases/coach-demo/runs/RUN --out report.html
    """
    with exit_on_error():
        from railval.errors import InputError
        from railval.evidence.report import write_report

        if not (run / "data" / "provenance.json").is_file():
            raise InputError("not a railval run bag: data/provenance.json is missing", path=run)
        if pdf:
            import tempfile

            from railval.evidence.chromium import print_report

            target = out or run.with_name(run.name + ".pdf")
            with tempfile.TemporaryDirectory(prefix="railval-report-") as tmp:
                html = run / "data" / "outputs" / "report.html"
                if not html.is_file():
                    html = write_report(run / "data", Path(tmp) / "report.html")
                print_report(html, target)
            console.print(f"PDF written to [bold]{escape(str(target))}[/]")
            return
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
