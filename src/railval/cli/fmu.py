"""``railval fmu``: build, describe and check FMUs."""

from __future__ import annotations

import enum
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import typer
from rich.markup import escape
from rich.table import Table

from railval.cli.common import CONTEXT, ExitCode, compact_table, console, exit_on_error


class Interface(enum.StrEnum):
    """FMI interface names accepted on the command line."""

    ModelExchange = "ModelExchange"
    CoSimulation = "CoSimulation"


app = typer.Typer(
    help="Build, describe and check FMUs.\n\nExample: railval fmu check build/RailCoach.fmu",
    context_settings=CONTEXT,
    no_args_is_help=True,
)


@app.command("build")
def build(
    folder: Path = typer.Argument(
        ..., help="Unpacked source-code FMU (modelDescription.xml, sources/)."
    ),
    out: Path | None = typer.Option(
        None, "--out", "-o", help="Archive to write [default: FOLDER.fmu]."
    ),
    force: bool = typer.Option(False, "--force", help="Rebuild even when up to date."),
) -> None:
    """Compile a source-code FMU for this platform with the system C compiler.

    The FMI headers come from the installed FMPy. Rebuilds only when the sources or
    the model description changed.

    Example: railval fmu build fmus/RailCoach/fmi2 --out build/RailCoach.fmu
    """
    with exit_on_error():
        from railval.fmu import build_fmu

        result = build_fmu(folder, out, force=force)
    if result.rebuilt:
        console.print(f"built [bold]{escape(str(result.fmu))}[/] ({', '.join(result.libraries)})")
    else:
        console.print(f"[bold]{escape(str(result.fmu))}[/] is up to date")


def _start_text(start: object) -> str:
    """A start value as written, numbers in %g (30000000.0 -> 3e+07)."""
    if start is None:
        return ""
    try:
        return f"{float(start):g}"  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return str(start)


@app.command("info")
def info(fmu: Path = typer.Argument(..., help="A .fmu file or unpacked FMU folder.")) -> None:
    """Show an FMU's version, interfaces, identification and variables.

    Example: railval fmu info build/RailCoach.fmu
    """
    with exit_on_error():
        from railval.fmu import FmuPackage
        from railval.fmu.package import binary_platforms, platform_folder

        with FmuPackage(fmu) as package:
            d = package.description
            platforms = binary_platforms(package.root)
            bridged = [i for i in d.interfaces if package.windows_dll(i) is not None]
        here = platform_folder(d.fmi_version)
    head = Table(title=escape(f"FMU {fmu}"), show_header=False, title_justify="left")
    head.add_column(style="bold")
    head.add_column()
    head.add_row("model name", escape(d.model_name))
    head.add_row("FMI version", d.fmi_version)
    head.add_row("interfaces", escape(", ".join(d.interfaces)))
    head.add_row("GUID" if d.fmi_version.startswith("2") else "instantiation token", escape(d.guid))
    head.add_row("generation tool", escape(d.generation_tool or "-"))
    head.add_row("description", escape(d.description or "-"))
    if d.needs_execution_tool:
        head.add_row("needs execution tool", escape(", ".join(d.needs_execution_tool)))
    if d.default_experiment:
        head.add_row(
            "default experiment",
            ", ".join(f"{k} = {v:g}" for k, v in d.default_experiment.items()),
        )
    head.add_row(
        "binaries",
        escape(", ".join(platforms)) + f" (none for this platform, {here})"
        if platforms and here not in platforms
        else escape(", ".join(platforms)) or f"none (this platform: {here})",
    )
    if bridged:
        from railval.fmu.wine import ROUTE, missing_tools

        lacking = missing_tools()
        head.add_row(
            "runs as",
            escape(f"{ROUTE} ({', '.join(bridged)})")
            + (escape(f"; this machine lacks {', '.join(lacking)}") if lacking else ""),
        )
    head.add_row("sources included", "yes" if d.has_sources else "no")
    console.print(head)
    # one compact table per causality: the descriptions get the width of the terminal
    order = ["parameter", "calculatedParameter", "structuralParameter", "input", "output"]
    present = {v.causality for v in d.variables}
    causalities = [c for c in order if c in present] + sorted(present - set(order))
    for causality in causalities:
        group = [v for v in d.variables if v.causality == causality]
        variabilities = sorted({v.variability for v in group})
        title = f"{len(group)} {causality} variables ({', '.join(variabilities)})"
        table = compact_table(title)
        table.add_column("name", no_wrap=True, style="bold")
        if len(variabilities) > 1:
            table.add_column("variability", no_wrap=True)
        table.add_column("unit", no_wrap=True)
        table.add_column("start", no_wrap=True)
        table.add_column("description")
        for v in group:
            cells = [v.name] + ([v.variability] if len(variabilities) > 1 else [])
            start_text = _start_text(v.start)
            table.add_row(*map(escape, [*cells, v.unit or "", start_text, v.description]))
        console.print(table)


def _summary_table(title: str, signals: Any, units: Mapping[str, str]) -> Table:
    """min, max and final value per variable; samples that are not finite are counted in a
    column of their own (shown only when there are any) and left out of min and max, so
    that a NaN neither hides in nor poisons the other figures."""
    import numpy as np

    values = signals.to_numpy(dtype=float, copy=False)
    finite = np.isfinite(values)
    bad = (~finite).sum(axis=0)
    table = compact_table(title)
    table.add_column("variable", style="bold", no_wrap=True)
    table.add_column("unit")
    for column in ("min", "max", "final"):
        table.add_column(column, justify="right")
    if bad.any():
        table.add_column("not finite", justify="right", style="red")
    for j, name in enumerate(signals.columns):
        column = values[finite[:, j], j]
        extremes = [f"{column.min():.6g}", f"{column.max():.6g}"] if column.size else ["-", "-"]
        final = f"{values[-1, j]:.6g}" if len(values) else "-"
        cells = [escape(str(name)), escape(units.get(name, "")), *extremes, final]
        if bad.any():
            cells.append(str(bad[j]) if bad[j] else "")
        table.add_row(*cells)
    return table


ALLOW_TOOL_HELP = (
    'Run an FMU that declares needsExecutionTool="true" (its tool must be installed here).'
)
NO_VALIDATE_HELP = "Do not refuse a modelDescription.xml that fails FMI schema validation."


@app.command("check")
def check(
    fmu: Path = typer.Argument(..., help="A .fmu file or unpacked FMU folder."),
    allow_execution_tool: bool = typer.Option(
        False, "--allow-execution-tool", help=ALLOW_TOOL_HELP
    ),
    no_validate: bool = typer.Option(False, "--no-validate", help=NO_VALIDATE_HELP),
) -> None:
    """Validate an FMU, load its binary and run a short smoke simulation per interface;
    list every problem, and the reset self-test.

    Exit 0 when no problem is found (warnings do not count), 1 otherwise, 2 when the FMU
    does not exist.

    Example: railval fmu check build/RailCoach.fmu
    """
    with exit_on_error():
        from railval.fmu import check_fmu

        report = check_fmu(fmu, allow_execution_tool=allow_execution_tool, validate=not no_validate)
    for line in report.passed:
        console.print(f"[green]ok[/]      {escape(line)}", highlight=False)
    for line in report.warnings:
        console.print(f"[yellow]warning[/] {escape(line)}", highlight=False)
    for line in report.problems:
        console.print(f"[red]problem[/] {escape(line)}", highlight=False)
    console.print(f"tool dependency: {escape(report.tool_dependency)}", highlight=False)
    if report.ok:
        console.print(f"[bold green]{escape(str(fmu))}: no problems found[/]")
        raise typer.Exit(ExitCode.OK)
    console.print(f"[bold red]{escape(str(fmu))}: {len(report.problems)} problem(s) found[/]")
    raise typer.Exit(ExitCode.FAILED)


def _parse_assignments(items: list[str]) -> dict[str, float | str]:
    values: dict[str, float | str] = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name:
            raise typer.BadParameter(f"'{item}' is not NAME=VALUE", param_hint="--set")
        try:
            values[name.strip()] = float(text)
        except ValueError:
            values[name.strip()] = text
    return values


@app.command("simulate")
def simulate(
    fmu: Path = typer.Argument(..., help="A .fmu file or unpacked FMU folder."),
    stop_time: float | None = typer.Option(
        None, "--stop-time", "-t", help="Stop time [s] [default: the FMU's default experiment]."
    ),
    start_time: float = typer.Option(0.0, "--start-time", help="Start time [s]."),
    output_interval: float | None = typer.Option(
        None, "--output-interval", "-d", help="Output interval [s] [default: the FMU's step size]."
    ),
    interface: Interface | None = typer.Option(
        None, "--interface", "-i", help="Interface [default: ModelExchange when offered]."
    ),
    engine: str = typer.Option(
        "auto",
        "--engine",
        help="Engine that drives the FMU: auto (native where it supports the FMU, else "
        "fmpy), native (compiled) or fmpy (reference).",
    ),
    reuse: str = typer.Option(
        "fresh", "--reuse", help="Instance per run: fresh, or reset (after a self-test)."
    ),
    allow_execution_tool: bool = typer.Option(
        False, "--allow-execution-tool", help=ALLOW_TOOL_HELP
    ),
    no_validate: bool = typer.Option(False, "--no-validate", help=NO_VALIDATE_HELP),
    strict: bool = typer.Option(
        False,
        "--strict",
        help="An FMU that ends the run before the stop time is an error (exit 3) instead "
        "of a warning.",
    ),
    set_: list[str] = typer.Option([], "--set", "-s", help="Start value NAME=VALUE (repeatable)."),
    inputs: Path | None = typer.Option(
        None, "--inputs", help="CSV of inputs: first column time [s], one column per FMU input."
    ),
    output: list[str] = typer.Option(
        [], "--output", help="Variable to record (repeatable) [default: all outputs]."
    ),
    out: Path | None = typer.Option(
        None, "--out", "-o", help="Write the recorded signals to this CSV file."
    ),
    tolerance: float = typer.Option(
        1e-6, "--tolerance", help="Relative tolerance of the Model Exchange solver."
    ),
) -> None:
    """Run an FMU once and summarise (or save) its outputs.

    Example: railval fmu simulate build/RailCoach.fmu -t 2 -d 0.01 --set speed=30 --out result.csv
    """
    start_values = _parse_assignments(set_)
    with exit_on_error():
        from railval.fmu import Fmu
        from railval.io import read_input_csv, write_csv_atomic

        table_in = read_input_csv(inputs) if inputs is not None else None
        began = time.perf_counter()
        with Fmu(
            fmu,
            interface=interface.value if interface else None,
            engine=engine,
            reuse=reuse,  # type: ignore[arg-type]
            allow_execution_tool=allow_execution_tool,
            validate=not no_validate,
        ) as model:
            engine_used = f"{model.engine} ({model.engine_reason})" if engine == "auto" else ""
            route = model.route if model.bridged else ""
            result = model.simulate(
                table_in,
                start_values=start_values,
                start_time=start_time,
                stop_time=stop_time,
                output_interval=output_interval,
                outputs=output or None,
                relative_tolerance=tolerance,
                strict=strict,
            )
        elapsed = time.perf_counter() - began
        if out is not None:
            write_csv_atomic(result.signals, out, result.units)
    signals = result.signals
    span = (
        f"{len(signals)} samples, t = {signals.index[0]:g} .. {signals.index[-1]:g} s"
        if len(signals)
        else "no samples"
    )
    title = f"{fmu}: {span} ({result.interface}, engine {result.engine}, {elapsed:.3f} s wall)"
    if signals.columns.empty:
        console.print(escape(title), highlight=False)
        console.print(
            "[yellow]no variables recorded:[/] the FMU declares no outputs; name the "
            "variables to record with --output NAME ('railval fmu info' lists them)",
            highlight=False,
        )
    else:
        console.print(_summary_table(title, signals, result.units))
    if engine_used:
        console.print(f"engine: {escape(engine_used)}", highlight=False)
    if route:
        console.print(f"binary: {escape(route)}", highlight=False)
    for line in result.warnings:
        console.print(f"[yellow]warning:[/] {escape(line)}", highlight=False)
    if out is not None:
        console.print(f"signals written to [bold]{escape(str(out))}[/]")
