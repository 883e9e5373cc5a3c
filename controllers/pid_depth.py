"""Cascaded depth -> pitch -> stern-plane PID, the classic autopilot of REMUS-class vehicles.

Outer loop (depth to pitch command), with feedforward of the reference's rate through
z' = -u sin(theta)::

    theta_c = clip(theta_ff + kp_z e_z + ki_z int e_z + kd_z (z' - z_d'), +-theta_max),
    e_z = z - z_d,   theta_ff = -asin(clip(z_d' / u, +-1))

(too deep, e_z > 0, asks for nose up). Inner loop (pitch to stern plane; positive delta_s
pitches the nose down, M_uu_ds < 0)::

    delta_s = clip(kp_theta e_t + ki_theta int e_t + kd_theta q, +-delta_max),   e_t = theta - theta_c

Anti-windup by conditional integration: an integrator holds while its loop's output is limited
and the error would drive it further into the limit. Both integrators advance by forward Euler at
the sample time.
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
    clip,
    require,
    require_finite,
    require_limit,
    vehicle_fin_limit,
)


@dataclasses.dataclass(frozen=True)
class PidDepthSettings(ControllerSettings):
    """Settings of ``pid_depth``.

    Attributes:
        sample_time: controller sample time [s].
        kp_z: depth proportional gain [rad/m] (>= 0).
        ki_z: depth integral gain [rad/(m s)] (>= 0).
        kd_z: depth-rate gain [rad s/m] (>= 0).
        theta_max: pitch-command limit [rad] (in (0, pi/2)).
        kp_theta: pitch proportional gain [rad/rad] (>= 0).
        ki_theta: pitch integral gain [1/s] (>= 0).
        kd_theta: pitch-rate gain [s] (>= 0).
        delta_max: stern-plane command limit [rad] (> 0; default the vehicle's fin limit).
        feedforward: use theta_ff from the reference's depth rate.

    """

    kp_z: float = 0.3
    ki_z: float = 0.02
    kd_z: float = 0.0
    theta_max: float = 0.5
    kp_theta: float = 2.0
    ki_theta: float = 0.5
    kd_theta: float = 1.5
    delta_max: float = dataclasses.field(default_factory=vehicle_fin_limit)
    feedforward: bool = True

    def validate(self) -> None:
        """Raises :class:`~controllers.base.SettingsError` naming the first bad setting."""
        super().validate()
        require_finite(self, "kp_z", "ki_z", "kd_z", "theta_max", "kp_theta", "ki_theta", "kd_theta")
        for name in ("kp_z", "ki_z", "kd_z", "kp_theta", "ki_theta", "kd_theta"):
            require(self, name, getattr(self, name) >= 0, ">= 0")
        require(self, "theta_max", 0 < self.theta_max < math.pi / 2, "in (0, pi/2) [rad]")
        require_limit(self, "delta_max")
        require(self, "feedforward", isinstance(self.feedforward, bool), "True or False")


class PidDepth(Controller):
    """Cascaded depth/pitch PID on the stern plane, with conditional-integration anti-windup."""

    name = "pid_depth"
    #: vectorized (:mod:`controllers.batched`): set below, after the batch class
    batch_class: ClassVar[type[batched.BatchController] | None] = None
    settings_class = PidDepthSettings
    channels = frozenset({"delta_s"})

    def _configure(self, settings: ControllerSettings) -> None:
        self._thrust = self.vehicle.nominal_thrust

    def reset(self) -> None:
        """Zeroes both integrators."""
        self._int_z = 0.0
        self._int_t = 0.0
        self._signals: dict[str, float] = {}

    def step(self, meas: Measurement, ref: Reference) -> Command:
        """The stern-plane command [rad] (rudder 0, nominal thrust); advances both integrators one sample."""
        s, ts = self.settings, self.sample_time
        assert isinstance(s, PidDepthSettings)
        e_z = meas.depth - ref.depth
        ff = 0.0
        if s.feedforward and meas.u > 0.1:
            ff = -math.asin(clip(ref.depth_dot / meas.u, 1.0))
        theta_raw = ff + s.kp_z * e_z + s.ki_z * self._int_z + s.kd_z * (meas.depth_rate - ref.depth_dot)
        theta_c = clip(theta_raw, s.theta_max)
        e_t = meas.theta - theta_c
        delta_raw = s.kp_theta * e_t + s.ki_theta * self._int_t + s.kd_theta * meas.q
        delta = clip(delta_raw, s.delta_max)
        self._signals = {
            "e_z": e_z,
            "theta_c": theta_c,
            "theta_ff": ff,
            "e_theta": e_t,
            "int_z": self._int_z,
            "int_theta": self._int_t,
            "delta_s_unsat": delta_raw,
        }
        # conditional integration: hold while limited and the error pushes further into the limit
        if theta_raw == theta_c or e_z * theta_raw < 0:
            self._int_z += ts * e_z
        if delta_raw == delta or e_t * delta_raw < 0:
            self._int_t += ts * e_t
        return Command(delta_s=delta, delta_r=0.0, thrust=self._thrust)

    def signals(self) -> dict[str, float]:
        """The last sample's errors, pitch command and feedforward, integrators and unlimited fin [m, rad]."""
        return dict(self._signals)


class PidDepthBatch(batched.BatchController):
    """``pid_depth`` for N runs at once, the scalar :meth:`PidDepth.step` array by array."""

    def reset(self) -> None:
        """Zeroes both integrators of every run."""
        names = ("kp_z", "ki_z", "kd_z", "theta_max", "kp_theta", "ki_theta", "kd_theta", "delta_max")
        self._k = {n: self.array(n) for n in names}
        self._ff = self.flag("feedforward", True)
        self._thrust = np.array([float(c._thrust) for c in self.controllers])  # type: ignore[attr-defined]
        self._int_z = np.zeros(self.n)
        self._int_t = np.zeros(self.n)
        self._ones = np.ones(self.n)
        self._signals: dict[str, np.ndarray] = {}

    def step(self, meas: batched.BatchMeasurement, ref: batched.BatchReference) -> np.ndarray:
        """The stern-plane command of every run; advances the integrators (see :meth:`PidDepth.step`)."""
        s, ts = self._k, self.sample_time
        e_z = meas.depth - ref.depth
        use = self._ff & (meas.u > 0.1)
        if use.all():  # every run (the usual case): no masked copies
            ff = -batched.libm(math.asin, batched.clip(ref.depth_dot / meas.u, self._ones))
        else:
            ff = np.zeros(self.n)
            if use.any():
                ratio = batched.clip(ref.depth_dot[use] / meas.u[use], np.ones(int(use.sum())))
                ff[use] = -batched.libm(math.asin, ratio)
        theta_raw = (
            ff + s["kp_z"] * e_z + s["ki_z"] * self._int_z + s["kd_z"] * (meas.depth_rate - ref.depth_dot)
        )
        theta_c = batched.clip(theta_raw, s["theta_max"])
        e_t = meas.theta - theta_c
        delta_raw = s["kp_theta"] * e_t + s["ki_theta"] * self._int_t + s["kd_theta"] * meas.q
        delta = batched.clip(delta_raw, s["delta_max"])
        self._signals = {
            "e_z": e_z,
            "theta_c": theta_c,
            "theta_ff": ff,
            "e_theta": e_t,
            "int_z": self._int_z,
            "int_theta": self._int_t,
            "delta_s_unsat": delta_raw,
        }
        grow_z = (theta_raw == theta_c) | (e_z * theta_raw < 0)
        grow_t = (delta_raw == delta) | (e_t * delta_raw < 0)
        self._int_z = np.where(grow_z, self._int_z + ts * e_z, self._int_z)
        self._int_t = np.where(grow_t, self._int_t + ts * e_t, self._int_t)
        return batched.commands(self.n, delta, 0.0, self._thrust)

    def signals(self) -> dict[str, np.ndarray]:
        """The last sample's signals (as the scalar's), each ``(N,)``."""
        return dict(self._signals)

    def native_settings(self) -> np.ndarray:
        """``(N, 9)``: kp_z, ki_z, kd_z, theta_max, kp_theta, ki_theta, kd_theta, delta_max, feedforward.

        What :mod:`auv_env.runs.native_loop`'s C step of this class takes (feedforward 1 or 0; its
        integrators start at 0).
        """
        return np.column_stack([*self._k.values(), self._ff.astype(float)])


PidDepth.batch_class = PidDepthBatch
