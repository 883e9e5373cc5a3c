"""``auv_testbed/DepthTracking-v0`` as a Gymnasium vector environment: N vehicles in one call.

``gymnasium.make_vec("auv_testbed/DepthTracking-v0", num_envs=N, vectorization_mode="vector_entry_point",
scenario=...)`` builds :class:`DepthTrackingVectorEnv`: N copies of the single environment
(:class:`auv_env.envs.gym_env.DepthTrackingEnv`, same options, same spaces) advanced together on the
batch engine, the 6-DOF plant in ``mujoco.rollout``
(:class:`~auv_env.plants.batched.MujocoBatch`), the reduced plant in a loop
(:class:`~auv_env.plants.batched.LoopPlant`), and with ``channels="depth"`` the scenario's heading
and speed loops vectorized (:mod:`controllers.batched`). Env ``i`` gives, step by step, the
observation, reward, ``terminated``, ``truncated`` and info of the single environment with the same
seed and actions, bit for bit (tested against Gymnasium's ``SyncVectorEnv`` over the single env).

- Spaces: ``single_observation_space`` and ``single_action_space`` are the single env's;
  ``observation_space`` and ``action_space`` are them batched (leading axis N).
- Seeds: ``reset(seed=s)`` gives env ``i`` the seed ``s + i``; ``reset(seed=[s_0, ..., s_N-1])`` one
  each (None: as the single env, the scenario's seed at the first reset, a fresh draw from the env's
  own generator afterwards). Env ``i`` with seed ``s`` is the single env with ``reset(seed=s)``.
- Autoreset (``metadata["autoreset_mode"]``, option ``autoreset_mode``): ``NEXT_STEP`` (default):
  the step after an env terminates or truncates resets it (its action is ignored, reward 0, both
  flags False, info the reset's); ``SAME_STEP``: the env is reset in the step that ends its episode,
  the returned observation is the new episode's first, the last one is in ``info["final_obs"]``
  and its info in ``info["final_info"]``; ``DISABLED``: the caller resets with
  ``reset(options={"reset_mask": mask})``. The rules are those of Gymnasium 1.x
  (https://farama.org/Vector-Autoreset-Mode) as ``SyncVectorEnv`` implements them.
- Infos are dicts of arrays, each key ``k`` with a boolean mask ``_k`` of the envs that have it
  (Gymnasium's layout): after a step ``t``, ``reward_parts`` (a dict of the same form),
  ``applied`` (N, 3), ``depth_error``, ``lost``, and ``diverged`` (the reason, where a plant diverged);
  after a reset ``t`` and ``seed``. The wording of a ``diverged`` reason is the batch plant's.
- ``render_mode="rgb_array"``: ``render()`` gives a tuple of N frames.

Sensors. The batch engine steps the scenario's ``[sensors]`` (:mod:`auv_env.sim.sensors`: pressure,
IMU, DVL with noise, bias, lag and sample rate) for N envs at once (:mod:`auv_env.sim.sensors_batch`,
MuJoCo's own sensors on the 6-DOF plant), each env's draws from its own generators, the single
env's readings bit for bit; then the white ``[noise]``. Only a third-party sensor that overrides
``read`` needs N single environments stepped in a loop (``engine="loop"``: the same numbers, at
the single env's speed): ``engine="batch"`` raises for it, naming the sensor; ``engine="auto"``
(default) chooses, and takes the loop for N = 1 too (one vehicle is faster on the single env's
own path). (:func:`sea_reason` is kept for the sea, which
the batch plant now reads: it never asks for the loop.)
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from auv_env.core.contracts import Command

try:
    import gymnasium
    from gymnasium.utils import seeding
    from gymnasium.vector import AutoresetMode
    from gymnasium.vector.utils import batch_space
except ImportError as exc:  # the optional dependency of the `gym` extra
    raise ImportError(
        "auv_env.envs.gym_vector needs Gymnasium >= 1.1 (autoreset modes): pip install 'auv-testbed[gym]'"
    ) from exc

from auv_env.core.seeding import seed_rngs
from auv_env.envs.gym_env import DEFAULT_SCENARIO, DepthTrackingEnv, helper_controller
from auv_env.loop.tabulate import tabulate_known, tabulate_signal
from auv_env.plants.batched import LoopPlant, MujocoBatch
from auv_env.scenario import build
from auv_env.sim import sensors_batch
from auv_env.task import depth_task as task
from auv_env.task.depth_task import LossLimits, RewardWeights
from auv_env.views.render import VehicleRenderer
from controllers import batched

__all__ = ["DepthTrackingVectorEnv", "sea_reason", "sensors_reason"]

#: engine option values
ENGINES = ("auto", "batch", "loop")


def sea_reason(settings: Mapping[str, Any]) -> str | None:
    """Why a scenario needs the one-env loop (None: the batch engine can step it).

    Every scenario can be batched since the batch plant reads the sea (free surface, floor, waves).
    """
    return None


def sensors_reason(sensing: Any) -> str | None:
    """Why a scenario's sensors need the one-env loop (None: the batch engine steps them).

    Args:
        sensing: the scenario's sensor layer (:func:`auv_env.scenario.build.make_sensors`).

    The batch engine steps every built-in sensor (:mod:`auv_env.sim.sensors_batch`: noise, bias, lag,
    sample rate, bit for bit); a sensor whose class reads the truth its own way (it overrides
    ``read``) is stepped by the single env.
    """
    if sensors_batch.batchable(sensing.sensors):
        return None
    own = [(slot, s) for slot, s in sensing.sensors.items() if not sensors_batch.batchable({slot: s})]
    slots = ", ".join(f"sensors.{slot}.kind = {s.kind!r}" for slot, s in own)
    return f"{slots} reads the truth its own way (a read() the batch engine cannot vectorize)"


# ------------------------------------------------------------------------------------------
# per-env resets of the batch engine's parts


def _copy_rows(old: Any, new: Any, rows: np.ndarray, n: int) -> None:
    """``old[rows] = new`` for each per-run array attribute (leading axis n) of a batch controller."""
    for name, val in vars(new).items():
        cur = getattr(old, name, None)
        if isinstance(val, np.ndarray) and isinstance(cur, np.ndarray):
            if val.ndim and cur.ndim and cur.shape[0] == n and val.shape[0] == len(rows):
                cur[rows] = val
        elif isinstance(val, dict) and isinstance(cur, dict):
            for key, v in val.items():
                c = cur.get(key)
                if isinstance(v, np.ndarray) and isinstance(c, np.ndarray):
                    if v.ndim and c.ndim and c.shape[0] == n and v.shape[0] == len(rows):
                        c[rows] = v


class _Helpers:
    """The heading and speed loops of N envs (``channels="depth"``), with per-env resets.

    Each role's controllers form a vectorized batch (:func:`controllers.batched.make_batch`) whose
    per-run state lives in arrays with a leading run axis (as every vectorized class of
    ``controllers/`` keeps it): an env's reset copies its rows from a freshly reset batch of its own
    controllers. A role without a vectorized class, or a child slower than the control period
    (the composite holds its output over several periods), steps one scalar controller per env.
    """

    def __init__(self, helpers: Sequence[Any], period: float):
        self.n = len(helpers)
        self.helpers = list(helpers)
        first = helpers[0]
        self._fixed = np.array(Command.nominal(first.vehicle).as_array())  # the scenario's vehicle
        self._roles: list[tuple[int, Any]] = []  # (command column, batch) per role
        self._scalar = any(abs(c.sample_time - period) > 1e-12 * period for c in first.children.values())
        if self._scalar:  # one composite per env, called in a loop
            return
        for col, role in enumerate(("depth", "heading", "speed")):
            if role in first.children:
                kids = [h.children[role] for h in helpers]
                self._roles.append((col, batched.make_batch(kids)))

    def reset_rows(self, rows: np.ndarray) -> None:
        """Resets the loops of the envs ``rows``."""
        if self._scalar:
            for i in rows.tolist():
                self.helpers[i].reset()
            return
        for _, b in self._roles:
            if isinstance(b, batched.ScalarLoop):  # stepped per env below: the scalar resets
                for i in rows.tolist():
                    b.controllers[i].reset()
            elif len(rows) == self.n:
                b.reset()
            else:
                _copy_rows(b, type(b)([b.controllers[i] for i in rows.tolist()]), rows, self.n)

    def step(self, meas: batched.BatchMeasurement, ref: batched.BatchReference) -> np.ndarray:
        """The (N, 3) command of every env's loops (channels they do not set: rudder 0, nominal thrust)."""
        out = np.empty((self.n, 3))
        out[:] = self._fixed
        with np.errstate(all="ignore"):
            if self._scalar:
                for i, h in enumerate(self.helpers):
                    out[i] = h.step(meas.row(i), ref.row(i)).as_array()
                return out
            for col, b in self._roles:
                if isinstance(b, batched.ScalarLoop):  # per env, with the env's own exceptions
                    for i, c in enumerate(b.controllers):
                        out[i, col] = c.step(meas.row(i), ref.row(i)).as_array()[col]
                else:
                    out[:, col] = b.step(meas, ref)[:, col]
        return out


# ------------------------------------------------------------------------------------------
# the two engines: arrays over N vehicles, or N single envs


class _Batch:
    """N envs on the batch engine: the single env's arithmetic, array by array."""

    def __init__(self, proto: DepthTrackingEnv, n: int, threads: int):

        self.seed_rngs = seed_rngs
        s = proto.settings
        self.n, self.period, self.n_steps = n, proto.control_period, proto.n_steps
        self.channels, self.weights, self.limits = proto.channels, proto.weights, proto.limits
        self.physical_action = proto.physical_action  # the action space -> rad and N, clipped
        self.initial = proto._initial
        noise = proto._sensing.noise
        self.noise_std = noise.std() if noise is not None else None
        if s["plant"]["kind"] == "mujoco6dof":
            self.plant: Any = MujocoBatch([proto.plant] * n, threads=threads)
            self._loop = False
        else:
            self.plant = LoopPlant([proto.plant] + [build.make_plant(s) for _ in range(n - 1)])
            self._loop = True
        # the single env's sensors (pressure, IMU, DVL), N of them, each env's draws its own
        self.sensors: sensors_batch.BatchSensors | None = None
        if proto._sensing.sensors:
            has_mj, self.read_mujoco = sensors_batch.for_plants(self.plant)
            self.sensors = sensors_batch.BatchSensors([proto._sensing.sensors] * n, has_mj)
        self.dt = self.plant.timestep
        self.steps = round(self.period / self.dt)
        self.dist = [proto._disturbance] + [build.make_disturbance(s) for _ in range(n - 1)]
        self._fixed = proto._fixed[0]  # rudder 0, nominal thrust: the channels no loop sets
        # a deterministic disturbance (the same in every env) tabulated once per physics step of
        # the episode, with the arithmetic of its ``at`` (auv_env.loop.tabulate); stochastic ones are
        # sampled per env as the single env samples them
        self._dist_tab = None
        if not self._loop and proto._disturbance is not None:
            tk = np.arange(self.n_steps) * self.period
            times = tk[:, None] + np.arange(self.steps)[None, :] * self.dt
            known = tabulate_known(proto._disturbance, times)
            if known is not None:
                self._dist_tab = np.concatenate([known[0][..., None], known[1]], axis=-1)
        self.helpers = None
        if proto._helper is not None:
            comps = [proto._helper] + [
                helper_controller(build.make_controller(s), proto.channels) for _ in range(n - 1)
            ]
            self.helpers = _Helpers(comps, self.period)
        # z, z', z'', z''', psi, psi', u at k T for k = 0 .. n_steps, as the single env samples them
        self.refs = np.empty((self.n_steps + 1, 7))
        for sig, cols in ((proto._depth_ref, slice(0, 4)), (proto._heading_ref, slice(4, 6)),
                          (proto._speed_ref, slice(6, 7))):  # fmt: skip
            tab = tabulate_signal(sig, self.n_steps + 1, self.period)
            self.refs[:, cols] = tab[:, : cols.stop - cols.start]
        self.k = np.zeros(n, dtype=np.int64)
        self.resets = np.zeros(n, dtype=np.int64)
        self.gym_rng: list[np.random.Generator | None] = [None] * n
        self.noise_rng: list[np.random.Generator | None] = [None] * n
        self.scenario_seed = proto._scenario_seed
        self.meas = np.full((n, 11), math.nan)
        self.obs = np.full((n, len(task.OBSERVATION)), math.nan)
        self.applied = np.zeros((n, 3))
        self.started = False

    def state_of(self, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Env ``i``'s (position NED [m], euler [rad], applied command) for a picture."""
        st = self.plant.state
        return st.position_ned[i], st.euler[i], self.applied[i]

    def _observe(self, rows: np.ndarray) -> None:
        """Measures the envs ``rows`` (noise drawn from each env's stream) and samples their references."""
        if not len(rows):
            return
        st = self.plant.state
        vals = np.concatenate(
            [st.position_ned[rows, 2:3], st.position_dot[rows, 2:3], st.euler[rows], st.nu[rows]], axis=1
        )
        if self.sensors is not None:  # the sensors, then the white noise (as sensors.Sensing.measure)
            vals = self.sensors.measure(st.t[rows], vals, rows, self.read_mujoco)
        if self.noise_std is not None:
            z = np.stack([self.noise_rng[i].standard_normal(len(self.noise_std)) for i in rows.tolist()])
            vals = vals + self.noise_std * z
        self.meas[rows] = vals
        ref = self.refs[self.k[rows]]
        self.obs[rows] = task.clip_observation(task.observation(vals, ref[:, [0, 1, 2, 4, 6]]))

    def reset(self, rows: np.ndarray, seeds: Sequence[int | None]) -> dict[str, Any]:
        """Resets the envs ``rows`` (seeds as the single env's ``reset(seed=...)``); their infos."""
        episode = np.empty(len(rows), dtype=np.int64)
        for r, (i, seed) in enumerate(zip(rows.tolist(), seeds)):
            if seed is not None:
                self.gym_rng[i], _ = seeding.np_random(seed)
                episode_seed = int(seed)
            elif self.resets[i] == 0:
                episode_seed = self.scenario_seed
            else:
                if self.gym_rng[i] is None:
                    self.gym_rng[i], _ = seeding.np_random()
                episode_seed = int(self.gym_rng[i].integers(2**63 - 1))
            self.resets[i] += 1
            self.noise_rng[i], dist_rng = self.seed_rngs(episode_seed)
            if self.dist[i] is not None:
                self.dist[i].reset(dist_rng)
            episode[r] = episode_seed
        if self.sensors is not None:
            self.sensors.reset(rows, episode.tolist())
        self.plant.reset_rows(rows, [self.initial] * len(rows))
        if self.helpers is not None:
            self.helpers.reset_rows(rows)
        self.k[rows] = 0
        self.applied[rows] = self.plant.state.applied[rows]
        self._observe(rows)
        self.started = True
        return {"t": np.zeros(len(rows)), "seed": episode}

    def step(self, rows: np.ndarray, actions: np.ndarray) -> tuple[Any, ...]:
        """Steps the envs ``rows``: (reward, terminated, truncated, put), rows in order.

        ``put(infos, sel)`` puts the infos of the envs ``rows[sel]`` into a vector info dict.
        """
        a = self.physical_action(np.asarray(actions, dtype=float))
        t = self.k[rows] * self.period
        if self.helpers is not None:
            st = self.plant.state
            m = self.meas.T
            ref = self.refs[self.k]
            meas = batched.BatchMeasurement(st.t.copy(), *m)
            bref = batched.BatchReference(*(ref[:, j] for j in range(7)))
            others = self.helpers.step(meas, bref)[rows]
        else:
            others = np.broadcast_to(self._fixed, (len(rows), 3))
        cmd = task.full_command(a, others, self.channels)
        plant = self.plant
        if self._loop:
            ats = [d.at if d is not None else None for d in self.dist]
            for k in np.unique(self.k[rows]).tolist():
                sub = rows[self.k[rows] == k]
                plant.advance_each(self.period, cmd[np.isin(rows, sub)], ats, k * self.period, sub)
        else:
            dist = None
            if self._dist_tab is not None:
                dist = self._dist_tab[self.k[rows]]
            elif any(self.dist[i] is not None for i in rows.tolist()):
                dist = np.zeros((len(rows), self.steps, 4))
                dt = self.dt
                for r, i in enumerate(rows.tolist()):
                    src = self.dist[i]
                    if src is None:
                        continue
                    t0 = float(t[r])
                    for j in range(self.steps):
                        x = src.at(t0 + j * dt)
                        dist[r, j, 0] = x.d_out
                        dist[r, j, 1:] = x.current_ned
            plant.advance(self.period, cmd, dist, rows)
        diverged = plant.diverged[rows].copy()
        ok = rows[~diverged]
        self.k[ok] += 1
        self.applied[ok] = plant.state.applied[ok]
        self._observe(ok)
        st = plant.state
        t1 = self.k[rows] * self.period
        ref = self.obs[rows][:, len(task.MEASURED) :]
        z = st.position_ned[rows, 2]
        e_z = z - ref[:, 0]
        theta = st.euler[rows, 1]
        lost = task.lost(t1, e_z, theta, self.limits)
        true = np.stack([z, theta, st.euler[rows, 2], st.nu[rows, 0]], axis=1)
        parts = task.reward_parts(true, ref, self.applied[rows], lost | diverged, self.weights, self.period)
        reward = sum(parts.values())
        terminated = diverged | lost
        truncated = ~terminated & (self.k[rows] >= self.n_steps)
        info = {
            "t": t1,
            "reward_parts": parts,
            "applied": self.applied[rows].copy(),
            "depth_error": e_z,
            "lost": lost,
        }
        why = {i: plant.errors.get(i, "diverged") for i in rows[diverged].tolist()}
        n = self.n

        def put(infos: dict[str, Any], sel: np.ndarray) -> None:
            """Puts the infos of ``rows[sel]`` (as the single env's, with masks)."""
            if not sel.any():
                return
            bad = sel & diverged
            if bad.any():
                _put(infos, "diverged", [why[i] for i in rows[bad].tolist()], rows[bad], n)
            for key, val in info.items():
                picked = {k: v[sel] for k, v in val.items()} if isinstance(val, dict) else val[sel]
                _put(infos, key, picked, rows[sel], n)

        return reward, terminated, truncated, put

    def close(self) -> None:
        """Stops the rollout's threads."""
        self.plant.close()


class _Envs:
    """N single environments stepped one after the other (engine = "loop", and N = 1 by default)."""

    def __init__(self, proto: DepthTrackingEnv, n: int, make: Any):
        self.envs = [proto] + [make() for _ in range(n - 1)]
        self.n = n
        self.obs = np.full((n, len(task.OBSERVATION)), math.nan)

    def state_of(self, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Env ``i``'s (position NED [m], euler [rad], applied command) for a picture."""
        e = self.envs[i]
        return e.plant.state.position_ned, e.plant.state.euler, e._applied

    def reset(self, rows: np.ndarray, seeds: Sequence[int | None]) -> list[dict[str, Any]]:
        """Resets the envs ``rows``; their infos, one dict each."""
        infos = []
        for i, seed in zip(rows.tolist(), seeds):
            self.obs[i], info = self.envs[i].reset(seed=seed)
            infos.append(info)
        return infos

    def step(self, rows: np.ndarray, actions: np.ndarray) -> tuple[Any, ...]:
        """Steps the envs ``rows``: (reward, terminated, truncated, put) as :meth:`_Batch.step`."""
        out = [self.envs[i].step(a) for i, a in zip(rows.tolist(), actions)]
        for i, o in zip(rows.tolist(), out):
            self.obs[i] = o[0]

        def put(infos: dict[str, Any], sel: np.ndarray) -> None:
            for i, o, s in zip(rows.tolist(), out, sel.tolist()):
                if s:
                    _add_info(infos, o[4], i, self.n)

        return (
            np.array([o[1] for o in out], dtype=float),
            np.array([o[2] for o in out], dtype=bool),
            np.array([o[3] for o in out], dtype=bool),
            put,
        )

    def close(self) -> None:
        """Closes every env."""
        for e in self.envs:
            e.close()


# ------------------------------------------------------------------------------------------
# infos as Gymnasium lays them out: dicts of arrays, each key with a mask


def _put(infos: dict[str, Any], key: str, values: Any, rows: np.ndarray, n: int) -> None:
    """``infos[key][rows] = values`` with its mask ``_key``, creating both as ``VectorEnv._add_info`` does."""
    if isinstance(values, dict):
        sub = infos.get(key, {})
        for k, v in values.items():
            _put(sub, k, v, rows, n)
        infos[key] = sub
    elif len(rows) == n and key not in infos and isinstance(values, np.ndarray):  # every env: as given
        infos[key] = values.copy()
        infos[f"_{key}"] = np.ones(n, dtype=np.bool_)
        return
    else:
        values = np.asarray(values) if not isinstance(values, list) else values
        if key not in infos:
            if isinstance(values, list):  # strings, observations: objects
                infos[key] = np.full(n, None, dtype=object)
            else:
                infos[key] = np.zeros((n, *values.shape[1:]), dtype=values.dtype)
        arr = infos[key]
        if isinstance(values, list):
            for i, v in zip(rows.tolist(), values):
                arr[i] = v
        else:
            arr[rows] = values
    mask = infos.get(f"_{key}")
    if mask is None:
        mask = infos[f"_{key}"] = np.zeros(n, dtype=np.bool_)
    mask[rows] = True


def _add_info(infos: dict[str, Any], info: dict[str, Any], i: int, n: int) -> None:
    """One env's info dict into the vector infos, as ``VectorEnv._add_info`` (SyncVectorEnv) lays it."""
    for key, value in info.items():
        if isinstance(value, dict):
            sub = infos.get(key, {})
            _add_info(sub, value, i, n)
            infos[key] = sub
        else:
            if key not in infos:
                if type(value) in (int, float, bool) or isinstance(value, np.number):
                    infos[key] = np.zeros(n, dtype=type(value))
                elif isinstance(value, np.ndarray):
                    infos[key] = np.zeros((n, *value.shape), dtype=value.dtype)
                else:
                    infos[key] = np.full(n, None, dtype=object)
            infos[key][i] = value
        mask = infos.get(f"_{key}")
        if mask is None:
            mask = infos[f"_{key}"] = np.zeros(n, dtype=np.bool_)
        mask[i] = True


class DepthTrackingVectorEnv(gymnasium.vector.VectorEnv):
    """N depth-tracking environments of one scenario stepped together (see the module docstring).

    Args:
        num_envs: N.
        scenario: a scenario file (path), a loaded :class:`~auv_env.scenario.load.Scenario`, or
            resolved settings (as :class:`~auv_env.envs.gym_env.DepthTrackingEnv`).
        overrides: as :class:`~auv_env.envs.gym_env.DepthTrackingEnv` (the same checks and messages),
            and so are ``channels``, ``control_period``, ``reward_weights``, ``loss_limits``,
            ``render_mode``, ``render_size`` and ``camera``.
        autoreset_mode: an :class:`gymnasium.vector.AutoresetMode` or its value (default NEXT_STEP).
        engine: ``"auto"`` (the batch engine unless a sensor reads the truth its own way or
            N = 1, where the single env is faster), ``"batch"`` (raises for a scenario with such a
            sensor) or ``"loop"`` (N single envs in a loop).
        threads: rollout threads of the 6-DOF batch (1: the calling thread).

    Raises:
        ValueError: bad options (the message names the option and its value).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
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
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        engine: str = "auto",
        threads: int = 1,
    ):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs = {num_envs!r}: must be an integer >= 1")
        if scenario is None:
            raise ValueError("scenario = None: give a scenario file (path), a Scenario or resolved settings")
        if engine not in ENGINES:
            raise ValueError(f"engine = {engine!r}: must be one of {ENGINES}")
        try:
            self.autoreset_mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(
                f"autoreset_mode = {autoreset_mode!r}: must be one of {[m.value for m in AutoresetMode]}"
            ) from None
        overrides = list(overrides)
        kwargs = dict(
            channels=channels,
            action_scale=action_scale,
            control_period=control_period,
            reward_weights=reward_weights,
            loss_limits=loss_limits,
            render_mode=render_mode,
            render_size=render_size,
            camera=camera,
        )
        proto = DepthTrackingEnv(scenario, overrides=overrides, **kwargs)
        self.num_envs = n = int(num_envs)
        self.settings = proto.settings
        why = sea_reason(proto.settings) or sensors_reason(proto._sensing)
        if engine == "batch" and why is not None:
            raise ValueError(f"engine = 'batch' cannot step scenario {_name(scenario)}: {why}")
        # one env: the single env's own loop is faster (as the batch engine's min_batch)
        single = engine == "auto" and n == 1
        self.engine = "loop" if engine == "loop" or why is not None or single else "batch"
        if self.engine == "batch":
            self._impl: Any = _Batch(proto, n, threads)
        else:
            settings = proto.settings
            self._impl = _Envs(proto, n, lambda: DepthTrackingEnv(settings, **kwargs))
        self.single_observation_space = proto.observation_space
        self.single_action_space = proto.action_space
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self.control_period, self.n_steps, self.duration = proto.control_period, proto.n_steps, proto.duration
        self.render_mode = render_mode
        self._render_args = (proto.render_size, proto.camera, proto.vehicle)
        self._renderer = None
        self.metadata = {
            **self.metadata,
            "render_fps": 1.0 / proto.control_period,
            "autoreset_mode": self.autoreset_mode,
        }
        self._done = np.zeros(n, dtype=bool)  # ended in the last step (NEXT_STEP resets it now)
        self._ever = np.zeros(n, dtype=bool)  # reset at least once

    # ------------------------------------------------------------------------------------------
    def _seeds(self, seed: int | Sequence[int | None] | None) -> list[int | None]:
        n = self.num_envs
        if seed is None:
            return [None] * n
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            return [int(seed) + i for i in range(n)]
        seeds = list(seed)
        if len(seeds) != n:
            raise ValueError(f"seed: a list of {len(seeds)} seeds for num_envs = {n}")
        return seeds

    def _reset_rows(self, rows: np.ndarray, seeds: Sequence[int | None], infos: dict[str, Any]) -> None:
        got = self._impl.reset(rows, seeds)
        if isinstance(got, dict):
            for key, vals in got.items():
                _put(infos, key, vals, rows, self.num_envs)
        else:
            for i, info in zip(rows.tolist(), got):
                _add_info(infos, info, i, self.num_envs)
        self._done[rows] = False
        self._ever[rows] = True

    def reset(
        self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets the envs: (observations (N, 16), infos).

        Args:
            seed: None, an int ``s`` (env ``i`` gets ``s + i``) or one seed (or None) per env.
            options: ``{"reset_mask": mask}`` (bool, shape (N,)) resets only the envs where it is
                True (the others keep their episode); nothing else is read.
        """
        n = self.num_envs
        seeds = self._seeds(seed)
        mask = np.ones(n, dtype=bool)
        if options is not None and "reset_mask" in options:
            mask = options["reset_mask"]
            if not isinstance(mask, np.ndarray) or mask.shape != (n,) or mask.dtype != np.bool_:
                raise ValueError(f"options['reset_mask'] must be a bool numpy array of shape ({n},)")
            if not mask.any():
                raise ValueError("options['reset_mask'] resets no env: at least one value must be True")
        rows = np.flatnonzero(mask)
        infos: dict[str, Any] = {}
        self._reset_rows(rows, [seeds[i] for i in rows.tolist()], infos)
        return self._impl.obs.copy(), infos

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every env one control period: (observations, rewards, terminated, truncated, infos)."""
        if not self._ever.all():
            raise RuntimeError("call reset() before step()")
        n = self.num_envs
        a = np.asarray(actions, dtype=float)
        want = (n, *self.single_action_space.shape)
        if a.size != math.prod(want):
            raise ValueError(f"actions of shape {a.shape}: the vector env takes {want} (num_envs, action)")
        a = a.reshape(want)
        rewards = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        infos: dict[str, Any] = {}
        mode = self.autoreset_mode
        if mode == AutoresetMode.DISABLED and self._done.any():
            raise RuntimeError(
                f"autoreset_mode DISABLED: envs {np.flatnonzero(self._done).tolist()} ended; reset them "
                "with reset(options={'reset_mask': mask}) before stepping"
            )
        resetting = self._done.copy() if mode == AutoresetMode.NEXT_STEP else np.zeros(n, dtype=bool)
        rows = np.flatnonzero(~resetting)
        if len(rows):
            reward, term, trunc, put = self._impl.step(rows, a[rows])
            rewards[rows], terminated[rows], truncated[rows] = reward, term, trunc
            ended = term | trunc
            if mode == AutoresetMode.SAME_STEP and ended.any():
                # the ended envs' step: final_obs and final_info; their new episode's info on top
                put(infos, ~ended)
                done = rows[ended]
                final: dict[str, Any] = {}
                put(final, ended)
                _put(infos, "final_obs", [self._impl.obs[i].copy() for i in done.tolist()], done, n)
                infos["final_info"] = final
                infos["_final_info"] = np.zeros(n, dtype=np.bool_)
                infos["_final_info"][done] = True
                self._reset_rows(done, [None] * len(done), infos)
            else:
                put(infos, np.ones(len(rows), dtype=bool))
        if resetting.any():
            self._reset_rows(np.flatnonzero(resetting), [None] * int(resetting.sum()), infos)
        self._done = (terminated | truncated) if mode != AutoresetMode.SAME_STEP else np.zeros(n, dtype=bool)
        return self._impl.obs.copy(), rewards, terminated, truncated, infos

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One RGB frame (height, width, 3), uint8, per env (``render_mode="rgb_array"``)."""
        if self.render_mode is None:
            return None
        if not self._ever.all():
            raise RuntimeError("call reset() before render()")
        if self._renderer is None:
            size, camera, vehicle = self._render_args
            self._renderer = VehicleRenderer(*size, camera=camera, vehicle=vehicle)
        frames = []
        for i in range(self.num_envs):
            pos, euler, applied = self._impl.state_of(i)
            frames.append(self._renderer.render(pos, euler, float(applied[0]), float(applied[1])))
        return tuple(frames)

    def close_extras(self, **kwargs: Any) -> None:
        """Frees the batch's threads and the renderer's OpenGL context."""
        self._impl.close()
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def _name(scenario: Any) -> str:
    return str(scenario) if not isinstance(scenario, Mapping) else "(settings)"
