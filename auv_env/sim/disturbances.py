"""Disturbances and measurement noise as composable pieces.

A disturbance source maps time to a :class:`~auv_env.core.contracts.Disturbance` (pitch moment D_out
[N m] and water current in NED [m/s]); sources add with ``+``. Stochastic pieces draw from a
generator handed to :meth:`DisturbanceSource.reset` by the runner (seeded from its ``seed``), or
from their own ``seed`` if one is given, so a run is reproducible bit for bit. Measurement noise
is a separate piece (:class:`MeasurementNoise`) that the sensor layer (:mod:`auv_env.sim.sensors`) adds
to what the controller sees.

A scenario builds its sources through the disturbance registry (:func:`registry`): one typed
settings class per kind and slot (``d_out``: the pitch moment; ``current``; ``waves``), each a
frozen dataclass of documented fields (:func:`auv_env.core.settings.setting`) with a ``build`` method;
the scenario schema's ``[disturbance.*]`` tables are derived from them. Third parties add kinds
through the entry-point group ``auv_testbed.disturbances`` (names ``<slot>.<kind>``).
"""

from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np

from auv_env.core import registry as registry_lib
from auv_env.core.contracts import Disturbance, Measurement
from auv_env.core.fields import format_value
from auv_env.core.settings import Settings, setting
from auv_env.core.vehicle import load_vehicle_params, vehicle_of
from auv_env.sim import waves

#: the measurement channels noise can act on (the fields of ``auv_env.core.contracts.Measurement`` but t)
NOISE_CHANNELS = Measurement.FIELDS[1:]


class DisturbanceSource(abc.ABC):
    """Something that produces a disturbance as a function of time."""

    #: whether :meth:`reset` takes numbers from the generator it is given (a source that does not,
    #: a deterministic one, lets the engines skip making and spawning generators for it); a source
    #: of a third party is taken to draw unless it says otherwise
    draws: bool = True

    def reset(self, rng: np.random.Generator | None = None) -> None:  # noqa: B027 (optional hook)
        """Restarts the source for a new run (stateless sources ignore this).

        Args:
            rng: generator for stochastic sources (ignored by a source that has its own seed).

        """

    @abc.abstractmethod
    def at(self, t: float) -> Disturbance:
        """The disturbance at time ``t`` [s]; stateful sources need non-decreasing t after reset."""

    def __add__(self, other: DisturbanceSource) -> DisturbanceSum:
        return DisturbanceSum((self, other))


@dataclasses.dataclass(frozen=True)
class DisturbanceSum(DisturbanceSource):
    """The sum of several sources (moments and currents add).

    Attributes:
        parts: the sources.

    """

    parts: tuple[DisturbanceSource, ...]

    @property
    def draws(self) -> bool:  # type: ignore[override]  (the parts' answer)
        """Whether a part draws from the generator."""
        return any(p.draws for p in self.parts)

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Resets every part, each with its own generator spawned from ``rng`` (if one draws)."""
        drawn = rng is not None and self.draws
        children = rng.spawn(len(self.parts)) if drawn else [None] * len(self.parts)
        for part, child in zip(self.parts, children):
            part.reset(child)

    def at(self, t: float) -> Disturbance:
        """The parts' disturbances at ``t`` [s], added (moments [N m], currents [m/s])."""
        d_out, cur = 0.0, [0.0, 0.0, 0.0]
        for part in self.parts:
            d = part.at(t)
            d_out += d.d_out
            cur = [a + b for a, b in zip(cur, d.current_ned)]
        return Disturbance(d_out=d_out, current_ned=(cur[0], cur[1], cur[2]))

    def __add__(self, other: DisturbanceSource) -> DisturbanceSum:
        return DisturbanceSum((*self.parts, other))


@dataclasses.dataclass(frozen=True)
class Harmonic:
    """One term A f(2 pi t / period + phase), f = sin or cos.

    Attributes:
        amplitude: amplitude [N m].
        period: period [s] (> 0).
        phase: phase [rad].
        kind: ``"sin"`` or ``"cos"``.

    """

    amplitude: float
    period: float
    phase: float = 0.0
    kind: str = "sin"

    def __post_init__(self) -> None:
        if not self.period > 0:
            raise ValueError(f"Harmonic period must be > 0 s, got {self.period!r}")
        if self.kind not in ("sin", "cos"):
            raise ValueError(f"Harmonic kind must be 'sin' or 'cos', got {self.kind!r}")

    def __call__(self, t: float) -> float:
        """The term's value at ``t`` [s] (in the unit of ``amplitude``, N m)."""
        x = 2.0 * math.pi * t / self.period + self.phase
        return self.amplitude * (math.sin(x) if self.kind == "sin" else math.cos(x))


#: the paper's D_out terms: 20 sin(pi t/10) + 10 sin(pi t/15) + 6 cos(pi t/20 + pi/2) [N m]
PAPER_TERMS = (Harmonic(20.0, 20.0), Harmonic(10.0, 30.0), Harmonic(6.0, 40.0, math.pi / 2, "cos"))


@dataclasses.dataclass(frozen=True)
class PitchMoment(DisturbanceSource):
    """A sum of harmonics acting as the pitch moment D_out [N m] inside a time window.

    Attributes:
        terms: the harmonics (time is absolute, not counted from ``t_start``).
        t_start: window start [s] (inclusive).
        t_end: window end [s] (exclusive).
        scale: factor on every amplitude.

    """

    draws: ClassVar[bool] = False  # deterministic
    terms: tuple[Harmonic, ...] = PAPER_TERMS
    t_start: float = 20.0
    t_end: float = 40.0
    scale: float = 1.0

    def at(self, t: float) -> Disturbance:
        """D_out = scale * sum of the harmonics at ``t`` [s] inside [t_start, t_end), else 0 [N m]."""
        if not self.t_start <= t < self.t_end:
            return Disturbance()
        return Disturbance(d_out=self.scale * sum(h(t) for h in self.terms))


def paper_disturbance() -> PitchMoment:
    """The paper's D_out = 20 sin(pi t/10) + 10 sin(pi t/15) + 6 cos(pi t/20 + pi/2), 20 <= t < 40 s."""
    return PitchMoment()


@dataclasses.dataclass(frozen=True)
class ConstantMoment(DisturbanceSource):
    """A constant pitch moment D_out [N m] inside a time window.

    Attributes:
        d_out: moment [N m].
        t_start: window start [s] (inclusive).
        t_end: window end [s] (exclusive).

    """

    draws: ClassVar[bool] = False  # deterministic
    d_out: float
    t_start: float = 0.0
    t_end: float = math.inf

    def at(self, t: float) -> Disturbance:
        """``d_out`` [N m] at ``t`` [s] inside [t_start, t_end), else no disturbance."""
        return Disturbance(d_out=float(self.d_out)) if self.t_start <= t < self.t_end else Disturbance()


@dataclasses.dataclass(frozen=True)
class ConstantCurrent(DisturbanceSource):
    """A uniform, steady water current.

    Attributes:
        ned: current velocity (north, east, down) [m/s].

    """

    draws: ClassVar[bool] = False  # deterministic
    ned: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def at(self, t: float) -> Disturbance:
        """The current ``ned`` [m/s] (no moment), whatever ``t`` [s]."""
        n, e, d = (float(v) for v in self.ned)
        return Disturbance(current_ned=(n, e, d))


class GaussMarkovCurrent(DisturbanceSource):
    """A first-order Gauss-Markov current per NED axis: c' = -(c - mean)/tau + white noise.

    Sampled exactly at the times ``at`` is called with (non-decreasing after ``reset``):
    c(t + h) = mean + exp(-h/tau) (c(t) - mean) + sigma sqrt(1 - exp(-2h/tau)) n, n ~ N(0, 1).
    The first value is drawn from the stationary distribution N(mean, sigma^2).

    Args:
        mean: mean current (north, east, down) [m/s].
        sigma: stationary standard deviation per axis [m/s] (>= 0).
        tau: correlation time [s] (> 0).
        seed: own seed; None draws from the generator the runner passes to ``reset``.

    """

    def __init__(
        self,
        mean: Sequence[float] = (0.0, 0.0, 0.0),
        sigma: Sequence[float] = (0.05, 0.05, 0.0),
        tau: float = 60.0,
        seed: int | None = None,
    ):
        self.mean = np.array(mean, dtype=float)
        self.sigma = np.array(sigma, dtype=float)
        if self.mean.shape != (3,) or self.sigma.shape != (3,):
            raise ValueError("GaussMarkovCurrent mean and sigma need 3 values (north, east, down)")
        if np.any(self.sigma < 0):
            raise ValueError(f"GaussMarkovCurrent sigma must be >= 0 m/s, got {tuple(self.sigma)}")
        if not tau > 0:
            raise ValueError(f"GaussMarkovCurrent tau must be > 0 s, got {tau!r}")
        self.tau = float(tau)
        self.seed = seed
        self.reset()

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Restarts the process (own ``seed``, else ``rng``) and draws its first value."""
        self._rng = np.random.default_rng(self.seed) if (self.seed is not None or rng is None) else rng
        self._t: float | None = None
        self._c = self.mean + self.sigma * self._rng.standard_normal(3)

    def at(self, t: float) -> Disturbance:
        """The current [m/s] at ``t`` [s] (non-decreasing since ``reset``), no moment."""
        if self._t is None:
            self._t = t
        elif t < self._t:
            raise ValueError(
                f"GaussMarkovCurrent sampled backwards in time ({t} s after {self._t} s); reset first"
            )
        elif t > self._t:
            a = math.exp(-(t - self._t) / self.tau)
            self._c = (
                self.mean
                + a * (self._c - self.mean)
                + self.sigma * math.sqrt(1 - a * a) * self._rng.standard_normal(3)
            )
            self._t = t
        n, e, d = (float(v) for v in self._c)
        return Disturbance(current_ned=(n, e, d))


def _std(channel: str, unit: str) -> Any:
    return setting(
        0.0, unit=unit, doc=f"standard deviation of {channel}", low=0.0, high=math.inf, high_open=True
    )


@dataclasses.dataclass(frozen=True)
class MeasurementNoise:
    """White Gaussian noise added to the measurement, one standard deviation per channel.

    Attributes:
        depth: [m].
        depth_rate: [m/s].
        phi: [rad].
        theta: [rad].
        psi: [rad].
        u: [m/s].
        v: [m/s].
        w: [m/s].
        p: [rad/s].
        q: [rad/s].
        r: [rad/s].

    """

    #: scenario name (``noise.kind``) and place in the sensor registry
    kind: ClassVar[str] = "gaussian"
    slot: ClassVar[str] = "noise"
    scenario_doc: ClassVar[str] = "white Gaussian noise, one standard deviation per measured quantity"

    depth: float = _std("depth", "m")
    depth_rate: float = _std("depth_rate", "m/s")
    phi: float = _std("phi", "rad")
    theta: float = _std("theta", "rad")
    psi: float = _std("psi", "rad")
    u: float = _std("u", "m/s")
    v: float = _std("v", "m/s")
    w: float = _std("w", "m/s")
    p: float = _std("p", "rad/s")
    q: float = _std("q", "rad/s")
    r: float = _std("r", "rad/s")

    def __post_init__(self) -> None:
        for name in NOISE_CHANNELS:
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(
                    f"MeasurementNoise.{name} = {v!r}: a standard deviation must be finite and >= 0"
                )

    def std(self) -> np.ndarray:
        """Standard deviations in :data:`NOISE_CHANNELS` order."""
        return np.array([getattr(self, n) for n in NOISE_CHANNELS])

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """One noise vector in :data:`NOISE_CHANNELS` order."""
        return self.std() * rng.standard_normal(len(NOISE_CHANNELS))


# ------------------------------------------------------------------------------------------
# the registered kinds: typed settings that build a source (or a wave field)

#: the paper's D_out as sines: 20 sin(pi t/10) + 10 sin(pi t/15) + 6 cos(pi t/20 + pi/2)
#: = sum a_i sin(2 pi t / T_i + phi_i) with cos(x + pi/2) = sin(x + pi)
PAPER_HARMONICS = {
    "amplitudes": (20.0, 10.0, 6.0),
    "periods": (20.0, 30.0, 40.0),
    "phases": (0.0, 0.0, math.pi),
}


@dataclasses.dataclass(frozen=True)
class DisturbanceKind(Settings):
    """Base of a registered disturbance kind: its settings, and how they build the source."""

    #: scenario name (``disturbance.<slot>.kind``)
    kind: ClassVar[str] = ""
    #: which table of ``[disturbance]`` it belongs to: ``d_out``, ``current`` or ``waves``
    slot: ClassVar[str] = ""
    #: what the kind is, one sentence for the scenario docs
    scenario_doc: ClassVar[str] = ""

    def build(self) -> Any:
        """The source (:class:`DisturbanceSource`; for ``waves``, an ``auv_env.sim.waves.WaveField``)."""
        raise NotImplementedError

    @classmethod
    def scenario_problems(cls, table: Mapping[str, Any], path: str) -> list[tuple[str, str]]:
        """Checks among several settings of a resolved table: (key path, message) per problem."""
        return []


def _t_start() -> Any:
    return setting(20.0, unit="s", doc="the moment acts from this time on (inclusive)", low=0.0)


def _t_end() -> Any:
    return setting(
        40.0, unit="s", doc="until this time (exclusive; inf: never stops)", low=0.0, high=math.inf
    )


@dataclasses.dataclass(frozen=True)
class _Windowed(DisturbanceKind):
    """A pitch moment acting in [t_start, t_end)."""

    @classmethod
    def scenario_problems(cls, table: Mapping[str, Any], path: str) -> list[tuple[str, str]]:
        """``t_end`` must not be before ``t_start``."""
        t0, t1 = table.get("t_start"), table.get("t_end")
        if isinstance(t0, float) and isinstance(t1, float) and t1 < t0:
            return [
                (
                    f"{path}.t_end",
                    f"{path}.t_end = {format_value(t1)}: must be >= {path}.t_start = {format_value(t0)} s",
                )
            ]
        return []


@dataclasses.dataclass(frozen=True)
class PaperMomentKind(_Windowed):
    """The paper's D_out, scaled, in a time window."""

    kind = "paper"
    slot = "d_out"
    scenario_doc = (
        "the paper's D_out = 20 sin(pi t/10) + 10 sin(pi t/15) + 6 cos(pi t/20 + pi/2) [N m], times `scale`"
    )

    scale: float = setting(1.0, doc="factor on the paper's amplitudes")
    t_start: float = _t_start()
    t_end: float = _t_end()

    def build(self) -> PitchMoment:
        """:class:`PitchMoment` of :data:`PAPER_TERMS`."""
        return PitchMoment(PAPER_TERMS, t_start=self.t_start, t_end=self.t_end, scale=self.scale)


@dataclasses.dataclass(frozen=True)
class HarmonicMomentKind(_Windowed):
    """A sum of sines as D_out, in a time window."""

    kind = "harmonics"
    slot = "d_out"
    scenario_doc = (
        "sum of amplitudes[i] sin(2 pi t / periods[i] + phases[i]) times `scale` (defaults: the paper's "
        "three terms)"
    )

    amplitudes: tuple[float, ...] = setting(
        PAPER_HARMONICS["amplitudes"], type="float[]", unit="N m", doc="amplitudes", min_len=1
    )
    periods: tuple[float, ...] = setting(
        PAPER_HARMONICS["periods"],
        type="float[]",
        unit="s",
        doc="periods",
        low=0.0,
        high=math.inf,
        low_open=True,
        high_open=True,
        min_len=1,
    )
    phases: tuple[float, ...] = setting(
        PAPER_HARMONICS["phases"], type="float[]", unit="rad", doc="phases", min_len=1
    )
    scale: float = setting(1.0, doc="factor on every amplitude")
    t_start: float = _t_start()
    t_end: float = _t_end()

    def build(self) -> PitchMoment:
        """:class:`PitchMoment` of the sines."""
        terms = tuple(
            Harmonic(a, p, ph, "sin") for a, p, ph in zip(self.amplitudes, self.periods, self.phases)
        )
        return PitchMoment(terms, t_start=self.t_start, t_end=self.t_end, scale=self.scale)

    @classmethod
    def scenario_problems(cls, table: Mapping[str, Any], path: str) -> list[tuple[str, str]]:
        """The three lists have one entry per term; the window is ordered."""
        lens = {
            k: len(table[k]) for k in ("amplitudes", "periods", "phases") if isinstance(table.get(k), list)
        }
        out = []
        if len(set(lens.values())) > 1:
            out.append(
                (
                    path,
                    f"{path}: amplitudes, periods and phases must have the same length, got "
                    + ", ".join(f"{k}: {n}" for k, n in lens.items()),
                )
            )
        return out + super().scenario_problems(table, path)


@dataclasses.dataclass(frozen=True)
class ConstantMomentKind(_Windowed):
    """A constant D_out in a time window."""

    kind = "constant"
    slot = "d_out"
    scenario_doc = "a constant moment"

    d_out: float = setting(unit="N m", doc="the moment")
    t_start: float = _t_start()
    t_end: float = _t_end()

    def build(self) -> ConstantMoment:
        """:class:`ConstantMoment`."""
        return ConstantMoment(self.d_out, t_start=self.t_start, t_end=self.t_end)


@dataclasses.dataclass(frozen=True)
class ConstantCurrentKind(DisturbanceKind):
    """A uniform, steady current."""

    kind = "constant"
    slot = "current"
    scenario_doc = "a uniform, steady current"

    ned: tuple[float, float, float] = setting(
        (0.0, 0.0, 0.0), type="float[3]", unit="m/s", doc="current velocity (north, east, down)"
    )

    def build(self) -> ConstantCurrent:
        """:class:`ConstantCurrent`."""
        return ConstantCurrent(tuple(self.ned))


@dataclasses.dataclass(frozen=True)
class GaussMarkovCurrentKind(DisturbanceKind):
    """A Gauss-Markov current drawn from the run's seed."""

    kind = "gauss_markov"
    slot = "current"
    scenario_doc = "first-order Gauss-Markov process per NED axis around `mean`, drawn from the run's seed"

    mean: tuple[float, float, float] = setting(
        (0.0, 0.0, 0.0), type="float[3]", unit="m/s", doc="mean current (north, east, down)"
    )
    sigma: tuple[float, float, float] = setting(
        (0.05, 0.05, 0.0), type="float[3]", unit="m/s", doc="stationary standard deviation per axis", low=0.0
    )
    tau: float = setting(
        60.0, unit="s", doc="correlation time", low=0.0, high=math.inf, low_open=True, high_open=True
    )

    def build(self) -> GaussMarkovCurrent:
        """:class:`GaussMarkovCurrent` (drawing from the runner's generator)."""
        return GaussMarkovCurrent(mean=list(self.mean), sigma=list(self.sigma), tau=self.tau)


def _direction() -> Any:
    return setting(0.0, unit="rad", doc="direction the waves travel toward (from north)")


def _gravity(g: float | None) -> float:
    """``g`` [m/s^2] as given (the scenario's vehicle's), else the default vehicle's model file's."""
    if g is not None:
        return float(g)

    return load_vehicle_params().coef["g"]


@dataclasses.dataclass(frozen=True)
class RegularWavesKind(DisturbanceKind):
    """One Airy wave."""

    kind = "regular"
    slot = "waves"
    scenario_doc = "one Airy wave of crest-to-trough `height` and `period`"

    height: float = setting(unit="m", doc="wave height (crest to trough)", low=0.0, high=30.0)
    period: float = setting(unit="s", doc="wave period", low=0.5, high=30.0)
    direction: float = _direction()
    phase: float = setting(0.0, unit="rad", doc="phase at t = 0 and the origin (crest there for 0)")

    def build(self, g: float | None = None) -> Any:
        """The wave field (:func:`~auv_env.sim.waves.regular`; ``g`` the vehicle's, None: the default's)."""
        return waves.regular(self.height, self.period, self.direction, self.phase, g=_gravity(g))


@dataclasses.dataclass(frozen=True)
class IrregularWavesKind(DisturbanceKind):
    """A seeded irregular sea."""

    kind = "irregular"
    slot = "waves"
    scenario_doc = (
        "long-crested irregular sea: `components` waves of a JONSWAP or Pierson-Moskowitz spectrum "
        "over 0.5-3 times the peak frequency, each with its frequency bin's energy (every seed's H_s "
        "the spectrum's over that band: JONSWAP 0.9962 `height`), random phases and frequencies "
        "inside the bins drawn from `seed`"
    )

    height: float = setting(unit="m", doc="significant wave height H_s", low=0.0, high=30.0)
    period: float = setting(unit="s", doc="peak period T_p", low=0.5, high=30.0)
    spectrum: str = setting(
        "jonswap",
        doc="wave spectrum (DNV-RP-C205 sec. 3.5.5)",
        choices=("jonswap", "pierson_moskowitz"),
    )
    gamma: float = setting(3.3, doc="JONSWAP peak enhancement factor", low=1.0, high=7.0)
    components: int = setting(32, doc="number of wave components", low=1, high=512)
    direction: float = _direction()
    seed: int = setting(0, doc="seed of the components' phases and frequencies", low=0)

    def build(self, g: float | None = None) -> Any:
        """The wave field (:func:`~auv_env.sim.waves.irregular`; ``g`` the vehicle's, None: the default's)."""
        return waves.irregular(
            self.height,
            self.period,
            spectrum=self.spectrum,
            components=self.components,
            direction=self.direction,
            seed=self.seed,
            gamma=self.gamma,
            g=_gravity(g),
        )


#: the built-in kinds, in the order the scenario docs list them
BUILTINS: tuple[type[DisturbanceKind], ...] = (
    PaperMomentKind,
    HarmonicMomentKind,
    ConstantMomentKind,
    ConstantCurrentKind,
    GaussMarkovCurrentKind,
    RegularWavesKind,
    IrregularWavesKind,
)


def registry(entry_points: bool = True) -> Any:
    """The disturbance kinds by ``<slot>.<kind>``: built-ins and ``auv_testbed.disturbances`` entry points."""
    return registry_lib.build(
        "disturbance", BUILTINS, DisturbanceKind, slotted=True, entry_points=entry_points
    )


def make(slot: str, table: Mapping[str, Any], registry_: Any = None, g: float | None = None) -> Any:
    """What a resolved ``disturbance.<slot>`` table builds (None for kind ``none``).

    Args:
        slot: the table's slot (``d_out``, ``current``, ``waves``).
        table: the resolved table.
        registry_: the registry to look the kind up in (default: the built-ins, then entry points).
        g: the scenario vehicle's gravity [m/s^2], given to a kind whose ``build`` takes ``g`` (the
            wave kinds: their dispersion relation); None: the default vehicle's.
    """
    kind = table["kind"]
    if kind == "none":
        return None
    import inspect

    cls = registry_lib.lookup(registry, f"{slot}.{kind}", registry_)
    part = cls.from_params(**{k: v for k, v in table.items() if k != "kind"})
    if g is not None and "g" in inspect.signature(part.build).parameters:
        return part.build(g=g)
    return part.build()


def make_waves(settings: Mapping[str, Any]) -> Any:
    """The wave field of ``disturbance.waves`` (None for kind ``none``), with the vehicle's g.

    Over the scenario's floor (``environment.floor_depth``): the finite-depth dispersion relation
    and profiles (:meth:`~auv_env.sim.waves.WaveField.at_depth`); deep water without one.
    """
    w = settings["disturbance"].get("waves", {"kind": "none"})
    if w["kind"] == "none":
        return None
    field = make("waves", w, g=vehicle_of(settings).coef["g"])
    floor = settings.get("environment", {}).get("floor_depth")
    floor = math.inf if floor is None else float(floor)
    return field.at_depth(floor if math.isfinite(floor) else None)
