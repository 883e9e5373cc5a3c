"""``auv_testbed/DepthTracking-v0``: the Gymnasium environment built from a scenario file.

``gymnasium.make("auv_testbed/DepthTracking-v0")`` flies :data:`DEFAULT_SCENARIO` (the paper's case 1
on the 6-DOF plant with the fin limit); ``scenario=`` takes a file or a shipped scenario's name
(``scenario="paper_case1"``, as ``auv run`` takes it).
Everything comes from the scenario: the plant (``mujoco6dof`` or ``reduced3``) with its vehicle
overrides and actuator limits, the initial state, the depth, heading and speed references, the
disturbances, the sensors and measurement noise, the seed and the duration. An episode is the scenario's run,
one environment step per control period (default: the scenario controller's sample time), timed
exactly as :func:`auv_env.loop.runner.run_closed_loop` times a run (the disturbance is sampled every
physics step, the action held over the period), so that with the same actions the environment and
``auv run`` give the same numbers bit for bit.

- Observation (Box, float64, 16): what the vehicle measures, through the scenario's ``[sensors]``
  (:mod:`auv_env.sim.sensors`: noise, bias, lag, sample rate) and its white ``[noise]`` (depth [m],
  depth rate [m/s], phi, theta, psi [rad], u, v, w [m/s], p, q, r [rad/s]), then the reference
  (z_d [m], z_d' [m/s], z_d'' [m/s^2], psi_d [rad], u_d [m/s]); names in :data:`OBSERVATION`.
  Finite bounds (:data:`auv_env.task.depth_task.OBSERVATION_BOUNDS`): the Euler angles' own ranges
  (phi, psi, psi_d in [-pi, pi], theta in [-pi/2, pi/2]); depths from 100 m above the surface to
  11 km, speeds within 20 m/s, rates within 4 pi rad/s (an envelope, not physics); a reading outside
  is clipped to the box.
- Action (Box, float64): ``channels="all"``: (delta_s, delta_r, thrust); ``channels="depth"``:
  (delta_s,) only, with the rudder and thrust from the heading and speed controllers of the
  scenario's composite (rudder 0 and the nominal thrust where it has none). ``action_scale="normalized"``
  (default): each channel in [-1, 1], mapped linearly onto the scenario's fin limit (-1: -fin_limit,
  1: +fin_limit) and the vehicle's thrust limits (-1: thrust_min, 1: thrust_max);
  ``action_scale="physical"``: rad and N within those limits (``physical_action_space``).
  Actions outside the box are clipped to it.
- Reward: minus weighted squares times the control period (:class:`~auv_env.task.depth_task.RewardWeights`;
  default: minus the squared depth error times dt, so the return is minus the integral of the
  squared depth error [m^2 s]); its parts are in ``info["reward_parts"]``.
- ``terminated``: the vehicle is lost (|z - z_d| above 5 m after 10 s, or |pitch| beyond 60 deg:
  :class:`~auv_env.task.depth_task.LossLimits`, the thresholds are options) or the plant diverged
  (``info["diverged"]`` says why). ``truncated``: the scenario's duration is reached.
- ``render_mode="rgb_array"``: headless frames of the vehicle (:class:`auv_env.views.render.VehicleRenderer`).

N environments in one call: ``gymnasium.make_vec("auv_testbed/DepthTracking-v0", num_envs=N,
vectorization_mode="vector_entry_point", scenario=...)`` (:mod:`auv_env.envs.gym_vector`, the batch engine).

Seeds: ``reset(seed=s)`` seeds the sensors, the noise and the stochastic disturbances exactly as
``auv run`` with ``seed = s``; the first reset without a seed uses the scenario's seed; later resets
without a seed draw a new one from the environment's generator.
"""

from __future__ import annotations

import pathlib
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

try:
    import gymnasium
    from gymnasium import spaces
except ImportError as exc:  # the optional dependency of the `gym` extra
    raise ImportError(
        "auv_env.envs.gym_env needs Gymnasium: pip install 'auv-testbed[gym]' (or pip install gymnasium)"
    ) from exc

from auv_env.core.contracts import Command, Disturbance, Measurement, PlantState, Reference
from auv_env.core.seeding import seed_rngs
from auv_env.core.vehicle import vehicle_of
from auv_env.envs.gym_registration import ENV_ID
from auv_env.plants.base import PlantDivergedError, steps_for
from auv_env.scenario import build
from auv_env.scenario.load import Scenario, find_scenario, load_scenario
from auv_env.sim.references import Constant
from auv_env.task import depth_task as task
from auv_env.task.depth_task import OBSERVATION, LossLimits, RewardWeights, thrust_limits
from auv_env.views.render import VehicleRenderer
from controllers.composite import Composite

__all__ = ["DEFAULT_SCENARIO", "ENV_ID", "DepthTrackingEnv", "helper_controller", "thrust_limits"]

#: the scenario of ``gymnasium.make(ENV_ID)`` with no arguments: the paper's case 1 on the 6-DOF
#: plant with the fin limit, 100 s (a shipped scenario's name)
DEFAULT_SCENARIO = "paper_case1_6dof_limited"


def _settings(scenario: Any, overrides: Iterable[str]) -> dict[str, Any]:
    """Resolved settings from a path or shipped name, a loaded ``Scenario`` or resolved settings."""
    overrides = list(overrides)
    if isinstance(scenario, (str, pathlib.Path)):
        return load_scenario(find_scenario(scenario), overrides).settings
    if overrides:
        raise ValueError("overrides apply to a scenario file: pass scenario as a path")
    if isinstance(scenario, Scenario):
        return scenario.settings
    if isinstance(scenario, Mapping):
        return dict(scenario)
    raise TypeError(
        f"scenario must be a path, a Scenario or resolved settings, got {type(scenario).__name__}"
    )


def helper_controller(controller: Any, channels: str) -> Any:
    """The controller that sets the channels an action does not hold (None for ``channels="all"``).

    For ``depth``: the scenario composite's heading and speed controllers as a composite, or None
    when it has neither (rudder 0 and the nominal thrust are held).
    """
    if channels == "all":
        return None
    kids = getattr(controller, "children", {}) if isinstance(controller, Composite) else {}
    heading, speed = kids.get("heading"), kids.get("speed")
    if heading is None and speed is None:
        return None
    return Composite(heading=heading, speed=speed, vehicle=getattr(controller, "vehicle", None))


class DepthTrackingEnv(gymnasium.Env):
    """Depth tracking with the vehicle, references, disturbances and noise of a scenario file.

    Args:
        scenario: a scenario file (path), the name of a shipped scenario (``"paper_case1"``, as
            ``auv run`` takes it), a loaded :class:`~auv_env.scenario.load.Scenario`, or resolved
            settings; default :data:`DEFAULT_SCENARIO`.
        overrides: ``KEY=VALUE`` settings applied to the file, as ``auv run --set`` does.
        channels: ``"all"`` (the action is delta_s, delta_r, thrust) or ``"depth"`` (delta_s only;
            heading and speed from the scenario's controllers).
        action_scale: ``"normalized"`` (default): each action channel in [-1, 1], mapped linearly
            onto the actuator limits (-1: the low limit, 1: the high one); ``"physical"``: the
            channels in rad and N within those limits (:attr:`physical_action_space` either way).
        control_period: one environment step [s], a whole multiple of the plant timestep; None: the
            scenario controller's sample time. With ``channels="depth"`` it must equal the heading
            and speed controllers' sample time.
        reward_weights: a :class:`~auv_env.task.depth_task.RewardWeights` or a mapping part -> weight.
        loss_limits: a :class:`~auv_env.task.depth_task.LossLimits` or a mapping of its fields.
        render_mode: None or ``"rgb_array"``.
        render_size: (width, height) of rendered frames [px].
        camera: ``"chase"`` or ``"side"``.

    Raises:
        ValueError: bad options (the message names the option and its value) or a scenario the
            environment cannot fly; :class:`~auv_env.scenario.errors.ScenarioError` for a bad file.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        scenario: Any = DEFAULT_SCENARIO,
        *,
        overrides: Iterable[str] = (),
        channels: str = "all",
        action_scale: str = "normalized",
        control_period: float | None = None,
        reward_weights: RewardWeights | Mapping[str, float] | None = None,
        loss_limits: LossLimits | Mapping[str, float] | None = None,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (320, 240),
        camera: str = "chase",
    ):

        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode = {render_mode!r}: must be None or 'rgb_array'")
        self.settings = _settings(scenario, overrides)
        self.channels = channels
        self._names = task.channel_names(channels)
        self.action_scale = task.check_action_scale(action_scale)
        self.weights = (
            reward_weights
            if isinstance(reward_weights, RewardWeights)
            else RewardWeights.from_mapping(reward_weights)
        )
        self.limits = (
            loss_limits if isinstance(loss_limits, LossLimits) else LossLimits.from_mapping(loss_limits)
        )
        objs = build.make_run(self.settings)
        self.plant = objs.plant
        self._helper = helper_controller(objs.controller, channels)
        period = objs.controller.sample_time if control_period is None else float(control_period)
        try:
            steps_for(period, self.plant.timestep)
        except ValueError:
            raise ValueError(
                f"control_period = {period!r} s: must be a whole multiple of plant.timestep = "
                f"{self.plant.timestep!r} s"
            ) from None
        if self._helper is not None and abs(self._helper.sample_time - period) > 1e-12 * period:
            raise ValueError(
                f"control_period = {period!r} s: with channels='depth' it must equal the sample time of "
                f"the scenario's heading and speed controllers, {self._helper.sample_time!r} s"
            )
        self.control_period = period
        self.duration = objs.duration
        n = round(self.duration / period)
        if n < 1 or abs(n * period - self.duration) > 1e-9 * max(1.0, self.duration):
            raise ValueError(
                f"duration = {self.duration!r} s is not a whole number of control periods ({period!r} s)"
            )
        self.n_steps = n
        self._initial = objs.initial
        self._depth_ref = objs.depth_ref
        self._heading_ref = objs.heading_ref or Constant(float(objs.initial.euler[2]))
        self._speed_ref = objs.speed_ref or Constant(float(objs.initial.nu[0]))
        self._disturbance = objs.disturbance
        self._sensing = build.make_sensors(self.settings)  # the runner's sensor layer and [noise]
        self._scenario_seed = objs.seed

        #: the scenario's vehicle with its overrides (the plant's and the controllers')
        self.vehicle = vehicle_of(self.settings)
        self._fixed = np.array([Command.nominal(self.vehicle).as_array()])
        self.fin_limit = float(self.vehicle.fin_limit)
        self.thrust_limits = thrust_limits(self.settings, self.vehicle)
        low, high = task.action_bounds(channels, self.fin_limit, self.thrust_limits)
        #: the actions in rad and N (the action space itself with ``action_scale="physical"``)
        self.physical_action_space = spaces.Box(low, high, dtype=np.float64)
        if self.action_scale == "normalized":
            task.normalizable(low, high, self._names)
            ones = np.ones(len(self._names))
            self.action_space = spaces.Box(-ones, ones, dtype=np.float64)
        else:
            self.action_space = self.physical_action_space
        self.observation_space = spaces.Box(
            task.OBSERVATION_LOW, task.OBSERVATION_HIGH, shape=(len(OBSERVATION),), dtype=np.float64
        )
        self.render_mode = render_mode
        self.render_size = (int(render_size[0]), int(render_size[1]))
        self.camera = camera
        self.metadata = {**self.metadata, "render_fps": 1.0 / period}
        self._renderer = None
        self._resets = 0
        self._state: PlantState | None = None

    # ------------------------------------------------------------------------------------------
    def _measure(self, state: PlantState, t: float) -> tuple[Any, Any]:
        """The measurement (the sensor layer, drawn as the runner draws it) and the reference at ``t``."""
        meas = self._sensing.measure(self.plant, Measurement.from_state(state))
        ref = Reference.from_samples(self._depth_ref.at(t), self._heading_ref.at(t), self._speed_ref.at(t))
        return meas, ref

    def _observe(self) -> np.ndarray:
        self._meas, self._ref = self._measure(self._state, self._k * self.control_period)
        return task.clip_observation(task.observation_of(self._meas, self._ref))

    def physical_action(self, action: Any) -> np.ndarray:
        """An action (shape (k,) or (N, k)) of :attr:`action_space` in rad and N, clipped to the limits."""
        a = np.asarray(action, dtype=float)
        box = self.physical_action_space
        if self.action_scale == "normalized":
            return task.to_physical(a, box.low, box.high)
        return np.clip(a, box.low, box.high)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict]:
        """Starts the scenario's run at t = 0: (observation, info).

        Args:
            seed: seeds the noise and stochastic disturbances as ``auv run`` with this seed does (None:
                the scenario's seed at the first reset, a fresh draw afterwards).
            options: unused (the scenario defines the episode).
        """
        super().reset(seed=seed)
        if seed is not None:
            episode_seed = int(seed)
        elif self._resets == 0:
            episode_seed = self._scenario_seed
        else:
            episode_seed = int(self.np_random.integers(2**63 - 1))
        self._resets += 1
        noise_rng, dist_rng = seed_rngs(episode_seed)
        self._sensing.reset(noise_rng, episode_seed)
        if self._disturbance is not None:
            self._disturbance.reset(dist_rng)
        self._state = self.plant.reset(self._initial)
        if self._helper is not None:
            self._helper.reset()
        self._k = 0
        self._applied = np.array(self.plant.applied_command.as_array())
        obs = self._observe()
        return obs, {"t": 0.0, "seed": episode_seed}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Holds ``action`` for one control period: (observation, reward, terminated, truncated, info).

        ``info`` holds ``t`` [s] (the time of the observation), ``reward_parts`` (part -> value, their
        sum is the reward), ``applied`` (delta_s, delta_r [rad], thrust [N] the actuators applied),
        ``depth_error`` (z - z_d [m], true state), ``lost`` and, after a divergence, ``diverged``.
        """
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        a = self.physical_action(np.asarray(action, dtype=float).reshape(len(self._names)))
        t = self._k * self.control_period
        others = self._fixed
        if self._helper is not None:
            others = self._helper.step(self._meas, self._ref).as_array()[None, :]
        c = task.full_command(a[None, :], others, self.channels)[0]
        cmd = Command(delta_s=float(c[0]), delta_r=float(c[1]), thrust=float(c[2]))
        info: dict[str, Any] = {}
        try:
            if self._disturbance is None:
                self._state = self.plant.advance(self.control_period, cmd, Disturbance())
            else:
                self._state = self.plant.advance_sampled(self.control_period, cmd, self._disturbance.at, t)
            self._applied = np.array(self.plant.applied_command.as_array())
            self._k += 1
            diverged = False
        except PlantDivergedError as exc:
            # the plant keeps no valid state: the last observation stands, the episode ends here
            diverged = True
            info["diverged"] = str(exc)
        s = self._state
        t1 = self._k * self.control_period
        if not diverged:
            obs = self._observe()
        else:
            obs = task.clip_observation(task.observation_of(self._meas, self._ref))
        ref = np.array([[*obs[len(task.MEASURED) :]]])
        e_z = float(s.position_ned[2]) - float(ref[0, 0])
        is_lost = bool(task.lost(np.array([t1]), np.array([e_z]), np.array([s.euler[1]]), self.limits)[0])
        true = np.array([[s.position_ned[2], s.euler[1], s.euler[2], s.nu[0]]])
        parts = task.reward_parts(
            true,
            ref,
            self._applied[None, :],
            np.array([is_lost or diverged]),
            self.weights,
            self.control_period,
        )
        info.update(
            t=t1,
            reward_parts={k: float(v[0]) for k, v in parts.items()},
            applied=self._applied.copy(),
            depth_error=e_z,
            lost=is_lost,
        )
        reward = float(sum(v[0] for v in parts.values()))
        terminated = diverged or is_lost
        truncated = (not terminated) and self._k >= self.n_steps
        return obs, reward, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        """An RGB frame (height, width, 3), uint8, of the vehicle now (``render_mode="rgb_array"``)."""
        if self.render_mode is None:
            return None
        if self._state is None:
            raise RuntimeError("call reset() before render()")
        if self._renderer is None:
            self._renderer = VehicleRenderer(*self.render_size, camera=self.camera, vehicle=self.vehicle)
        s = self._state
        return self._renderer.render(
            s.position_ned, s.euler, float(self._applied[0]), float(self._applied[1])
        )

    def close(self) -> None:
        """Frees the renderer's OpenGL context (if one was made)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
