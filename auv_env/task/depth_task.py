"""The depth-tracking task as array functions: observations, actions, reward, loss.

One place defines what a learning agent sees, what it commands, how it is scored and when an
episode is lost, for every environment over the testbed (the Gymnasium environment
:mod:`auv_env.envs.gym_env`, and the ``policy`` controller that flies a trained agent in ``auv run``).
The functions take arrays whose leading axis holds N vehicles (shape (N, ...)), so a vector
environment that steps N vehicles at once uses them unchanged; a single environment passes N = 1.

Everything is in the paper's frames: NED world (depth positive down), SNAME body axes, pitch
positive nose up, SI units, radians.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from auv_env.core.vehicle import vehicle_of
from auv_env.task.verdict import DEFAULTS as _VERDICT

#: the measured channels of an observation, in order (``auv_env.core.contracts.Measurement`` but t)
MEASURED = ("depth", "depth_rate", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
#: the reference channels of an observation, in order
REFERENCED = ("z_ref", "z_ref_dot", "z_ref_ddot", "psi_ref", "u_ref")
#: every channel of an observation vector, in order
OBSERVATION = (*MEASURED, *REFERENCED)
#: the command channels an action can hold, in order
COMMANDS = ("delta_s", "delta_r", "thrust")
#: ``channels`` option -> the command channels the action holds (the others come from controllers)
CHANNEL_SETS = {"all": COMMANDS, "depth": ("delta_s",)}


#: the largest speed [m/s] and angular rate [rad/s] of the observation box: an envelope far beyond
#: what a propeller-driven AUV reaches (REMUS 100 tops out near 2.5 m/s), not a limit of the physics
ENVELOPE_SPEED = 20.0
ENVELOPE_RATE = 4.0 * math.pi
#: the depth range [m] of the observation box: 100 m above the surface to the deepest ocean (11 km)
ENVELOPE_DEPTH = (-100.0, 11_000.0)
#: channel -> (low, high) of the observation box. The Euler angles' are the physics' (phi, psi from
#: atan2 in [-pi, pi], theta from asin in [-pi/2, pi/2], as the plant reports them); the others are
#: the envelope above. A reading outside (sensor noise at an angle's end, a diverging run) is
#: clipped to the box (:func:`clip_observation`).
OBSERVATION_BOUNDS: dict[str, tuple[float, float]] = {
    "depth": ENVELOPE_DEPTH,
    "depth_rate": (-ENVELOPE_SPEED, ENVELOPE_SPEED),
    "phi": (-math.pi, math.pi),
    "theta": (-math.pi / 2.0, math.pi / 2.0),
    "psi": (-math.pi, math.pi),
    **{c: (-ENVELOPE_SPEED, ENVELOPE_SPEED) for c in ("u", "v", "w")},
    **{c: (-ENVELOPE_RATE, ENVELOPE_RATE) for c in ("p", "q", "r")},
    "z_ref": ENVELOPE_DEPTH,
    "z_ref_dot": (-ENVELOPE_SPEED, ENVELOPE_SPEED),
    "z_ref_ddot": (-ENVELOPE_SPEED, ENVELOPE_SPEED),
    "psi_ref": (-math.pi, math.pi),
    "u_ref": (-ENVELOPE_SPEED, ENVELOPE_SPEED),
}
#: the observation box, in :data:`OBSERVATION` order
OBSERVATION_LOW = np.array([OBSERVATION_BOUNDS[c][0] for c in OBSERVATION])
OBSERVATION_HIGH = np.array([OBSERVATION_BOUNDS[c][1] for c in OBSERVATION])
#: ``action_scale`` option values: ``normalized`` ([-1, 1] per channel), ``physical`` (rad, N)
ACTION_SCALES = ("normalized", "physical")


def clip_observation(obs: np.ndarray) -> np.ndarray:
    """Observations (shape (..., 16)) clipped to :data:`OBSERVATION_LOW`, :data:`OBSERVATION_HIGH`.

    The reference's heading psi_d is wrapped to [-pi, pi) first (a heading reference may wind
    past pi); every other channel is clipped.
    """
    obs = np.array(obs, dtype=float, copy=True)
    i = OBSERVATION.index("psi_ref")
    psi_d = obs[..., i]
    outside = np.abs(psi_d) > math.pi
    if np.any(outside):
        obs[..., i] = np.where(outside, wrap(psi_d), psi_d)
    return np.clip(obs, OBSERVATION_LOW, OBSERVATION_HIGH)


def check_action_scale(action_scale: str) -> str:
    """``action_scale`` itself.

    Raises:
        ValueError: not one of :data:`ACTION_SCALES`.
    """
    if action_scale not in ACTION_SCALES:
        raise ValueError(f"action_scale = {action_scale!r}: must be one of {ACTION_SCALES}")
    return action_scale


def normalizable(low: np.ndarray, high: np.ndarray, names: tuple[str, ...]) -> None:
    """Checks that every channel of a physical action box is finite, so [-1, 1] can map onto it.

    Raises:
        ValueError: an infinite limit (e.g. ``actuators.fin_limit = inf``), naming the channel.
    """
    for c, lo, hi in zip(names, low, high):
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise ValueError(
                f"action_scale = 'normalized': {c} has no finite limits ({float(lo)!r}, {float(hi)!r}); "
                "give the scenario finite actuator limits (actuators.fin_limit) "
                "or use action_scale = 'physical'"
            )


def to_physical(action: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Normalized actions in [-1, 1] (clipped to it) -> physical ones in [low, high].

    ``mid + a * half`` with ``mid = (low + high) / 2``, ``half = (high - low) / 2``: -1 -> low,
    0 -> mid, 1 -> high; a symmetric fin box maps exactly (``a * fin_limit``).

    Args:
        action: shape (..., k), normalized.
        low: shape (k,), the physical box's low end (delta_s, delta_r [rad], thrust [N]).
        high: shape (k,), its high end.
    """
    a = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
    low, high = np.asarray(low, float), np.asarray(high, float)
    return (low + high) / 2.0 + a * ((high - low) / 2.0)


def to_normalized(action: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Physical actions in [low, high] -> normalized ones in [-1, 1] (the inverse of :func:`to_physical`)."""
    low, high = np.asarray(low, float), np.asarray(high, float)
    return (np.asarray(action, dtype=float) - (low + high) / 2.0) / ((high - low) / 2.0)


def observation(measured: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Observation vectors from measurements and reference samples.

    Args:
        measured: shape (N, 11), the channels of :data:`MEASURED` [m, m/s, rad, m/s, rad/s], as the
            sensors report them (noise included).
        reference: shape (N, 5), the channels of :data:`REFERENCED`: z_d [m], z_d' [m/s],
            z_d'' [m/s^2], psi_d [rad], u_d [m/s].

    Returns:
        Shape (N, 16), float64, the channels of :data:`OBSERVATION`.
    """
    return np.concatenate([np.asarray(measured, float), np.asarray(reference, float)], axis=-1)


def observation_of(meas: Any, ref: Any) -> np.ndarray:
    """The observation vector, shape (16,), of one ``Measurement`` and one ``Reference``.

    Args:
        meas: a :class:`auv_env.core.contracts.Measurement`.
        ref: a :class:`auv_env.core.contracts.Reference`; a ``speed`` of None reads as the measured u.
    """
    speed = meas.u if ref.speed is None else ref.speed
    return np.array(
        [getattr(meas, c) for c in MEASURED] + [ref.depth, ref.depth_dot, ref.depth_ddot, ref.heading, speed],
        dtype=float,
    )


def action_bounds(
    channels: str, fin_limit: float, thrust_limits: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of an action: fins within +-fin_limit [rad], thrust within its limits [N].

    Args:
        channels: ``"all"`` (delta_s, delta_r, thrust) or ``"depth"`` (delta_s only).
        fin_limit: fin deflection limit [rad] (inf: unlimited).
        thrust_limits: (min, max) thrust [N].

    Raises:
        ValueError: an unknown ``channels`` value.
    """
    names = channel_names(channels)
    low = {"delta_s": -fin_limit, "delta_r": -fin_limit, "thrust": thrust_limits[0]}
    high = {"delta_s": fin_limit, "delta_r": fin_limit, "thrust": thrust_limits[1]}
    return np.array([low[c] for c in names], float), np.array([high[c] for c in names], float)


def thrust_limits(settings: Mapping[str, Any], vehicle: Any = None) -> tuple[float, float]:
    """(min, max) thrust [N]: the scenario's vehicle's ``thrust_min``, ``thrust_max``, overrides applied.

    Args:
        settings: the resolved scenario.
        vehicle: its vehicle with the overrides (:func:`auv_env.core.vehicle.vehicle_of`,
            the default); a :class:`~auv_env.core.vehicle.Vehicle`.
    """
    if vehicle is None:
        vehicle = vehicle_of(settings)
    lo, hi = vehicle.thrust_limits
    return float(lo), float(hi)


def channel_names(channels: str) -> tuple[str, ...]:
    """The command channels of the ``channels`` option (see :data:`CHANNEL_SETS`).

    Raises:
        ValueError: not a key of :data:`CHANNEL_SETS`.
    """
    if channels not in CHANNEL_SETS:
        raise ValueError(f"channels = {channels!r}: must be one of {tuple(CHANNEL_SETS)}")
    return CHANNEL_SETS[channels]


def full_command(action: np.ndarray, others: np.ndarray, channels: str) -> np.ndarray:
    """Commands (delta_s, delta_r, thrust) from actions and the channels the action does not hold.

    Args:
        action: shape (N, k), the channels of ``channels`` (k = 3 for ``all``, 1 for ``depth``).
        others: shape (N, 3), commands from elsewhere (the scenario's heading and speed loops); only
            the channels the action does not hold are used.
        channels: ``"all"`` or ``"depth"``.

    Returns:
        Shape (N, 3): delta_s [rad], delta_r [rad], thrust [N].
    """
    out = np.array(others, dtype=float, copy=True)
    idx = [COMMANDS.index(c) for c in channel_names(channels)]
    out[:, idx] = action
    return out


@dataclasses.dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward's parts. Each part is minus a weighted square times the control period.

    With the defaults, the return of an episode is minus the integral of the squared depth error,
    sum_k (z_k+1 - z_d,k+1)^2 dt [m^2 s], whatever the control period.

    Attributes:
        depth: weight of the squared depth error (z - z_d)^2 [1/m^2].
        heading: weight of the squared heading error wrap(psi - psi_d)^2 [1/rad^2].
        speed: weight of the squared surge-speed error (u - u_d)^2 [s^2/m^2].
        fins: weight of the squared applied fin angles delta_s^2 + delta_r^2 [1/rad^2].
        lost: penalty subtracted once, in the period where the episode is lost or diverges [s]
            (the other parts are in the same unit: weight x square x dt; 0: none).
    """

    depth: float = 1.0
    heading: float = 0.0
    speed: float = 0.0
    fins: float = 0.0
    lost: float = 0.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0):
                raise ValueError(f"reward weight {f.name} = {v!r}: must be a finite number >= 0")

    @classmethod
    def from_mapping(cls, weights: Mapping[str, float] | None) -> RewardWeights:
        """Weights from a mapping of part name -> weight (missing parts keep their defaults).

        Raises:
            ValueError: an unknown part name, or a weight that is negative or not finite.
        """
        weights = dict(weights or {})
        known = [f.name for f in dataclasses.fields(cls)]
        for k in weights:
            if k not in known:
                raise ValueError(f"unknown reward part {k!r}; parts: {', '.join(known)}")
        return cls(**weights)


#: the parts of the reward, in order (keys of :func:`reward_parts`)
REWARD_PARTS = ("depth", "heading", "speed", "fins", "lost")


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles [rad] wrapped to [-pi, pi)."""
    return (np.asarray(a, float) + math.pi) % (2.0 * math.pi) - math.pi


def reward_parts(
    state: np.ndarray,
    reference: np.ndarray,
    applied: np.ndarray,
    lost: np.ndarray,
    weights: RewardWeights,
    dt: float,
) -> dict[str, np.ndarray]:
    """The parts of the reward of one control period; the reward is their sum.

    Args:
        state: shape (N, 4), the true (noise-free) z [m], theta [rad], psi [rad], u [m/s] at the
            end of the period.
        reference: shape (N, 5), the :data:`REFERENCED` channels at the end of the period.
        applied: shape (N, 3), the fin angles [rad] and thrust [N] the actuators applied.
        lost: shape (N,), bool: the episode was lost or diverged in this period.
        weights: the weights.
        dt: the control period [s].

    Returns:
        Part name (:data:`REWARD_PARTS`) -> shape (N,) array, each <= 0.
    """
    state, reference, applied = (np.asarray(a, float) for a in (state, reference, applied))
    e_z = state[:, 0] - reference[:, 0]
    e_psi = wrap(state[:, 2] - reference[:, 3])
    e_u = state[:, 3] - reference[:, 4]
    fins = applied[:, 0] ** 2 + applied[:, 1] ** 2
    return {
        "depth": -dt * weights.depth * e_z**2,
        "heading": -dt * weights.heading * e_psi**2,
        "speed": -dt * weights.speed * e_u**2,
        "fins": -dt * weights.fins * fins,
        "lost": -weights.lost * np.asarray(lost, float),
    }


@dataclasses.dataclass(frozen=True)
class LossLimits:
    """When a run counts as lost: the depth error after a settling time, or the pitch, too large.

    Lost now: |z - z_d| above ``depth_error`` at t >= ``after``, or |theta| beyond ``pitch`` at any
    time. The defaults are the thresholds of the run verdicts (:data:`auv_env.task.verdict.DEFAULTS`),
    but not quite their definition: the ``lost`` verdict (:func:`auv_env.task.verdict.judge`) counts the
    pitch only over t >= ``t_start`` as well, and reads its thresholds from the scenario's
    ``[verdict]`` table; an episode also ends on a pitch beyond the limit in the first seconds,
    where the vehicle is already looping (tests/test_gym_env.py pins both definitions).

    Attributes:
        depth_error: largest depth error [m] after ``after``.
        after: time from which the depth error counts [s].
        pitch: largest |pitch| [rad] (60 deg).
    """

    depth_error: float = _VERDICT["max_depth_error"]
    after: float = _VERDICT["t_start"]
    pitch: float = _VERDICT["max_pitch"]

    def __post_init__(self) -> None:
        for name in ("depth_error", "after", "pitch"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and v >= 0 and not math.isnan(v)):
                raise ValueError(f"loss limit {name} = {v!r}: must be a number >= 0")

    @classmethod
    def from_mapping(cls, limits: Mapping[str, float] | None) -> LossLimits:
        """Limits from a mapping of field name -> value (missing fields keep their defaults).

        Raises:
            ValueError: an unknown name, or a value that is negative or not a number.
        """
        limits = dict(limits or {})
        known = [f.name for f in dataclasses.fields(cls)]
        for k in limits:
            if k not in known:
                raise ValueError(f"unknown loss limit {k!r}; limits: {', '.join(known)}")
        return cls(**limits)


def lost(t: np.ndarray, depth_error: np.ndarray, theta: np.ndarray, limits: LossLimits) -> np.ndarray:
    """Whether each vehicle is lost now (bool, shape (N,)).

    Args:
        t: shape (N,), time [s].
        depth_error: shape (N,), z - z_d [m].
        theta: shape (N,), pitch [rad].
        limits: the thresholds.
    """
    t, e, th = (np.asarray(a, float) for a in (t, depth_error, theta))
    return ((t >= limits.after) & (np.abs(e) > limits.depth_error)) | (np.abs(th) > limits.pitch)
