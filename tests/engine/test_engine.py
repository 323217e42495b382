"""The compiled engine: same trajectories as the pure-Python reference, fallback for plain-Python
controllers, compiled plugins in numba's subset, and a start-up that imports none of the heavy
libraries."""

from __future__ import annotations

import dataclasses
import re
import subprocess
import sys
import types

import numpy as np
import pytest

import auvctl
from auvctl.controllers import get_controller, temporary
from auvctl.controllers.smc import SMC, smc_rhs
from auvctl.engine.bind import CompileEvent, compile_notices
from auvctl.physics.lumped import PLANT_STATES
from tests.paths import SCENARIOS

SHORT = ["duration=3"]  # the start-up transient: the observer's fastest motion


def _states(r) -> np.ndarray:
    spec = auvctl.get_controller(r.controller["name"])
    cols = [r.signals["plant"][n] for n in PLANT_STATES] + [r.signals["controller"][n] for n in spec.states]
    return np.column_stack(cols)


@pytest.mark.parametrize("method", ["rk4", "rosenbrock"])
@pytest.mark.parametrize("controller", ["neso_backstepping", "no_neso", "smc"])
def test_compiled_equals_pure_python(controller, method):
    """The same kernels bound twice: RK4 agrees to 1e-9 (relative) at every log sample.

    Rosenbrock's finite-difference Jacobian divides any last-digit difference between compiled and
    interpreted arithmetic by its ~1e-8 increments; the runs take the same steps and agree to
    ~1e-7 (observed), checked at 1e-6.
    """
    sc = auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", [*SHORT, f"integrator.method={method}"])
    sc = sc.with_controller(controller)
    fast = auvctl.simulate(sc)
    slow = auvctl.simulate(sc.model_copy(update={"integrator": sc.integrator.model_copy(update={"compiled": False})}))
    assert fast.stats["compiled"] is True and slow.stats["compiled"] is False
    assert fast.ok and slow.ok
    a, b = _states(fast), _states(slow)
    scale = np.maximum(np.abs(b), 1.0)
    assert np.max(np.abs(a - b) / scale) < (1e-9 if method == "rk4" else 1e-6)
    assert fast.stats["n_steps"] == slow.stats["n_steps"]


CALLS = types.SimpleNamespace(n=0)


def _plain_python_rhs(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig):
    """The SMC law, counting its calls on a Python object: fine for Python, outside numba's subset."""
    CALLS.n += 1
    smc_rhs(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig)


def test_plain_python_controller_runs_uncompiled_with_a_notice(capfd):
    """The fallback is told through the compile notices, once, and the engine itself prints nothing."""
    spec = dataclasses.replace(SMC, name="engine_test_plain", rhs=_plain_python_rhs)
    events: list[CompileEvent] = []
    with temporary(spec), compile_notices(events.append):
        sc = auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", SHORT).with_controller(spec.name)
        r = auvctl.simulate(sc)
        again = auvctl.simulate(sc)
    assert r.ok and again.ok and r.stats["compiled"] is False and CALLS.n > 0
    told = [e.uncompiled for e in events if e.uncompiled is not None]
    assert len(told) == 1 and told[0].startswith(
        "controller 'engine_test_plain' is not in numba's subset; running it uncompiled (")
    assert all(e.failed for e in events if e.uncompiled is not None)
    out, err = capfd.readouterr()
    assert "numba" not in err and "numba" not in out
    reference = auvctl.simulate(sc.with_controller("smc"))
    np.testing.assert_allclose(r["errors/pos_err"], reference["errors/pos_err"], rtol=1e-9, atol=1e-12)


def test_plugin_in_the_numba_subset_is_compiled():
    spec = dataclasses.replace(SMC, name="engine_test_copy")
    with temporary(spec):
        r = auvctl.simulate(auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", SHORT).with_controller(spec.name))
    assert r.ok and r.stats["compiled"] is True


def test_radau_uses_the_compiled_closed_loop():
    sc = auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", [*SHORT, "integrator.method=radau"])
    fast = auvctl.simulate(sc)
    slow = auvctl.simulate(auvctl.load_scenario(
        SCENARIOS / "paper_case2.yaml", [*SHORT, "integrator.method=radau", "integrator.compiled=false"]))
    assert fast.stats["compiled"] is True and slow.stats["compiled"] is False
    np.testing.assert_allclose(fast["errors/pos_err"], slow["errors/pos_err"], rtol=1e-8, atol=1e-10)


HEAVY = ("numba", "scipy", "h5py", "matplotlib")


@pytest.mark.parametrize(
    "args", [["--help"], ["validate", str(SCENARIOS / "paper_case2.yaml")], ["controllers"], ["controllers", "--json"],
             ["vehicles"]]
)
def test_start_up_imports_no_heavy_library(args):
    code = (
        "import sys\n"
        "from auvctl.cli import app\n"
        f"sys.argv = ['auvctl', *{args!r}]\n"
        "try:\n    app()\nexcept SystemExit as exc:\n    assert not exc.code, exc.code\n"
        f"print('LOADED', [m for m in {HEAVY!r} if m in sys.modules])\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == "LOADED []"


def test_batch_cli_gives_the_metrics_of_run(tmp_path):
    """auvctl batch on two scenarios, two workers: the same metrics as auvctl run, in order."""
    import json

    from tests.conftest import invoke_cli

    files = []
    for name, duration in (("a", "20.0"), ("b", "30.0")):
        path = tmp_path / f"{name}.yaml"
        text = (SCENARIOS / "paper_case2.yaml").read_text()
        text = text.replace("duration: 400.0", f"duration: {duration}").replace("name: paper_case2", f"name: {name}")
        path.write_text(text)
        files.append(path)
    r = invoke_cli("batch", *map(str, files), "--workers", "2", "--json")
    assert r.returncode == 0, r.stderr
    runs = json.loads(r.stdout)["runs"]
    assert [run["scenario"] for run in runs] == ["a", "b"]
    for path, run in zip(files, runs, strict=True):
        single = invoke_cli("run", str(path), "--out", str(tmp_path / f"{run['scenario']}.h5"), "--json")
        assert json.loads(single.stdout)["metrics"] == run["metrics"]
    bad = invoke_cli("batch", str(files[0]), "--metrics", "pos_err_mx")
    assert bad.returncode == 2 and "did you mean 'pos_err_max'" in bad.stderr


# ---- the engine boundary: grouped arrays, named slots, the recorder, the paper vehicle as any other


def test_the_kernels_take_two_named_groups_of_arrays():
    from auvctl.engine.closed_loop import Params, Work
    from auvctl.engine.loop import ClosedLoop

    loop = ClosedLoop(auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", SHORT))
    assert isinstance(loop.params, Params) and isinstance(loop.work, Work)
    assert Params._fields == ("table", "dist", "cur", "noise", "vp_plant", "vp_model", "ap", "gp", "kp")
    assert Work._fields == ("ref", "xm", "cmd", "sig")
    for a in (*loop.params, *loop.work):
        assert isinstance(a, np.ndarray) and a.dtype == np.float64 and a.flags.c_contiguous
    assert loop.params.vp_plant.tolist() == [0.25, 0.2, 0.2, 20.0, 45.0, 30.0, 20.0, 40.0, 60.0]  # Table 2
    assert loop.work.sig.shape == (len(loop.spec.signals),)
    assert loop.bindings.name == "neso_backstepping@paper"  # no special case for the paper's plant


def test_slots_number_names_in_order_and_numba_reads_them_as_constants():
    import numba

    from auvctl.controllers import neso_backstepping as nb
    from auvctl.core.slots import slots

    s = slots("Demo", ("a", "z1", "D1"), start=10)
    assert (s.a, s.z1, s.D1) == (10, 11, 12)
    with pytest.raises(ValueError):
        slots("Bad", ("a", "a"))
    assert [nb.SIG[name] for name in nb.SIGNALS] == list(range(len(nb.SIGNALS)))
    assert nb.SIG.z1 == nb.SIGNALS.index("z1") == 17 and nb.BS.xi1 == nb.STATES_BS.index("xi1") == 6

    @numba.njit(cache=False)
    def write(sig, x):
        sig[s.D1 - 10] = x

    out = np.zeros(3)
    write(out, 2.5)
    assert out.tolist() == [0.0, 0.0, 2.5]


@pytest.mark.parametrize("compiled", [False, True])
def test_all_finite_agrees_with_numpy(compiled):
    """The kernels' step check (allocation-free) says what np.all(np.isfinite(x)) says."""
    from auvctl.engine.kernels.linalg import all_finite

    fn = pytest.importorskip("numba").njit(all_finite) if compiled else all_finite
    for x in ([], [1.0, -2.0], [1.0, np.nan], [np.inf, 0.0], [0.0, -np.inf], [1e308, 5e-324]):
        a = np.array(x, dtype=np.float64)
        assert fn(a) == bool(np.all(np.isfinite(a)))


def test_one_packer_every_field_in_order_booleans_as_0_1():
    from auvctl.controllers.neso_backstepping import NesoBacksteppingOptions
    from auvctl.physics.guidance import GuidanceParams

    assert GuidanceParams(kx=0.3, ky=0.4, u_min=0.5).to_array().tolist() == [0.3, 0.4, 0.5]
    opts = NesoBacksteppingOptions(beta_dot_in_rs=True, implicit_d_term=False, neso1_m1_scaling=True)
    assert opts.to_array().tolist() == [1.0, 0.0, 1.0] and opts.to_array().dtype == np.float64


def test_record_logs_every_signal_once():
    r = auvctl.simulate(auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", [*SHORT, "integrator.method=rk4"])
                        .with_controller("smc"))
    assert list(r.signals["controller"]) == ["s1", "s2", "r_s", "T_d", "tau_r_d"]  # no state; shared elsewhere
    assert "tau1" in r.signals["inputs"] and "gamma_e" in r.signals["guidance"] and "xe" in r.signals["errors"]


@pytest.mark.parametrize(("change", "message"), [
    ({"shared": ()}, "named like the simulator's own: xe (errors)"),  # guidance signals not declared
    ({"shared": SMC.shared + ("d1",)}, "declares as shared ['d1']"),  # not one of its signals
    ({"states": ("u",), "state_units": ("m/s",)}, "u (plant/measured)"),  # a state named like a plant state
])
def test_an_undeclared_duplicate_or_a_false_shared_name_is_an_error(change, message):
    """The engine's own check of the log's names (``controller_logged``, which ``ClosedLoop`` runs); such a spec
    is refused before, at its lookup, by the registry's conformance check."""
    from auvctl.controllers.check import ControllerCheckError
    from auvctl.core.registry import NonConformingError
    from auvctl.engine.loop import controller_logged

    spec = dataclasses.replace(SMC, name="engine_test_names", **change)
    with pytest.raises(ControllerCheckError, match=re.escape(message)):
        controller_logged(spec)
    with temporary(spec), pytest.raises(NonConformingError, match="engine_test_names"):
        get_controller(spec.name)


def test_the_paper_vehicle_is_an_ordinary_vehicle_reading_the_vehicle_section():
    from auvctl import vehicles
    from auvctl.vehicles.paper import PAPER

    sc = auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", [*SHORT, "vehicle.Xu=25.0"])
    assert sc.plant_params is sc.vehicle and sc.plant.params is None
    # the same vehicle registered without scenario_section takes its parameters from plant.params
    copy = dataclasses.replace(PAPER, name="engine_test_paper_copy", scenario_section=None)
    with vehicles.temporary(copy):
        other = auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", [
            *SHORT, "vehicle.Xu=25.0", "plant.vehicle=engine_test_paper_copy", "plant.params.Xu=25.0"])
        assert other.plant_params.Xu == 25.0
        a, b = auvctl.simulate(sc), auvctl.simulate(other)
    assert a.ok and b.ok
    np.testing.assert_array_equal(a["errors/pos_err"], b["errors/pos_err"])


def test_outcomes_are_enums_with_the_old_strings():
    from auvctl.core.outcome import Reason, Status

    r = auvctl.simulate(auvctl.load_scenario(SCENARIOS / "paper_case2.yaml",
                                             [*SHORT, "integrator.method=rk4", "integrator.max_steps=10"]))
    assert r.status is Status.FAILED and r.status == "failed"
    assert r.reason is Reason.STEP_BUDGET and r.reason == "step_budget"


@pytest.mark.parametrize("interval", [0.05, 0.3, 7.0, 50.0])
def test_segments_hold_exactly_the_log_samples_of_their_interval(interval):
    """Each segment [t0, t1) (the last one [t0, t1]) gets the sorted log samples inside it, none twice."""
    from auvctl.engine.loop import ClosedLoop
    from auvctl.simulation import log_times

    loop = ClosedLoop(auvctl.load_scenario(SCENARIOS / "paper_case2.yaml"))
    t_log = log_times(loop.t_end, interval)
    bps = loop.breakpoints()
    segs = loop.segments(t_log)
    for i, seg in enumerate(segs):
        t0, t1, last = bps[i], bps[i + 1], i == len(segs) - 1
        inside = (t_log >= t0 - 1e-12) & ((t_log <= t1 + 1e-12) if last else (t_log < t1 - 1e-12))
        assert np.array_equal(seg.log_index, np.flatnonzero(inside))
    assert np.array_equal(np.concatenate([s.log_index for s in segs]), np.arange(len(t_log)))


@pytest.mark.parametrize("controller", ["neso_backstepping", "smc", "los_pid"])
@pytest.mark.parametrize("sensors", [[], ["sensors.position=0.5", "sensors.heading=0.05"]])
def test_the_logged_guidance_is_of_the_true_state(controller, sensors):
    """errors/ and guidance/ are the guidance on the plant's true state, whether the recorder takes them from the
    controller's own signals (exact measurements, a controller that logs them) or evaluates them itself (noise:
    the controller saw the measurement; or a controller that logs none): the same arithmetic, so exactly (atan2
    to its last bit: compiled and numpy's libm differ by one there)."""
    r = auvctl.simulate(auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", [
        "duration=20", f"controller.name={controller}", *sensors]))
    assert r.ok
    np.testing.assert_array_equal(r["errors/xe"], r["plant/x"] - r["reference/xt"])
    np.testing.assert_array_equal(r["errors/ye"], r["plant/y"] - r["reference/yt"])
    np.testing.assert_array_equal(r["errors/pos_err"], np.hypot(r["errors/xe"], r["errors/ye"]))
    np.testing.assert_array_equal(r["guidance/u_e"], r["plant/u"] - r["guidance/u_d"])
    np.testing.assert_allclose(r["guidance/beta"], np.arctan2(r["plant/v"], r["plant/u"]), rtol=1e-15)  # libm's
