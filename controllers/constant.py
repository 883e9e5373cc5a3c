"""Fixed actuator settings, for open-loop runs."""

from __future__ import annotations

import dataclasses

from auv_env.plants.base import Command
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
    settings_class = ConstantSettings

    def reset(self) -> None:
        """Nothing to reset: the controller has no state."""
        pass

    def step(self, meas: Measurement, ref: Reference) -> Command:
        """The settings' delta_s, delta_r [rad] and thrust [N], whatever the measurement."""
        s = self.settings
        assert isinstance(s, ConstantSettings)
        return Command(delta_s=s.delta_s, delta_r=s.delta_r, thrust=s.thrust)
