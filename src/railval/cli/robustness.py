"""``railval robustness``: the seeds' section-selection study on archived runs."""

from __future__ import annotations

import contextlib
import json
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
)


def _per_zone_list(text: str, what: str) -> list[int]:
    from railval.errors import InputError

    try:
        values = [int(v) for v in text.split(",") if v.strip()]
    except ValueError as exc:
        raise InputError(
            f"{what}: expected whole numbers separated by commas, got {text!r}"
        ) from exc
    if not values or min(values) < 1:
        raise InputError(f"{what}: expected counts of at least 1, got {text!r}")
    return values


def _settings(zones: tuple[int, ...], per_zone: str, zone: list[str]) -> list[dict[int, int]]:
    from railval.errors import InputError

    ks = _per_zone_list(per_zone, "--per-zone")
    settings = [dict.fromkeys(zones, k) for k in ks]
    for item in zone:
        key, sep, values = item.partition("=")
        if not sep or not key.strip().isdigit():
            raise InputError(f"--zone: expected Z=K[,K...] (e.g. 1=3,5,7), got {item!r}")
        z = int(key)
        if z not in zones:
            raise InputError(f"--zone: zone {z} is not a zone of the case ({zones})")
        for k in _per_zone_list(values, f"--zone {item}"):
            setting = dict.fromkeys(zones, ks[0])
            setting[z] = k
            if setting not in settings:
                settings.append(setting)
    return settings


def _percent(setting: Any) -> str:
    share = 100 * setting.share
    if setting.exact:
        return f"{share:.2f}"
    return f"{share:.2f} ({100 * setting.ci_low:.2f}-{100 * setting.ci_high:.2f})"


def robustness(
    runs: list[Path] = typer.Argument(
        ..., help="Run folders, or case folders (their newest run is used)."
    ),
    per_zone: str = typer.Option(
        "3", "--per-zone", "-k", help="Sections per zone, comma-separated (e.g. 3,5,7,9,13,17)."
    ),
    zone: list[str] = typer.Option(
        [],
        "--zone",
        help="Z=K[,K...]: zone Z with K sections, the others with the first --per-zone "
        "(e.g. 1=3,5,7 for the seeds' asymmetric study); repeatable.",
    ),
    samples: int = typer.Option(
        250_000, "--samples", "-n", help="Random combinations per setting when sampling."
    ),
    seed: int = typer.Option(0, "--seed", help="Seed of the random combinations."),
    exact: bool = typer.Option(
        False,
        "--exact",
        help="Enumerate every combination: states how many and the estimated time first, "
        "shows progress, and refuses more than 10,000,000,000 without --force.",
    ),
    force: bool = typer.Option(
        False, "--force", help="With --exact: enumerate beyond 10,000,000,000 combinations."
    ),
    exact_limit: int = typer.Option(
        2_000_000_000,
        "--exact-limit",
        help="Enumerate when there are at most this many combinations, else sample.",
    ),
    plot: Path | None = typer.Option(
        None, "--plot", help="Draw box plots of the normalised values (PNG or SVG file)."
    ),
    json_out: Path | None = typer.Option(None, "--json", help="Write the results as JSON."),
    scheduler: str | None = scheduler_option("settings"),
    scheduler_file: Path | None = scheduler_file_option(),
    dask_local: int | None = dask_local_option(
        "Run the settings on a Dask LocalCluster of N workers started here."
    ),
) -> None:
    """How often does the Method 2 verdict hold over combinations of the sections?

    Works on the archived characteristic values (nothing is simulated again): for each
    setting, the share of combinations of k sections per zone that validate (exact or
    sampled with a 95 % interval), which quantities fail and how, and the full case's
    margin (1 - its largest normalised value). Exit 0, or 2 for bad input.

    Example: railval robustness cases/coach-demo --per-zone 2,3 --zone 1=3
    """
    with exit_on_error(), contextlib.ExitStack() as stack:
        from railval.robustness import study
        from railval.runfolder import characteristic_values

        mapper = None
        scheduler = cluster_address(scheduler, scheduler_file, dask_local)
        if scheduler is not None or dask_local is not None:
            from railval.execution.dask import dask_map

            mapper = stack.enter_context(dask_map(scheduler, dask_local))
        studies = []
        for path in runs:
            name, table, profile = characteristic_values(path)
            zones = tuple(sorted({int(z) for z in table["zone"]}))
            settings = _settings(zones, per_zone, zone)
            if exact:
                _announce_exact(name, table, profile, settings, force)
            with _progress(exact and mapper is None) as advance:
                studies.append(
                    study(
                        table,
                        profile,
                        settings,
                        name=name,
                        samples=samples,
                        seed=seed,
                        exact=True if exact else None,
                        exact_limit=exact_limit,
                        mapper=mapper,
                        progress=advance,
                    )
                )
        if json_out is not None:
            from railval.io import write_text_atomic

            text = json.dumps([s.to_dict() for s in studies], indent=2, ensure_ascii=False)
            write_text_atomic(text + "\n", json_out)
        if plot is not None:
            from railval.robustness_plot import box_plots

            box_plots(studies, plot)
    _render(studies)
    if json_out is not None:
        console.print(f"results written to [bold]{escape(str(json_out))}[/]")
    if plot is not None:
        console.print(f"box plots written to [bold]{escape(str(plot))}[/]")
    raise typer.Exit(ExitCode.OK)


def _duration(seconds: float) -> str:
    for unit, size in (("days", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if seconds >= 2 * size:
            return f"{seconds / size:,.1f} {unit}"
    return f"{seconds:.1f} s"


def _announce_exact(
    name: str, table: Any, profile: Any, settings: list[dict[int, int]], force: bool
) -> None:
    """Per setting: the number of combinations and the estimated time, on stderr before
    anything is enumerated; refuses more than EXACT_FORCE_LIMIT without --force."""
    from railval.errors import InputError
    from railval.robustness import (
        EXACT_FORCE_LIMIT,
        build_pool,
        combinations_count,
        enumeration_rate,
    )

    pool = build_pool(table, profile)
    sizes = dict(zip(pool.zones, pool.sizes, strict=True))
    for setting in settings:
        if any(k > sizes.get(z, 0) for z, k in setting.items()):
            continue  # run_setting names the problem
        total = combinations_count(pool.sizes, [setting[z] for z in pool.zones])
        rate = enumeration_rate(pool, setting)
        label = "/".join(str(setting[z]) for z in pool.zones)
        line = (
            f"{name}: {label} per zone: {total:,} combinations to enumerate, about "
            f"{_duration(total / rate)} here ({rate / 1e6:.1f} million a second)"
        )
        if total > EXACT_FORCE_LIMIT and not force:
            raise InputError(
                f"--exact: {line}; more than {EXACT_FORCE_LIMIT:,} combinations are only "
                "enumerated with --force (or sample them: leave out --exact)"
            )
        err_console.print(escape(line), highlight=False)


@contextlib.contextmanager
def _progress(show: bool) -> Any:
    """A progress bar on stderr for the enumeration of each setting; yields the study's
    ``progress`` callback (None when not shown)."""
    if not show:
        yield None
        return
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.percentage:>5.1f} %"),
        TimeRemainingColumn(),
        console=err_console,
        transient=True,
    ) as bar:
        tasks: dict[str, Any] = {}

        def advance(setting: dict[int, int], done: int, total: int) -> None:
            label = "/".join(str(k) for k in setting.values()) + " per zone"
            if label not in tasks:
                tasks[label] = bar.add_task(label, total=total)
            bar.update(tasks[label], completed=done)

        yield advance


def _render(studies: list[Any]) -> None:
    table = compact_table(
        "Combinations for which the model is validated [%] (95 % interval when sampled)",
    )
    table.add_column("sections\nper zone")
    for s in studies:
        table.add_column(escape(s.name), justify="right")
    labels = list(dict.fromkeys(setting.label for s in studies for setting in s.settings))
    for label in labels:
        cells = []
        for s in studies:
            match = [x for x in s.settings if x.label == label]
            cells.append(_percent(match[0]) if match else "")
        table.add_row(escape(label), *cells)
    console.print(table)
    for s in studies:
        pool = ", ".join(f"zone {z}: {n}" for z, n in s.pool_sizes.items())
        console.print(
            f"[bold]{escape(s.name)}[/]: pool {escape(pool)}; full case margin "
            f"{s.full_margin:+.2f} (1 - largest normalised value)",
            highlight=False,
        )
        if s.outliers:
            err_console.print(
                "  [yellow]note:[/] sections with a value that fails its quantity in every "
                "combination holding it (missing, not finite, implausible or too far off; "
                f"kept in the pool, counted as 'outlier'): {escape(', '.join(s.outliers))}",
                highlight=False,
            )
        for setting in s.settings:
            how = "all enumerated" if setting.exact else f"{setting.evaluated:,} sampled"
            line = f"  {setting.label} per zone: {setting.combinations:,} combination(s), {how}"
            causes = setting.causes(s.symbols)
            if causes:
                line += "; failing: " + ", ".join(
                    f"{symbol} {kind} {100 * share:.1f} %" for share, symbol, kind in causes
                )
            console.print(escape(line), highlight=False)
            for error in setting.design_errors:
                err_console.print(
                    f"  [yellow]note:[/] {escape(setting.label)}: the profile calls such a "
                    f"selection incomplete: {escape(error)}",
                    highlight=False,
                )
