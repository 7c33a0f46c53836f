"""Engine ``native`` versus engine ``fmpy``, wall time per run, in one process.

Run:  uv run python benchmarks/bench_engines.py [--runs N]

The Lag16 test FMU (16 first-order lags, tau = 0.1 s) with 16 inputs sampled at 1 kHz
over 10 s (sines of 0.5 .. 8 Hz), outputs every 5 ms (200 Hz); FMI 2.0 and 3.0, Model
Exchange and Co-Simulation (communication step = output interval for both engines).
Also prints the largest error of output y16 (8 Hz input) against the closed form.

Then the example vehicle FMUs (fmus/RailCoach, fmus/FreightWagon empty): wall time per
10 s of running at 44 m/s on irregular track, inputs at 500 Hz, outputs at 500 Hz, for
each engine and interface (CS communication step 2 ms).

Then the native Model Exchange solver (railval's structured Newton solver and its
ME_SOLVER_OPTIONS against SUNDIALS' defaults and dense LU): wall time and the largest
deviation of any output from a tight reference run (rtol 1e-9), relative to that
output's spread, and the largest rms deviation relative to the output's standard
deviation; coach at 44 m/s, wagon at 20 m/s (below its critical speed: at 44 m/s it
hunts, and a chaotic limit cycle has no reference to compare with).

Last, the cost of a fresh instance per run (railval's default) against reset():
free + instantiate alone, and whole 1 s runs with each policy.
"""

from __future__ import annotations

import argparse
import itertools
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from railval.fmu import Fmu, build_fmu, native_engine
from timing import per_run

ROOT = Path(__file__).resolve().parents[1]
STOP, DT_IN, DT_OUT, TAU = 10.0, 1e-3, 5e-3, 0.1  # [s]
FREQUENCIES = np.linspace(0.5, 8.0, 16)  # [Hz]


def closed_form(t: np.ndarray, f: float) -> np.ndarray:
    w = 2 * np.pi * f
    wt = w * TAU
    return (np.sin(w * t) - wt * np.cos(w * t) + wt * np.exp(-t / TAU)) / (1 + wt**2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="runs per measurement")
    args = parser.parse_args()
    t = np.arange(0.0, STOP + DT_IN / 2, DT_IN)
    inputs = pd.DataFrame(
        {f"u{i + 1}": np.sin(2 * np.pi * f * t) for i, f in enumerate(FREQUENCIES)}, index=t
    )
    table = Table(
        title=f"Engines on Lag16: 16 inputs at 1 kHz, {STOP:g} s, outputs at 200 Hz "
        f"(mean of {args.runs} runs after a warm-up run)"
    )
    for column in (
        "FMU",
        "interface",
        "fmpy [ms/run]",
        "native [ms/run]",
        "speed-up",
        "fmpy error y16",
        "native error y16",
    ):
        table.add_column(escape(column), justify="right")
    with tempfile.TemporaryDirectory() as tmp:
        for version, interface in itertools.product(
            ("fmi2", "fmi3"), ("ModelExchange", "CoSimulation")
        ):
            path = build_fmu(
                ROOT / "tests" / "fmus" / f"Lag16_{version}", Path(tmp) / f"Lag16_{version}.fmu"
            ).fmu
            cells = {}
            for engine in ("fmpy", "native"):
                with Fmu(path, interface=interface, engine=engine) as fmu:
                    seconds, result = per_run(
                        lambda fmu=fmu: fmu.simulate(
                            inputs, stop_time=STOP, output_interval=DT_OUT
                        ),
                        args.runs,
                    )
                s = result.signals
                error = np.abs(s["y16"] - closed_form(s.index.to_numpy(), FREQUENCIES[-1])).max()
                cells[engine] = (seconds, error)
            table.add_row(
                version,
                interface,
                f"{cells['fmpy'][0] * 1e3:.1f}",
                f"{cells['native'][0] * 1e3:.2f}",
                f"{cells['fmpy'][0] / cells['native'][0]:.1f}x",
                f"{cells['fmpy'][1]:.2e}",
                f"{cells['native'][1]:.2e}",
            )
    Console(width=150).print(table)
    vehicles(args.runs)


sys.path.insert(0, str(ROOT / "tests"))  # the vehicle tests' track helpers


def vehicles(runs: int) -> None:
    from vehicle_track import COACH_OFFSETS, WAGON_OFFSETS, irregular, track_inputs

    speed, dt = 44.0, 0.002
    table = Table(
        title=f"Vehicle FMUs: 10 s at {speed:g} m/s, inputs and outputs at 500 Hz "
        f"(mean of {runs} runs after a warm-up run)"
    )
    for column in (
        "vehicle",
        "FMU",
        "interface",
        "fmpy [s per 10 s]",
        "native [s per 10 s]",
        "speed-up",
    ):
        table.add_column(escape(column), justify="right")
    with tempfile.TemporaryDirectory() as tmp:
        for vehicle, offsets in (("RailCoach", COACH_OFFSETS), ("FreightWagon", WAGON_OFFSETS)):
            inputs = track_inputs(speed, 10.0, offsets, irregular(1), dt=dt)
            for version, interface in itertools.product(
                ("fmi2", "fmi3"), ("ModelExchange", "CoSimulation")
            ):
                path = build_fmu(
                    ROOT / "fmus" / vehicle / version, Path(tmp) / f"{vehicle}_{version}.fmu"
                ).fmu
                cells = {}
                for engine in ("fmpy", "native"):
                    with Fmu(path, interface=interface, engine=engine) as fmu:

                        def once(fmu: Fmu = fmu, inputs: pd.DataFrame = inputs) -> None:
                            fmu.simulate(
                                inputs,
                                start_values={"speed": speed},
                                stop_time=10.0,
                                output_interval=dt,
                            )

                        cells[engine] = per_run(once, runs)[0]
                table.add_row(
                    vehicle,
                    version,
                    interface,
                    f"{cells['fmpy']:.3f}",
                    f"{cells['native']:.3f}",
                    f"{cells['fmpy'] / cells['native']:.1f}x",
                )
    Console(width=150).print(table)
    solver_settings(runs)
    fresh_instances(runs)


def _vehicle(tmp: str, vehicle: str) -> Path:
    return build_fmu(ROOT / "fmus" / vehicle / "fmi2", Path(tmp) / f"{vehicle}_fmi2.fmu").fmu


def solver_settings(runs: int) -> None:
    from vehicle_track import COACH_OFFSETS, WAGON_OFFSETS, irregular, track_inputs

    dt = 0.002
    table = Table(
        title="Native Model Exchange, FMI 2: railval's Newton solver and CVode settings against "
        "SUNDIALS' dense LU and "
        f"defaults, 10 s, rtol 1e-6 (mean of {runs} runs); against a reference run at rtol "
        "1e-9: max error = largest |output - reference| / output spread, rms error = largest "
        "rms(output - reference) / std(reference) over all outputs"
    )
    for column in (
        "vehicle",
        "speed [m/s]",
        "settings",
        "[s per 10 s]",
        "speed-up",
        "max error",
        "rms error",
        "steps",
        "Newton setups",
    ):
        table.add_column(escape(column), justify="right")
    with tempfile.TemporaryDirectory() as tmp:
        for vehicle, offsets, speed in (
            ("RailCoach", COACH_OFFSETS, 44.0),
            ("FreightWagon", WAGON_OFFSETS, 20.0),
        ):
            inputs = track_inputs(speed, 10.0, offsets, irregular(1), dt=dt)
            path = _vehicle(tmp, vehicle)
            rows = {}
            for label, options, structured, rtol in (
                ("reference", {}, False, 1e-9),
                ("SUNDIALS defaults, dense LU", {}, False, 1e-6),
                ("SUNDIALS defaults, structured", {}, True, 1e-6),
                ("railval (structured)", native_engine.ME_SOLVER_OPTIONS, True, 1e-6),
            ):
                with Fmu(path, engine="native") as fmu:
                    fmu._engine.solver_options = dict(options)
                    fmu._engine.structured_newton = structured  # type: ignore[attr-defined]

                    def once(
                        fmu: Fmu = fmu,
                        rtol: float = rtol,
                        inputs: pd.DataFrame = inputs,
                        speed: float = speed,
                    ) -> Any:
                        return fmu.simulate(
                            inputs,
                            start_values={"speed": speed},
                            stop_time=10.0,
                            output_interval=dt,
                            relative_tolerance=rtol,
                        )

                    seconds, result = per_run(once, 1 if label == "reference" else runs)
                    rows[label] = (seconds, result.signals, dict(fmu._engine.statistics))
            reference = rows["reference"][1]
            spread = (reference.max() - reference.min()).replace(0.0, 1.0)
            base = rows["SUNDIALS defaults, dense LU"][0]
            for label in list(rows)[1:]:
                seconds, signals, stats = rows[label]
                error = float(((signals - reference).abs().max() / spread).max())
                scale = reference.std().replace(0.0, 1.0)
                rms = float(((((signals - reference) ** 2).mean()) ** 0.5 / scale).max())
                table.add_row(
                    vehicle,
                    f"{speed:g}",
                    label,
                    f"{seconds:.3f}",
                    f"{base / seconds:.2f}x",
                    f"{error:.1e}",
                    f"{rms:.1e}",
                    str(stats.get("Steps", 0)),
                    str(stats.get("LinSolvSetups", 0)),
                )
    Console(width=150).print(table)


def fresh_instances(runs: int) -> None:
    from vehicle_track import COACH_OFFSETS, WAGON_OFFSETS, irregular, track_inputs

    dt, speed = 0.002, 44.0
    table = Table(
        title=f"A fresh instance per run (the default) against reset(), FMI 2 ME, engine "
        f"native (mean of {max(runs, 20)} instantiations; whole 1 s runs: mean of {runs})"
    )
    for column in (
        "vehicle",
        "free + instantiate [ms]",
        "reset [ms]",
        "1 s run, fresh [ms]",
        "1 s run, reset [ms]",
        "fresh / reset",
    ):
        table.add_column(escape(column), justify="right")
    with tempfile.TemporaryDirectory() as tmp:
        for vehicle, offsets in (("RailCoach", COACH_OFFSETS), ("FreightWagon", WAGON_OFFSETS)):
            inputs = track_inputs(speed, 1.0, offsets, irregular(1), dt=dt)
            path = _vehicle(tmp, vehicle)
            cells = {}
            for reuse in ("fresh", "reset"):
                with Fmu(path, engine="native", reuse=reuse) as fmu:  # type: ignore[arg-type]

                    def once(fmu: Fmu = fmu, inputs: pd.DataFrame = inputs) -> None:
                        fmu.simulate(
                            inputs, start_values={"speed": speed}, stop_time=1.0, output_interval=dt
                        )

                    cells[reuse] = per_run(once, runs)[0]
                    engine = fmu._engine
                    n = max(runs, 20)
                    began = time.perf_counter()
                    for _ in range(n):
                        engine._used = True
                        engine._prepare()  # free + instantiate, or reset
                    cells[f"{reuse} prepare"] = (time.perf_counter() - began) / n
            table.add_row(
                vehicle,
                f"{cells['fresh prepare'] * 1e3:.3f}",
                f"{cells['reset prepare'] * 1e3:.3f}",
                f"{cells['fresh'] * 1e3:.1f}",
                f"{cells['reset'] * 1e3:.1f}",
                f"{cells['fresh'] / cells['reset']:.3f}",
            )
    Console(width=150).print(table)


if __name__ == "__main__":
    main()
