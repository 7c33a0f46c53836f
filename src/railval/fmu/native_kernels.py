"""Compiled (numba) kernels of the native engine.

The kernels call the FMU's C functions, SUNDIALS' ``N_VGetArrayPointer`` and ``CVode``
through addresses read at run time from a shared buffer (an LLVM ``inttoptr`` call, see
:func:`_caller`), so the compiled code does not depend on where a library was loaded and
is cached on disk by numba (``cache=True``): it compiles once per machine.

Integer and pointer arguments are passed as 64-bit integers; every 64-bit platform
passes pointers, ``int`` and ``bool`` arguments in 64-bit registers, and the callee reads
the low bits. FMI status codes come back as 32-bit ``int``.

Shared buffer (``float64`` array; the first ``HEADER`` slots are read as ``int64``)::

    header | input times [ns] | input values [ns x nu] | (cubic: slopes [ns x nu])
           | interpolated inputs [nu]
"""

from __future__ import annotations

import ctypes
from ctypes import c_void_p
from typing import Any, NamedTuple

import numpy as np
from llvmlite import ir
from numba import carray, cfunc, njit, types
from numba.core.extending import intrinsic

from railval.fmu import sundials

# header slots (int64)
(H_COMP, H_NX, H_NU, H_NS, H_VR, H_BUF, H_CURSOR, H_LO, H_HI, H_ERR_FUNC, H_ERR_STATUS, H_NZ) = (
    range(12)
)
F_ERR_TIME = 12  # float64 slot: time of the failure
H_FMI3 = 13  # 1 for FMI 3.0
H_ND = 14  # the last H_ND of the H_NU inputs are discrete: held (zero-order hold)
H_CUBIC = 15  # 1: continuous inputs as cubic Hermite through the samples (slopes given)
H_FN = 16  # function addresses start here
(
    FN_SET_TIME,
    FN_SET_REALS,
    FN_GET_REALS,
    FN_SET_STATES,
    FN_GET_DERIVATIVES,
    FN_GET_INDICATORS,
    FN_COMPLETED,
    FN_DO_STEP,
    FN_VGET,
    FN_CVODE,
) = range(10)
N_FN = 10
HEADER = H_FN + N_FN

# failing function codes stored in H_ERR_FUNC
(
    ERR_NONE,
    ERR_SET_TIME,
    ERR_SET_INPUTS,
    ERR_SET_STATES,
    ERR_GET_DERIVATIVES,
    ERR_EVENT_INDICATORS,
    ERR_NON_FINITE_DERIVATIVE,
    ERR_COMPLETED,
    ERR_GET_OUTPUTS,
    ERR_DO_STEP,
) = range(10)

STEP_EVENT = 3  # me_loop result: completedIntegratorStep asked for event mode
TERMINATE = 4  # the FMU asked to terminate
FAILED = -100  # cs_loop result: an FMI call failed (see H_ERR_*)

FUNCTION_NAMES = {
    2: {
        ERR_SET_TIME: "fmi2SetTime",
        ERR_SET_INPUTS: "fmi2SetReal",
        ERR_SET_STATES: "fmi2SetContinuousStates",
        ERR_GET_DERIVATIVES: "fmi2GetDerivatives",
        ERR_EVENT_INDICATORS: "fmi2GetEventIndicators",
        ERR_NON_FINITE_DERIVATIVE: "fmi2GetDerivatives (non-finite derivative)",
        ERR_COMPLETED: "fmi2CompletedIntegratorStep",
        ERR_GET_OUTPUTS: "fmi2GetReal",
        ERR_DO_STEP: "fmi2DoStep",
    },
    3: {
        ERR_SET_TIME: "fmi3SetTime",
        ERR_SET_INPUTS: "fmi3SetFloat64",
        ERR_SET_STATES: "fmi3SetContinuousStates",
        ERR_GET_DERIVATIVES: "fmi3GetContinuousStateDerivatives",
        ERR_EVENT_INDICATORS: "fmi3GetEventIndicators",
        ERR_NON_FINITE_DERIVATIVE: "fmi3GetContinuousStateDerivatives (non-finite derivative)",
        ERR_COMPLETED: "fmi3CompletedIntegratorStep",
        ERR_GET_OUTPUTS: "fmi3GetFloat64",
        ERR_DO_STEP: "fmi3DoStep",
    },
}


def buffer_layout(n_samples: int, n_inputs: int, cubic: bool = False) -> tuple[int, int, int, int]:
    """Offsets of input times, values and scratch, and the buffer length; with
    ``cubic`` the inputs' slopes at the samples follow the values (``values + n_samples
    * n_inputs``)."""
    times = HEADER
    values = times + n_samples
    scratch = values + n_samples * n_inputs * (2 if cubic else 1)
    return times, values, scratch, scratch + max(n_inputs, 1)


def function_addresses(fmi3: bool, fmu: Any, interface: str) -> list[int]:
    """Addresses of the functions the kernels call, in FN_* order; 0 for a function the
    interface does not use (a Co-Simulation-only FMU exports no ``SetTime``)."""
    p = "fmi3" if fmi3 else "fmi2"
    names = [
        f"{p}SetTime",
        "fmi3SetFloat64" if fmi3 else "fmi2SetReal",
        "fmi3GetFloat64" if fmi3 else "fmi2GetReal",
        f"{p}SetContinuousStates",
        "fmi3GetContinuousStateDerivatives" if fmi3 else "fmi2GetDerivatives",
        f"{p}GetEventIndicators",
        f"{p}CompletedIntegratorStep",
        f"{p}DoStep",
    ]
    used = {
        "ModelExchange": set(names) - {f"{p}DoStep"},
        "CoSimulation": {names[1], names[2], f"{p}DoStep"},
    }[interface]
    missing = set(getattr(fmu, "missing_functions", ()))
    addresses = [
        ctypes.cast(fmu.dll[name], c_void_p).value or 0
        if name in used and name not in missing
        else 0
        for name in names
    ]
    addresses.append(sundials.address(sundials.N_VGetArrayPointer))
    addresses.append(sundials.address(sundials.CVode))
    return addresses


# -- calling a C function by address ------------------------------------------------


_LLVM = {"z": ir.IntType(64), "d": ir.DoubleType(), "i": ir.IntType(32)}
_NB = {"z": types.int64, "d": types.float64, "i": types.int32}


def _spec(kinds: str, returns: str) -> tuple[Any, Any]:
    """Signature and code generator of ``call(address, *args)`` for C arguments of
    ``kinds`` ('z' 64-bit integer or pointer, 'd' double) returning 'i' (int32) or 'z'."""
    sig = _NB[returns](types.int64, *(_NB[k] for k in kinds))

    def codegen(context: Any, builder: Any, signature: Any, llargs: Any) -> Any:
        fnty = ir.FunctionType(_LLVM[returns], [_LLVM[k] for k in kinds])
        fn = builder.inttoptr(llargs[0], fnty.as_pointer())
        values = [
            context.cast(builder, value, ty, _NB[kind])
            for kind, value, ty in zip(kinds, llargs[1:], signature.args[1:], strict=True)
        ]
        return builder.call(fn, values)

    return sig, codegen


# numba intrinsics need fixed parameter lists: one per C signature used
@intrinsic
def call_z(typingctx, fn, a):  # type: ignore[no-untyped-def]
    return _spec("z", "z")


@intrinsic
def call_zd(typingctx, fn, a, b):  # type: ignore[no-untyped-def]
    return _spec("zd", "i")


@intrinsic
def call_zzz(typingctx, fn, a, b, c):  # type: ignore[no-untyped-def]
    return _spec("zzz", "i")


@intrinsic
def call_zzzz(typingctx, fn, a, b, c, d):  # type: ignore[no-untyped-def]
    return _spec("zzzz", "i")


@intrinsic
def call_zzzzz(typingctx, fn, a, b, c, d, e):  # type: ignore[no-untyped-def]
    return _spec("zzzzz", "i")


@intrinsic
def call_zddz(typingctx, fn, a, b, c, d):  # type: ignore[no-untyped-def]
    return _spec("zddz", "i")


@intrinsic
def call_zdzzz(typingctx, fn, a, b, c, d, e):  # type: ignore[no-untyped-def]
    return _spec("zdzzz", "i")


@intrinsic
def call_zddzzzzz(typingctx, fn, a, b, c, d, e, f, g, h):  # type: ignore[no-untyped-def]
    return _spec("zddzzzzz", "i")


# -- kernels ---------------------------------------------------------------------------


@njit(inline="always", cache=True)
def _fail(h, f, code, status, t):  # type: ignore[no-untyped-def]
    h[H_ERR_FUNC] = code
    h[H_ERR_STATUS] = status
    f[F_ERR_TIME] = t


@njit(inline="always", cache=True)
def _set_reals(h, comp, vr, n, values):  # type: ignore[no-untyped-def]
    fn = h[H_FN + FN_SET_REALS]
    if h[H_FMI3]:
        return call_zzzzz(fn, comp, vr, n, values, n)
    return call_zzzz(fn, comp, vr, n, values)


@njit(inline="always", cache=True)
def _get_reals(h, comp, vr, n, values):  # type: ignore[no-untyped-def]
    fn = h[H_FN + FN_GET_REALS]
    if h[H_FMI3]:
        return call_zzzzz(fn, comp, vr, n, values, n)
    return call_zzzz(fn, comp, vr, n, values)


@njit(inline="always", cache=True)
def _enter_event_requested(h, flags):  # type: ignore[no-untyped-def]
    return (flags[0] & (0xFF if h[H_FMI3] else 0xFFFFFFFF)) != 0


@njit(inline="always", cache=True)
def _terminate_requested(h, flags):  # type: ignore[no-untyped-def]
    return (flags[1] & (0xFF if h[H_FMI3] else 0xFFFFFFFF)) != 0


@njit(inline="always", cache=True)
def _interpolate(h, f, t):  # type: ignore[no-untyped-def]
    """Inputs at time t within the current segment [H_LO, H_HI], linear or (H_CUBIC) cubic
    Hermite with the given slopes; their address."""
    ns = h[H_NS]
    nu = h[H_NU]
    cubic = h[H_CUBIC]
    tb = HEADER
    vb = tb + ns
    ub = vb + ns * nu * (1 + cubic)
    lo = h[H_LO]
    hi = h[H_HI]
    k = min(max(h[H_CURSOR], lo), hi - 1)
    while k < hi - 1 and f[tb + k + 1] <= t:
        k += 1
    while k > lo and f[tb + k] > t:
        k -= 1
    h[H_CURSOR] = k
    t0 = f[tb + k]
    t1 = f[tb + k + 1]
    w0 = 0.0
    if t1 > t0:
        # FMPy's weights, so that Co-Simulation inputs match engine "fmpy" bit for bit
        w0 = min(max((t1 - t) / (t1 - t0), 0.0), 1.0)  # no extrapolation
    w1 = 1.0 - w0
    nc = nu - h[H_ND]
    if cubic:
        # Hermite basis on s = w1 in [0, 1]: values and slopes at both samples (C1)
        mb = vb + ns * nu
        dt = t1 - t0
        s = w1
        s2 = s * s
        s3 = s2 * s
        a0 = 2.0 * s3 - 3.0 * s2 + 1.0
        a1 = 1.0 - a0
        b0 = (s3 - 2.0 * s2 + s) * dt
        b1 = (s3 - s2) * dt
        for j in range(nc):
            f[ub + j] = (
                a0 * f[vb + k * nu + j]
                + a1 * f[vb + (k + 1) * nu + j]
                + b0 * f[mb + k * nu + j]
                + b1 * f[mb + (k + 1) * nu + j]
            )
    else:
        for j in range(nc):
            f[ub + j] = w0 * f[vb + k * nu + j] + w1 * f[vb + (k + 1) * nu + j]
    if nc < nu:
        # discrete inputs: the last sample at or before t (within FMPy's isclose tolerance,
        # so that a communication point a few ulps before a sample takes that sample)
        d = k
        while d < hi and f[tb + d + 1] - t <= 1e-9 * max(abs(t), abs(f[tb + d + 1])):
            d += 1
        for j in range(nc, nu):
            f[ub + j] = f[vb + d * nu + j]
    return h[H_BUF] + 8 * ub


@njit(inline="always", cache=True)
def _set_point(h, f, t, x_address):  # type: ignore[no-untyped-def]
    """Time, inputs interpolated at t, and states; 0 or the failing code."""
    comp = h[H_COMP]
    status = call_zd(h[H_FN + FN_SET_TIME], comp, t)
    if status > 1:
        _fail(h, f, ERR_SET_TIME, status, t)
        return ERR_SET_TIME
    if h[H_NU] > 0:
        u = _interpolate(h, f, t)
        status = _set_reals(h, comp, h[H_VR], h[H_NU], u)
        if status > 1:
            _fail(h, f, ERR_SET_INPUTS, status, t)
            return ERR_SET_INPUTS
    status = call_zzz(h[H_FN + FN_SET_STATES], comp, x_address, h[H_NX])
    if status > 1:
        _fail(h, f, ERR_SET_STATES, status, t)
        return ERR_SET_STATES
    return 0


_SIG = types.intc(types.float64, types.voidptr, types.voidptr, types.voidptr)


@njit(inline="always", cache=True)
def _views(user):  # type: ignore[no-untyped-def]
    h = carray(user, HEADER, dtype=np.int64)
    n = HEADER + h[H_NS] * (1 + h[H_NU] * (1 + h[H_CUBIC])) + max(h[H_NU], 1)
    return h, carray(user, n, dtype=np.float64)


@intrinsic
def _address(typingctx: Any, pointer: Any) -> Any:
    sig = types.int64(types.voidptr)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.ptrtoint(args[0], ir.IntType(64))

    return sig, codegen


@intrinsic
def _pointer_f64(typingctx: Any, address: Any) -> Any:
    sig = types.CPointer(types.float64)(types.int64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.inttoptr(args[0], ir.DoubleType().as_pointer())

    return sig, codegen


@cfunc(_SIG, cache=True)
def rhs(t, y, ydot, user):  # type: ignore[no-untyped-def]
    """CVRhsFn: derivatives of the FMU at time t with inputs interpolated at t."""
    h, f = _views(user)
    vget = h[H_FN + FN_VGET]
    if _set_point(h, f, t, call_z(vget, _address(y))) != 0:
        return -1
    nx = h[H_NX]
    dx = call_z(vget, _address(ydot))
    status = call_zzz(h[H_FN + FN_GET_DERIVATIVES], h[H_COMP], dx, nx)
    if status > 1:
        _fail(h, f, ERR_GET_DERIVATIVES, status, t)
        return -1
    if nx == 0:  # a model without states: CVode integrates one dummy state at rest
        carray(_pointer_f64(dx), 1)[0] = 0.0
        return 0
    values = carray(_pointer_f64(dx), nx)
    for k in range(nx):
        if not np.isfinite(values[k]):
            _fail(h, f, ERR_NON_FINITE_DERIVATIVE, 0, t)
            return -1
    return 0


@cfunc(_SIG, cache=True)
def root(t, y, gout, user):  # type: ignore[no-untyped-def]
    """CVRootFn: the FMU's event indicators at time t."""
    h, f = _views(user)
    if _set_point(h, f, t, call_z(h[H_FN + FN_VGET], _address(y))) != 0:
        return -1
    status = call_zzz(h[H_FN + FN_GET_INDICATORS], h[H_COMP], _address(gout), h[H_NZ])
    if status > 1:
        _fail(h, f, ERR_EVENT_INDICATORS, status, t)
        return -1
    return 0


@njit(cache=True, nogil=True)
def me_loop(buf, mem, y, tret, targets, rows, out, out_vr, flags):  # type: ignore[no-untyped-def]
    """CVode to each target time; record outputs in ``out[rows[j]]`` when rows[j] >= 0.

    Returns (index of the first target not completed, flag): flag 0 when all were
    reached, 2 on a state event (root) before ``targets[j]``, STEP_EVENT or TERMINATE
    after ``targets[j - 1]``, negative on failure.
    """
    h = buf[:HEADER].view(np.int64)
    comp = h[H_COMP]
    nvar = out_vr.size
    cvode = h[H_FN + FN_CVODE]
    vget = h[H_FN + FN_VGET]
    for j in range(targets.size):
        flag = call_zdzzz(cvode, mem, targets[j], y, tret.ctypes.data, 1)
        if flag < 0:
            return j, flag
        t = tret[0]
        if _set_point(h, buf, t, call_z(vget, y)) != 0:
            return j, -99
        flags[:] = 0
        a = flags.ctypes.data
        status = call_zzzz(h[H_FN + FN_COMPLETED], comp, 1, a, a + 8)
        if status > 1:
            _fail(h, buf, ERR_COMPLETED, status, t)
            return j, -99
        if flag == 2:
            return j, 2
        if rows[j] >= 0:
            status = _get_reals(
                h, comp, out_vr.ctypes.data, nvar, out.ctypes.data + 8 * nvar * rows[j]
            )
            if status > 1:
                _fail(h, buf, ERR_GET_OUTPUTS, status, t)
                return j, -99
        if _enter_event_requested(h, flags):
            return j + 1, STEP_EVENT
        if _terminate_requested(h, flags):
            return j + 1, TERMINATE
    return targets.size, 0


@njit(inline="always", cache=True)
def _set_inputs(h, buf, comp, nu, t):  # type: ignore[no-untyped-def]
    """Set the inputs interpolated at t; False (failure recorded) when the FMU refuses."""
    if nu == 0:
        return True
    status = _set_reals(h, comp, h[H_VR], nu, _interpolate(h, buf, t))
    if status > 1:
        _fail(h, buf, ERR_SET_INPUTS, status, t)
        return False
    return True


@njit(cache=True, nogil=True)
def cs_loop(buf, start, stop, step, n_sub, i0, i1, out, out_vr, flags):  # type: ignore[no-untyped-def]
    """Communication steps of the output intervals i0 .. i1 - 1, up to ``stop``; inputs
    interpolated at each step's start (right-continuous at input discontinuities), and
    set again at each output point before its outputs are read, so that a
    direct-feedthrough output sees the input of its own time."""
    h = buf[:HEADER].view(np.int64)
    comp = h[H_COMP]
    nvar = out_vr.size
    nu = h[H_NU]
    do_step = h[H_FN + FN_DO_STEP]
    for i in range(i0, i1):
        t_next = start
        for s in range(n_sub):
            t = start + (i * n_sub + s) * step
            if t >= stop:
                break
            # the step as the difference of communication points, as FMPy computes it; the
            # last one ends at the stop time
            h_step = min(start + (i * n_sub + s + 1) * step, stop) - t
            t_next = t + h_step
            if not _set_inputs(h, buf, comp, nu, t):
                return i, FAILED
            flags[:] = 0
            if h[H_FMI3]:
                a = flags.ctypes.data
                status = call_zddzzzzz(do_step, comp, t, h_step, 1, a, a + 8, a + 16, a + 24)
            else:
                status = call_zddz(do_step, comp, t, h_step, 1)
                if status == 2:  # fmi2Discard: an FMI 2 slave that wants to end the run
                    return i, TERMINATE
            if status > 1:
                _fail(h, buf, ERR_DO_STEP, status, t)
                return i, FAILED
            if _terminate_requested(h, flags):
                return i, TERMINATE
        if not _set_inputs(h, buf, comp, nu, t_next):
            return i, FAILED
        status = _get_reals(h, comp, out_vr.ctypes.data, nvar, out.ctypes.data + 8 * nvar * (i + 1))
        if status > 1:
            _fail(h, buf, ERR_GET_OUTPUTS, status, start + (i + 1) * n_sub * step)
            return i, FAILED
    return i1, 0


def compile_loops(interface: str) -> None:
    """Compile the loop that runs ``interface`` (``cs_loop`` for Co-Simulation, ``me_loop``
    for Model Exchange) now, or load it from numba's disk cache (about 10 ms).

    The loops compile on their first call, and the first call on a machine (an empty
    cache) takes seconds (measured on 2 cores: ``cs_loop`` 4.7 s, ``me_loop`` 2.3 s): done
    in a section's run, that would count against the section's timeout. Each loop is
    called here over an empty range with the argument types of the engine's calls, so
    that those calls find it compiled (one specialisation each, tested)."""
    buf = np.zeros(HEADER)
    out = np.zeros((1, 1))
    out_vr = np.zeros(1, dtype=np.uint32)
    flags = np.zeros(4, dtype=np.int64)
    if interface == "CoSimulation":
        cs_loop(buf, 0.0, 0.0, 0.0, 1, 0, 0, out, out_vr, flags)
    else:
        targets, rows = np.zeros(0), np.zeros(0, dtype=np.intp)
        me_loop(buf, 0, 0, np.zeros(1), targets, rows, out, out_vr, flags)


class Kernels(NamedTuple):
    """The compiled functions (module-level, shared by every FMU)."""

    rhs: Any
    root: Any
    me_loop: Any
    cs_loop: Any


KERNELS = Kernels(rhs, root, me_loop, cs_loop)
