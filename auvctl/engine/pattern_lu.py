"""The Rosenbrock step's LU on a pair's declared pattern, as the kernel takes it: ``factor(J, c, W, tau)`` makes W
the LU of I - c J (False where a pivot is refused: the kernel then takes its pivoted dense LU) and ``solve(W, b)``
solves with it in place of b.

Plain Python they are the symbolic LU's loops (``kernels.linalg.sparse_lu_factor``, ``sparse_lu_solve``, over
``auvctl.engine.sparsity.elimination``). Compiled they are straight-line machine code for the one pattern: numba
intrinsics emit every multiply, subtraction and comparison of those loops, in their order, with every index a
constant and every entry in a register from its load to its one store, so that no loop, index array or address
arithmetic is left (Case 2's pair, called as a kernel calls them, in one process: I - c J and its LU 691 -> 244 ns,
a solve 300 -> 120 ns; the same bits, ``tests/engine/test_pattern_lu.py``), up to ``STRAIGHT_LINE_MOST``
multiply-adds; a larger pattern runs the loops compiled. numba caches each pattern's code: the pattern is what the
closures hold, and numba's cache key holds a closure's variables.
"""

from __future__ import annotations

import functools
import hashlib
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from auvctl.engine.kernels.linalg import Elimination, identity_minus, sparse_lu_factor, sparse_lu_solve

Key = tuple[tuple[int, ...], ...]  # an Elimination's five arrays as tuples of ints


@dataclass(frozen=True)
class PatternLU:
    """``factor(J, c, W, tau) -> bool`` and ``solve(W, b)`` on one symbolic LU (the module's docstring)."""

    factor: Callable[[np.ndarray, float, np.ndarray, float], bool]
    solve: Callable[[np.ndarray, np.ndarray], None]


@dataclass(frozen=True)
class LUPattern:
    """A symbolic LU as numba sees it in compiled code: a constant whose type carries the pattern."""

    key: Key


def elimination_key(e: Elimination) -> Key:
    """``e``'s arrays as tuples of ints: hashable, picklable, the same for the same pattern (every Rosenbrock run
    asks: ``tolist`` makes the ints in C, a fifth of the time of a loop over them)."""
    return tuple(tuple(np.asarray(a).tolist()) for a in e)


def symbolic_entries(key: Key) -> list[tuple[int, int]]:
    """The entries (row, column) the LU of ``key`` reads or writes, in row-major order: the diagonal, and each
    pivot's column below it and row right of it, fill included (``elimination``)."""
    order, l_ptr, l_rows, u_ptr, u_cols = key
    entries = {(i, i) for i in range(len(order))}
    for k, p in enumerate(order):
        rows, cols = l_rows[l_ptr[k]:l_ptr[k + 1]], u_cols[u_ptr[k]:u_ptr[k + 1]]
        entries.update((i, p) for i in rows)
        entries.update((p, j) for j in cols)
        entries.update((i, j) for i in rows for j in cols)
    return sorted(entries)


def pattern_lu(e: Elimination, compiled: bool) -> PatternLU:
    """The factor and solve of ``e`` for the kernel: plain Python, or (``compiled``) numba's first-class functions
    of the pattern's straight-line code, compiled (or loaded from numba's cache) where the kernel's closed loop is
    (``auvctl.engine.bind.BoundKernel.compile_loops``). A dense pattern (no structure) factors nothing."""
    key = elimination_key(e)
    return compiled_lu(key) if compiled else reference_lu(key)


@functools.cache
def reference_lu(key: Key) -> PatternLU:
    """``pattern_lu`` in plain Python: ``identity_minus`` and the symbolic LU's loops (False, nothing written, for
    a dense pattern or a W of another size)."""
    e = Elimination(*(np.asarray(a, dtype=np.uint64) for a in key))
    n = len(key[0])

    def factor(J: np.ndarray, c: float, W: np.ndarray, tau: float) -> bool:
        if n == 0 or W.shape[0] != n:  # no structure, or not this pattern's matrix: the kernel's pivoted LU
            return False
        identity_minus(J, c, W)
        return sparse_lu_factor(W, e, tau)

    def solve(W: np.ndarray, b: np.ndarray) -> None:
        sparse_lu_solve(W, e, b)

    return PatternLU(factor, solve)


FACTOR_ON: Any = None  # the intrinsics (``intrinsics``), set before the first compile: the closures call them
SOLVE_ON: Any = None


STRAIGHT_LINE_MOST = 400  # multiply-adds of a factorisation unrolled at most; LLVM's time grows faster than the
# code (Case 2's pair, 196: 0.19 s; 900: 0.5-0.7 s; 1961: 1.7 s; 17800: 12 s): a larger pattern runs the loops


def multiply_adds(key: Key) -> int:
    """The updates a factorisation on ``key`` makes: per pivot, (rows below it) x (columns right of it)."""
    _, l_ptr, _, u_ptr, _ = key
    return sum((l_ptr[k + 1] - l_ptr[k]) * (u_ptr[k + 1] - u_ptr[k]) for k in range(len(l_ptr) - 1))


@functools.cache
def compiled_lu(key: Key) -> PatternLU:
    """``pattern_lu`` compiled: two first-class dispatchers closed over the pattern (one cache entry per pattern),
    straight-line code up to ``STRAIGHT_LINE_MOST`` multiply-adds, else the loops over the pattern's arrays."""
    from numba.core import types as nb

    from auvctl.engine.bind import declared_first_class

    global FACTOR_ON, SOLVE_ON, LOOP_IDENTITY, LOOP_FACTOR, LOOP_SOLVE
    if multiply_adds(key) <= STRAIGHT_LINE_MOST:
        FACTOR_ON, SOLVE_ON = intrinsics()
        pattern = LUPattern(key)

        def factor(J: np.ndarray, c: float, W: np.ndarray, tau: float) -> bool:
            return FACTOR_ON(pattern, J, c, W, tau)

        def solve(W: np.ndarray, b: np.ndarray) -> None:
            SOLVE_ON(pattern, W, b)
    else:
        LOOP_IDENTITY, LOOP_FACTOR, LOOP_SOLVE = loops()
        n = len(key[0])
        order, l_ptr, l_rows, u_ptr, u_cols = (np.asarray(a, dtype=np.uint64) for a in key)

        def factor(J: np.ndarray, c: float, W: np.ndarray, tau: float) -> bool:
            if W.shape[0] != n:
                return False
            LOOP_IDENTITY(J, c, W)
            return LOOP_FACTOR(W, Elimination(order, l_ptr, l_rows, u_ptr, u_cols), tau)

        def solve(W: np.ndarray, b: np.ndarray) -> None:
            LOOP_SOLVE(W, Elimination(order, l_ptr, l_rows, u_ptr, u_cols), b)

    # each pattern's functions under names of their own: numba names machine code (and its cache files) after a
    # function's qualified name and a counter of this process, so that two patterns' code compiled in two processes
    # could bear one symbol, and a third process loading both from the cache would run one pattern's LU for both
    digest = hashlib.sha256(repr(key).encode()).hexdigest()[:16]
    for fn in (factor, solve):
        fn.__qualname__ = f"{fn.__name__}_on_pattern_{digest}"
    mat, vec = nb.float64[:, ::1], nb.float64[::1]
    return PatternLU(declared_first_class(factor, nb.boolean(mat, nb.float64, mat, nb.float64)),
                     declared_first_class(solve, nb.none(mat, vec)))


LOOP_IDENTITY: Any = None  # ``loops``, set before the first compile of a large pattern
LOOP_FACTOR: Any = None
LOOP_SOLVE: Any = None


@functools.cache
def loops() -> tuple[Any, Any, Any]:
    """``identity_minus``, ``sparse_lu_factor`` and ``sparse_lu_solve`` compiled (cached): what a pattern too large
    to unroll runs."""
    import numba

    jit = numba.njit(cache=True, nogil=True)
    return jit(identity_minus), jit(sparse_lu_factor), jit(sparse_lu_solve)


@functools.cache
def intrinsics() -> tuple[Any, Any]:
    """numba's type of ``LUPattern`` and the two intrinsics that emit a pattern's LU and solve (numba imported here,
    on the first compiled use)."""
    from llvmlite import ir
    from numba.core import types
    from numba.core.extending import intrinsic, models, register_model, typeof_impl
    from numba.core.imputils import lower_constant

    class LUPatternType(types.Opaque):
        def __init__(self, key: Key) -> None:
            self.pattern = key
            super().__init__(name=f"LUPattern(n={len(key[0])}, {hash(key) & 0xFFFFFFFF:08x})")

        @property
        def key(self) -> Any:  # numba tells types apart by key: one per pattern
            return self.pattern

    register_model(LUPatternType)(models.OpaqueModel)

    @typeof_impl.register(LUPattern)
    def typeof_pattern(value: LUPattern, context: Any) -> LUPatternType:
        return LUPatternType(value.key)

    @lower_constant(LUPatternType)
    def pattern_constant(context: Any, builder: Any, ty: Any, value: Any) -> Any:
        return context.get_dummy_value()

    f64, i64 = ir.DoubleType(), ir.IntType(64)

    def entry(builder: Any, data: Any, n: int) -> Callable[[int, int], Any]:
        return lambda i, j: builder.gep(data, [ir.Constant(i64, i * n + j)], inbounds=True)

    @intrinsic
    def factor_on(typingctx: Any, pattern: Any, J: Any, c: Any, W: Any, tau: Any) -> Any:
        """``reference_lu``'s factor, unrolled: identity_minus on the symbolic entries, then sparse_lu_factor."""
        order, l_ptr, l_rows, u_ptr, u_cols = key = pattern.pattern
        n = len(order)

        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            _, J_v, c_v, W_v, tau_v = args
            W_arr = context.make_array(signature.args[3])(context, builder, W_v)
            ok_block = builder.append_basic_block("lu_ok")
            refused = builder.append_basic_block("lu_refused")
            done = builder.append_basic_block("lu_done")
            if n == 0:  # no structure: the kernel's pivoted LU
                builder.branch(refused)
            else:
                size = builder.extract_value(W_arr.shape, 0)
                right_size = builder.icmp_signed("==", size, ir.Constant(i64, n))
                body = builder.append_basic_block("lu_body")
                builder.cbranch(right_size, body, refused)
                builder.position_at_end(body)
                j_at = entry(builder, context.make_array(signature.args[1])(context, builder, J_v).data, n)
                w_at = entry(builder, W_arr.data, n)
                fabs = builder.module.declare_intrinsic("llvm.fabs", [f64])
                minus_c = builder.fneg(c_v)
                # the entries live in registers from the first load of J to the one store of each into W: no
                # memory between (LLVM's time on the loads and stores grew with their square)
                a = {(i, j): builder.fmul(minus_c, builder.load(j_at(i, j))) for i, j in symbolic_entries(key)}
                one = ir.Constant(f64, 1.0)
                for i in range(n):  # W = I - c J (identity_minus)
                    a[i, i] = builder.fadd(a[i, i], one)
                for k, p in enumerate(order):  # sparse_lu_factor, pivot by pivot
                    rows, cols = l_rows[l_ptr[k]:l_ptr[k + 1]], u_cols[u_ptr[k]:u_ptr[k + 1]]
                    pivot = a[p, p]
                    big = ir.Constant(f64, 0.0)
                    for i in rows:  # big = max(big, abs(a[i, p])): Python's max, as numba's
                        value = builder.call(fabs, [a[i, p]])
                        big = builder.select(builder.fcmp_ordered(">", value, big), value, big)
                    size_p = builder.call(fabs, [pivot])
                    taken = builder.and_(builder.fcmp_ordered(">", size_p, builder.fmul(tau_v, big)),
                                         builder.fcmp_ordered("<", size_p, ir.Constant(f64, math.inf)))  # finite
                    next_pivot = builder.append_basic_block(f"pivot_{k}")
                    builder.cbranch(taken, next_pivot, refused)  # W is left as it was: the kernel rebuilds it
                    builder.position_at_end(next_pivot)
                    inv = builder.fdiv(one, pivot)
                    for i in rows:
                        lip = a[i, p] = builder.fmul(a[i, p], inv)
                        for j in cols:
                            a[i, j] = builder.fsub(a[i, j], builder.fmul(lip, a[p, j]))
                for (i, j), value in a.items():
                    builder.store(value, w_at(i, j))
                builder.branch(ok_block)
            builder.position_at_end(ok_block)
            builder.branch(done)
            builder.position_at_end(refused)
            builder.branch(done)
            builder.position_at_end(done)
            result = builder.phi(ir.IntType(1))
            result.add_incoming(ir.Constant(ir.IntType(1), 1), ok_block)
            result.add_incoming(ir.Constant(ir.IntType(1), 0), refused)
            return result

        return types.boolean(pattern, J, c, W, tau), codegen

    @intrinsic
    def solve_on(typingctx: Any, pattern: Any, W: Any, b: Any) -> Any:
        """``reference_lu``'s solve (sparse_lu_solve), unrolled: L by columns in the pivots' order, U by rows in
        reverse."""
        order, l_ptr, l_rows, u_ptr, u_cols = pattern.pattern
        n = len(order)

        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            _, W_v, b_v = args
            w_at = entry(builder, context.make_array(signature.args[1])(context, builder, W_v).data, n)
            b_data = context.make_array(signature.args[2])(context, builder, b_v).data

            def b_at(i: int) -> Any:
                return builder.gep(b_data, [ir.Constant(i64, i)], inbounds=True)

            x = [builder.load(b_at(i)) for i in range(n)]  # in registers, stored once at the end
            for k, p in enumerate(order):
                for i in l_rows[l_ptr[k]:l_ptr[k + 1]]:
                    x[i] = builder.fsub(x[i], builder.fmul(builder.load(w_at(i, p)), x[p]))
            for k in range(n - 1, -1, -1):
                p = order[k]
                acc = x[p]
                for j in u_cols[u_ptr[k]:u_ptr[k + 1]]:
                    acc = builder.fsub(acc, builder.fmul(builder.load(w_at(p, j)), x[j]))
                x[p] = builder.fdiv(acc, builder.load(w_at(p, p)))
            for i in range(n):
                builder.store(x[i], b_at(i))
            return context.get_dummy_value()

        return types.none(pattern, W, b), codegen

    return factor_on, solve_on
