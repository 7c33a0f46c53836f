"""Engine ``fmpy``: FMPy's ``simulate_fmu`` with full reuse.

The unpacked folder, the parsed model description and one instance are passed in on
every run, so nothing is extracted, parsed or instantiated twice. FMPy's own limits
(see ``docs/fmu-runner.md``): Model Exchange inputs are set only between output steps,
never inside the solver's right-hand side, and each CVode run leaks a few kB.
"""

from __future__ import annotations

import logging
import re
import sys
from typing import Any

import numpy as np
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.simulation import Input

from railval.errors import FmuError, SimulationError
from railval.fmu import binding
from railval.fmu.description import Interface
from railval.fmu.engine import Engine, RawResult, Reuse, RunSpec, register
from railval.fmu.log import STATUSES as _STATUS
from railval.fmu.log import FmuLog
from railval.fmu.package import FmuPackage

log = logging.getLogger(__name__)


def _text(value: Any) -> str:
    if isinstance(value, bytes):
        return value.decode("utf-8", errors="replace")
    return str(value)


# words of licence managers in an FMU's log (FlexNet/FLEXlm, RLM, Sentinel/HASP dongles)
LICENCE_WORDS = re.compile(r"licen[cs]|flex(lm|net)|lmgrd|\brlm\b|dongle|hasp|sentinel", re.I)


def refusal_cause(logged: list[str]) -> str:
    """What a refused instantiation's message says about its cause: the FMU's own log
    where it said something (and a licence-bound FMU named as such), the usual causes
    only where it logged nothing."""
    if not logged:
        return (
            "it logged nothing; the usual causes are a GUID/instantiation-token mismatch "
            "between modelDescription.xml and the binary, or a missing licence"
        )
    if any(LICENCE_WORDS.search(line) for line in logged):
        return (
            "its log (below) names a licence: the FMU is licence-bound and checks out its "
            "vendor's licence when instantiated; run it where that licence is available, or "
            "ask the supplier for an export without a licence check"
        )
    return "its log says why (below)"


@register
class FmpyEngine(Engine):
    """Runs with :func:`fmpy.simulate_fmu` (CVode for Model Exchange)."""

    name = "fmpy"

    def __init__(self, package: FmuPackage, interface: Interface, reuse: Reuse = "fresh") -> None:
        super().__init__(package, interface, reuse)
        self._instance: Any = None
        self._used = False
        self.messages = FmuLog()  # of the current run (and an instantiation before it)

    # -- FMU log messages: every run's, and the last ones in error reports -------------
    def _record(self, status: int, category: Any, message: Any) -> None:
        label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
        line = f"[{label}] {_text(category)}: {_text(message)}"
        self.messages.append(status, line)
        log.debug("FMU: %s", line)

    def _error_log(self) -> dict[str, Any]:
        """A failed run's log for :class:`SimulationError`: its last lines in the
        message, all it kept as ``fmu_log``; the log is clean for the next run."""
        return {"log": self.messages.last(8), "fmu_log": self.messages.take()}

    def _logger(self) -> Any:
        if self.package.description.fmi_version.startswith("3"):
            return lambda env, status, category, message: self._record(status, category, message)
        return lambda env, name, status, category, message: self._record(status, category, message)

    def loaded(self) -> Any:
        if self._instance is None:
            self._instance = binding.load_library(self.package, self.interface)
        return self._instance

    def solver_settings(self, spec: RunSpec) -> dict[str, Any]:
        # FMPy's own choices, read from its simulate_fmu and CVodeSolver (0.3.x)
        from fmpy import __version__ as fmpy_version

        common = {"engine": self.name, "fmpy": fmpy_version, "interface": self.interface}
        if self.interface == "CoSimulation":
            return common | {
                "method": "the FMU's own solver: doStep per output interval, with communication "
                "points added where inputs change between output points",
                "communication_step_s": spec.output_interval,
            }
        return common | {
            "method": "FMPy's CVodeSolver: SUNDIALS CVODE, BDF, dense linear solver",
            "relative_tolerance": spec.relative_tolerance,
            "absolute_tolerance": "the relative tolerance times each state's nominal value",
            "max_step_s": (spec.stop_time - spec.start_time) / 50.0,
            "max_steps_per_solver_call": 500,  # a call per output interval
            "inputs": "set between output steps (FMPy's loop), linear between samples",
        }

    def instantiate(self) -> None:
        if self._instance is not None and self._instance.component:
            return
        self.loaded()
        try:
            binding.instantiate(self._instance, self.interface, self._logger())
        except FmuError:
            raise
        except Exception as exc:  # FMPy raises a bare Exception when instantiation fails
            function = (
                f"fmi3Instantiate{self.interface}"
                if self.package.description.fmi_version.startswith("3")
                else "fmi2Instantiate"
            )
            logged = self.messages.last(8)
            raise FmuError(
                f"{function} failed: the binary refused to instantiate ({exc}); "
                + refusal_cause(logged),
                path=self.package.path,
                problems=logged,
            ) from exc
        self._used = False

    def _prepare(self) -> None:
        """A clean instance for the next run: a fresh one, or the old one reset."""
        if self._instance is None or not self._instance.component:
            self.instantiate()
            return
        if not self._used:
            return
        if self.reuse == "reset":
            try:
                self._instance.reset()
                self._used = False
                return
            except (FMICallException, FmuError):
                log.warning("reset failed; creating a fresh instance")
        # free and instantiate again from the loaded library: no re-extraction, no re-parse
        binding.free_instance(self._instance)
        self.instantiate()

    def run(self, spec: RunSpec) -> RawResult:
        if spec.input_interpolation != "linear":
            raise FmuError(
                f"input_interpolation {spec.input_interpolation!r} needs engine native "
                "(FMPy interpolates inputs linearly)",
                path=self.package.path,
            )
        self._prepare()
        self._used = True
        last_time = [spec.start_time]

        def step_finished(time: float, recorder: Any) -> bool:
            last_time[0] = time
            return True

        inputs = _input_table(spec)
        # FMPy's CVode right-hand side is a ctypes callback: an FMI error raised inside it
        # reaches Python only as an "unraisable" exception; keep it to name the function.
        in_callback: list[FMICallException] = []
        previous_hook = sys.unraisablehook

        def hook(unraisable: Any) -> None:
            if isinstance(unraisable.exc_value, FMICallException):
                in_callback.append(unraisable.exc_value)
            else:
                previous_hook(unraisable)

        sys.unraisablehook = hook
        if self.interface == "CoSimulation" and inputs is not None:
            self._feed_through(inputs)
        try:
            result = simulate_fmu(
                str(self.package.root),
                validate=False,
                start_time=spec.start_time,
                stop_time=spec.stop_time,
                solver="CVode",
                relative_tolerance=spec.relative_tolerance,
                output_interval=spec.output_interval,
                record_events=False,
                fmi_type=self.interface,
                start_values=dict(spec.start_values),
                input=inputs,
                output=list(spec.outputs),
                model_description=self.package.model_description,
                fmu_instance=self._instance,
                step_finished=step_finished,
            )
        except Exception as exc:  # FMPy's FMI errors, and CVode failures as bare Exception
            raise self._simulation_error(exc, in_callback, last_time[0]) from exc
        finally:
            sys.unraisablehook = previous_hook
            self._instance.__dict__.pop("doStep", None)
        return self._raw_result(result, spec)

    def _simulation_error(
        self, exc: Exception, in_callback: list[FMICallException], time: float
    ) -> SimulationError:
        """FMPy's exception as railval's, naming the FMI function (also one that failed
        inside CVode's right-hand side) and the time reached."""
        if isinstance(exc, FMICallException):
            return SimulationError(
                f"FMI call failed with status {exc.status} "
                f"({_STATUS[exc.status] if 0 <= exc.status < 5 else 'illegal'})",
                function=exc.function,
                status=exc.status,
                time=time,
                **self._error_log(),
            )
        if in_callback:
            first = in_callback[0]
            return SimulationError(
                f"FMI call failed with status {first.status} inside the solver ({exc})",
                function=first.function,
                status=first.status,
                time=time,
                **self._error_log(),
            )
        return SimulationError(
            f"simulation failed: {exc}", function="simulate_fmu", time=time, **self._error_log()
        )

    def _raw_result(self, result: Any, spec: RunSpec) -> RawResult:
        """FMPy's result on the uniform output grid, with an early end noted."""
        time = np.asarray(result["time"], dtype=float)
        # FMPy adds communication points at input discontinuities and discrete input
        # changes between output points: keep the uniform output grid only
        k = np.round((time - spec.start_time) / spec.output_interval)
        on_grid = np.isclose(
            time,
            spec.start_time + k * spec.output_interval,
            rtol=0,
            atol=1e-9 * max(1.0, abs(spec.stop_time)),
        ) | (time == spec.stop_time)
        result, time = result[on_grid], time[on_grid]
        end = float(time[-1]) if time.size else spec.start_time
        early = end < spec.stop_time - 1e-9 * max(1.0, abs(spec.stop_time))
        return RawResult(
            time=time,
            values={name: np.asarray(result[name], dtype=float) for name in spec.outputs},
            # FMPy ends the run without an error when the FMU asks to terminate
            terminated_at=end if early else None,
            terminated_by="simulate_fmu (FMU asked to terminate)" if early else None,
            log=self.messages.take(),
        )

    def _feed_through(self, inputs: np.ndarray) -> None:
        """Set the inputs of each new communication point right after ``doStep``, before
        FMPy records the outputs there, so a direct-feedthrough output sees its own
        input instead of the previous step's (FMPy itself records them stale)."""
        fmu = self._instance
        feed = Input(fmu=fmu, modelDescription=self.package.model_description, signals=inputs)
        do_step = type(fmu).doStep

        def step_then_set_inputs(
            currentCommunicationPoint: float, communicationStepSize: float, **kw: Any
        ) -> Any:
            result = do_step(fmu, currentCommunicationPoint, communicationStepSize, **kw)
            feed.apply(currentCommunicationPoint + communicationStepSize, after_event=True)
            return result

        fmu.doStep = step_then_set_inputs

    def close(self) -> None:
        if self._instance is not None:
            try:
                binding.free_instance(self._instance)
                self._instance.freeLibrary()
            except Exception:
                log.warning("freeing the FMU instance failed", exc_info=True)
            self._instance = None


def _input_table(spec: RunSpec) -> np.ndarray | None:
    """The inputs as FMPy takes them: a structured array with a ``time`` field."""
    if spec.input_time is None or not spec.input_values:
        return None
    dtype = [("time", np.float64)] + [(n, np.float64) for n in spec.input_values]
    inputs = np.empty(len(spec.input_time), dtype=dtype)
    inputs["time"] = spec.input_time
    for name, values in spec.input_values.items():
        inputs[name] = values
    return inputs
