"""What running a win64-only FMU under Wine through railval's bridge costs, and how close
its values come to the linux64 build of the same source.

The demo case (``cases/coach-demo``, 16 sections) with the coach FMU built twice from
``fmus/RailCoach/fmi2``: for this platform (the baseline) and for win64 only
(``build_fmu(..., target="win64")``, MinGW-w64), each run in Model Exchange (engine
native) and in Co-Simulation on a local pool of W workers, nothing archived. The table
gives each run's simulation time, the ratio win64 / linux64, the largest relative
difference of the characteristic values and the largest difference of Method 2's
normalised mean and std. Needs Wine and the MinGW-w64 cross compiler
(``apt install wine64 gcc-mingw-w64-x86-64``).

    uv run python benchmarks/bench_wine_bridge.py [--workers 2]
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

ROOT = Path(__file__).parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()

    from railval.fmu import build_fmu
    from railval.fmu.wine import missing_tools
    from railval.pipeline import load_and_check, run_case
    from railval.record import RunSettings

    missing = missing_tools()
    if missing:
        raise SystemExit(f"the Wine bridge needs {', '.join(missing)}")
    case, _, check = load_and_check(ROOT / "cases" / "coach-demo")
    settings = RunSettings(workers=args.workers, save=False)
    source = ROOT / "fmus" / "RailCoach" / "fmi2"
    table = Table(title=f"demo case, {len(case.sections)} sections, {args.workers} workers")
    for column in (
        "interface",
        "linux64 [s]",
        "win64 under Wine [s]",
        "ratio",
        "values: max rel. difference",
        "Method 2: max |difference|",
    ):
        first = column == "interface"
        table.add_column(column, justify="left" if first else "right", no_wrap=first)
    with tempfile.TemporaryDirectory(prefix="railval-bench-") as tmp:
        fmus = {
            "linux64": build_fmu(source, Path(tmp) / "linux64.fmu").fmu,
            "win64": build_fmu(source, Path(tmp) / "win64.fmu", target="win64").fmu,
        }
        for interface in ("ModelExchange", "CoSimulation"):
            results = {
                name: run_case(
                    dataclasses.replace(case, fmu_path=path, interface=interface),
                    path,
                    settings,
                    check=check,
                )
                for name, path in fmus.items()
            }
            a, b = results["linux64"], results["win64"]
            sim_a = a.characteristic["simulated"].to_numpy(dtype=float)
            sim_b = b.characteristic["simulated"].to_numpy(dtype=float)
            with np.errstate(all="ignore"):
                relative = np.abs(sim_b - sim_a) / np.abs(sim_a)
            normalised = [
                abs(getattr(qa, key) - getattr(qb, key))
                for qa, qb in zip(a.method2.quantities, b.method2.quantities, strict=True)
                for key in ("normalised_mean", "normalised_std")
            ]
            time_a, time_b = a.timings.simulation_s, b.timings.simulation_s
            table.add_row(
                interface,
                f"{time_a:.1f}",
                f"{time_b:.1f}",
                f"{time_b / time_a:.1f}",
                f"{np.nanmax(relative[np.isfinite(relative)]):.2g}",
                f"{max(normalised):.2g}",
            )
    Console().print(table)


if __name__ == "__main__":
    main()
