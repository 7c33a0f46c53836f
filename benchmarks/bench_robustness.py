"""The section-selection kernel against a straightforward numpy/pandas reference.

Run:  uv run python benchmarks/bench_robustness.py [--samples N] [--big N]

A synthetic pool of 25 sections in each of 4 zones, 12 quantities with 2 signals each
(every quantity in every zone): 12-section combinations (3 per zone). The reference
scores combination by combination as one would with pandas (select the rows of the
chosen sections, mean and sample std of the differences per quantity, normalise,
verdict); the kernel is railval.robustness.run_setting. Both in this process, the
reference on fewer combinations; results per second and their ratio, for verdicts only
(what ``railval run`` uses) and with the box-plot statistics (what ``railval
robustness`` prints). Then one run of --big combinations (default 100,000,000) with the
process's peak memory.
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
from rich.console import Console
from rich.table import Table

from railval.profile import load_profile
from railval.robustness import build_pool, run_setting

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_robustness import pool_table


def reference(table: pd.DataFrame, limits: pd.DataFrame, combos: list[list[str]]) -> float:
    """Combinations per second of a pandas/numpy loop, one combination at a time."""
    diff = table.assign(d=table["simulated"] - table["measured"])
    began = time.perf_counter()
    for sections in combos:
        chosen = diff[diff["section"].isin(sections)]
        stats = chosen.groupby("quantity")["d"].agg(["mean", "std"])
        normalised = pd.concat(
            [stats["mean"].abs() / limits["mean"], stats["std"] / limits["std"]], axis=1
        )
        _ = bool((normalised <= 1.0).all().all())
    return len(combos) / (time.perf_counter() - began)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=20_000_000, help="kernel combinations")
    parser.add_argument("--reference", type=int, default=2_000, help="reference combinations")
    parser.add_argument("--big", type=int, default=100_000_000, help="the large run")
    args = parser.parse_args()
    profile = load_profile()
    table = pool_table({z: 25 for z in (1, 2, 3, 4)}, seed=1, spread=0.8)
    pool = build_pool(table, profile)
    setting = dict.fromkeys(pool.zones, 3)
    limits = pd.DataFrame(
        {
            "mean": {q: profile.quantities[q].limit_mean.value for q in pool.quantities},
            "std": {q: profile.quantities[q].limit_std.value for q in pool.quantities},
        }
    )
    rng = np.random.default_rng(0)
    combos = [
        [s for zone in pool.sections for s in rng.choice(zone, 3, replace=False)]
        for _ in range(args.reference)
    ]
    ref_rate = reference(table, limits, combos)
    run_setting(pool, setting, samples=100_000, seed=1, exact=False)  # compile / load cache
    run_setting(pool, setting, samples=100_000, seed=1, exact=False, box=False)
    began = time.perf_counter()
    result = run_setting(pool, setting, samples=args.samples, seed=1, exact=False, box=False)
    kernel_rate = args.samples / (time.perf_counter() - began)
    began = time.perf_counter()
    boxed = run_setting(pool, setting, samples=args.samples, seed=1, exact=False)
    boxed_rate = args.samples / (time.perf_counter() - began)
    began = time.perf_counter()
    big = run_setting(pool, setting, samples=args.big, seed=2, exact=False)
    big_s = time.perf_counter() - began
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux: KiB
    table_out = Table(
        title="Section-selection study: 12-section combinations (3 of 25 per zone), "
        "12 quantities x 2 signals"
    )
    for column in ("what", "combinations", "per second", "ratio", "share validated"):
        table_out.add_column(column, justify="right")
    table_out.add_row("pandas/numpy reference", f"{args.reference:,}", f"{ref_rate:,.0f}", "1", "")
    rows = (
        ("railval kernel, verdicts", args.samples, kernel_rate, result.share),
        ("railval kernel, verdicts + box statistics", args.samples, boxed_rate, boxed.share),
        ("railval kernel, verdicts + box statistics", args.big, args.big / big_s, big.share),
    )
    for label, n, rate, share in rows:
        table_out.add_row(
            label, f"{n:,}", f"{rate:,.0f}", f"{rate / ref_rate:,.0f}x", f"{100 * share:.3f} %"
        )
    Console(width=120).print(table_out)
    print(
        f"peak memory of this process (ru_maxrss): {peak_mib:,.0f} MiB; "
        f"{args.big:,} combinations in {big_s:.1f} s"
    )


if __name__ == "__main__":
    main()
