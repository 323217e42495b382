"""``check_vehicle``: a conformance check of a vehicle spec, for plugin authors' tests and ours."""

from __future__ import annotations

import numpy as np

from auvctl.core.partials import central_differences, mismatched, undeclared
from auvctl.core.strict import StrictModel
from auvctl.core.strict_json import dumps
from auvctl.physics.kinematics import planar_kinematics
from auvctl.physics.lumped import PLANT_STATES, ActuatorParams, VehicleParams
from auvctl.vehicles.base import PLANT_JACOBIAN_COLUMNS, Mismatch, VehicleSpec


class VehicleCheckError(ValueError):
    """A vehicle spec does not satisfy the interface of auvctl.vehicles.base (``reason``: what, without the name)."""

    def __init__(self, message: str, reason: str | None = None) -> None:
        super().__init__(message)
        self.reason = message if reason is None else reason


def _require(condition: bool, spec: VehicleSpec, message: str) -> None:
    if not condition:
        raise VehicleCheckError(f"vehicle '{getattr(spec, 'name', '?')}': {message}", message)


def check_vehicle(spec: VehicleSpec) -> None:
    """Check a spec's declarations and run its functions once at a standard state.

    Checks: a plain name and a version; default parameters construct and pack to finite numbers;
    ``nominal`` gives the lumped model's ``VehicleParams``; no mismatch leaves the parameters as
    they are; the right-hand side writes a finite derivative of every plant state, deterministically,
    with the kinematics of eq. (1) (x' = u cos psi - v sin psi, y' = u sin psi + v cos psi, psi' = r); a
    ``jacobian``, where given, matches central differences of it; ``reads``, where declared, covers every partial
    of the right-hand side (and of the ``jacobian``) that is not zero there.
    """
    _require(isinstance(spec, VehicleSpec), spec, "is not a VehicleSpec")
    _require(bool(spec.name) and ":" not in spec.name and spec.name.strip() == spec.name, spec, "needs a plain name")
    _require(isinstance(spec.version, str) and bool(spec.version), spec, "needs a version string")
    _require(isinstance(spec.params, type) and issubclass(spec.params, StrictModel), spec,
             "params must subclass StrictModel")
    params = spec.params()
    vp = params.to_array()
    _require(vp.shape == (len(type(params).model_fields),) and bool(np.all(np.isfinite(vp))), spec,
             "default parameters do not pack to one finite number per field")
    _require(isinstance(spec.nominal(params), VehicleParams), spec, "nominal must return VehicleParams")
    _require(spec.apply_mismatch(params, Mismatch()) == params, spec,
             "no mismatch must leave the parameters as they are")
    dumps(spec.describe(), refuse_nonfinite=True)  # written into every log: strict JSON, finite
    ap = ActuatorParams().to_array()
    # moving at 1 m/s, heading 0.3 rad, turning, both actuators away from zero
    xp = np.array([1.0, -2.0, 0.3, 1.0, 0.05, 0.02, 5.0, 0.4])
    inputs = (2.0, 0.5, 0.1, 0.05)  # tau1, tau2, d1, d2
    outputs = []
    for _ in range(2):
        dxp = np.full(len(PLANT_STATES), np.nan)
        spec.rhs(xp.copy(), *inputs, vp, ap, dxp)
        bad = [PLANT_STATES[i] for i in np.flatnonzero(~np.isfinite(dxp))]
        _require(not bad, spec, f"rhs did not write finite derivatives of {bad}")
        outputs.append(dxp)
    _require(bool(np.array_equal(outputs[0], outputs[1])), spec, "rhs is not deterministic")
    kinematics = np.empty(3)
    planar_kinematics(xp, kinematics)
    _require(bool(np.allclose(outputs[0][:3], kinematics, rtol=1e-12, atol=0.0)), spec,
             f"x', y', psi' are {outputs[0][:3].tolist()}, not the kinematics of eq. (1) {kinematics.tolist()}")
    _check_partials(spec, vp, ap, xp, inputs)


def _check_partials(spec: VehicleSpec, vp: np.ndarray, ap: np.ndarray, xp: np.ndarray, inputs: tuple) -> None:
    """At the standard state ``xp`` and ``inputs``: ``spec.jacobian``, where given, against central differences of
    ``spec.rhs`` (a wrong one costs steps, not accuracy: the integrator is a W-method), and ``spec.reads``, where
    declared, covering every partial of both that is not zero (the engine differences and factorises the closed
    loop's Jacobian on them)."""
    if spec.jacobian is None and spec.reads is None:
        return

    def derivative(z: np.ndarray) -> np.ndarray:
        dz = np.zeros(len(PLANT_STATES))
        spec.rhs(z[:len(PLANT_STATES)].copy(), z[-4], z[-3], z[-2], z[-1], vp, ap, dz)
        return dz

    z = np.array([*xp, *inputs])
    differenced = central_differences(derivative, z)
    jp: np.ndarray | None = None
    if spec.jacobian is not None:
        jp = np.zeros((len(PLANT_STATES), len(PLANT_JACOBIAN_COLUMNS)))
        spec.jacobian(xp.copy(), *inputs, vp, ap, jp)
        wrong = mismatched(jp, PLANT_STATES, PLANT_JACOBIAN_COLUMNS, derivative, z, first=differenced)
        _require(not wrong, spec, f"jacobian differs from central differences of rhs at the standard state: "
                 f"{'; '.join(wrong)}")
    if spec.reads is not None:
        left_out = undeclared(derivative, z, PLANT_STATES, PLANT_JACOBIAN_COLUMNS, spec.reads, jp,
                              differenced=differenced)
        _require(not left_out, spec, f"reads leaves out inputs that rhs reads at the standard state: "
                 f"{'; '.join(left_out)}")
