"""A dm_control ``control.Environment`` (dm_env API) over the 6-DOF plant.

For users who bring reinforcement-learning or other dm_env tooling: one environment step is one
control period; actions are (delta_s [rad], delta_r [rad], thrust [N]) within the vehicle's fin
limit and thrust limits; observations are what a real vehicle measures, in the paper's frames. The
physics is the same compiled model as :class:`auv_env.plants.mujoco6dof.Mujoco6DOF` (hydrodynamics
engine plugin included).

``make_environment(scenario="scenarios/paper_case1_6dof_limited.toml")`` builds it from a scenario
file (a ``mujoco6dof`` one): timestep, integrator, vehicle overrides, fin limit and servo dynamics,
initial state, depth reference, disturbances (sampled every physics step), sensors (the
``[sensors]`` slots of :mod:`auv_env.sim.sensors`, read from the model's MuJoCo sensors) and white
measurement noise, seed and duration. For Gymnasium, see :mod:`auv_env.envs.gym_env`.
"""

from __future__ import annotations

import collections
from collections.abc import Callable
from typing import Any

import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.rl import control
from dm_env import specs

from auv_env.core.contracts import Command, InitialState, Measurement
from auv_env.core.seeding import seed_rngs
from auv_env.core.vehicle import Vehicle, load_vehicle
from auv_env.scenario import build
from auv_env.scenario.load import Scenario, load_scenario
from auv_env.sim import model as model_lib
from auv_env.sim.disturbances import DisturbanceSource, MeasurementNoise
from auv_env.sim.physics import VehiclePhysics
from auv_env.sim.sensors import Sensing
from auv_env.task.depth_task import thrust_limits

#: observation keys of the measurement -> their channels (``auv_env.core.contracts.Measurement`` fields)
_MEASURED = {
    "depth": ("depth",),
    "depth_rate": ("depth_rate",),
    "attitude": ("phi", "theta", "psi"),
    "body_velocity": ("u", "v", "w"),
    "body_rates": ("p", "q", "r"),
}


class AUVPhysics(dm_mujoco.Physics):
    """dm_control Physics with the vehicle's named access (paper frames) and a disturbance input.

    The vehicle's reset, state read, plugin inputs and fins go through
    :class:`~auv_env.sim.physics.VehiclePhysics` (:attr:`vehicle_physics`), the same code as the plant.
    With :meth:`set_disturbance` given a source, every physics step first applies the source's
    disturbance at the step's start time (the water current, NED [m/s], and D_out [N m]), as the
    runner does.
    """

    _disturbance: DisturbanceSource | None = None
    _vehicle: Vehicle | None = None
    _vehicle_physics: VehiclePhysics | None = None

    def set_vehicle(self, vehicle: Vehicle) -> None:
        """The vehicle this model is (its descriptor, with the overrides it was compiled with)."""
        self._vehicle = vehicle
        self._vehicle_physics = None

    @property
    def vehicle_physics(self) -> VehiclePhysics:
        """The named access to this physics' model and data (rebuilt if dm_control replaced the data)."""
        vp = self._vehicle_physics
        if vp is None or vp.data is not self.data.ptr or vp.model is not self.model.ptr:
            if self._vehicle is None:
                self._vehicle = load_vehicle()
            vp = self._vehicle_physics = VehiclePhysics(self.model.ptr, self.data.ptr, self._vehicle)
        return vp

    def set_disturbance(self, source: DisturbanceSource | None) -> None:
        """The disturbance source applied from the next step on (None: none)."""
        self._disturbance = source
        self.vehicle_physics.clear_disturbance()

    def step(self, nstep: int = 1) -> None:
        """Advances ``nstep`` physics steps, sampling the disturbance at the start of each."""
        vp = self.vehicle_physics
        if self._disturbance is None:
            super().step(nstep)
        else:
            for _ in range(nstep):
                dist = self._disturbance.at(float(self.data.time))
                vp.set_disturbance(dist.d_out, dist.current_ned)
                super().step(1)
        vp.show_applied_fins()

    def state_row(self) -> tuple[float, ...]:
        """The state in the paper's frames as plain floats (:func:`auv_env.core.frames.state_row`)."""
        return self.vehicle_physics.state_row()

    def position_ned(self) -> np.ndarray:
        """Body-origin position, NED [m]."""
        return np.array(self.state_row()[1:4])

    def euler(self) -> np.ndarray:
        """(phi, theta, psi) [rad]."""
        return np.array(self.state_row()[4:7])

    def nu(self) -> np.ndarray:
        """Body velocities (u, v, w, p, q, r) [m/s, rad/s]."""
        return np.array(self.state_row()[7:13])

    def depth_rate(self) -> float:
        """dz/dt [m/s], positive descending."""
        return self.state_row()[21]


class DepthTrackingTask(control.Task):
    """Track a depth reference; reward = -(z - z_ref)^2 [m^2].

    Args:
        depth_ref: z_ref(t) [m], NED (positive down).
        initial: initial state in the paper's frames (None: the vehicle's trim state).
        fin_limit: action bound for both fins [rad] (the plant applies its own limits too); None:
            the vehicle's, from its model file.
        thrust_range: action bounds for thrust [N]; None: the vehicle's ``thrust_min``, ``thrust_max``.
        disturbance: a disturbance source applied every physics step (None: none).
        noise: white measurement noise added to the observations after the sensors (None: none).
        sensors: the sensor layer (:class:`auv_env.sim.sensors.Sensing`, e.g.
            :func:`auv_env.scenario.build.make_sensors`; None: ideal sensors); as in the runner, its
            own noise is replaced by ``noise``.
        seed: seeds the sensors, the noise and stochastic disturbances of the first episode as
            ``auv run`` with this seed does; later episodes use seeds derived from it.
        vehicle: the vehicle (its limits, trim state and nominal thrust); None: the default vehicle.
    """

    def __init__(
        self,
        depth_ref: Callable[[float], float] = lambda t: 5.0,
        initial: InitialState | None = None,
        fin_limit: float | None = None,
        thrust_range: tuple[float, float] | None = None,
        disturbance: DisturbanceSource | None = None,
        noise: MeasurementNoise | None = None,
        seed: int = 0,
        vehicle: Vehicle | None = None,
        sensors: Sensing | None = None,
    ):
        vehicle = vehicle if vehicle is not None else load_vehicle()
        self.vehicle = vehicle
        self._depth_ref = depth_ref
        self._initial = initial if initial is not None else InitialState.trim(vehicle)
        self._fin_limit = float(vehicle.fin_limit if fin_limit is None else fin_limit)
        if thrust_range is None:
            thrust_range = vehicle.thrust_limits
        self._thrust_range = (float(thrust_range[0]), float(thrust_range[1]))
        self._nominal = Command.nominal(vehicle).as_array()
        self._disturbance = disturbance
        self._sensing = Sensing(sensors.sensors if sensors is not None else None, noise)
        self._seed = int(seed)
        self._episode = 0
        self._started = False

    def initialize_episode(self, physics: AUVPhysics) -> None:
        """Puts the vehicle in the initial state (paper frames) with the nominal thrust; seeds the episode."""
        seed = (
            self._seed
            if self._episode == 0
            else int(np.random.SeedSequence((self._seed, self._episode)).generate_state(1)[0])
        )
        self._episode += 1
        noise_rng, dist_rng = seed_rngs(seed)
        self._sensing.reset(noise_rng, seed)
        self._started = True
        if self._disturbance is not None:
            self._disturbance.reset(dist_rng)
        physics.set_disturbance(self._disturbance)
        with physics.reset_context():  # the plant's reset (Mujoco6DOF.reset), the same code
            physics.vehicle_physics.reset(self._initial, self._nominal)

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
        physics.vehicle_physics.set_command(action)

    def get_observation(self, physics: AUVPhysics) -> collections.OrderedDict:
        """Depth [m], depth rate [m/s], depth reference [m], attitude [rad], body velocities and rates.

        The measured entries are the sensors' readings (:mod:`auv_env.sim.sensors`: the true state for
        ideal sensors) with the white measurement noise (if any), drawn as the runner draws them.
        """
        row = physics.state_row()
        meas = Measurement(row[0], row[3], row[21], *row[4:13])  # the true state
        if self._started:
            meas = self._sensing.measure(physics.vehicle_physics, meas)
        obs: collections.OrderedDict = collections.OrderedDict()
        for key, chans in _MEASURED.items():
            obs[key] = np.array([getattr(meas, c) for c in chans])
            if key == "depth_rate":
                obs["depth_ref"] = np.array([self._depth_ref(physics.data.time)])
        return obs

    def get_reward(self, physics: AUVPhysics) -> float:
        """Minus the squared depth error [m^2]."""
        return -float((physics.state_row()[3] - self._depth_ref(physics.data.time)) ** 2)


def make_environment(
    *,
    scenario: Any = None,
    control_period: float | None = None,
    time_limit: float | None = None,
    timestep: float = model_lib.DEFAULT_TIMESTEP,
    integrator: str = "RK4",
    overrides: dict | None = None,
    task: DepthTrackingTask | None = None,
    vehicle: Vehicle | str | None = None,
) -> control.Environment:
    """The dm_env environment; ``control_period`` must be a whole multiple of ``timestep``.

    Args:
        scenario: a scenario file (path) or a loaded :class:`~auv_env.scenario.load.Scenario` (load
            one with ``--set``-style overrides through ``load_scenario(path, overrides)``) of the
            ``mujoco6dof`` plant; it sets the timestep, integrator, vehicle overrides, actuators,
            initial state, depth reference, disturbances, sensors, noise, seed and, unless given, the control
            period (the controller's sample time) and the time limit (the duration). None: the
            keyword defaults below, and the vehicle's own fin limit and thrust limits.
        control_period: one environment step [s] (default 0.05 s without a scenario).
        time_limit: episode length [s] (default 100 s without a scenario).
        timestep: physics step [s] (default :data:`auv_env.sim.model.DEFAULT_TIMESTEP`, 10 ms; ignored
            with a scenario).
        integrator: MuJoCo integrator (ignored with a scenario).
        overrides: plugin coefficients by config key (added to the scenario's).
        task: the task (None: a :class:`DepthTrackingTask`, from the scenario if given).
        vehicle: the vehicle (a :class:`~auv_env.core.vehicle.Vehicle`, a name or a folder); None: the
            scenario's ``plant.vehicle``, or the default vehicle. The overrides are applied to it,
            and the task gets the result.

    Raises:
        ValueError: the control period is not a whole multiple of the physics step, or the scenario's
            plant is not ``mujoco6dof``.
    """
    if scenario is not None:
        sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        settings = sc.settings
        plant, act = settings["plant"], settings["actuators"]
        if plant["kind"] != "mujoco6dof":
            raise ValueError(
                f'{sc.source}: plant.kind = {plant["kind"]!r}: the dm_env environment needs "mujoco6dof"'
            )
        timestep, integrator = plant["timestep"], plant["integrator"]
        if vehicle is None:
            vehicle = plant.get("vehicle")  # the scenario's vehicle (a name or a folder)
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
            objs = build.make_run(settings)
            task = DepthTrackingTask(
                depth_ref=objs.depth_ref,
                initial=objs.initial,
                fin_limit=act["fin_limit"],
                thrust_range=thrust_limits(settings),
                disturbance=objs.disturbance,
                noise=objs.noise,
                seed=objs.seed,
                vehicle=_resolved(vehicle, overrides),
                sensors=objs.sensors,
            )
    control_period = 0.05 if control_period is None else control_period
    time_limit = 100.0 if time_limit is None else time_limit
    resolved = _resolved(vehicle, overrides)
    root = model_lib.compose(
        scene=True, timestep=timestep, integrator=integrator, overrides=overrides, path=resolved.scene
    )
    model_lib.load_plugin()
    physics = AUVPhysics.from_xml_string(root.to_xml_string(), assets=root.get_assets())
    physics.set_vehicle(resolved)
    return control.Environment(
        physics,
        task or DepthTrackingTask(vehicle=resolved),
        time_limit=time_limit,
        control_timestep=control_period,
    )


def _resolved(vehicle: Vehicle | str | None, overrides: dict | None) -> Vehicle:
    base = vehicle if isinstance(vehicle, Vehicle) else load_vehicle(vehicle)
    return base.with_overrides(overrides)
