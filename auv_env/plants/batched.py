"""Many runs of a plant advanced together: the 6-DOF vehicle in MuJoCo's C rollout, others in a loop.

:class:`MujocoBatch` advances N runs of the 6-DOF plant one control period at a time, each
period in one call of the plugin library's ``auv_advance_rows`` (a C loop over the runs: what
``mujoco.rollout`` does for each run's trajectory, then the end-of-period read below, then the
state in the paper's frames and the ``env.*`` signals, written in place into one state table whose
views are :attr:`state`'s fields). Where the library lacks that function, or with ``threads`` > 1,
the period is ``mujoco.rollout.Rollout`` (on a thread pool when ``threads`` > 1, one ``MjData`` per
thread) and then the read: the same MuJoCo calls in the same order, the same numbers bit for bit
(tested). The command and the disturbance reach MuJoCo as the per-step control vector (``ctrl`` and
``userdata``, :data:`CONTROL_SPEC`), so each run sees a disturbance sampled at every physics step,
exactly as :meth:`Mujoco6DOF.advance_sampled` applies it. After the period each run's end state
goes through one ``mj_forward`` (as the one-run plant does) for its accelerations and the plugin's
sensor: the hydrodynamic parts, the applied command, the wave force and the environment block
(:data:`auv_env.sim.environment.ENV_FIELDS`), from which the ``env.*`` signals are computed with the
arithmetic of :func:`auv_env.sim.environment.signals` (floor contact from MuJoCo's contacts).

Models with MuJoCo's contacts on (a sea floor): the constraint solver warm-starts from the previous
step's accelerations, which a rollout does not carry from one call to the next, so the runs of such
a model are stepped on their own ``MjData`` each (``mj_step`` per physics step, as the one-run
plant steps), which keeps them bit-identical; their cost is Python's, not the rollout's.

API (the Gymnasium vector environment builds on it)::

    batch = MujocoBatch([plant] * n)                  # runs may share a Mujoco6DOF (its model)
    state = batch.reset([InitialState(), ...])        # BatchState, paper frames
    state = batch.advance(0.01, commands, dist)       # commands (n, 3); dist (n, steps, 4)
    batch.diverged                                    # (n,) bool: runs whose period failed
    state.env, state.wave_force, state.env_raw        # env.* signals, wave force, plugin env block

``commands`` holds (delta_s [rad], delta_r [rad], thrust [N]) per run; ``dist`` holds per run and
physics step (D_out [N m], current north, east, down [m/s]); ``None`` is no disturbance. A
:class:`BatchState` is the batched :class:`~auv_env.core.contracts.PlantState` (same fields, each
with a leading run axis) plus the applied command, the hydrodynamic parts, the wave force and the
``env.*`` signals. ``advance`` takes an
optional index array to advance only some runs (the others keep their state).

Layout. Every index comes from the first plant's physics adapter
(:class:`~auv_env.sim.physics.VehiclePhysics`): the actuator ids, the userdata indices of the current
and D_out, the plugin sensor's block and its named slices (:func:`auv_env.sim.physics.sensor_slice`),
the vehicle body, weight, buoyancy, floor geom and waves; the states are converted as
:func:`auv_env.core.frames.state_rows` converts them (bit for bit :func:`auv_env.core.frames.state_row`),
in C by the plugin library's ``auv_state_rows`` where the library has it.

Per-run models. The plugin reads its coefficients into each ``MjData`` when the data is made, so
runs with different vehicle overrides (different ``Mujoco6DOF`` objects) are advanced in one
rollout call per model, each with its own thread data; runs of one model share one call.

What the rollout steps is :func:`physics_model` of each plant: the welded, massless fin and
propeller bodies (turned to the applied angles by the one-run plant, for pictures) folded into the
vehicle body, of MuJoCo's sensors only the plugin's (off while stepping), and, without a free
surface, the command actuators transmitting to the free joint (their gain is 0: the plugin reads
their ``ctrl``; with a surface they keep their sites, whose depth gives the plugin the fins' and
propeller's wet fraction). The end-of-period ``mj_forward`` runs on the same model (its plugin
sensor on): the accelerations, the body's rotation and the plugin's block are the plant model's
bit for bit (tested); only a forward evaluation at the end state and the period's last command
gives the accelerations, so it stays. Stepping costs about 0.7-0.8 of the plant model's step
(``benchmarks/step_cost.py``).

:class:`LoopPlant` runs any :class:`~auv_env.plants.base.Plant` (one object per run) in a loop,
with the one-run plant's own ``advance`` and ``advance_sampled``: the fallback for plants that
have no batched form (the reduced plant, whose step is a few microseconds of Python anyway).
"""

from __future__ import annotations

import copy
import ctypes
import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import mujoco
import mujoco.rollout
import numpy as np

from auv_env.core import frames
from auv_env.core import plugin as _plugin
from auv_env.core.contracts import Command, Disturbance, InitialState
from auv_env.plants.base import Plant, PlantDivergedError, steps_for
from auv_env.plants.mujoco6dof import MAX_RATE, MAX_SPEED, Mujoco6DOF
from auv_env.plants.stepping import physics_model, sensors_off
from auv_env.sim import environment
from auv_env.sim import physics as physics_lib

_S = mujoco.mjtState
#: what the rollout's per-step control vector sets: the actuator commands and the userdata
CONTROL_SPEC = int(_S.mjSTATE_CTRL | _S.mjSTATE_USERDATA)
_FULL = int(_S.mjSTATE_FULLPHYSICS)
_FORWARD = _FULL | CONTROL_SPEC
#: what mj_forward computes for the position and velocity sensors, in its order (read_sensors)
_SENSOR_STAGES = (
    mujoco.mj_kinematics,
    mujoco.mj_comPos,
    mujoco.mj_comVel,
    mujoco.mj_sensorPos,
    mujoco.mj_sensorVel,
)
#: ``read(model, data)``: what :meth:`MujocoBatch.read_sensors` takes from each run's data
SensorRead = Callable[[mujoco.MjModel, mujoco.MjData], np.ndarray]


@dataclasses.dataclass
class BatchState:
    """The states of N runs in the paper's frames (each field has a leading run axis).

    Attributes:
        t: time [s], (N,).
        position_ned: body-origin position, NED [m], (N, 3).
        euler: (phi, theta, psi) [rad], (N, 3).
        quat: unit quaternion (w, x, y, z) body to NED, (N, 4).
        nu: (u, v, w, p, q, r) [m/s, rad/s], (N, 6).
        nu_dot: time derivative of nu, (N, 6).
        position_dot: NED velocity [m/s], (N, 3).
        applied: the applied (delta_s [rad], delta_r [rad], thrust [N]), (N, 3).
        hydro: the hydrodynamic parts [X Y Z K M N] per part, concatenated, (N, 6 * parts).
        wave_force: the wave acceleration's force (X..N) [N, N m] (zero in calm water), (N, 6).
        env: the ``env.*`` signals in :data:`auv_env.sim.environment.COLUMNS` order, (N, 9).
        env_raw: the plugin's environment block (:data:`auv_env.sim.environment.ENV_FIELDS`), (N, 12).
    """

    t: np.ndarray
    position_ned: np.ndarray
    euler: np.ndarray
    quat: np.ndarray
    nu: np.ndarray
    nu_dot: np.ndarray
    position_dot: np.ndarray
    applied: np.ndarray
    hydro: np.ndarray
    wave_force: np.ndarray | None = None
    env: np.ndarray | None = None
    env_raw: np.ndarray | None = None

    @classmethod
    def empty(cls, n: int, nhydro: int) -> BatchState:
        """A state of ``n`` runs filled with NaN."""
        f = np.full
        nan = math.nan
        return cls(
            f(n, nan), f((n, 3), nan), f((n, 3), nan), f((n, 4), nan), f((n, 6), nan), f((n, 6), nan),
            f((n, 3), nan), f((n, 3), nan), f((n, nhydro), nan), f((n, 6), nan),
            f((n, len(environment.COLUMNS)), nan), f((n, len(environment.ENV_FIELDS)), nan),
        )  # fmt: skip


def env_signals(
    raw: np.ndarray, weight: np.ndarray, buoyancy: np.ndarray, floor_contact: np.ndarray
) -> np.ndarray:
    """:func:`auv_env.sim.environment.signals` for N runs at once (the same arithmetic), (N, 9).

    Args:
        raw: the plugin's environment blocks, (N, 12).
        weight: W [N], (N,).
        buoyancy: B [N], (N,).
        floor_contact: whether each hull touches the floor, (N,) bool.
    """
    surface, frac, eta, top = raw[:, 0], raw[:, 1], raw[:, 2], raw[:, 3]
    broached = (surface != 0) & (top > 0)
    floating = broached & (buoyancy > weight) & ((1 - frac) * buoyancy >= 0.5 * (buoyancy - weight))
    out = np.empty((len(raw), len(environment.COLUMNS)))
    out[:, 0], out[:, 1], out[:, 2] = eta, frac, top
    out[:, 3], out[:, 4] = broached, floating
    out[:, 5] = floor_contact
    out[:, 6:9] = raw[:, 4:7]
    return out


def _component_offsets(m: mujoco.MjModel, spec: int) -> dict[int, tuple[int, int]]:
    """(start, size) of each state component in a vector of ``spec`` (MuJoCo orders them by bit)."""
    out, start, bit = {}, 0, 1
    while bit <= spec:
        if spec & bit:
            size = mujoco.mj_stateSize(m, bit)
            out[bit] = (start, size)
            start += size
        bit <<= 1
    return out


_P = ctypes.c_void_p
_I = ctypes.c_int


def _forward_rows() -> Callable | None:
    """The plugin library's ``auv_forward_rows`` (the end-of-period state read's loop in C), or None.

    None where the loaded library has no such function (an older build named by
    ``AUV_PLUGIN_LIBRARY``, as the benchmarks' baselines load): the read then loops in Python, with
    the same calls and the same numbers.
    """
    if not hasattr(mujoco.MjModel, "_address"):  # the bindings' raw pointers (mujoco 4.0)
        return None
    try:
        fn = ctypes.CDLL(str(_plugin.load_plugin())).auv_forward_rows
    except (AttributeError, OSError):
        return None
    fn.argtypes = [_P, _P, _I, _P, _I, _I, _I, _I, _I, _I, _P, _P, _P]
    fn.restype = _I
    return fn


def _advance_rows() -> Callable | None:
    """The plugin library's ``auv_advance_rows`` (a period's rollout and read in one C loop), or None.

    None where the loaded library has no such function (an older build) or the bindings give no raw
    pointers: :meth:`MujocoBatch.advance` then calls ``mujoco.rollout`` and the read, the same calls.
    """
    if not hasattr(mujoco.MjModel, "_address"):
        return None
    try:
        fn = ctypes.CDLL(str(_plugin.load_plugin())).auv_advance_rows
    except (AttributeError, OSError):
        return None
    _D = ctypes.c_double
    fn.argtypes = [
        _P, _P, _P, _P, _I, _I, _D, _P, _P, _I, _P, _I, _I, _I, _I, _I, _I, _I, _I, _P, _P, _D, _D,
        _P, _I, _P,
    ]  # fmt: skip
    fn.restype = _I
    return fn


def _state_rows_c() -> Callable | None:
    """The plugin library's ``auv_state_rows`` (:func:`auv_env.core.frames.state_rows` in C), or None.

    None where the loaded library has no such function (an older build): :meth:`MujocoBatch._read`
    then calls :func:`~auv_env.core.frames.state_rows` itself, the same numbers bit for bit.
    """
    try:
        fn = ctypes.CDLL(str(_plugin.load_plugin())).auv_state_rows
    except (AttributeError, OSError):
        return None
    fn.argtypes = [_I, _P, _I, _I, _I, _I, _P, _P, _P]
    fn.restype = _I
    return fn


def _offset(view: np.ndarray, base: np.ndarray, size: int) -> int:
    """Index of the live ``view``'s first element in ``base``, in units of ``size`` numbers."""
    return (view.ctypes.data - base.ctypes.data) // (base.itemsize * size)


#: where the environment block sits in the plugin sensor's (``auv_advance_rows`` reads it there)
_ENV_AT = physics_lib.sensor_slice("environment").start
#: why a run's period failed, by ``auv_advance_rows``'s status (the Python path words them the same)
_ADVANCE_FAILURES = {
    1: "MuJoCo found a non-finite or huge state in the period",
    2: "non-finite state (qpos, qvel)",
    4: f"state diverged (speed above {MAX_SPEED} m/s or rate above {MAX_RATE} rad/s)",
}


class MujocoBatch:
    """N runs of :class:`~auv_env.plants.mujoco6dof.Mujoco6DOF` advanced together (see the module docstring).

    Args:
        plants: one plant per run; runs of the same object share its model. Their timesteps must agree.
        threads: rollout threads (1: the calling thread).
        compiled: a cache of the models compiled for stepping, by plant, shared by the batches of
            one caller (a sweep worker keeps one across its batches); None: compile them here.
    """

    def __init__(
        self,
        plants: Sequence[Mujoco6DOF],
        threads: int = 1,
        compiled: dict[Any, Any] | None = None,
    ):
        if not plants:
            raise ValueError("a batch needs at least one run")
        self.plants = list(plants)
        self.n = len(self.plants)
        steps = {p.timestep for p in self.plants}
        if len(steps) != 1:
            raise ValueError(f"the runs of a batch must share one timestep, got {sorted(steps)}")
        self.timestep = steps.pop()
        self.threads = max(1, int(threads))
        self._models: list[Mujoco6DOF] = []
        self._group = np.empty(self.n, dtype=int)
        for i, p in enumerate(self.plants):
            for g, q in enumerate(self._models):
                if q is p:
                    break
            else:
                self._models.append(p)
                g = len(self._models) - 1
            self._group[i] = g
        first = self._models[0]
        m = first.model
        self._nstate = mujoco.mj_stateSize(m, _FULL)
        self._nctrl = mujoco.mj_stateSize(m, CONTROL_SPEC)
        phys = first.physics
        off = _component_offsets(m, _FORWARD)
        # where the full-physics state and the control vector sit in an mj_setState vector of both
        self._fwd_full = np.concatenate(
            [np.arange(s, s + z) for b, (s, z) in off.items() if b & _FULL and z] or [np.arange(0)]
        )
        self._fwd_ctrl = np.concatenate(
            [np.arange(s, s + z) for b, (s, z) in off.items() if b & CONTROL_SPEC and z] or [np.arange(0)]
        )
        # the full-physics state vector: time, qpos, qvel, ... (the free joint leads qpos and qvel)
        foff = _component_offsets(m, _FULL)
        self._t_col = foff[int(_S.mjSTATE_TIME)][0]
        q0, v0 = foff[int(_S.mjSTATE_QPOS)][0], foff[int(_S.mjSTATE_QVEL)][0]
        self._qpos_cols, self._qvel_cols = slice(q0, q0 + 7), slice(v0, v0 + 6)
        # the control vector: ctrl, then userdata; the plugin's inputs by the adapter's names
        coff = _component_offsets(m, CONTROL_SPEC)
        ctrl0 = coff[int(_S.mjSTATE_CTRL)][0]
        self._ud0, self._nud = coff[int(_S.mjSTATE_USERDATA)]
        self._act_ids = np.asarray(phys.actuator_ids)  # in ``ctrl``, Command order
        self._act = ctrl0 + self._act_ids  # in the control vector
        self._ud_current = self._ud0 + phys.current_index
        self._ud_dout = self._ud0 + phys.d_out_index
        self._nhydro = len(phys.sensor["parts"])
        self._nsens = physics_lib.SENSOR_SIZE
        self._views = phys.forward_views  # (qacc, body xmat, plugin sensor block) of a data
        self._weight = np.array([p.physics.weight for p in self.plants])
        self._buoyancy = np.array([p.physics.buoyancy for p in self.plants])
        no_contact = int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        #: per model: whether MuJoCo's contacts are on (those runs step on their own MjData)
        self._contacts = [not (p.model.opt.disableflags & no_contact) for p in self._models]
        self._any_contacts = any(self._contacts)
        self._floor_geom = [p.physics.floor_geom if c else -1 for p, c in zip(self._models, self._contacts)]
        self._own: dict[int, mujoco.MjData] = {}  # run -> its MjData, for models with contacts
        self._rollout = mujoco.rollout.Rollout(nthread=self.threads if self.threads > 1 else 0)
        #: per model: what the end-of-period mj_forward runs on (:func:`physics_model`, its plugin
        #: sensor on; the plant's own model for models with contacts or edits it cannot fold)
        self._fwd_models = [
            p.model if c else self._stepping_model_of(p, compiled)
            for p, c in zip(self._models, self._contacts)
        ]
        #: per model: what the rollout steps (the same, MuJoCo's sensors off; None with contacts)
        self._step_models = [
            None if c else sensors_off(fm) for fm, c in zip(self._fwd_models, self._contacts)
        ]
        self._model_lists: dict[tuple[int, int], list[mujoco.MjModel]] = {}  # the rollout's, per size
        self._thread_data = [
            [mujoco.MjData(sm) for _ in range(self.threads)] if sm is not None else []
            for sm in self._step_models
        ]
        bad = (
            mujoco.mjtWarning.mjWARN_BADQPOS,
            mujoco.mjtWarning.mjWARN_BADQVEL,
            mujoco.mjtWarning.mjWARN_BADQACC,
        )
        self._bad = bad
        # live views of the thread data's bad-state warning counters, per model
        self._warnings = [[d.warning[k] for d in datas for k in bad] for datas in self._thread_data]
        self._scratch = [mujoco.MjData(fm) for fm in self._fwd_models]
        # (model, scratch data, views of its qacc, body xmat and plugin sensor) per model
        self._fwd = [
            (fm, d, self._views(d) if fm is p.model else physics_lib.state_read_views(fm, d, p.vehicle))
            for p, fm, d in zip(self._models, self._fwd_models, self._scratch)
        ]
        #: the end-of-period read's loop in C (None: in Python) and, per model, where its views lie
        self._c_read = _forward_rows()
        #: the conversion to the paper's frames in C (None: frames.state_rows in numpy)
        self._c_rows = _state_rows_c()
        #: the whole period of the runs without contacts in C, on this thread (None: the rollout,
        #: on its thread pool with ``threads`` > 1, then the read)
        self._c_advance = _advance_rows() if self._c_read is not None and self.threads == 1 else None
        self._c_at = [
            (_offset(a, d.qacc, 1), _offset(b, d.xmat, 9), _offset(c, d.sensordata, 1))
            for _, d, (a, b, c) in self._fwd
        ]
        self._phys = np.zeros((self.n, self._nstate))
        self._last_ctrl = np.zeros((self.n, self._nctrl))
        self._status = np.zeros(self.n, dtype=np.intc)
        self._arange = np.arange(self.n)
        self.state = self._new_state()
        self.diverged = np.zeros(self.n, dtype=bool)
        self.errors: dict[int, str] = {}
        #: wall time [s] spent in MuJoCo: the rollouts (mj_step) and the end-of-period mj_forward calls;
        #: a period in ``auv_advance_rows`` counts whole in ``step_s`` (its read is not timed apart)
        self.step_s = 0.0
        self.forward_s = 0.0

    def _new_state(self) -> BatchState:
        """A NaN state whose fields are views of one table, a row per run (``self._table``).

        A row: the 26 numbers of :data:`auv_env.core.frames.STATE_ROW`, the plugin sensor's block
        (the hydro parts, applied command, wave force and environment at their
        :func:`~auv_env.sim.physics.sensor_slice`), then the 9 ``env.*`` signals: what
        ``auv_advance_rows`` writes, a run's row in one piece.
        """
        nsens = self._nsens
        table = self._table = np.full((self.n, 26 + nsens + len(environment.COLUMNS)), math.nan)
        fields = {name: table[:, cols] for name, cols in frames.STATE_ROW.items()}
        sensor = {k: physics_lib.sensor_slice(k) for k in ("parts", "applied", "wave_force", "environment")}
        part = {k: table[:, 26 + v.start : 26 + v.stop] for k, v in sensor.items()}
        if part["parts"].shape[1] != self._nhydro or part["environment"].shape[1] != len(
            environment.ENV_FIELDS
        ):
            raise RuntimeError("the plugin sensor's layout does not match the state's fields")
        return BatchState(
            **fields, applied=part["applied"], hydro=part["parts"], wave_force=part["wave_force"],
            env=table[:, 26 + nsens :], env_raw=part["environment"],
        )  # fmt: skip

    @classmethod
    def _stepping_model_of(cls, p: Mujoco6DOF, compiled: dict[Any, Any] | None) -> mujoco.MjModel:
        """:meth:`_stepping_model` of ``p``, kept in ``compiled`` (with ``p``) for later batches."""
        if compiled is None:
            return cls._stepping_model(p)
        key = ("stepping", id(p))
        held = compiled.get(key)
        if held is None or held[0] is not p:
            held = compiled[key] = (p, cls._stepping_model(p))
        return held[1]

    @staticmethod
    def _stepping_model(p: Mujoco6DOF) -> mujoco.MjModel:
        """:func:`physics_model` of ``p``, or ``p``'s own model where its state or sensor would differ."""
        try:
            sm = physics_model(p)
        except Exception:  # an edited model this cannot fold: step the plant's own
            return p.model
        same = all(
            mujoco.mj_stateSize(sm, spec) == mujoco.mj_stateSize(p.model, spec)
            for spec in (_FULL, CONTROL_SPEC)
        )
        plugin = [s for s in range(sm.nsensor) if sm.sensor_type[s] == mujoco.mjtSensor.mjSENS_PLUGIN]
        one = len(plugin) == 1 and sm.sensor_dim[plugin[0]] == physics_lib.SENSOR_SIZE
        ok = same and sm.nv == p.model.nv and one
        return sm if ok else p.model

    @property
    def fin_limits(self) -> np.ndarray:
        """Each run's fin deflection limit [rad] (inf: unlimited), (N,)."""
        return np.array([p.fin_limit for p in self.plants])

    @property
    def has_waves(self) -> np.ndarray:
        """Whether each run's model has waves (its hydro parts then end with the wave force), (N,)."""
        return np.array([p.physics.has_waves for p in self.plants])

    def close(self) -> None:
        """Stops the rollout's thread pool."""
        self._rollout.close()

    def _floor_contact(self, g: int, d: mujoco.MjData) -> bool:
        """Whether the hull touches the floor in ``d`` (a data of model ``g``)."""
        geom = self._floor_geom[g]
        return bool(geom >= 0 and d.ncon and (d.contact.geom[: d.ncon] == geom).any())

    # -------------------------------------------------------------------------------------
    def reset(self, initials: Sequence[InitialState]) -> BatchState:
        """Every run to its initial state (paper frames) at t = 0, nominal command, no disturbance."""
        if len(initials) != self.n:
            raise ValueError(f"reset needs {self.n} initial states, got {len(initials)}")
        self._own = {}
        self.errors = {}
        self.state = self._new_state()
        return self.reset_rows(np.arange(self.n), initials)

    def reset_rows(self, rows: np.ndarray, initials: Sequence[InitialState]) -> BatchState:
        """Runs ``rows`` to their initial states at t = 0, as :meth:`reset` does; the others keep theirs.

        Args:
            rows: the run indices to reset.
            initials: one initial state per row (paper frames).
        """
        rows = np.asarray(rows, dtype=int)
        if len(initials) != len(rows):
            raise ValueError(f"reset_rows needs {len(rows)} initial states, got {len(initials)}")
        k = len(rows)
        qacc, xmat, sens = np.empty((k, 6)), np.empty((k, 9)), np.empty((k, self._nsens))
        floor = np.zeros(k, dtype=bool)
        for r, (i, init) in enumerate(zip(rows.tolist(), initials)):
            p = self.plants[i]
            p.reset(init)  # the one-run plant's reset (and its mj_forward)
            d = p.data
            mujoco.mj_getState(p.model, d, self._phys[i], _FULL)
            mujoco.mj_getState(p.model, d, self._last_ctrl[i], CONTROL_SPEC)
            qacc[r], xmat[r], sens[r] = self._views(d)
            self._own.pop(i, None)
            g = int(self._group[i])
            if self._contacts[g]:
                self._own[i] = own = copy.copy(d)  # mj_copyData: the warm start included
                floor[r] = self._floor_contact(g, own)
            self.diverged[i] = False
            self.errors.pop(i, None)
        self.state = self._read(rows, qacc, xmat, sens, floor, self.state)
        return self.state

    def advance(
        self,
        duration: float,
        commands: np.ndarray,
        disturbance: np.ndarray | None = None,
        idx: np.ndarray | None = None,
    ) -> BatchState:
        """Steps the runs ``idx`` (default all) ``duration`` [s] holding their commands.

        Args:
            duration: a whole number of physics steps [s].
            commands: (len(idx), 3) delta_s [rad], delta_r [rad], thrust [N].
            disturbance: (len(idx), steps, 4) D_out [N m] and current NED [m/s] per physics step,
                or None for none.
            idx: the runs to advance (default: all).

        Returns:
            :attr:`state`, updated for ``idx``. Runs whose period failed (non-finite command,
            MuJoCo's bad-state reset, non-finite or diverged state) are set in :attr:`diverged`
            with a reason in :attr:`errors`; their state is not updated.
        """
        nstep = steps_for(duration, self.timestep)
        idx = np.arange(self.n) if idx is None else np.asarray(idx, dtype=int)
        commands = np.asarray(commands, dtype=float).reshape(len(idx), 3)
        ok_cmd = np.isfinite(commands).all(axis=1)
        if disturbance is not None:
            disturbance = np.asarray(disturbance, dtype=float)
        if not ok_cmd.all():  # (the filters below copy only where a run fails)
            for i in idx[~ok_cmd]:
                self._fail(int(i), "non-finite command")
            idx, commands = idx[ok_cmd], commands[ok_cmd]
            if disturbance is not None:
                disturbance = disturbance[ok_cmd]
        if not len(idx):
            return self.state
        control = np.zeros((len(idx), nstep, self._nctrl))
        control[:, :, self._act] = commands[:, None, :]
        if disturbance is not None:
            control[:, :, self._ud_dout] = disturbance[:, :, 0]
            control[:, :, self._ud_current] = disturbance[:, :, 1:4]
        if self._c_advance is not None and not self._any_contacts:
            return self._advance_c(idx, control, nstep)
        end = np.empty((len(idx), self._nstate))
        t_end = self._phys[idx, 0].copy()
        for _ in range(nstep):  # the clock as MuJoCo advances it, one addition per step
            t_end += self.timestep
        own_rows: list[int] = []
        for g, p in enumerate(self._models):
            rows = np.flatnonzero(self._group[idx] == g)
            if not len(rows):
                continue
            if self._contacts[g]:
                own_rows += rows.tolist()
                c0 = time.perf_counter()
                self._step_own(p, idx[rows], control[rows], end, rows, nstep)
                self.step_s += time.perf_counter() - c0
                continue
            nb = len(rows)
            c0 = time.perf_counter()
            warned = sum(w.number for w in self._warnings[g])
            st = np.empty((nb, nstep, self._nstate))
            whole = nb == len(idx)  # every row: no gathering copies
            models = self._model_lists.get((g, nb))
            if models is None:
                models = self._model_lists[(g, nb)] = [self._step_models[g]] * nb
            self._rollout.rollout(
                models,
                self._thread_data[g],
                self._phys[idx] if whole else np.ascontiguousarray(self._phys[idx[rows]]),
                control if whole else np.ascontiguousarray(control[rows]),
                control_spec=CONTROL_SPEC,
                nstep=nstep,
                skip_checks=True,
                state=st,  # no sensordata: the end-of-period read computes what is logged
            )
            end[rows] = st[:, -1, :]
            if sum(w.number for w in self._warnings[g]) != warned:
                # MuJoCo reset a run (a bad state): the clock check below finds it, except for a
                # reset in the very first step of a run; fail the rows whose clock did not run on
                # from the start, or, if none shows it, every row of this call (none is trusted)
                late = end[rows, 0] != t_end[rows]
                end[rows[late] if late.any() else rows, 0] = math.nan
            self.step_s += time.perf_counter() - c0
        # MuJoCo resets a run whose state goes bad (its clock restarts): that period failed
        good = end[:, 0] == t_end  # (NaN: marked bad above)
        if not good.all():
            for i in idx[~good]:
                self._fail(int(i), _ADVANCE_FAILURES[1])
            idx, end, control = idx[good], end[good], control[good]
        qvel = end[:, self._qvel_cols]
        finite = np.isfinite(end).all(axis=1)
        if not finite.all():
            for i in idx[~finite]:
                self._fail(int(i), _ADVANCE_FAILURES[2])
            idx, end, control, qvel = idx[finite], end[finite], control[finite], qvel[finite]
        self._phys[idx] = end
        self._last_ctrl[idx] = control[:, -1, :]
        na = len(idx)
        vecs = np.empty((na, len(self._fwd_full) + len(self._fwd_ctrl)))
        vecs[:, self._fwd_full] = end
        vecs[:, self._fwd_ctrl] = control[:, -1]
        qacc, xmat, sens = np.empty((na, 6)), np.empty((na, 9)), np.empty((na, self._nsens))
        floor = np.zeros(na, dtype=bool)
        groups = self._group[idx]
        own = self._own
        set_state, forward = mujoco.mj_setState, mujoco.mj_forward
        c0 = time.perf_counter()
        for g in np.unique(groups).tolist():
            m, d, (v_acc, v_mat, v_sens) = self._fwd[g]
            rows = np.flatnonzero(groups == g).tolist() if len(self._models) > 1 else range(na)
            if self._contacts[g]:  # each run on its own data, stepped in place: mj_forward on it
                for r in rows:
                    d = own[int(idx[r])]
                    forward(m, d)
                    qacc[r], xmat[r], sens[r] = self._views(d)
                    floor[r] = self._floor_contact(g, d)
                continue
            if self._c_read is not None:  # the same calls as below, in C
                self._read_rows_c(g, rows, vecs, qacc, xmat, sens)
                continue
            for r in rows:  # the state and the period's last command, then the state read
                set_state(m, d, vecs[r], _FORWARD)
                forward(m, d)
                qacc[r] = v_acc
                xmat[r] = v_mat
                sens[r] = v_sens
        self.forward_s += time.perf_counter() - c0
        self._read(idx, qacc, xmat, sens, floor, self.state)
        speed = np.abs(qvel[:, 0:3]).max(axis=1)
        rate = np.abs(qvel[:, 3:6]).max(axis=1)
        for i in idx[(speed > MAX_SPEED) | (rate > MAX_RATE)]:
            self._fail(int(i), _ADVANCE_FAILURES[4])
        return self.state

    def native_fields(self) -> dict[str, Any] | None:
        """What ``auv_chunk_rows`` (:mod:`auv_env.runs.native_loop`) takes of this plant, or None.

        The arguments :meth:`advance` gives ``auv_advance_rows``, by the C structure's field names
        (the models and data as one pointer per run), for a plant whose every period that function
        can step: no contacts, one thread, the same read offsets in every model. None otherwise (the
        engine's periods then go through :meth:`advance`).
        """
        if self._c_advance is None or self._any_contacts or len(set(self._c_at)) != 1:
            return None
        qa, body, sa = self._c_at[0]
        groups = self._group.tolist()
        per_run = {
            "ms": [self._step_models[g]._address for g in groups],
            "ds": [self._thread_data[g][0]._address for g in groups],
            "mf": [self._fwd[g][0]._address for g in groups],
            "df": [self._fwd[g][1]._address for g in groups],
        }
        sens = {k: physics_lib.sensor_slice(k).start for k in ("applied", "parts", "wave_force")}
        return {
            **{k: np.array(v, dtype=np.uintp) for k, v in per_run.items()},
            "n": self.n, "control_spec": CONTROL_SPEC, "nctrl": self._nctrl, "nstate": self._nstate,
            "dt": self.timestep, "phys": self._phys, "last_ctrl": self._last_ctrl,
            "act": list(self._act), "ud_dout": int(self._ud_dout), "ud_cur": list(self._ud_current),
            "t_col": self._t_col, "q_col": self._qpos_cols.start, "v_col": self._qvel_cols.start,
            "qacc_adr": qa, "body": body, "sens_adr": sa, "nsens": self._nsens, "env_adr": _ENV_AT,
            "weight": self._weight, "buoyancy": self._buoyancy, "max_speed": MAX_SPEED,
            "max_rate": MAX_RATE, "table": self._table, "stride": self._table.shape[1],
            "applied_col": 26 + sens["applied"], "parts_col": 26 + sens["parts"],
            "nparts": self._nhydro, "wave_col": 26 + sens["wave_force"],
            "env_col": 26 + self._nsens, "nenv": len(environment.COLUMNS), "status": self._status,
        }  # fmt: skip

    def fail_native(self, i: int, status: int) -> None:
        """Records run ``i``'s failed period as :meth:`advance` does (``auv_advance_rows``'s status)."""
        self._fail(i, _ADVANCE_FAILURES[status])

    def _advance_c(self, idx: np.ndarray, control: np.ndarray, nstep: int) -> BatchState:
        """:meth:`advance` of runs without contacts by ``auv_advance_rows``, one C call per model.

        The call steps the model's runs as the rollout does, reads the good ones as the
        end-of-period read does and writes their rows of the state table: the same MuJoCo calls,
        the same numbers. With every run advanced (a batch's usual period) it works in place.
        """
        na = len(idx)
        whole = na == self.n and len(self._models) == 1 and bool((idx == self._arange).all())
        status = self._status if whole else np.zeros(na, dtype=np.intc)
        c0 = time.perf_counter()
        for g in (0,) if whole else np.unique(self._group[idx]).tolist():
            rows = self._arange if whole else np.flatnonzero(self._group[idx] == g)
            runs = idx[rows]
            if whole:
                phys, last, table, st, ctl = self._phys, self._last_ctrl, self._table, status, control
                weight, buoyancy = self._weight, self._buoyancy
            else:  # the model's runs: copies, written back below for the good ones
                phys, last, table = self._phys[runs], self._last_ctrl[runs], self._table[runs]
                st, ctl = np.zeros(len(runs), dtype=np.intc), np.ascontiguousarray(control[rows])
                weight, buoyancy = self._weight[runs], self._buoyancy[runs]
            fm, fd, _ = self._fwd[g]
            qa, body, sa = self._c_at[g]
            got = self._c_advance(
                self._step_models[g]._address, self._thread_data[g][0]._address, fm._address,
                fd._address, len(runs), nstep, self.timestep, phys.ctypes.data, ctl.ctypes.data,
                CONTROL_SPEC, last.ctypes.data, self._t_col, self._qpos_cols.start,
                self._qvel_cols.start, qa, body, sa, self._nsens, _ENV_AT, weight.ctypes.data,
                buoyancy.ctypes.data, MAX_SPEED, MAX_RATE, table.ctypes.data, table.shape[1],
                st.ctypes.data,
            )  # fmt: skip
            if got != len(runs):
                raise RuntimeError(f"auv_advance_rows refused its arguments (returned {got})")
            if not whole:
                written = (st == 0) | (st == 4)
                w = runs[written]
                self._phys[w], self._last_ctrl[w], self._table[w] = (
                    phys[written],
                    last[written],
                    table[written],
                )
                status[rows] = st
        self.step_s += time.perf_counter() - c0
        if status.any():
            for i, code in zip(idx[status != 0].tolist(), status[status != 0].tolist()):
                self._fail(i, _ADVANCE_FAILURES[code])
        return self.state

    def _read_rows_c(
        self,
        g: int,
        rows: Sequence[int],
        vecs: np.ndarray,
        qacc: np.ndarray,
        xmat: np.ndarray,
        sens: np.ndarray,
    ) -> None:
        """The end-of-period read of ``rows`` (model ``g``) by the plugin library's ``auv_forward_rows``."""
        m, d, _ = self._fwd[g]
        whole = isinstance(rows, range) and len(rows) == len(vecs)
        sub = vecs if whole else np.ascontiguousarray(vecs[list(rows)])
        n = len(sub)
        out = (qacc, xmat, sens)
        if not whole:
            out = (np.empty((n, 6)), np.empty((n, 9)), np.empty((n, self._nsens)))
        qa, body, sa = self._c_at[g]
        got = self._c_read(
            m._address, d._address, n, sub.ctypes.data, _FORWARD, sub.shape[1], qa, body, sa,
            self._nsens, out[0].ctypes.data, out[1].ctypes.data, out[2].ctypes.data,
        )  # fmt: skip
        if got != n:
            raise RuntimeError(f"auv_forward_rows refused its arguments (returned {got})")
        if not whole:
            rows = list(rows)
            qacc[rows], xmat[rows], sens[rows] = out

    def _step_own(
        self,
        p: Mujoco6DOF,
        runs: np.ndarray,
        control: np.ndarray,
        end: np.ndarray,
        rows: np.ndarray,
        nstep: int,
    ) -> None:
        """Steps runs with their own MjData (models with contacts), as the one-run plant steps."""
        m = p.model
        ud0, nud = self._ud0, self._nud
        for r, i in zip(rows.tolist(), runs.tolist()):
            d = self._own[i]
            d.ctrl[self._act_ids] = control[r, 0, self._act]
            ud = d.userdata
            for j in range(nstep):
                ud[:] = control[r, j, ud0 : ud0 + nud]
                mujoco.mj_step(m, d)
            if any(d.warning[k].number > 0 for k in self._bad):
                end[r] = math.nan
                continue
            mujoco.mj_getState(m, d, end[r], _FULL)

    def read_sensors(self, runs: np.ndarray, read: SensorRead) -> np.ndarray:
        """``read(model, data)`` of each of ``runs`` now, with MuJoCo's sensors computed: (len(runs), ...).

        For the sensor layer (:mod:`auv_env.sim.sensors_batch`, whose ``read`` takes its sensors from
        the data by name): the data holds the sensor values the one-run plant's data holds after
        its end-of-period ``mj_forward``. Each run's state and last control vector are set on a
        scratch data of its plant's own model (sensors on), and the stages that position and
        velocity sensors need are computed (kinematics, com positions and velocities, then
        ``mj_sensorPos``, ``mj_sensorVel``: the same functions on the same state, a third of
        ``mj_forward``'s cost; acceleration-stage sensors are not computed); a run on its own data
        (a model with contacts) is read from that data, already forwarded.
        """
        if not hasattr(self, "_sensor_data"):  # a scratch data per model
            self._sensor_data: dict[int, mujoco.MjData] = {}
        rows = []
        for i in np.asarray(runs, dtype=int).tolist():
            g = int(self._group[i])
            m = self._models[g].model
            if i in self._own:
                d = self._own[i]
            else:
                d = self._sensor_data.get(g)
                if d is None:
                    d = self._sensor_data[g] = mujoco.MjData(m)
                vec = np.empty(len(self._fwd_full) + len(self._fwd_ctrl))
                vec[self._fwd_full], vec[self._fwd_ctrl] = self._phys[i], self._last_ctrl[i]
                mujoco.mj_setState(m, d, vec, _FORWARD)
                for stage in _SENSOR_STAGES:
                    stage(m, d)
            rows.append(np.array(read(m, d), dtype=float))  # a copy: the scratch data is reused
        return np.array(rows)

    def _fail(self, i: int, why: str) -> None:
        self.diverged[i] = True
        self.errors.setdefault(i, f"{why} at t = {self._phys[i, 0]:.6g} s")

    def _state_rows(self, ph: np.ndarray, qacc: np.ndarray, xmat: np.ndarray) -> np.ndarray:
        """:func:`auv_env.core.frames.state_rows` of full-physics state rows ``ph``, in C where it can."""
        c = self._c_rows
        if c is not None:
            ph, qacc, xmat = (np.ascontiguousarray(a, dtype=float) for a in (ph, qacc, xmat))
            out = np.empty((len(ph), 26))
            got = c(
                len(ph), ph.ctypes.data, ph.shape[1], self._t_col, self._qpos_cols.start,
                self._qvel_cols.start, qacc.ctypes.data, xmat.ctypes.data, out.ctypes.data,
            )  # fmt: skip
            if got == len(ph):
                return out
        t, qpos, qvel = ph[:, self._t_col], ph[:, self._qpos_cols], ph[:, self._qvel_cols]
        return frames.state_rows(t, qpos, qvel, qacc, xmat)

    def _read(
        self,
        idx: np.ndarray,
        qacc: np.ndarray,
        xmat: np.ndarray,
        sens: np.ndarray,
        floor: np.ndarray,
        out: BatchState,
    ) -> BatchState:
        """Fills ``out`` rows ``idx`` from MuJoCo's arrays, as :meth:`Mujoco6DOF._read_state` does."""
        ph = self._phys[idx]
        table = self._state_rows(ph, qacc, xmat)
        rows = slice(None) if len(idx) == self.n else idx
        for name, cols in frames.STATE_ROW.items():
            getattr(out, name)[rows] = table[:, cols]
        env_raw = sens[:, physics_lib.sensor_slice("environment")]
        out.hydro[rows] = sens[:, physics_lib.sensor_slice("parts")]
        out.applied[rows] = sens[:, physics_lib.sensor_slice("applied")]
        out.wave_force[rows] = sens[:, physics_lib.sensor_slice("wave_force")]
        out.env_raw[rows] = env_raw
        out.env[rows] = env_signals(env_raw, self._weight[idx], self._buoyancy[idx], floor)
        return out


class LoopPlant:
    """Any plants in a batch: one :class:`~auv_env.plants.base.Plant` per run, advanced in a loop.

    Args:
        plants: one plant object per run (not shared).
    """

    def __init__(self, plants: Sequence[Plant]):
        self.plants = list(plants)
        self.n = len(self.plants)
        self.timestep = self.plants[0].timestep
        self._nhydro = len(self.plants[0].hydro_parts_vector())
        self.state = BatchState.empty(self.n, self._nhydro)
        self.diverged = np.zeros(self.n, dtype=bool)
        self.errors: dict[int, str] = {}

    @property
    def fin_limits(self) -> np.ndarray:
        """Each run's fin deflection limit [rad] (inf or None: unlimited), (N,)."""
        return np.array([getattr(p, "fin_limit", math.inf) for p in self.plants], dtype=float)

    def close(self) -> None:
        """Nothing to release."""

    def reset(self, initials: Sequence[InitialState]) -> BatchState:
        """Resets every run's plant to its initial state."""
        self.errors = {}
        return self.reset_rows(np.arange(self.n), initials)

    def reset_rows(self, rows: np.ndarray, initials: Sequence[InitialState]) -> BatchState:
        """Resets runs ``rows`` (one initial state each); the others keep their state."""
        for i, init in zip(np.asarray(rows, dtype=int).tolist(), initials):
            p = self.plants[i]
            self._store(i, p, p.reset(init))
            self.diverged[i] = False
            self.errors.pop(i, None)
        return self.state

    def advance_each(
        self,
        duration: float,
        commands: np.ndarray,
        disturbance_at: Sequence[Callable[[float], Disturbance] | None],
        t0: float,
        idx: np.ndarray,
    ) -> BatchState:
        """Advances runs ``idx`` as the one-run loop does (``advance`` or ``advance_sampled`` from ``t0``)."""
        no_dist = Disturbance()
        for r, i in enumerate(idx.tolist()):
            p = self.plants[i]
            c = commands[r]
            cmd = Command(delta_s=float(c[0]), delta_r=float(c[1]), thrust=float(c[2]))
            try:
                at = disturbance_at[i]
                if at is None:
                    state = p.advance(duration, cmd, no_dist)
                else:
                    state = p.advance_sampled(duration, cmd, at, t0)
            except PlantDivergedError as exc:
                self.diverged[i] = True
                self.errors[i] = str(exc)
                continue
            except Exception as exc:  # recorded for the run; the others go on
                self.diverged[i] = True
                self.errors[i] = f"{type(exc).__name__}: {exc}"
                continue
            self._store(i, p, state)
        return self.state

    def _store(self, i: int, p: Plant, s) -> None:  # noqa: ANN001
        st = self.state
        st.t[i] = s.t
        st.position_ned[i], st.euler[i], st.quat[i] = s.position_ned, s.euler, s.quat
        st.nu[i], st.nu_dot[i], st.position_dot[i] = s.nu, s.nu_dot, s.position_dot
        a = p.applied_command
        st.applied[i] = (a.delta_s, a.delta_r, a.thrust)
        if self._nhydro:
            st.hydro[i] = p.hydro_parts_vector()
