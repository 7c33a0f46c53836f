"""Start-up time of the command line versus importing everything it could need.

Run:  uv run python benchmarks/bench_cli_startup.py [--runs N]

Each measurement is a fresh interpreter (as a user's shell starts one). The baseline is
the import of every heavy library a command may use (railval.pipeline: numba kernels, pandas,
scipy, FMPy), which is what each call cost before the CLI imported them lazily inside the
commands that need them. Prints seconds per call and the ratio.
"""

from __future__ import annotations

import argparse
import subprocess
import sys

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from timing import per_run

CALLS = {
    "railval --version": [sys.executable, "-m", "railval.cli", "--version"],
    "railval --help": [sys.executable, "-m", "railval.cli", "--help"],
    "railval limits": [sys.executable, "-m", "railval.cli", "limits"],
}
BASELINE = [
    sys.executable,
    "-c",
    "import railval.cli, railval.pipeline, railval.fmu, railval.synth",
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="calls per measurement")
    args = parser.parse_args()

    def call(argv: list[str]) -> None:
        subprocess.run(argv, check=True, capture_output=True)

    baseline, _ = per_run(lambda: call(BASELINE), args.runs)
    table = Table(
        title=f"CLI start-up, fresh interpreter each call (mean of {args.runs} after a warm-up)"
    )
    for column in ("call", "wall [s/call]", "baseline: import all [s]", "ratio"):
        table.add_column(escape(column), justify="right")
    for name, argv in CALLS.items():
        seconds, _ = per_run(lambda argv=argv: call(argv), args.runs)
        table.add_row(name, f"{seconds:.3f}", f"{baseline:.3f}", f"{baseline / seconds:.1f}x")
    Console(width=120).print(table)


if __name__ == "__main__":
    main()
