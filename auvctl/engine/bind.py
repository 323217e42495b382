"""The compiled engine: the integrator loops of ``auvctl.engine.kernels`` bound to one controller and one
plant, and compiled with numba (nopython, cached on disk), or left as plain Python (the reference).

``bind(fn, bindings, compiled)`` copies ``fn`` and every plain function it calls by global name
(transitively) with the globals ``CONTROLLER_RHS`` and ``PLANT_RHS`` set to the controller's and
the plant vehicle's right-hand sides. Compiled copies are named after both and a hash of every
source involved, so numba's cache never serves code of an edited file. numba is imported only
here, and only when compiling.
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import inspect
import os
import sys
import time
import types
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from auvctl.engine.closed_loop import closed_loop_rhs
from auvctl.engine.kernels.record import record_run
from auvctl.engine.kernels.rk4 import rk4_run
from auvctl.engine.kernels.rosenbrock import ros_run
from auvctl.engine.kernels.sampled import sampled_run

Kernel = Callable[..., Any]  # a plain Python function of the engine (a types.FunctionType)

BOUND_NAMES = ("CONTROLLER_RHS", "PLANT_RHS")  # the globals of auvctl.engine.closed_loop that bind sets
_BOUND: dict[tuple, Callable] = {}
_MEMOS: dict[tuple, tuple[str, dict]] = {}  # (bindings, compiled) -> (tag, copies by (id(function), entry))
_FAILED: dict[str, str] = {}  # bindings name -> why they could not be compiled


@dataclass(frozen=True)
class Bindings:
    """The functions a closed loop is built from: the controller's and the plant's right-hand sides."""

    controller_name: str
    controller_rhs: Callable
    plant_name: str
    plant_rhs: Callable

    @property
    def name(self) -> str:
        """'controller@plant' (for notices and cache names)."""
        return f"{self.controller_name}@{self.plant_name}"

    def globals(self) -> dict[str, Callable]:
        """The global names the closed loop calls, and what they are bound to."""
        return dict(zip(BOUND_NAMES, (self.controller_rhs, self.plant_rhs), strict=True))


def _callees(fn: types.FunctionType) -> dict[str, types.FunctionType]:
    """The plain Python functions ``fn`` calls through its globals (the bound names aside)."""
    out = {}
    for name in fn.__code__.co_names:
        value = fn.__globals__.get(name)
        if isinstance(value, types.FunctionType) and value is not fn and name not in BOUND_NAMES:
            out[name] = value
    return out


def _closure(fn: Kernel, bindings: Bindings) -> list[types.FunctionType]:
    """Every function reachable from ``fn`` and from the bound functions, in a stable order."""
    seen: dict[int, types.FunctionType] = {}
    stack = [fn, *bindings.globals().values()]
    while stack:
        f = stack.pop()
        if id(f) in seen or not isinstance(f, types.FunctionType):
            continue
        seen[id(f)] = f
        stack.extend(_callees(f).values())
    return sorted(seen.values(), key=lambda f: (f.__module__, f.__qualname__))


def _kernels() -> list[Kernel]:
    """The entry points the engine compiles: the integrator loops, the recorder and the closed loop."""
    return [rk4_run, ros_run, sampled_run, record_run, closed_loop_rhs]


def source_hash(bindings: Bindings) -> str:
    """A short hash of the sources of every function any kernel can reach with ``bindings`` (and of
    the numba version): one name per controller and plant, so that the kernels share their callees."""
    import numba

    h = hashlib.sha256(numba.__version__.encode())
    h.update(inspect.getsource(_copy).encode())  # how the copies are compiled (numba's options)
    seen: dict[int, types.FunctionType] = {}
    for kernel in _kernels():
        for f in _closure(kernel, bindings):
            seen[id(f)] = f
    for f in sorted(seen.values(), key=lambda f: (f.__module__, f.__qualname__)):
        try:
            h.update(inspect.getsource(f).encode())
        except (OSError, TypeError):  # no source (e.g. built in a notebook): hash the bytecode
            h.update(f.__code__.co_code)
    return h.hexdigest()[:12]


def _copy(fn: Kernel, bindings: Bindings, compiled: bool, tag: str, memo: dict, entry: bool = False) -> Callable:
    """``fn`` with its callees replaced by their bound copies (and compiled, when asked).

    Compiled callees from auvctl itself run without numba's reference counting (``_nrt=False``):
    they allocate nothing, and the atomic increments and decrements on every array argument cost
    half the time of a closed-loop evaluation. The entry point (which allocates work arrays) and
    third-party code (which may allocate) keep it.

    Only the entry point is called from Python: callees get neither of numba's wrappers (the
    CPython one and the C-callable one), nor the entry point the C one. Each wrapper is lowered,
    optimised and turned into machine code on its own, for nothing: about 12 % of a cold compile."""
    if not isinstance(fn, types.FunctionType):
        raise TypeError(f"{fn!r} is not a plain Python function: the engine cannot bind it")
    key = (id(fn), entry)
    if key in memo:
        return memo[key]
    g = dict(fn.__globals__)
    memo[key] = None  # guards recursion; filled below
    for name, callee in _callees(fn).items():
        g[name] = _copy(callee, bindings, compiled, tag, memo)
    for name, target in bindings.globals().items():
        if name in fn.__code__.co_names:
            g[name] = _copy(target, bindings, compiled, tag, memo) if compiled else target
    copy = types.FunctionType(fn.__code__, g, fn.__name__, fn.__defaults__, fn.__closure__)
    copy.__qualname__ = f"{fn.__qualname__}__{'entry_' if entry else ''}{tag}"
    copy.__module__ = fn.__module__
    copy.__doc__ = fn.__doc__
    if compiled:
        import numba
        from numba.core.cpu import CPUTargetOptions

        options: dict[str, Any] = {"cache": True, "nogil": True, "no_cfunc_wrapper": True,
                                   "no_cpython_wrapper": not entry}
        if hasattr(CPUTargetOptions, "_nrt"):  # a private option: only where this numba has it
            options["_nrt"] = entry or not fn.__module__.startswith("auvctl.")
        copy = numba.njit(**options)(copy)
    memo[key] = copy
    return copy


def bind(fn: Kernel, bindings: Bindings, compiled: bool) -> Callable:
    """``fn`` (a kernel of auvctl.engine.kernels) bound to a controller and a plant, compiled with numba if asked.

    The copies of the functions it calls are shared by every kernel bound to the same ``bindings``
    (one memo per bindings), so numba compiles, and caches, the closed loop once, not per kernel."""
    key = (fn, bindings, compiled)
    if key not in _BOUND:
        if (bindings, compiled) not in _MEMOS:  # the tag hashes every kernel's sources: once per bindings
            safe = "".join(c if c.isalnum() else "_" for c in bindings.name)
            _MEMOS[bindings, compiled] = (f"{safe}_{source_hash(bindings)}" if compiled else safe, {})
        tag, memo = _MEMOS[bindings, compiled]
        _BOUND[key] = _copy(fn, bindings, compiled, tag, memo, entry=True)
    return _BOUND[key]


@dataclass(frozen=True)
class CompileEvent:
    """numba compiling a kernel for a controller and a plant: at the start (``seconds`` None) and at the end."""

    controller: str
    plant: str
    part: str  # what is compiled: KERNEL_PARTS
    seconds: float | None = None  # how long it took, at the end
    failed: bool = False  # at the end: the code is not in numba's subset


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


@contextmanager
def _watching_compiles(fn: Kernel, bindings: Bindings) -> Iterator[None]:
    """numba's compile events during the first call of ``fn`` as ``CompileEvent``s for the notices: one at
    the start of the outermost compile (callees nest in it), one when the call returns or raises."""
    if not _NOTICES:
        yield
        return
    from numba.core.event import Event, Listener, install_listener

    def send(**end: Any) -> None:
        event = CompileEvent(bindings.controller_name, bindings.plant_name, KERNEL_PARTS[fn.__name__], **end)
        for notice in _NOTICES:
            notice(event)

    class Watch(Listener):
        depth, started, seconds = 0, 0.0, None

        def on_start(self, event: Event) -> None:
            if self.depth == 0:
                self.started = time.perf_counter()
                send()
            self.depth += 1

        def on_end(self, event: Event) -> None:  # (numba 0.68's Event.is_failed is inverted: not used)
            self.depth -= 1
            if self.depth == 0:
                self.seconds = time.perf_counter() - self.started

    watch = Watch()
    failed = True
    try:
        with install_listener("numba:compile", watch):
            yield
        failed = False
    finally:
        if watch.seconds is not None:
            send(seconds=watch.seconds, failed=failed)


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


def run(fn: Kernel, bindings: Bindings, args: tuple) -> bool:
    """Run the compiled ``fn`` on ``args``; False (with a one-line notice on stderr, once per
    controller and plant) when their code is not in numba's subset, having run nothing."""
    if bindings.name in _FAILED:
        return False
    from numba.core.errors import NumbaError

    kernel = bind(fn, bindings, compiled=True)
    load_blas()
    try:
        with _watching_compiles(fn, bindings):
            kernel(*args)  # numba types and compiles on the first call (or loads from its cache), before running
    except NumbaError as exc:
        text = str(exc).strip()
        _FAILED[bindings.name] = f"{type(exc).__name__}: {text.splitlines()[0] if text else ''}"
        what = f"controller '{bindings.controller_name}'"
        if not bindings.plant_rhs.__module__.startswith("auvctl."):
            what += f" or vehicle '{bindings.plant_name}'"
        print(f"warning: {what} is not in numba's subset; running it uncompiled ({_FAILED[bindings.name]})",
              file=sys.stderr)
        return False
    return True
