"""Surge-speed PI on the thrust, holding U_c (the paper's "main thruster mechanism").

    thrust = clip(T_ff + kp e_u + ki int e_u, [thrust_min, thrust_max]),
    e_u = u_d - u,   T_ff = -X_u|u| u_d |u_d|

T_ff is the thrust that balances the hull's surge drag at u_d (so the integrator only trims).
u_d is the reference speed, or the setting ``U_c`` when the reference carries none. Anti-windup
by conditional integration; forward Euler at the sample time.
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

import numpy as np

from auv_env.core.contracts import Command, Measurement, Reference
from auv_env.core.paper_constants import U_C
from auv_env.core.vehicle import load_vehicle_params
from controllers import batched
from controllers.base import Controller, ControllerSettings, require, require_finite

#: the signals of a step, in order
SIGNALS = ("e_u", "thrust_ff", "int_u", "thrust_unsat")


def _thrust_min() -> float:
    return load_vehicle_params().coef["thrust_min"]


def _thrust_max() -> float:
    return load_vehicle_params().coef["thrust_max"]


@dataclasses.dataclass(frozen=True)
class SpeedPiSettings(ControllerSettings):
    """Settings of ``speed_pi``.

    Attributes:
        sample_time: controller sample time [s].
        U_c: speed to hold when the reference has none [m/s] (> 0).
        kp: proportional gain [N/(m/s)] (>= 0).
        ki: integral gain [N/m] (>= 0).
        feedforward: add the drag-balancing thrust T_ff.
        thrust_min: lowest thrust command [N] (default the vehicle's).
        thrust_max: highest thrust command [N] (default the vehicle's).

    """

    U_c: float = U_C
    kp: float = 10.0
    ki: float = 2.0
    feedforward: bool = True
    thrust_min: float = dataclasses.field(default_factory=_thrust_min)
    thrust_max: float = dataclasses.field(default_factory=_thrust_max)

    def validate(self) -> None:
        """Raises :class:`~controllers.base.SettingsError` naming the first bad setting."""
        super().validate()
        require_finite(self, "U_c", "kp", "ki", "thrust_min", "thrust_max")
        require(self, "U_c", self.U_c > 0, "> 0 [m/s]")
        require(self, "kp", self.kp >= 0, ">= 0")
        require(self, "ki", self.ki >= 0, ">= 0")
        require(self, "thrust_max", self.thrust_max > self.thrust_min, "> thrust_min [N]")
        require(self, "feedforward", isinstance(self.feedforward, bool), "True or False")


class SpeedPi(Controller):
    """Surge-speed PI on the thrust (fins left at 0)."""

    name = "speed_pi"
    #: vectorized (:mod:`controllers.batched`): set below, after the batch class
    batch_class: ClassVar[type[batched.BatchController] | None] = None
    settings_class = SpeedPiSettings
    channels = frozenset({"thrust"})

    def _configure(self, settings: ControllerSettings) -> None:
        assert isinstance(settings, SpeedPiSettings)
        self._x_uu = self.vehicle.coef["X_uabsu"]
        s = settings
        self._gains = (s.U_c, s.kp, s.ki, s.feedforward, s.thrust_min, s.thrust_max, s.sample_time)

    def reset(self) -> None:
        """Zeroes the integrator."""
        self._int = 0.0
        self._sig: tuple[float, ...] = ()  # the latest step's signals, in SIGNALS order

    def step(self, meas: Measurement, ref: Reference) -> Command:
        """The thrust command [N] for this sample (fins 0); advances the integrator."""
        return Command(*self._fast_step(meas, ref))

    def _fast_step(self, meas: Measurement, ref: Reference) -> tuple[float, float, float]:
        """:meth:`step`'s channels as a tuple (delta_s, delta_r, thrust); the runner's fast path."""
        U_c, kp, ki, feedforward, thrust_min, thrust_max, ts = self._gains  # noqa: N806
        speed = ref.speed
        u_d = U_c if speed is None or not math.isfinite(speed) else speed
        e = u_d - meas.u
        ff = -self._x_uu * u_d * abs(u_d) if feedforward else 0.0
        integral = self._int
        raw = ff + kp * e + ki * integral
        thrust = min(max(raw, thrust_min), thrust_max)
        self._sig = (e, ff, integral, raw)
        if raw == thrust or e * (raw - thrust) < 0:
            self._int = integral + ts * e
        return (0.0, 0.0, thrust)

    def signals(self) -> dict[str, float]:
        """The last sample's speed error [m/s], integrator [m], feedforward and unlimited thrust [N]."""
        return dict(zip(SIGNALS, self._sig))


class SpeedPiBatch(batched.BatchController):
    """``speed_pi`` for N runs at once, the scalar :meth:`SpeedPi.step` array by array."""

    def reset(self) -> None:
        """Zeroes every run's integrator."""
        self._k = {n: self.array(n) for n in ("U_c", "kp", "ki", "thrust_min", "thrust_max")}
        self._ff = self.flag("feedforward", True)
        self._x_uu = np.array([float(c._x_uu) for c in self.controllers])  # type: ignore[attr-defined]
        self._int = np.zeros(self.n)
        self._signals: dict[str, np.ndarray] = {}

    def step(self, meas: batched.BatchMeasurement, ref: batched.BatchReference) -> np.ndarray:
        """The thrust command of every run; advances the integrators (see :meth:`SpeedPi.step`)."""
        s = self._k
        u_d = np.where(np.isfinite(ref.speed), ref.speed, s["U_c"])
        e = u_d - meas.u
        ff = np.where(self._ff, -self._x_uu * u_d * np.abs(u_d), 0.0)
        raw = ff + s["kp"] * e + s["ki"] * self._int
        thrust = np.minimum(np.maximum(raw, s["thrust_min"]), s["thrust_max"])
        self._signals = {"e_u": e, "thrust_ff": ff, "int_u": self._int, "thrust_unsat": raw}
        grow = (raw == thrust) | (e * (raw - thrust) < 0)
        self._int = np.where(grow, self._int + self.sample_time * e, self._int)
        return batched.commands(self.n, 0.0, 0.0, thrust)

    def signals(self) -> dict[str, np.ndarray]:
        """The last sample's signals (as the scalar's), each ``(N,)``."""
        return dict(self._signals)

    def native_settings(self) -> np.ndarray:
        """``(N, 7)``: U_c, kp, ki, thrust_min, thrust_max, feedforward (1/0), X_u|u|.

        What :mod:`auv_env.runs.native_loop`'s C step of this class takes (its integrator starts at 0).
        """
        return np.column_stack([*self._k.values(), self._ff.astype(float), self._x_uu])


SpeedPi.batch_class = SpeedPiBatch
