"""Several controllers on one scenario: the same trajectory, disturbances and initial state.

``compare`` runs each controller (one failing does not stop the others), writes one log each when
asked, and returns the runs' records (run id: the controller) with each metric's ratio to a baseline run.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from auvctl.analysis.metrics import DEFAULT_TRANSIENT, compute_metrics
from auvctl.config.overlay import with_params
from auvctl.config.scenario import Scenario
from auvctl.controllers import get_controller
from auvctl.core.errors import AuvctlError, OutputError
from auvctl.core.outcome import Reason, Status
from auvctl.io.names import safe_name
from auvctl.result import RunRecord, SimulationResult


@dataclass
class Comparison:
    """All runs of one comparison, in the order asked for (each keeps its result, None if it raised),
    the baseline's name, and by controller each metric's ratio to the baseline's."""

    scenario: str
    baseline: str
    transient: float
    runs: list[RunRecord]
    ratios: dict[str, dict[str, float | None]]

    @property
    def all_ok(self) -> bool:
        """True when every run succeeded."""
        return all(r.ok for r in self.runs)

    def to_dict(self) -> dict:
        """JSON-able summary (no signals)."""
        return {
            "scenario": self.scenario,
            "baseline": self.baseline,
            "transient": self.transient,
            "runs": [
                {
                    "controller": r.controller, "status": r.status, "reason": r.reason or "", "message": r.message,
                    "log": None if r.log is None else str(r.log), "metrics": r.metrics,
                    "ratios": self.ratios[r.controller],
                }
                for r in self.runs
            ],
        }


def ratio(value: float | None, base: float | None) -> float | None:
    """value / base, or None where either is missing or the base is zero."""
    if value is None or base is None or base == 0:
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
    overwrite: bool = True,
    tuned: dict[str, list[str]] | None = None,
) -> Comparison:
    """Run ``scenario`` with each of ``controllers`` (see ``Scenario.with_controller`` for their gains).

    Logs go to ``out_dir/SCENARIO__CONTROLLER.h5`` when ``out_dir`` is given. ``baseline`` (default:
    the first controller) is the run the ratios divide by. Unknown names raise before anything runs;
    ``module:attribute`` references are looked for in ``search_dir`` first (the scenario's folder).
    Without ``overwrite``, existing logs in ``out_dir`` are an ``OutputError`` before anything runs.
    ``tuned`` maps a controller to tuned ``key.path=value`` overrides (``auvctl.config.overlay.with_params``).
    An interrupted run ends the comparison there (the runs so far are returned).
    """
    from auvctl.io.atomic import check_output
    from auvctl.io.log import write_log
    from auvctl.simulation import simulate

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
        logs = {name: Path(out_dir) / f"{scenario.name}__{safe_name(name)}.h5" for name in controllers}
        try:
            Path(out_dir).mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"cannot create the folder {out_dir}: {exc.strerror}") from None
        for path in logs.values():
            check_output(path, overwrite)
    simulate_fn = simulate_fn or simulate
    tuned = tuned or {}
    unknown = sorted(set(tuned) - set(controllers))
    if unknown:
        raise AuvctlError(f"tuned values given for {', '.join(unknown)}, which is not among the compared controllers")
    runs = []
    for name in controllers:
        try:
            sc = (with_params(scenario, name, tuned[name], search_dir) if name in tuned
                  else scenario.with_controller(name))
        except AuvctlError as exc:
            raise AuvctlError(f"tuned values for {name}: {exc}") from None
        try:
            result = simulate_fn(sc)
        except Exception as exc:  # a broken (plugin) controller must not stop the others
            runs.append(RunRecord.failed(Reason.EXCEPTION, f"{type(exc).__name__}: {exc}", run_id=name,
                                         scenario=scenario.name, controller=name))
            continue
        metrics = compute_metrics(result, transient=transient)
        log = write_log(result, logs[name], metrics, transient, overwrite=overwrite) if name in logs else None
        runs.append(RunRecord.from_result(result, metrics, run_id=name, controller=name, log=log, keep_result=True))
        if result.status is Status.INTERRUPTED:
            break
    base = next((r for r in runs if r.controller == baseline), None)
    ratios = {run.controller: {k: ratio(v, base.metrics.get(k) if base else None) for k, v in run.metrics.items()}
              for run in runs}
    return Comparison(scenario.name, baseline, transient, runs, ratios)
