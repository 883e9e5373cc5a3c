"""Controllers by name: the built-ins, and third-party ones through a package entry point.

A third-party package registers a :class:`~controllers.base.Controller` subclass in its
``pyproject.toml``, without editing this repository::

    [project.entry-points."auv_testbed.controllers"]
    my_depth = "my_package.my_module:MyDepthController"

Names are unique: an entry point that repeats a built-in's or another entry point's name is
refused (:class:`DuplicateControllerError`). Entry points are read when a registry is built (every
call of :func:`make_controller` builds a fresh one: nothing is cached process-wide) and loaded only
when their name is asked for.
"""

from __future__ import annotations

import dataclasses
import difflib
import importlib.metadata
from typing import Any

from controllers.atsmc_ndo import AtsmcNdo
from controllers.atsmc_ndo_sat import AtsmcNdoSat
from controllers.base import Controller
from controllers.composite import Composite
from controllers.constant import ConstantCommand
from controllers.heading_pd import HeadingPd
from controllers.nmpc_depth import NmpcDepth
from controllers.pid_depth import PidDepth
from controllers.policy import Policy
from controllers.smc import Smc
from controllers.speed_pi import SpeedPi

#: the entry-point group third-party controllers register under
ENTRY_POINT_GROUP = "auv_testbed.controllers"

#: the built-in controllers (each class carries its registry name)
BUILTINS: tuple[type[Controller], ...] = (
    AtsmcNdo,
    Smc,
    PidDepth,
    HeadingPd,
    SpeedPi,
    ConstantCommand,
    AtsmcNdoSat,
    Policy,
    NmpcDepth,
)


class ControllerRegistryError(LookupError):
    """A controller name is unknown, or an entry point does not give a controller."""


class DuplicateControllerError(ValueError):
    """Two controllers claim the same name."""


@dataclasses.dataclass(frozen=True)
class _Entry:
    name: str
    source: str
    cls: type[Controller] | None = None
    entry_point: importlib.metadata.EntryPoint | None = None


class ControllerRegistry:
    """Controllers by name. Build one with :func:`default_registry` (built-ins + entry points)."""

    def __init__(self) -> None:
        self._entries: dict[str, _Entry] = {}

    def _add(self, entry: _Entry) -> None:
        if entry.name in self._entries:
            raise DuplicateControllerError(
                f"controller name {entry.name!r} is taken: "
                f"{self._entries[entry.name].source} and {entry.source}"
            )
        self._entries[entry.name] = entry

    def add(self, cls: type[Controller], name: str | None = None) -> None:
        """Registers a controller class under ``name`` (default ``cls.name``); duplicates are refused."""
        if not (isinstance(cls, type) and issubclass(cls, Controller)):
            raise TypeError(f"{cls!r} is not a Controller subclass")
        name = name or cls.name
        if not name:
            raise ValueError(f"{cls.__name__} has no name")
        self._add(_Entry(name=name, source=f"{cls.__module__}.{cls.__qualname__}", cls=cls))

    def add_entry_points(self, group: str = ENTRY_POINT_GROUP) -> None:
        """Registers every entry point of ``group`` (loaded lazily, on first use)."""
        for ep in importlib.metadata.entry_points(group=group):
            dist = getattr(ep, "dist", None)
            where = f" from {dist.name}" if dist is not None and getattr(dist, "name", None) else ""
            self._add(_Entry(name=ep.name, source=f"entry point {ep.value!r}{where}", entry_point=ep))

    def names(self) -> list[str]:
        """The registered names, sorted."""
        return sorted(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def get(self, name: str) -> type[Controller]:
        """The controller class registered as ``name``.

        Raises:
            ControllerRegistryError: unknown name (with close matches), or an entry point that fails
                to load or does not give a Controller subclass.

        """
        entry = self._entries.get(name)
        if entry is None:
            close = difflib.get_close_matches(name, self.names(), n=3, cutoff=0.5)
            hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
            raise ControllerRegistryError(
                f"unknown controller {name!r}{hint} Known: {', '.join(self.names())}"
            )
        if entry.cls is not None:
            return entry.cls
        assert entry.entry_point is not None
        try:
            obj = entry.entry_point.load()
        except Exception as exc:  # noqa: BLE001 (report any import failure with its source)
            raise ControllerRegistryError(
                f"controller {name!r} ({entry.source}) failed to load: {exc}"
            ) from exc
        if not (isinstance(obj, type) and issubclass(obj, Controller)):
            raise ControllerRegistryError(
                f"controller {name!r} ({entry.source}) is {obj!r}, not a Controller subclass"
            )
        return obj

    def make(self, name: str, vehicle: Any = None, **params: Any) -> Controller:
        """A new controller ``name`` with the given settings (validated).

        Args:
            name: registry name.
            vehicle: the vehicle of the controller's model (:class:`~auv_env.vehicle.Vehicle`);
                None: the default vehicle.
            **params: the settings.
        """
        cls = self.get(name)
        return cls.from_params(**params) if vehicle is None else cls.from_params(vehicle=vehicle, **params)


def default_registry(group: str = ENTRY_POINT_GROUP) -> ControllerRegistry:
    """A registry of the built-ins and the installed entry points of ``group``."""
    reg = ControllerRegistry()
    for cls in BUILTINS:
        reg.add(cls)
    reg.add_entry_points(group)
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
