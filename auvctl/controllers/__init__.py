"""Controller registry: built-ins, plugins from the entry-point group ``auvctl.controllers``, and
``module:attribute`` references to a ``ControllerSpec`` in an unpackaged local file
(``auvctl.core.registry``: looked up in that order, did-you-mean for unknown names, broken plugins
reported, not fatal). References are imported only inside ``allow_plugins()`` (or with
``AUVCTL_ALLOW_PLUGINS=1``); installed entry points need no opt-in.
"""

from __future__ import annotations

from auvctl.controllers.base import ControllerGains, ControllerOptions, ControllerSpec
from auvctl.controllers.check import check_controller, lookup_check
from auvctl.controllers.los_pid import LOS_PID
from auvctl.controllers.neso_backstepping import NESO_BACKSTEPPING, NO_NESO
from auvctl.controllers.smc import SMC
from auvctl.core.registry import Registry, UnknownNameError, allow_plugins

__all__ = [
    "ENTRY_POINT_GROUP", "ControllerGains", "ControllerOptions", "ControllerSpec", "UnknownControllerError",
    "allow_plugins", "built_in_controllers", "check_controller", "check_controller_reference", "get_controller",
    "list_controllers", "plugin_errors", "register", "temporary",
]

ENTRY_POINT_GROUP = "auvctl.controllers"


class UnknownControllerError(UnknownNameError):
    """No controller can be found under the requested name."""

    kind = "controller"


# Every spec looked up is checked once (its declarations, one run in Python; numba left to the engine).
REGISTRY: Registry[ControllerSpec] = Registry(ControllerSpec, ENTRY_POINT_GROUP, UnknownControllerError, lookup_check)

# The registry's operations under this kind's names (``auvctl.core.registry.Operations``, as for vehicles):
# register(spec, replace=, source=), temporary(*specs) for a with block, get_controller(name, search_dir)
# (a module:attribute reference imported only while plugins are allowed), check_controller_reference
# (validate: nothing imported), controller_source(name), list_controllers(), built_in_controllers() (names),
# plugin_errors().
(register, temporary, get_controller, check_controller_reference, controller_source, list_controllers,
 built_in_controllers, plugin_errors) = REGISTRY.operations()

for _spec in (NESO_BACKSTEPPING, NO_NESO, SMC, LOS_PID):
    register(_spec, source="built-in")
