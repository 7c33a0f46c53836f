"""What a sweep costs against the plain runs it replaces, on the same workers.

The demo case (``cases/coach-demo``, 16 sections) for N values of the tread friction
``mu_tread``: once as N plain runs one after the other (``run_case`` with that start
value, each on a fresh local pool of W workers: what a user copying case folders would
do, and what ``railval sweep`` did before its variants shared one executor), and once as
one sweep (``run_variants``: every variant's sections queued on one pool of W workers at
once). Both in this process, loading and checking the case outside (the same for both),
nothing archived. Each is repeated ``--repeat`` times, taking turns; the table gives the
medians and the ratio sweep / sum of runs (the issue's target: at most 1.2), and checks
that every variant's characteristic values equal its plain run's, bit for bit.

    uv run python benchmarks/bench_sweep.py [--variants 10] [--workers 2] [--repeat 2]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from pathlib import Path

import pandas as pd
from rich.console import Console
from rich.table import Table

ROOT = Path(__file__).parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args()

    from railval.execution import make_executor
    from railval.pipeline import load_and_check, run_case
    from railval.record import RunSettings
    from railval.sweep import Variant, run_variants

    case, fmu, check = load_and_check(ROOT / "cases" / "coach-demo")
    settings = RunSettings(workers=args.workers, save=False)
    chosen = [Variant({"mu_tread": round(0.25 + 0.02 * i, 4)}) for i in range(args.variants)]
    times: dict[str, list[float]] = {"runs": [], "sweep": []}
    plain: list[pd.DataFrame] = []
    swept: list[pd.DataFrame] = []
    for repeat in range(args.repeat):
        for kind in ("runs", "sweep") if repeat % 2 == 0 else ("sweep", "runs"):
            began = time.perf_counter()
            if kind == "runs":
                plain = [
                    run_case(
                        dataclasses.replace(case, start_values={**case.start_values, **v.values}),
                        fmu,
                        settings,
                        check=check,
                    ).characteristic
                    for v in chosen
                ]
            else:
                executor = make_executor(settings, len(chosen) * len(case.sections))
                ran = run_variants(case, fmu, chosen, settings, check=check, executor=executor)
                swept = [v.result.characteristic for v in ran]
            times[kind].append(time.perf_counter() - began)
    same = all(a.equals(b) for a, b in zip(plain, swept, strict=True))
    runs, sweep = statistics.median(times["runs"]), statistics.median(times["sweep"])
    table = Table(
        title=f"{len(chosen)} variants x {len(case.sections)} sections of {case.name}, "
        f"{args.workers} workers, median of {args.repeat}"
    )
    for column in ("what", "wall / s", "per variant / s", "ratio"):
        table.add_column(column, justify="left" if column == "what" else "right")
    table.add_row(
        "plain runs, one after the other (baseline)",
        f"{runs:.1f}",
        f"{runs / len(chosen):.2f}",
        "1.00",
    )
    table.add_row(
        "sweep: all variants on one executor",
        f"{sweep:.1f}",
        f"{sweep / len(chosen):.2f}",
        f"{sweep / runs:.2f}",
    )
    Console().print(table)
    print(
        f"target: sweep <= 1.2 x the sum of the runs: {'met' if sweep <= 1.2 * runs else 'NOT met'}"
        f"; every variant's values equal its plain run's: {'yes' if same else 'NO'}"
    )


if __name__ == "__main__":
    main()
