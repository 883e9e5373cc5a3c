"""The sensor layer: what the controller measures, from the plant's true state or MuJoCo's sensors.

Three sensors fill the :class:`~auv_env.core.contracts.Measurement`, each in its slot:

==============  =====================  ============================================================
slot            built-in sensor        channels
==============  =====================  ============================================================
``depth``       ``pressure``           depth [m], depth_rate [m/s]
``attitude``    ``imu``                phi, theta, psi [rad]; p, q, r [rad/s]
``velocity``    ``dvl``                u, v, w [m/s] (body axes)
==============  =====================  ============================================================

A slot's sensor is ``ideal`` by default: the channel is the true state, exactly today's
measurement. A non-ideal sensor reads the true value (from MuJoCo's own sensors ``pressure_pos``,
``imu_quat``, ``imu_gyro``, ``dvl_velocity`` on the 6-DOF plant, converted with
:mod:`auv_env.core.frames`; from the true state on the reduced plant), then applies, at its own
sample times:

* a first-order lag of time constant ``tau`` [s] (0: none), y_k = x_k + exp(-h/tau) (y_{k-1} - x_k)
  over the time h since its previous sample (exact for an input that changes right after a sample:
  a step's response is 1 - exp(-t/tau) at the sample times); the lag starts at the first reading;
* a constant ``bias`` and white Gaussian ``noise`` (one standard deviation per channel), drawn
  from its own generator (the run's seed, spawn key (2, slot index)), so the draws of
  ``[noise]`` and of the disturbances are those of a run without sensors;
* a ``sample_rate`` [Hz] (inf: every control period): a new sample at the first control time at
  or after each multiple of 1/sample_rate, held in between.

Angles are lagged along the shorter way round (wrapped differences). The scenario's white
``[noise]`` (:class:`~auv_env.sim.disturbances.MeasurementNoise`, today's measurement noise) is added
after the sensors, with the same random draws as before. Sensor kinds are registered
(:func:`registry`, slots ``depth``, ``attitude``, ``velocity``, ``noise``); third parties add
theirs through the entry-point group ``auv_testbed.sensors`` (names ``<slot>.<kind>``).

In batches (the batch engine, the Gymnasium vector env) :mod:`auv_env.sim.sensors_batch` steps the
same sensors for N runs at once with this module's arithmetic, bit for bit; MuJoCo's sensor values
convert with :func:`truth_rows` there, :func:`mujoco_truth` here (the same operations).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from auv_env.core import frames
from auv_env.core import registry as registry_lib
from auv_env.core.contracts import Measurement
from auv_env.core.settings import Settings, setting
from auv_env.sim.disturbances import NOISE_CHANNELS, MeasurementNoise

#: the measurement channels each slot fills (together: every field of Measurement but t)
SLOTS: dict[str, tuple[str, ...]] = {
    "depth": NOISE_CHANNELS[0:2],
    "attitude": NOISE_CHANNELS[2:5] + NOISE_CHANNELS[8:11],
    "velocity": NOISE_CHANNELS[5:8],
}
#: the angle channels (lagged along wrapped differences)
ANGLES = frozenset(NOISE_CHANNELS[2:5])
#: the spawn-key head of the sensors' generators (0: noise, 1: disturbances; core.seeding.seed_rngs)
SPAWN_KEY = 2
_EPS = 1e-9


def _tau() -> Any:
    return setting(0.0, unit="s", doc="first-order lag time constant (0: none)", low=0.0, high=1000.0)


def _rate() -> Any:
    return setting(
        math.inf,
        unit="Hz",
        doc="sample rate; the reading is held between samples (inf: every control period)",
        low=0.0,
        high=math.inf,
        low_open=True,
    )


def _noise(unit: str, what: str, n: int = 1) -> Any:
    kw: dict[str, Any] = {"unit": unit, "doc": f"standard deviation of the white noise on {what}", "low": 0.0}
    if n == 1:
        return setting(0.0, high=math.inf, high_open=True, **kw)
    return setting((0.0,) * n, type=f"float[{n}]", **kw)


def _bias(unit: str, what: str, n: int = 1) -> Any:
    if n == 1:
        return setting(0.0, unit=unit, doc=f"constant bias of {what}")
    return setting((0.0,) * n, type=f"float[{n}]", unit=unit, doc=f"constant bias of {what}")


@dataclasses.dataclass(frozen=True)
class SensorKind(Settings):
    """Base of a registered sensor: its settings and how it reads the truth.

    Subclasses set :attr:`kind`, :attr:`slot` and :attr:`scenario_doc`, have ``tau`` and
    ``sample_rate`` settings, and give :meth:`noise_std` and :meth:`bias_vector`; :meth:`read`
    (the true values: MuJoCo's sensors, else the true state) may be overridden (e.g. to quantize).
    """

    #: scenario name (``sensors.<slot>.kind``)
    kind: ClassVar[str] = ""
    #: the slot it fills (a key of :data:`SLOTS`)
    slot: ClassVar[str] = ""
    #: what it is, one sentence for the scenario docs
    scenario_doc: ClassVar[str] = ""

    def noise_std(self) -> np.ndarray:
        """Standard deviations of the white noise, in the slot's channel order."""
        raise NotImplementedError

    def bias_vector(self) -> np.ndarray:
        """The constant biases, in the slot's channel order."""
        raise NotImplementedError

    def read(self, meas: Measurement, mujoco: Mapping[str, float] | None) -> np.ndarray:
        """The true values of the slot's channels: from MuJoCo's sensors where the plant has them.

        Args:
            meas: the true-state measurement (used for plants without MuJoCo sensors).
            mujoco: every channel as MuJoCo's sensors give it (:func:`mujoco_truth`), or None.
        """
        if mujoco is not None:
            return np.array([mujoco[c] for c in SLOTS[self.slot]])
        return np.array([getattr(meas, c) for c in SLOTS[self.slot]])


#: the MJCF sensors the built-in sensors read (models/remus100/remus100.xml)
MUJOCO_SENSORS = ("pressure_pos", "imu_quat", "imu_gyro", "dvl_velocity")


def sensor_span(model: Any, name: str) -> slice | None:
    """Where the MuJoCo sensor ``name`` sits in ``sensordata``, or None if the model has none."""
    if not hasattr(model, "sensor_adr"):
        return None
    import mujoco

    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)
    if i < 0:
        return None
    adr, dim = int(model.sensor_adr[i]), int(model.sensor_dim[i])
    return slice(adr, adr + dim)


def _sensor(plant: Any, name: str) -> np.ndarray | None:
    """The live ``sensordata`` slice of the MuJoCo sensor ``name``, or None if the plant has none."""
    model, data = getattr(plant, "model", None), getattr(plant, "data", None)
    span = sensor_span(model, name) if model is not None and data is not None else None
    return None if span is None else data.sensordata[span]


def mujoco_sensors(plant: Any) -> dict[str, np.ndarray] | None:
    """The live ``sensordata`` slices of :data:`MUJOCO_SENSORS` (None if the plant lacks one)."""
    got = {n: _sensor(plant, n) for n in MUJOCO_SENSORS}
    return None if any(v is None for v in got.values()) else got  # type: ignore[return-value]


def mujoco_truth(plant: Any, sensors: Mapping[str, np.ndarray] | None = None) -> dict[str, float] | None:
    """Every measurement channel from the MJCF's sensors (None if the plant has not all of them).

    Args:
        plant: the plant (its public ``model`` and ``data``).
        sensors: the slices of :func:`mujoco_sensors`, if already found.

    depth from ``pressure_pos`` (MuJoCo z up -> NED depth); phi, theta, psi from ``imu_quat``;
    p, q, r from ``imu_gyro`` and u, v, w from ``dvl_velocity`` (body axes are SNAME already);
    depth_rate the NED vertical velocity of the sensors' site, R(imu_quat) (u, v, w). The
    arithmetic is :func:`truth_rows`' (the batch's), bit for bit.
    """
    got = sensors if sensors is not None else mujoco_sensors(plant)
    if got is None:
        return None
    pos, quat = got["pressure_pos"].tolist(), got["imu_quat"].tolist()
    gyro, vel = got["imu_gyro"].tolist(), got["dvl_velocity"].tolist()
    fns = (math.sqrt, math.atan2, frames._asin_clipped, math.sin, math.cos)
    values = _truth(pos[2], *quat, *vel, *gyro, *fns)
    return dict(zip(NOISE_CHANNELS, values))


def truth_rows(raw: np.ndarray) -> np.ndarray:
    """:func:`mujoco_truth` for N runs at once, bit for bit, (N, 11) in ``NOISE_CHANNELS`` order.

    Args:
        raw: per run the values of :data:`MUJOCO_SENSORS` one after the other (pressure_pos 3,
            imu_quat 4, imu_gyro 3, dvl_velocity 3), (N, 13).

    The same arithmetic in the same order on arrays; the angles and their sines through the
    scalar ``math`` functions (numpy's may differ in the last bit).
    """
    raw = np.asarray(raw, dtype=float)
    cols = raw.T
    libm = frames._libm
    values = _truth(
        cols[2], *cols[3:7], *cols[10:13], *cols[7:10],
        np.sqrt,
        lambda a, b: libm(math.atan2, a, b),
        lambda a: libm(frames._asin_clipped, a),
        lambda a: libm(math.sin, a),
        lambda a: libm(math.cos, a),
    )  # fmt: skip
    out = np.empty((len(raw), len(NOISE_CHANNELS)))
    for j, v in enumerate(values):
        out[:, j] = v
    return out


def _truth(z, qw, qx, qy, qz, u, v, w, p, q, r, sqrt, atan2, asin_clipped, sin, cos):  # noqa: ANN001, ANN202
    """The channels from MuJoCo's sensor values, on floats or arrays alike (the functions given).

    ``z``: the site's MuJoCo height [m]; ``qw .. qz``: its MuJoCo world quaternion; ``u, v, w``: the
    DVL's body velocity [m/s]; ``p, q, r``: the gyro's body rates [rad/s].
    """
    # NED quaternion = (0 1 0 0) * q_mj (frames.quat_mj_to_ned; the sign does not change the angles)
    nw, nx, ny, nz = -qx, qw, -qz, qy
    norm = sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
    phi, theta, psi = frames.euler_zyx(nw / norm, nx / norm, ny / norm, nz / norm, atan2, asin_clipped)
    sf, cf, st, ct = sin(phi), cos(phi), sin(theta), cos(theta)
    # depth_rate: the last row of R(phi, theta, psi) (frames.rotation_from_euler) times (u, v, w)
    depth_rate = -st * u + (ct * sf) * v + (ct * cf) * w
    return (-z, depth_rate, phi, theta, psi, u, v, w, p, q, r)


@dataclasses.dataclass(frozen=True)
class PressureSensor(SensorKind):
    """A pressure (depth) sensor."""

    kind = "pressure"
    slot = "depth"
    scenario_doc = "a pressure sensor: depth and its rate, with noise, bias, lag and a sample rate"

    depth_noise: float = _noise("m", "depth")
    depth_bias: float = _bias("m", "depth")
    depth_rate_noise: float = _noise("m/s", "depth_rate")
    depth_rate_bias: float = _bias("m/s", "depth_rate")
    tau: float = _tau()
    sample_rate: float = _rate()

    def noise_std(self) -> np.ndarray:
        """(depth [m], depth_rate [m/s])."""
        return np.array([self.depth_noise, self.depth_rate_noise])

    def bias_vector(self) -> np.ndarray:
        """(depth [m], depth_rate [m/s])."""
        return np.array([self.depth_bias, self.depth_rate_bias])


@dataclasses.dataclass(frozen=True)
class Imu(SensorKind):
    """An inertial measurement unit: attitude and body rates."""

    kind = "imu"
    slot = "attitude"
    scenario_doc = "an IMU: roll, pitch, yaw and body rates p, q, r, with noise, bias, lag and a sample rate"

    attitude_noise: tuple[float, float, float] = _noise("rad", "phi, theta, psi", 3)
    attitude_bias: tuple[float, float, float] = _bias("rad", "phi, theta, psi", 3)
    rate_noise: tuple[float, float, float] = _noise("rad/s", "p, q, r", 3)
    rate_bias: tuple[float, float, float] = _bias("rad/s", "p, q, r", 3)
    tau: float = _tau()
    sample_rate: float = _rate()

    def noise_std(self) -> np.ndarray:
        """(phi, theta, psi [rad], p, q, r [rad/s])."""
        return np.array([*self.attitude_noise, *self.rate_noise])

    def bias_vector(self) -> np.ndarray:
        """(phi, theta, psi [rad], p, q, r [rad/s])."""
        return np.array([*self.attitude_bias, *self.rate_bias])


@dataclasses.dataclass(frozen=True)
class Dvl(SensorKind):
    """A Doppler velocity log: body-axis velocities."""

    kind = "dvl"
    slot = "velocity"
    scenario_doc = "a DVL: body velocities u, v, w, with noise, bias, lag and a sample rate"

    noise: tuple[float, float, float] = _noise("m/s", "u, v, w", 3)
    bias: tuple[float, float, float] = _bias("m/s", "u, v, w", 3)
    tau: float = _tau()
    sample_rate: float = _rate()

    def noise_std(self) -> np.ndarray:
        """(u, v, w) [m/s]."""
        return np.array(self.noise, dtype=float)

    def bias_vector(self) -> np.ndarray:
        """(u, v, w) [m/s]."""
        return np.array(self.bias, dtype=float)


#: the built-in sensors (and the white measurement noise, slot ``noise``)
BUILTINS: tuple[type, ...] = (PressureSensor, Imu, Dvl, MeasurementNoise)


def registry(entry_points: bool = True) -> Any:
    """The sensors by ``<slot>.<kind>``: built-ins and the entry points of ``auv_testbed.sensors``."""
    return registry_lib.build("sensor", BUILTINS, None, slotted=True, entry_points=entry_points)


class SensorState:
    """One sensor during a run: its lag, sample-and-hold and noise.

    Args:
        sensor: the sensor's settings.
        rng: its noise generator.
    """

    def __init__(self, sensor: SensorKind, rng: np.random.Generator):
        self.sensor = sensor
        self.rng = rng
        self.channels = SLOTS[sensor.slot]
        self.index = [NOISE_CHANNELS.index(c) for c in self.channels]
        self.angles = np.array([c in ANGLES for c in self.channels])
        self.std = sensor.noise_std()
        self.bias = sensor.bias_vector()
        self.noisy = bool(np.any(self.std != 0))
        self.biased = bool(np.any(self.bias != 0))
        self.tau = float(getattr(sensor, "tau", 0.0))
        self.rate = float(getattr(sensor, "sample_rate", math.inf))
        self._y: np.ndarray | None = None  # lag state
        self._t = 0.0  # time of the last sample [s]
        self._held: np.ndarray | None = None
        self._next = -math.inf  # time of the next sample [s]

    def due(self, t: float) -> bool:
        """Whether a new sample is taken at ``t`` [s]."""
        return self._held is None or t >= self._next - _EPS

    def sample(self, t: float, x: np.ndarray | None) -> np.ndarray:
        """The reading at ``t`` [s] of true values ``x`` (a new sample when due, else the held one).

        ``x`` may be None when no sample is due (:meth:`due`), sparing the read.
        """
        if not self.due(t):
            assert self._held is not None
            return self._held
        assert x is not None, "a sample is due: pass the true values"
        if self._y is None or self.tau == 0.0:
            y = x
        else:
            d = self._y - x
            d = np.where(self.angles, (d + math.pi) % (2.0 * math.pi) - math.pi, d)
            y = x + math.exp(-(t - self._t) / self.tau) * d
        self._y, self._t = y, t
        out = y
        if self.biased:
            out = out + self.bias
        if self.noisy:
            out = out + self.std * self.rng.standard_normal(len(self.std))
        self._held = out
        if math.isfinite(self.rate):
            self._next = (math.floor(t * self.rate + _EPS) + 1) / self.rate
        return out


class Sensing:
    """What the controller measures: the sensors' readings of the plant, then the white noise.

    Args:
        sensors: slot -> sensor settings (a missing slot or None: ideal, the true state).
        noise: the white measurement noise of ``[noise]`` (None: none).
    """

    def __init__(
        self, sensors: Mapping[str, SensorKind | None] | None = None, noise: MeasurementNoise | None = None
    ):
        self.sensors = {s: v for s, v in (sensors or {}).items() if v is not None}
        for slot, sensor in self.sensors.items():
            if slot not in SLOTS or sensor.slot != slot:
                raise ValueError(f"sensor {sensor.kind!r} (slot {sensor.slot!r}) cannot fill slot {slot!r}")
        self.noise = noise
        self._states: list[SensorState] = []
        self._noise_rng: np.random.Generator | None = None
        self._plant: Any = None  # the plant whose MuJoCo sensors were looked up
        self._mj: dict[str, np.ndarray] | None = None

    @property
    def ideal(self) -> bool:
        """Every slot ideal and no noise: the measurement is the true state."""
        return not self.sensors and self.noise is None

    def reset(self, noise_rng: np.random.Generator | None, seed: int = 0) -> None:
        """Restarts the sensors for a run of ``seed`` (the noise draws from ``noise_rng``)."""
        self._noise_rng = noise_rng
        slots = list(SLOTS)
        self._states = [
            SensorState(
                sensor,
                np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(SPAWN_KEY, slots.index(slot)))),
            )
            for slot, sensor in self.sensors.items()
        ]

    def measure(self, plant: Any, truth: Measurement) -> Measurement:
        """The controller's measurement of the plant whose true-state measurement is ``truth``."""
        if self.ideal:
            return truth
        if self._states:
            if plant is not self._plant:
                self._plant, self._mj = plant, mujoco_sensors(plant)
            due = [st.due(truth.t) for st in self._states]
            mj = mujoco_truth(plant, self._mj) if self._mj is not None and any(due) else None
            vals = list(truth.as_tuple()[1:])
            for st, is_due in zip(self._states, due):
                x = st.sensor.read(truth, mj) if is_due else None
                for i, v in zip(st.index, st.sample(truth.t, x)):
                    vals[i] = float(v)
            meas = Measurement(truth.t, *vals)
        else:
            meas = truth
        if self.noise is not None:
            assert self._noise_rng is not None, "reset() first"
            v = np.array(meas.as_tuple()[1:]) + self.noise.sample(self._noise_rng)
            meas = Measurement(meas.t, *(float(x) for x in v))
        return meas


def make(tables: Mapping[str, Any], noise: Mapping[str, Any] | None = None, registry_: Any = None) -> Sensing:
    """The sensing of resolved ``[sensors]`` and ``[noise]`` tables.

    Args:
        tables: slot -> resolved table (``kind`` and the sensor's settings); ``ideal``: true state.
        noise: the resolved ``[noise]`` table (kind ``none`` or a registered noise).
        registry_: the sensor registry (default: a fresh one).
    """
    sensors: dict[str, SensorKind] = {}
    for slot, table in tables.items():
        if table["kind"] == "ideal":
            continue
        cls = registry_lib.lookup(registry, f"{slot}.{table['kind']}", registry_)
        sensors[slot] = cls.from_params(**{k: v for k, v in table.items() if k != "kind"})
    white = None
    if noise is not None and noise["kind"] != "none":
        cls = registry_lib.lookup(registry, f"noise.{noise['kind']}", registry_)
        white = cls(**{k: v for k, v in noise.items() if k != "kind"})
    return Sensing(sensors, white)
