"""The sensor layer of N runs at once: :mod:`auv_env.sim.sensors` on arrays, bit for bit.

:class:`BatchSensors` holds, slot by slot, the sensors of N runs (any run may have none in a slot:
ideal there) and their state as arrays with a leading run axis: the lag filter's last output and
time, the held sample and the time of the next one. :meth:`BatchSensors.measure` takes the true
values of some runs, ``(k, 11)`` in :data:`~auv_env.sim.disturbances.NOISE_CHANNELS` order, and gives
their readings with the arithmetic of :meth:`auv_env.sim.sensors.SensorState.sample` in the same order
(the lag factor through the scalar ``math.exp``), so every run reads what its own
:class:`~auv_env.sim.sensors.Sensing` reads, bit for bit:

* each run's noise comes from its own generator per slot, seeded as the one-run path seeds it
  (the run's seed, spawn key ``(sensors.SPAWN_KEY, slot index)``), drawn in blocks of
  :data:`BLOCK` samples (a generator's normal draws are the same one by one or in a block);
* a sample is due where the one-run sensor takes one (its first reading, then the first control
  time at or after each multiple of ``1 / sample_rate``); only the due runs are read: ``mujoco``,
  if given, returns MuJoCo's sensor values of the runs that ask for them (:data:`MUJOCO_SENSORS`,
  converted with :func:`auv_env.sim.sensors.truth_rows`), the others read the true state.

The white ``[noise]`` is not here: the batch engine and the vector environment add it after the
sensors with its own generator, as :class:`~auv_env.sim.sensors.Sensing` does. A sensor whose class
overrides :meth:`~auv_env.sim.sensors.SensorKind.read` cannot be batched (:func:`batchable`): its run
takes the one-run path.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from auv_env.core import libm
from auv_env.sim import sensors as sensors_lib
from auv_env.sim.disturbances import NOISE_CHANNELS

#: the MJCF sensors read, in the order of a row of :func:`auv_env.sim.sensors.truth_rows`
MUJOCO_SENSORS = sensors_lib.MUJOCO_SENSORS
#: noise samples drawn per generator call (any value gives the same numbers)
BLOCK = 64
_SLOTS = list(sensors_lib.SLOTS)

#: ``mujoco(runs)``: MuJoCo's sensor values of those runs, (len(runs), 13)
MujocoReader = Callable[[np.ndarray], np.ndarray]


def batchable(sensors: Mapping[str, sensors_lib.SensorKind | None] | None) -> bool:
    """Whether a run's sensors can be stepped by :class:`BatchSensors` (no sensor overrides ``read``)."""
    return all(s is None or type(s).read is sensors_lib.SensorKind.read for s in (sensors or {}).values())


def for_plants(plant_batch: object) -> tuple[np.ndarray, MujocoReader]:
    """(which runs have MuJoCo's sensors, the reader of their values) of a batch plant.

    Args:
        plant_batch: a :class:`~auv_env.plants.batched.MujocoBatch` (its ``read_sensors``) or a
            :class:`~auv_env.plants.batched.LoopPlant` (each run's plant's live ``sensordata``).
    """
    plants = plant_batch.plants  # type: ignore[attr-defined]
    has = np.array([sensors_lib.mujoco_sensors(p) is not None for p in plants], dtype=bool)
    read = getattr(plant_batch, "read_sensors", None)
    if read is not None:
        spans: dict[int, tuple[object, list[slice]]] = {}  # per model (kept alive): the sensors' spans
        for p, ok in zip(plants, has.tolist()):
            if ok and id(p.model) not in spans:
                spans[id(p.model)] = (p.model, [sensors_lib.sensor_span(p.model, n) for n in MUJOCO_SENSORS])

        def values(model: object, data: object) -> np.ndarray:
            sd = data.sensordata  # type: ignore[attr-defined]
            return np.concatenate([sd[s] for s in spans[id(model)][1]])

        return has, lambda runs: read(runs, values)

    def live(runs: np.ndarray) -> np.ndarray:
        rows = []
        for i in runs.tolist():
            got = sensors_lib.mujoco_sensors(plants[i])
            rows.append(np.concatenate([got[name] for name in MUJOCO_SENSORS]))
        return np.array(rows)

    return has, live


class _Slot:
    """One slot's sensors of N runs: their settings and state, each with a leading run axis."""

    def __init__(self, slot: str, sensors: Sequence[sensors_lib.SensorKind | None]):
        n = len(sensors)
        self.slot = slot
        self.channels = sensors_lib.SLOTS[slot]
        c = len(self.channels)
        self.index = np.array([NOISE_CHANNELS.index(ch) for ch in self.channels])
        self.angles = np.array([ch in sensors_lib.ANGLES for ch in self.channels])
        self.has = np.array([s is not None for s in sensors])
        self.std, self.bias = np.zeros((n, c)), np.zeros((n, c))
        self.tau, self.rate = np.zeros(n), np.full(n, math.inf)
        for i, s in enumerate(sensors):
            if s is None:
                continue
            self.std[i], self.bias[i] = s.noise_std(), s.bias_vector()
            self.tau[i] = float(getattr(s, "tau", 0.0))
            self.rate[i] = float(getattr(s, "sample_rate", math.inf))
        self.noisy = (self.std != 0).any(axis=1)
        self.biased = (self.bias != 0).any(axis=1)
        self.finite_rate = np.isfinite(self.rate)
        # state (SensorState's _y, _t, _held, _next) and the noise blocks
        self.y = np.zeros((n, c))
        self.started = np.zeros(n, dtype=bool)
        self.t = np.zeros(n)
        self.held = np.full((n, c), math.nan)
        self.has_held = np.zeros(n, dtype=bool)
        self.next = np.full(n, -math.inf)
        self.rngs: list[np.random.Generator | None] = [None] * n
        self.block = np.empty((n, BLOCK, c))
        self.used = np.full(n, BLOCK)

    def reset(self, rows: np.ndarray, seeds: Sequence[int]) -> None:
        k = _SLOTS.index(self.slot)
        for i, seed in zip(rows.tolist(), seeds):
            if self.has[i]:
                ss = np.random.SeedSequence(int(seed), spawn_key=(sensors_lib.SPAWN_KEY, k))
                self.rngs[i] = np.random.default_rng(ss)
        self.started[rows] = False
        self.t[rows] = 0.0
        self.has_held[rows] = False
        self.held[rows] = math.nan
        self.next[rows] = -math.inf
        self.used[rows] = BLOCK

    def due(self, runs: np.ndarray, t: np.ndarray) -> np.ndarray:
        """SensorState.due of each of ``runs`` (which have a sensor here) at their times ``t``."""
        return ~self.has_held[runs] | (t >= self.next[runs] - sensors_lib._EPS)

    def _normals(self, runs: np.ndarray) -> np.ndarray:
        """The next standard-normal draw (one per channel) of each run's generator, (len(runs), c)."""
        for i in runs[self.used[runs] >= BLOCK].tolist():
            self.block[i] = self.rngs[i].standard_normal((BLOCK, len(self.channels)))
            self.used[i] = 0
        z = self.block[runs, self.used[runs]]
        self.used[runs] += 1
        return z

    def sample(self, runs: np.ndarray, t: np.ndarray, x: np.ndarray) -> None:
        """New samples of ``runs`` (all due) at times ``t`` from true values ``x``, into :attr:`held`."""
        y = x.copy()
        lag = self.started[runs] & (self.tau[runs] != 0.0)
        if lag.any():
            lr = runs[lag]
            d = self.y[lr] - x[lag]
            d = np.where(self.angles, (d + math.pi) % (2.0 * math.pi) - math.pi, d)
            arg = -(t[lag] - self.t[lr]) / self.tau[lr]
            vals, inverse = np.unique(arg, return_inverse=True)  # the lag factor, as math.exp gives it
            factor = libm.rows(math.exp, vals)[inverse]
            y[lag] = x[lag] + factor[:, None] * d
        self.y[runs], self.t[runs], self.started[runs] = y, t, True
        out = np.where(self.biased[runs][:, None], y + self.bias[runs], y)
        noisy = self.noisy[runs]
        if noisy.any():
            nr = runs[noisy]
            out[noisy] = out[noisy] + self.std[nr] * self._normals(nr)
        self.held[runs], self.has_held[runs] = out, True
        fin = self.finite_rate[runs]
        if fin.any():
            fr, rate = runs[fin], self.rate[runs[fin]]
            self.next[fr] = (np.floor(t[fin] * rate + sensors_lib._EPS) + 1.0) / rate


class BatchSensors:
    """The sensors of N runs (see the module docstring).

    Args:
        sensors: per run, slot -> sensor settings (a missing slot or None: ideal there), e.g. each
            run's :attr:`auv_env.sim.sensors.Sensing.sensors`.
        mujoco_rows: per run, whether its plant has MuJoCo's sensors (:data:`MUJOCO_SENSORS`), read
            then through the ``mujoco`` reader of :meth:`measure` (default: none has).

    Raises:
        ValueError: a sensor in a slot it cannot fill, or one :func:`batchable` refuses.
    """

    def __init__(
        self,
        sensors: Sequence[Mapping[str, sensors_lib.SensorKind | None] | None],
        mujoco_rows: Sequence[bool] | np.ndarray | None = None,
    ):
        runs = [dict((s or {}).items()) for s in sensors]
        self.n = len(runs)
        for r in runs:
            sensors_lib.Sensing(r)  # refuses a sensor in the wrong slot, with its message
            if not batchable(r):
                raise ValueError("a sensor that overrides read() cannot be batched (run it alone)")
        self.mujoco_rows = (
            np.zeros(self.n, dtype=bool) if mujoco_rows is None else np.asarray(mujoco_rows, dtype=bool)
        )
        self.slots = [
            _Slot(slot, [r.get(slot) for r in runs]) for slot in _SLOTS if any(r.get(slot) for r in runs)
        ]

    @property
    def ideal(self) -> bool:
        """No run has a non-ideal sensor: the readings are the true values."""
        return not self.slots

    def reset(self, rows: np.ndarray | None = None, seeds: Sequence[int] = ()) -> None:
        """Restarts the sensors of ``rows`` (default all) for runs of ``seeds`` (one per row)."""
        rows = np.arange(self.n) if rows is None else np.asarray(rows, dtype=int)
        seeds = list(seeds)
        if len(seeds) != len(rows):
            raise ValueError(f"reset needs one seed per row: {len(rows)} rows, {len(seeds)} seeds")
        for sl in self.slots:
            sl.reset(rows, seeds)

    def measure(
        self,
        t: np.ndarray,
        truth: np.ndarray,
        rows: np.ndarray | None = None,
        mujoco: MujocoReader | None = None,
    ) -> np.ndarray:
        """The readings of runs ``rows`` (default all): a new (len(rows), 11) array.

        Args:
            t: each row's time [s] (the plant's clock, as the one-run path reads it), (len(rows),).
            truth: each row's true values in ``NOISE_CHANNELS`` order, (len(rows), 11).
            rows: the runs measured (default all, in order).
            mujoco: returns MuJoCo's sensor values of the runs it is given (all in
                :attr:`mujoco_rows`), (k, 13): read for the rows with a sample due.
        """
        rows = np.arange(self.n) if rows is None else np.asarray(rows, dtype=int)
        t = np.asarray(t, dtype=float)
        out = np.array(truth, dtype=float)
        if not self.slots or not len(rows):
            return out
        plan = []  # per slot: (positions in rows with a sensor, their due mask)
        need = np.zeros(len(rows), dtype=bool)
        for sl in self.slots:
            pos = np.flatnonzero(sl.has[rows])
            due = sl.due(rows[pos], t[pos])
            plan.append((pos, due))
            need[pos[due]] = True
        src = out
        mj_pos = np.flatnonzero(need & self.mujoco_rows[rows])
        if len(mj_pos):
            if mujoco is None:
                raise ValueError("runs with MuJoCo's sensors need the mujoco reader")
            src = out.copy()
            src[mj_pos] = sensors_lib.truth_rows(mujoco(rows[mj_pos]))
        for sl, (pos, due) in zip(self.slots, plan):
            if not len(pos):
                continue
            dp = pos[due]
            if len(dp):
                sl.sample(rows[dp], t[dp], src[np.ix_(dp, sl.index)])
            out[np.ix_(pos, sl.index)] = sl.held[rows[pos]]
        return out


__all__ = ["BLOCK", "BatchSensors", "MujocoReader", "batchable", "for_plants"]
