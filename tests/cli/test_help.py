"""Every example in a command's ``--help`` epilog pastes into bash and parses as that command (issue 25
item 5): ``bash -n`` finds no syntax error (``uniform(-5,5)`` must be quoted), and click accepts its
options and arguments. The cheap ones then run as written, in order, in one scratch folder (so that
``report runs/paper_case1.h5`` reads what ``run`` wrote); ``NOT_RUN`` lists the others, each with the
reason it is not run (minutes-long studies, a Dask scheduler, files a user has). The README's and the
docs' examples run in the docs test (tests/project/test_docs.py)."""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
import typer.main

from auvctl.cli import COMMANDS, app_for
from tests.paths import ROOT

EXAMPLES = [(function.__name__, line.strip()) for function, epilog in COMMANDS
            for line in epilog.splitlines() if line.strip().startswith("auvctl ")]


SWEEP_EXAMPLE = ("auvctl sweep scenarios/paper_case2.yaml --grid disturbances.surge.1.amplitude=0.3,0.6,0.9 "
                 "--random 'initial_state.x=uniform(-5,5)' --samples 10 --seed 1 -c neso_backstepping,smc")
TUNE_EXAMPLE = ("auvctl tune scenarios/paper_case2.yaml -c smc -p controller.gains.kT=0.2:10:log "
                "-p controller.gains.lam1=0.1:10:log --objective pos_err_rms_after --constraint 'sat_frac_tau_r<=0.1' "
                "--budget 40 --seed 1 --out runs/tune/smc")
NOT_RUN = {  # example -> why it is not run here (it is parsed above all the same)
    "auvctl compare scenarios/paper_case2.yaml -m pos_err_rms_after,effort_T --tuned runs/tuned":
        "needs runs/tuned, one tune per controller (minutes; tests/cli/test_tune.py runs --tuned on a short tune)",
    "auvctl validate my.yaml --set duration=60": "my.yaml is the user's own scenario",
    "auvctl report runs/case1.h5 --baseline baseline/case1.metrics.json --max-regression 5% --abs-tolerance 0.001":
        "a log and a baseline the user made (the README's CI example is run by tests/project/test_docs.py)",
    "auvctl batch scenarios/*.yaml --workers 2 --json":
        "every shipped scenario, the 690 s lawnmower and the noisy REMUS run among them (about 20 s), and "
        "remus_current_noise ships failing on purpose (exit 3)",
    "auvctl sweep scenarios/sweeps/paper_case2_robustness.yaml": "160 runs (18 s on the project's 2-core machine)",
    SWEEP_EXAMPLE: "60 runs of the 400 s Case 2 (about 10 s); tests/studies/test_sweep.py runs small sweeps",
    "auvctl sweep study.yaml --resume --executor dask --scheduler tcp://10.0.0.5:8786":
        "a user's sweep file and a Dask scheduler at an address of theirs",
    "auvctl report runs/sweeps/paper_case2_robustness": "reads the 160-run sweep above, which is not run",
    "auvctl tune results/tuned/smc.tune.yaml": "40 parameter sets on two training scenarios (minutes)",
    TUNE_EXAMPLE: "40 parameter sets of the 400 s Case 2 (tests/cli/test_tune.py runs short tunes)",
    "auvctl tune results/tuned/smc.tune.yaml --executor dask --scheduler tcp://10.0.0.5:8786":
        "a Dask scheduler at an address of the user's, and the tune above",
    "auvctl run scenarios/paper_case2.yaml --params runs/tune/smc/best.yaml": "reads the tune above, not run",
    "auvctl compare scenarios/remus_case2.yaml --tuned runs/tuned": "needs runs/tuned, as above",
}
EXIT = {  # a run example's exit status other than 0: a check's verdict on the logs the examples before it wrote
    "auvctl report 'runs/*.h5' --fail-if 'pos_err_max>10' --fail-if 'sat_frac_tau_r>=0.1'": 1,
    "auvctl report 'runs/*.h5' --fail-if 'pos_err_max>10' --junit junit.xml --format markdown "
    ">> $GITHUB_STEP_SUMMARY": 1,
}


def test_every_command_has_examples_here():
    assert {name for name, _ in EXAMPLES} == {function.__name__ for function, _ in COMMANDS}


@pytest.mark.parametrize(("name", "line"), EXAMPLES, ids=[line for _, line in EXAMPLES])
def test_example_is_bash_and_parses(name, line):
    p = subprocess.run(["bash", "-n", "-c", line], capture_output=True, text=True, timeout=30)
    assert p.returncode == 0, p.stderr
    words = shlex.split(line)
    words = words[:next((i for i, w in enumerate(words) if w[:1] in "|>"), len(words))]  # the shell's part off
    assert words[0] == "auvctl"
    group = typer.main.get_command(app_for(words[1:]))
    sub = group.get_command(None, words[1])  # type: ignore[arg-type]
    assert sub is not None, words[1]
    sub.make_context(words[1], words[2:])  # raises a UsageError on an unknown option or a missing argument


def test_the_lists_name_examples_and_most_run():
    lines = {line for _, line in EXAMPLES}
    assert not set(NOT_RUN) - lines and not set(EXIT) - lines, "entries for examples no epilog has"
    assert not set(EXIT) & set(NOT_RUN) and len(NOT_RUN) <= len(lines) // 2


@pytest.fixture(scope="module")
def scratch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The examples' working folder: the repository's scenarios/ and results/ linked (read only)."""
    folder = tmp_path_factory.mktemp("examples")
    for name in ("scenarios", "results"):
        (folder / name).symlink_to(ROOT / name, target_is_directory=True)
    return folder


@pytest.mark.slow  # about 40 s on a 2-core machine with a warm numba cache
@pytest.mark.parametrize("line", [line for _, line in EXAMPLES if line not in NOT_RUN])
def test_example_runs_as_written(line, scratch):
    """The example exits 0 (or as ``EXIT`` says); run with the ones before it (a report reads their logs)."""
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
           "MPLBACKEND": "Agg", "GITHUB_STEP_SUMMARY": str(scratch / "step-summary.md")}
    env.pop("AUVCTL_ALLOW_PLUGINS", None)
    p = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", line], cwd=scratch, env=env, capture_output=True,
                       text=True, timeout=600)
    assert p.returncode == EXIT.get(line, 0), f"{line}\n--- stdout\n{p.stdout[-3000:]}\n--- stderr\n{p.stderr[-3000:]}"
