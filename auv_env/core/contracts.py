"""The contract types: what passes between scenario, plant, controller and runner.

Both packages (``auv_env`` and ``controllers``) import these from here, so neither reaches into
the other's internals. All quantities use the paper's frames: NED world (x north, y east, z down),
SNAME body axes (x forward, y starboard, z down), pitch positive nose up, SI units, radians.

- :class:`Command`: what a controller returns and a plant applies (fins [rad], thrust [N]).
- :class:`Disturbance`: exogenous inputs of one plant advance (the paper's D_out, a current).
- :class:`InitialState`: where a run starts.
- :class:`PlantState`: the plant's true state at one instant.
- :class:`Measurement`: what the vehicle's sensors report (the controller's observation).
- :class:`Reference`: the references at one sample, with the derivatives controllers need.

The defaults of :class:`Command` (the nominal thrust) and :class:`InitialState` (the trim speed)
are the default vehicle's (``models/remus100``), read from its model file; for another vehicle use
its own (:meth:`Command.nominal`, :meth:`InitialState.trim`; ``Plant.reset()`` without an argument
starts at the plant's vehicle's trim state).
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import numpy as np

from auv_env.core.vehicle import load_vehicle

#: the default vehicle, whose nominal values are the defaults below (read from its model file)
_DEFAULT_VEHICLE = load_vehicle()

#: the actuator channels of a :class:`Command`
CHANNELS = ("delta_s", "delta_r", "thrust")


@dataclasses.dataclass(frozen=True)
class Command:
    """Actuator command.

    Attributes:
        delta_s: stern-plane deflection [rad]; positive gives a nose-down pitch moment.
        delta_r: rudder deflection [rad].
        thrust: propeller thrust [N] along body x (default: the default vehicle's nominal thrust
            X_prop).
    """

    delta_s: float = 0.0
    delta_r: float = 0.0
    thrust: float = _DEFAULT_VEHICLE.nominal_thrust

    def as_array(self) -> np.ndarray:
        """(delta_s [rad], delta_r [rad], thrust [N]) as one array."""
        return np.array([self.delta_s, self.delta_r, self.thrust], dtype=float)

    @classmethod
    def nominal(cls, vehicle) -> Command:
        """The command of a vehicle's trim state: fins at zero, its nominal thrust."""
        return cls(delta_s=0.0, delta_r=0.0, thrust=vehicle.nominal_thrust)


@dataclasses.dataclass(frozen=True)
class Disturbance:
    """Exogenous inputs acting on the plant during one advance.

    Attributes:
        d_out: pitch moment about body y [N m] (the paper's D_out).
        current_ned: water current velocity in NED [m/s] (north, east, down).
    """

    d_out: float = 0.0
    current_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclasses.dataclass(frozen=True)
class InitialState:
    """Initial condition in the paper's frames.

    Attributes:
        position_ned: body-origin position (x north, y east, z depth) [m].
        euler: (phi, theta, psi) roll, pitch (nose up positive), yaw [rad].
        nu: body velocities (u, v, w) [m/s] and rates (p, q, r) [rad/s] (default: the default
            vehicle's trim state, its ``trim`` keyframe).
    """

    position_ned: tuple[float, float, float] = (0.0, 0.0, 5.0)
    euler: tuple[float, float, float] = (0.0, 0.0, 0.0)
    nu: tuple[float, float, float, float, float, float] = _DEFAULT_VEHICLE.trim_nu

    @classmethod
    def trim(cls, vehicle, position_ned=(0.0, 0.0, 5.0), euler=(0.0, 0.0, 0.0)) -> InitialState:
        """A vehicle's trim state (its ``trim`` keyframe's speed) at a position NED [m] and attitude [rad]."""
        return cls(position_ned=tuple(position_ned), euler=tuple(euler), nu=vehicle.trim_nu)


@dataclasses.dataclass(frozen=True)
class PlantState:
    """Plant state in the paper's frames.

    Attributes:
        t: time [s].
        position_ned: body-origin position, NED [m]; position_ned[2] is depth (positive down).
        euler: (phi, theta, psi) [rad], ZYX convention, pitch positive nose up.
        quat: unit quaternion (w, x, y, z) rotating SNAME body vectors into NED.
        nu: (u, v, w, p, q, r), body-frame linear [m/s] and angular [rad/s] velocities.
        nu_dot: time derivative of nu [m/s^2, rad/s^2].
        position_dot: NED velocity of the body origin [m/s]; position_dot[2] is the depth rate.
    """

    t: float
    position_ned: np.ndarray
    euler: np.ndarray
    quat: np.ndarray
    nu: np.ndarray
    nu_dot: np.ndarray
    position_dot: np.ndarray

    @property
    def depth(self) -> float:
        """Depth z [m], NED, positive down."""
        return float(self.position_ned[2])

    def vector(self) -> np.ndarray:
        """(x, y, z, phi, theta, psi, u, v, w, p, q, r) as one array."""
        return np.concatenate([self.position_ned, self.euler, self.nu])


STATE_NAMES = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")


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

    @classmethod
    def from_samples(cls, depth: Any, heading: Any, speed: Any) -> Reference:
        """The references of three signal samples (each with ``value``, ``d1``, ``d2``, ``d3``).

        Args:
            depth: the depth signal's sample (value and three derivatives).
            heading: the heading signal's sample (value and first derivative used).
            speed: the speed signal's sample (its value; None: the controller's own setpoint).
        """
        return cls(
            depth=depth.value,
            depth_dot=depth.d1,
            depth_ddot=depth.d2,
            depth_dddot=depth.d3,
            heading=heading.value,
            heading_dot=heading.d1,
            speed=speed.value,
        )
