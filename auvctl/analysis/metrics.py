"""Metrics of a run, each a small named function of the logged samples.

Position error is e(t) = sqrt(xe^2 + ye^2) [m], the distance to the moving reference point
(trajectory tracking, what the paper measures). Cross-track and along-track errors are against the
PATH (path following): the vehicle's position projected onto the reference's current piece
(``auvctl.physics.paths``), the path taken from the scenario the result stores. "After" metrics use
the samples with t >= transient (default 20 s). A metric that does not apply (no observer, an empty
window, a result without a scenario) is None. ``METRICS`` lists every metric with its unit,
definition and direction.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from auvctl.config.strict_yaml import load as load_yaml
from auvctl.physics.paths import path_errors
from auvctl.physics.trajectory import Trajectory, TrajectorySpec
from auvctl.result import SimulationResult

DEFAULT_TRANSIENT = 20.0  # [s]


@dataclass(frozen=True)
class Metric:
    """A named metric: its unit, its definition (the function's docstring) and which way is better."""

    name: str
    unit: str
    lower_is_better: bool | None  # None: no direction (e.g. the time of the maximum)
    fn: Callable[[SimulationResult, float], float | None]

    @property
    def definition(self) -> str:
        """One-line definition, from the function's docstring."""
        return (self.fn.__doc__ or "").strip().splitlines()[0]


METRICS: dict[str, Metric] = {}


def metric(unit: str, lower_is_better: bool | None = True):
    """Register the decorated function as a metric under its own name."""

    def wrap(fn: Callable[[SimulationResult, float], float | None]):
        METRICS[fn.__name__] = Metric(fn.__name__, unit, lower_is_better, fn)
        return fn

    return wrap


def _after(result: SimulationResult, transient: float) -> np.ndarray:
    return result.time >= transient - 1e-9


def _rms(x: np.ndarray) -> float | None:
    return float(np.sqrt(np.mean(x * x))) if x.size else None


def _max(x: np.ndarray) -> float | None:
    return float(np.max(x)) if x.size else None


def _mean(x: np.ndarray) -> float | None:
    return float(np.mean(x)) if x.size else None


def _integral(y: np.ndarray, t: np.ndarray) -> float | None:
    return float(np.trapezoid(y, t)) if t.size > 1 else None


@metric("m")
def pos_err_max(r: SimulationResult, transient: float) -> float | None:
    """Largest position error over the whole run."""
    return _max(r["errors/pos_err"])


@metric("s", lower_is_better=None)
def pos_err_max_time(r: SimulationResult, transient: float) -> float | None:
    """Time at which the largest position error occurs."""
    e = r["errors/pos_err"]
    return float(r.time[int(np.argmax(e))]) if e.size else None


@metric("m")
def pos_err_rms(r: SimulationResult, transient: float) -> float | None:
    """RMS of the position error over the whole run."""
    return _rms(r["errors/pos_err"])


@metric("m")
def pos_err_mean(r: SimulationResult, transient: float) -> float | None:
    """Mean position error over the whole run."""
    return _mean(r["errors/pos_err"])


@metric("m")
def pos_err_max_after(r: SimulationResult, transient: float) -> float | None:
    """Largest position error for t >= transient."""
    return _max(r["errors/pos_err"][_after(r, transient)])


@metric("m")
def pos_err_rms_after(r: SimulationResult, transient: float) -> float | None:
    """RMS of the position error for t >= transient."""
    return _rms(r["errors/pos_err"][_after(r, transient)])


@metric("m")
def pos_err_mean_after(r: SimulationResult, transient: float) -> float | None:
    """Mean position error for t >= transient."""
    return _mean(r["errors/pos_err"][_after(r, transient)])


@metric("m")
def pos_err_final(r: SimulationResult, transient: float) -> float | None:
    """Position error at the last sample."""
    e = r["errors/pos_err"]
    return float(e[-1]) if e.size else None


@metric("N")
def T_max_abs(r: SimulationResult, transient: float) -> float | None:
    """Largest |T|, the surge force."""
    return _max(np.abs(r["plant/T"]))


@metric("N m")
def tau_r_max_abs(r: SimulationResult, transient: float) -> float | None:
    """Largest |tau_r|, the yaw moment."""
    return _max(np.abs(r["plant/tau_r"]))


@metric("N^2 s")
def effort_T(r: SimulationResult, transient: float) -> float | None:
    """Surge control effort: integral of T^2 over the run (trapezoidal)."""
    return _integral(r["plant/T"] ** 2, r.time)


@metric("N^2 m^2 s")
def effort_tau_r(r: SimulationResult, transient: float) -> float | None:
    """Yaw control effort: integral of tau_r^2 over the run (trapezoidal)."""
    return _integral(r["plant/tau_r"] ** 2, r.time)


@metric("1")
def sat_frac_T(r: SimulationResult, transient: float) -> float | None:
    """Fraction of samples with the surge command |tau1| at or beyond its limit."""
    return _mean(r["inputs/sat_tau1"].astype(float))


@metric("1")
def sat_frac_tau_r(r: SimulationResult, transient: float) -> float | None:
    """Fraction of samples with the yaw command |tau2| at or beyond its limit."""
    return _mean(r["inputs/sat_tau2"].astype(float))


@metric("rad")
def gamma_e_max_after(r: SimulationResult, transient: float) -> float | None:
    """Largest |gamma_e|, the course error, for t >= transient."""
    return _max(np.abs(r["guidance/gamma_e"][_after(r, transient)]))


def _estimate_error(r: SimulationResult, transient: float, i: int) -> float | None:
    if f"d{i}_hat" not in r.signals.get("controller", {}):
        return None  # the controller has no observer
    m = _after(r, transient)
    return _rms(r[f"controller/d{i}_hat"][m] - r[f"disturbance/d{i}"][m])


@metric("N")
def d1_est_rms_after(r: SimulationResult, transient: float) -> float | None:
    """RMS of the surge disturbance-estimate error d1^ - d1 for t >= transient (observers only)."""
    return _estimate_error(r, transient, 1)


@metric("N m")
def d2_est_rms_after(r: SimulationResult, transient: float) -> float | None:
    """RMS of the yaw disturbance-estimate error d2^ - d2 for t >= transient (observers only)."""
    return _estimate_error(r, transient, 2)


@lru_cache(maxsize=8)
def path_of(scenario_yaml: str) -> Trajectory:
    """The reference path of a run: the trajectory section of the scenario its result (its log) stores."""
    _, data = load_yaml(scenario_yaml, "the run's scenario")
    return Trajectory(TrajectorySpec.model_validate(data["trajectory"]))


def _path_errors(r: SimulationResult, which: int) -> np.ndarray | None:
    """|cross-track| (``which`` 0) or |along-track| (1) error [m] at every sample, None for a result with
    no scenario or no logged position (a synthetic one)."""
    if not r.scenario_yaml or "x" not in r.signals.get("plant", {}):
        return None
    return np.abs(path_errors(path_of(r.scenario_yaml), r.time, r["plant/x"], r["plant/y"])[which])


def _on(e: np.ndarray | None, fn: Callable[[np.ndarray], float | None]) -> float | None:
    return None if e is None else fn(e)


@metric("m")
def cross_track_rms(r: SimulationResult, transient: float) -> float | None:
    """RMS of the cross-track error (distance to the path, on the reference's current piece) over the whole run."""
    return _on(_path_errors(r, 0), _rms)


@metric("m")
def cross_track_max(r: SimulationResult, transient: float) -> float | None:
    """Largest |cross-track error| to the path over the whole run."""
    return _on(_path_errors(r, 0), _max)


@metric("m")
def cross_track_mean_after(r: SimulationResult, transient: float) -> float | None:
    """Mean |cross-track error| to the path for t >= transient."""
    return _on(_path_errors(r, 0), lambda e: _mean(e[_after(r, transient)]))


@metric("m")
def cross_track_final(r: SimulationResult, transient: float) -> float | None:
    """|Cross-track error| to the path at the last sample."""
    return _on(_path_errors(r, 0), lambda e: float(e[-1]))


@metric("m")
def along_track_rms(r: SimulationResult, transient: float) -> float | None:
    """RMS of the along-track error (lag along the path behind the reference point) over the whole run."""
    return _on(_path_errors(r, 1), _rms)


@metric("m")
def along_track_max(r: SimulationResult, transient: float) -> float | None:
    """Largest |along-track error| (lag or lead along the path) over the whole run."""
    return _on(_path_errors(r, 1), _max)


@metric("m")
def along_track_mean_after(r: SimulationResult, transient: float) -> float | None:
    """Mean |along-track error| for t >= transient."""
    return _on(_path_errors(r, 1), lambda e: _mean(e[_after(r, transient)]))


@metric("m")
def along_track_final(r: SimulationResult, transient: float) -> float | None:
    """|Along-track error| at the last sample."""
    return _on(_path_errors(r, 1), lambda e: float(e[-1]))


def compute_metrics(result: SimulationResult, transient: float = DEFAULT_TRANSIENT) -> dict[str, float | None]:
    """Every metric of ``METRICS`` for ``result``, in definition order; ``transient`` in seconds.
    A run without samples (it failed before its first one) has every metric undefined (None)."""
    if len(result.time) == 0:
        return dict.fromkeys(METRICS)
    return {name: m.fn(result, transient) for name, m in METRICS.items()}
