"""Engine ``native`` against closed forms, against engine ``fmpy``, and for leaks."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from msd_closed_form import response
from railval.errors import FmuError, SimulationError
from railval.fmu import Fmu

VERSIONS = ("fmi2", "fmi3")
INTERFACES = ("ModelExchange", "CoSimulation")
TAU = 0.1  # [s] Lag16 time constant


def lag_ramp(t: np.ndarray, rate: float) -> np.ndarray:
    """tau x' = u - x with u = rate t and x(0) = 0."""
    return rate * (t - TAU) + rate * TAU * np.exp(-t / TAU)


def lag_sine(t: np.ndarray, amplitude: float, f: float) -> np.ndarray:
    """tau x' = u - x with u = A sin(w t) and x(0) = 0."""
    w = 2 * np.pi * f
    wt = w * TAU
    return amplitude / (1 + wt**2) * (np.sin(w * t) - wt * np.cos(w * t) + wt * np.exp(-t / TAU))


def msd_ramp_error(path: Path, engine: str) -> float:
    t = np.linspace(0.0, 10.0, 11)
    inputs = pd.DataFrame({"force": 2.0 + 1.0 * t}, index=t)
    with Fmu(path, interface="ModelExchange", engine=engine) as fmu:
        s = fmu.simulate(
            inputs,
            start_values={"mass.position": 0.1, "mass.velocity": 0.2},
            stop_time=10.0,
            output_interval=1e-3,
        ).signals
    x, _ = response(s.index.to_numpy(), x0=0.1, v0=0.2, force=2.0, ramp=1.0)
    return float(np.abs(s["mass.position"] - x).max())


@pytest.mark.parametrize("version", VERSIONS)
def test_ramp_through_model_exchange_is_ten_times_closer_than_fmpy(
    built_fmus: dict[str, Path], version: str
) -> None:
    native = msd_ramp_error(built_fmus[version], "native")
    reference = msd_ramp_error(built_fmus[version], "fmpy")
    assert native * 10 <= reference, (native, reference)


@pytest.mark.parametrize("version", VERSIONS)
def test_sine_through_model_exchange_is_ten_times_closer_than_fmpy(
    lag16_fmus: dict[str, Path], version: str
) -> None:
    t = np.arange(0.0, 5.0 + 1e-9, 1e-3)  # inputs sampled at 1 kHz
    inputs = pd.DataFrame({"u1": np.sin(2 * np.pi * 2.0 * t)}, index=t)
    errors = {}
    for engine in ("native", "fmpy"):
        with Fmu(lag16_fmus[version], interface="ModelExchange", engine=engine) as fmu:
            s = fmu.simulate(inputs, stop_time=5.0, output_interval=5e-3, outputs=["y1"]).signals
        errors[engine] = np.abs(s["y1"] - lag_sine(s.index.to_numpy(), 1.0, 2.0)).max()
    # CVode at rtol = atol = 1e-6 over ten periods (the 1 kHz linear interpolation of
    # the sine adds < 5e-6)
    assert errors["native"] < 1e-4, errors
    assert errors["native"] * 10 <= errors["fmpy"], errors


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("interface", INTERFACES)
def test_native_matches_closed_forms(
    lag16_fmus: dict[str, Path], version: str, interface: str
) -> None:
    t = np.linspace(0.0, 3.0, 3001)
    rates = np.arange(1, 17, dtype=float)  # a different ramp on each of the 16 inputs
    inputs = pd.DataFrame({f"u{i + 1}": r * t for i, r in enumerate(rates)}, index=t)
    with Fmu(lag16_fmus[version], interface=interface, engine="native") as fmu:
        s = fmu.simulate(
            inputs,
            stop_time=3.0,
            output_interval=5e-3,
            communication_step=1e-3 if interface == "CoSimulation" else None,
        ).signals
    for i, r in enumerate(rates):
        expected = lag_ramp(s.index.to_numpy(), r)
        error = np.abs(s[f"y{i + 1}"] - expected).max()
        if interface == "ModelExchange":
            assert error < 1e-4 * r  # CVode rtol 1e-6 on a signal of size ~3 r
        else:
            # CS holds each input over a 1 ms step: lag error <= r * dt (static gain 1)
            assert error < r * 1e-3


@pytest.mark.parametrize("version", VERSIONS)
def test_input_step_restarts_the_solver(lag16_fmus: dict[str, Path], version: str) -> None:
    # a step from 0 to 1 at t = 1 s, written as a repeated time stamp
    inputs = pd.DataFrame({"u1": [0.0, 0.0, 1.0, 1.0]}, index=[0.0, 1.0, 1.0, 3.0])
    with Fmu(lag16_fmus[version], interface="ModelExchange", engine="native") as fmu:
        s = fmu.simulate(
            inputs,
            stop_time=3.0,
            output_interval=1e-2,
            outputs=["y1"],
            relative_tolerance=1e-8,
            absolute_tolerance=1e-10,
        ).signals
    t = s.index.to_numpy()
    expected = np.where(t < 1.0, 0.0, 1.0 - np.exp(-(t - 1.0) / TAU))
    # tight tolerances: what remains is the solver, not a smeared step (that would be ~1e-2)
    assert np.abs(s["y1"].to_numpy() - expected).max() < 1e-6


@pytest.mark.parametrize("version", VERSIONS)
def test_state_event_time(ball_fmus: dict[str, Path], version: str) -> None:
    g, e, h0 = 9.81, 0.7, 1.0
    with Fmu(ball_fmus[version], interface="ModelExchange", engine="native") as fmu:
        s = fmu.simulate(
            stop_time=1.0, output_interval=1e-3, relative_tolerance=1e-9, absolute_tolerance=1e-12
        ).signals
    t1 = math.sqrt(2 * h0 / g)  # first impact
    t = s.index.to_numpy()
    after = (t > t1) & (t < 1.0)
    v1 = e * g * t1
    expected = v1 * (t[after] - t1) - g / 2 * (t[after] - t1) ** 2
    # an event found dt late would shift the rebound by ~v1 dt: 3e-6 m means dt < 1e-6 s
    assert np.abs(s["h"].to_numpy()[after] - expected).max() < 3e-6
    assert s["h"].min() >= -1e-9


@pytest.mark.parametrize("version", VERSIONS)
def test_co_simulation_native_and_fmpy_are_identical(
    built_fmus: dict[str, Path], version: str
) -> None:
    t = np.linspace(0, 5, 5001)
    inputs = pd.DataFrame({"force": np.sin(2 * np.pi * 1.3 * t)}, index=t)
    results = []
    for engine in ("fmpy", "native"):
        with Fmu(built_fmus[version], interface="CoSimulation", engine=engine) as fmu:
            results.append(
                fmu.simulate(
                    inputs, start_values={"mass.position": 0.1}, stop_time=5.0, output_interval=2e-3
                ).signals
            )
    pd.testing.assert_frame_equal(results[0], results[1], check_exact=True)


@pytest.mark.parametrize("version", VERSIONS)
def test_communication_step_subdivides_output_interval(
    built_fmus: dict[str, Path], version: str
) -> None:
    t = np.linspace(0, 2, 2001)
    inputs = pd.DataFrame({"force": np.sin(2 * np.pi * t)}, index=t)
    with Fmu(built_fmus[version], interface="CoSimulation", engine="native") as fmu:
        fine = fmu.simulate(inputs, stop_time=2.0, output_interval=1e-3).signals
        coarse = fmu.simulate(
            inputs, stop_time=2.0, output_interval=5e-3, communication_step=1e-3
        ).signals
        assert np.array_equal(coarse.to_numpy(), fine.to_numpy()[::5])
        with pytest.raises(FmuError, match="not a multiple"):
            fmu.simulate(inputs, stop_time=2.0, output_interval=5e-3, communication_step=3e-3)


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("interface", INTERFACES)
def test_native_failure_names_function_and_time(
    built_fmus: dict[str, Path], version: str, interface: str
) -> None:
    with Fmu(built_fmus[version], interface=interface, engine="native") as fmu:
        with pytest.raises(SimulationError) as info:
            fmu.simulate(
                start_values={"stiffness": -1e6, "mass.position": 0.01},
                stop_time=5.0,
                output_interval=1e-3,
            )
        err = info.value
        assert err.time is not None and 0.5 < err.time < 1.0  # exp(1000 t) overflows near 0.7 s
        if interface == "CoSimulation":
            assert err.function == f"{version}DoStep"
        else:
            assert err.function.startswith(
                "fmi2GetDerivatives" if version == "fmi2" else "fmi3GetContinuousStateDerivatives"
            )
        # the instance is usable again afterwards
        assert len(fmu.simulate(stop_time=1.0, output_interval=0.1).signals) == 11


def _rss_bytes() -> int:
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    raise RuntimeError("no VmRSS")


def test_thousand_model_exchange_runs_do_not_grow_memory(lag16_fmus: dict[str, Path]) -> None:
    t = np.linspace(0.0, 0.5, 501)
    inputs = pd.DataFrame({f"u{i + 1}": np.sin(t * (i + 1)) for i in range(16)}, index=t)
    with Fmu(lag16_fmus["fmi2"], interface="ModelExchange", engine="native") as fmu:
        for _ in range(50):  # warm-up: compiled code, allocator pools
            fmu.simulate(inputs, stop_time=0.5, output_interval=5e-3)
        before = _rss_bytes()
        for _ in range(1000):
            fmu.simulate(inputs, stop_time=0.5, output_interval=5e-3)
        growth = _rss_bytes() - before
    assert growth < 20 * 2**20, f"resident memory grew by {growth / 2**20:.1f} MiB"


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("interface", INTERFACES)
def test_time_event_is_honoured(switch_fmus: dict[str, Path], version: str, interface: str) -> None:
    # x' = s, s steps from 0 to 1 at t_switch = 0.4 s (not on the 0.03 s output grid)
    with Fmu(switch_fmus[version], interface=interface, engine="native") as fmu:
        s = fmu.simulate(
            stop_time=0.99, output_interval=0.03, start_values={"t_switch": 0.4}
        ).signals
    t = s.index.to_numpy()
    expected = np.clip(t - 0.4, 0.0, None)
    # ME stops the solver at the event: exact; CS switches at the end of a 1 ms sub-step
    tolerance = 1e-9 if interface == "ModelExchange" else 1e-3
    assert np.abs(s["x"].to_numpy() - expected).max() < tolerance
    assert s["s"].iloc[-1] == 1.0


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("interface", INTERFACES)
@pytest.mark.parametrize("engine", ["native", "fmpy"])
def test_fmu_asking_to_terminate_is_a_simulation_error(
    switch_fmus: dict[str, Path], version: str, interface: str, engine: str
) -> None:
    """An FMU that ends the run early (terminateSimulation; FMI 2 CS: fmi2Discard), as a
    vendor model may on wheel lift, never passes for a complete run."""
    with Fmu(switch_fmus[version], interface=interface, engine=engine) as fmu:
        with pytest.raises(SimulationError) as caught:
            fmu.simulate(stop_time=1.0, output_interval=0.01, start_values={"t_stop": 0.3})
        if engine == "native":
            assert "terminate" in str(caught.value) or "fmi2Discard" in str(caught.value)
            assert caught.value.time == pytest.approx(0.3, abs=0.011)
        # the same FMU runs to the end when it does not ask
        s = fmu.simulate(stop_time=1.0, output_interval=0.01).signals
    assert s.index[-1] == pytest.approx(1.0)


@pytest.mark.parametrize("interface", INTERFACES)
def test_precompiled_loop_is_the_one_the_runs_use(
    built_fmus: dict[str, Path], interface: str
) -> None:
    """`precompile` (what an executor calls before it forks its workers) compiles the
    loop with the argument types of the engine's own calls: after it and real runs with
    time-varying inputs (FMI 2 and 3), the loop has one specialisation. A second one
    would mean that every worker compiles again in its first section, for seconds on a
    fresh machine, inside that section's timeout."""
    from railval.fmu import FmuPackage, precompile
    from railval.fmu import native_kernels as nk

    loop = nk.cs_loop if interface == "CoSimulation" else nk.me_loop
    t = np.linspace(0.0, 1.0, 101)
    inputs = pd.DataFrame({"force": np.sin(2 * np.pi * t)}, index=t)
    for version in VERSIONS:
        with FmuPackage(built_fmus[version]) as package:
            precompile(package, interface=interface)  # engine "auto" chooses native here
        assert len(loop.signatures) == 1, loop.signatures
        with Fmu(built_fmus[version], interface=interface, engine="native") as fmu:
            fmu.simulate(inputs, stop_time=1.0, output_interval=1e-2)
        assert len(loop.signatures) == 1, loop.signatures
