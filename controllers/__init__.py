"""Controllers for the AUV testbed: one interface, the paper's ATSMC+NDO and its baselines.

See :mod:`controllers.base` for the interface and :mod:`controllers.registry` for names.
"""

from controllers.base import Controller, ControllerSettings, Measurement, Reference, SettingsError
from controllers.composite import Composite
from controllers.registry import (
    ENTRY_POINT_GROUP,
    available_controllers,
    default_registry,
    make_composite,
    make_controller,
)

__all__ = [
    "ENTRY_POINT_GROUP",
    "Composite",
    "Controller",
    "ControllerSettings",
    "Measurement",
    "Reference",
    "SettingsError",
    "available_controllers",
    "default_registry",
    "make_composite",
    "make_controller",
]
