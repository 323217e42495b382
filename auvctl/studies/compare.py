"""Several controllers on one scenario: the same trajectory, disturbances and initial state.

``compare`` runs each controller (one failing does not stop the others), writes one log each when
asked, and returns the runs' records (run id: the controller) with each metric's ratio to a baseline run.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from auvctl.analysis.metrics import DEFAULT_TRANSIENT, METRICS
from auvctl.config.overlay import with_params
from auvctl.config.scenario import Scenario
from auvctl.controllers import get_controller
from auvctl.core.errors import AuvctlError
from auvctl.core.outcome import Status
from auvctl.io.names import file_names
from auvctl.result import Comparison, SimulationResult
from auvctl.studies.runs import Monitor, RunRequest, execute


def ratio(name: str, value: float | None, base: float | None) -> float | None:
    """value / base of metric ``name``, or None where either is missing, the base is zero, or the metric
    has no direction (``pos_err_max_time``: a ratio of times says nothing better or worse)."""
    if value is None or base is None or base == 0 or METRICS[name].lower_is_better is None:
        return None
    return value / base


def compare(
    scenario: Scenario,
    controllers: list[str],
    baseline: str | None = None,
    out_dir: Path | None = None,
    transient: float = DEFAULT_TRANSIENT,
    simulate_fn: Callable[[Scenario], SimulationResult] | None = None,
    search_dir: Path | None = None,
    overwrite: bool = False,
    tuned: dict[str, list[str]] | None = None,
    timeout: float | None = None,
    stop: Callable[[], str | None] | None = None,
    monitor: Monitor | None = None,
) -> Comparison:
    """Run ``scenario`` with each of ``controllers`` (see ``Scenario.with_controller`` for their gains).

    Logs go to ``out_dir/SCENARIO__CONTROLLER.h5`` when ``out_dir`` is given. ``baseline`` (default:
    the first controller) is the run the ratios divide by. Unknown names raise before anything runs;
    ``module:attribute`` references are looked for in ``search_dir`` first (the scenario's folder).
    Without ``overwrite``, existing logs in ``out_dir`` are an ``OutputError`` before anything runs.
    ``tuned`` maps a controller to tuned ``key.path=value`` overrides (``auvctl.config.overlay.with_params``).
    ``timeout``, ``stop`` and ``monitor`` apply to each run (``auvctl.studies.runs.RunRequest``;
    ``simulate_fn`` replaces its simulation). A run that raises (reason ``exception``) or whose log
    cannot be written (``log_write``) is a
    failed run, logged when it can be; the others still run. An interrupted run ends the comparison
    there (the runs so far are returned).
    """
    from auvctl.io.atomic import check_output, make_folder

    if not controllers:
        raise AuvctlError("no controllers to compare")
    if len(set(controllers)) != len(controllers):
        raise AuvctlError(f"a controller is listed twice in {', '.join(controllers)}")
    baseline = baseline or controllers[0]
    if baseline not in controllers:
        raise AuvctlError(f"the baseline '{baseline}' is not among the compared controllers ({', '.join(controllers)})")
    for name in controllers:
        get_controller(name, search_dir)
    logs: dict[str, Path] = {}
    if out_dir is not None:
        parts = file_names(controllers)  # distinct, even for names that sanitise alike
        logs = {name: Path(out_dir) / f"{scenario.name}__{parts[name]}.h5" for name in controllers}
        make_folder(out_dir)
        for path in logs.values():
            check_output(path, overwrite)
    tuned = tuned or {}
    unknown = sorted(set(tuned) - set(controllers))
    if unknown:
        raise AuvctlError(f"tuned values given for {', '.join(unknown)}, which is not among the compared controllers")
    scenarios = {}
    for name in controllers:
        try:
            scenarios[name] = (with_params(scenario, name, tuned[name], search_dir) if name in tuned
                               else scenario.with_controller(name))
        except AuvctlError as exc:
            raise AuvctlError(f"tuned values for {name}: {exc}") from None
    runs = []
    for name, sc in scenarios.items():  # a failing controller must not stop the others
        record = execute(RunRequest(sc, run_id=name, controller=name, log=logs.get(name), overwrite=overwrite,
                                    transient=transient, timeout=timeout, stop=stop, monitor=monitor,
                                    keep_result=True, simulate=simulate_fn))
        runs.append(record)
        if record.status is Status.INTERRUPTED:
            break
    base = next((r for r in runs if r.controller == baseline), None)
    ratios = {run.controller: {k: ratio(k, v, base.metrics.get(k) if base else None) for k, v in run.metrics.items()}
              for run in runs}
    return Comparison(scenario.name, baseline, transient, runs, ratios, {name: tuned[name] for name in tuned})
