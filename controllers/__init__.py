"""Controllers for the AUV testbed: one interface, the paper's ATSMC+NDO and its baselines.

* :mod:`controllers.base`: the :class:`Controller` interface, typed settings, helpers.
* :mod:`controllers.registry`: controllers by name (built-ins as ``"module:attribute"``, entry points).
* :mod:`controllers.composite`: depth, heading and speed controllers as one.
* :mod:`controllers.batched`: N controllers stepped on arrays (the batch engine's).
* The paper's: :mod:`controllers.atsmc_ndo` (ATSMC + NDO), :mod:`controllers.atsmc_ndo_sat`
  (with fin saturation), :mod:`controllers.smc` (the conventional SMC baseline).
* Baselines: :mod:`controllers.pid_depth`, :mod:`controllers.heading_pd`,
  :mod:`controllers.speed_pi`, :mod:`controllers.constant`.
* Model-predictive: :mod:`controllers.nmpc_depth`, its CasADi problem :mod:`controllers.nmpc_problem`,
  SQP :mod:`controllers.nmpc_sqp` and QP solvers :mod:`controllers.qp_solvers`.
* Learned: :mod:`controllers.policy` (a policy callable, e.g. a trained network),
  :mod:`controllers.nn_depth` (a small tanh network with shipped, trained weights).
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
