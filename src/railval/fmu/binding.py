"""Loading an FMU's binary: bind only the C functions the chosen interface needs.

FMPy's instance classes look up every function of an interface's class when they load
the library and fail on the first one missing (``undefined symbol: fmi2GetFMUstate``).
Real exporters leave out what they do not support: a Co-Simulation-only FMU exports no
Model Exchange function, few export the FMU-state or directional-derivative functions
unless their ``modelDescription.xml`` declares the capability. railval binds what the
library has, then checks the library against what the run will call:

* **needed** (:func:`needed_functions`): the functions railval's engines call for this
  FMI version, interface and the variable types the FMU declares. One missing is an
  :class:`~railval.errors.FmuError` that names it (CLI exit 2), before anything runs.
* **declared**: optional functions whose capability flag the model description sets
  (``canGetAndSetFMUstate``, ``providesDirectionalDerivative``, ...). One missing is a
  warning of ``railval fmu check``; railval does not call them.

A function left unbound raises :class:`~railval.errors.FmuError` naming it if it is
ever called.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from ctypes import byref
from typing import Any

from fmpy import fmi1, fmi2, fmi3

from railval.errors import FmuError
from railval.fmu.description import Interface
from railval.fmu.package import FmuPackage

log = logging.getLogger(__name__)

# type name in modelDescription.xml -> the get/set suffix of its FMI functions
_FMI2_TYPE_FUNCTIONS = {  # FMI 1.0 and 2.0
    "Real": "Real",
    "Integer": "Integer",
    "Enumeration": "Integer",
    "Boolean": "Boolean",
    "String": "String",
}
_FMI3_TYPE_FUNCTIONS = {
    name: name
    for name in (
        "Float32",
        "Float64",
        "Int8",
        "UInt8",
        "Int16",
        "UInt16",
        "Int32",
        "UInt32",
        "Int64",
        "UInt64",
        "Boolean",
        "String",
        "Binary",
    )
} | {"Enumeration": "Int64"}

_NEEDED = {
    ("2", "common"): (
        "fmi2Instantiate",
        "fmi2FreeInstance",
        "fmi2SetupExperiment",
        "fmi2EnterInitializationMode",
        "fmi2ExitInitializationMode",
        "fmi2Terminate",
        "fmi2GetReal",
        "fmi2SetReal",
    ),
    ("2", "ModelExchange"): (
        "fmi2SetTime",
        "fmi2SetContinuousStates",
        "fmi2GetContinuousStates",
        "fmi2GetDerivatives",
        "fmi2EnterEventMode",
        "fmi2NewDiscreteStates",
        "fmi2EnterContinuousTimeMode",
        "fmi2CompletedIntegratorStep",
    ),
    ("2", "CoSimulation"): ("fmi2DoStep",),
    ("3", "common"): (
        "fmi3FreeInstance",
        "fmi3EnterInitializationMode",
        "fmi3ExitInitializationMode",
        "fmi3Terminate",
    ),
    ("3", "ModelExchange"): (
        "fmi3InstantiateModelExchange",
        "fmi3SetTime",
        "fmi3SetContinuousStates",
        "fmi3GetContinuousStates",
        "fmi3GetContinuousStateDerivatives",
        "fmi3EnterEventMode",
        "fmi3UpdateDiscreteStates",
        "fmi3EnterContinuousTimeMode",
        "fmi3CompletedIntegratorStep",
    ),
    ("3", "CoSimulation"): ("fmi3InstantiateCoSimulation", "fmi3DoStep"),
}

# capability flag -> the optional functions it promises
_DECLARED = {
    "2": {
        "canGetAndSetFMUstate": ("fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate"),
        "canSerializeFMUstate": (
            "fmi2SerializedFMUstateSize",
            "fmi2SerializeFMUstate",
            "fmi2DeSerializeFMUstate",
        ),
        "providesDirectionalDerivative": ("fmi2GetDirectionalDerivative",),
        "canInterpolateInputs": ("fmi2SetRealInputDerivatives",),
        "maxOutputDerivativeOrder": ("fmi2GetRealOutputDerivatives",),
    },
    "3": {
        "canGetAndSetFMUstate": ("fmi3GetFMUState", "fmi3SetFMUState", "fmi3FreeFMUState"),
        "canSerializeFMUstate": (
            "fmi3SerializedFMUStateSize",
            "fmi3SerializeFMUState",
            "fmi3DeserializeFMUState",
        ),
        "providesDirectionalDerivative": ("fmi3GetDirectionalDerivative",),
        "providesAdjointDerivatives": ("fmi3GetAdjointDerivative",),
    },
}

RESET = {"1": "fmi1ResetSlave", "2": "fmi2Reset", "3": "fmi3Reset"}


def _major(fmi_version: str) -> str:
    return fmi_version.split(".")[0]


def needed_functions(package: FmuPackage, interface: Interface) -> tuple[str, ...]:
    """The C functions railval calls to run ``package`` with ``interface``."""
    md = package.model_description
    major = _major(md.fmiVersion)
    names = [*_NEEDED[(major, "common")], *_NEEDED[(major, interface)]]
    if interface == "ModelExchange" and int(md.numberOfEventIndicators or 0) > 0:
        names.append(f"fmi{major}GetEventIndicators")
    suffixes = _FMI2_TYPE_FUNCTIONS if major == "2" else _FMI3_TYPE_FUNCTIONS
    for variable in md.modelVariables:
        suffix = suffixes.get(variable.type)
        if suffix is None or suffix in ("String", "Binary"):  # never set or read by railval
            continue
        if variable.causality in ("input", "output", "parameter") or variable.start is not None:
            names += [f"fmi{major}Get{suffix}", f"fmi{major}Set{suffix}"]
    return tuple(dict.fromkeys(names))


def declared_functions(package: FmuPackage, interface: Interface) -> dict[str, tuple[str, ...]]:
    """Optional functions the model description promises for ``interface``, by flag."""
    md = package.model_description
    part = md.modelExchange if interface == "ModelExchange" else md.coSimulation
    declared: dict[str, tuple[str, ...]] = {}
    for flag, functions in _DECLARED.get(_major(md.fmiVersion), {}).items():
        if getattr(part, flag, False):
            declared[flag] = functions
    return declared


class _Unbound:
    """Stands in for a function the library does not export."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.argnames: list[str] = []
        self.argtypes: list[Any] = []
        self.restype: Any = None

    def __call__(self, *args: Any) -> Any:
        raise FmuError(f"the FMU's binary does not export {self.name}, which this run needs")


class _Library:
    """The loaded library as FMPy's loader sees it: missing symbols become :class:`_Unbound`."""

    def __init__(self, dll: Any, missing: list[str]) -> None:
        self._dll = dll
        self._missing = missing

    def __getattr__(self, name: str) -> Any:
        try:
            return getattr(self._dll, name)
        except AttributeError:
            self._missing.append(name)
            return _Unbound(name)


def _tolerant(base: type) -> type:
    """A subclass of FMPy's instance class ``base`` that binds what the library has."""

    def _loadFunctions(self: Any) -> None:
        self.missing_functions = []
        dll = self.dll
        self.dll = _Library(dll, self.missing_functions)
        try:
            base._loadFunctions(self)  # type: ignore[attr-defined]
        finally:
            self.dll = dll

    return type(base.__name__, (base,), {"_loadFunctions": _loadFunctions})


_CLASSES = {
    ("2", "ModelExchange"): _tolerant(fmi2.FMU2Model),
    ("2", "CoSimulation"): _tolerant(fmi2.FMU2Slave),
    ("3", "ModelExchange"): _tolerant(fmi3.FMU3Model),
    ("3", "CoSimulation"): _tolerant(fmi3.FMU3Slave),
}


def load_library(package: FmuPackage, interface: Interface) -> Any:
    """Load the binary for ``interface`` and bind its functions (no instance yet).

    Raises
    ------
    FmuError
        The library does not load, or lacks a function the run needs (all named).
    """
    md = package.model_description
    major = _major(md.fmiVersion)
    part = md.modelExchange if interface == "ModelExchange" else md.coSimulation
    if major == "1":  # FMPy's own classes: they bind every FMI 1.0 function or fail
        cls = fmi1.FMU1Model if interface == "ModelExchange" else fmi1.FMU1Slave
        try:
            return cls(
                guid=md.guid,
                modelIdentifier=part.modelIdentifier,
                unzipDirectory=str(package.root),
                instanceName=part.modelIdentifier,
            )
        except Exception as exc:  # a missing symbol or a library that does not load
            raise FmuError(f"the FMI 1.0 binary does not load: {exc}", path=package.path) from exc
    if (major, interface) not in _CLASSES:
        raise FmuError(
            f"FMI {md.fmiVersion} {interface} is not supported by this engine", path=package.path
        )
    # FMPy finds the binary for this platform itself; the Wine bridge is named to it
    bridged = package.windows_dll(interface) is not None
    with package.library(interface) as library:
        try:
            fmu = _CLASSES[(major, interface)](
                guid=md.guid,
                modelIdentifier=part.modelIdentifier,
                unzipDirectory=str(package.root),
                instanceName=part.modelIdentifier,
                libraryPath=str(library) if bridged else None,
            )
        except Exception as exc:  # FMPy raises a bare Exception when the library fails to load
            raise FmuError(f"the binary does not load: {exc}", path=package.path) from exc
    fmu.missing_functions += package.missing_exports(interface)
    absent = [n for n in needed_functions(package, interface) if n in fmu.missing_functions]
    if absent:
        fmu.freeLibrary()
        raise FmuError(
            f"the binary for {interface} lacks functions that railval must call",
            path=package.path,
            problems=[f"{name} is not exported" for name in absent],
        )
    log.debug("%s: functions not exported: %s", package.path, fmu.missing_functions)
    return fmu


def _callbacks(module: Any, prefix: str, logger: Callable[..., None] | None) -> Any:
    """FMI 1.0 / 2.0 callback functions with ``logger`` (``None`` without one); FMPy's proxy
    formats the variadic C logger's message."""
    if logger is None:
        return None
    callbacks = getattr(module, f"{prefix}CallbackFunctions")()
    callbacks.logger = getattr(module, f"{prefix}CallbackLoggerTYPE")(logger)
    callbacks.allocateMemory = getattr(module, f"{prefix}CallbackAllocateMemoryTYPE")(module.calloc)
    callbacks.freeMemory = getattr(module, f"{prefix}CallbackFreeMemoryTYPE")(module.free)
    from fmpy.logging import addLoggerProxy

    addLoggerProxy(byref(callbacks))
    return callbacks


def instantiate(fmu: Any, interface: Interface, logger: Callable[..., None] | None) -> None:
    """Create (or re-create) the instance of a loaded library ``fmu``; raises FMPy's error."""
    if isinstance(fmu, fmi1._FMU1):
        fmu.instantiate(functions=_callbacks(fmi1, "fmi1", logger))  # stepFinished: NULL
    elif isinstance(fmu, fmi2._FMU2):
        fmu.instantiate(callbacks=_callbacks(fmi2, "fmi2", logger))
    else:
        fmu.instantiate(logMessage=logger)
        return
    if not fmu.component:  # FMPy's FMI 1/2 checks compare a pointer with None
        raise RuntimeError("the FMU's instantiate function returned NULL")


def free_instance(fmu: Any) -> None:
    """Free the instance but keep the library loaded (FMPy's ``freeInstance`` unloads it)."""
    if fmu.component:
        if isinstance(fmu, fmi2._FMU2):
            fmu.fmi2FreeInstance(fmu.component)
        elif isinstance(fmu, fmi1.FMU1Slave):
            fmu.fmi1FreeSlaveInstance(fmu.component)
        elif isinstance(fmu, fmi1.FMU1Model):
            fmu.fmi1FreeModelInstance(fmu.component)
        else:
            fmu.fmi3FreeInstance(fmu.component)
    fmu.component = None


def exports(fmu: Any, name: str) -> bool:
    """True when the loaded library exports ``name`` (FMI 1.0: FMPy binds every function
    of the interface or refuses to load, so only the interface's own functions count)."""
    if hasattr(fmu, "missing_functions"):
        return name not in fmu.missing_functions
    return name in getattr(fmu, "_functions", {})
