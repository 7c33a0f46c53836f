"""Speed-up of the executors over a serial run, on a 25-per-zone case (100 sections).

The case is the seeds' coach DE/CH pool (``cases/recipes/coach-de-ch.toml``), synthesised
once into ``build/bench-executors/`` (a few minutes the first time). Each executor runs
every section of it; the baseline is the serial executor in this process, measured in the
same run. Wall times include each executor's start-up (worker processes, a Dask
LocalCluster) and the processing and scoring, as a user sees them.

    uv run python benchmarks/bench_executors.py [--workers 2]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

# railval is imported inside main(): Dask's worker processes start by importing this
# script (multiprocessing's spawn), and should pay no more than the `railval` command does

ROOT = Path(__file__).parents[1]
CASE = ROOT / "build" / "bench-executors" / "coach-de-ch"


def main() -> None:
    from rich.console import Console
    from rich.table import Table

    from railval.execution.dask import DaskExecutor
    from railval.execution.local import LocalExecutor
    from railval.execution.serial import SerialExecutor
    from railval.pipeline import load_and_check, run_case
    from railval.synth import synthesize_case

    parser = argparse.ArgumentParser()
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    if not (CASE / "case.toml").is_file():
        print(f"synthesising {CASE} (once) ...")
        synthesize_case(ROOT / "cases" / "recipes" / "coach-de-ch.toml", CASE, force=True)
    case, fmu, _ = load_and_check(CASE)
    n = args.workers
    executors = [
        ("serial (baseline)", SerialExecutor()),
        (f"local process pool, {n} workers", LocalExecutor(n)),
        (f"Dask LocalCluster, {n} workers", DaskExecutor(local_workers=n)),
    ]
    rows = []
    reference = None
    for label, executor in executors:
        began = time.perf_counter()
        result = run_case(case, fmu, executor=executor)
        wall = time.perf_counter() - began
        assert not result.failed_sections, result.failed_sections
        if reference is None:
            reference = result.characteristic
        identical = result.characteristic.equals(reference)
        rows.append((label, wall, result.timings["simulation_s"], identical))
    base, base_sim = rows[0][1], rows[0][2]
    table = Table(
        title=f"railval run on {len(case.sections)} sections ({CASE.name}), {os.cpu_count()} cores"
    )
    columns = (
        "executor",
        "wall [s]",
        "speed-up (wall)",
        "simulation [s]",
        "speed-up (simulation)",
        "values",
    )
    for column in columns:
        table.add_column(column, justify="left" if column == "executor" else "right")
    for label, wall, sim, identical in rows:
        table.add_row(
            label,
            f"{wall:.1f}",
            f"{base / wall:.2f}x",
            f"{sim:.1f}",
            f"{base_sim / sim:.2f}x",
            "identical" if identical else "DIFFERENT",
        )
    Console(width=140).print(table)
    print(
        "wall: the whole run as a user sees it (start-up, simulation, processing, scoring); "
        "simulation: the executor's stage alone (worker and cluster start-up included)"
    )


if __name__ == "__main__":
    main()
