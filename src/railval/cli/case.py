"""``railval case``, ``railval run``, ``railval synth``, ``railval demo``."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import typer
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from railval.cli.common import (
    CONTEXT,
    ExitCode,
    cluster_address,
    compact_table,
    console,
    dask_local_option,
    err_console,
    exit_on_error,
    quantity_label,
    scheduler_file_option,
    scheduler_option,
    stoppable,
)

if TYPE_CHECKING:
    from railval.pipeline import RunResult

app = typer.Typer(
    help="Check case folders.\n\nExample: railval case check cases/coach-demo",
    context_settings=CONTEXT,
    no_args_is_help=True,
)


def _load_and_check(folder: Path):  # type: ignore[no-untyped-def]
    from railval.pipeline import load_and_check

    return load_and_check(folder)


def _compliance(messages: list[str]) -> None:
    from railval.case.measured import NOTE

    for message in messages:
        if message.startswith(NOTE):  # how the measured data were read (units, resampling)
            console.print(
                f"[yellow]measured data[/]: {escape(message[len(NOTE) :])}", highlight=False
            )
        elif message.startswith(("FMU: ", "FMU log: ", "FMU output: ")):  # the FMU layer's
            label, _, text = message.partition(": ")
            console.print(f"[yellow]{label}[/]: {escape(text)}", highlight=False)
        else:
            console.print(f"[yellow]standard compliance[/]: {escape(message)}", highlight=False)


@app.command("check")
def check(folder: Path = typer.Argument(..., help="Case folder.")) -> None:
    """Read everything in a case folder and list all problems at once (exit 2 if any);
    then the Method 2 design of the comparison: what would make the verdict incomplete
    (exit 1 if anything).

    Example: railval case check cases/coach-demo
    """
    with exit_on_error():
        case, _, checked = _load_and_check(folder)
        from railval.case import design_table
        from railval.method2 import design_findings

        design = design_findings(design_table(case), case.profile)
    _compliance(checked.warnings)
    if case.profile.relaxed:
        console.print(
            f"[yellow]profile[/]: {escape(case.profile.relaxed_text())} "
            "(design.relax_seed_design_rules = true; every verdict says so)",
            highlight=False,
        )
    for finding in design:
        label = "[red]incomplete:[/]" if finding.severity == "error" else "[yellow]warning:[/]"
        console.print(f"{label} {escape(finding.message)}", highlight=False)
    if any(f.severity == "error" for f in design):
        console.print(
            f"[bold red]{escape(str(folder))}: the Method 2 verdict would be incomplete[/] "
            f"({sum(f.severity == 'error' for f in design)} design problem(s))"
        )
        raise typer.Exit(ExitCode.FAILED)
    console.print(
        f"[bold green]{escape(str(folder))}: no problems[/] ({len(case.sections)} sections, "
        f"{len(case.quantities)} quantities{', synthetic' if case.synthetic else ''})"
    )


def _progress() -> Progress:
    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=err_console,
        transient=True,
    )


def run(
    folder: Path = typer.Argument(..., help="Case folder."),
    workers: int = typer.Option(
        0,
        "--workers",
        "-w",
        help="Worker processes (0: one per core, at most one per section) [default: 0].",
        show_default=False,
    ),
    no_save: bool = typer.Option(False, "--no-save", help="Do not write a run folder."),
    zip_copy: bool = typer.Option(
        False, "--zip", help="Also write a single-file copy RUN.zip of the run's bag."
    ),
    sign: Path | None = typer.Option(
        None,
        "--sign",
        help="Sign the run's bag with this private key (railval keygen NAME writes NAME.key).",
    ),
    section_timeout: float | None = typer.Option(
        None,
        "--section-timeout",
        min=0.001,
        help="Wall-clock limit of one section's run [s] [default: 30 s + 10 s per "
        "simulated second].",
        show_default=False,
    ),
    scheduler: str | None = scheduler_option("sections"),
    scheduler_file: Path | None = scheduler_file_option(),
    dask_local: int | None = dask_local_option(
        "Run the sections on a Dask LocalCluster of N workers started for the run."
    ),
) -> None:
    """Simulate every section, process signals the EN 14363 way and score Method 2.

    Each section runs in an isolated worker process: a section whose FMU crashes, hangs
    past the section timeout, fails or returns non-finite values is reported with its
    reason, the others finish, and the verdict is incomplete (exit 3).

    Exit 0 validated, 1 not validated or incomplete, 2 input error, 3 simulation error
    (sections that failed), 130 Ctrl-C, 143 SIGTERM.

    Example: railval run cases/coach-demo --workers 2
    """
    with exit_on_error(), stoppable():
        from railval.errors import InputError
        from railval.evidence import write_bag
        from railval.pipeline import run_case
        from railval.record import RunSettings

        case, fmu_path, checked = _load_and_check(folder)
        scheduler = cluster_address(scheduler, scheduler_file, dask_local)
        if sign is not None:
            if no_save:
                raise InputError("--sign signs the run folder: it cannot go with --no-save")
            from railval.evidence.sign import _private_key

            _private_key(sign)  # refused before the simulation, not after it
        settings = RunSettings(
            workers=workers,
            save=not no_save,
            section_timeout_s=section_timeout,
            scheduler=scheduler,
            dask_local=dask_local,
        )
        with _progress() as progress:
            task = progress.add_task("simulating sections", total=len(case.sections))
            result = run_case(
                case,
                fmu_path,
                settings,
                progress=lambda _s: progress.advance(task),
                check=checked,
            )
        bag = write_bag(result, zip_copy=zip_copy, sign_key=sign) if settings.save else None
    render(result, bag)
    if result.failed_sections:
        raise typer.Exit(ExitCode.SIMULATION_ERROR)
    raise typer.Exit(ExitCode.OK if result.method2.verdict == "validated" else ExitCode.FAILED)


def _normalised(x: float, flagged: bool = False) -> str:
    """A normalised value, green when within its limit (and no value is implausible)."""
    from railval.method2.result import display_normalised

    color = "green" if x <= 1 and not flagged else "red"
    return f"[{color}]{display_normalised(x)}[/]"


def _to_limit(x: float, limit: float) -> str:
    """A mean or std to 1 % of its limit or finer, without "-0.00"."""
    from railval.method2.result import display_fixed

    decimals = max(0, 2 - math.floor(math.log10(limit))) if limit > 0 else 3
    return display_fixed(x, decimals)


def render(result: RunResult, folder: Path | None = None) -> None:
    """Method 2 tables of a run (and where it was archived: ``folder``, its bag)."""
    m2 = result.method2
    console.print(_method2_table(result))
    flagged = [s for s in m2.quantities if s.implausible]
    if flagged:
        console.print(
            "[bold red]! implausible values[/] (not finite, or outside the profile's "
            "plausible range; each named below): "
            + escape(", ".join(f"{s.symbol} {s.implausible}" for s in flagged))
            + "; such a quantity fails and the verdict cannot be validated",
            highlight=False,
        )
    console.print(_zones_table(result))
    failing = [s.symbol for s in m2.quantities if s.passed is False]
    if failing:
        console.print(
            f"[bold red]beyond the validation limits:[/] {escape(', '.join(failing))}",
            highlight=False,
        )
    for f in m2.findings:
        style = {"error": "red", "warning": "yellow", "notice": "cyan"}[f.severity]
        console.print(f"[{style}]{f.severity}[/]: {escape(f.message)}", highlight=False)
    _compliance([str(w) for w in result.warnings])
    for r in result.robustness:
        how = "all" if r.exact else f"{r.evaluated:,} sampled"
        interval = (
            "" if r.exact else f", 95 % interval {100 * r.ci_low:.1f}-{100 * r.ci_high:.1f} %"
        )
        console.print(
            f"robustness: {100 * r.share:.1f} % of the {r.combinations:,} selections of "
            f"{escape(r.label)} sections per zone validate ({how}{interval})",
            highlight=False,
        )
    _verdict(result, folder)


def _verdict(result: RunResult, folder: Path | None) -> None:
    """The verdict with the stages' times, and where the run was archived."""
    m2 = result.method2
    color = {"validated": "green", "not validated": "red", "incomplete": "yellow"}[m2.verdict]
    t = result.timings
    console.print(
        # the sections are processed here while the workers simulate the next ones: the
        # processing time is mostly inside the simulation's, not after it
        f"[bold {color}]verdict: {escape(m2.verdict_text)}[/]  "
        f"(simulation {t.simulation_s:.1f} s, "
        f"processing {t.processing_s:.2f} s meanwhile, scoring {t.scoring_s:.3f} s)"
    )
    if folder is not None:
        console.print(f"run archived as the BagIt bag [bold]{escape(str(folder))}[/]")
        report = folder / "data" / "outputs" / "report.html"
        console.print(f"report: [bold]{escape(str(report))}[/]")
        zipped = folder.with_name(folder.name + ".zip")
        if zipped.is_file():
            console.print(f"single-file copy: [bold]{escape(str(zipped))}[/]")


def _method2_table(result: RunResult) -> Table:
    """Method 2 per quantity: means and stds against their limits."""
    case, m2 = result.case, result.method2
    title = f"{case.name}: EN 14363:2016 Validation Method 2"
    if case.synthetic:
        title += " (SYNTHETIC measurements)"
    # two-line headers, the unit with the quantity, means and stds to 1 % of their
    # limits: the table fits an 80-column terminal
    table = compact_table(
        title,
        caption="mean, std: of simulation - measurement over the sections",
        caption_justify="left",
    )
    for column in (
        "quantity",
        "n",
        "mean",
        "std",
        "limits\nmean, std",
        "|mean|\n/limit",
        "std\n/limit",
        "limit\nstatus",
    ):
        table.add_column(column, justify="left" if column == "quantity" else "right")
    for s in m2.quantities:
        status = s.limit_status if s.limit_status != "provisional" else "[yellow]provisional[/]"
        label = quantity_label(s.symbol, s.unit)
        if s.implausible:
            label += f" [bold red]! {s.implausible}[/]"
        table.add_row(
            label,
            str(s.n),
            _to_limit(s.mean, s.limit_mean),
            _to_limit(s.std, s.limit_std),
            f"{s.limit_mean:g}, {s.limit_std:g}",
            _normalised(s.normalised_mean, bool(s.implausible)),
            _normalised(s.normalised_std, bool(s.implausible)),
            status,
        )
    return table


def _zones_table(result: RunResult) -> Table:
    """Sections per zone, and how many of them failed."""
    case = result.case
    zones = compact_table("Sections per zone")
    zones.add_column("zone")
    zones.add_column("sections", justify="right")
    zones.add_column("failed", justify="right")
    for zone in sorted({s.zone for s in case.sections}):
        in_zone = [s.id for s in case.sections if s.zone == zone]
        lost = sum(sid in result.failed_sections for sid in in_zone)
        zones.add_row(str(zone), str(len(in_zone)), f"[red]{lost}[/]" if lost else "0")
    return zones


def synth(
    recipe: Path = typer.Argument(..., help="Recipe TOML of the virtual on-track test."),
    out: Path = typer.Option(..., "--out", "-o", help="Case folder to write."),
    force: bool = typer.Option(False, "--force", help="Replace an existing case folder."),
    workers: int = typer.Option(
        0,
        "--workers",
        "-w",
        help="Worker processes for the truth runs of a recipe with draws = "
        '"per-section" (0: one per core) [default: 0].',
        show_default=False,
    ),
) -> None:
    """Write a synthetic case: virtual on-track test with a deliberately different truth.
    A recipe with draws = "per-section" runs its truth simulations on the local pool
    (each section's random draws its own); otherwise one after the other.

    Example: railval synth cases/recipes/coach-demo.toml --out cases/coach-demo --force
    """
    with exit_on_error(), _progress() as progress:
        from railval.synth import read_recipe, synthesize_case

        total = sum(read_recipe(recipe).sections_per_zone)
        task = progress.add_task("measuring (virtual test)", total=total)
        case = synthesize_case(
            recipe,
            out,
            force=force,
            progress=lambda _s: progress.advance(task),
            workers=workers,
        )
    console.print(
        f"wrote synthetic case [bold]{escape(str(out))}[/] ({len(case.sections)} sections)"
    )


def demo(
    workers: int = typer.Option(
        0,
        "--workers",
        "-w",
        help="Worker processes (0: one per core, at most one per section) [default: 0].",
        show_default=False,
    ),
) -> None:
    """Build the example coach FMU if needed and run cases/coach-demo end to end.

    From an installed railval (not a clone of its repository), the packaged demo case
    and FMU sources are copied once into the user's cache folder (RAILVAL_CACHE_DIR
    where set), where the FMU is built and the runs are saved.

    Example: railval demo
    """
    with exit_on_error():
        from railval.demo import demo_case

        folder, copied = demo_case()
    if copied:
        console.print(
            f"demo case: [bold]{escape(str(folder))}[/] (the installed package's demo, "
            "copied here: the FMU is built and the runs are saved in this folder)"
        )
    run(
        folder,
        workers=workers,
        no_save=False,
        zip_copy=False,
        section_timeout=None,
        scheduler=None,
        scheduler_file=None,
        dask_local=None,
        sign=None,
    )
