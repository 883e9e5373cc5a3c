"""The full 6-DOF plant: the REMUS 100 MJCF with Prestero's hydrodynamics (engine plugin).

State, commands and disturbances cross this class in the paper's frames; the conversions to
MuJoCo's frames are those of :mod:`auv_env.core.frames`.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping

import mujoco
import numpy as np
from dm_control import mjcf

from auv_env.core import frames
from auv_env.core.plugin import HYDRO_PARTS
from auv_env.core.vehicle import Vehicle, load_vehicle
from auv_env.plants.base import (
    Command,
    Disturbance,
    InitialState,
    Plant,
    PlantDivergedError,
    PlantState,
    steps_for,
)
from auv_env.plants.stepping import physics_model
from auv_env.sim import environment
from auv_env.sim import model as model_lib
from auv_env.sim import physics as physics_lib
from auv_env.sim.physics import VehiclePhysics
from auv_env.sim.waves import WaveField

#: a state beyond these bounds is reported as diverged (the vehicle has left any sane regime)
MAX_SPEED = 50.0  # m/s
MAX_RATE = 50.0  # rad/s


_BAD = (
    (mujoco.mjtWarning.mjWARN_BADQPOS, "position"),
    (mujoco.mjtWarning.mjWARN_BADQVEL, "velocity"),
    (mujoco.mjtWarning.mjWARN_BADQACC, "acceleration"),
)


#: ``fin_limit`` default: the vehicle's own limit, from its model file
VEHICLE_LIMIT = "vehicle"


def _limit(value: float | None) -> float:
    return math.inf if value is None else float(value)


class Mujoco6DOF(Plant):
    """A vehicle (default the REMUS 100) in MuJoCo with every term of Prestero's combined model.

    Args:
        timestep: physics step [s] (default :data:`auv_env.sim.model.DEFAULT_TIMESTEP`, 10 ms).
        integrator: ``RK4`` (default), ``Euler``, ``implicit`` or ``implicitfast``.
        fin_limit: fin deflection limit [rad]; None or inf for unlimited fins; ``"vehicle"`` (the
            default): the vehicle's, from its model file.
        fin_tau: first-order lag time constant of the fins [s]; 0 for none.
        fin_rate: fin rate limit [rad/s]; inf for none.
        thrust_limits: (min, max) thrust [N]; None keeps the model file's values.
        overrides: further plugin coefficients by config key (e.g. ``{"B": 302.0}``).
        scene: compile the scene (water, cameras) rather than the bare vehicle.
        edit: called with the PyMJCF tree before compilation, to add or change sensors, cameras,
            geoms or anything else (e.g. ``lambda root: root.worldbody.add("camera", ...)``).
        surface: a free surface at NED depth 0 (the plugin's ``surface`` key); False: unbounded water.
        floor_depth: NED depth [m] of a rigid sea floor (MuJoCo contacts); None: no floor.
        waves: the wave field (:mod:`auv_env.sim.waves`); None: calm water. Its wavenumbers are
            those over this plant's water (:meth:`~auv_env.sim.waves.WaveField.at_depth` of
            ``floor_depth``: finite-depth dispersion over a floor, deep water without one).
        vehicle: the vehicle (a :class:`~auv_env.core.vehicle.Vehicle`, or a name or folder for
            :func:`~auv_env.core.vehicle.load_vehicle`); None: the default vehicle (``models/remus100``).

    Attributes:
        vehicle: the vehicle with this plant's settings and overrides applied (its numbers are the
            ones the plugin uses: fin and thrust limits, coefficients).
        physics: the named access to the model and data (:class:`~auv_env.sim.physics.VehiclePhysics`).
    """

    kind = "mujoco6dof"

    def __init__(
        self,
        timestep: float = model_lib.DEFAULT_TIMESTEP,
        integrator: str = "RK4",
        fin_limit: float | str | None = VEHICLE_LIMIT,
        fin_tau: float = 0.0,
        fin_rate: float | None = math.inf,
        thrust_limits: tuple[float, float] | None = None,
        overrides: Mapping[str, float | str] | None = None,
        scene: bool = True,
        edit: Callable[[mjcf.RootElement], None] | None = None,
        surface: bool = True,
        floor_depth: float | None = None,
        waves: WaveField | None = None,
        vehicle: Vehicle | str | None = None,
    ):
        base = vehicle if isinstance(vehicle, Vehicle) else load_vehicle(vehicle)
        cfg: dict[str, float | str] = {
            "fin_limit": base.fin_limit if fin_limit == VEHICLE_LIMIT else _limit(fin_limit),
            "fin_tau": float(fin_tau),
            "fin_rate": _limit(fin_rate),
        }
        if thrust_limits is not None:
            cfg["thrust_min"], cfg["thrust_max"] = map(float, thrust_limits)
        cfg["surface"] = "on" if surface else "off"
        floor = float(floor_depth) if floor_depth is not None and math.isfinite(floor_depth) else None
        if waves is not None:  # the waves over this plant's water: k from the floor's depth
            waves = waves.at_depth(floor)
        if waves is not None and waves.n:
            cfg["waves"] = waves.config()
            if floor is not None:
                cfg["water_depth"] = floor
        cfg.update(overrides or {})
        self.vehicle = base.with_overrides(cfg)
        self.mjcf_root = model_lib.compose(
            scene=scene,
            timestep=timestep,
            integrator=integrator,
            overrides=cfg,
            path=base.scene if scene else base.mjcf,
        )
        if floor_depth is not None and math.isfinite(floor_depth):
            environment.add_floor(self.mjcf_root, float(floor_depth))
        if edit is not None:
            edit(self.mjcf_root)
        self.model = model_lib.compile_model(self.mjcf_root)
        self.data = mujoco.MjData(self.model)
        self.physics = phys = VehiclePhysics(self.model, self.data, self.vehicle)
        self._fin_limit = self.vehicle.fin_limit
        # private aliases of the adapter's layout for the hot paths below; other modules (the batch
        # plant, the engine) read them from ``self.physics`` by name
        self._body = phys.body_id
        self._act = phys.actuator_ids  # actuator ids in Command order
        lo = self._act[0]
        # the same actuators as a slice where they are consecutive (a slice assignment is cheaper)
        if list(self._act) == list(range(lo, lo + len(self._act))):
            self._act = slice(lo, lo + len(self._act))
        self._weight, self._buoyancy = phys.weight, phys.buoyancy
        self._floor_geom = phys.floor_geom
        self.waves = waves
        self._has_waves = phys.has_waves
        self._state: PlantState | None = None
        self._row: tuple[float, ...] = ()
        #: the stepping model (:meth:`fast_stepping`): built on first use; False where it cannot be
        self._stepper: _Stepper | None | bool = None
        self._fast = False
        self._use(self.model, self.model, self.data)
        self.reset()

    def _use(self, step_model: mujoco.MjModel, fwd_model: mujoco.MjModel, d: mujoco.MjData) -> None:
        """Points the hot paths at a model pair and its data (the plant's own, or the stepping model's).

        ``step_model`` is what ``mj_step`` advances, ``fwd_model`` what the end-of-period
        ``mj_forward`` evaluates (the same model, or the stepping model with its plugin sensor on).
        """
        self._m_step, self._m_fwd, self._d = step_model, fwd_model, d
        if fwd_model is self.model:
            qacc, xmat, block = self.physics.forward_views(d)
        else:  # the adapter's names, looked up in the stepping model
            qacc, xmat, block = physics_lib.state_read_views(fwd_model, d, self.vehicle)
        sensor = {name: block[physics_lib.sensor_slice(name)] for name in physics_lib.SENSOR_LAYOUT}
        self._parts_flat = sensor["parts"]
        self._parts = self._parts_flat.reshape(-1, 6)
        self._applied = sensor["applied"]
        self._wave_force = sensor["wave_force"]
        self._env = sensor["environment"]
        self._warnings = [(d.warning[kind], what) for kind, what in _BAD]  # live views
        self._wnum, self._bad = d.warning.number, tuple(int(kind) for kind, _ in _BAD)  # a live view
        # live views of the arrays a state read takes (an MjData attribute costs a view per access)
        self._ctrl, self._ud = d.ctrl, d.userdata
        self._views = (d.qpos, d.qvel[0:6], qacc, xmat)

    # ---------------------------------------------------------------------------------------
    @property
    def timestep(self) -> float:
        """MuJoCo's physics step [s] (``model.opt.timestep``)."""
        return float(self.model.opt.timestep)

    def reset(self, initial: InitialState | None = None) -> PlantState:
        """Resets MuJoCo's data to ``initial`` (paper frames; None: the vehicle's trim state) at t = 0.

        The actuators hold the vehicle's nominal command (fins at zero, the nominal thrust); no
        disturbance. Ends :meth:`fast_stepping`.
        """
        self._leave_fast(sync=False)
        self.physics.reset(initial)
        self._row = self._read_row()
        self._state = None
        return self.state

    def advance(
        self, duration: float, command: Command, disturbance: Disturbance = Disturbance()
    ) -> PlantState:
        """Steps MuJoCo ``duration`` [s] holding ``command`` and ``disturbance`` (:meth:`Plant.advance`)."""
        self._leave_fast()
        n, t0, before = self._start_advance(duration, command)
        self._set_disturbance(disturbance)
        mujoco.mj_step(self.model, self.data, n)
        return self._finish_advance(t0, before)

    def _start_advance(self, duration: float, command: Command) -> tuple[int, float, tuple[float, ...]]:
        """Checks ``duration`` and ``command``, sets the actuators; (steps, start time [s], state row)."""
        n = steps_for(duration, self.timestep)
        return (n, *self._start_row((command.delta_s, command.delta_r, command.thrust)))

    def _start_row(self, cmd: tuple[float, float, float]) -> tuple[float, tuple[float, ...]]:
        t0, before = self._d.time, self._row
        isfinite = math.isfinite
        if not (isfinite(cmd[0]) and isfinite(cmd[1]) and isfinite(cmd[2])):
            raise PlantDivergedError(f"non-finite command {Command(*cmd)}", t0, np.array(before[1:13]))
        self._ctrl[self._act] = cmd
        return t0, before

    def _finish_advance(self, t0: float, before: tuple[float, ...]) -> PlantState:
        self._finish_row(t0, before)
        return self.state

    def _finish_row(self, t0: float, before: tuple[float, ...], show_fins: bool = True) -> tuple[float, ...]:
        m, d = self._m_fwd, self._d
        for warning, what in self._warnings:
            if warning.number > 0:
                # MuJoCo has reset the data: report the period that failed and the state it began with
                raise PlantDivergedError(
                    f"MuJoCo found a non-finite or huge {what} in the period starting",
                    t0,
                    np.array(before[1:13]),
                )
        mujoco.mj_forward(m, d)
        row = self._read_row()
        self._check_row(d, row)
        if show_fins and not self._fast:
            self._update_fins()
        self._row = row
        self._state = None
        return row

    def advance_table(
        self,
        command: tuple[float, float, float],
        userdata: np.ndarray,
        *,
        uniform: bool = False,
        show_fins: bool = True,
    ) -> tuple[float, ...]:
        """One physics step per row of ``userdata`` holding ``command``; the runner's fast path.

        Args:
            command: (delta_s [rad], delta_r [rad], thrust [N]).
            userdata: (steps, nuserdata): the plugin's inputs of each step (current NED, wrench).
            uniform: every row of ``userdata`` is the same: set once, then MuJoCo steps them all in
                one call (the same numbers).
            show_fins: turn the visual fin bodies to the applied angles (False: leave them; they
                have no mass and no effect on the physics; :meth:`show_fins` does it later).

        Returns:
            The state row of :meth:`row`.
        """
        # one frame for the whole period (this runs once per control period): _start_row, the
        # steps, _finish_row with its state read and check, written out
        d = self._d
        t0, before = d.time, self._row
        isfinite = math.isfinite
        if not (isfinite(command[0]) and isfinite(command[1]) and isfinite(command[2])):
            raise PlantDivergedError(f"non-finite command {Command(*command)}", t0, np.array(before[1:13]))
        self._ctrl[self._act] = command
        m, ud, rows = self._m_step, self._ud, userdata
        if uniform:
            ud[:] = rows[0]
            mujoco.mj_step(m, d, len(rows))
        else:
            for row in rows:
                ud[:] = row
                mujoco.mj_step(m, d)
        w, (b0, b1, b2) = self._wnum, self._bad
        if w[b0] or w[b1] or w[b2]:
            self._finish_row(t0, before)  # raises, naming what MuJoCo found
        mujoco.mj_forward(self._m_fwd, d)
        qpos, qvel, qacc, xmat = self._views
        qp, qv = qpos.tolist(), qvel.tolist()
        row = frames.state_row(d.time, qp, qv, qacc.tolist(), xmat.tolist())
        vx, vy, vz, p, q, r = qv
        speed = max(abs(vx), abs(vy), abs(vz))
        rate = max(abs(p), abs(q), abs(r))
        finite = isfinite(speed) and isfinite(rate) and isfinite(sum(qp))
        if not finite or speed > MAX_SPEED or rate > MAX_RATE:
            self._qpos_list, self._qvel_list = qp, qv
            self._check_row(d, row)  # raises
        if show_fins and not self._fast:
            self._update_fins()
        self._row = row
        self._state = None
        return row

    def show_fins(self) -> None:
        """Turns the visual fin bodies to the applied angles (after :meth:`advance_table` without it)."""
        self._leave_fast()
        self._update_fins()

    def fast_stepping(self) -> bool:
        """Makes :meth:`advance_table` step the stepping model, until :meth:`sync`.

        Until the next :meth:`sync`, :meth:`reset`, :meth:`advance`, :meth:`advance_sampled` or
        :meth:`show_fins`. The stepping model is :func:`auv_env.plants.stepping.physics_model` of
        this plant, what the batch engine steps: the visual fin and propeller bodies folded into
        the hull, of MuJoCo's sensors only the plugin's (off while stepping, on for the
        end-of-period ``mj_forward``), on its own ``MjData``, which starts from this plant's state.
        The state rows, applied command, hydrodynamic parts and environment block it gives are
        the plant model's bit for bit (``tests/test_batch_stepping.py``,
        ``tests/test_runner_fast.py``). Meanwhile :attr:`data` keeps the state it had; :meth:`sync`
        (or any call above) copies the stepped state back and evaluates it there (for MuJoCo's own
        sensors, rendering, recording). The runner's loop uses it where the measurement is the
        true state. The model is compiled on the first call and kept on the plant. A model with
        MuJoCo's contacts on (a sea floor), or one the stepping model cannot reproduce (an edited
        model), keeps stepping itself.

        Returns:
            Whether the stepping model is now in use.
        """
        if self._fast:
            return True
        if not self.prepare_fast_stepping():
            return False
        st = self._stepper
        assert isinstance(st, _Stepper)
        st.copy_state(self.model, self.data, st.step_model, st.data)
        mujoco.mj_forward(st.fwd_model, st.data)
        self._use(st.step_model, st.fwd_model, st.data)
        self._fast = True
        return True

    def prepare_fast_stepping(self, build: bool = True) -> bool:
        """Compiles the stepping model of :meth:`fast_stepping` now (once per plant); whether it has one.

        The runner calls it before it starts its clock: like the plant's own compile, it is a
        one-off cost of the plant (about 0.1-0.2 s), not of the loop.

        Args:
            build: compile it if it is not there yet (False: only say whether it is there).
        """
        if self._stepper is None and build:
            self._stepper = _Stepper.build(self) or False
        return self._stepper not in (None, False)

    def sync(self) -> None:
        """Ends :meth:`fast_stepping`: :attr:`data` takes the stepped state (``mj_forward``, fins shown)."""
        self._leave_fast()

    def _leave_fast(self, sync: bool = True) -> None:
        if not self._fast:
            return
        st = self._stepper
        assert isinstance(st, _Stepper)
        self._fast = False
        self._use(self.model, self.model, self.data)
        if sync:
            st.copy_state(st.step_model, st.data, self.model, self.data)
            for kind, _ in _BAD:  # a bad state MuJoCo found while stepping (it reset the data)
                self.data.warning[kind].number = st.data.warning[kind].number
            mujoco.mj_forward(self.model, self.data)
            self._update_fins()

    def row(self) -> tuple[float, ...]:
        """The state as plain floats, paper frames (see :class:`PlantState`).

        (t, x, y, z, phi, theta, psi, u, v, w, p, q, r, u_dot ... r_dot, x_dot, y_dot, z_dot, quaternion
        w, x, y, z).
        """
        return self._row

    def advance_sampled(
        self, duration: float, command: Command, disturbance_at: Callable[[float], Disturbance], t0: float
    ) -> PlantState:
        """:meth:`advance` with the disturbance sampled every physics step, in one tight loop."""
        self._leave_fast()
        n, t_start, before = self._start_advance(duration, command)
        dt = self.timestep
        m, d = self.model, self.data
        set_disturbance = self.physics.set_disturbance
        for j in range(n):
            dist = disturbance_at(t0 + j * dt)
            set_disturbance(dist.d_out, dist.current_ned)
            mujoco.mj_step(m, d)
        return self._finish_advance(t_start, before)

    @property
    def fin_limit(self) -> float:
        """Fin deflection limit [rad] (inf: unlimited)."""
        return self._fin_limit

    @property
    def state(self) -> PlantState:
        """The state read after the latest reset or advance (paper frames)."""
        if self._state is None:
            r = self._row
            self._state = PlantState(
                t=r[0],
                position_ned=np.array(r[1:4]),
                euler=np.array(r[4:7]),
                quat=np.array(r[22:26]),
                nu=np.array(r[7:13]),
                nu_dot=np.array(r[13:19]),
                position_dot=np.array(r[19:22]),
            )
        return self._state

    @property
    def applied_command(self) -> Command:
        """The fin angles [rad] and thrust [N] the plugin applies (after its limits, lag and rate limit)."""
        a = self._applied
        return Command(delta_s=float(a[0]), delta_r=float(a[1]), thrust=float(a[2]))

    def applied_view(self) -> np.ndarray:
        """The plugin's applied (delta_s [rad], delta_r [rad], thrust [N]) as a live view of its sensor.

        The view of the data being stepped (:meth:`fast_stepping`'s while it is on).
        """
        return self._applied

    def environment_view(self) -> np.ndarray:
        """The plugin's environment block (:data:`auv_env.sim.environment.ENV_FIELDS`), a live view.

        The view of the data being stepped (:meth:`fast_stepping`'s while it is on).
        """
        return self._env

    def hydro_parts(self) -> dict[str, np.ndarray]:
        """The plugin's hydrodynamic parts (X, Y, Z, K, M, N) [N, N m] at the current state, by name.

        With waves, a last part ``waves``: the Froude-Krylov and added-mass force of the wave
        acceleration (the wave velocity enters the other parts as a relative velocity).
        """
        parts = {name: self._parts[i].copy() for i, name in enumerate(HYDRO_PARTS)}
        if self._has_waves:
            parts["waves"] = self._wave_force.copy()
        return parts

    def wave_force(self) -> np.ndarray:
        """The wave acceleration's Froude-Krylov and added-mass force (X..N) [N, N m] (body frame)."""
        return self._wave_force.copy()

    def environment_raw(self) -> dict[str, float]:
        """The plugin's environment outputs by name (:data:`auv_env.sim.environment.ENV_FIELDS`)."""
        return dict(zip(environment.ENV_FIELDS, self._env.tolist()))

    def floor_contact(self) -> bool:
        """Whether the hull touches the sea floor now."""
        g = self._floor_geom
        if g < 0:
            return False
        d = self._d
        for i in range(d.ncon):
            c = d.contact[i]
            if c.geom1 == g or c.geom2 == g:
                return True
        return False

    def environment(self) -> dict[str, float]:
        """The ``env.*`` signals now (:data:`auv_env.sim.environment.COLUMNS`)."""
        vals = environment.signals(
            self._env, weight=self._weight, buoyancy=self._buoyancy, floor_contact=self.floor_contact()
        )
        return dict(zip(environment.COLUMNS, vals))

    def hydro_parts_vector(self) -> np.ndarray:
        """The plugin's hydrodynamic parts concatenated (6 values per part) [N, N m]."""
        if self._has_waves:
            return np.concatenate([self._parts_flat, self._wave_force])
        return self._parts_flat.copy()

    # ---------------------------------------------------------------------------------------
    def _set_disturbance(self, dist: Disturbance) -> None:
        self.physics.set_disturbance(dist.d_out, dist.current_ned)

    def _raw(self) -> np.ndarray:
        """MuJoCo's qpos and qvel (MuJoCo frames), for states that cannot be converted."""
        return np.concatenate([self._d.qpos, self._d.qvel])

    def _check_row(self, d: mujoco.MjData, row: tuple[float, ...]) -> None:
        """:meth:`_check` on the floats of the state row just read."""
        vx, vy, vz, p, q, r = self._qvel_list
        speed = max(abs(vx), abs(vy), abs(vz))
        rate = max(abs(p), abs(q), abs(r))
        if not (math.isfinite(speed) and math.isfinite(rate) and math.isfinite(sum(self._qpos_list))):
            raise PlantDivergedError("non-finite state (qpos, qvel)", d.time, self._raw())
        if speed > MAX_SPEED or rate > MAX_RATE:
            raise PlantDivergedError(
                f"state diverged (speed above {MAX_SPEED} m/s or rate above {MAX_RATE} rad/s)",
                d.time,
                np.array(row[1:13]),
            )

    def _update_fins(self) -> None:
        """Turns the welded, massless fin bodies to the applied angles (visual only)."""
        self.physics.show_applied_fins()

    def _read_state(self) -> PlantState:
        self._row = self._read_row()
        self._state = None
        return self.state

    def _read_row(self) -> tuple[float, ...]:
        # plain floats: this runs once per control period and numpy's per-call cost dominates
        qpos, qvel, qacc, xmat = self._views
        self._qpos_list = qpos = qpos.tolist()
        self._qvel_list = qvel = qvel.tolist()
        return frames.state_row(self._d.time, qpos, qvel, qacc.tolist(), xmat.tolist())


class _Stepper:
    """The stepping model of a plant (:meth:`Mujoco6DOF.fast_stepping`): models, data, layout."""

    #: the state copied between the plant's data and the stepping data (both ways)
    SPEC = int(
        mujoco.mjtState.mjSTATE_FULLPHYSICS
        | mujoco.mjtState.mjSTATE_CTRL
        | mujoco.mjtState.mjSTATE_USERDATA
        | mujoco.mjtState.mjSTATE_WARMSTART
    )

    def __init__(self, fwd_model: mujoco.MjModel):
        self.fwd_model = fwd_model
        self.step_model = copy.copy(fwd_model)  # mj_copyModel; MuJoCo's sensors off while stepping
        self.step_model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        self.data = mujoco.MjData(fwd_model)
        self._buf = np.empty(mujoco.mj_stateSize(fwd_model, self.SPEC))

    @classmethod
    def build(cls, plant: Mujoco6DOF) -> _Stepper | None:
        """The plant's stepping model, or None where it would not give the plant's numbers.

        None for a model with MuJoCo's contacts on (the floor: kept on the plant's own model, as
        the batch engine keeps it), one the fold fails on, or one whose state, actuators,
        accelerations or plugin sensor would not line up with the plant's.
        """
        m = plant.model
        if not m.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_CONTACT):
            return None
        try:
            fm = physics_model(plant)
        except Exception:  # an edited model the fold does not know: step the plant's own
            return None
        v = plant.vehicle
        same = all(mujoco.mj_stateSize(fm, spec) == mujoco.mj_stateSize(m, spec) for spec in (cls.SPEC,))
        acts = [mujoco.mj_name2id(fm, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in v.actuators]
        plugin = [i for i in range(fm.nsensor) if fm.sensor_type[i] == mujoco.mjtSensor.mjSENS_PLUGIN]
        one = len(plugin) == 1 and fm.sensor_dim[plugin[0]] == physics_lib.SENSOR_SIZE
        named = mujoco.mj_name2id(fm, mujoco.mjtObj.mjOBJ_SENSOR, v.parts_sensor) in plugin
        if not (same and fm.nv == m.nv and one and named and acts == list(plant.physics.actuator_ids)):
            return None
        return cls(fm)

    def copy_state(
        self, m_from: mujoco.MjModel, d_from: mujoco.MjData, m_to: mujoco.MjModel, d_to: mujoco.MjData
    ) -> None:
        """The integration state (time, qpos, qvel, act, plugin state, warm start), ctrl and userdata."""
        mujoco.mj_getState(m_from, d_from, self._buf, self.SPEC)
        mujoco.mj_setState(m_to, d_to, self._buf, self.SPEC)
