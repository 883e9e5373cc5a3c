"""One vehicle in MuJoCo, by name: the one place that knows the model's indices.

:class:`VehiclePhysics` wraps a compiled model and its data (in the spirit of dm_control's
``Physics`` and its named indexers) with accessors in the vehicle's own terms: reset to an initial
state in the paper's frames, the state read (converted by :func:`auv_env.core.frames.state_row`), the
plugin's inputs (``userdata``: the water current and the disturbance wrench, by name), the plugin
sensor's outputs (force parts, applied command, wave force, environment, by name) and the fin
bodies turned to a deflection. The plant, the dm_env, rendering and recording use it instead of
raw ``userdata`` or ``sensordata`` indices.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from auv_env.core import frames
from auv_env.core.contracts import Command, InitialState
from auv_env.core.plugin import AXES, HYDRO_PARTS
from auv_env.core.vehicle import Vehicle, load_vehicle
from auv_env.sim import environment
from auv_env.sim import model as model_lib

#: the plugin's inputs in ``userdata`` by name (see remus100.xml): current NED [m/s], body wrench
USERDATA = {"current": model_lib.USERDATA_CURRENT, "wrench": model_lib.USERDATA_WRENCH}
#: the plugin sensor's outputs by name: (offset, length) in its block of ``sensordata``
SENSOR_LAYOUT = {
    "parts": (0, 6 * len(HYDRO_PARTS)),
    "applied": (6 * len(HYDRO_PARTS), 3),
    "wave_force": (environment.WAVE_FORCE_OFFSET, len(AXES)),
    "environment": (environment.ENV_OFFSET, len(environment.ENV_FIELDS)),
}
#: the length of the plugin sensor's block of ``sensordata`` (every :data:`SENSOR_LAYOUT` entry in it)
SENSOR_SIZE = max(o + n for o, n in SENSOR_LAYOUT.values())


def sensor_slice(name: str) -> slice:
    """Where the plugin sensor's output ``name`` (:data:`SENSOR_LAYOUT`) sits within its block."""
    o, n = SENSOR_LAYOUT[name]
    return slice(o, o + n)


def fin_turn(q0: np.ndarray, axis: int, angle: np.ndarray | float) -> np.ndarray:
    """A fin's body quaternion (w, x, y, z, relative to the hull) turned by ``angle`` [rad].

    The fin turns about its SNAME body axis ``axis`` (1: y, 2: z) from its rest quaternion ``q0``:
    a positive stern-plane angle turns the fin about +y (leading edge up), which gives the nose-down
    pitch moment of a positive delta_s. ``angle`` may be an array (then the result is (4, n)).
    """
    half = 0.5 * np.asarray(angle, dtype=float)
    dq = np.zeros((4, *half.shape))
    dq[0], dq[1 + axis] = np.cos(half), np.sin(half)
    return frames.quat_mul(q0, dq)


def state_read_views(
    model: mujoco.MjModel, data: mujoco.MjData, vehicle: Vehicle
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:meth:`VehiclePhysics.forward_views` in a model without the visual bodies (the batch stepping model).

    Returns:
        Live views of the free joint's qacc (6), the vehicle body's rotation matrix (9) and the
        plugin sensor's block, found by the vehicle's names.
    """
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, vehicle.body)
    adr = int(model.sensor_adr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, vehicle.parts_sensor)])
    return data.qacc[0:6], data.xmat[body], data.sensordata[adr : adr + SENSOR_SIZE]


def fin_rows(model: mujoco.MjModel, vehicle: Vehicle | None = None) -> list[tuple[int, int, int, np.ndarray]]:
    """The vehicle's fin bodies in a compiled model: (body id, command index, axis, rest quaternion).

    The command index is 0 for the fins turned by delta_s, 1 for those turned by delta_r; the axis
    is the SNAME body axis the fin turns about (1: y, 2: z), as the vehicle's descriptor lists them.

    Raises:
        ValueError: the model has no body of that name.
    """
    vehicle = vehicle if vehicle is not None else load_vehicle()
    rows = []
    for fin in vehicle.fins:
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, fin.body)
        if body < 0:
            raise ValueError(f"the model of vehicle {vehicle.name!r} has no fin body {fin.body!r}")
        rows.append((body, fin.command_index, fin.axis, model.body_quat[body].copy()))
    return rows


class VehiclePhysics:
    """Named access to one vehicle's MuJoCo model and data.

    Args:
        model: the compiled model (the vehicle, alone or in its scene).
        data: its data.
        vehicle: the vehicle's descriptor (None: the default vehicle).

    Raises:
        ValueError: the model lacks a body, actuator or sensor the descriptor names, or a fin body's
            rest orientation is not the identity.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, vehicle: Vehicle | None = None):
        self.model, self.data = model, data
        self.vehicle = vehicle if vehicle is not None else load_vehicle()
        v = self.vehicle
        self.body_id = self._id(mujoco.mjtObj.mjOBJ_BODY, v.body, "body")
        self.actuator_ids = [self._id(mujoco.mjtObj.mjOBJ_ACTUATOR, n, "actuator") for n in v.actuators]
        adr = int(model.sensor_adr[self._id(mujoco.mjtObj.mjOBJ_SENSOR, v.parts_sensor, "sensor")])
        #: the plugin sensor's block in ``sensordata`` (:data:`SENSOR_LAYOUT` offsets are within it)
        self.sensor_block = slice(adr, adr + SENSOR_SIZE)
        #: live views of the plugin sensor's outputs, by :data:`SENSOR_LAYOUT` name
        self.sensor = {name: data.sensordata[adr + o : adr + o + n] for name, (o, n) in SENSOR_LAYOUT.items()}
        #: live views of the plugin's inputs, by :data:`USERDATA` name
        self.userdata = {name: data.userdata[s] for name, s in USERDATA.items()}
        self._d_out_index = USERDATA["wrench"].start + AXES.index("M")
        #: (body id, command index, axis, rest quaternion) per fin (:func:`fin_rows`)
        self.fins = fin_rows(model, v)
        if any(not np.array_equal(q0, (1, 0, 0, 0)) for *_, q0 in self.fins):
            raise ValueError("fin bodies must have the identity rest orientation in the MJCF")
        self._fin_quats = [(model.body_quat[body], act, axis) for body, act, axis, _ in self.fins]  # views
        self._fins_shown: tuple[float, float] | None = None
        floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, environment.FLOOR_GEOM)
        self._floor_geom = floor if environment.floor_depth(model) is not None else -1

    def _id(self, kind: mujoco.mjtObj, name: str, what: str) -> int:
        i = mujoco.mj_name2id(self.model, kind, name)
        if i < 0:
            raise ValueError(f"the model of vehicle {self.vehicle.name!r} has no {what} {name!r}")
        return i

    # -- inputs ---------------------------------------------------------------------------------
    def set_command(self, command: Sequence[float]) -> None:
        """Sets the actuators' commands (delta_s [rad], delta_r [rad], thrust [N])."""
        self.data.ctrl[self.actuator_ids] = command

    @property
    def d_out_index(self) -> int:
        """Index in ``userdata`` of the wrench's pitch moment M (the paper's D_out)."""
        return self._d_out_index

    @property
    def current_index(self) -> np.ndarray:
        """Indices in ``userdata`` of the water current (north, east, down) [m/s]."""
        s = USERDATA["current"]
        return np.arange(s.start, s.stop)

    def set_disturbance(self, d_out: float, current_ned: Sequence[float]) -> None:
        """Sets the plugin's inputs: D_out [N m] about body y and the water current, NED [m/s]."""
        ud = self.data.userdata
        ud[USERDATA["current"]] = current_ned
        # D_out: a pure moment about body y, applied by the plugin in the body frame at every stage
        ud[self._d_out_index] = d_out

    def userdata_rows(self, disturbance: np.ndarray) -> np.ndarray:
        """The plugin's ``userdata`` for rows of (D_out [N m], current north, east, down [m/s]).

        Args:
            disturbance: (..., 4) disturbance samples (e.g. one per physics step).

        Returns:
            (..., nuserdata): the current at :attr:`current_index`, D_out at :attr:`d_out_index`,
            zero elsewhere (what :meth:`set_disturbance` writes).
        """
        disturbance = np.asarray(disturbance, dtype=float)
        out = np.zeros((*disturbance.shape[:-1], self.model.nuserdata))
        out[..., self.current_index] = disturbance[..., 1:4]
        out[..., self._d_out_index] = disturbance[..., 0]
        return out

    def clear_disturbance(self) -> None:
        """No current and no disturbance wrench."""
        self.data.userdata[USERDATA["current"]] = 0.0
        self.data.userdata[USERDATA["wrench"]] = 0.0

    # -- reset and state ------------------------------------------------------------------------
    def set_pose(self, position_ned: Sequence[float], euler: Sequence[float], nu: Sequence[float]) -> None:
        """Writes the free joint's qpos and qvel from a state in the paper's frames.

        Args:
            position_ned: body-origin position, NED [m].
            euler: (phi, theta, psi) [rad], pitch positive nose up.
            nu: body velocities (u, v, w) [m/s] and rates (p, q, r) [rad/s].
        """
        d = self.data
        q_mj = frames.quat_ned_to_mj(frames.quat_from_euler(*euler))
        d.qpos[0:3] = frames.ned_to_mj_vec(position_ned)
        d.qpos[3:7] = q_mj
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, q_mj)
        d.qvel[0:6] = frames.free_qvel(R.reshape(3, 3), nu)

    def reset(self, initial: InitialState | None = None, command: Sequence[float] | None = None) -> None:
        """Resets the data to ``initial`` at t = 0, holding ``command``, without disturbance.

        Args:
            initial: an :class:`~auv_env.core.contracts.InitialState` (None: the vehicle's trim state).
            command: (delta_s, delta_r, thrust) (None: the vehicle's nominal command).
        """
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        if initial is None:
            initial = InitialState.trim(self.vehicle)
        self.set_pose(initial.position_ned, initial.euler, initial.nu)
        self.set_command(Command.nominal(self.vehicle).as_array() if command is None else command)
        self.clear_disturbance()
        mujoco.mj_forward(m, d)
        self._fins_shown = None
        self.show_applied_fins()

    def state_row(self) -> tuple[float, ...]:
        """The state in the paper's frames as plain floats (:func:`auv_env.core.frames.state_row`)."""
        d = self.data
        return frames.state_row(
            d.time, d.qpos.tolist(), d.qvel[0:6].tolist(), d.qacc[0:6].tolist(), d.xmat[self.body_id].tolist()
        )

    # -- the vehicle and its scene -------------------------------------------------------------
    @property
    def weight(self) -> float:
        """The vehicle's weight W [N] (the plugin's, overrides applied)."""
        return self.vehicle.coef["W"]

    @property
    def buoyancy(self) -> float:
        """The vehicle's buoyancy B [N] (the plugin's, overrides applied)."""
        return self.vehicle.coef["B"]

    @property
    def floor_geom(self) -> int:
        """The id of the colliding sea-floor geom (:data:`auv_env.sim.environment.FLOOR_GEOM`), or -1."""
        return self._floor_geom

    @property
    def has_waves(self) -> bool:
        """Whether the plugin has wave components (its ``waves`` config is not ``none``)."""
        return self.vehicle.params.strings.get("waves", "none") != "none"

    def forward_views(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Live views of what a state read needs, in any data of this model.

        Returns:
            The free joint's qacc (6), the vehicle body's rotation matrix (9, row-major) and the
            plugin sensor's block (:attr:`sensor_block`).
        """
        return data.qacc[0:6], data.xmat[self.body_id], data.sensordata[self.sensor_block]

    # -- outputs --------------------------------------------------------------------------------
    @property
    def applied(self) -> np.ndarray:
        """The plugin's applied (delta_s [rad], delta_r [rad], thrust [N]) (a live view)."""
        return self.sensor["applied"]

    def parts(self) -> dict[str, np.ndarray]:
        """The force parts (X..N) [N, N m] (body frame, about the origin) by name (copies)."""
        flat = self.sensor["parts"].reshape(-1, len(AXES))
        return {name: flat[i].copy() for i, name in enumerate(HYDRO_PARTS)}

    def environment_raw(self) -> dict[str, float]:
        """The plugin's environment outputs by name (:data:`auv_env.sim.environment.ENV_FIELDS`)."""
        return dict(zip(environment.ENV_FIELDS, self.sensor["environment"].tolist()))

    # -- fins -----------------------------------------------------------------------------------
    def fin_quaternions(self, delta_s: float, delta_r: float) -> list[tuple[int, np.ndarray]]:
        """(fin body id, body quaternion relative to the hull) showing the given deflections [rad]."""
        angles = (float(delta_s), float(delta_r))
        return [(body, fin_turn(q0, axis, angles[act])) for body, act, axis, q0 in self.fins]

    def show_fins(self, delta_s: float, delta_r: float) -> None:
        """Turns the welded, massless fin bodies to the given deflections [rad] (visual only)."""
        applied = (delta_s, delta_r)
        if applied == self._fins_shown:
            return
        self._fins_shown = applied
        # the fin bodies' rest orientation is the identity: the turned quaternion is (cos, 0.., sin, ..)
        turns = [(math.cos(0.5 * a), math.sin(0.5 * a)) for a in applied]
        for quat, act, axis in self._fin_quats:
            vals = [turns[act][0], 0.0, 0.0, 0.0]
            vals[1 + axis] = turns[act][1]
            quat[:] = vals

    def show_applied_fins(self) -> None:
        """Turns the fin bodies to the angles the plugin applies now."""
        a = self.sensor["applied"]
        self.show_fins(float(a[0]), float(a[1]))
