"""How ``auvctl.engine.bind`` compiles: one shared copy of each callee per controller and plant, and
numba's wrappers only where Python calls in (each costs a cold compile its own lowering, optimisation
and machine code), and the kernels compiled once for every pair, with the closed loop passed as a
first-class function. Only the last test compiles: numba compiles on a dispatcher's first call."""

from __future__ import annotations

import numpy as np
import pytest

from auvctl.controllers import get_controller
from auvctl.engine.bind import KERNEL_LOOPS, Bindings, bind, first_class_dispatcher, pair_independent, source_hash
from auvctl.engine.closed_loop import (
    closed_loop_jacobian,
    closed_loop_rhs,
    differenced,
)
from auvctl.engine.kernels.record import record_run
from auvctl.engine.kernels.rk4 import rk4_run
from auvctl.engine.kernels.rosenbrock import ros_run
from auvctl.engine.kernels.sampled import sampled_run
from auvctl.vehicles import get_vehicle
from tests.paths import SCENARIOS

pytest.importorskip("numba")
CASE2 = SCENARIOS / "paper_case2.yaml"


@pytest.fixture(scope="module")
def bindings() -> Bindings:
    """The paper's controller on the paper's vehicle, with their Jacobians."""
    spec, vehicle = get_controller("neso_backstepping"), get_vehicle("paper")
    return Bindings(spec.name, spec.rhs, vehicle.name, vehicle.rhs, spec.jacobian, vehicle.jacobian)


@pytest.fixture(scope="module")
def smc_bindings() -> Bindings:
    """Another controller on the same vehicle (it gives no Jacobian)."""
    spec, vehicle = get_controller("smc"), get_vehicle("paper")
    return Bindings(spec.name, spec.rhs, vehicle.name, vehicle.rhs, spec.jacobian, vehicle.jacobian)


def callee(kernel, name: str):
    """The copy that the (compiled) ``kernel`` calls as ``name``."""
    return getattr(kernel, "py_func", kernel).__globals__[name]


def test_entry_points_have_the_python_wrapper_only(bindings):
    for fn in (ros_run, record_run):
        options = bind(fn, bindings, compiled=True).kernel.targetoptions
        assert options["no_cpython_wrapper"] is False and options["no_cfunc_wrapper"] is True, fn.__name__
    options = bind(closed_loop_rhs, bindings, compiled=True).targetoptions
    assert options["no_cpython_wrapper"] is False and options["no_cfunc_wrapper"] is True


def test_callees_have_no_wrapper_and_are_shared_by_the_kernels(bindings):
    ros, record = bind(ros_run, bindings, compiled=True), bind(record_run, bindings, compiled=True)
    shared, _ = ros.loops
    assert record.loops == (shared,)  # compiled (and cached) once for both kernels
    for fn in (callee(shared, "controller_arrays"), callee(ros.kernel, "ros_step"),
               callee(ros.kernel, "grouped_jacobian")):
        assert fn.targetoptions["no_cpython_wrapper"] is True and fn.targetoptions["no_cfunc_wrapper"] is True


def test_the_closed_loop_a_kernel_takes_is_first_class_with_the_c_wrapper_only(bindings):
    for loop in bind(ros_run, bindings, compiled=True).loops:  # the closed loop and its Jacobian
        assert isinstance(loop, first_class_dispatcher()) and "first_class_" in loop.py_func.__qualname__
        assert loop.targetoptions["no_cpython_wrapper"] is True and loop.targetoptions["no_cfunc_wrapper"] is False
        assert loop.targetoptions["nopython"] is True  # as numba.njit: outside numba's subset fails, never object mode
    sampled = bind(sampled_run, bindings, compiled=True)
    assert [f.py_func.__name__ for f in sampled.loops] == ["controller_eval", "plant_arrays"]


def test_the_closed_loop_called_from_python_is_its_own_copy_with_the_wrapper(bindings):
    entry = bind(closed_loop_rhs, bindings, compiled=True)
    (inner,) = bind(record_run, bindings, compiled=True).loops
    assert entry is not inner and "entry_" in entry.py_func.__qualname__
    assert entry.targetoptions["no_cpython_wrapper"] is False and inner.targetoptions["no_cpython_wrapper"] is True


def test_the_kernels_are_shared_by_every_pair_and_the_closed_loop_is_not(bindings, smc_bindings):
    for fn in (rk4_run, ros_run, sampled_run, record_run):
        one, other = bind(fn, bindings, compiled=True), bind(fn, smc_bindings, compiled=True)
        assert one.kernel is other.kernel, fn.__name__
        assert not set(one.loops) & set(other.loops), fn.__name__
    assert "neso_backstepping" not in bind(ros_run, bindings, compiled=True).kernel.py_func.__qualname__


def test_what_reaches_neither_bound_name_is_one_copy_for_every_pair_and_kernel(bindings, smc_bindings):
    """Only the closed loop's glue names its pair: the plant, the physics and a controller's law are compiled
    (and cached) once, the recorder's guidance_eval being the controller's."""
    from auvctl.engine.closed_loop import controller_arrays, plant_arrays
    from auvctl.physics.guidance import guidance_eval

    assert not pair_independent(controller_arrays) and not pair_independent(plant_arrays)
    assert pair_independent(guidance_eval) and pair_independent(bindings.controller_rhs)
    one, other = (bind(ros_run, b, compiled=True).loops[0] for b in (bindings, smc_bindings))
    plant_one, plant_other = callee(one, "plant_arrays"), callee(other, "plant_arrays")
    assert plant_one is not plant_other
    for name in ("PLANT_RHS", "disturbance_eval", "current_eval"):
        assert callee(plant_one, name) is callee(plant_other, name), name
    assert "__shared_" in callee(plant_one, "PLANT_RHS").py_func.__qualname__
    law = callee(callee(callee(one, "controller_arrays"), "CONTROLLER_RHS"), "backstepping_law")
    assert callee(law, "guidance_eval") is callee(bind(record_run, bindings, compiled=True).kernel, "guidance_eval")


def test_the_kernels_source_hash_names_no_pair_and_the_closed_loops_does(bindings, smc_bindings):
    kernels = list(KERNEL_LOOPS)
    assert source_hash(kernels, {}) == source_hash(kernels, {})
    loops = [closed_loop_rhs]
    assert source_hash(loops, bindings.globals()) != source_hash(loops, smc_bindings.globals())


def test_the_reference_is_the_kernel_itself_with_the_python_closed_loop(bindings):
    ref = bind(ros_run, bindings, compiled=False)
    assert ref.kernel is ros_run and not ref.compiled
    loop, jac = ref.loops
    assert loop.__code__ is closed_loop_rhs.__code__ and jac.__code__ is closed_loop_jacobian.__code__
    assert callee(loop, "controller_arrays").__globals__["CONTROLLER_RHS"] is bindings.controller_rhs
    assert jac.__globals__["CONTROLLER_JAC"] is bindings.controller_jacobian


def test_a_pair_that_gives_no_jacobian_takes_one_shared_stub(bindings, smc_bindings):
    """smc gives none: the kernel takes ``differenced`` in place of the closed loop's Jacobian (it differences),
    one compiled copy for every such pair, so no pair compiles a Jacobian it never calls."""
    assert not smc_bindings.analytic and bindings.analytic
    _, jac = bind(ros_run, smc_bindings, compiled=False).loops
    assert jac.__code__ is differenced.__code__
    los_pid = get_controller("los_pid")
    other = Bindings(los_pid.name, los_pid.rhs, "paper", get_vehicle("paper").rhs, los_pid.jacobian,
                     get_vehicle("paper").jacobian)
    one, two = (bind(ros_run, b, compiled=True).loops[1] for b in (smc_bindings, other))
    assert one is two and "__first_class_shared_" in one.py_func.__qualname__
    assert bind(ros_run, bindings, compiled=True).loops[1] is not one


def test_a_second_pair_reuses_the_compiled_kernel(bindings, smc_bindings):
    """Two pairs through the compiled Rosenbrock kernel: one signature of it (the closed loop is typed by its
    signature, not by which function it is), one per pair of the closed loop."""
    import auvctl

    for name in ("neso_backstepping", "smc"):
        sc = auvctl.load_scenario(CASE2, ["duration=0.2", f"controller.name={name}"])
        assert auvctl.simulate(sc).stats["compiled"]
    assert len(bind(ros_run, bindings, compiled=True).kernel.signatures) == 1
    for b in (bindings, smc_bindings):
        assert len(bind(ros_run, b, compiled=True).loops[0].signatures) == 1


def test_source_hash_follows_every_edit_of_a_file_it_compiles_from(tmp_path):
    """The hash reads the source files whole: any edit of one (numba's cache is stale after any edit too)
    changes it; a function without a file (a notebook cell) is hashed by its bytecode."""
    import importlib.util

    path = tmp_path / "plugin_rhs.py"
    path.write_text("def rhs(x):\n    return 2.0 * x\n")
    spec = importlib.util.spec_from_file_location("plugin_rhs", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    before = source_hash([module.rhs], {})
    assert source_hash([module.rhs], {}) == before
    path.write_text("def rhs(x):\n    return 2.0 * x  # an edit\n")
    assert source_hash([module.rhs], {}) != before
    cell: dict = {}
    exec(compile("def rhs(x):\n    return 3.0 * x\n", "<cell>", "exec"), cell)
    other: dict = {}
    exec(compile("def rhs(x):\n    return 4.0 * x\n", "<cell>", "exec"), other)
    assert source_hash([cell["rhs"]], {}) != source_hash([other["rhs"]], {})


def test_a_warm_run_asks_numba_for_no_first_class_compile_result(monkeypatch, bindings):
    """A kernel's call asks for each first-class argument's compile result twice (its wrapper's address, its
    code's); after a run, the dispatchers answer from their memo: the next run asks numba's own lookup (~17 us
    each, 34 a Case-2 run) nothing, and a signature object not seen before is looked up, once."""
    from numba.core.registry import CPUDispatcher

    import auvctl

    sc = auvctl.load_scenario(CASE2, ["duration=20"])
    auvctl.simulate(sc)
    asked = []
    own = CPUDispatcher.get_compile_result

    def counting(self, sig):
        asked.append(self.py_func.__qualname__)
        return own(self, sig)

    monkeypatch.setattr(CPUDispatcher, "get_compile_result", counting)
    first = auvctl.simulate(sc)
    assert first.ok and not [q for q in asked if "first_class" in q or "_on_pattern_" in q], asked
    rhs = bind(ros_run, bindings, compiled=True).loops[0]
    assert isinstance(rhs, first_class_dispatcher())
    (signature,) = rhs.nopython_signatures
    from numba.core import typing

    again = typing.signature(signature.return_type, *signature.args)  # equal, another object
    assert rhs.get_compile_result(again) is rhs.get_compile_result(again) is own(rhs, signature)
    assert asked.count(rhs.py_func.__qualname__) == 1


def test_a_warm_run_asks_llvm_for_no_first_class_address_and_the_remembered_ones_are_llvms(monkeypatch, bindings):
    """The compile results' libraries remember each function's address (``remember_addresses``): after a run, the
    next asks LLVM's engine for none (34 lookups of ~19 us a Case-2 run before), and every address a library
    remembers is the one LLVM gives, the run's signals the same."""
    from numba.core import codegen

    import auvctl

    sc = auvctl.load_scenario(CASE2, ["duration=20"])
    first = auvctl.simulate(sc)
    rhs = bind(ros_run, bindings, compiled=True).loops[0]
    library = rhs.get_compile_result(rhs.nopython_signatures[0]).library
    remembered = library.get_pointer_to_function.__closure__  # the memo's cells: its lookup and its addresses
    addresses = next(c.cell_contents for c in remembered if isinstance(c.cell_contents, dict))
    assert addresses and all(a == codegen.JITCodeLibrary.get_pointer_to_function(library, n) > 0
                             for n, a in addresses.items())
    asked = []
    own = codegen.JITCodeLibrary.get_pointer_to_function
    monkeypatch.setattr(codegen.JITCodeLibrary, "get_pointer_to_function",
                        lambda self, name: asked.append(name) or own(self, name))
    again = auvctl.simulate(sc)
    assert again.ok and not [n for n in asked if "first_class" in n or "_on_pattern_" in n], asked
    assert all(np.array_equal(again.signals[g][k], x) for g, sig in first.signals.items() for k, x in sig.items())
