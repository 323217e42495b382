"""Failed and stopped runs are reported as such, logs are atomic, and output problems get clear errors.

The subprocess tests run ``python -m auvctl`` on short scenarios with numba's cache warm (the
first test warms it), so that their timing is dominated by process start-up, not compilation.
"""

from __future__ import annotations

import hashlib
import os
import random
import resource
import signal
import subprocess
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

import h5py
import numpy as np
import pytest

import auvctl
from auvctl.core.errors import OutputError
from auvctl.engine import drivers as integrators
from auvctl.io.atomic import TMP_SUFFIX, check_output, clean_stale_temporaries
from auvctl.io.log import read_log, write_log
from auvctl.simulation import simulate
from auvctl.studies.compare import compare
from tests.conftest import spawn_cli
from tests.paths import SCENARIOS

CASE2 = SCENARIOS / "paper_case2.yaml"


FINE = ("integrator.rtol=1e-8", "integrator.atol=1e-10")  # many small steps: chunks and budgets to run into


def short(*overrides: str, duration: float = 10.0):
    return auvctl.load_scenario(CASE2, [f"duration={duration}", *overrides])


cli = partial(spawn_cli, timeout=120)


def dataset_hashes(path: Path) -> dict[str, str]:
    """SHA-256 of every dataset's bytes, by name."""
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                out[name] = hashlib.sha256(np.ascontiguousarray(obj[()]).tobytes()).hexdigest()
        f.visititems(visit)
    return out


@pytest.fixture(scope="module")
def long_scenario(tmp_path_factory) -> Path:
    """Case 2 at a fine RK4 step: 8 million steps (about 20 s), long enough to be stopped mid-run."""
    sc = auvctl.load_scenario(CASE2, ["name=long_case2", "integrator.method=rk4", "integrator.step=5e-5"])
    path = tmp_path_factory.mktemp("long") / "long.yaml"
    path.write_text(sc.to_yaml())
    return path


# ---------------------------------------------------------------------------------------------
# Budgets and stops, in the library


@pytest.mark.parametrize("method", ["rosenbrock", "rk4"])
def test_results_do_not_depend_on_the_chunking(monkeypatch, method):
    whole = simulate(short(f"integrator.method={method}", *FINE))
    monkeypatch.setattr(integrators, "CHUNK_SECONDS", 0.0)  # chunks stay at 16 steps
    chunks = []
    pieces = simulate(short(f"integrator.method={method}", *FINE), progress=chunks.append)
    assert len(chunks) > 20 and chunks == sorted(chunks) and chunks[-1] == pytest.approx(10.0)
    for name in whole.names():
        np.testing.assert_array_equal(whole[name], pieces[name], err_msg=name)
    assert whole.stats["n_steps"] == pieces.stats["n_steps"] and whole.stats["n_rhs"] == pieces.stats["n_rhs"]


@pytest.mark.parametrize("method", ["rosenbrock", "rk4", "radau"])
def test_step_budget_fails_the_run_and_keeps_the_samples(method):
    r = simulate(short(f"integrator.method={method}", "integrator.max_steps=200", *FINE))
    assert (r.status, r.reason) == ("failed", "step_budget")
    assert r.stats["n_steps"] == 200
    assert "integrator.max_steps" in r.message and 0 < r.failure_time < 10
    assert 1 <= len(r.time) and r.time[-1] <= r.failure_time + 1e-9
    assert np.all(np.isfinite(r["plant/x"]))


@pytest.mark.parametrize("method", ["rosenbrock", "radau"])
def test_timeout_fails_the_run(method):
    r = simulate(short(f"integrator.method={method}", *FINE, duration=400.0), timeout=0.05)
    assert (r.status, r.reason) == ("failed", "timeout")
    assert "wall-clock budget of 0.05 s" in r.message and r.failure_time < 400


def test_stop_request_interrupts_with_the_data_so_far():
    reached = [0.0]
    r = simulate(short(duration=400.0), progress=reached.append, stop=lambda: "SIGTERM" if reached[-1] > 50 else None)
    assert (r.status, r.reason) == ("interrupted", "interrupted")
    assert r.message.startswith("interrupted by SIGTERM at t = ")
    assert 50 < r.failure_time < 400 and len(r.time) > 1000 and np.all(np.isfinite(r["plant/x"]))
    assert not r.ok


def test_stop_before_the_first_step_keeps_the_initial_state():
    r = simulate(short(), stop=lambda: "SIGINT")
    assert r.status == "interrupted" and len(r.time) == 1 and r.time[0] == 0.0


def test_compare_stops_at_an_interrupted_run(tmp_path):
    seen = []

    def simulate_fn(sc):
        seen.append(sc.controller.name)
        return simulate(sc, stop=lambda: "SIGINT" if len(seen) == 2 else None)

    comp = compare(short(), ["neso_backstepping", "no_neso", "smc"], out_dir=tmp_path, simulate_fn=simulate_fn)
    assert [r.status for r in comp.runs] == ["success", "interrupted"]
    assert read_log(comp.runs[1].log).status == "interrupted"
    assert not (tmp_path / "paper_case2__smc.h5").exists()


@pytest.mark.parametrize("overrides", [
    ("integrator.method=rk4", "integrator.step=2e-3"),  # beyond the observer's stability limit
    ("integrator.method=rk4", "integrator.step=1e-3", "controller.gains.g=80"),
    ("integrator.method=rosenbrock", "controller.gains.k1=1e12", "controller.gains.k2=1e12"),
])
def test_a_diverging_run_is_failed_and_keeps_only_finite_samples(overrides):
    r = simulate(short(*overrides))
    assert r.status == "failed" and r.reason in ("nonfinite", "step_size", "diverged"), r.message
    assert all(np.all(np.isfinite(r[f"plant/{x}"])) for x in ("x", "y", "psi", "u", "v", "r"))


# ---------------------------------------------------------------------------------------------
# Atomic logs and output checks, in the library


def test_existing_log_is_kept_without_overwrite(tmp_path):
    r = simulate(short(duration=1.0))
    path = write_log(r, tmp_path / "a.h5")
    before = path.read_bytes()
    with pytest.raises(OutputError, match="exists; not overwritten"):
        write_log(r, path, overwrite=False)
    with pytest.raises(OutputError, match="--force"):
        check_output(path)
    assert path.read_bytes() == before
    assert not list(tmp_path.glob(f".*{TMP_SUFFIX}"))
    write_log(r, path, overwrite=True)


def test_output_checks(tmp_path):
    with pytest.raises(OutputError, match="does not exist"):
        check_output(tmp_path / "missing" / "a.h5")
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError, match="is not a folder"):
        check_output(tmp_path / "file" / "a.h5")
    with pytest.raises(OutputError, match="is a folder"):
        check_output(tmp_path)
    assert check_output(tmp_path / "new.h5") == tmp_path / "new.h5"
    assert not list(tmp_path.glob(f".*{TMP_SUFFIX}"))


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_stale_temporaries_are_cleaned_and_live_ones_kept(tmp_path):
    stale = tmp_path / f".a.h5.{_dead_pid()}.abc{TMP_SUFFIX}"
    live = tmp_path / f".a.h5.{os.getpid()}.def{TMP_SUFFIX}"
    other = tmp_path / ".not-ours.tmp"
    for f in (stale, live, other):
        f.write_text("partial")
    write_log(simulate(short(duration=1.0)), tmp_path / "a.h5")
    assert not stale.exists() and live.exists() and other.exists()
    assert clean_stale_temporaries(tmp_path) == []


# ---------------------------------------------------------------------------------------------
# Through the command line, in subprocesses


def test_cli_step_budget_and_timeout_exit_3_with_distinct_reasons(tmp_path, long_scenario):
    r = cli("run", str(CASE2), "--out", str(tmp_path / "b.h5"), "--set", "integrator.max_steps=100")
    assert r.returncode == 3, r.stderr
    assert "step budget of 100 steps" in r.stderr and "Traceback" not in r.stderr
    with h5py.File(tmp_path / "b.h5") as f:
        assert (f.attrs["status"], f.attrs["reason"]) == ("failed", "step_budget")
        assert f.attrs["failure_time"] > 0 and '"n_steps": 100' in f.attrs["integrator"]
    r = cli("run", str(long_scenario), "--out", str(tmp_path / "t.h5"), "--timeout", "1")
    assert r.returncode == 3, r.stderr
    assert "wall-clock budget of 1 s" in r.stderr
    with h5py.File(tmp_path / "t.h5") as f:
        assert (f.attrs["status"], f.attrs["reason"]) == ("failed", "timeout")


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_ends_the_run_with_a_valid_interrupted_log(tmp_path, long_scenario, sig, code):
    log = tmp_path / "i.h5"
    p = subprocess.Popen([sys.executable, "-m", "auvctl", "run", str(long_scenario), "--out", str(log)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)  # past start-up, into the integration (about 20 s of work)
    p.send_signal(sig)
    _, stderr = p.communicate(timeout=30)  # a guard against a hang, not a speed check
    assert p.returncode == code, stderr
    assert "interrupted by " + sig.name in stderr
    back = read_log(log)
    assert back.status == "interrupted" and back.reason == "interrupted"
    assert 1 <= len(back.time) and back.time[-1] < 400.0  # stopped, not run to Case 2's end
    assert np.all(np.isfinite(back["plant/x"]))


def test_cli_existing_log_needs_force(tmp_path):
    log = tmp_path / "a.h5"
    assert cli("run", str(CASE2), "--out", str(log), "--set", "duration=1").returncode == 0
    before = log.read_bytes()
    r = cli("run", str(CASE2), "--out", str(log), "--set", "duration=2")
    assert r.returncode == 2 and "exists; not overwritten" in r.stderr and "--force" in r.stderr
    assert log.read_bytes() == before
    r = cli("run", str(CASE2), "--out", str(log), "--set", "duration=2", "--force")
    assert r.returncode == 0, r.stderr
    assert read_log(log).time[-1] == 2.0


def test_cli_output_folder_errors_exit_2(tmp_path):
    r = cli("run", str(CASE2), "--set", "duration=2", "--out", str(tmp_path / "new" / "sub" / "a.h5"))
    assert r.returncode == 0 and (tmp_path / "new" / "sub" / "a.h5").is_file(), r.stderr  # parents made
    (tmp_path / "file").write_text("x")
    r = cli("run", str(CASE2), "--out", str(tmp_path / "file" / "a.h5"))
    assert r.returncode == 2 and "is not a folder" in r.stderr
    try:  # a folder nobody may write in, root included (tests here may run as root)
        fd, probe = tempfile.mkstemp(dir="/sys")
    except OSError:
        r = cli("run", str(CASE2), "--out", "/sys/auvctl-test.h5")
        assert r.returncode == 2 and "cannot write in /sys" in r.stderr, r.stderr
        assert not Path("/sys/auvctl-test.h5").exists()
    else:
        os.close(fd)
        os.unlink(probe)
        pytest.skip("/sys is writable here: no read-only folder to test with")


def _small_file_limit() -> None:
    """In the child: files may not grow past 20 kB; writing more fails with EFBIG (not SIGXFSZ)."""
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))


def test_full_disk_exits_3_and_leaves_nothing_at_the_final_path(tmp_path):
    log = tmp_path / "full.h5"
    r = cli("run", str(CASE2), "--out", str(log), "--set", "duration=60", preexec_fn=_small_file_limit)
    assert r.returncode == 3, r.stderr
    assert "writing failed" in r.stderr and "Traceback" not in r.stderr
    assert not log.exists()
    assert not list(tmp_path.glob(f".*{TMP_SUFFIX}"))


def test_same_scenario_twice_gives_bit_identical_datasets(tmp_path):
    for name in ("a.h5", "b.h5"):
        assert cli("run", str(CASE2), "--out", str(tmp_path / name), "--set", "duration=30").returncode == 0
    a, b = dataset_hashes(tmp_path / "a.h5"), dataset_hashes(tmp_path / "b.h5")
    assert len(a) > 50 and a == b


def test_sigkill_at_random_moments_never_leaves_an_unreadable_log(tmp_path):
    """20 seeded trials: kill ``auvctl run --force`` at a random moment; the final path holds either
    nothing or a complete log; the next run removes the killed runs' temporary files."""
    log = tmp_path / "k.h5"
    args = [sys.executable, "-m", "auvctl", "run", str(CASE2), "--out", str(log), "--force", "--set", "duration=60"]
    start = time.perf_counter()
    subprocess.run(args, check=True, capture_output=True, timeout=120)
    typical = time.perf_counter() - start
    log.unlink()
    rng = random.Random(20261213)
    outcomes = {"none": 0, "complete": 0}
    for _ in range(20):
        p = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(rng.uniform(0.3, 1.1) * typical)
        p.kill()
        p.wait()
        if log.exists():
            back = read_log(log)  # raises LogError if damaged
            assert back.status == "success" and back.time[-1] == 60.0
            outcomes["complete"] += 1
        else:
            outcomes["none"] += 1
    assert sum(outcomes.values()) == 20
    subprocess.run(args, check=True, capture_output=True, timeout=120)
    assert read_log(log).ok
    assert not list(tmp_path.glob(f".*{TMP_SUFFIX}"))


def test_first_nonfinite_finds_what_isfinite_finds_sums_that_overflow_included():
    """``first_nonfinite`` (a sum per array) against ``np.isfinite`` entry by entry: NaN, +-inf, both infinities
    (their sum NaN), finite values whose sum overflows (1e308 + 1e308), integer rows (saturation flags), empty."""
    from auvctl.simulation import first_nonfinite

    rng = np.random.default_rng(7)
    specials = [np.nan, np.inf, -np.inf]
    for trial in range(300):
        arrays = [rng.normal(size=int(rng.integers(0, 50))) * 10.0 ** rng.integers(0, 308) for _ in range(5)]
        arrays.append(np.ones(4, dtype=np.int8))
        for k in rng.choice(len(arrays) - 1, size=int(rng.integers(0, 3)), replace=False):
            if len(arrays[k]):
                where = rng.integers(len(arrays[k]), size=2)
                arrays[k][where] = rng.choice(specials, 2)
        if trial % 3 == 0:
            arrays.insert(int(rng.integers(len(arrays))), np.full(3, 1e308))  # a finite array whose sum is inf
        naive = next((k for k, x in enumerate(arrays) if not np.all(np.isfinite(x))), None)
        assert first_nonfinite(arrays) == naive, trial
    assert first_nonfinite([np.array([np.inf, -np.inf])]) == 0 and first_nonfinite([]) is None
