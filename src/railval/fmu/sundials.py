"""ctypes bindings of the SUNDIALS 7 functions railval's native engine calls.

The libraries are those bundled with FMPy (``fmpy.sundials.libraries``), so railval
needs no SUNDIALS installation of its own. FMPy binds only part of the API; these are
railval's own prototypes, after the SUNDIALS 7 headers (``sunindextype`` is 64-bit and
``SUNComm`` an ``int`` in FMPy's build without MPI).
"""

from __future__ import annotations

import ctypes
from ctypes import CFUNCTYPE, POINTER, c_char_p, c_double, c_int, c_int64, c_long, c_void_p
from typing import Any

from fmpy.sundials import libraries

CV_BDF = 2
CV_NORMAL = 1
CV_SUCCESS = 0
CV_TSTOP_RETURN = 1
CV_ROOT_RETURN = 2

RhsFn = CFUNCTYPE(c_int, c_double, c_void_p, c_void_p, c_void_p)
RootFn = CFUNCTYPE(c_int, c_double, c_void_p, c_void_p, c_void_p)
ErrHandlerFn = CFUNCTYPE(None, c_int, c_char_p, c_char_p, c_char_p, c_int, c_void_p, c_void_p)


def _bind(lib: Any, name: str, restype: Any, *argtypes: Any) -> Any:
    # lib[name] is a fresh function object: FMPy's own (lib.name) keep their prototypes
    function = lib[name]
    function.restype = restype
    function.argtypes = list(argtypes)
    return function


_core = libraries.sundials_core
_cvode = libraries.sundials_cvode

SUNContext_Create = _bind(_core, "SUNContext_Create", c_int, c_int, POINTER(c_void_p))
SUNContext_Free = _bind(_core, "SUNContext_Free", c_int, POINTER(c_void_p))
SUNContext_ClearErrHandlers = _bind(_core, "SUNContext_ClearErrHandlers", c_int, c_void_p)
SUNContext_PushErrHandler = _bind(
    _core, "SUNContext_PushErrHandler", c_int, c_void_p, ErrHandlerFn, c_void_p
)
N_VNew_Serial = _bind(libraries.sundials_nvecserial, "N_VNew_Serial", c_void_p, c_int64, c_void_p)
N_VGetArrayPointer = _bind(_core, "N_VGetArrayPointer", POINTER(c_double), c_void_p)
N_VDestroy = _bind(_core, "N_VDestroy", None, c_void_p)
SUNDenseMatrix = _bind(
    libraries.sundials_sunmatrixdense, "SUNDenseMatrix", c_void_p, c_int64, c_int64, c_void_p
)
SUNMatDestroy = _bind(_core, "SUNMatDestroy", None, c_void_p)
SUNLinSol_Dense = _bind(
    libraries.sundials_sunlinsoldense, "SUNLinSol_Dense", c_void_p, c_void_p, c_void_p, c_void_p
)
SUNLinSolFree = _bind(_core, "SUNLinSolFree", c_int, c_void_p)

CVodeCreate = _bind(_cvode, "CVodeCreate", c_void_p, c_int, c_void_p)
CVodeInit = _bind(_cvode, "CVodeInit", c_int, c_void_p, c_void_p, c_double, c_void_p)
CVodeReInit = _bind(_cvode, "CVodeReInit", c_int, c_void_p, c_double, c_void_p)
CVodeSStolerances = _bind(_cvode, "CVodeSStolerances", c_int, c_void_p, c_double, c_double)
CVodeSetUserData = _bind(_cvode, "CVodeSetUserData", c_int, c_void_p, c_void_p)
CVodeSetLinearSolver = _bind(_cvode, "CVodeSetLinearSolver", c_int, c_void_p, c_void_p, c_void_p)
CVodeSetMaxStep = _bind(_cvode, "CVodeSetMaxStep", c_int, c_void_p, c_double)
CVodeSetMaxNumSteps = _bind(_cvode, "CVodeSetMaxNumSteps", c_int, c_void_p, c_long)
CVodeSetStopTime = _bind(_cvode, "CVodeSetStopTime", c_int, c_void_p, c_double)
CVodeRootInit = _bind(_cvode, "CVodeRootInit", c_int, c_void_p, c_int, c_void_p)
CVodeSetNoInactiveRootWarn = _bind(_cvode, "CVodeSetNoInactiveRootWarn", c_int, c_void_p)
CVodeGetRootInfo = _bind(_cvode, "CVodeGetRootInfo", c_int, c_void_p, POINTER(c_int))
CVodeFree = _bind(_cvode, "CVodeFree", None, POINTER(c_void_p))
CVode = _bind(_cvode, "CVode", c_int, c_void_p, c_double, c_void_p, POINTER(c_double), c_int)


def address(function: Any) -> int:
    """Address of a ctypes function."""
    value = ctypes.cast(function, c_void_p).value
    assert value is not None
    return value


# a solver setting and the statistics (docs/fmu-runner.md)
CVodeSetDeltaGammaMaxLSetup = _bind(
    _cvode, "CVodeSetDeltaGammaMaxLSetup", c_int, c_void_p, c_double
)
_STATISTICS = (
    "CVodeGetNumSteps",
    "CVodeGetNumRhsEvals",
    "CVodeGetNumLinRhsEvals",
    "CVodeGetNumJacEvals",
    "CVodeGetNumLinSolvSetups",
    "CVodeGetNumErrTestFails",
    "CVodeGetNumNonlinSolvConvFails",
)
_STAT_FUNCTIONS = {
    name: _bind(_cvode, name, c_int, c_void_p, POINTER(c_long)) for name in _STATISTICS
}


def statistics(mem: Any) -> dict[str, int]:
    """CVode's counters for the solver memory ``mem`` (steps, right-hand sides, ...)."""
    counts = {}
    for name, function in _STAT_FUNCTIONS.items():
        value = c_long(0)
        function(mem, ctypes.byref(value))
        counts[name.removeprefix("CVodeGetNum")] = int(value.value)
    return counts


SUNDenseMatrix_Data = _bind(
    libraries.sundials_sunmatrixdense, "SUNDenseMatrix_Data", POINTER(c_double), c_void_p
)


def address_of_dense_data(matrix: Any) -> int | None:
    """Address of a dense SUNMatrix's column-major data."""
    return ctypes.cast(SUNDenseMatrix_Data(matrix), c_void_p).value
