"""Controllers by name: the built-ins, and third-party ones through a package entry point.

A third-party package registers a :class:`~controllers.base.Controller` subclass in its
``pyproject.toml``, without editing this repository::

    [project.entry-points."auv_testbed.controllers"]
    my_depth = "my_package.my_module:MyDepthController"

Names are unique: an entry point that repeats a built-in's or another entry point's name is
refused (:class:`DuplicateControllerError`). Entry points are read when a registry is built (every
call of :func:`make_controller` builds a fresh one: nothing is cached process-wide) and loaded only
when their name is asked for. The registry is the generic one of every kind of part
(:class:`auv_env.core.registry.Registry`), naming a controller by its ``name``.
"""

from __future__ import annotations

from typing import Any

from auv_env.core.registry import DuplicateNameError, Registry, RegistryError, add_builtins
from controllers.base import Controller
from controllers.composite import Composite

#: the entry-point group third-party controllers register under
ENTRY_POINT_GROUP = "auv_testbed.controllers"

#: the built-in controllers: name -> "module:attribute" of the class (imported on first use, so
#: that the registry loads no controller's dependencies, CasADi among them, until one is asked for)
BUILTINS: dict[str, str] = {
    "atsmc_ndo": "controllers.atsmc_ndo:AtsmcNdo",
    "smc": "controllers.smc:Smc",
    "pid_depth": "controllers.pid_depth:PidDepth",
    "heading_pd": "controllers.heading_pd:HeadingPd",
    "speed_pi": "controllers.speed_pi:SpeedPi",
    "constant": "controllers.constant:ConstantCommand",
    "atsmc_ndo_sat": "controllers.atsmc_ndo_sat:AtsmcNdoSat",
    "policy": "controllers.policy:Policy",
    "nmpc_depth": "controllers.nmpc_depth:NmpcDepth",
    "nn_depth": "controllers.nn_depth:NnDepth",
}


class ControllerRegistryError(RegistryError):
    """A controller name is unknown, or an entry point does not give a controller."""


class DuplicateControllerError(DuplicateNameError):
    """Two controllers claim the same name."""


class ControllerRegistry(Registry):
    """Controllers by name. Build one with :func:`default_registry` (built-ins + entry points).

    The generic registry of parts (:class:`auv_env.core.registry.Registry`: duplicate names refused,
    entry points loaded lazily, close matches suggested) with the controllers' ways: a
    controller is named by its ``name``, the names are listed sorted, and the errors are
    :class:`ControllerRegistryError` and :class:`DuplicateControllerError`.

    Args:
        group: the entry-point group :meth:`add_entry_points` reads.
    """

    name_attribute = "name"
    unknown_error = ControllerRegistryError
    duplicate_error = DuplicateControllerError
    sorted_names = True

    def __init__(self, group: str = ENTRY_POINT_GROUP) -> None:
        super().__init__("controller", Controller, group=group)

    def add(self, cls: type[Controller], name: str | None = None) -> None:
        """Registers a controller class under ``name`` (default ``cls.name``); duplicates are refused.

        Raises:
            TypeError: ``cls`` is not a Controller subclass.
            ValueError: it has no name.
            DuplicateControllerError: the name is taken.
        """
        if not (isinstance(cls, type) and issubclass(cls, Controller)):
            raise TypeError(f"{cls!r} is not a Controller subclass")
        name = name or cls.name
        if not name:
            raise ValueError(f"{cls.__name__} has no name")
        super().add(cls, name)

    def add_entry_points(self, group: str | None = None, snapshot: Any = None) -> None:
        """Registers every entry point of ``group`` (default: the registry's; loaded lazily)."""
        super().add_entry_points(snapshot, group=group)

    def _check(self, obj: Any, name: str, source: str) -> None:
        # an entry point's class: a Controller subclass (a built-in's name may be given to add)
        if not (isinstance(obj, type) and issubclass(obj, Controller)):
            raise ControllerRegistryError(
                f"controller {name!r} ({source}) is {obj!r}, not a Controller subclass"
            )

    def make(self, name: str, vehicle: Any = None, **params: Any) -> Controller:
        """A new controller ``name`` with the given settings (validated).

        Args:
            name: registry name.
            vehicle: the vehicle of the controller's model (:class:`~auv_env.core.vehicle.Vehicle`);
                None: the default vehicle.
            **params: the settings.
        """
        cls = self.get(name)
        return cls.from_params(**params) if vehicle is None else cls.from_params(vehicle=vehicle, **params)


def default_registry(group: str = ENTRY_POINT_GROUP) -> ControllerRegistry:
    """A registry of the built-ins and the installed entry points of ``group``."""
    reg = ControllerRegistry(group)
    add_builtins(reg, BUILTINS)
    reg.add_entry_points()
    return reg


def available_controllers() -> list[str]:
    """Names of every controller available now (built-ins and entry points), sorted."""
    return default_registry().names()


def make_controller(name: str, vehicle: Any = None, **params: Any) -> Controller:
    """A new controller by registry name, configured by keyword settings (and for ``vehicle``).

    Raises:
        ControllerRegistryError: unknown name (the message suggests close matches).
        controllers.base.SettingsError: unknown or out-of-range setting (the message names it).

    """
    return default_registry().make(name, vehicle, **params)


def make_composite(
    depth: str | None = "atsmc_ndo",
    heading: str | None = "heading_pd",
    speed: str | None = "speed_pi",
    *,
    depth_params: dict[str, Any] | None = None,
    heading_params: dict[str, Any] | None = None,
    speed_params: dict[str, Any] | None = None,
    vehicle: Any = None,
) -> Composite:
    """A :class:`~controllers.composite.Composite` of controllers given by name (None: role left out).

    ``vehicle``: the vehicle of every child's model (None: the default vehicle).
    """
    reg = default_registry()
    kids = [
        reg.make(n, vehicle, **(p or {})) if n is not None else None
        for n, p in ((depth, depth_params), (heading, heading_params), (speed, speed_params))
    ]
    return Composite(depth=kids[0], heading=kids[1], speed=kids[2], vehicle=vehicle)
