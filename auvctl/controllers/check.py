"""``check_controller``: a conformance check that plugin authors can run in their own tests."""

from __future__ import annotations

import types
from collections.abc import Callable

import numpy as np

from auvctl.controllers.base import CMD_ROWS, ControllerGains, ControllerOptions, ControllerSpec


class ControllerCheckError(ValueError):
    """A controller spec does not satisfy the interface of auvctl.controllers.base (``reason``: what is wrong)."""

    def __init__(self, message: str, reason: str | None = None) -> None:
        super().__init__(message)
        self.reason = message if reason is None else reason


def _require(condition: bool, spec: ControllerSpec, message: str) -> None:
    if not condition:
        raise ControllerCheckError(f"controller '{getattr(spec, 'name', '?')}': {message}", message)


def check_controller(spec: ControllerSpec, *, compiled: bool = True) -> None:
    """Check a spec's declarations and run its functions once at a standard state (Case 1 at t = 0).

    Checks: names and units declared one-to-one and unique, no state named like a signal, the signals
    the simulator logs itself declared in ``shared``; default gains and options construct; the initial
    state has one finite value per declared state; the right-hand side writes finite commands, every
    state derivative and every signal, and is deterministic; a ``jacobian``, where given, matches central
    differences of it; ``reads``, where declared, covers every partial of them that is not zero there; it
    compiles with numba (nopython) and, compiled, writes the same values (the engine would otherwise run it
    uncompiled, about 15x slower).

    ``compiled=False`` leaves numba out (nothing compiled, numba not imported): the check the registry runs
    at lookup (``lookup_check``), where a rhs outside numba's subset is no error: the engine runs it uncompiled
    and says so through its compile notices (``auvctl.engine.bind.compile_notices``).
    """
    from auvctl.physics.guidance import GUIDANCE_SIGNALS, GuidanceParams
    from auvctl.physics.lumped import ActuatorParams, VehicleParams

    _require(isinstance(spec, ControllerSpec), spec, "is not a ControllerSpec")
    _require(bool(spec.name) and ":" not in spec.name and spec.name.strip() == spec.name, spec, "needs a plain name")
    _require(isinstance(spec.version, str) and bool(spec.version), spec, "needs a version string")
    _require(issubclass(spec.gains, ControllerGains), spec, "gains must subclass ControllerGains")
    _require(issubclass(spec.options, ControllerOptions), spec, "options must subclass ControllerOptions")
    _require(len(spec.states) == len(spec.state_units), spec, "states and state_units differ in length")
    _require(len(spec.signals) == len(spec.signal_units), spec, "signals and signal_units differ in length")
    _require(len(set(spec.states)) == len(spec.states), spec, "duplicate state names")
    _require(len(set(spec.signals)) == len(spec.signals), spec, "duplicate signal names")
    # States and signals share the log's controller/ group; the shared signals (the guidance's,
    # tau1, tau2) are logged (recomputed) by the simulator in guidance/ and inputs/ instead.
    clash = sorted(set(spec.states) & (set(spec.signals) | set(GUIDANCE_SIGNALS) | {"tau1", "tau2"}))
    _require(not clash, spec, f"states named like signals would collide in the log: {clash}")
    _require(set(spec.shared) <= set(spec.signals), spec, "shared names signals it does not declare")
    undeclared = sorted((set(GUIDANCE_SIGNALS) | {"tau1", "tau2"}) & set(spec.signals) - set(spec.shared))
    _require(not undeclared, spec, f"signals the simulator logs itself, not declared in shared: {undeclared}")
    kp = spec.pack(spec.gains(), spec.options())
    vp = VehicleParams().to_array()
    ap = ActuatorParams().to_array()
    gp = GuidanceParams().to_array()
    xp = np.array([-2.0, 98.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0])
    ref = np.array([0.0, 100.0, 1.0, 0.0, 0.0, -0.01])
    xc = np.asarray(spec.initial_state(0.0, xp, ref, vp, ap, gp, kp), dtype=np.float64)
    _require(xc.shape == (len(spec.states),), spec,
             f"initial_state returned shape {xc.shape}, expected ({len(spec.states)},)")
    _require(bool(np.all(np.isfinite(xc))), spec, "initial_state is not finite")
    outputs = []
    for _ in range(2):
        cmd = np.full(2, np.nan)
        dxc = np.full(len(spec.states), np.nan)
        sig = np.full(len(spec.signals), np.nan)
        spec.rhs(0.0, xp.copy(), ref.copy(), vp, ap, gp, kp, xc.copy(), cmd, dxc, sig)
        _require(bool(np.all(np.isfinite(cmd))), spec, f"rhs left non-finite commands {cmd}")
        bad = [spec.states[i] for i in np.flatnonzero(~np.isfinite(dxc))]
        _require(not bad, spec, f"rhs did not write finite derivatives of {bad}")
        bad = [spec.signals[i] for i in np.flatnonzero(~np.isfinite(sig))]
        _require(not bad, spec, f"rhs did not write finite signals {bad}")
        outputs.append(np.concatenate([cmd, dxc, sig]))
    _require(bool(np.array_equal(outputs[0], outputs[1])), spec, "rhs is not deterministic")
    _check_partials(spec, (vp, ap, gp, kp), xp, ref, xc, sig)
    if not compiled:
        return
    numba_out = _compiled_outputs(spec, (0.0, xp, ref, vp, ap, gp, kp, xc))
    differ = [name for name, a, b in zip(("tau1", "tau2", *spec.states, *spec.signals), outputs[0], numba_out,
                                         strict=True) if not np.isclose(a, b, rtol=1e-9, atol=1e-12)]
    _require(not differ, spec, f"rhs compiled with numba writes other values than in Python for {differ} "
             "(a global changed after compiling? numba freezes globals at compile time)")


def _check_partials(spec: ControllerSpec, packed: tuple, xp: np.ndarray, ref: np.ndarray, xc: np.ndarray,
                    sig: np.ndarray) -> None:
    """At the standard state, where ``rhs`` wrote the signals ``sig``: ``spec.jacobian``, where given, against
    central differences of ``spec.rhs`` (a wrong one cannot move a result beyond the tolerances, the integrator
    being a W-method, but costs steps), and ``spec.reads``, where declared, covering every partial of ``rhs`` and
    of ``jacobian`` that is not zero (the engine differences and factorises the closed loop's Jacobian on it)."""
    from auvctl.core.partials import central_differences, mismatched, undeclared
    from auvctl.physics.lumped import PLANT_STATES

    vp, ap, gp, kp = packed
    n_plant = len(PLANT_STATES)
    jacobian = spec.jacobian
    if jacobian is None and spec.reads is None:
        return

    def outputs(z: np.ndarray) -> np.ndarray:
        cmd, dxc, sig = np.zeros(2), np.zeros(len(spec.states)), np.zeros(len(spec.signals))
        spec.rhs(0.0, z[:n_plant].copy(), ref.copy(), vp, ap, gp, kp, z[n_plant:].copy(), cmd, dxc, sig)
        return np.concatenate([cmd, dxc])

    z = np.concatenate([xp, xc])
    rows, columns = ("tau1", "tau2", *spec.states), (*PLANT_STATES, *spec.states)
    differenced = central_differences(outputs, z)
    jc: np.ndarray | None = None
    if jacobian is not None:
        jc, dsig = np.zeros((CMD_ROWS + len(spec.states), z.shape[0])), np.zeros((len(spec.signals), z.shape[0]))
        jacobian(0.0, xp.copy(), ref.copy(), vp, ap, gp, kp, xc.copy(), sig, jc, dsig)
        wrong = mismatched(jc, rows, columns, outputs, z, first=differenced)
        _require(not wrong, spec, f"jacobian differs from central differences of rhs at the standard state: "
                 f"{'; '.join(wrong)}")
    if spec.reads is not None:
        left_out = undeclared(outputs, z, rows, columns, spec.reads, jc, differenced=differenced)
        _require(not left_out, spec, f"reads leaves out inputs that rhs reads at the standard state: "
                 f"{'; '.join(left_out)}")


def lookup_check(spec: ControllerSpec) -> None:
    """``check_controller`` without numba: what the registry runs once per spec when it is first looked up."""
    check_controller(spec, compiled=False)


def njit_with_callees(fn: Callable, memo: dict[int, Callable] | None = None) -> Callable:
    """``fn`` compiled with ``numba.njit``, the plain Python functions it calls through its globals compiled
    too (transitively), as ``auvctl.engine.bind`` compiles a controller into the closed loop (uncached)."""
    import numba

    memo = {} if memo is None else memo
    if id(fn) in memo:
        return memo[id(fn)]
    if not isinstance(fn, types.FunctionType):
        raise TypeError(f"{fn!r} is not a plain Python function: numba cannot compile it")
    g = dict(fn.__globals__)
    memo[id(fn)] = numba.njit(types.FunctionType(fn.__code__, g, fn.__name__, fn.__defaults__, fn.__closure__))
    for name in fn.__code__.co_names:  # filled before the first call, which is when numba compiles
        if isinstance(g.get(name), types.FunctionType) and g[name] is not fn:
            g[name] = njit_with_callees(g[name], memo)
    return memo[id(fn)]


def _compiled_outputs(spec: ControllerSpec, args: tuple) -> np.ndarray:
    """cmd, dxc and sig as ``spec.rhs`` compiled with numba writes them on ``args``; a ControllerCheckError
    with numba's message when it does not compile."""
    from numba.core.errors import NumbaError

    cmd, dxc, sig = np.full(2, np.nan), np.full(len(spec.states), np.nan), np.full(len(spec.signals), np.nan)
    try:
        njit_with_callees(spec.rhs)(*(a.copy() if isinstance(a, np.ndarray) else a for a in args), cmd, dxc, sig)
    except (NumbaError, TypeError) as exc:
        detail = "\n".join(line for line in str(exc).strip().splitlines() if line.strip())
        raise ControllerCheckError(
            f"controller '{spec.name}': rhs does not compile with numba (nopython mode), so the engine would run "
            f"it uncompiled, about 15x slower (docs/controllers.md, 'Compiling'): {type(exc).__name__}: {detail}"
        ) from exc
    return np.concatenate([cmd, dxc, sig])
