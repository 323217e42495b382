"""The compiled engine: the integrator loops of ``auvctl.engine.kernels``, compiled once with numba
(nopython, cached on disk), called with a closed loop bound to one controller and one plant, compiled
per pair, or all left as plain Python (the reference).

``bind(fn, bindings, compiled)`` copies the closed loop (``auvctl.engine.closed_loop``) and every plain
function it calls by global name (transitively) with the globals ``CONTROLLER_RHS`` and ``PLANT_RHS``
set to the controller's and the plant vehicle's right-hand sides, and gives it to the kernel ``fn`` as
its first argument(s) (``KERNEL_LOOPS``). Compiled, the closed loop is a numba first-class function
(``numba.types.FunctionType`` of its signature), so a kernel, which names no controller or plant,
compiles and caches once for every pair: a new pair compiles its closed loop only, and of it only what no
other pair has compiled: every function that reaches neither bound name (the physics, a controller's law,
a plant's right-hand side) is one copy for all pairs and kernels (``pair_independent``). Compiled copies
are named after a hash of every source involved (a shared copy's after its own, the closed loop's after
the pair), so numba's cache never serves code of an edited file. numba is imported only here (and by the
intrinsics of ``auvctl.engine.pattern_lu``), and only when compiling.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.machinery
import importlib.util
import os
import sys
import time
import types
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from auvctl.engine.closed_loop import (
    Params,
    closed_loop_jacobian,
    closed_loop_rhs,
    controller_eval,
    differenced,
    plant_arrays,
    unbound,
)
from auvctl.engine.kernels.record import record_run
from auvctl.engine.kernels.rk4 import rk4_run
from auvctl.engine.kernels.rosenbrock import ros_run
from auvctl.engine.kernels.sampled import sampled_run

Kernel = Callable[..., Any]  # a plain Python function of the engine (a types.FunctionType)

# the globals of auvctl.engine.closed_loop that bind sets
BOUND_NAMES = ("CONTROLLER_RHS", "PLANT_RHS", "CONTROLLER_JAC", "PLANT_JAC")
KERNEL_LOOPS: dict[Kernel, tuple[Kernel, ...]] = {  # each kernel's first arguments: the closed loop's functions
    rk4_run: (closed_loop_rhs,), ros_run: (closed_loop_rhs, closed_loop_jacobian), record_run: (closed_loop_rhs,),
    sampled_run: (controller_eval, plant_arrays),
}
_BOUND: dict[tuple, Callable] = {}
_MEMOS: dict[tuple, tuple[str, dict]] = {}  # (bindings or None, compiled) -> (tag, copies by (id(function), role))
_FAILED: dict[str, str] = {}  # bindings name -> why they could not be compiled
_SHARED: dict[bool, dict] = {}  # compiled -> the pair-independent copies by (id(function), role) (_copy_callee)


@dataclass(frozen=True)
class Bindings:
    """The functions a closed loop is built from: the controller's and the plant's right-hand sides, and their
    Jacobians where they give them (where either side gives none, a kernel takes ``differenced`` in place of
    ``closed_loop_jacobian``, compiled once for every such pair, and differences the closed loop)."""

    controller_name: str
    controller_rhs: Callable
    plant_name: str
    plant_rhs: Callable
    controller_jacobian: Callable | None = None
    plant_jacobian: Callable | None = None

    @property
    def analytic(self) -> bool:
        """Do both sides give their Jacobian, so that ``closed_loop_jacobian`` can be used?"""
        return self.controller_jacobian is not None and self.plant_jacobian is not None

    @property
    def name(self) -> str:
        """'controller@plant' (for notices and cache names)."""
        return f"{self.controller_name}@{self.plant_name}"

    def globals(self) -> dict[str, Callable]:
        """The global names the closed loop calls, and what they are bound to."""
        jacobians = (self.controller_jacobian, self.plant_jacobian) if self.analytic else (unbound, unbound)
        return dict(zip(BOUND_NAMES, (self.controller_rhs, self.plant_rhs, *jacobians), strict=True))


def _callees(fn: types.FunctionType) -> dict[str, types.FunctionType]:
    """The plain Python functions ``fn`` calls through its globals (the bound names aside)."""
    out = {}
    for name in fn.__code__.co_names:
        value = fn.__globals__.get(name)
        if isinstance(value, types.FunctionType) and value is not fn and name not in BOUND_NAMES:
            out[name] = value
    return out


def _closure(fn: Kernel, bound: dict[str, Callable]) -> list[types.FunctionType]:
    """Every function reachable from ``fn`` and from the ``bound`` functions, in a stable order."""
    seen: dict[int, types.FunctionType] = {}
    stack = [fn, *bound.values()]
    while stack:
        f = stack.pop()
        if id(f) in seen or not isinstance(f, types.FunctionType):
            continue
        seen[id(f)] = f
        stack.extend(_callees(f).values())
    return sorted(seen.values(), key=lambda f: (f.__module__, f.__qualname__))


def code_bytes(code: types.CodeType) -> bytes:
    """A code object's bytecode and constants (nested code objects likewise), without addresses."""
    parts = [code.co_code]
    for const in code.co_consts:
        parts.append(code_bytes(const) if isinstance(const, types.CodeType) else repr(const).encode())
    return b"\0".join(parts)


def source_hash(entries: list[Kernel], bound: dict[str, Callable]) -> str:
    """A short hash of the sources of every function reachable from ``entries`` with the ``bound`` globals
    (and of the numba version and of how bind compiles): one for the kernels, whatever the pair, and one
    per controller and plant for the closed loop, so that its functions are shared by every kernel."""
    import numba

    h = hashlib.sha256(numba.__version__.encode())
    seen: dict[int, types.FunctionType] = {}
    for entry in entries:
        for f in _closure(entry, bound):
            seen[id(f)] = f
    files = {__file__}  # this module: numba's options, and how a closed loop is passed
    for f in sorted(seen.values(), key=lambda f: (f.__module__, f.__qualname__)):
        h.update(f"{f.__module__}.{f.__qualname__}".encode())
        h.update(code_bytes(f.__code__))  # also where a function has no source file (built in a notebook)
        files.add(f.__code__.co_filename)
    for name in sorted(files):  # whole files, read once each (numba's own cache is stale on any edit of one)
        try:
            h.update(Path(name).read_bytes())
        except OSError:  # no such file (<stdin>, a notebook cell): its functions' bytecode is hashed above
            h.update(name.encode())
    return h.hexdigest()[:12]


@functools.cache
def first_class_dispatcher() -> type:
    """numba's CPU dispatcher typed, as an argument, as a first-class function of the one signature it was
    compiled for (``numba.types.FunctionType``): a kernel taking it compiles once for every function of
    that signature, where numba types a plain dispatcher by its identity (a kernel compiled per function).
    The kernel calls it through its address in numba's own calling convention (exceptions propagate)."""
    from numba.core import types as nb_types
    from numba.core.registry import CPUDispatcher

    class FirstClassDispatcher(CPUDispatcher):
        @property
        def _numba_type_(self) -> Any:
            typed = self.__dict__.get("_first_class_type")  # typed once: a kernel call asks at every chunk
            if typed is not None:
                return typed
            signatures = self.nopython_signatures
            if len(signatures) != 1:
                raise TypeError(f"{self.py_func.__qualname__} is passed as a first-class function once compiled "
                                f"for one signature, not {len(signatures)} (auvctl.engine.bind.loop_signature)")
            self.__dict__["_first_class_type"] = typed = nb_types.FunctionType(signatures[0])
            return typed

        def get_compile_result(self, sig: Any) -> Any:
            """numba's, remembered per signature object: a kernel's every call asks for it twice per first-class
            argument (the wrapper's address, the code's), and numba's own lookup hashes the whole signature, the
            ``Params`` type's nested tuples included (4 such arguments, 5 calls: ~0.5-1 ms of a Case-2 run)."""
            memo = self.__dict__.setdefault("_compile_results", {})
            hit = memo.get(id(sig))
            if hit is not None and hit[0] is sig:  # the very object (held here: its id is not reused)
                return hit[1]
            result = super().get_compile_result(sig)
            remember_addresses(getattr(result, "library", None))
            memo[id(sig)] = (sig, result)
            return result

    return FirstClassDispatcher


def remember_addresses(library: Any) -> None:
    """Have numba's code ``library`` (finalized: its functions do not move) look each function's address up in
    LLVM once: a kernel's every call asks for two per first-class argument (its wrapper's, its code's), ~19 us
    each through llvmlite (34 a Case-2 run: 0.65 ms). No library, or one without instance attributes, is left as
    it is."""
    if not hasattr(library, "__dict__") or "get_pointer_to_function" in vars(library):
        return
    lookup = library.get_pointer_to_function
    addresses: dict[str, int] = {}

    def get_pointer_to_function(name: str) -> int:
        address = addresses.get(name)
        if address is None:
            address = addresses[name] = lookup(name)
        return address

    library.get_pointer_to_function = get_pointer_to_function


def declared_first_class(fn: Callable[..., Any], signature: Any) -> Any:
    """``fn`` compiled (and cached) as a first-class function of the numba ``signature``, typed as one before it
    is compiled, so that a kernel taking it as an argument types without compiling it (the helper process of
    ``start_kernel_compile``); it compiles, or loads, in ``BoundKernel.compile_loops`` beside the closed loop. For
    code that allocates nothing (no reference counting), with its CPython wrapper: callable from a kernel run as
    plain Python too."""
    from numba.core import types as nb_types
    from numba.core.cpu import CPUTargetOptions

    options: dict[str, Any] = {"nogil": True, "nopython": True}
    if hasattr(CPUTargetOptions, "_nrt"):  # a private option: only where this numba has it
        options["_nrt"] = False
    dispatcher = first_class_dispatcher()(fn, targetoptions=options)
    dispatcher.enable_caching()
    dispatcher.__dict__["_first_class_type"] = nb_types.FunctionType(signature)
    return dispatcher


def loop_signature(fn: Kernel, params: Params) -> Any:
    """The numba signature of the closed loop's function ``fn`` as the kernels call it: float64 times and
    scalars, C-contiguous float64 vectors, int64 trajectory pieces, ``Params`` (and the plant's arrays of
    it) typed by numba as given, and ``Work`` as four float64 vectors."""
    import numba
    from numba.core import types as nb_types

    from auvctl.engine.closed_loop import JacobianWork, Work

    vec = nb_types.float64[::1]
    mat = nb_types.float64[:, ::1]
    params_t = numba.typeof(params)
    work_t = nb_types.NamedUniTuple(vec, len(Work._fields), Work)
    jw_t = nb_types.NamedUniTuple(mat, len(JacobianWork._fields), JacobianWork)
    pair = nb_types.UniTuple(nb_types.float64, 2)
    f8, i8 = nb_types.float64, nb_types.int64
    plant_t = [numba.typeof(a) for a in (params.dist, params.cur, params.vp_plant, params.vp_model, params.ap)]
    signatures = {
        closed_loop_rhs: pair(f8, vec, i8, params_t, work_t, vec),
        closed_loop_jacobian: nb_types.void(f8, vec, i8, params_t, work_t, mat, jw_t),
        differenced: nb_types.void(f8, vec, i8, params_t, work_t, mat, jw_t),
        controller_eval: nb_types.void(f8, vec, i8, params_t, work_t, vec),
        plant_arrays: pair(f8, vec, f8, f8, *plant_t, vec),
    }
    if fn not in signatures:
        raise ValueError(f"{fn.__qualname__} is not a function the kernels take as the closed loop")
    return signatures[fn]


def _copy(
    fn: Kernel, bound: dict[str, Callable], compiled: bool, tag: str, memo: dict, role: str = "callee",
) -> Callable:
    """``fn`` with its callees replaced by their copies and the ``bound`` globals set (compiled, when asked).

    ``role``: "entry" (called from Python), "first_class" (the closed loop a kernel takes as an
    argument: ``first_class_dispatcher``) or "callee" (called by compiled code only).

    Compiled callees from auvctl itself run without numba's reference counting (``_nrt=False``):
    they allocate nothing, and the atomic increments and decrements on every array argument cost
    half the time of a closed-loop evaluation. The entry point (which allocates work arrays) and
    third-party code (which may allocate) keep it.

    Only the entry point is called from Python: callees get neither of numba's wrappers (the
    CPython one and the C-callable one), nor the entry point the C one. Each wrapper is lowered,
    optimised and turned into machine code on its own, for nothing: about 12 % of a cold compile.
    (numba's unboxing of a first-class function asks for its C-callable wrapper: the closed loop has it.)"""
    if not isinstance(fn, types.FunctionType):
        raise TypeError(f"{fn!r} is not a plain Python function: the engine cannot bind it")
    if role not in ("entry", "first_class", "callee"):
        raise ValueError(f"unknown role {role!r} of a compiled copy")
    key = (id(fn), role)
    if key in memo:
        return memo[key]
    g = dict(fn.__globals__)
    memo[key] = None  # guards recursion; filled below
    for name, callee in _callees(fn).items():
        g[name] = _copy_callee(callee, bound, compiled, tag, memo)
    for name, target in bound.items():
        if name in fn.__code__.co_names:
            g[name] = _copy_callee(target, bound, compiled, tag, memo) if compiled else target
    copy = types.FunctionType(fn.__code__, g, fn.__name__, fn.__defaults__, fn.__closure__)
    copy.__qualname__ = f"{fn.__qualname__}__{'' if role == 'callee' else role + '_'}{tag}"
    copy.__module__ = fn.__module__
    copy.__doc__ = fn.__doc__
    if compiled:
        import numba
        from numba.core.cpu import CPUTargetOptions

        options: dict[str, Any] = {"nogil": True, "no_cfunc_wrapper": role != "first_class",
                                   "no_cpython_wrapper": role != "entry"}
        if hasattr(CPUTargetOptions, "_nrt"):  # a private option: only where this numba has it
            options["_nrt"] = role == "entry" or not fn.__module__.startswith("auvctl.")
        if role == "first_class":  # what numba.njit(cache=True) does, with this dispatcher class
            copy = first_class_dispatcher()(copy, targetoptions={**options, "nopython": True})
            copy.enable_caching()
        else:
            copy = numba.njit(cache=True, **options)(copy)
    memo[key] = copy
    return copy


@functools.cache
def pair_independent(fn: types.FunctionType) -> bool:
    """Does ``fn`` reach none of the bound names (``BOUND_NAMES``) through the functions it calls? Then its
    compiled copy is the same for every controller and plant, the bound functions' own included."""
    return not any(set(BOUND_NAMES) & set(f.__code__.co_names) for f in _closure(fn, {}))


@functools.cache
def _shared_tag(fn: types.FunctionType, compiled: bool) -> str:
    """The tag of ``fn``'s shared copy: a hash of its own sources (``source_hash``), whatever calls it."""
    return f"shared_{source_hash([fn], {})}" if compiled else "shared"


def _copy_callee(fn: Callable, bound: dict[str, Callable], compiled: bool, tag: str, memo: dict,
                 role: str = "callee") -> Callable:
    """The copy of a callee (or, ``role``, of a kernel's first-class argument): a pair-independent function
    (``pair_independent``) once for every pair and kernel, under its own tag (one compile, one cache entry: the
    physics the closed loop, the controller and the recorder share, a controller's law on any plant, a plant under
    any controller, the ``differenced`` stub), else the pair's own."""
    if isinstance(fn, types.FunctionType) and pair_independent(fn):
        return _copy(fn, {}, compiled, _shared_tag(fn, compiled), _SHARED.setdefault(compiled, {}), role=role)
    return _copy(fn, bound, compiled, tag, memo, role=role)


def _memo(bindings: Bindings | None, compiled: bool) -> tuple[str, dict]:
    """The tag and the copies shared by everything bound to ``bindings`` (None: the kernels, for every pair)."""
    key = (bindings, compiled)
    if key not in _MEMOS:  # the tag hashes every source involved: once per bindings
        if bindings is None:
            tag = f"kernels_{source_hash(list(KERNEL_LOOPS), {})}" if compiled else "kernels"
        else:
            safe = "".join(c if c.isalnum() else "_" for c in bindings.name)
            loops: list[Kernel] = [closed_loop_rhs, controller_eval, plant_arrays, closed_loop_jacobian]
            tag = f"{safe}_{source_hash(loops, bindings.globals())}" if compiled else safe
        _MEMOS[key] = (tag, {})
    return _MEMOS[key]


@dataclass(frozen=True)
class BoundKernel:
    """A kernel with the closed loop it takes as its first arguments (``loops``: copies of ``sources``), called
    with the kernel's other arguments. Compiled, the closed loop's functions compile (or load from numba's
    cache) on the first call, for that call's ``Params`` (``loop_signature``)."""

    kernel: Callable
    loops: tuple[Any, ...]  # numba dispatchers (compiled) or plain Python copies
    sources: tuple[Kernel, ...]
    compiled: bool

    def __call__(self, *args: Any) -> Any:
        """``kernel(*loops, *args)``."""
        self.compile_loops(args)
        return self.kernel(*self.loops, *args)

    def compile_loops(self, args: tuple) -> None:
        """Compile (or load) the closed loop's functions for the ``Params`` among ``args``, and the first-class
        functions among ``args`` for the signature each declares (``declared_first_class``), where not yet done."""
        if not self.compiled:
            return
        if any(not loop.overloads for loop in self.loops):
            params = next(a for a in args if isinstance(a, Params))
            for loop, source in zip(self.loops, self.sources, strict=True):
                loop.compile(loop_signature(source, params).args)
        declared: list[Any] = [a for a in args if isinstance(a, first_class_dispatcher())]
        for dispatcher in declared:
            if not dispatcher.overloads and "_first_class_type" in dispatcher.__dict__:
                dispatcher.compile(dispatcher.__dict__["_first_class_type"].signature.args)

    def argument_types(self, args: tuple) -> tuple:
        """The numba types of ``kernel(*loops, *args)``'s arguments, the closed loop's as the first-class functions
        it will be (``loop_signature``), without compiling it."""
        import numba
        from numba.core import types as nb_types

        params = next(a for a in args if isinstance(a, Params))
        loops = tuple(nb_types.FunctionType(loop_signature(source, params)) for source in self.sources)
        return (*loops, *(numba.typeof(a) for a in args))


KERNEL_HELPER_TIMEOUT = 600.0  # [s] the most a first run waits for its kernel's compile in the helper process


def is_cached(dispatcher: Any) -> bool:
    """Has ``dispatcher`` (compiled, caching) an overload here or in numba's disk cache (its index there and
    fresh)? True where this numba's cache cannot tell."""
    try:
        return bool(dispatcher.overloads) or bool(dispatcher._cache._cache_file._load_index())
    except AttributeError:
        return True


def start_kernel_compile(bound: BoundKernel, args: tuple, also: Sequence[tuple[BoundKernel, tuple]] = ()) -> Any:
    """A helper process (``subprocess.Popen``) compiling the kernel of ``bound`` for ``args``, and those of ``also``
    (kernels the run calls next, with their arguments), into numba's cache while this one compiles the pair's
    closed loop: on an empty cache they are about half of a first run each, and a kernel, shared by every pair,
    compiles from its arguments' types before the closed loop exists. None (nothing started) where every function
    of the closed loop or every kernel is cached already, this process may use one core only, or the helper
    cannot start."""
    import pickle
    import subprocess

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if cores < 2 or all(is_cached(loop) for loop in bound.loops):
        return None
    try:
        jobs = [(b.kernel.__name__, b.argument_types(a)) for b, a in ((bound, args), *also)
                if not is_cached(b.kernel)]
    except (AttributeError, TypeError, ValueError):  # a type numba cannot name before the call: no helper
        return None
    if not jobs:
        return None
    root = str(Path(__file__).resolve().parents[2])  # the folder of this auvctl: the helper imports the same one
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")]))}
    code = "from auvctl.engine.bind import compile_kernel_main; compile_kernel_main()"
    try:
        job = pickle.dumps(jobs)
        helper = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL, env=env, cwd=root)
    except (OSError, pickle.PicklingError, TypeError):
        return None
    try:
        assert helper.stdin is not None
        helper.stdin.write(job)
        helper.stdin.close()
    except OSError:  # it died at once: this process compiles the kernel itself
        helper.kill()
        helper.wait()
        return None
    return helper


def compile_beside(helper: Any, bound: BoundKernel, args: tuple, watch: Any) -> None:
    """Compile the closed loop of ``bound`` here while ``helper`` (``start_kernel_compile``) compiles its kernel,
    then wait for the helper (at most ``KERNEL_HELPER_TIMEOUT``; the wait is compile time to ``watch``, the
    notices' ``_watching_compiles``); it is killed if this raises. The kernel's call then loads it from the cache,
    or compiles it here where the helper failed."""
    import subprocess

    try:
        bound.compile_loops(args)
        start = time.perf_counter()
        try:
            helper.wait(KERNEL_HELPER_TIMEOUT)
        except subprocess.TimeoutExpired:
            pass
        if watch is not None:
            watch.seconds = (watch.seconds or 0.0) + time.perf_counter() - start
    finally:
        if helper.poll() is None:
            helper.kill()
            helper.wait()


def compile_kernel_main() -> None:
    """The helper process of ``start_kernel_compile``: compile each kernel named on stdin for the argument types
    that come with it, as ``compiled_first_call`` would (the same copy, LLVM options and cache)."""
    import pickle

    load_blas()
    llvm_options()
    tag, memo = _memo(None, True)
    for name, argtypes in pickle.loads(sys.stdin.buffer.read()):
        fn = next(f for f in KERNEL_LOOPS if f.__name__ == name)
        kernel: Any = _copy(fn, {}, True, tag, memo, role="entry")  # a numba dispatcher
        kernel.compile(argtypes)


def bind(fn: Kernel, bindings: Bindings, compiled: bool) -> Callable:
    """``fn`` bound to a controller and a plant, compiled with numba if asked: a kernel of
    auvctl.engine.kernels (``KERNEL_LOOPS``) as a ``BoundKernel``, or the closed loop's
    ``closed_loop_rhs`` itself (a copy called from Python, for scipy's integrators).

    The kernels' copies are shared by every pair, and the closed loop's copies by every kernel bound to
    the same ``bindings`` (one memo each), so numba compiles, and caches, each once."""
    key = (fn, bindings, compiled)
    if key not in _BOUND:
        tag, memo = _memo(bindings, compiled)
        if fn in KERNEL_LOOPS:
            kernel_tag, kernel_memo = _memo(None, compiled)
            kernel = _copy(fn, {}, compiled, kernel_tag, kernel_memo, role="entry") if compiled else fn
            sources = tuple(differenced if f is closed_loop_jacobian and not bindings.analytic else f
                            for f in KERNEL_LOOPS[fn])
            loops = tuple(_copy_callee(f, bindings.globals(), compiled, tag, memo, role="first_class") for f in sources)
            _BOUND[key] = BoundKernel(kernel, loops, sources, compiled)
        else:
            _BOUND[key] = _copy(fn, bindings.globals(), compiled, tag, memo, role="entry")
    return _BOUND[key]


@dataclass(frozen=True)
class CompileEvent:
    """numba compiling a kernel for a controller and a plant: at the start (``seconds`` None) and at the end."""

    controller: str
    plant: str
    part: str  # what is compiled: KERNEL_PARTS
    seconds: float | None = None  # how long it took, at the end
    failed: bool = False  # at the end: the code is not in numba's subset
    uncompiled: str | None = None  # after a failed end: what runs as plain Python instead, and numba's reason


KERNEL_PARTS = {"rk4_run": "integrator", "ros_run": "integrator", "sampled_run": "integrator",
                "record_run": "signal recorder", "closed_loop_rhs": "closed loop"}
_NOTICES: list[Callable[[CompileEvent], None]] = []


@contextmanager
def compile_notices(notice: Callable[[CompileEvent], None]) -> Iterator[None]:
    """Within the block, call ``notice`` when numba starts and ends compiling a kernel (not when it loads
    one from its cache): how the caller, not the engine, tells the user about the seconds it takes."""
    _NOTICES.append(notice)
    try:
        yield
    finally:
        _NOTICES.remove(notice)


def _send(event: CompileEvent) -> None:
    """``event`` to every notice of the ``compile_notices`` blocks open now."""
    for notice in _NOTICES:
        notice(event)


@contextmanager
def _watching_compiles(fn: Kernel, bindings: Bindings) -> Iterator[Any]:
    """numba's compile events during the first call of ``fn`` as ``CompileEvent``s for the notices: one at
    the start of the first outermost compile (callees nest in it; the closed loop compiles before the
    kernel), one when the call returns or raises, with the seconds of all of them. Yields the listener (None
    without notices), whose ``seconds`` a compile in a helper process adds to (``compile_beside``)."""
    if not _NOTICES:
        yield None
        return
    from numba.core.event import Event, Listener, install_listener

    def send(**end: Any) -> None:
        _send(CompileEvent(bindings.controller_name, bindings.plant_name, KERNEL_PARTS[fn.__name__], **end))

    class Watch(Listener):
        depth, started, seconds = 0, 0.0, None

        def on_start(self, event: Event) -> None:
            if self.depth == 0:
                self.started = time.perf_counter()
                if self.seconds is None:
                    send()
            self.depth += 1

        def on_end(self, event: Event) -> None:  # (numba 0.68's Event.is_failed is inverted: not used)
            self.depth -= 1
            if self.depth == 0:
                self.seconds = (self.seconds or 0.0) + time.perf_counter() - self.started

    watch = Watch()
    failed = True
    try:
        with install_listener("numba:compile", watch):
            yield watch
        failed = False
    finally:
        if watch.seconds is not None:
            send(seconds=watch.seconds, failed=failed)


# LLVM's inliner threshold for the engine's compiles (its default at -O3: 250). The closed loop is layers of small
# and mid-sized functions (the controller's law, guidance, filters, observer, plant, disturbances); with this LLVM
# inlines them into the closed loop (bench/inlining.py checks the layers that must be: the costs reach 2855), and a
# right-hand-side evaluation takes ~27 % less time (compiled RK4 on Case 2: 383 -> 280 ns; rosenbrock at the
# defaults 18 % less), bitwise the same results, for a cold compile ~10 % longer, once per machine (LLVM's share
# 3.0 -> 4.2 s; bench/README.md, "Issue 27, third pass").
INLINE_THRESHOLD = 4000


@functools.cache
def llvm_options() -> None:
    """Set LLVM's inliner threshold (``INLINE_THRESHOLD``) before the engine's first compile. It is an LLVM option,
    so it holds for the process: other numba code compiled in it inlines more too (same semantics; more code)."""
    import llvmlite.binding as llvm

    llvm.set_option("auvctl", f"--inline-threshold={INLINE_THRESHOLD}")


def load_blas() -> None:
    """Load scipy's BLAS wrappers (``scipy.linalg.cython_blas``) without running ``scipy.linalg``'s package init.

    numba's first compile or cache load imports that module to learn whether BLAS is there (for np.dot);
    imported the usual way it brings all of scipy.linalg and scipy's array-API layer (~0.15 s, a quarter
    of a warm ``auvctl run``). The engine does its own LU (``kernels.linalg``); numba's BLAS support stays,
    from the same extension module. A later ``import scipy.linalg`` works, but has no ``cython_blas``
    attribute (``from scipy.linalg import cython_blas`` finds it)."""
    name = "scipy.linalg.cython_blas"
    if name in sys.modules or "scipy.linalg" in sys.modules or importlib.util.find_spec("scipy") is None:
        return
    import scipy

    path = importlib.machinery.PathFinder.find_spec("cython_blas", [os.path.join(scipy.__path__[0], "linalg")])
    if path is None or path.origin is None:  # a scipy laid out otherwise: numba imports it its own way
        return
    spec = importlib.util.spec_from_file_location(name, path.origin)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    sys.modules[name] = module


@contextmanager
def registry_free_cache_loads() -> Iterator[None]:
    """Within the block, numba loads a function from its disk cache without refreshing its target context first.

    numba's ``Cache.load_overload`` refreshes the context before every load: it imports ~40 modules of lowering
    and typing registries (numba.np.*, numba.cpython.*, numba.typed.*) and installs them: 0.3-0.5 s of a warm
    ``auvctl run`` on the 2-core VM, the largest part of it. A cached function is machine code: rebuilding it
    needs none of them, only numba's runtime (``rtsys.initialize``, the NRT's symbols) and the symbols those
    modules register when imported, of which ``numba.cpython.hashing``'s hash secret is the one (numba's own C
    helpers, exception types and math functions are registered when the context is made). A load that misses
    compiles, and numba's compiler refreshes both contexts itself first. numba versions whose cache lacks the
    methods used here keep their own loads."""
    from numba.core.caching import Cache

    own = Cache.load_overload
    if not all(hasattr(Cache, name) for name in ("_load_overload", "_guard_against_spurious_io_errors")):
        yield
        return

    def load_overload(self: Any, sig: Any, target_context: Any) -> Any:
        import numba.cpython.hashing  # noqa: F401  (its import registers the hash secret's LLVM symbols)
        from numba.core.runtime import rtsys

        rtsys.initialize(target_context)
        with self._guard_against_spurious_io_errors():
            return self._load_overload(sig, target_context)

    setattr(Cache, "load_overload", load_overload)  # noqa: B010 (a method replaced for the block)
    try:
        yield
    finally:
        setattr(Cache, "load_overload", own)  # noqa: B010


def compiled_first_call(fn: Kernel, bindings: Bindings, args: tuple,
                        also: Sequence[tuple[Kernel, tuple]] = ()) -> Callable | None:
    """The compiled ``fn`` after its first call, on ``args``: numba compiles (or loads from its cache) on a
    first call, so this runs ``fn`` on ``args`` (for a kernel, its first chunk of work) and the caller goes
    on from there. None, having run nothing, when the pair's code is not in numba's subset (told once per
    controller and plant, as a ``CompileEvent`` with ``uncompiled`` to the ``compile_notices``; the engine
    prints nothing): the caller runs the pure-Python reference instead. ``also``: kernels (with arguments) the
    caller calls next with the same bindings, which a helper process compiles beside the closed loop where the
    cache is empty (``start_kernel_compile``)."""
    if bindings.name in _FAILED:
        return None
    from numba.core.errors import NumbaError

    kernel = bind(fn, bindings, compiled=True)
    load_blas()
    llvm_options()
    try:
        with _watching_compiles(fn, bindings) as watch, registry_free_cache_loads():
            later = [(k, a) for f, a in also if isinstance(k := bind(f, bindings, compiled=True), BoundKernel)]
            helper = start_kernel_compile(kernel, args, later) if isinstance(kernel, BoundKernel) else None
            if helper is not None:
                assert isinstance(kernel, BoundKernel)
                compile_beside(helper, kernel, args, watch)
            kernel(*args)  # numba types and compiles on the first call (or loads from its cache), before running
    except NumbaError as exc:
        text = str(exc).strip()
        _FAILED[bindings.name] = f"{type(exc).__name__}: {text.splitlines()[0] if text else ''}"
        what = f"controller '{bindings.controller_name}'"
        if not bindings.plant_rhs.__module__.startswith("auvctl."):
            what += f" or vehicle '{bindings.plant_name}'"
        why = f"{what} is not in numba's subset; running it uncompiled ({_FAILED[bindings.name]})"
        _send(CompileEvent(bindings.controller_name, bindings.plant_name, KERNEL_PARTS[fn.__name__], failed=True,
                           uncompiled=why))
        return None
    return kernel
