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

import weakref
from collections.abc import Callable, Iterator, Mapping
from contextlib import AbstractContextManager
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from auvctl.config.strict_yaml import load as load_yaml
from auvctl.core.registry import Registry, UnknownNameError, is_reference
from auvctl.physics.paths import path_errors
from auvctl.physics.trajectory import Trajectory, TrajectorySpec
from auvctl.result import SimulationResult, row_schema

DEFAULT_TRANSIENT = 20.0  # [s]


ENTRY_POINT_GROUP = "auvctl.metrics"
MetricFunction = Callable[[SimulationResult, float], float | None]


@dataclass(frozen=True)
class Metric:
    """A named metric: its unit, its definition (the function's docstring) and which way is better.

    Built-ins and plugins alike are made by the ``metric`` decorator; what a registry needs of one is
    checked here, at definition (``check_metric`` also runs it on a result)."""

    name: str
    unit: str
    lower_is_better: bool | None  # None: no direction (e.g. the time of the maximum)
    fn: MetricFunction

    def __post_init__(self) -> None:
        """A name the objective language can use, a unit, a direction, a function."""
        if not self.name.isidentifier():
            raise ValueError(f"metric name {self.name!r} is not an identifier (objectives and --fail-if name it)")
        if not isinstance(self.unit, str) or not self.unit:
            raise ValueError(f"metric {self.name}: the unit must be a non-empty string ('m', '1' for none)")
        if self.lower_is_better not in (True, False, None):
            raise ValueError(f"metric {self.name}: lower_is_better must be true, false or None (no direction)")
        if not callable(self.fn):
            raise TypeError(f"metric {self.name}: {self.fn!r} is not a function of (result, transient)")

    def __call__(self, result: SimulationResult, transient: float) -> float | None:
        """The metric of ``result``, ``transient`` [s] excluded from the "after" ones."""
        return self.fn(result, transient)

    @property
    def definition(self) -> str:
        """One-line definition, from the function's docstring."""
        return (self.fn.__doc__ or "").strip().splitlines()[0] if (self.fn.__doc__ or "").strip() else ""


    @property
    def description(self) -> str:
        """Its definition, unit and direction in one line (each metric's description in the run row's JSON Schema)."""
        direction = {True: "lower is better", False: "higher is better", None: "no direction"}[self.lower_is_better]
        return f"{self.definition} [{self.unit}]; {direction}"


class UnknownMetricError(UnknownNameError):
    """No metric is registered under the requested name."""

    kind = "metric"


_REGISTRY: Registry[Metric] = Registry(Metric, ENTRY_POINT_GROUP, UnknownMetricError)


class MetricTable(Mapping[str, Metric]):
    """Every metric by name, built-ins in definition order then plugins (entry points ``auvctl.metrics``,
    loaded on first need, a broken one reported by ``plugin_errors``, not fatal)."""

    def __getitem__(self, name: str) -> Metric:
        if is_reference(name):  # metrics are registered names only: nothing is imported from a metric name
            raise UnknownMetricError(name, list(self))
        return _REGISTRY.get(name)

    def __iter__(self) -> Iterator[str]:
        return iter([m.name for m in _REGISTRY.in_order()])

    def __len__(self) -> int:
        return len(_REGISTRY.in_order())


METRICS = MetricTable()


def metric(unit: str, lower_is_better: bool | None = True) -> Callable[[MetricFunction], Metric]:
    """Make the decorated function ``fn(result, transient) -> float | None`` a ``Metric`` under its own name,
    its docstring's first line its definition; built-ins are registered below, a plugin by its entry point."""

    def wrap(fn: MetricFunction) -> Metric:
        return Metric(fn.__name__, unit, lower_is_better, fn)

    return wrap


def register(m: Metric, *, replace: bool = False, source: str = "registered at run time") -> Metric:
    """Add metric ``m`` to ``METRICS``; refuses to shadow a name unless ``replace``."""
    return _REGISTRY.register(m, replace=replace, source=source)


def temporary(*metrics: Metric, replace: bool = False) -> AbstractContextManager[None]:
    """Register ``metrics`` inside a ``with`` block only (tests); ``METRICS`` is restored exactly afterwards."""
    return _REGISTRY.temporary(*metrics, replace=replace)


def plugin_errors() -> dict[str, str]:
    """Metric entry points that failed to load, with the reason."""
    return _REGISTRY.plugin_errors()


def run_schema() -> dict:
    """The JSON Schema of a run's row (``auvctl schema --kind run``): every metric of ``METRICS`` named in it."""
    return row_schema({name: m.description for name, m in METRICS.items()})


def check_metric(m: Metric, result: SimulationResult, transient: float = DEFAULT_TRANSIENT) -> None:
    """What a plugin author runs: ``m`` is a ``Metric`` (made by ``metric``) with a one-line definition
    ending in '.', and on ``result`` (a run of theirs) it gives a float or None; a ``ValueError`` says what is not."""
    if not isinstance(m, Metric):
        raise TypeError(f"{m!r} is a {type(m).__name__}, not a Metric: decorate the function with @metric(unit)")
    if not m.definition.endswith("."):
        raise ValueError(f"metric {m.name}: its docstring's first line is its definition and must end with '.'")
    value = m(result, transient)
    if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
        raise ValueError(f"metric {m.name}: gave {type(value).__name__} {value!r}, not a float or None")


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
def path_of(scenario_yaml: str) -> Trajectory | None:
    """The reference path of a run: the trajectory section of the scenario its result (its log) stores;
    None where it stores none (a synthetic result)."""
    _, data = load_yaml(scenario_yaml, "the run's scenario")
    if not isinstance(data, dict) or "trajectory" not in data:
        return None
    return Trajectory(TrajectorySpec.model_validate(data["trajectory"]))


# The last result's |cross-track| and |along-track| errors: its eight metrics project it once, not eight times.
_last_projection: tuple[weakref.ref[SimulationResult], tuple[np.ndarray, np.ndarray] | None] | None = None


def _path_errors(r: SimulationResult, which: int) -> np.ndarray | None:
    """|cross-track| (``which`` 0) or |along-track| (1) error [m] at every sample, None for a result with
    no path or no logged position (a synthetic one)."""
    global _last_projection
    if _last_projection is None or _last_projection[0]() is not r:
        path = None
        if "x" in r.signals.get("plant", {}):  # the simulation's own path, else the one its scenario names
            path = r.path if r.path is not None else path_of(r.scenario_yaml) if r.scenario_yaml else None
        errors = None
        if path is not None:
            cross, along = path_errors(path, r.time, r["plant/x"], r["plant/y"])
            errors = (np.abs(cross), np.abs(along))
        _last_projection = (weakref.ref(r), errors)
    found = _last_projection[1]
    return None if found is None else found[which]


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
    return {name: m(result, transient) for name, m in METRICS.items()}


BUILT_INS = (
    pos_err_max, pos_err_max_time, pos_err_rms, pos_err_mean, pos_err_max_after, pos_err_rms_after,
    pos_err_mean_after, pos_err_final, T_max_abs, tau_r_max_abs, effort_T, effort_tau_r, sat_frac_T,
    sat_frac_tau_r, gamma_e_max_after, d1_est_rms_after, d2_est_rms_after, cross_track_rms, cross_track_max,
    cross_track_mean_after, cross_track_final, along_track_rms, along_track_max, along_track_mean_after,
    along_track_final,
)
for _m in BUILT_INS:
    register(_m, source="built-in")
