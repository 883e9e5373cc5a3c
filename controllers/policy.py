"""A controller from a trained policy: any callable observation -> action.

The policy sees the observation vector of the Gymnasium environment ``auv_testbed/DepthTracking-v0``
(:data:`auv_env.task.depth_task.OBSERVATION`: the measurement, then the reference) and returns that
environment's action: (delta_s [rad], delta_r [rad], thrust [N]) for ``channels = "all"``, or
(delta_s,) for ``channels = "depth"`` (then the controller sets the stern plane only and goes in the
depth slot of a composite, with ``heading_pd`` and ``speed_pi`` flying the other channels). A policy
trained on the environment therefore flies the same vehicle in ``auv run`` and ``auv sweep`` and
appears in their reports beside the other controllers.

A scenario names the callable by import path, ``module:attribute`` (``attribute`` may be dotted)::

    [controller.depth]
    name = "policy"
    policy = "my_package.agents:depth_policy"
    channels = "depth"
    sample_time = 0.01

The module must be importable where the run executes (installed, or on ``PYTHONPATH``; sweeps on a
pool or Dask import it in each worker). A policy object with a ``reset()`` method has it called at
the start of every run (recurrent policies). In Python, ``Policy.wrap(fn, channels="depth")``
wraps a callable directly.
"""

from __future__ import annotations

import dataclasses
import functools
import re
from collections.abc import Callable
from typing import Any

import numpy as np

from auv_env.core.contracts import Command
from auv_env.core.registry import load_target
from auv_env.core.vehicle import Vehicle, load_vehicle_params
from auv_env.task.depth_task import OBSERVATION, observation_of, wrap
from controllers.base import (
    CHANNELS,
    Controller,
    ControllerSettings,
    Measurement,
    Reference,
    SettingsError,
    require,
    require_choice,
)

_IMPORT_PATH = re.compile(r"[A-Za-z_][\w.]*:[A-Za-z_][\w.]*")
#: ``channels`` setting -> the command channels the policy's action holds, in order
POLICY_CHANNELS = {"all": CHANNELS, "depth": ("delta_s",)}


@functools.cache
def _surge_drag() -> float:
    """-X_u|u| [kg/m] from the default vehicle's model file (read once per process)."""
    return -load_vehicle_params().coef["X_uabsu"]


def surge_drag(vehicle: Vehicle | None = None) -> float:
    """-X_u|u| [kg/m] of ``vehicle`` (its overrides applied; None: the default vehicle's model file)."""
    return _surge_drag() if vehicle is None else -float(vehicle.coef["X_uabsu"])


def linear_feedback(obs: np.ndarray, drag: float | None = None) -> np.ndarray:
    """A hand-written policy of the environment's form: linear feedback from the observation.

    The default ``policy`` and a baseline for trained ones (all three channels):
    delta_s = 2 (theta - 0.3 (z - z_d)) + 1.5 q (the depth-to-pitch loop of docs/controllers.md),
    delta_r = -(wrap(psi_d - psi) - r) (``heading_pd`` with its default gains), thrust = the drag
    at u_d, -X_u|u| u_d |u_d| (the vehicle's coefficient from its model file), plus 10 (u_d - u).
    No integral action: on the 6-DOF plant it keeps a steady depth offset that ``pid_depth`` removes.

    Args:
        obs: shape (16,), :data:`auv_env.task.depth_task.OBSERVATION`.
        drag: -X_u|u| [kg/m] of the vehicle flown (:func:`surge_drag`); None: the default vehicle's.
            The ``policy`` controller passes its vehicle's (:func:`for_vehicle`).

    Returns:
        (delta_s [rad], delta_r [rad], thrust [N]).
    """
    o = dict(zip(OBSERVATION, np.asarray(obs, dtype=float)))
    theta_c = 0.3 * (o["depth"] - o["z_ref"])
    delta_s = 2.0 * (o["theta"] - theta_c) + 1.5 * o["q"]
    delta_r = -(float(wrap(o["psi_ref"] - o["psi"])) - o["r"])
    drag = _surge_drag() if drag is None else drag
    thrust = drag * o["u_ref"] * abs(o["u_ref"]) + 10.0 * (o["u_ref"] - o["u"])
    return np.array([delta_s, delta_r, thrust])


def linear_depth_feedback(obs: np.ndarray, drag: float | None = None) -> np.ndarray:
    """The stern-plane part of :func:`linear_feedback`, (delta_s [rad],), for ``channels = "depth"``."""
    return linear_feedback(obs, drag)[:1]


def for_vehicle(fn: Callable[[np.ndarray], Any], vehicle: Vehicle) -> Callable[[np.ndarray], Any]:
    """``fn`` flying ``vehicle``: the built-in feedbacks with its surge drag; any other callable as is."""
    if fn is linear_feedback or fn is linear_depth_feedback:
        return functools.partial(fn, drag=surge_drag(vehicle))
    return fn


def load_callable(path: str) -> Callable[[np.ndarray], Any]:
    """The object at import path ``module:attribute`` (``attribute`` may be dotted).

    Raises:
        ImportError: the module cannot be imported.
        AttributeError: the module has no such attribute.
        TypeError: the object is not callable.
    """
    obj = load_target(path)
    if not callable(obj):
        raise TypeError(f"{path} is {type(obj).__name__}, not a callable")
    return obj


@dataclasses.dataclass(frozen=True)
class PolicySettings(ControllerSettings):
    """Settings of ``policy``.

    Attributes:
        sample_time: controller sample time [s] (the control period the policy was trained at).
        policy: import path of the callable observation -> action, `module:attribute` (default: the
            hand-written `linear_feedback` of controllers/policy.py).
        channels: `all`: the action is delta_s, delta_r, thrust; `depth`: delta_s only.
    """

    policy: str = "controllers.policy:linear_feedback"
    channels: str = "all"

    def validate(self) -> None:
        """Checks the import path's form and the channels, and that the path gives a callable."""
        super().validate()
        require_choice(self, "channels", tuple(POLICY_CHANNELS))
        if self.policy == "":
            return  # the callable is given in Python (Policy.wrap)
        require(
            self,
            "policy",
            isinstance(self.policy, str) and bool(_IMPORT_PATH.fullmatch(self.policy)),
            "an import path 'module:attribute'",
        )
        try:
            load_callable(self.policy)
        except (ImportError, AttributeError, TypeError) as exc:
            raise SettingsError(f"PolicySettings.policy = {self.policy!r} cannot be loaded: {exc}") from None


class Policy(Controller):
    """A trained policy (any callable observation -> action) as a controller.

    Args:
        settings: its :class:`PolicySettings`.
        fn: the callable; None loads ``settings.policy``.

    Raises:
        SettingsError: neither ``fn`` nor an import path in ``settings.policy``.
    """

    name = "policy"
    settings_class = PolicySettings

    def __init__(
        self,
        settings: PolicySettings | None = None,
        fn: Callable[[np.ndarray], Any] | None = None,
        vehicle: Vehicle | None = None,
    ):
        self._fn = fn
        super().__init__(settings, vehicle=vehicle)

    @classmethod
    def wrap(cls, fn: Callable[[np.ndarray], Any], **settings: Any) -> Policy:
        """A ``Policy`` around ``fn`` with keyword settings (``channels``, ``sample_time``)."""
        return cls(PolicySettings.from_params(**settings), fn=fn)

    def _configure(self, settings: ControllerSettings) -> None:
        assert isinstance(settings, PolicySettings)
        if self._fn is None:
            if not settings.policy:
                raise SettingsError(
                    "PolicySettings.policy = '' is out of range: must be an import path 'module:attribute'"
                )
            self._fn = load_callable(settings.policy)
        self._fn = for_vehicle(self._fn, self.vehicle)  # the built-in feedbacks fly this vehicle
        self._channels = POLICY_CHANNELS[settings.channels]
        #: the channels this instance sets (all three, or delta_s only)
        self.channels = frozenset(self._channels)
        self._thrust = self.vehicle.nominal_thrust

    def reset(self) -> None:
        """Calls the policy's own ``reset()`` if it has one."""
        self._last = np.full(len(self._channels), np.nan)
        reset = getattr(self._fn, "reset", None)
        if callable(reset):
            reset()

    def step(self, meas: Measurement, ref: Reference) -> Command:
        """The policy's action for the observation of ``meas`` and ``ref`` (fins [rad], thrust [N]).

        Raises:
            ValueError: the policy returned an action of the wrong size.
        """
        action = np.asarray(self._fn(observation_of(meas, ref)), dtype=float).reshape(-1)
        if action.shape != (len(self._channels),):
            raise ValueError(
                f"policy {self.settings.policy or self._fn!r} returned {action.size} values; channels = "
                f"{self.settings.channels!r} needs {len(self._channels)}: {', '.join(self._channels)}"
            )
        self._last = action
        out = {"delta_s": 0.0, "delta_r": 0.0, "thrust": self._thrust}
        out.update({c: float(v) for c, v in zip(self._channels, action)})
        return Command(**out)

    def signals(self) -> dict[str, float]:
        """The latest action by channel (``action.delta_s``, ...)."""
        return {f"action.{c}": float(v) for c, v in zip(self._channels, self._last)}
