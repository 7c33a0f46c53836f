"""``railval sweep``: a case's verdict for other values of FMU parameters, and the value
where it changes."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import typer
from rich.markup import escape

from railval.cli.common import (
    ExitCode,
    cluster_address,
    compact_table,
    console,
    dask_local_option,
    err_console,
    exit_on_error,
    scheduler_file_option,
    scheduler_option,
    stoppable,
)


def _n(x: float | None) -> str:
    from railval.method2.result import display_normalised

    return "n/a" if x is None or not math.isfinite(x) else display_normalised(x)


def sweep(
    folder: Path = typer.Argument(..., help="Case folder."),
    set_: list[str] = typer.Option(
        [],
        "--set",
        help="NAME=V1,V2,...: an FMU parameter and the values to run it at (repeat for "
        "more parameters; with --find-boundary, one value each: the others' setting).",
        show_default=False,
    ),
    grid: bool = typer.Option(
        False,
        "--grid",
        help="Every combination of the --set lists (the default).",
    ),
    zipped: bool = typer.Option(
        False,
        "--zip",
        help="Take the --set lists together (first values, second values, ...) instead "
        "of every combination.",
    ),
    find: str | None = typer.Option(
        None,
        "--find-boundary",
        help="NAME=LO..HI: bisect this Real parameter for the value where the verdict changes.",
        show_default=False,
    ),
    tolerance: float | None = typer.Option(
        None,
        "--tolerance",
        help="Width of the interval --find-boundary ends with [the parameter's unit] "
        "[default: (HI - LO) / 64].",
        show_default=False,
    ),
    workers: int = typer.Option(
        0,
        "--workers",
        "-w",
        help="Worker processes (0: one per core) [default: 0].",
        show_default=False,
    ),
    scheduler: str | None = scheduler_option("sections"),
    scheduler_file: Path | None = scheduler_file_option(),
    dask_local: int | None = dask_local_option(
        "Run the sections on a Dask LocalCluster of N workers started for the sweep "
        "(a bisection: for each step)."
    ),
    no_save: bool = typer.Option(False, "--no-save", help="Do not archive the sweep."),
    as_json: bool = typer.Option(False, "--json", help="The sweep as JSON on stdout."),
) -> None:
    """Run the case for other values of its FMU parameters (a worn wheel, another
    friction coefficient, a heavier load): each variant the whole chain, as railval run
    runs the case with those start values; one table of the variants' verdicts, worst
    normalised values and robustness. With --find-boundary, the value of one parameter
    where the verdict changes, by bisection to --tolerance. Every name and value is
    checked against the FMU first (type, declared range); parameters the sections set
    themselves are refused.

    Every variant's sections go to one executor at once: the local pool (--workers) or
    a Dask cluster (--dask-local, --scheduler, --scheduler-file); a bisection runs its
    two ends together, then one midpoint at a time. A failing section costs that
    variant's section only (its verdict incomplete).

    The sweep is archived as one bag, CASE/runs/<time>-sweep-<id>: the sweep table
    (sweep.json, sweep.csv), a report drawing each quantity's normalised mean and std
    against the parameter, and each variant's run as a complete run bag
    (data/variants/NN); verify and reproduce take the sweep bag or a variant's.

    Exit 0 when every variant ran (whatever their verdicts), 2 input error, 3 when a
    variant lost sections (its verdict incomplete), 130 Ctrl-C, 143 SIGTERM.

    Example: railval sweep cases/coach-demo --set mu_tread=0.3,0.4
    """
    with exit_on_error(), stoppable():
        from railval.record import RunSettings

        address = cluster_address(scheduler, scheduler_file, dask_local)
        if grid and zipped:
            from railval.errors import InputError

            raise InputError("give --grid or --zip, not both")
        plan = _plan(folder, set_, find, zipped, tolerance)
        settings = RunSettings(
            workers=workers,
            save=not no_save,
            scheduler=address,
            dask_local=dask_local,
        )
        ran, boundary, bag = _run(plan, settings, tolerance, quiet=as_json)
    case = plan.case
    unit = _units(plan, ran)
    code = ExitCode.SIMULATION_ERROR if any(v.result.failed_sections for v in ran) else ExitCode.OK
    if as_json:
        from railval.io import json_safe
        from railval.sweep import sweep_table

        payload = sweep_table(case, ran, unit, boundary, [_str(v.bag) for v in ran])
        payload["sweep_bag"] = _str(bag)
        typer.echo(json.dumps(json_safe(payload), indent=1, allow_nan=False))
    else:
        _render(case, ran, unit, boundary)
        if bag is not None:
            console.print(f"sweep archived: [bold]{escape(str(bag))}[/]", highlight=False)
    raise typer.Exit(code)


def _units(plan: Any, ran: list[Any]) -> dict[str, str]:
    """Each swept parameter's unit, as the FMU declares it (``""``: none)."""
    variables = plan.description.variable_map()
    return {n: (variables[n].unit or "") for v in ran for n in v.variant.values}


def _str(path: Path | None) -> str | None:
    return None if path is None else str(path)


def _run(plan: Any, settings: Any, tolerance: float | None, quiet: bool) -> tuple[Any, Any, Any]:
    """Run the plan's variants (every variant's sections on one executor at once; a
    bisection: its two ends together, then each midpoint), archived, unless
    ``settings.save`` is off, in one sweep bag. Returns the variants' runs in the order
    they ran, the bisection's boundary (or ``None``) and the sweep bag (or ``None``)."""
    import contextlib

    from railval.evidence.sweep_bag import sweep_bag
    from railval.execution import make_executor
    from railval.sweep import find_boundary, sweep_table

    case = plan.case
    executor = make_executor(settings, len(plan.chosen) * len(case.sections))
    with sweep_bag(case) if settings.save else contextlib.nullcontext() as archive:
        run = _Batches(plan, settings, executor, archive, quiet)
        boundary = None
        if plan.bounded is not None:
            name, low, high = plan.bounded
            width = tolerance if tolerance is not None else (high - low) / 64
            boundary = find_boundary(name, low, high, width, run, plan.fixed)
        else:
            run(plan.chosen)
        if archive is None:
            return run.done, boundary, None
        folders = [f"variants/{v.bag.name}" for v in run.done]
        archive.finish(sweep_table(case, run.done, _units(plan, run.done), boundary, folders))
    return run.done, boundary, archive.target


@dataclass
class _Batches:
    """Runs batches of variants on the sweep's executor, numbering them for the sweep's
    bag in the order they run (``done``), each archived as soon as it is scored."""

    plan: Any
    settings: Any
    executor: Any
    archive: Any  # railval.evidence.sweep_bag.SweepWriter, or None: nothing saved
    quiet: bool
    done: list[Any] = field(default_factory=list)

    def __call__(self, chosen: list[Any]) -> list[Any]:
        from railval.sweep import run_variants

        first = len(self.done)
        self._say(
            f"{len(chosen)} variant(s) x {len(self.plan.case.sections)} sections on the "
            f"{self.executor.name} executor ..."
        )

        def scored(i: int, result: Any) -> Path | None:
            self._say(f"  variant {chosen[i].label}: {result.method2.verdict}")
            return None if self.archive is None else self.archive.save(first + i + 1, result)

        ran = run_variants(
            self.plan.case,
            self.plan.fmu_path,
            chosen,
            self.settings,
            check=self.plan.checked,
            executor=self.executor,
            on_scored=scored,
        )
        self.done.extend(ran)
        return ran

    def _say(self, text: str) -> None:
        if not self.quiet:
            err_console.print(escape(text), highlight=False)


@dataclass(frozen=True)
class _Plan:
    """What a sweep runs: the checked case and its FMU, the variants (for a bisection its
    two ends), the bisection's parameter and range, and the other parameters' values."""

    case: Any
    fmu_path: Path
    checked: Any  # the case's CaseCheck
    description: Any  # the FMU's FmuDescription
    chosen: list[Any]
    bounded: tuple[str, float, float] | None
    fixed: dict[str, Any]


def _plan(
    folder: Path, set_: list[str], find: str | None, zipped: bool, tolerance: float | None
) -> _Plan:
    """The sweep's plan, every option and value checked before anything runs."""
    from railval.errors import InputError
    from railval.pipeline import fmu_description, load_and_check
    from railval.sweep import Variant, check_variants, parse_range, parse_set, variants

    sets = [parse_set(text) for text in set_]
    bounded = parse_range(find) if find is not None else None
    if bounded is None and tolerance is not None:
        raise InputError("--tolerance goes with --find-boundary")
    if bounded is not None:
        if zipped:
            raise InputError("--zip goes with several --set lists, not --find-boundary")
        several = [name for name, values in sets if len(values) != 1]
        if several:
            raise InputError(
                f"--set {', '.join(several)}: with --find-boundary each --set gives "
                "one value (the other parameters' setting)"
            )
    case, fmu_path, checked = load_and_check(folder)
    description = fmu_description(fmu_path)
    fixed = {n: values[0] for n, values in sets}
    if bounded is not None:
        name, low, high = bounded
        if name in fixed:
            raise InputError(f"--find-boundary {name}: also given with --set")
        variable = description.variable_map().get(name)
        if variable is not None and not variable.is_real:
            raise InputError(
                f"--find-boundary {name}: a {variable.type} parameter; bisection needs a Real one"
            )
        if tolerance is not None and not (math.isfinite(tolerance) and tolerance > 0):
            raise InputError(f"--tolerance {tolerance!r}: a positive, finite width is needed")
        chosen = [Variant({**fixed, name: low}), Variant({**fixed, name: high})]
    else:
        chosen = variants(sets, zipped)
    check_variants(case, description, chosen)
    return _Plan(case, fmu_path, checked, description, chosen, bounded, fixed)


def _render(case: Any, ran: list[Any], unit: dict[str, str], boundary: Any) -> None:
    """The variants' table and the boundary's line."""
    if boundary is None:
        _table(case, ran, unit)
        return
    # the bisection's runs in the parameter's order
    _table(case, sorted(ran, key=lambda v: v.variant.values[boundary.name]), unit)
    u = unit.get(boundary.name, "")
    u = "" if u in ("", "1", "-") else f" {u}"
    if boundary.found:
        console.print(
            f"[bold]{escape(boundary.name)}[/]: the verdict changes between "
            f"{boundary.low:.6g}{u} ({boundary.verdict_low}) and {boundary.high:.6g}{u} "
            f"({boundary.verdict_high}), {len(ran)} runs",
            highlight=False,
        )
    else:
        console.print(
            f"[yellow]{escape(boundary.name)}: no boundary found in "
            f"{boundary.low:.6g} .. {boundary.high:.6g}{u}: {escape(boundary.reason)}[/]",
            highlight=False,
        )


def _table(case: Any, ran: list[Any], unit: dict[str, str]) -> None:
    from railval.sweep import shown

    names = list(dict.fromkeys(n for v in ran for n in v.variant.values))
    table = compact_table(
        f"{case.name}: variants ({'SYNTHETIC measurements' if case.synthetic else 'measured'})"
    )
    for name in names:
        label = f"{name}\n[{unit.get(name) or '-'}]"
        table.add_column(escape(label), justify="right")
    for column in ("verdict", "worst\n|mean|/lim", "worst\nstd/lim", "robust-\nness", "run"):
        table.add_column(
            escape(column), justify="left" if column in ("verdict", "run") else "right"
        )
    color = {"validated": "green", "not validated": "red", "incomplete": "yellow"}
    for v in ran:
        mean, mean_q = v.worst("mean")
        std, std_q = v.worst("std")
        share = v.robustness_share
        table.add_row(
            *(escape(shown(v.variant.values[n]) if n in v.variant.values else "") for n in names),
            f"[{color[v.verdict]}]{v.verdict}[/]",
            f"{_n(mean)} {escape(mean_q)}",
            f"{_n(std)} {escape(std_q)}",
            "-" if share is None else f"{100 * share:.0f} %",
            "-" if v.bag is None else escape(f"variants/{v.bag.name}"),
        )
    console.print(table)
