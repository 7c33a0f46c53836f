"""The FMU runner: open an FMU once, run it many times.

Example
-------
>>> with Fmu("vehicle.fmu") as fmu:                          # doctest: +SKIP
...     result = fmu.simulate(inputs, stop_time=20.0, output_interval=0.002,
...                           outputs=["Y.ws1.left"])
...     result.signals["Y.ws1.left"], result.units["Y.ws1.left"]
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from railval.errors import (
    FmuError,
    RailvalError,
    SimulationError,
    UnknownVariableError,
    unknown_name_message,
)
from railval.fmu import binding
from railval.fmu import fmpy_engine as _fmpy_engine  # noqa: F401 - registers engine "fmpy"
from railval.fmu import native_engine as _native_engine  # noqa: F401 - registers "native"
from railval.fmu.description import FmuDescription, Interface, Variable
from railval.fmu.engine import (
    ENGINES,
    REUSE_POLICIES,
    Engine,
    RawResult,
    Reuse,
    RunSpec,
    changes_off_grid,
    variable_communication_step,
)
from railval.fmu.log import LogRecord
from railval.fmu.package import FmuPackage

log = logging.getLogger(__name__)

DEFAULT_ENGINE = "auto"


@dataclass(frozen=True)
class ResetCheck:
    """Outcome of the reset self-test: a run after ``reset()`` against a fresh run."""

    identical: bool
    detail: str


def compare_runs(first: RawResult, second: RawResult) -> ResetCheck:
    """Bit-for-bit comparison of two runs of the same spec."""
    if first.time.shape != second.time.shape or not np.array_equal(first.time, second.time):
        return ResetCheck(False, "the run after reset() has another time grid")
    for name, values in first.values.items():
        a, b = np.asarray(values, dtype=float), np.asarray(second.values[name], dtype=float)
        if not np.array_equal(a, b, equal_nan=True):
            spread = float(np.nanmax(a) - np.nanmin(a)) if a.size else 0.0
            worst = float(np.nanmax(np.abs(a - b)))
            share = f", {100 * worst / spread:.3g} % of its range" if spread > 0 else ""
            return ResetCheck(
                False,
                f"reset() does not restore the FMU's state ('{name}' differs from a fresh "
                f"run by up to {worst:.6g}{share})",
            )
    return ResetCheck(True, "a run after reset() equals a fresh run bit for bit")


def choose_engine(description: FmuDescription, engine: str) -> tuple[str, str]:
    """The engine to use and why (``auto``: native where it supports the FMU)."""
    if engine != "auto":
        return engine, "as asked"
    if description.fmi_version.startswith("1."):
        return "fmpy", "FMI 1.0 runs through FMPy's own loops"
    arrays = [v.name for v in description.variables if v.dimensions and v.causality == "output"]
    if arrays:
        return "fmpy", f"outputs {', '.join(arrays[:3])} are arrays, which native does not record"
    return "native", "native supports this FMU"


def precompile(
    package: FmuPackage,
    *,
    interface: Interface | None = None,
    engine: str = DEFAULT_ENGINE,
    **_: Any,
) -> None:
    """Compile in this process what the engine chosen for ``package`` compiles on its first
    run (the native engine's loop: seconds the first time on a machine, about 10 ms from
    numba's disk cache after that).

    A process that forks workers calls it first, so that they inherit the compiled code
    instead of each compiling it inside its first section, where it would count against
    the section's timeout. Takes the keyword arguments of :class:`Fmu` (the case's
    ``fmu_options()``); an FMU that cannot run is left to the workers, which report it
    section by section."""
    if engine != "auto" and engine not in ENGINES:
        return
    try:
        name = choose_engine(package.description, engine)[0]
        chosen = package.choose_interface(interface)
    except RailvalError:
        return
    ENGINES[name].precompile(chosen)


@dataclass(frozen=True)
class SimulationResult:
    """Recorded outputs of one run.

    Attributes
    ----------
    signals
        One column per recorded variable, indexed by time ``time`` [s].
    units
        Unit of every column (``""`` where the FMU declares none).
    engine, interface
        What produced the result.
    warnings
        What the run could not do as asked (skipped String outputs, an early end).
    terminated_at
        Time at which the FMU ended the run before the stop time (``strict=False``
        only), else ``None``. [s]
    log
        What the FMU logged through the FMI logger during the run.
    solver
        What the engine integrated with, as run (:meth:`Engine.solver_settings`).
    """

    signals: pd.DataFrame
    units: Mapping[str, str] = field(default_factory=dict)
    engine: str = ""
    interface: str = ""
    warnings: tuple[str, ...] = ()
    terminated_at: float | None = None
    log: LogRecord = field(default_factory=LogRecord)
    solver: Mapping[str, Any] = field(default_factory=dict)


def first_non_finite(raw: RawResult) -> tuple[str, float] | None:
    """Name and time of the first non-finite recorded value, or ``None``."""
    first: tuple[str, float] | None = None
    for name, values in raw.values.items():
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size and (first is None or raw.time[bad[0]] < first[1]):
            first = (name, float(raw.time[bad[0]]))
    return first


class Fmu:
    """An FMU ready to be run, section after section.

    The FMU is extracted, its model description parsed and its binary loaded once.
    Every run gets a **fresh instance** (freed and instantiated again from the loaded
    binary) unless ``reuse="reset"`` is asked for; then the instance is reset between
    runs, but only after a self-test on the first run (run, reset, run again) found the
    two runs identical; otherwise railval warns and keeps fresh instances. Use it as a
    context manager, or call :meth:`close`.

    Parameters
    ----------
    path
        A ``.fmu`` file or an unpacked FMU folder.
    interface
        ``"ModelExchange"`` or ``"CoSimulation"``; default Model Exchange when offered.
    engine
        ``"auto"`` (native where it supports the FMU and the outputs, else ``fmpy``),
        ``"native"`` or ``"fmpy"``; :attr:`engine_reason` says why ``auto`` chose.
    reuse
        ``"fresh"`` (default) or ``"reset"``.
    allow_execution_tool
        Run an FMU whose interface declares ``needsExecutionTool="true"`` (the tool must
        then be installed where the FMU runs); refused otherwise.
    validate
        Validate ``modelDescription.xml`` against the FMI schema; with ``False`` schema
        errors become :attr:`warnings`.

    Raises
    ------
    FmuError
        The file is not a valid FMU, has no binary for this platform, needs its
        authoring tool, is of an unsupported FMI version or interface, lacks a C function
        the run needs, or does not offer the interface.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        interface: Interface | None = None,
        engine: str = DEFAULT_ENGINE,
        reuse: Reuse = "fresh",
        allow_execution_tool: bool = False,
        validate: bool = True,
    ) -> None:
        if engine != "auto" and engine not in ENGINES:
            raise FmuError(unknown_name_message("engine", engine, ["auto", *ENGINES]))
        if reuse not in REUSE_POLICIES:
            raise FmuError(unknown_name_message("reuse policy", reuse, REUSE_POLICIES))
        self.package = FmuPackage(path, validate=validate)
        self.warnings: list[str] = list(self.package.warnings)
        try:
            self.interface: Interface = self.package.choose_interface(interface)
            self.package.require_runnable(self.interface, allow_execution_tool=allow_execution_tool)
            if self.interface in self.package.description.needs_execution_tool:
                self.warnings.append(
                    'the FMU declares needsExecutionTool="true": its authoring tool must be '
                    "installed (and licensed) where it runs"
                )
            self.variables: dict[str, Variable] = self.package.description.variable_map()
            # True when the FMU's win64 DLL runs under Wine through railval's bridge (set
            # up here); the route in words: "linux64 binary", or the bridge and Wine
            self.bridged = self.package.windows_dll(self.interface) is not None
            self.route = self.package.route(self.interface)
            self.warnings += self.package.bridge_warnings(self.interface)
            name, self.engine_reason = choose_engine(self.package.description, engine)
            self._engine: Engine = ENGINES[name](self.package, self.interface, "fresh")
        except BaseException:
            self.package.close()
            raise
        self.reuse: Reuse = reuse
        self.reset_check: ResetCheck | None = None

    @property
    def description(self) -> FmuDescription:
        """The FMU's declarations."""
        return self.package.description

    @property
    def engine(self) -> str:
        """Name of the engine in use."""
        return self._engine.name

    @property
    def engine_detail(self) -> str:
        """The engine, why it was chosen, and the bridge where the binary runs through it
        (what a run records as the engine used)."""
        detail = f"{self.engine} ({self.engine_reason})"
        return f"{detail}; {self.route}" if self.bridged else detail

    def instantiate(self) -> None:
        """Load the binary and create the instance now instead of on the first run."""
        self._engine.instantiate()

    # -- checks -------------------------------------------------------------------------
    def check_names(
        self,
        *,
        inputs: Sequence[str] = (),
        outputs: Sequence[str] = (),
        start_values: Sequence[str] = (),
    ) -> None:
        """Raise :class:`UnknownVariableError` listing every unusable name at once."""
        problems: list[str] = []
        names = list(self.variables)
        real_inputs = [v.name for v in self.variables.values() if v.causality == "input"]
        for name in inputs:
            var = self.variables.get(name)
            if var is None or var.causality != "input":
                problems.append(unknown_name_message("input", name, real_inputs))
            elif var.type not in ("Real", "Float64"):
                problems.append(
                    f"input '{name}' is of type {var.type}; only Real/Float64 inputs are fed"
                )
            elif var.dimensions:
                problems.append(f"input '{name}' is an array; only scalar inputs are fed")
        for name in outputs:
            if name not in self.variables:
                problems.append(unknown_name_message("output", name, names))
        settable = [v.name for v in self.variables.values() if v.settable_before_run]
        for name in start_values:
            var = self.variables.get(name)
            if var is None:
                problems.append(unknown_name_message("parameter", name, settable))
            elif not var.settable_before_run:
                problems.append(
                    f"'{name}' cannot be given a start value "
                    f"(causality {var.causality}, variability {var.variability}, "
                    f"initial {var.initial})"
                )
        if problems:
            raise UnknownVariableError(
                "unknown or unusable variable names", path=self.package.path, problems=problems
            )

    def _input_arrays(
        self, inputs: pd.DataFrame, start_time: float, stop_time: float
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        problems = []
        time = np.asarray(inputs.index, dtype=float)
        if time.size < 2:
            problems.append("inputs need at least two time samples")
        elif np.any(np.diff(time) < 0) or not np.all(np.isfinite(time)):
            problems.append("the inputs' time index must be finite and non-decreasing")
        elif time[0] > start_time + 1e-12 or time[-1] < stop_time - 1e-9 * max(1.0, stop_time):
            problems.append(
                f"inputs cover {time[0]:.6g} .. {time[-1]:.6g} s but the run needs "
                f"{start_time:.6g} .. {stop_time:.6g} s (railval does not extrapolate)"
            )
        values: dict[str, np.ndarray] = {}
        for name in inputs.columns:
            try:
                column = inputs[name].to_numpy(dtype=float)
            except (TypeError, ValueError):
                problems.append(f"input column '{name}' is not numeric")
                continue
            if not np.all(np.isfinite(column)):
                bad = int(np.flatnonzero(~np.isfinite(column))[0])
                problems.append(f"input '{name}' is not finite at t = {time[bad]:.6g} s")
            values[str(name)] = column
        if problems:
            raise FmuError("unusable inputs", path=self.package.path, problems=problems)
        return time, values

    # -- running ------------------------------------------------------------------------
    def simulate(
        self,
        inputs: pd.DataFrame | None = None,
        start_values: Mapping[str, Any] | None = None,
        start_time: float = 0.0,
        stop_time: float | None = None,
        output_interval: float | None = None,
        outputs: Sequence[str] | None = None,
        *,
        relative_tolerance: float = 1e-6,
        absolute_tolerance: float | None = None,
        max_step: float | None = None,
        communication_step: float | None = None,
        input_interpolation: str = "linear",
        strict: bool = True,
    ) -> SimulationResult:
        """Run the FMU once.

        Parameters
        ----------
        inputs
            Real inputs, one column per FMU input, indexed by time [s]; linearly
            interpolated between samples; must cover ``start_time`` to ``stop_time``.
        start_values
            Parameter and start values by variable name.
        start_time, stop_time
            Simulated interval [s]; ``stop_time`` defaults to the FMU's default
            experiment.
        output_interval
            Output grid spacing [s] (the communication step for Co-Simulation);
            defaults to the default experiment's step size.
        outputs
            Variables to record; default all outputs.
        relative_tolerance
            Relative tolerance of the Model Exchange solver.
        absolute_tolerance
            Absolute tolerance of the Model Exchange solver (engine ``native``;
            default ``relative_tolerance``).
        max_step
            Largest solver step [s] (engine ``native``; default the input sample
            interval).
        communication_step
            Co-Simulation communication step [s] (engine ``native``; must divide
            ``output_interval``; default ``output_interval``).
        input_interpolation
            ``linear`` (default; FMPy's) or ``cubic``: continuous inputs as a monotone
            cubic Hermite through the samples (C1; engine ``native`` only).
        strict
            An FMU that ends the run before ``stop_time`` (terminateSimulation) is a
            :class:`SimulationError`; with ``False`` the samples up to that time are
            returned, with a warning and :attr:`SimulationResult.terminated_at`.

        Returns
        -------
        SimulationResult
            Signals on the uniform output grid, with units.

        Raises
        ------
        UnknownVariableError
            Names that are not variables of the FMU, with suggestions.
        SimulationError
            A failing FMI call, a solver failure, a truncated run or non-finite outputs.
        """
        stop_time, output_interval = self._grid(start_time, stop_time, output_interval)
        requested = (
            tuple(outputs) if outputs is not None else tuple(self.description.names("output"))
        )
        start_values = dict(start_values or {})
        self.check_names(
            inputs=[] if inputs is None else [str(c) for c in inputs.columns],
            outputs=requested,
            start_values=list(start_values),
        )
        warnings = list(self.warnings)
        skipped = [n for n in requested if not self.variables[n].is_numeric]
        if skipped:
            warnings.append(
                "not recorded (String/Binary values are not numbers): " + ", ".join(skipped)
            )
        output_names = tuple(n for n in requested if n not in skipped)
        if self._engine.name == "fmpy" and self.interface == "ModelExchange" and inputs is not None:
            warnings.append(
                "engine fmpy sets Model Exchange inputs only between output steps (FMPy's "
                "loop), so time-varying inputs reach the model late; engine native "
                "interpolates them at the solver's time"
            )
        input_time, input_values = (
            (None, {}) if inputs is None else self._input_arrays(inputs, start_time, stop_time)
        )
        spec = RunSpec(
            start_time=float(start_time),
            stop_time=float(stop_time),
            output_interval=float(output_interval),
            outputs=output_names,
            input_time=input_time,
            input_values=input_values,
            discrete_inputs=tuple(
                n for n in input_values if self.variables[n].variability == "discrete"
            ),
            start_values=start_values,
            relative_tolerance=relative_tolerance,
            absolute_tolerance=absolute_tolerance,
            max_step=max_step,
            communication_step=communication_step,
            input_interpolation=input_interpolation,
        )
        warnings += self._discrete_input_warnings(spec)
        raw = self._run(spec)
        terminated_at = self._check_result(raw, spec, strict=strict)
        if terminated_at is not None:
            warnings.append(
                f"the FMU ended the run at t = {terminated_at:.6g} s, before the stop time "
                f"{spec.stop_time:.6g} s; samples up to then are returned"
            )
        columns, units = self._columns(raw, output_names)
        signals = pd.DataFrame(columns, index=pd.Index(raw.time, name="time"))
        return SimulationResult(
            signals=signals,
            units=units,
            engine=self._engine.name,
            interface=self.interface,
            warnings=tuple(warnings),
            terminated_at=terminated_at,
            log=raw.log,
            solver=self._engine.solver_settings(spec),
        )

    def _grid(
        self, start_time: float, stop_time: float | None, output_interval: float | None
    ) -> tuple[float, float]:
        """The run's stop time and output interval (defaults: the FMU's default
        experiment), checked: a whole number of intervals after the start."""
        experiment = self.description.default_experiment
        if stop_time is None:
            stop_time = experiment.get("stopTime", start_time + 1.0)
        if output_interval is None:
            output_interval = experiment.get("stepSize", (stop_time - start_time) / 500)
        if not stop_time > start_time:
            raise FmuError(f"stop time {stop_time} s is not after start time {start_time} s")
        if not output_interval > 0:
            raise FmuError(f"output interval {output_interval} s is not positive")
        steps = (stop_time - start_time) / output_interval
        if abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
            # a uniform grid is what EN 14363 processing needs; FMPy also drops a shorter
            # last interval silently
            raise FmuError(
                f"the run ({start_time:g} .. {stop_time:g} s) is not a whole number of output "
                f"intervals of {output_interval:g} s"
            )
        return stop_time, output_interval

    def _columns(
        self, raw: RawResult, output_names: Sequence[str]
    ) -> tuple[dict[str, np.ndarray], dict[str, str]]:
        """The recorded outputs as columns with their declared units; an array variable
        one column per element, ``name[1]``, ``name[2]``, ..."""
        columns: dict[str, np.ndarray] = {}
        units: dict[str, str] = {}
        for name in output_names:
            values = np.asarray(raw.values[name], dtype=float)
            unit = self.variables[name].unit or ""
            if values.ndim == 1:
                columns[name], units[name] = values, unit
                continue
            flat = values.reshape(values.shape[0], -1)  # arrays: one column per element
            for k in range(flat.shape[1]):
                columns[f"{name}[{k + 1}]"], units[f"{name}[{k + 1}]"] = flat[:, k], unit
        return columns, units

    def _discrete_input_warnings(self, spec: RunSpec) -> list[str]:
        """Where the semantics of discrete inputs (each new sample value from its own
        instant on: an event there in Model Exchange, a communication point there in
        Co-Simulation) cannot be honoured: a Co-Simulation FMU that cannot vary its
        communication step, with a discrete input changing between communication
        points. Both engines then give it each value from the next communication point
        on; the warning names the inputs."""
        if self.interface != "CoSimulation" or not spec.discrete_inputs:
            return []
        if variable_communication_step(self.package.model_description):
            return []
        step = spec.output_interval
        if self._engine.name == "native" and spec.communication_step:
            step = spec.communication_step
        late = []
        for name in spec.discrete_inputs:
            off = changes_off_grid(dataclasses.replace(spec, discrete_inputs=(name,)), step)
            if off.size:
                late.append(f"{name} (first at t = {off[0]:.6g} s)")
        if not late:
            return []
        return [
            "discrete input(s) change between communication points and the FMU cannot vary "
            "its communication step (canHandleVariableCommunicationStepSize is false): "
            + ", ".join(late)
            + f"; the FMU sees each new value only from the next communication point "
            f"(every {step:g} s) on"
        ]

    def _run(self, spec: RunSpec) -> RawResult:
        """One run under the reuse policy; the first run under ``reset`` is the self-test."""
        if self.reuse == "fresh" or self.reset_check is not None:
            return self._engine.run(spec)
        first = self._engine.run(spec)
        self.reset_check = self.check_reset(spec, first)
        if self.reset_check.identical:
            self._engine.reuse = "reset"
        else:
            message = (
                f"reset() is not used: {self.reset_check.detail}; every run gets a fresh instance"
            )
            log.warning("%s: %s", self.package.path, message)
            self.warnings.append(message)
        return first

    def check_reset(self, spec: RunSpec, fresh: RawResult | None = None) -> ResetCheck:
        """Run ``spec`` on a fresh instance, reset it, run again and compare bit for bit."""
        reset_name = binding.RESET[self.description.fmi_version[0]]
        engine = self._engine
        library = engine.loaded()
        if library is None or not binding.exports(library, reset_name):
            return ResetCheck(False, f"the binary does not export {reset_name}")
        if fresh is None:
            engine.reuse = "fresh"
            fresh = engine.run(spec)
        engine.reuse = "reset"
        try:
            again = engine.run(spec)
        except (SimulationError, FmuError) as exc:
            return ResetCheck(False, f"the run after reset() failed: {exc}")
        finally:
            engine.reuse = "fresh"
        return compare_runs(fresh, again)

    def _check_result(self, raw: RawResult, spec: RunSpec, *, strict: bool) -> float | None:
        """Raise on a failed run; return the time of an accepted early end, else None."""
        function = (
            "fmi3GetFloat64" if self.description.fmi_version.startswith("3") else ("fmi2GetReal")
        )
        if raw.time.size == 0:
            raise SimulationError(
                "the run returned no samples", function="simulate", fmu_log=raw.log
            )
        # EN 14363 processing filters by sample count: the grid must be start + k interval
        k = np.arange(raw.time.size)
        expected = spec.start_time + k * spec.output_interval
        tolerance = 1e-9 * max(1.0, abs(spec.stop_time))
        off_grid = ~(np.abs(raw.time - expected) <= tolerance)  # NaN times are off too
        if off_grid.any():
            i = int(np.flatnonzero(off_grid)[0])
            raise SimulationError(
                f"the {self._engine.name} engine returned samples off the uniform output "
                f"grid: sample {i} at t = {float(raw.time[i]):.12g} s, the grid's is "
                f"{expected[i]:.12g} s (every {spec.output_interval:g} s from "
                f"{spec.start_time:g} s)",
                function="simulate",
                fmu_log=raw.log,
            )
        end = float(raw.time[-1])
        terminated_at = None
        if raw.terminated_at is not None or not math.isclose(
            end, spec.stop_time, rel_tol=1e-9, abs_tol=1e-6 * spec.output_interval
        ):
            # an FMU's terminateSimulation (and FMPy's timeout) end a run early
            terminated_at = raw.terminated_at if raw.terminated_at is not None else end
            if strict:
                raise SimulationError(
                    "the FMU asked to terminate the simulation"
                    if raw.terminated_at is not None
                    else f"the run stopped early: last sample at {end:.6g} s",
                    function=raw.terminated_by or "simulate",
                    time=terminated_at,
                    log=raw.log.lines[-8:],
                    fmu_log=raw.log,
                )
        bad = first_non_finite(raw)
        if bad is not None:
            raise SimulationError(
                "non-finite output",
                variable=bad[0],
                time=bad[1],
                function=function,
                log=raw.log.lines[-8:],
                fmu_log=raw.log,
            )
        return terminated_at

    def close(self) -> None:
        """Free the instance and remove the temporary extraction folder."""
        try:
            self._engine.close()
        finally:
            self.package.close()

    def __enter__(self) -> Fmu:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
