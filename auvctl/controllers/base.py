"""The controller interface: a spec that declares parameters, states and signals, and a right-hand side.

A controller's right-hand side has the signature

    rhs(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig) -> None

over floats and float arrays: time t [s]; measured plant state xp (``PLANT_STATES``); reference
ref (``REFERENCE_SIGNALS``); packed nominal vehicle vp, actuator ap and guidance gp parameters;
its own packed gains and options kp; its states xc. It writes the commands (tau1, tau2) into cmd,
its state derivatives into dxc and its logged signals into sig; it allocates nothing, so that
numba can compile it. ``auvctl.core.slots.slots`` numbers the signals and states by name
(``sig[SIG.z1] = z1``).

A controller may also give its Jacobian, with the signature

    jacobian(t, xp, ref, vp, ap, gp, kp, xc, sig, jc, dsig) -> None

called right after ``rhs`` at the same arguments (``sig`` holds its signals there): the partials of the
commands (rows 0, 1 of ``jc``) and of its state derivatives (from ``CMD_ROWS`` on) over the plant state, then its own
states (the columns of ``jc``, zeroed by the caller), by hand, checked against finite differences
(tests/engine/test_jacobian.py). ``dsig`` (one row per signal, as wide as ``jc``; zeroed) is its scratch for
the partials of its signals. The Rosenbrock integrator then uses it in place of differencing
(``auvctl.engine.closed_loop.closed_loop_jacobian``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from pydantic import BaseModel, ConfigDict

from auvctl.core.strict import StrictModel

ControllerRhs = Callable[..., None]
ControllerJacobian = Callable[..., None]
CMD_ROWS = 2  # a controller Jacobian's rows of tau1, tau2, before those of its state derivatives
InitialState = Callable[..., np.ndarray]


class ControllerGains(StrictModel):
    """Base for a controller's numeric gains: strict, immutable, packed in field order (``to_array``)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class ControllerOptions(ControllerGains):
    """Base for a controller's switches (booleans), packed after its gains."""


def field_indices(*models: type[BaseModel]) -> dict[str, int]:
    """Positions of the fields of ``models`` in the packed array (models concatenated in order)."""
    names = [name for model in models for name in model.model_fields]
    return {name: i for i, name in enumerate(names)}


@dataclass(frozen=True)
class ControllerSpec:
    """What the registry knows of a controller; written into every log.

    ``shared`` names the signals that are the simulator's own (the guidance's, the commands tau1 and
    tau2): they are logged once, in the simulator's groups, not again under controller/. Any other
    signal named like one of the simulator's is an error (``auvctl.engine.loop``), not dropped.
    """

    name: str
    description: str
    version: str
    gains: type[ControllerGains]
    options: type[ControllerOptions]
    states: tuple[str, ...]
    state_units: tuple[str, ...]
    signals: tuple[str, ...]
    signal_units: tuple[str, ...]
    rhs: ControllerRhs = field(repr=False)
    initial_state: InitialState = field(repr=False)
    shared: tuple[str, ...] = ()
    # Which inputs each output of ``rhs`` reads: for each state's derivative and each command ("tau1", "tau2"),
    # the plant states (``PLANT_STATES``, as measured) and the controller's own states it depends on. The
    # engine's Jacobian is differenced by it (``auvctl.engine.sparsity``); None: every output reads every input.
    reads: Mapping[str, tuple[str, ...]] | None = field(default=None, repr=False)
    # The partials of ``rhs`` by hand (the module's docstring); None: the engine differences ``rhs``.
    jacobian: ControllerJacobian | None = field(default=None, repr=False)

    def pack(self, gains: ControllerGains, options: ControllerOptions) -> np.ndarray:
        """Gains then options as one float64 array, the ``kp`` of the right-hand side."""
        return np.concatenate([gains.to_array(), options.to_array()])

    def describe(self) -> dict:
        """A JSON-able description: name, version, parameters with defaults, units and descriptions."""

        def fields(model: type[BaseModel]) -> dict:
            return {
                name: {"default": f.default, "description": f.description or ""}
                for name, f in model.model_fields.items()
            }

        return {
            "name": self.name,
            "version": self.version,
            "description": self.description,
            "gains": fields(self.gains),
            "options": fields(self.options),
            "states": list(self.states),
            "signals": list(self.signals),
        }
