"""The accuracy rule the integrator's default tolerances are chosen by (issue 17, results/accuracy/):
against a converged reference run, every paper tracking metric within 1 mm (or, where a metric is
over 10 m, a path the vehicle cannot follow, within 1e-4 of it), and the observer's disturbance
estimation errors within 25 % of the reference's (they are micro-newtons: tolerances on the observer
states, not on the tracking, set them)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

PAPER_METRICS = ("pos_err_max", "pos_err_rms", "pos_err_mean", "pos_err_max_after", "pos_err_rms_after",
                 "pos_err_mean_after", "pos_err_final")  # the tracking errors of Li et al. (2023) [m]
ESTIMATE_METRICS = ("d1_est_rms_after", "d2_est_rms_after")  # the NESO's estimation errors [N], [N m]

Metrics = Mapping[str, float | None]  # as auvctl.analysis.metrics.compute_metrics returns them


@dataclass(frozen=True)
class AccuracyRule:
    """|metric - reference| <= max(abs_tol, rel_tol |reference|) for every metric of ``metrics``, and
    <= estimate_rel_tol |reference| for every one of ``estimates`` the controller has."""

    abs_tol: float = 1e-3  # [m]
    rel_tol: float = 1e-4  # [-]
    estimate_rel_tol: float = 0.25  # [-]
    metrics: tuple[str, ...] = PAPER_METRICS
    estimates: tuple[str, ...] = ESTIMATE_METRICS
    why: str = ""  # where a scenario is held to other bounds than the defaults: the reason

    def bound(self, name: str, reference: float) -> float:
        """The largest error allowed on metric ``name`` whose reference value is ``reference``."""
        if name in self.estimates:
            return self.estimate_rel_tol * abs(reference)
        return max(self.abs_tol, self.rel_tol * abs(reference))

    def errors(self, run: Metrics, reference: Metrics) -> dict[str, tuple[float, float]]:
        """(|metric - reference|, its bound) per metric of the rule. An estimate metric undefined in both
        (a controller without an observer) is skipped; any other undefined metric is a ValueError."""
        out = {}
        for name in self.metrics + self.estimates:
            got, want = run.get(name), reference.get(name)
            if got is None and want is None and name in self.estimates:
                continue
            if got is None or want is None:
                raise ValueError(f"metric {name} is undefined for the run or its reference")
            out[name] = (abs(got - want), self.bound(name, want))
        return out

    def worst(self, run: Metrics, reference: Metrics) -> tuple[str, float, float]:
        """The metric nearest to (or furthest beyond) its bound: (name, error, bound)."""
        errors = self.errors(run, reference)
        name = max(errors, key=lambda k: errors[k][0] / errors[k][1] if errors[k][1] > 0 else float(errors[k][0] > 0))
        return name, *errors[name]

    def holds(self, run: Metrics, reference: Metrics) -> bool:
        """True if every metric of ``run`` is within its bound of ``reference``'s."""
        return all(err <= bound for err, bound in self.errors(run, reference).values())
