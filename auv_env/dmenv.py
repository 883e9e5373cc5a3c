"""A dm_control ``control.Environment`` (dm_env API) over the 6-DOF plant.

For users who bring reinforcement-learning or other dm_env tooling: one environment step is one
control period; actions are (delta_s [rad], delta_r [rad], thrust [N]) within the vehicle's fin
limit and thrust limits; observations are what a real vehicle measures, in the paper's frames. The
physics is the same compiled model as :class:`auv_env.plants.mujoco6dof.Mujoco6DOF` (hydrodynamics
engine plugin included).

``make_environment(scenario="scenarios/paper_case1_6dof_limited.toml")`` builds it from a scenario
file (a ``mujoco6dof`` one): timestep, integrator, vehicle overrides, fin limit and servo dynamics,
initial state, depth reference, disturbances (sampled every physics step), measurement noise, seed
and duration. For Gymnasium, see :mod:`auv_env.gym_env`.
"""

from __future__ import annotations

import collections
from collections.abc import Callable
from typing import Any

import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.rl import control
from dm_env import specs

from auv_env import frames
from auv_env import model as model_lib
from auv_env.contracts import InitialState
from auv_env.disturbances import NOISE_CHANNELS as _NOISE_ORDER
from auv_env.disturbances import DisturbanceSource, MeasurementNoise
from auv_env.vehicle import load_vehicle_params

#: observation keys the measurement noise acts on -> their channels (``disturbances.NOISE_CHANNELS``)
_NOISY = {
    "depth": ("depth",),
    "depth_rate": ("depth_rate",),
    "attitude": ("phi", "theta", "psi"),
    "body_velocity": ("u", "v", "w"),
    "body_rates": ("p", "q", "r"),
}


class AUVPhysics(dm_mujoco.Physics):
    """dm_control Physics with accessors in the paper's frames, and a disturbance input.

    With :meth:`set_disturbance` given a source, every physics step first applies the source's
    disturbance at the step's start time (the water current, NED [m/s], and D_out [N m]), as the
    runner does.
    """

    _disturbance: DisturbanceSource | None = None

    def set_disturbance(self, source: DisturbanceSource | None) -> None:
        """The disturbance source applied from the next step on (None: none)."""
        self._disturbance = source
        self.data.userdata[model_lib.USERDATA_WRENCH] = 0.0
        self.data.userdata[model_lib.USERDATA_CURRENT] = 0.0

    def step(self, nstep: int = 1) -> None:
        """Advances ``nstep`` physics steps, sampling the disturbance at the start of each."""
        if self._disturbance is None:
            super().step(nstep)
            return
        for _ in range(nstep):
            dist = self._disturbance.at(float(self.data.time))
            self.data.userdata[model_lib.USERDATA_CURRENT] = dist.current_ned
            self.data.userdata[model_lib.USERDATA_WRENCH.start + 4] = dist.d_out  # M, about body y
            super().step(1)

    def _body(self) -> int:
        return self.model.name2id(model_lib.VEHICLE_BODY, "body")

    def position_ned(self) -> np.ndarray:
        """Body-origin position, NED [m]."""
        return frames.mj_to_ned_vec(self.data.qpos[0:3])

    def euler(self) -> np.ndarray:
        """(phi, theta, psi) [rad]."""
        return frames.euler_from_quat(frames.quat_mj_to_ned(self.data.qpos[3:7]))

    def nu(self) -> np.ndarray:
        """Body velocities (u, v, w, p, q, r) [m/s, rad/s]."""
        R = self.data.xmat[self._body()].reshape(3, 3)
        return frames.body_velocity(R, self.data.qvel[0:6])

    def depth_rate(self) -> float:
        """dz/dt [m/s], positive descending."""
        return float(-self.data.qvel[2])


class DepthTrackingTask(control.Task):
    """Track a depth reference; reward = -(z - z_ref)^2 [m^2].

    Args:
        depth_ref: z_ref(t) [m], NED (positive down).
        initial: initial state in the paper's frames.
        fin_limit: action bound for both fins [rad] (the plant applies its own limits too); None:
            the vehicle's, from its model file.
        thrust_range: action bounds for thrust [N]; None: the vehicle's ``thrust_min``, ``thrust_max``.
        disturbance: a disturbance source applied every physics step (None: none).
        noise: measurement noise added to the observations (None: none).
        seed: seeds the noise and stochastic disturbances of the first episode as ``auv run`` with
            this seed does; later episodes use seeds derived from it.
    """

    def __init__(
        self,
        depth_ref: Callable[[float], float] = lambda t: 5.0,
        initial: InitialState = InitialState(),
        fin_limit: float | None = None,
        thrust_range: tuple[float, float] | None = None,
        disturbance: DisturbanceSource | None = None,
        noise: MeasurementNoise | None = None,
        seed: int = 0,
    ):
        vehicle = load_vehicle_params()
        self._depth_ref = depth_ref
        self._initial = initial
        self._fin_limit = float(vehicle.fin_limit if fin_limit is None else fin_limit)
        if thrust_range is None:
            thrust_range = (vehicle.coef["thrust_min"], vehicle.coef["thrust_max"])
        self._thrust_range = (float(thrust_range[0]), float(thrust_range[1]))
        self._nominal = (0.0, 0.0, vehicle.coef["X_prop"])
        self._disturbance = disturbance
        self._noise = noise
        self._seed = int(seed)
        self._episode = 0
        self._noise_rng: np.random.Generator | None = None

    def initialize_episode(self, physics: AUVPhysics) -> None:
        """Puts the vehicle in the initial state (paper frames) with the nominal thrust; seeds the episode."""
        from auv_env.runner import _seed_rngs  # the runner's split of a seed into noise and disturbance

        seed = (
            self._seed
            if self._episode == 0
            else int(np.random.SeedSequence((self._seed, self._episode)).generate_state(1)[0])
        )
        self._episode += 1
        self._noise_rng, dist_rng = _seed_rngs(seed)
        if self._disturbance is not None:
            self._disturbance.reset(dist_rng)
        physics.set_disturbance(self._disturbance)
        i = self._initial
        with physics.reset_context():
            q_mj = frames.quat_ned_to_mj(frames.quat_from_euler(*i.euler))
            physics.data.qpos[0:3] = frames.ned_to_mj_vec(i.position_ned)
            physics.data.qpos[3:7] = q_mj
            R = frames.rotation_from_euler(*i.euler)
            physics.data.qvel[0:6] = frames.free_qvel(frames.R_NED_MJ @ R, i.nu)
            physics.data.ctrl[:] = self._nominal

    def action_spec(self, physics: AUVPhysics) -> specs.BoundedArray:
        """(delta_s, delta_r [rad] within the fin limit, thrust [N] within the thrust range)."""
        lim = self._fin_limit
        return specs.BoundedArray(
            shape=(3,),
            dtype=float,
            minimum=[-lim, -lim, self._thrust_range[0]],
            maximum=[lim, lim, self._thrust_range[1]],
            name="delta_s_delta_r_thrust",
        )

    def before_step(self, action, physics: AUVPhysics) -> None:
        """Applies the action (delta_s, delta_r [rad], thrust [N]) to the actuators."""
        physics.data.ctrl[:] = action

    def get_observation(self, physics: AUVPhysics) -> collections.OrderedDict:
        """Depth [m], depth rate [m/s], depth reference [m], attitude [rad], body velocities and rates.

        The measured entries carry the measurement noise (if any).
        """
        pos, eul, nu = physics.position_ned(), physics.euler(), physics.nu()
        obs = collections.OrderedDict(
            depth=np.array([pos[2]]),
            depth_rate=np.array([physics.depth_rate()]),
            depth_ref=np.array([self._depth_ref(physics.data.time)]),
            attitude=eul,
            body_velocity=nu[:3],
            body_rates=nu[3:],
        )
        if self._noise is not None and self._noise_rng is not None:
            noise = dict(zip(_NOISE_ORDER, self._noise.sample(self._noise_rng)))
            for key, chans in _NOISY.items():
                obs[key] = obs[key] + np.array([noise[c] for c in chans])
        return obs

    def get_reward(self, physics: AUVPhysics) -> float:
        """Minus the squared depth error [m^2]."""
        return -float((physics.position_ned()[2] - self._depth_ref(physics.data.time)) ** 2)


def make_environment(
    *,
    scenario: Any = None,
    control_period: float | None = None,
    time_limit: float | None = None,
    timestep: float = 0.005,
    integrator: str = "RK4",
    overrides: dict | None = None,
    task: DepthTrackingTask | None = None,
) -> control.Environment:
    """The dm_env environment; ``control_period`` must be a whole multiple of ``timestep``.

    Args:
        scenario: a scenario file (path) or a loaded :class:`~auv_env.scenario.load.Scenario` (load
            one with ``--set``-style overrides through ``load_scenario(path, overrides)``) of the
            ``mujoco6dof`` plant; it sets the timestep, integrator, vehicle overrides, actuators,
            initial state, depth reference, disturbances, noise, seed and, unless given, the control
            period (the controller's sample time) and the time limit (the duration). None: the
            keyword defaults below, and the vehicle's own fin limit and thrust limits.
        control_period: one environment step [s] (default 0.05 s without a scenario).
        time_limit: episode length [s] (default 100 s without a scenario).
        timestep: physics step [s] (ignored with a scenario).
        integrator: MuJoCo integrator (ignored with a scenario).
        overrides: plugin coefficients by config key (added to the scenario's).
        task: the task (None: a :class:`DepthTrackingTask`, from the scenario if given).

    Raises:
        ValueError: the control period is not a whole multiple of the physics step, or the scenario's
            plant is not ``mujoco6dof``.
    """
    if scenario is not None:
        from auv_env.scenario import build
        from auv_env.scenario.load import Scenario, load_scenario

        sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        settings = sc.settings
        plant, act = settings["plant"], settings["actuators"]
        if plant["kind"] != "mujoco6dof":
            raise ValueError(
                f'{sc.source}: plant.kind = {plant["kind"]!r}: the dm_env environment needs "mujoco6dof"'
            )
        timestep, integrator = plant["timestep"], plant["integrator"]
        overrides = {
            **plant["overrides"],
            "fin_limit": act["fin_limit"],
            "fin_tau": act["fin_tau"],
            "fin_rate": act["fin_rate"],
            **(overrides or {}),
        }
        if control_period is None:
            control_period = build.make_controller(settings).sample_time
        if time_limit is None:
            time_limit = float(settings["duration"])
        if task is None:
            from auv_env.depth_task import thrust_limits

            objs = build.make_run(settings)
            task = DepthTrackingTask(
                depth_ref=objs.depth_ref,
                initial=objs.initial,
                fin_limit=act["fin_limit"],
                thrust_range=thrust_limits(settings),
                disturbance=objs.disturbance,
                noise=objs.noise,
                seed=objs.seed,
            )
    control_period = 0.05 if control_period is None else control_period
    time_limit = 100.0 if time_limit is None else time_limit
    root = model_lib.compose(scene=True, timestep=timestep, integrator=integrator, overrides=overrides)
    model_lib.load_plugin()
    physics = AUVPhysics.from_xml_string(root.to_xml_string(), assets=root.get_assets())
    return control.Environment(
        physics,
        task or DepthTrackingTask(),
        time_limit=time_limit,
        control_timestep=control_period,
    )
