"""Linear against C1 (monotone cubic Hermite, PCHIP) interpolation of the track inputs
between samples, for the native Model Exchange engine on the demo case.

The native engine's CVode takes an error-test failure at almost every input sample when
the inputs are piecewise linear (each sample is a kink of the input, a jump of its
derivative). With ``input_interpolation="cubic"`` the inputs are C1 through the same
samples. For every section of cases/coach-demo, in one process with one FMU instance per
interpolation (fresh per run, as railval runs them), this measures:

- CVode's steps, error-test failures, right-hand-side evaluations and Newton setups,
  summed over the sections, and the wall time;
- the characteristic values of the simulated signals with each interpolation: the
  largest |cubic - linear| per quantity, relative to the quantity's std limit (what a
  change of the model's input would mean for Method 2);
- with ``--max-step N``: the solver's largest step N times the input sample interval
  (the default caps it at one sample, which bounds the gain a smooth input can give).

Each section runs ``--repeat`` times per setting (median wall).

    uv run python benchmarks/bench_input_interpolation.py [--repeat 3] [--max-step 1]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.markup import escape
from rich.table import Table

ROOT = Path(__file__).parents[1]
COUNTERS = ("Steps", "ErrTestFails", "RhsEvals", "LinSolvSetups", "JacEvals")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--max-step", type=float, default=1.0)
    args = parser.parse_args()

    from railval.case import load_case, read_measured, read_track
    from railval.characteristic import section_values
    from railval.fmu import Fmu
    from railval.fmu import native_engine as ne
    from railval.simulation import prepare_fmu, simulate_section

    case = load_case(ROOT / "cases" / "coach-demo")
    fmu_path = prepare_fmu(case)
    settings = ("linear", "cubic")
    totals = {s: dict.fromkeys(COUNTERS, 0) for s in settings}
    walls = {s: 0.0 for s in settings}
    values: dict[str, dict[tuple[str, str, str], float]] = {s: {} for s in settings}
    default_max_step = ne._default_max_step
    for setting in settings:
        with Fmu(fmu_path, engine="native", interface="ModelExchange") as fmu:
            if args.max_step != 1.0:
                ne._default_max_step = lambda spec: args.max_step * default_max_step(spec)  # type: ignore[assignment]
            try:
                for section in case.sections:
                    track = read_track(case, section)
                    times = []
                    for _ in range(args.repeat):
                        began = time.perf_counter()
                        run = simulate_section(
                            case, section, fmu, track, input_interpolation=setting
                        )
                        times.append(time.perf_counter() - began)
                    walls[setting] += statistics.median(times)
                    stats = fmu._engine.statistics  # the last run's counters
                    for c in COUNTERS:
                        totals[setting][c] += int(stats.get(c, 0))
                    rows, _ = section_values(case, section, run, read_measured(case, section))
                    for r in rows:
                        key = (str(r["quantity"]), str(r["signal"]), section.id)
                        values[setting][key] = float(r["simulated"])  # type: ignore[arg-type]
            finally:
                ne._default_max_step = default_max_step
    console = Console(width=150)
    title = (
        f"cases/coach-demo, {len(case.sections)} sections, engine native ME: inputs linear "
        f"vs cubic (max step {args.max_step:g} x the input sample interval; median of "
        f"{args.repeat} runs per section)"
    )
    table = Table(title=title)
    for column in ("inputs", "wall [s]", *COUNTERS):
        table.add_column(escape(column), justify="right")
    for s in settings:
        table.add_row(s, f"{walls[s]:.2f}", *(f"{totals[s][c]:,}" for c in COUNTERS))
    table.add_row(
        "cubic / linear",
        f"{walls['cubic'] / walls['linear']:.2f}",
        *(f"{totals['cubic'][c] / max(totals['linear'][c], 1):.2f}" for c in COUNTERS),
    )
    console.print(table)
    deltas = Table(title="simulated characteristic values: largest |cubic - linear| per quantity")
    for column in ("quantity", "largest difference", "relative to the std limit", "where"):
        deltas.add_column(escape(column), justify="right")
    profile = case.profile
    for qid, q in profile.quantities.items():
        keys = [k for k in values["linear"] if k[0] == qid]
        if not keys:
            continue
        diffs = np.array([abs(values["cubic"][k] - values["linear"][k]) for k in keys])
        worst = int(np.argmax(diffs))
        deltas.add_row(
            escape(q.symbol),
            f"{diffs[worst]:.3g} {escape(q.unit)}",
            f"{diffs[worst] / q.limit_std.value:.4f}",
            f"{keys[worst][1]} {keys[worst][2]}",
        )
    console.print(deltas)


if __name__ == "__main__":
    main()
