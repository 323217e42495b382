"""Silence and footguns (issue 15): what the command line says while numba compiles, how a controller is
switched, how --set and --grid errors are blamed, re-runs and default paths, what validate recognises,
what compare shows, and how tuning and sweep statistics are printed. Through real subprocesses where
the console matters (stderr a pipe, as in CI)."""

from __future__ import annotations

import hashlib
import json
import os
import re
from functools import partial
from pathlib import Path

import pytest

import auvctl
from auvctl.analysis import render, sweep_stats
from auvctl.cli.sweep import EPILOG as SWEEP_EPILOG
from auvctl.config import reading
from auvctl.core.errors import ScenarioError, ScenarioErrors
from auvctl.result import HistoryRow
from tests.conftest import spawn_cli
from tests.paths import ROOT, SCENARIOS

ENV = {**{k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}, "COLUMNS": "80"}
CASE1, CASE2 = SCENARIOS / "paper_case1.yaml", SCENARIOS / "paper_case2.yaml"
COMPILING = re.compile(r"^compiling (\S+) on (\S+) \(once; cached\) \.\.\.$", re.M)
DONE = re.compile(r"^\.\.\. done in [0-9]+\.[0-9] s$", re.M)


cli = partial(spawn_cli, env=ENV, timeout=600)  # stdout and stderr as pipes (not terminals)


def error_text(*overrides: str, path: Path = CASE1, controller: str | None = None) -> str:
    with pytest.raises((ScenarioError, ScenarioErrors)) as exc:
        auvctl.load_scenario(path, list(overrides), controller=controller)
    return str(exc.value)


# ---------------------------------------------------------------------------------------------
# 1. Compiling is announced, a cache hit is silent


@pytest.mark.slow
def test_a_compile_is_announced_with_its_duration_and_a_cached_one_is_not(tmp_path):
    env = {**ENV, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    args = ("run", str(CASE2), "--set", "duration=2", "--out", str(tmp_path / "a.h5"), "--force", "--json")
    first = cli(*args, env=env)
    assert first.returncode == 0, first.stderr
    assert COMPILING.findall(first.stderr)[0] == ("neso_backstepping", "paper")
    assert DONE.search(first.stderr) and json.loads(first.stdout)["status"] == "success"
    lines = first.stderr.splitlines()
    assert lines.index("compiling neso_backstepping on paper (once; cached) ...") < lines.index(DONE.findall(
        first.stderr)[0])
    second = cli(*args, env=env)
    assert second.returncode == 0 and "compiling" not in second.stderr, second.stderr


def test_a_run_served_from_the_cache_prints_no_compile_line(tmp_path):
    args = ("run", str(CASE2), "--set", "duration=2", "--out", str(tmp_path / "a.h5"), "--force", "--json")
    first = cli(*args)  # compiles if this machine's cache is cold: then the lines are there
    assert first.returncode == 0 and (COMPILING.search(first.stderr) is None) == (DONE.search(first.stderr) is None)
    second = cli(*args)
    assert second.returncode == 0 and "compiling" not in second.stderr, second.stderr


def test_the_engine_calls_the_notice_only_inside_the_block():
    from auvctl.engine.bind import KERNEL_PARTS, CompileEvent, compile_notices

    seen: list[CompileEvent] = []
    with compile_notices(seen.append):
        auvctl.simulate(auvctl.load_scenario(CASE2, ["duration=1"]))  # cached (or compiled: events come in pairs)
    assert len(seen) % 2 == 0 and all(e.part in KERNEL_PARTS.values() for e in seen)
    assert [e.seconds is None for e in seen] == [True, False] * (len(seen) // 2)


# ---------------------------------------------------------------------------------------------
# 2. Switching controller


def test_controller_option_starts_from_the_new_controllers_defaults():
    sc = auvctl.load_scenario(CASE1, ["controller.gains.kT=2"], controller="smc")
    assert sc.controller.name == "smc" and sc.controller.gains.kT == 2.0
    assert sc.controller.gains.lam1 == auvctl.get_controller("smc").gains().lam1
    assert "--controller smcc: controller.name: unknown controller 'smcc'; did you mean 'smc'?" in error_text(
        controller="smcc")


def test_controller_option_takes_the_scenarios_own_section_for_it(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("name: s\ntrajectory:\n  pieces:\n"
                    "    - {type: line, start: [0, 0], velocity: [1, 0], duration: 10}\n"
                    "controller:\n  gains: {k1: 5}\ncontrollers:\n  smc:\n    gains: {kT: 3.5}\n")
    assert auvctl.load_scenario(path, controller="smc").controller.gains.kT == 3.5


def test_switching_the_name_by_set_leaves_out_the_old_gains_with_a_note():
    notes: list[str] = []
    sc = auvctl.load_scenario(CASE1, ["controller.name=smc"], notes=notes)
    assert sc.controller.name == "smc" and sc.controller.gains == auvctl.get_controller("smc").gains()
    (note,) = notes
    assert note.startswith("--set controller.name=smc: left out the file's neso_backstepping gains k1, k2, ")
    assert note.endswith("options beta_dot_in_rs, implicit_d_term, neso1_m1_scaling, which smc does not have "
                         "(--controller smc resets every gain and option)")
    # the gains the two controllers share stay (no_neso has the backstepping gains of neso_backstepping)
    shared = auvctl.load_scenario(CASE1, ["controller.name=no_neso", "controller.gains.k1=7"], notes=notes)
    assert shared.controller.gains.k1 == 7.0 and shared.controller.gains.k2 == auvctl.load_scenario(
        CASE1).controller.gains.k2


def test_an_unknown_gain_after_a_switch_hints_at_controller():
    assert error_text("controller.name=smc", "controller.gains.k1=3") == (
        "--set controller.gains.k1=3: controller.gains.k1: unknown key (hint: the controller is smc "
        "(--set controller.name=smc); --controller smc starts from its own gains and options)")


def test_the_cli_prints_the_switch_note_on_stderr(tmp_path):
    p = cli("validate", str(CASE1), "--set", "controller.name=smc")
    assert p.returncode == 0 and "controller smc" in p.stdout
    assert p.stderr.startswith("note: --set controller.name=smc: left out the file's neso_backstepping gains")
    assert len(p.stderr.splitlines()) == 1
    p = cli("validate", str(CASE1), "--controller", "smc")
    assert p.returncode == 0 and "controller smc" in p.stdout and p.stderr == ""


# ---------------------------------------------------------------------------------------------
# 3. --set errors name the option, with a did-you-mean at every level


@pytest.mark.parametrize(("override", "message"), [
    ("controler.name=x", "--set controler.name=x: controler: unknown key; did you mean 'controller'?"),
    ("integrator.metod=rk4", "--set integrator.metod=rk4: integrator.metod: unknown key; did you mean 'method'?"),
    ("trajectory.pieces.0.radiuss=5",
     "--set trajectory.pieces.0.radiuss=5: trajectory.pieces.0.radiuss: unknown key; did you mean 'radius'?"),
    ("disturbances.surge.1.amplitdue=1", "--set disturbances.surge.1.amplitdue=1: disturbances.surge.1.amplitdue: "
     "unknown key; did you mean 'amplitude'?"),
    ("controller.gains.k1x=1", "--set controller.gains.k1x=1: controller.gains.k1x: unknown key; did you mean 'k1'?"),
    ("controller.gains.k1=-3", "--set controller.gains.k1=-3: controller.gains.k1: Input should be greater than 0"),
    ("noequals", "--set noequals: is not key.path=value"),
])
def test_a_set_error_names_the_option(override, message):
    assert error_text(override) == message


def test_a_set_error_in_a_list_says_how_long_it_is():
    text = error_text("trajectory.pieces.3.duration=1")
    assert text == ("--set trajectory.pieces.3.duration=1: trajectory.pieces.3.duration: no such place in the "
                    "scenario (hint: trajectory.pieces is a list of 1 item(s))")


def test_a_file_typo_keeps_its_line_and_gets_a_did_you_mean(tmp_path):
    path = tmp_path / "t.yaml"
    path.write_text(CASE1.read_text().replace("\nduration:", "\nduratoin:"))
    line = next(i for i, text in enumerate(path.read_text().splitlines(), 1) if text.startswith("duratoin"))
    assert error_text(path=path) == f"{path}:{line}:1: duratoin: unknown key; did you mean 'duration'?"


def test_a_remus_parameter_typo_gets_a_did_you_mean():
    text = error_text("plant.params.X_uuu=1", path=SCENARIOS / "remus_case1.yaml")
    assert text.endswith("plant.params.X_uuu: unknown key; did you mean 'X_uu'?")


def test_a_sweep_file_typo_gets_a_did_you_mean(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(f"scenario: {CASE2}\nsead: 3\n")
    p = cli("validate", str(path))
    assert p.returncode == 2 and p.stderr == f"error: {path}:2:1: sead: unknown key; did you mean 'seed'?\n"


# ---------------------------------------------------------------------------------------------
# 4. Re-runs, default paths, missing folders


def test_the_readme_first_command_runs_twice(tmp_path):
    readme = (ROOT / "README.md").read_text()
    command = re.search(r"&& \.venv/bin/auvctl (run scenarios/paper_case1\.yaml[^\n]*)", readme).group(1)
    args = command.replace("scenarios/", f"{SCENARIOS}/").split()
    assert "--force" in args
    for _ in range(2):
        p = cli(*args, "--set", "duration=2", cwd=tmp_path)
        assert p.returncode == 0, p.stderr
    log = f"runs/paper_case1-{hashlib.sha256(b'duration=2').hexdigest()[:8]}.h5"  # --set: its own name
    assert (tmp_path / log).is_file()
    p = cli("run", str(CASE1), "--set", "duration=2", cwd=tmp_path)  # without --force: says how to go on
    assert p.returncode == 2
    assert p.stderr == (f"error: {log}: exists; not overwritten (hint: pass --force to overwrite it, "
                        "or choose another --out)\n")


def test_a_tuned_run_has_its_own_default_log_and_out_makes_folders(tmp_path):
    best = tmp_path / "best.yaml"
    best.write_text("controller: smc\nset:\n  - controller.gains.kT=0.7\n")
    p = cli("run", str(CASE1), "--set", "duration=2", "--params", str(best), cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    runs = tmp_path / "runs"
    assert [p.name for p in runs.iterdir() if p.suffix == ".h5"] == [
        f"paper_case1-tuned-{hashlib.sha256(b'duration=2').hexdigest()[:8]}.h5"]
    deep = tmp_path / "a" / "b" / "c.h5"
    p = cli("run", str(CASE1), "--set", "duration=2", "--out", str(deep))
    assert p.returncode == 0 and deep.is_file() and deep.with_suffix(".metrics.json").is_file(), p.stderr
    (tmp_path / "f").write_text("a file where a folder should be")
    p = cli("run", str(CASE1), "--set", "duration=2", "--out", str(tmp_path / "f" / "g" / "h.h5"))
    assert p.returncode == 2 and p.stderr.startswith("error: ") and not (tmp_path / "f" / "g").exists()


# ---------------------------------------------------------------------------------------------
# 5. Sweep keys and validate's file kinds


def test_the_sweep_help_example_key_is_a_real_key():
    (key,) = re.findall(r"--grid ([\w.]+)=", SWEEP_EPILOG)
    assert auvctl.load_scenario(CASE2, [f"{key}=0.6"]).disturbances.surge[1].amplitude == 0.6


def test_a_bad_grid_key_blames_the_grid_option(tmp_path):
    p = cli("sweep", str(CASE2), "--grid", "disturbances.items.0.amplitude=0.5,1,2", "--out", str(tmp_path / "s"))
    assert p.returncode == 2
    assert p.stderr == ("error: --grid disturbances.items.0.amplitude=0.5,1,2: disturbances.items: unknown key\n")
    p = cli("sweep", str(CASE2), "--grid", "guidance.kx=0.1,-1", "--out", str(tmp_path / "s"))
    assert p.stderr == "error: --grid guidance.kx=0.1,-1: guidance.kx: Input should be greater than 0\n"
    p = cli("sweep", str(CASE2), "--random", "guidance.kxx=uniform(0.1,0.2)", "--out", str(tmp_path / "s"))
    assert p.stderr == ("error: --random guidance.kxx=uniform(0.1,0.2): guidance.kxx: unknown key; "
                        "did you mean 'kx'?\n")
    assert not (tmp_path / "s").exists()


def test_a_bad_axis_in_a_sweep_file_blames_its_line(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(f"scenario: {CASE2}\ngrid:\n  guidance.kxx: [0.1, 0.2]\n")
    for command in ("validate", "sweep"):
        p = cli(command, str(path), "--out", str(tmp_path / "o")) if command == "sweep" else cli(command, str(path))
        assert p.returncode == 2
        assert p.stderr == (f"error: {path}:3:3: grid.guidance.kxx: guidance.kxx: unknown key; "
                            "did you mean 'kx'?\n"), p.stderr


def test_validate_recognises_sweep_and_tune_files():
    sweep = SCENARIOS / "sweeps" / "paper_case2_robustness.yaml"
    tune = ROOT / "results" / "tuned" / "smc.tune.yaml"
    p = cli("validate", str(CASE1), str(sweep), str(tune))
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert lines[1] == (f"{sweep}: ok: sweep of 'paper_case2', 160 runs (4 controller(s) x 4 grid point(s) "
                        "x 10 sample(s))")
    assert lines[2].startswith(f"{tune}: ok: tune of smc on 2 scenario(s), ")


def test_validate_reads_each_input_file_once(monkeypatch):
    from auvctl.cli.info import validate_file

    reads: list[str] = []
    real = reading.read_input
    def counted(path, *args, **kwargs):
        reads.append(str(path))
        return real(path, *args, **kwargs)

    monkeypatch.setattr(reading, "read_input", counted)
    sweep = SCENARIOS / "sweeps" / "paper_case2_robustness.yaml"
    validate_file(sweep, [], None, [])
    assert reads.count(str(sweep)) == 1 and len(reads) == len(set(reads)) == 2  # the sweep, then its scenario
    reads.clear()
    validate_file(CASE1, [], None, [])
    assert reads == [str(CASE1)]


# ---------------------------------------------------------------------------------------------
# 6. compare: --metrics, no ratio without a direction, tuned values shown


def test_compare_metrics_ratios_and_tuned_values(tmp_path):
    best = tmp_path / "best.yaml"
    best.write_text("controller: smc\nset:\n  - controller.gains.kT=0.7\n")
    args = ("compare", str(CASE2), "--set", "duration=10", "-c", "neso_backstepping,smc", "--params", str(best),
            "-m", "pos_err_max,pos_err_max_time", "--out", str(tmp_path / "c"), "--force")
    p = cli(*args, "--json")
    assert p.returncode == 0, p.stderr
    runs = json.loads(p.stdout)["runs"]
    assert [list(r["metrics"]) for r in runs] == [["pos_err_max", "pos_err_max_time"]] * 2
    assert runs[1]["ratios"]["pos_err_max_time"] is None and runs[1]["ratios"]["pos_err_max"] is not None
    assert [r["tuned"] for r in runs] == [None, ["controller.gains.kT=0.7"]]
    p = cli(*args)
    row = next(line for line in p.stdout.splitlines() if "tuned values" in line)
    assert [cell.strip() for cell in row.strip("│ ").split("│")] == ["tuned values", "", "-", "1 applied"]
    time_row = next(line for line in p.stdout.splitlines() if "pos_err_max_time" in line)
    assert "(x" not in time_row
    assert p.stdout.splitlines()[-1].endswith("; tuned: controller.gains.kT=0.7")
    p = cli("compare", str(CASE2), "-m", "pos_err_mx")
    assert p.returncode == 2 and "did you mean 'pos_err_max'?" in p.stderr


# ---------------------------------------------------------------------------------------------
# 7. Tune tables at 6 significant digits; sweep statistics on few runs flagged


def test_tune_tables_print_six_significant_digits():
    table = render.tuned_table("smc", "pos_err_max", {"controller.gains.kT": "0.2:10"},
                               {"controller.gains.kT": 0.1 + 0.2}, 1.0, 4, 4)
    assert table.rows == [["controller.gains.kT", "0.2:10", "0.3"]]
    rows = [HistoryRow(index=0, objective=1 / 3, penalised=False, params={"k": 2 / 3}, reasons=[], runs=[])]
    assert render.tune_history_table(Path("t"), rows).rows[0][:4] == ["0", "0.333333", "no", "0.666667"]
    assert render.tune_history(rows)[1][0][1] == repr(1 / 3)  # CSV keeps every digit


def test_sweep_statistics_on_few_runs_are_flagged(tmp_path):
    rows = [{"run_id": f"a/p000/s{s:04d}", "controller": "a", "point": 0, "sample": s, "grid": {}, "random": {},
             "status": "success", "reason": "", "message": "completed", "metrics": {"pos_err_max": float(s)},
             "log": None} for s in range(2)]
    (tmp_path / "manifest.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    p = cli("report", str(tmp_path), "--metrics", "pos_err_max", "--format", "json")
    assert p.returncode == 0, p.stderr
    assert p.stderr == (f"warning: 1 of 1 statistics rest on fewer than {sweep_stats.MIN_N} runs (smallest n = 2): "
                        "their p5, p95 and 95 % CI say little ('few_runs' in the JSON)\n")
    data = json.loads(p.stdout)
    assert data["min_n"] == sweep_stats.MIN_N and data["summaries"][0]["few_runs"] is True
