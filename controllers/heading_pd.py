"""Heading PD on the rudder.

    delta_r = clip(-(kp e_psi + kd (psi_d' - r)), +-delta_max),   e_psi = wrap(psi_d - psi)

The minus sign: N_uu_dr < 0, so a positive rudder turns the nose to port (negative yaw moment);
turning to starboard (e_psi > 0) needs a negative rudder.
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

import numpy as np

from auv_env.core.contracts import Command
from controllers import batched
from controllers.base import (
    Controller,
    ControllerSettings,
    Measurement,
    Reference,
    require,
    require_finite,
    require_limit,
    vehicle_fin_limit,
)

#: the signals of a step, in order
SIGNALS = ("e_psi", "delta_r_unsat")


@dataclasses.dataclass(frozen=True)
class HeadingPdSettings(ControllerSettings):
    """Settings of ``heading_pd``.

    Attributes:
        sample_time: controller sample time [s].
        kp: heading gain [rad of rudder per rad of heading error] (>= 0).
        kd: yaw-rate gain [s] (>= 0).
        delta_max: rudder command limit [rad] (> 0; default the vehicle's fin limit).

    """

    kp: float = 1.0
    kd: float = 1.0
    delta_max: float = dataclasses.field(default_factory=vehicle_fin_limit)

    def validate(self) -> None:
        """Raises :class:`~controllers.base.SettingsError` naming the first bad setting."""
        super().validate()
        require_finite(self, "kp", "kd")
        require(self, "kp", self.kp >= 0, ">= 0")
        require(self, "kd", self.kd >= 0, ">= 0")
        require_limit(self, "delta_max")


class HeadingPd(Controller):
    """Heading PD on the rudder (stern plane left at 0, nominal thrust)."""

    name = "heading_pd"
    #: vectorized (:mod:`controllers.batched`): set below, after the batch class
    batch_class: ClassVar[type[batched.BatchController] | None] = None
    settings_class = HeadingPdSettings
    channels = frozenset({"delta_r"})

    def _configure(self, settings: ControllerSettings) -> None:
        assert isinstance(settings, HeadingPdSettings)
        self._thrust = self.vehicle.nominal_thrust
        self._gains = (settings.kp, settings.kd, settings.delta_max)

    def reset(self) -> None:
        """Forgets the latest signals (the controller has no other state)."""
        self._sig: tuple[float, ...] = ()  # the latest step's (e_psi, delta_r_unsat)

    def step(self, meas: Measurement, ref: Reference) -> Command:
        """The rudder command [rad] for this sample (stern plane 0, nominal thrust)."""
        return Command(*self._fast_step(meas, ref))

    def _fast_step(self, meas: Measurement, ref: Reference) -> tuple[float, float, float]:
        """:meth:`step`'s channels as a tuple (delta_s, delta_r, thrust); the runner's fast path."""
        kp, kd, delta_max = self._gains
        # wrap_angle and clip written out (the same operations): this runs once per control period
        e = (ref.heading - meas.psi + math.pi) % (2.0 * math.pi) - math.pi
        raw = -(kp * e + kd * (ref.heading_dot - meas.r))
        delta = min(max(raw, -delta_max), delta_max)
        self._sig = (e, raw)
        return (0.0, delta, self._thrust)

    def signals(self) -> dict[str, float]:
        """The last sample's heading error ``e_psi`` and unlimited rudder ``delta_r_unsat`` [rad]."""
        return dict(zip(SIGNALS, self._sig))


class HeadingPdBatch(batched.BatchController):
    """``heading_pd`` for N runs at once, the scalar :meth:`HeadingPd.step` array by array."""

    def reset(self) -> None:
        """Forgets the latest signals."""
        self._k = {n: self.array(n) for n in ("kp", "kd", "delta_max")}
        self._thrust = np.array([float(c._thrust) for c in self.controllers])  # type: ignore[attr-defined]
        self._signals: dict[str, np.ndarray] = {}

    def step(self, meas: batched.BatchMeasurement, ref: batched.BatchReference) -> np.ndarray:
        """The rudder command of every run (see :meth:`HeadingPd.step`)."""
        s = self._k
        e = batched.wrap_angle(ref.heading - meas.psi)
        raw = -(s["kp"] * e + s["kd"] * (ref.heading_dot - meas.r))
        delta = batched.clip(raw, s["delta_max"])
        self._signals = {"e_psi": e, "delta_r_unsat": raw}
        return batched.commands(self.n, 0.0, delta, self._thrust)

    def signals(self) -> dict[str, np.ndarray]:
        """The last sample's ``e_psi`` and ``delta_r_unsat`` [rad], each ``(N,)``."""
        return dict(self._signals)

    def native_settings(self) -> np.ndarray:
        """``(N, 3)``: kp, kd, delta_max, what :mod:`auv_env.runs.native_loop`'s C step takes."""
        return np.column_stack(list(self._k.values()))


HeadingPd.batch_class = HeadingPdBatch
