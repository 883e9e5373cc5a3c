"""The controller interface: what a controller sees, what it returns, how it is configured.

A controller is a function of time, measurement and its own state (it never reaches into the
plant). It sees a :class:`Measurement` (what a real vehicle measures, in the paper's frames: NED
world, depth positive down, SNAME body axes, pitch positive nose up, SI units, radians) and a
:class:`Reference` sample, and returns a :class:`~auv_env.plants.base.Command`. Its settings are
one frozen dataclass, validated at construction: an unknown or out-of-range setting raises
:class:`SettingsError` naming it.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from typing import Any, ClassVar

from auv_env.plants.base import Command, PlantState
from auv_env.vehicle import load_vehicle_params

#: the actuator channels of a :class:`~auv_env.plants.base.Command`
CHANNELS = ("delta_s", "delta_r", "thrust")


class SettingsError(ValueError):
    """A controller setting is unknown or out of range; the message names it."""


@dataclasses.dataclass(frozen=True)
class Measurement:
    """What the vehicle's sensors report at one sample (paper frames, SI units, radians).

    Attributes:
        t: time [s].
        depth: depth z [m], positive down.
        depth_rate: z' [m/s], positive diving.
        phi: roll [rad].
        theta: pitch [rad], positive nose up.
        psi: yaw (heading) [rad], from north towards east.
        u: surge velocity [m/s], body x.
        v: sway velocity [m/s], body y (starboard).
        w: heave velocity [m/s], body z (down).
        p: roll rate [rad/s].
        q: pitch rate [rad/s].
        r: yaw rate [rad/s].

    """

    t: float
    depth: float
    depth_rate: float
    phi: float
    theta: float
    psi: float
    u: float
    v: float
    w: float
    p: float
    q: float
    r: float

    #: field names in order (the order of :meth:`as_tuple` and of measurement-noise vectors)
    FIELDS: ClassVar[tuple[str, ...]] = (
        "t",
        "depth",
        "depth_rate",
        "phi",
        "theta",
        "psi",
        "u",
        "v",
        "w",
        "p",
        "q",
        "r",
    )

    @classmethod
    def from_state(cls, state: PlantState) -> Measurement:
        """The noise-free measurement of a plant state."""
        phi, theta, psi = (float(a) for a in state.euler)
        u, v, w, p, q, r = (float(a) for a in state.nu)
        return cls(
            t=float(state.t),
            depth=float(state.position_ned[2]),
            depth_rate=float(state.position_dot[2]),
            phi=phi,
            theta=theta,
            psi=psi,
            u=u,
            v=v,
            w=w,
            p=p,
            q=q,
            r=r,
        )

    def as_tuple(self) -> tuple[float, ...]:
        """The values in :attr:`FIELDS` order."""
        return tuple(getattr(self, f) for f in self.FIELDS)


@dataclasses.dataclass(frozen=True)
class Reference:
    """The references at one sample, with the derivatives model-based controllers need.

    Attributes:
        depth: desired depth z_d [m], positive down.
        depth_dot: z_d' [m/s].
        depth_ddot: z_d'' [m/s^2].
        depth_dddot: z_d''' [m/s^3] (the analytic alpha_2' of ``atsmc_ndo`` uses it).
        heading: desired yaw psi_d [rad].
        heading_dot: psi_d' [rad/s].
        speed: desired surge speed [m/s]; None: the controller's own setpoint.

    """

    depth: float
    depth_dot: float = 0.0
    depth_ddot: float = 0.0
    depth_dddot: float = 0.0
    heading: float = 0.0
    heading_dot: float = 0.0
    speed: float | None = None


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
        raise SettingsError(f"{type(settings).__name__}.{name} = {value!r} is out of range: must be {must}")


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
    """The vehicle's fin deflection limit [rad] from its model file (default of ``delta_max`` settings)."""
    return load_vehicle_params().fin_limit


def vehicle_thrust() -> float:
    """The vehicle's nominal thrust X_prop [N] from its model file (held by controllers not setting it)."""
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
        """Builds settings from keyword values; an unknown name raises :class:`SettingsError`."""
        known = [f.name for f in dataclasses.fields(cls)]
        for key in params:
            if key not in known:
                raise SettingsError(
                    f"unknown setting {key!r} for {cls.__name__}; known settings: {', '.join(known)}"
                )
        return cls(**params)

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

    """

    #: registry name
    name: ClassVar[str] = ""
    #: the frozen dataclass of this controller's settings
    settings_class: ClassVar[type[ControllerSettings]] = ControllerSettings
    #: the command channels this controller sets (a subset of :data:`CHANNELS`)
    channels: ClassVar[frozenset[str]] = frozenset(CHANNELS)

    def __init__(self, settings: ControllerSettings | None = None):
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
    def from_params(cls, **params: Any) -> Controller:
        """Builds the controller from keyword settings (validated; unknown names are errors)."""
        return cls(cls.settings_class.from_params(**params))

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
