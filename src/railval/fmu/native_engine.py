"""Engine ``native``: railval's own loops around the FMU, compiled with numba.

* **Model Exchange**: FMPy's bundled SUNDIALS CVode (BDF, dense linear solver) driven
  by railval. The right-hand side is a numba ``cfunc`` that sets time, the inputs
  *linearly interpolated at the solver's time*, and the states, then gets the
  derivatives, all through the FMU's C functions. State events are located by CVode's
  root finding on the event indicators, followed by the FMI event iteration and
  ``CVodeReInit``; time events and input discontinuities (repeated input time stamps)
  end an integration segment and restart the solver. Every SUNDIALS object is freed
  after each run.
* **Co-Simulation**: a compiled loop of set-inputs / ``DoStep`` / get-outputs with
  preallocated buffers; inputs are interpolated at each communication point.

Initialisation and event iteration use FMPy's Python wrappers (they run once per run
or per event, not per step).
"""

from __future__ import annotations

import logging
import math
from ctypes import byref, c_void_p
from typing import Any

import numpy as np
from fmpy.fmi2 import fmi2LastSuccessfulTime
from fmpy.simulation import (
    apply_start_values,
    settable_in_initialization_mode,
    settable_in_instantiated,
)

from railval.errors import FmuError, SimulationError
from railval.fmu import binding
from railval.fmu import native_kernels as nk
from railval.fmu import sundials as sd
from railval.fmu.description import Interface
from railval.fmu.engine import (
    RawResult,
    Reuse,
    RunSpec,
    changes_off_grid,
    discrete_changes,
    register,
    variable_communication_step,
)
from railval.fmu.fmpy_engine import FmpyEngine
from railval.fmu.newton_solver import StructuredSolver
from railval.fmu.package import FmuPackage

log = logging.getLogger(__name__)


def _segments(times: np.ndarray) -> list[tuple[int, int]]:
    """Index ranges [lo, hi] between repeated time stamps (input discontinuities)."""
    cuts = np.flatnonzero(np.diff(times) == 0.0)
    bounds, lo = [], 0
    for c in cuts:
        bounds.append((lo, int(c)))
        lo = int(c) + 1
    bounds.append((lo, times.size - 1))
    return [(a, b) for a, b in bounds if b > a]


# CVode settings of the native Model Exchange engine beyond SUNDIALS' defaults: re-factorise
# the Newton matrix when gamma changed by more than 200 % (SUNDIALS: 30 %) instead of at
# almost every step-size change after an error-test failure (one per input sample on
# the example vehicles, whose piecewise-linear track inputs kink at every sample). A
# Newton iteration that does not converge still forces a fresh Jacobian and matrix, and
# the local error test, which bounds the accuracy, is unchanged. Tried and not used,
# because they made the wagon's friction-damped outputs measurably less accurate: keeping
# the Jacobian for up to 1000 steps (30x), a convergence coefficient of 0.3, setups at
# most every 50 steps. Measured speed and accuracy: docs/fmu-runner.md.
ME_SOLVER_OPTIONS: dict[str, Any] = {"CVodeSetDeltaGammaMaxLSetup": 2.0}
MAX_NUM_STEPS = 100_000  # CVode's steps per call (one call per output interval or event)


class _Terminated(Exception):
    """The FMU asked to end the run at ``time``; ``recorded`` output rows are valid."""

    def __init__(self, function: str, time: float, recorded: int) -> None:
        super().__init__(function)
        self.function, self.time, self.recorded = function, time, recorded


def held(times: np.ndarray, values: np.ndarray, t: float) -> float:
    """Zero-order hold: the last sample at or before t (the later one at a repeated time
    stamp), with FMPy's ``isclose`` tolerance at sample times."""
    k = int(np.searchsorted(times, t + 1e-9 * max(1.0, abs(t)), side="right")) - 1
    return float(values[max(k, 0)])


class _ExtraOutputs:
    """Outputs the compiled loops cannot read (Integer, Boolean, Enumeration, Float32, ...),
    read with FMPy's typed getters and stored as numbers."""

    def __init__(self, fmu: Any, variables: list[Any], rows: int) -> None:
        self.names = [v.name for v in variables]
        self.values = np.full((rows, len(variables)), np.nan)
        self._getters = []
        fmi3 = not hasattr(fmu, "getInteger")
        for v in variables:
            kind = {"Enumeration": "Int64" if fmi3 else "Integer"}.get(v.type, v.type)
            self._getters.append((getattr(fmu, f"get{kind}"), [v.value_reference]))

    def record(self, row: int) -> None:
        for k, (getter, vr) in enumerate(self._getters):
            self.values[row, k] = float(getter(vr)[0])


@register
class NativeEngine(FmpyEngine):
    """Compiled engine; reuses :class:`FmpyEngine` for instantiation and reset."""

    name = "native"

    def __init__(self, package: FmuPackage, interface: Interface, reuse: Reuse = "fresh") -> None:
        super().__init__(package, interface, reuse)
        md = package.model_description
        if md.fmiVersion.startswith("1."):
            raise FmuError(
                "engine native runs FMI 2.0 and 3.0 FMUs; FMI 1.0 runs with engine fmpy "
                "(engine auto chooses it)",
                path=package.path,
            )
        self._fmi3 = md.fmiVersion.startswith("3")
        self._vrs = {v.name: int(v.valueReference) for v in md.modelVariables}
        self._nx = int(md.numberOfContinuousStates)
        self._nz = int(md.numberOfEventIndicators)
        self._sundials_errors: list[str] = []
        # CVode settings beyond RunSpec: {"CVodeSetJacEvalFrequency": 100, ...}
        self.solver_options: dict[str, Any] = dict(ME_SOLVER_OPTIONS)
        self.statistics: dict[str, int] = {}  # CVode's counters of the last run
        self._slopes: dict[str, np.ndarray] = {}  # the C1 inputs' slopes of the run
        # Newton systems solved with the second-order structure of the model where it has
        # one (railval.fmu.newton_solver); newton_size: unknowns at the last setup
        self.structured_newton = True
        self.newton_size: int | None = None
        self._err_handler = sd.ErrHandlerFn(self._on_sundials_error)

    @classmethod
    def precompile(cls, interface: Interface) -> None:
        nk.compile_loops(interface)

    def solver_settings(self, spec: RunSpec) -> dict[str, Any]:
        common = {
            "engine": self.name,
            "interface": self.interface,
            "input_interpolation": spec.input_interpolation,
        }
        if self.interface == "CoSimulation":
            step = spec.communication_step or spec.output_interval
            n_sub = max(1, round(spec.output_interval / step))
            return common | {
                "method": "the FMU's own solver: doStep per communication step"
                + (
                    ", split where a discrete input changes between points"
                    if spec.discrete_inputs
                    and variable_communication_step(self.package.model_description)
                    else ""
                ),
                "communication_step_s": spec.output_interval / n_sub,
                "steps_per_output_interval": n_sub,
            }
        return common | {
            "method": "SUNDIALS CVODE (FMPy's bundled library), BDF, Newton with a dense "
            "linear solver"
            + (
                " or railval's structured one where the model's Jacobian has its second-order form"
                if self.structured_newton
                else ""
            ),
            "relative_tolerance": spec.relative_tolerance,
            "absolute_tolerance": spec.absolute_tolerance or spec.relative_tolerance,
            "max_step_s": spec.max_step or _default_max_step(spec),
            "max_steps_per_solver_call": MAX_NUM_STEPS,  # a call per output point or event
            "cvode_options": dict(self.solver_options),
            "inputs": "at the solver's time",
        }

    def instantiate(self) -> None:
        # the compiled loop is ready before the first run starts (a worker prepares its
        # FMU outside any section's timeout); after that this costs microseconds
        self.precompile(self.interface)
        super().instantiate()

    def _add_statistics(self, mem: Any) -> None:
        for name, count in sd.statistics(mem).items():
            self.statistics[name] = self.statistics.get(name, 0) + count

    def _on_sundials_error(
        self, line: int, func: bytes, file: bytes, msg: bytes, code: int, data: Any, ctx: Any
    ) -> None:
        self._sundials_errors.append(f"{func.decode()}: {msg.decode()} (code {code})")

    # -- common -------------------------------------------------------------------------
    def _kernel_inputs(self, spec: RunSpec) -> list[str]:
        """Inputs the kernels set: in Co-Simulation all (discrete ones last, held); in
        Model Exchange the continuous ones only (discrete ones are set at events)."""
        continuous = [n for n in spec.input_values if n not in spec.discrete_inputs]
        if self.interface == "CoSimulation":
            return continuous + list(spec.discrete_inputs)
        return continuous

    def _buffer(self, spec: RunSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        names = self._kernel_inputs(spec)
        times = spec.input_time if spec.input_time is not None and names else np.empty(0)
        ns, nu = times.size, len(names)
        cubic = spec.input_interpolation == "cubic"
        # the C1 interpolant's slopes, once per run: for the kernels and for the inputs
        # set from Python (initialisation, events, the Co-Simulation loop's points)
        self._slopes = (
            {
                n: input_slopes(spec.input_time, v)
                for n, v in spec.input_values.items()
                if n not in spec.discrete_inputs
            }
            if cubic and spec.input_time is not None
            else {}
        )
        t_off, v_off, _, length = nk.buffer_layout(ns, nu, cubic)
        buf = np.zeros(length)
        h = buf[: nk.HEADER].view(np.int64)
        if nu:
            buf[t_off : t_off + ns] = times
            buf[v_off : v_off + ns * nu] = np.column_stack(
                [spec.input_values[n] for n in names]
            ).ravel()
            if cubic:
                m_off = v_off + ns * nu
                buf[m_off : m_off + ns * nu] = np.column_stack(
                    [self._slopes[n] for n in names]
                ).ravel()
        h[nk.H_CUBIC] = int(cubic)
        vr = np.array([self._vrs[n] for n in names] or [0], dtype=np.uint32)
        h[nk.H_COMP] = self._component()
        h[nk.H_NX] = self._nx
        h[nk.H_NU] = nu
        h[nk.H_NS] = ns
        h[nk.H_VR] = vr.ctypes.data
        h[nk.H_BUF] = buf.ctypes.data
        h[nk.H_LO], h[nk.H_HI] = 0, max(ns - 1, 1)
        h[nk.H_NZ] = self._nz
        h[nk.H_FMI3] = int(self._fmi3)
        h[nk.H_ND] = len([n for n in names if n in spec.discrete_inputs])
        h[nk.H_FN : nk.H_FN + nk.N_FN] = nk.function_addresses(
            self._fmi3, self._instance, self.interface
        )
        return buf, vr, times

    def _component(self) -> int:
        component = self._instance.component  # an int or a c_void_p, by FMI version
        return int(getattr(component, "value", component) or 0)

    def _raise(self, buf: np.ndarray, message: str, default_function: str) -> None:
        h = buf[: nk.HEADER].view(np.int64)
        code = int(h[nk.H_ERR_FUNC])
        function = nk.FUNCTION_NAMES[3 if self._fmi3 else 2].get(code, default_function)
        status = int(h[nk.H_ERR_STATUS]) if code else None
        time = float(buf[nk.F_ERR_TIME]) if code else None
        detail = "; ".join(self._sundials_errors[-2:])
        raise SimulationError(
            message + (f" ({detail})" if detail else ""),
            function=function,
            time=time,
            status=status,
            **self._error_log(),
        )

    def _initialize(self, spec: RunSpec, buf: np.ndarray) -> None:
        fmu, md = self._instance, self.package.model_description
        start_values = dict(spec.start_values)
        if self._fmi3:
            start_values = apply_start_values(fmu, md, start_values, settable_in_instantiated)
            fmu.enterInitializationMode(
                tolerance=spec.relative_tolerance,
                startTime=spec.start_time,
                stopTime=spec.stop_time,
            )
        else:
            fmu.setupExperiment(
                tolerance=spec.relative_tolerance,
                startTime=spec.start_time,
                stopTime=spec.stop_time,
            )
            start_values = apply_start_values(fmu, md, start_values, settable_in_instantiated)
            fmu.enterInitializationMode()
        apply_start_values(fmu, md, start_values, settable_in_initialization_mode)
        self._apply_inputs(spec, buf, spec.start_time)
        fmu.exitInitializationMode()

    def _apply_inputs(
        self, spec: RunSpec, buf: np.ndarray, t: float, names: list[str] | None = None
    ) -> None:
        """Set ``names`` (default all inputs) to their values at t: continuous ones
        interpolated, discrete ones held from the last sample at or before t."""
        names = list(spec.input_values) if names is None else names
        if not names:
            return
        assert spec.input_time is not None
        values = [
            held(spec.input_time, spec.input_values[n], t)
            if n in spec.discrete_inputs
            else input_at(
                spec.input_time,
                spec.input_values[n],
                t,
                spec.input_interpolation,
                self._slopes.get(n),
            )
            for n in names
        ]
        vrs = [self._vrs[n] for n in names]
        if self._fmi3:
            self._instance.setFloat64(vrs, values)
        else:
            self._instance.setReal(vrs, values)

    def _read_states(self, y: int) -> None:
        """Copy the FMU's continuous states into the N_Vector ``y``."""
        if self._nx:
            self._instance.getContinuousStates(sd.N_VGetArrayPointer(y), self._nx)

    def _get_outputs(self, vrs: list[int]) -> list[float]:
        return self._instance.getFloat64(vrs) if self._fmi3 else self._instance.getReal(vrs)

    def _event_iteration(self) -> tuple[bool, float | None]:
        """Run the FMI event iteration; returns (terminate, next time event)."""
        fmu = self._instance
        update = True
        terminate = False
        next_time: float | None = None
        while update and not terminate:
            if self._fmi3:
                update, terminate, _, _, defined, t_next = fmu.updateDiscreteStates()
            else:
                update, terminate, _, _, defined, t_next = fmu.newDiscreteStates()
            next_time = float(t_next) if defined else None
        return bool(terminate), next_time

    def run(self, spec: RunSpec) -> RawResult:
        """One run of the instance (Model Exchange or Co-Simulation) on the output grid.

        Long by reason: the output set-up (Real outputs read by the compiled loops, the
        others by FMPy's getters) and the mapping of each way a run ends (an FMI error,
        the FMU ending the run early) share the run's arrays."""
        variables = self.package.description.variable_map()
        arrays = [n for n in spec.outputs if variables[n].dimensions]
        if arrays:
            raise FmuError(
                "engine native records scalar variables only; use engine fmpy (or auto) "
                f"for the arrays {', '.join(arrays)}",
                path=self.package.path,
            )
        self._prepare()
        self._used = True
        self._sundials_errors.clear()
        self.statistics = {}
        kernels = nk.KERNELS
        buf, vr, _ = self._buffer(spec)
        # the last interval is shortened to end at stop_time, as FMPy does
        n_out = math.ceil((spec.stop_time - spec.start_time) / spec.output_interval - 1e-9)
        times = spec.start_time + spec.output_interval * np.arange(n_out + 1)
        times[-1] = spec.stop_time
        # Real/Float64 outputs are read by the compiled loops; others (Integer, Boolean,
        # Enumeration, Float32, ...) by FMPy's getters at each output point
        reals = [n for n in spec.outputs if variables[n].type in ("Real", "Float64")]
        others = [n for n in spec.outputs if n not in reals]
        out_vr = np.array([self._vrs[n] for n in reals], dtype=np.uint32)
        out = np.full((n_out + 1, out_vr.size), np.nan)
        extra = _ExtraOutputs(self._instance, [variables[n] for n in others], n_out + 1)
        terminated: _Terminated | None = None
        try:
            self._initialize(spec, buf)
            if self.interface == "CoSimulation":
                self._run_cs(spec, kernels, buf, out, out_vr, n_out, extra)
            else:
                self._run_me(spec, kernels, buf, out, out_vr, times, extra)
        except _Terminated as exc:
            terminated = exc
        except SimulationError:
            raise
        except FmuError:
            raise
        except Exception as exc:  # FMPy's wrappers raise FMICallException on failing calls
            function = getattr(exc, "function", None)
            raise SimulationError(
                f"FMI call failed: {exc}",
                function=function,
                status=getattr(exc, "status", None),
                **self._error_log(),
            ) from exc
        finally:
            del vr  # kept alive until here: the kernels read it through its address
        values = {n: out[:, k].copy() for k, n in enumerate(reals)}
        values.update(zip(others, extra.values.T, strict=True))
        values = {n: values[n] for n in spec.outputs}
        if terminated is None:
            return RawResult(times, values, log=self.messages.take())
        # the samples up to the time the FMU ended the run (the last one recorded)
        keep = int(
            np.searchsorted(times, terminated.time + 1e-9 * max(1.0, terminated.time), side="right")
        )
        keep = max(1, min(keep, terminated.recorded))
        return RawResult(
            times[:keep],
            {n: v[:keep] for n, v in values.items()},
            terminated_at=terminated.time,
            terminated_by=terminated.function,
            log=self.messages.take(),
        )

    # -- Co-Simulation ------------------------------------------------------------------
    def _run_cs(
        self,
        spec: RunSpec,
        kernels: nk.Kernels,
        buf: np.ndarray,
        out: np.ndarray,
        out_vr: np.ndarray,
        n_out: int,
        extra: _ExtraOutputs,
    ) -> None:
        step = spec.communication_step or spec.output_interval
        n_sub = max(1, round(spec.output_interval / step))
        if not math.isclose(n_sub * step, spec.output_interval, rel_tol=1e-9):
            raise FmuError(
                f"the output interval {spec.output_interval:g} s is not a multiple of the "
                f"communication step {step:g} s"
            )
        out[0] = self._get_outputs([int(v) for v in out_vr])
        extra.record(0)
        off_grid = changes_off_grid(spec, spec.output_interval / n_sub)
        if off_grid.size and variable_communication_step(self.package.model_description):
            # a discrete input takes each new value at its own instant: communication
            # points there too, as FMPy adds them (a Python loop; the compiled one has a
            # fixed step)
            self._run_cs_split(spec, buf, out, out_vr, n_out, n_sub, off_grid, extra)
            return
        flags = np.zeros(4, dtype=np.int64)
        # with outputs the compiled loop cannot read, it returns after every output point
        chunk = 1 if extra.names else n_out
        i = 0
        while i < n_out:
            done, flag = kernels.cs_loop(
                buf,
                spec.start_time,
                spec.stop_time,
                spec.output_interval / n_sub,
                n_sub,
                i,
                min(i + chunk, n_out),
                out,
                out_vr,
                flags,
            )
            if flag == nk.FAILED:
                self._raise(buf, "FMI call failed", "DoStep")
            if flag == nk.TERMINATE:
                raise self._cs_terminated(spec, flags, done, out, out_vr, extra)
            for row in range(i + 1, done + 1):
                extra.record(row)
            i = done
        self._instance.terminate()

    def _run_cs_split(
        self,
        spec: RunSpec,
        buf: np.ndarray,
        out: np.ndarray,
        out_vr: np.ndarray,
        n_out: int,
        n_sub: int,
        changes: np.ndarray,
        extra: _ExtraOutputs,
    ) -> None:
        """Co-Simulation with communication points at the regular sub-steps and at every
        discrete-input change between them: inputs set at each point's start (discrete
        ones after their change there), and again at each output point before its
        outputs are read (direct feedthrough), as the compiled loop does."""
        fmu = self._instance
        sub = spec.output_interval / n_sub
        regular = spec.start_time + sub * np.arange(n_out * n_sub + 1)
        regular = regular[regular < spec.stop_time]
        points = np.unique(np.concatenate([regular, changes, [spec.stop_time]]))
        points = points[(points >= spec.start_time) & (points <= spec.stop_time)]
        row_of: dict[int, int] = {}
        for output_row in range(1, n_out + 1):
            t_row = min(spec.start_time + output_row * spec.output_interval, spec.stop_time)
            row_of[int(np.argmin(np.abs(points - t_row)))] = output_row
        out_list = [int(v) for v in out_vr]
        recorded = 1
        for i in range(points.size - 1):
            t, t_next = float(points[i]), float(points[i + 1])
            self._apply_inputs(spec, buf, t)
            try:
                result = fmu.doStep(currentCommunicationPoint=t, communicationStepSize=t_next - t)
            except Exception as exc:  # FMI 2: a discard is the FMU ending the run
                if getattr(exc, "status", None) == 2 and not self._fmi3:
                    raise _Terminated("fmi2DoStep (fmi2Discard)", t, recorded) from exc
                raise
            if self._fmi3 and result[1]:  # terminateSimulation
                raise _Terminated("fmi3DoStep", float(result[3]), recorded)
            row = row_of.get(i + 1)
            if row is not None:
                self._apply_inputs(spec, buf, t_next)
                out[row] = self._get_outputs(out_list)
                extra.record(row)
                recorded = row + 1
        fmu.terminate()

    def _cs_terminated(
        self,
        spec: RunSpec,
        flags: np.ndarray,
        done: int,
        out: np.ndarray,
        out_vr: np.ndarray,
        extra: _ExtraOutputs,
    ) -> _Terminated:
        """The FMU ended the run inside output interval ``done``: where it got to, and the
        outputs there when that is the interval's end (an output point)."""
        t_last = spec.start_time + done * spec.output_interval
        if self._fmi3:  # lastSuccessfulTime, written by fmi3DoStep into flags[3]
            function, t_last = "fmi3DoStep", float(flags.view(np.float64)[3])
        else:  # fmi2Discard: a slave that asks to end the run or cannot continue
            function = "fmi2DoStep (fmi2Discard)"
            if binding.exports(self._instance, "fmi2GetRealStatus"):
                try:
                    t_last = float(self._instance.getRealStatus(fmi2LastSuccessfulTime))
                except Exception:  # an FMU that cannot say: the last completed point
                    log.debug("fmi2GetRealStatus(fmi2LastSuccessfulTime) failed")
        recorded = done + 1
        t_row = spec.start_time + (done + 1) * spec.output_interval
        if done + 1 < out.shape[0] and math.isclose(t_last, t_row, abs_tol=1e-9 * max(1.0, t_row)):
            out[done + 1] = self._get_outputs([int(v) for v in out_vr])
            extra.record(done + 1)
            recorded = done + 2
        return _Terminated(function, t_last, recorded)

    # -- Model Exchange -----------------------------------------------------------------
    def _run_me(
        self,
        spec: RunSpec,
        kernels: nk.Kernels,
        buf: np.ndarray,
        out: np.ndarray,
        out_vr: np.ndarray,
        times: np.ndarray,
        extra: _ExtraOutputs,
    ) -> None:
        """Integrate the instance with CVode from the start to the stop time, output row by
        output row, with the FMI event iteration at state, time, input and step events.

        Long by reason: the SUNDIALS objects it creates (context, state vector, matrix,
        linear solver, CVode memory) are freed in its own ``finally`` in reverse order, and
        the loop's state (input segment, next time event, discrete input changes, rows
        recorded) is read by the stop-time choice and the event handling of the same step."""
        fmu = self._instance
        terminate, next_event = self._event_iteration()
        if terminate:
            raise _Terminated("event update during initialisation", spec.start_time, 1)
        fmu.enterContinuousTimeMode()
        out_list = [int(v) for v in out_vr]
        out[0] = self._get_outputs(out_list)
        extra.record(0)
        # discrete inputs change only at events: the sample times where one changes
        input_events = discrete_changes(spec)
        recorded = 1
        h = buf[: nk.HEADER].view(np.int64)
        ns = int(h[nk.H_NS])
        t_inputs = buf[nk.HEADER : nk.HEADER + ns]
        segments = _segments(t_inputs) if ns else [(0, 1)]
        t = spec.start_time
        nx = max(self._nx, 1)
        ctx = c_void_p()
        if sd.SUNContext_Create(0, byref(ctx)) != 0:
            raise SimulationError("SUNContext_Create failed", function="SUNContext_Create")
        y = a = ls = None
        newton: StructuredSolver | None = None
        mem = c_void_p()
        try:
            # replace SUNDIALS' default handler (which prints to stderr) by our own
            sd.SUNContext_ClearErrHandlers(ctx)
            sd.SUNContext_PushErrHandler(ctx, self._err_handler, None)
            y = sd.N_VNew_Serial(nx, ctx)
            y_data = np.ctypeslib.as_array(sd.N_VGetArrayPointer(y), shape=(nx,))
            y_data[:] = 0.0
            self._read_states(y)
            mem = c_void_p(sd.CVodeCreate(sd.CV_BDF, ctx))
            checks = [
                sd.CVodeInit(mem, kernels.rhs.address, t, y),
                sd.CVodeSStolerances(
                    mem, spec.relative_tolerance, spec.absolute_tolerance or spec.relative_tolerance
                ),
                sd.CVodeSetUserData(mem, buf.ctypes.data),
            ]
            a = sd.SUNDenseMatrix(nx, nx, ctx)
            ls = sd.SUNLinSol_Dense(y, a, ctx)
            max_step = spec.max_step or _default_max_step(spec)
            checks.append(sd.CVodeSetLinearSolver(mem, ls, a))
            if self.structured_newton:
                newton = StructuredSolver(ls, a, y)
            checks += [
                sd.CVodeSetMaxStep(mem, max_step),
                sd.CVodeSetMaxNumSteps(mem, MAX_NUM_STEPS),
            ]
            for option, value in self.solver_options.items():
                if option.startswith("CVode"):
                    checks.append(getattr(sd, option)(mem, value))
            if self._nz:
                checks += [
                    sd.CVodeRootInit(mem, self._nz, kernels.root.address),
                    sd.CVodeSetNoInactiveRootWarn(mem),
                ]
            if any(c != 0 for c in checks):
                raise SimulationError("setting up CVode failed", function="CVodeInit")
            tret = np.zeros(1)
            flags = np.zeros(4, dtype=np.int64)
            discontinuities = np.array([t_inputs[hi] for _, hi in segments[:-1]])
            eps = 1e-12 * max(1.0, abs(spec.stop_time))
            while t < spec.stop_time - eps:
                k = int(np.searchsorted(discontinuities, t + eps, side="right"))
                h[nk.H_LO], h[nk.H_HI] = segments[k]
                h[nk.H_CURSOR] = segments[k][0]
                stop = spec.stop_time
                if k < discontinuities.size:
                    stop = min(stop, float(discontinuities[k]))
                if next_event is not None and next_event > t + eps:
                    stop = min(stop, next_event)
                k_in = int(np.searchsorted(input_events, t + eps, side="right"))
                if k_in < input_events.size:
                    stop = min(stop, float(input_events[k_in]))
                sd.CVodeSetStopTime(mem, stop)
                rows = np.flatnonzero((times > t + eps) & (times <= stop + eps))
                targets = times[rows]
                if rows.size == 0 or targets[-1] < stop - eps:
                    targets = np.append(targets, stop)
                    rows = np.append(rows, -1)
                if extra.names:  # back to Python after every output point
                    targets, rows = targets[:1], rows[:1]
                j, flag = kernels.me_loop(
                    buf, mem.value, y, tret, targets, rows, out, out_vr, flags
                )
                if flag < 0:
                    self._raise(buf, "the solver failed", "CVode")
                t = float(tret[0])
                done_rows = rows[:j][rows[:j] >= 0]
                if done_rows.size:
                    for row in done_rows if extra.names else ():
                        extra.record(int(row))
                    recorded = int(done_rows[-1]) + 1
                if flag == nk.TERMINATE:
                    raise _Terminated("CompletedIntegratorStep", t, recorded)
                time_event = next_event is not None and abs(t - next_event) <= eps
                input_event = k_in < input_events.size and abs(t - input_events[k_in]) <= eps
                if flag in (2, nk.STEP_EVENT) or time_event or input_event:
                    fmu.enterEventMode()
                    if input_event:
                        self._apply_inputs(spec, buf, t, list(spec.discrete_inputs))
                    terminate, next_event = self._event_iteration()
                    if terminate:
                        raise _Terminated("event update", t, recorded)
                    fmu.enterContinuousTimeMode()
                    self._read_states(y)
                    # the output row at t, if any, is recorded again after the event
                    # (FMI: the value at an event instant is the value after it), for
                    # every kind of event: state (flag 2: targets[j] not yet reached),
                    # time, input and step events (targets[j - 1] reached at t)
                    at = j if flag == 2 else j - 1
                    if 0 <= at < targets.size and rows[at] >= 0 and abs(t - targets[at]) <= eps:
                        # outputs at an event instant: after the event (right-continuous)
                        out[rows[at]] = self._get_outputs(out_list)
                        extra.record(int(rows[at]))
                        recorded = max(recorded, int(rows[at]) + 1)
                segment_end = abs(t - stop) <= eps
                if flag != 0 or time_event or (segment_end and t < spec.stop_time - eps):
                    self._add_statistics(mem)  # CVodeReInit sets CVode's counters to 0
                    sd.CVodeReInit(mem, t, y)
            fmu.terminate()
        finally:
            if mem.value:
                self._add_statistics(mem)
                sd.CVodeFree(byref(mem))
            if newton is not None:
                self.newton_size = newton.reduced_size
                newton.restore()
            if ls:
                sd.SUNLinSolFree(ls)
            if a:
                sd.SUNMatDestroy(a)
            if y:
                sd.N_VDestroy(y)
            sd.SUNContext_Free(byref(ctx))


def input_slopes(times: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Slopes of a monotone cubic Hermite (PCHIP, Fritsch-Carlson) through the samples,
    segment by segment between repeated time stamps (a discontinuity stays one); with
    the samples' values they make the C1 interpolant of ``input_interpolation = "cubic"``
    (no overshoot between samples, exact on straight pieces)."""
    from scipy.interpolate import PchipInterpolator

    slopes = np.zeros(times.size)
    values = np.asarray(values, dtype=float)
    for lo, hi in _segments(times) if times.size > 1 else []:
        t, y = times[lo : hi + 1], values[lo : hi + 1]
        slopes[lo : hi + 1] = PchipInterpolator(t, y).derivative()(t)
    return slopes


def input_at(
    times: np.ndarray,
    values: np.ndarray,
    t: float,
    interpolation: str,
    slopes: np.ndarray | None = None,
) -> float:
    """One continuous input at ``t``, as the kernels interpolate it (outside events the
    kernels set it; here: initialisation, event instants, Co-Simulation points);
    ``slopes``: :func:`input_slopes` of the input when already computed."""
    if interpolation != "cubic" or times.size < 2:
        return float(np.interp(t, times, values))
    k = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, times.size - 2))
    t0, t1 = float(times[k]), float(times[k + 1])
    if not t1 > t0:
        return float(values[k + 1])
    if slopes is None:
        slopes = input_slopes(times, values)
    s = min(max((t - t0) / (t1 - t0), 0.0), 1.0)
    s2, s3 = s * s, s * s * s
    a0 = 2.0 * s3 - 3.0 * s2 + 1.0
    dt = t1 - t0
    return float(
        a0 * values[k]
        + (1.0 - a0) * values[k + 1]
        + (s3 - 2.0 * s2 + s) * dt * slopes[k]
        + (s3 - s2) * dt * slopes[k + 1]
    )


def _default_max_step(spec: RunSpec) -> float:
    """The input sample interval, so the solver cannot step over input detail."""
    if spec.input_time is not None and spec.input_time.size > 1 and spec.input_values:
        steps = np.diff(spec.input_time)
        steps = steps[steps > 0]
        if steps.size:
            return float(steps.min())
    return (spec.stop_time - spec.start_time) / 50.0
