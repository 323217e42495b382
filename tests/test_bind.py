"""How ``auvctl.engine.bind`` compiles: one shared copy of each callee per controller and plant, and
numba's wrappers only where Python calls in (each costs a cold compile its own lowering, optimisation
and machine code). None of these tests compiles anything: numba compiles on a dispatcher's first call."""

from __future__ import annotations

import pytest

from auvctl.controllers import get_controller
from auvctl.engine.bind import Bindings, bind
from auvctl.engine.closed_loop import closed_loop_rhs
from auvctl.engine.kernels.record import record_run
from auvctl.engine.kernels.rosenbrock import ros_run
from auvctl.vehicles import get_vehicle

pytest.importorskip("numba")


@pytest.fixture(scope="module")
def bindings() -> Bindings:
    """The paper's controller on the paper's vehicle."""
    spec, vehicle = get_controller("neso_backstepping"), get_vehicle("paper")
    return Bindings(spec.name, spec.rhs, vehicle.name, vehicle.rhs)


def callee(kernel, name: str):
    """The compiled copy that the compiled ``kernel`` calls as ``name``."""
    return kernel.py_func.__globals__[name]


def test_entry_points_have_the_python_wrapper_only(bindings):
    for fn in (ros_run, record_run, closed_loop_rhs):
        options = bind(fn, bindings, compiled=True).targetoptions
        assert options["no_cpython_wrapper"] is False and options["no_cfunc_wrapper"] is True, fn.__name__


def test_callees_have_no_wrapper_and_are_shared_by_the_kernels(bindings):
    ros, record = bind(ros_run, bindings, compiled=True), bind(record_run, bindings, compiled=True)
    shared = callee(ros, "closed_loop_rhs")
    assert callee(record, "closed_loop_rhs") is shared  # compiled (and cached) once for both kernels
    for fn in (shared, callee(shared, "controller_arrays"), callee(ros, "ros_step"), callee(ros, "jacobian")):
        assert fn.targetoptions["no_cpython_wrapper"] is True and fn.targetoptions["no_cfunc_wrapper"] is True


def test_the_closed_loop_called_from_python_is_its_own_copy_with_the_wrapper(bindings):
    entry = bind(closed_loop_rhs, bindings, compiled=True)
    inner = callee(bind(record_run, bindings, compiled=True), "closed_loop_rhs")
    assert entry is not inner and "entry_" in entry.py_func.__qualname__
    assert entry.targetoptions["no_cpython_wrapper"] is False and inner.targetoptions["no_cpython_wrapper"] is True
