"""The controller interface: what a controller sees, what it returns, how it is configured.

A controller is a function of time, measurement and its own state (it never reaches into the
plant). It sees a :class:`Measurement` (what a real vehicle measures, in the paper's frames: NED
world, depth positive down, SNAME body axes, pitch positive nose up, SI units, radians) and a
:class:`Reference` sample, and returns a :class:`~auv_env.core.contracts.Command`. Its settings are
one frozen dataclass, validated at construction: an unknown or out-of-range setting raises
:class:`SettingsError` naming it.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from typing import Any, ClassVar

from auv_env.core.contracts import CHANNELS, Command, Measurement, Reference
from auv_env.core.settings import (  # SettingsError re-exported: key and value as data
    SettingsError,
    built_once,
)
from auv_env.core.vehicle import Vehicle, load_vehicle, load_vehicle_params

# --------------------------------------------------------------------------------------------
# settings


def require(settings: Any, name: str, ok: bool, must: str) -> None:
    """Raises :class:`SettingsError` naming ``name`` unless ``ok``.

    Args:
        settings: the settings object (its class name goes into the message).
        name: the setting's field name.
        ok: whether the value is acceptable.
        must: what the value must be, e.g. ``"> 0"``.

    """
    if not ok:
        value = getattr(settings, name)
        owner = type(settings).__name__
        raise SettingsError(
            f"{owner}.{name} = {value!r} is out of range: must be {must}",
            key=name,
            value=value,
            must=must,
            owner=owner,
        )


def require_finite(settings: Any, *names: str) -> None:
    """Every named setting must be a finite real number."""
    for n in names:
        v = getattr(settings, n)
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        require(settings, n, ok, "a finite number")


def require_limit(settings: Any, name: str) -> None:
    """The named setting must be a command limit: a positive real number [rad], or inf (unlimited)."""
    v = getattr(settings, name)
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0
    require(settings, name, ok, "> 0 [rad] (inf: unlimited)")


def require_choice(settings: Any, name: str, choices: tuple[str, ...]) -> None:
    """The named setting must be one of ``choices``."""
    require(settings, name, getattr(settings, name) in choices, f"one of {choices}")


def vehicle_fin_limit() -> float:
    """The default vehicle's fin deflection limit [rad] from its model file (default of ``delta_max``)."""
    return load_vehicle_params().fin_limit


def vehicle_thrust() -> float:
    """The default vehicle's nominal thrust X_prop [N] from its model file (a settings default).

    A controller's own vehicle (with a scenario's overrides) is ``self.vehicle``; its nominal
    thrust is ``self.vehicle.nominal_thrust``.
    """
    return load_vehicle_params().coef["X_prop"]


@dataclasses.dataclass(frozen=True)
class ControllerSettings:
    """Settings every controller has.

    Attributes:
        sample_time: controller sample time [s]; the runner calls ``step`` this often.

    """

    sample_time: float = 0.01

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Raises :class:`SettingsError` naming the first bad setting (subclasses extend this)."""
        require_finite(self, "sample_time")
        require(self, "sample_time", self.sample_time > 0, "> 0 [s]")

    @classmethod
    def from_params(cls, **params: Any) -> ControllerSettings:
        """Builds settings from keyword values; an unknown name raises :class:`SettingsError`.

        Equal values give the one (frozen) instance, validated once
        (:func:`~auv_env.core.settings.built_once`).
        """
        return built_once(cls, params)

    def replace(self, **changes: Any) -> ControllerSettings:
        """A validated copy with ``changes`` applied (unknown names raise :class:`SettingsError`)."""
        return self.from_params(**{**dataclasses.asdict(self), **changes})


# --------------------------------------------------------------------------------------------
# controller


class Controller(abc.ABC):
    """A sampled-data controller.

    Subclasses set :attr:`name`, :attr:`settings_class` and :attr:`channels`, and implement
    :meth:`reset`, :meth:`step` and (optionally) :meth:`signals`.

    Args:
        settings: an instance of :attr:`settings_class` (default: its defaults).
        vehicle: the vehicle whose model the controller uses (its coefficients, nominal thrust),
            with the scenario's overrides applied (:class:`~auv_env.core.vehicle.Vehicle`); None: the
            default vehicle, read from its model file.

    Attributes:
        settings: the validated settings.
        vehicle: the vehicle (model constants are derived from it in :meth:`_configure`).

    """

    #: registry name
    name: ClassVar[str] = ""
    #: the frozen dataclass of this controller's settings
    settings_class: ClassVar[type[ControllerSettings]] = ControllerSettings
    #: the command channels this controller sets (a subset of :data:`CHANNELS`)
    channels: ClassVar[frozenset[str]] = frozenset(CHANNELS)

    def __init__(self, settings: ControllerSettings | None = None, vehicle: Vehicle | None = None):
        self.vehicle = vehicle if vehicle is not None else load_vehicle()
        if settings is None:
            settings = self.settings_class()
        if not isinstance(settings, self.settings_class):
            raise TypeError(
                f"{type(self).__name__} needs {self.settings_class.__name__}, got {type(settings).__name__}"
            )
        self.settings = settings
        self._configure(settings)
        self.reset()

    def _configure(self, settings: ControllerSettings) -> None:
        """Hook: derives constant data (model constants, filters) from validated settings."""

    @classmethod
    def from_params(cls, vehicle: Vehicle | None = None, **params: Any) -> Controller:
        """Builds the controller from keyword settings (validated; unknown names are errors).

        Args:
            vehicle: the vehicle of the controller's model (None: the default vehicle).
            **params: the settings.
        """
        settings = cls.settings_class.from_params(**params)
        return cls(settings) if vehicle is None else cls(settings, vehicle=vehicle)

    @property
    def sample_time(self) -> float:
        """Sample time [s]."""
        return self.settings.sample_time

    @abc.abstractmethod
    def reset(self) -> None:
        """Clears the internal state (integrators, observers, filters) to its initial value."""

    @abc.abstractmethod
    def step(self, meas: Measurement, ref: Reference) -> Command:
        """Computes the command for this sample and advances the internal state by one sample time.

        Args:
            meas: the measurement at this sample.
            ref: the references at this sample.

        Returns:
            The command to hold until the next sample (fins [rad], thrust [N]).

        """

    def signals(self) -> dict[str, float]:
        """Internal signals of the latest ``step`` by name (empty before the first step)."""
        return {}


def sign(x: float) -> float:
    """The sign of ``x`` as -1.0, 0.0 or 1.0, zero at zero (the paper's definition under eq. 17)."""
    return float((x > 0) - (x < 0))


def sig(x: float, r: float) -> float:
    """sig^r(x) = |x|^r sign(x)."""
    return abs(x) ** r * sign(x)


def clip(x: float, limit: float) -> float:
    """X limited to [-limit, limit] (limit may be inf)."""
    return min(max(x, -limit), limit)


def wrap_angle(a: float) -> float:
    """Angle [rad] wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi
