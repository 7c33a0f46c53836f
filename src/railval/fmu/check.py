"""``railval fmu check``: every problem of an FMU, collected at once.

FMPy's ``validate_fmu`` checks the model description against the FMI schema and
structure rules but never loads the binary. railval adds, for each interface the FMU
offers, the checks that predict ``railval fmu simulate``: the binary exists for this
platform, exports the functions the run calls, instantiates, and completes a short
smoke run with the engine ``auto`` would choose; then the reset self-test (run, reset,
run again: identical?, with every continuous input moving) tells whether
``reuse="reset"`` would be used.

Problems are what makes ``simulate`` fail; warnings are what it does differently from
what a user may expect (outputs it skips, an FMU that ends its run early, a reset that
does not restore the state, FMPy validation findings that a run tolerates), never a
reason for exit 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy.validation import validate_fmu

from railval.errors import FmuError, RailvalError
from railval.fmu import binding
from railval.fmu.description import FmuDescription
from railval.fmu.engine import RunSpec
from railval.fmu.package import FmuPackage
from railval.fmu.runner import Fmu

SMOKE_DURATION = 1.0  # [s] longest smoke run
SMOKE_SAMPLES = 100  # output samples of a smoke run at most


@dataclass(frozen=True)
class CheckReport:
    """Result of :func:`check_fmu`.

    Attributes
    ----------
    path
        The FMU checked.
    problems
        Every problem found, each prefixed with what it concerns.
    passed
        Checks that passed, for the report.
    description
        The FMU's declarations when they could be read.
    warnings
        What a run does differently from what a user may expect; not problems.
    """

    path: Path
    problems: tuple[str, ...]
    passed: tuple[str, ...]
    description: FmuDescription | None
    warnings: tuple[str, ...] = ()

    @property
    def tool_dependency(self) -> str:
        """Whether the FMU runs on its own, with the assessor's options where not:
        needs its authoring tool (needsExecutionTool), licence-bound (its instantiation
        log names a licence), stand-alone (it instantiated and ran without either), or
        unknown (it could not be instantiated here for another reason)."""
        everything = " ".join((*self.problems, *self.warnings, *self.passed))
        if "needsExecutionTool" in everything:
            return (
                "needs its authoring tool (needsExecutionTool): run it where the tool (and "
                "its licence) is installed, with --allow-execution-tool, or ask the supplier "
                "for a stand-alone export"
            )
        if "licence-bound" in everything:
            return (
                "licence-bound (its log names a licence): run it where that licence is "
                "available, or ask the supplier for an export without a licence check"
            )
        if any(line.endswith("binary loads and instantiates") for line in self.passed):
            return "stand-alone (it instantiated here without its tool or a licence)"
        return "unknown (it did not instantiate here; see the problems)"

    @property
    def ok(self) -> bool:
        """True when no problem was found."""
        return not self.problems


def smoke_spec(
    description: FmuDescription, outputs: tuple[str, ...], *, moving: bool = False
) -> RunSpec:
    """A short run from the default experiment: at most 1 s and 100 output samples; with
    ``moving``, every continuous real input follows a sine of its own (see
    :func:`moving_inputs`), else the inputs keep their start values."""
    experiment = description.default_experiment
    start = experiment.get("startTime", 0.0)
    duration = min(experiment.get("stopTime", start + SMOKE_DURATION) - start, SMOKE_DURATION)
    duration = duration if duration > 0 else SMOKE_DURATION
    interval = experiment.get("stepSize", duration / SMOKE_SAMPLES)
    steps = max(1, min(SMOKE_SAMPLES, round(duration / interval)))
    stop = start + steps * interval
    time, values = moving_inputs(description, start, stop) if moving else (None, {})
    return RunSpec(
        start_time=start,
        stop_time=stop,
        output_interval=interval,
        outputs=outputs,
        input_time=time,
        input_values=values,
    )


REAL_TYPES = ("Real", "Float64", "Float32")


def moving_inputs(
    description: FmuDescription, start: float, stop: float
) -> tuple[np.ndarray | None, dict[str, np.ndarray]]:
    """Inputs for the reset self-test that move, so that a reset which keeps a state that
    only the inputs drive is found: input k (of the continuous scalar real inputs, in
    declaration order) is ``s + a sin(2 pi (1 + 0.37 k) (t - start) / T + 0.5 k)`` over
    the run's length T, with ``a`` a tenth of its start value ``s`` (5 % of its declared
    range where the start is 0, else 1e-3), kept within its declared min and max."""
    names = [
        v
        for v in description.variables
        if v.causality == "input"
        and v.variability == "continuous"
        and v.type in REAL_TYPES
        and not v.dimensions
    ]
    if not names:
        return None, {}
    time = np.linspace(start, stop, 201)
    phase = (time - start) / (stop - start)
    values = {}
    for k, v in enumerate(names):
        try:
            base = float(v.start) if v.start is not None else 0.0
        except (TypeError, ValueError):
            base = 0.0
        base = base if math.isfinite(base) else 0.0
        low = v.minimum if v.minimum is not None else -math.inf
        high = v.maximum if v.maximum is not None else math.inf
        if base != 0.0:
            amplitude = 0.1 * abs(base)
        elif math.isfinite(high - low) and high > low:
            amplitude = 0.05 * (high - low)
        else:
            amplitude = 1e-3
        signal = base + amplitude * np.sin(2 * np.pi * (1 + 0.37 * k) * phase + 0.5 * k)
        values[v.name] = np.clip(signal, low, high)
    return time, values


def check_fmu(
    path: str | Path, *, allow_execution_tool: bool = False, validate: bool = True
) -> CheckReport:
    """Check an FMU: model description, binary, instantiation, a smoke run, reset.

    Parameters
    ----------
    path
        A ``.fmu`` file or an unpacked FMU folder.
    allow_execution_tool, validate
        As for :class:`railval.fmu.Fmu`: what a run would be allowed; with them,
        ``needsExecutionTool`` and schema errors are warnings instead of problems.

    Raises
    ------
    FmuError
        Only when ``path`` does not exist; everything else is reported as a problem.

    Long by reason: the checks run and are reported in one order (description, each
    interface, tool dependency), each adding to the report's three lists.
    """
    path = Path(path)
    if not path.exists():
        raise FmuError("no such file or folder", path=path)
    problems: list[str] = []
    passed: list[str] = []
    warnings: list[str] = []
    try:
        package = FmuPackage(path, validate=validate)
    except FmuError as exc:
        problems.extend([exc.message, *exc.problems])
        return CheckReport(path, tuple(dict.fromkeys(problems)), tuple(passed), None)
    with package:
        description = package.description
        if validate:
            # the package above read the description as a run does (FMI schema and FMPy's
            # parser): what FMPy's validation finds beyond that (variable names, the
            # ModelStructure's lists, backslashes in paths) its simulation and railval's
            # run tolerate, so it is a warning; check then predicts simulate
            try:
                findings = [str(p) for p in validate_fmu(str(path))]
            except Exception as exc:  # validate_fmu raises on unreadable archives
                problems.append(f"modelDescription.xml: cannot read the FMU: {exc}")
                findings = []
            warnings.extend(
                f"modelDescription.xml: {p} (FMPy's validation; a run tolerates it, as "
                "FMPy's own simulation does)"
                for p in findings
            )
            if not findings and not problems:
                passed.append("modelDescription.xml is valid (FMPy validation)")
        warnings.extend(package.warnings)
        if not description.interfaces:
            try:
                package.choose_interface(None)
            except FmuError as exc:
                problems.append(exc.message)
        for interface in description.interfaces:
            reasons = package.runnable_problems(
                interface, allow_execution_tool=allow_execution_tool
            )
            problems.extend(f"{interface}: {r}" for r in reasons)
            if reasons:
                continue
            if package.windows_dll(interface) is None:
                passed.append(f"{interface}: binary present for this platform")
            else:
                try:
                    route = package.route(interface)
                except FmuError as exc:
                    problems.append(f"{interface}: {exc.message}")
                    problems.extend(f"{interface}: {p}" for p in exc.problems)
                    continue
                passed.append(f"{interface}: no binary for this platform: its {route}")
                warnings.extend(f"{interface}: {w}" for w in package.bridge_warnings(interface))
            _check_interface(
                package,
                interface,
                problems,
                passed,
                warnings,
                allow_execution_tool=allow_execution_tool,
                validate=validate,
            )
    return CheckReport(
        path, tuple(problems), tuple(passed), description, tuple(dict.fromkeys(warnings))
    )


def _fmpy_runs_it(
    package: FmuPackage, interface: str, allow_execution_tool: bool, validate: bool
) -> str | None:
    """The smoke run again with engine fmpy: what it did where it completes, else None."""
    try:
        with Fmu(
            package.root,
            interface=interface,  # type: ignore[arg-type]
            engine="fmpy",
            allow_execution_tool=allow_execution_tool,
            validate=validate,
        ) as fmu:
            spec = smoke_spec(fmu.description, tuple(fmu.description.names("output")))
            result = fmu.simulate(
                start_time=spec.start_time,
                stop_time=spec.stop_time,
                output_interval=spec.output_interval,
                strict=False,
            )
    except (RailvalError, OSError):
        return None
    return f"a {spec.stop_time - spec.start_time:g} s smoke run, {len(result.signals)} samples"


def _check_interface(
    package: FmuPackage,
    interface: str,
    problems: list[str],
    passed: list[str],
    warnings: list[str],
    *,
    allow_execution_tool: bool,
    validate: bool,
) -> None:
    """The self-tests of one interface, in order: declared functions exported,
    instantiation, a smoke run (and engine fmpy where native fails), reset with moving
    inputs.

    Long by reason: the tests share one open Fmu and report under the interface."""
    smoke_engine = ""
    try:
        with Fmu(
            package.root,
            interface=interface,  # type: ignore[arg-type]
            allow_execution_tool=allow_execution_tool,
            validate=validate,
        ) as fmu:
            fmu.instantiate()
            passed.append(f"{interface}: binary loads and instantiates")
            library = fmu._engine.loaded()
            for flag, functions in binding.declared_functions(package, interface).items():  # type: ignore[arg-type]
                absent = [f for f in functions if not binding.exports(library, f)]
                if absent:
                    warnings.append(
                        f"{interface}: declares {flag} but does not export {', '.join(absent)} "
                        "(railval does not call them)"
                    )
            warnings.extend(f"{interface}: {w}" for w in fmu.warnings if w not in package.warnings)
            if fmu.engine_reason != "native supports this FMU":
                warnings.append(f"{interface}: engine auto uses {fmu.engine} ({fmu.engine_reason})")
            outputs = tuple(fmu.description.names("output"))
            spec = smoke_spec(fmu.description, outputs)
            smoke_engine = fmu.engine
            result = fmu.simulate(
                start_time=spec.start_time,
                stop_time=spec.stop_time,
                output_interval=spec.output_interval,
                strict=False,
            )
            passed.append(
                f"{interface}: a {spec.stop_time - spec.start_time:g} s smoke run completes "
                f"(engine {fmu.engine}, {len(result.signals)} samples)"
            )
            warnings.extend(f"{interface}: {w}" for w in result.warnings if w not in fmu.warnings)
            if result.terminated_at is None:
                numeric = tuple(n for n in outputs if fmu.variables[n].is_numeric)
                spec = smoke_spec(fmu.description, numeric, moving=True)
                moved = (
                    f" with its {len(spec.input_values)} continuous input(s) moving"
                    if spec.input_values
                    else ""
                )
                reset = fmu.check_reset(spec)
                if reset.identical:
                    passed.append(f"{interface}: {reset.detail}{moved} (reuse='reset' possible)")
                else:
                    warnings.append(
                        f"{interface}: {reset.detail}; railval gives every run a fresh "
                        "instance (the default), never reset()"
                    )
    except RailvalError as exc:
        problems.append(f"{interface}: {exc}")
        if smoke_engine == "native":
            route = _fmpy_runs_it(package, interface, allow_execution_tool, validate)
            if route is not None:
                problems.append(
                    f"{interface}: engine native fails where engine fmpy runs it ({route}): "
                    'use --engine fmpy (engine = "fmpy" in case.toml)'
                )
    except OSError as exc:
        problems.append(f"{interface}: the binary does not load: {exc}")
