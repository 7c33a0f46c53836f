"""How fast Ctrl-C / SIGTERM stop `railval run`, per executor and moment (issue 30).

The case: the faulty test FMU (tests/fmus/faulty) in its slow mode (fault 11: 2 ms of
sleep per step) in all 12 sections, so a run lasts seconds without loading the machine.
For each executor the complete run is timed first (the baseline); then a run gets the
signal (sent to its process group, as a terminal does) 1 s in, half way, when its last
section has started, half way as SIGTERM, and half way with a CPU-bound process beside
it; the table gives the seconds from the signal to railval's exit (bound: 5 s), the exit
code and the stop as a share of the complete run.

    uv run python benchmarks/bench_stop.py [--repeat N]
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from case_helpers import make_faulty_case  # noqa: E402
from railval.fmu import build_fmu  # noqa: E402

EXECUTORS = {"pool": ["--workers", "2"], "dask": ["--dask-local", "2"]}
SECTIONS = [f"Z{z}S{k:02d}" for z in range(1, 5) for k in range(1, 4)]


def _start(folder: Path, executor: str, tmp: Path) -> subprocess.Popen[str]:
    tmp.mkdir(parents=True, exist_ok=True)
    return subprocess.Popen(
        [sys.executable, "-m", "railval.cli", "run", str(folder), "--no-save"]
        + EXECUTORS[executor],
        env={**os.environ, "TMPDIR": str(tmp)},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        text=True,
        start_new_session=True,
    )


def _last_started(tmp: Path, process: subprocess.Popen[str]) -> None:
    while process.poll() is None:
        if any(tmp.glob(f"railval-*/{SECTIONS[-1]}.*.out")) or any(
            tmp.glob(f"railval-*/output/{SECTIONS[-1]}.*.out")
        ):
            return
        time.sleep(0.05)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=1, help="runs per moment (the worst shown)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-stop-") as name:
        base = Path(name)
        fmu = build_fmu(ROOT / "tests" / "fmus" / "Faulty_fmi2", base / "F.fmu").fmu
        folder = make_faulty_case(base / "case", faults=dict.fromkeys(SECTIONS, 11), fmu=fmu)
        rows = []
        for executor in EXECUTORS:
            began = time.monotonic()
            process = _start(folder, executor, base / "tmp-full")
            process.wait()
            total = time.monotonic() - began
            rows.append((executor, "complete run (baseline)", total, process.returncode, 1.0))
            for moment, sig, loaded in (
                ("1 s in", signal.SIGINT, False),
                ("half way", signal.SIGINT, False),
                ("last section started", signal.SIGINT, False),
                ("half way, SIGTERM", signal.SIGTERM, False),
                ("half way, CPU-bound process beside", signal.SIGINT, True),
            ):
                worst, code = 0.0, 0
                for k in range(args.repeat):
                    tmp = base / f"tmp-{executor}-{len(rows)}-{k}"
                    burner = (
                        subprocess.Popen([sys.executable, "-c", "while True: pass"])
                        if loaded
                        else None
                    )
                    process = _start(folder, executor, tmp)
                    if moment.startswith("last"):
                        _last_started(tmp, process)
                    else:
                        time.sleep(1.0 if moment == "1 s in" else 0.5 * total)
                    sent = time.monotonic()
                    os.killpg(process.pid, sig)
                    process.wait()
                    took = time.monotonic() - sent
                    if burner is not None:
                        burner.kill()
                        burner.wait()
                    worst, code = max(worst, took), process.returncode
                rows.append((executor, moment, worst, code, worst / total))
    print(f"{'executor':<8} {'moment':<36} {'seconds':>8} {'exit':>5} {'/ complete run':>15}")
    for executor, moment, seconds, code, share in rows:
        print(f"{executor:<8} {moment:<36} {seconds:8.2f} {code:5d} {share:15.2f}")


if __name__ == "__main__":
    main()
