"""The Newton systems of CVode, solved with the second-order structure of mechanical models.

CVode's BDF method solves ``(I - gamma J) dx = b`` in every Newton iteration and
factorises ``M = I - gamma J`` whenever it updates the Newton matrix. A multibody model
written in first-order form has, for every position coordinate q, the equation
``der(q) = v`` with v another state: row q of J is zero except for a 1 in column v, so
row q of M is ``e_q - gamma e_v``. Such rows need no factorisation: ``dq = b_q - M[q, v]
dv`` substitutes into the other rows, leaving a dense system of the remaining states only
(for the example vehicles 37 instead of 73 unknowns: an LU of an eighth of the work and
solves of a quarter).

The structure is detected anew from M at every setup, exactly (a row qualifies when its
diagonal is exactly 1 and it has exactly one other non-zero entry, in a column that does
not qualify itself); nothing is assumed about the FMU. A model without such rows is
solved by the plain dense LU. Either way the solution is that of M, to rounding: the
substitution is exact algebra (a Schur complement with an identity block), and the
factorisation is SUNDIALS' own algorithm (partial pivoting, the same operation order;
``getrf``/``getrs`` are bit-identical to ``SUNDlsMat_denseGETRF``/``GETRS``, tested).

Installed as the ``setup`` and ``solve`` operations of a SUNDIALS dense linear solver
object (:class:`StructuredSolver`); its memory layouts (SUNDIALS 7: ``{content, ops,
sunctx}`` objects, dense matrix content ``{M, N, data, ...}``, serial vector content
``{length, own_data, data}``) are checked against SUNDIALS' own accessors before anything
is replaced, and the stock solver is kept when they do not match.
"""

from __future__ import annotations

import ctypes
import logging
from ctypes import c_void_p
from typing import Any

import numpy as np
from llvmlite import ir
from numba import carray, cfunc, njit, types
from numba.core.extending import intrinsic

from railval.fmu import sundials
from railval.fmu.native_kernels import _address as _int
from railval.fmu.native_kernels import _pointer_f64 as _f64

log = logging.getLogger(__name__)

LUFACT_FAIL = 808  # SUNLS_LUFACT_FAIL: a singular Newton matrix, recoverable for CVode
HEADER = 8  # int64 words: N, stock pivots, last_flag, mode, m, n_eliminated, -, -
MODE_FULL, MODE_REDUCED = 0, 1


@intrinsic
def _load(typingctx: Any, address: Any) -> Any:
    """The int64 stored at ``address``."""
    sig = types.int64(types.int64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.load(builder.inttoptr(args[0], ir.IntType(64).as_pointer()))

    return sig, codegen


@intrinsic
def _i64(typingctx: Any, address: Any) -> Any:
    sig = types.CPointer(types.int64)(types.int64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.inttoptr(args[0], ir.IntType(64).as_pointer())

    return sig, codegen


@njit(cache=True)
def getrf(a, n, p, w):  # type: ignore[no-untyped-def]
    """LU factorisation in place of the column-major n x n ``a`` (``a[j * n + i]`` is
    row i of column j), pivots into ``p``, scratch ``w`` (n values); 0, or k + 1 for a
    zero pivot in column k. SUNDIALS' ``SUNDlsMat_denseGETRF``, step for step."""
    for k in range(n):
        ck = k * n
        l = k  # noqa: E741 - the pivot row, as in SUNDIALS
        for i in range(k + 1, n):
            if abs(a[ck + i]) > abs(a[ck + l]):
                l = i  # noqa: E741
        p[k] = l
        if a[ck + l] == 0.0:
            return k + 1
        if l != k:
            for j in range(n):
                t = a[j * n + l]
                a[j * n + l] = a[j * n + k]
                a[j * n + k] = t
        mult = 1.0 / a[ck + k]
        m = n - k - 1
        for i in range(k + 1, n):
            a[ck + i] *= mult
            w[i - k - 1] = a[ck + i]  # a copy the compiler knows the update cannot change
        for j in range(k + 1, n):
            start = j * n + k + 1
            akj = a[start - 1]
            if akj != 0.0:
                column = a[start : start + m]
                for i in range(m):
                    column[i] -= akj * w[i]
    return 0


@njit(cache=True)
def getrs(a, n, p, b):  # type: ignore[no-untyped-def]
    """Solve with the factors of :func:`getrf`; ``b`` becomes the solution.
    SUNDIALS' ``SUNDlsMat_denseGETRS``, step for step."""
    for k in range(n):
        pk = p[k]
        if pk != k:
            t = b[k]
            b[k] = b[pk]
            b[pk] = t
    for k in range(n - 1):
        ck = k * n
        bk = b[k]
        for i in range(k + 1, n):
            b[i] -= a[ck + i] * bk
    for k in range(n - 1, 0, -1):
        ck = k * n
        b[k] /= a[ck + k]
        bk = b[k]
        for i in range(k):
            b[i] -= a[ck + i] * bk
    b[0] /= a[0]


@njit(cache=True)
def structured_setup(a, n, header, ints, s):  # type: ignore[no-untyped-def]
    """Detect the eliminable rows of ``a`` (n x n, column-major) and factorise either the
    reduced system (into ``s``) or ``a`` itself; returns 0 or the zero-pivot column + 1.

    ``ints``: partner[n] | reduced index[n] | kept states[n] | eliminated states[n] |
    pivots[n]; ``s``: reduced matrix [n * n] | scratch [n].
    """
    partner = ints[0:n]
    index = ints[n : 2 * n]
    kept = ints[2 * n : 3 * n]
    gone = ints[3 * n : 4 * n]
    pivots = ints[4 * n : 5 * n]
    scratch = s[n * n : n * n + n]
    for i in range(n):  # candidates: diagonal exactly 1, one other non-zero in the row
        partner[i] = -1
        if a[i * n + i] != 1.0:
            continue
        found = -1
        for k in range(n):
            if k != i and a[k * n + i] != 0.0:
                if found >= 0:
                    found = -2
                    break
                found = k
        if found >= 0:
            partner[i] = found
    n_gone = 0
    m = 0
    for i in range(n):  # a row is eliminated only if its partner is not a candidate
        j = partner[i]
        if j >= 0 and partner[j] == -1:
            gone[n_gone] = i
            n_gone += 1
            index[i] = -1
        else:
            kept[m] = i
            index[i] = m
            m += 1
    for i in range(n):
        if index[i] >= 0:
            partner[i] = -1
    header[4] = m
    header[5] = n_gone
    if n_gone == 0:
        header[3] = MODE_FULL
        return getrf(a, n, pivots, scratch)
    header[3] = MODE_REDUCED
    # S = M[K, K] - M[K, E] M[E, K]: row e of M[E, :] is e_e + M[e, partner(e)] e_partner
    for cj in range(m):
        j = kept[cj]
        for ci in range(m):
            s[cj * m + ci] = a[j * n + kept[ci]]
    for g in range(n_gone):
        e = gone[g]
        c = index[partner[e]]
        factor = a[partner[e] * n + e]
        if factor != 0.0:
            for ci in range(m):
                s[c * m + ci] -= a[e * n + kept[ci]] * factor
    return getrf(s[: m * m], m, pivots, scratch)


@njit(cache=True)
def structured_solve(a, n, header, ints, s, x, b):  # type: ignore[no-untyped-def]
    """x = M^-1 b with the factors of :func:`structured_setup` (x may be b)."""
    pivots = ints[4 * n : 5 * n]
    if header[3] == MODE_FULL:
        for i in range(n):
            x[i] = b[i]
        getrs(a, n, pivots, x)
        return
    partner = ints[0:n]
    index = ints[n : 2 * n]
    kept = ints[2 * n : 3 * n]
    gone = ints[3 * n : 4 * n]
    m = header[4]
    n_gone = header[5]
    w = s[n * n : n * n + n]
    for ci in range(m):
        w[ci] = b[kept[ci]]
    for g in range(n_gone):  # the right-hand side of the reduced system
        e = gone[g]
        be = b[e]
        if be != 0.0:
            for ci in range(m):
                w[ci] -= a[e * n + kept[ci]] * be
    getrs(s[: m * m], m, pivots, w)
    for g in range(n_gone):  # before x is written: x may be b
        e = gone[g]
        j = partner[e]
        scratch_e = b[e] - a[j * n + e] * w[index[j]]
        w[m + g] = scratch_e
    for ci in range(m):
        x[kept[ci]] = w[ci]
    for g in range(n_gone):
        x[gone[g]] = w[m + g]


_SETUP = types.intc(types.voidptr, types.voidptr)
_SOLVE = types.intc(types.voidptr, types.voidptr, types.voidptr, types.voidptr, types.float64)


@njit(inline="always", cache=True)
def _views(solver, matrix):  # type: ignore[no-untyped-def]
    base = _load(_int(solver))  # our content block
    header = carray(_i64(base), HEADER)
    n = header[0]
    ints = carray(_i64(base + 8 * HEADER), 5 * n)
    s = carray(_f64(base + 8 * (HEADER + 5 * n)), n * n + n)
    a = carray(_f64(_load(_load(_int(matrix)) + 16)), n * n)
    return n, header, ints, s, a


@cfunc(_SETUP, cache=True)
def setup(solver, matrix):  # type: ignore[no-untyped-def]
    """SUNLinSolSetup: factorise the Newton matrix (reduced where it can be)."""
    n, header, ints, s, a = _views(solver, matrix)
    flag = structured_setup(a, n, header, ints, s)
    header[2] = flag  # last_flag
    return LUFACT_FAIL if flag > 0 else 0


@cfunc(_SOLVE, cache=True)
def solve(solver, matrix, x, b, tol):  # type: ignore[no-untyped-def]
    """SUNLinSolSolve: x = M^-1 b."""
    n, header, ints, s, a = _views(solver, matrix)
    xd = carray(_f64(_load(_load(_int(x)) + 16)), n)
    bd = carray(_f64(_load(_load(_int(b)) + 16)), n)
    structured_solve(a, n, header, ints, s, xd, bd)
    header[2] = 0
    return 0


def _cfunc_address(function: Any) -> int:
    return int(function.address)


def _word(address: int, index: int = 0) -> int:
    return ctypes.c_int64.from_address(address + 8 * index).value


class StructuredSolver:
    """Puts :func:`setup` and :func:`solve` into a SUNDIALS dense linear solver object.

    Use :meth:`restore` before ``SUNLinSolFree``: the object's content is swapped for
    railval's block (whose first words mimic SUNDIALS' dense content, so that SUNDIALS'
    own ``initialize``/``lastflag`` still work) while installed.
    """

    def __init__(self, solver: int, matrix: int, vector: int) -> None:
        self.solver = solver
        self.installed = False
        content = _word(solver)
        n = _word(content)
        lib = sundials.libraries.sundials_sunlinsoldense
        stock = {
            name: ctypes.cast(lib[name], c_void_p).value
            for name in ("SUNLinSolSetup_Dense", "SUNLinSolSolve_Dense")
        }
        vector_data = ctypes.cast(sundials.N_VGetArrayPointer(vector), c_void_p).value
        checks = (
            _word(_word(matrix), 2) == sundials.address_of_dense_data(matrix),
            _word(_word(vector), 2) == vector_data,
            _word(_word(matrix)) == n and _word(_word(matrix), 1) == n,
        )
        ops = _word(solver, 1)
        slots = {name: -1 for name in stock}
        for index in range(24):
            for name, address in stock.items():
                if _word(ops, index) == address:
                    slots[name] = index
        if not all(checks) or min(slots.values()) < 0:
            log.info("SUNDIALS layout not as expected (%s, %s): stock solver kept", checks, slots)
            return
        self._content = content
        self.block = np.zeros(HEADER + 5 * n + n * n + n, dtype=np.float64)
        header = self.block[:HEADER].view(np.int64)
        header[0], header[1] = n, _word(content, 1)
        ctypes.c_int64.from_address(solver).value = self.block.ctypes.data
        table = (ctypes.c_int64 * 24).from_address(ops)
        table[slots["SUNLinSolSetup_Dense"]] = _cfunc_address(setup)
        table[slots["SUNLinSolSolve_Dense"]] = _cfunc_address(solve)
        self.installed = True

    @property
    def reduced_size(self) -> int | None:
        """Unknowns of the reduced system at the last setup (None: not installed)."""
        if not self.installed:
            return None
        header = self.block[:HEADER].view(np.int64)
        return int(header[4]) if header[3] == MODE_REDUCED else int(header[0])

    def restore(self) -> None:
        """Give the solver object its own content back (before it is freed)."""
        if self.installed:
            ctypes.c_int64.from_address(self.solver).value = self._content
            self.installed = False
