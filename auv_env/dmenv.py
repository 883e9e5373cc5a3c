"""A dm_control ``control.Environment`` (dm_env API) over the 6-DOF plant.

For users who bring reinforcement-learning or other dm_env tooling: one environment step is one
control period; actions are (delta_s [rad], delta_r [rad], thrust [N]); observations are what a
real vehicle measures, in the paper's frames. The physics is the same compiled model as
:class:`auv_env.plants.mujoco6dof.Mujoco6DOF` (hydrodynamics engine plugin included).
"""

from __future__ import annotations

import collections
from collections.abc import Callable

import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.rl import control
from dm_env import specs

from auv_env import frames
from auv_env import model as model_lib
from auv_env.plants.base import InitialState


class AUVPhysics(dm_mujoco.Physics):
    """dm_control Physics with accessors in the paper's frames."""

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
        fin_limit: action bound for both fins [rad] (the plant applies its own limits too).
        thrust_range: action bounds for thrust [N].
    """

    def __init__(
        self,
        depth_ref: Callable[[float], float] = lambda t: 5.0,
        initial: InitialState = InitialState(),
        fin_limit: float = 0.2374,
        thrust_range: tuple[float, float] = (0.0, 10.0),
    ):
        self._depth_ref = depth_ref
        self._initial = initial
        self._fin_limit = float(fin_limit)
        self._thrust_range = thrust_range

    def initialize_episode(self, physics: AUVPhysics) -> None:
        """Puts the vehicle in the initial state (paper frames) with nominal thrust 3.86 N."""
        i = self._initial
        with physics.reset_context():
            q_mj = frames.quat_ned_to_mj(frames.quat_from_euler(*i.euler))
            physics.data.qpos[0:3] = frames.ned_to_mj_vec(i.position_ned)
            physics.data.qpos[3:7] = q_mj
            R = frames.rotation_from_euler(*i.euler)
            physics.data.qvel[0:6] = frames.free_qvel(frames.R_NED_MJ @ R, i.nu)
            physics.data.ctrl[:] = (0.0, 0.0, 3.86)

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
        """Depth [m], depth rate [m/s], depth reference [m], attitude [rad], body velocities and rates."""
        pos, eul, nu = physics.position_ned(), physics.euler(), physics.nu()
        return collections.OrderedDict(
            depth=np.array([pos[2]]),
            depth_rate=np.array([physics.depth_rate()]),
            depth_ref=np.array([self._depth_ref(physics.data.time)]),
            attitude=eul,
            body_velocity=nu[:3],
            body_rates=nu[3:],
        )

    def get_reward(self, physics: AUVPhysics) -> float:
        """Minus the squared depth error [m^2]."""
        return -float((physics.position_ned()[2] - self._depth_ref(physics.data.time)) ** 2)


def make_environment(
    *,
    control_period: float = 0.05,
    time_limit: float = 100.0,
    timestep: float = 0.005,
    integrator: str = "RK4",
    overrides: dict | None = None,
    task: DepthTrackingTask | None = None,
) -> control.Environment:
    """The dm_env environment; ``control_period`` must be a whole multiple of ``timestep``.

    Raises:
        ValueError: the control period is not a whole multiple of the physics step.
    """
    root = model_lib.compose(scene=True, timestep=timestep, integrator=integrator, overrides=overrides)
    model_lib.load_plugin()
    physics = AUVPhysics.from_xml_string(root.to_xml_string(), assets=root.get_assets())
    return control.Environment(
        physics,
        task or DepthTrackingTask(),
        time_limit=time_limit,
        control_timestep=control_period,
    )
