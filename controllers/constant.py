"""Fixed actuator settings, for open-loop runs."""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from auv_env.core.contracts import Command
from controllers import batched
from controllers.base import (
    Controller,
    ControllerSettings,
    Measurement,
    Reference,
    require_finite,
    vehicle_thrust,
)


@dataclasses.dataclass(frozen=True)
class ConstantSettings(ControllerSettings):
    """Settings of ``constant``.

    Attributes:
        sample_time: controller sample time [s].
        delta_s: stern plane [rad].
        delta_r: rudder [rad].
        thrust: thrust [N] (default the vehicle's nominal X_prop, 3.86 N).

    """

    delta_s: float = 0.0
    delta_r: float = 0.0
    thrust: float = dataclasses.field(default_factory=vehicle_thrust)

    def validate(self) -> None:
        """Raises :class:`~controllers.base.SettingsError` unless the fin angles and the thrust are finite."""
        super().validate()
        require_finite(self, "delta_s", "delta_r", "thrust")


class ConstantCommand(Controller):
    """Holds the command given by its settings."""

    name = "constant"
    #: vectorized (:mod:`controllers.batched`): set below, after the batch class
    batch_class: ClassVar[type[batched.BatchController] | None] = None
    settings_class = ConstantSettings

    def reset(self) -> None:
        """Nothing to reset: the controller has no state."""
        pass

    def step(self, meas: Measurement, ref: Reference) -> Command:
        """The settings' delta_s, delta_r [rad] and thrust [N], whatever the measurement."""
        s = self.settings
        assert isinstance(s, ConstantSettings)
        return Command(delta_s=s.delta_s, delta_r=s.delta_r, thrust=s.thrust)


class ConstantBatch(batched.BatchController):
    """``constant`` for N runs at once."""

    def reset(self) -> None:
        """Reads every run's fixed command."""
        ds, dr, th = self.array("delta_s"), self.array("delta_r"), self.array("thrust")
        self._cmd = batched.commands(self.n, ds, dr, th)

    def step(self, meas: batched.BatchMeasurement, ref: batched.BatchReference) -> np.ndarray:
        """Every run's delta_s, delta_r [rad] and thrust [N]."""
        return self._cmd.copy()


ConstantCommand.batch_class = ConstantBatch
