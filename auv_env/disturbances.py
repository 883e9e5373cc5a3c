"""Disturbances and measurement noise as composable pieces.

A disturbance source maps time to a :class:`~auv_env.contracts.Disturbance` (pitch moment D_out
[N m] and water current in NED [m/s]); sources add with ``+``. Stochastic pieces draw from a
generator handed to :meth:`DisturbanceSource.reset` by the runner (seeded from its ``seed``), or
from their own ``seed`` if one is given, so a run is reproducible bit for bit. Measurement noise
is a separate piece (:class:`MeasurementNoise`) that the runner adds to what the controller sees.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from auv_env.contracts import Disturbance

#: the measurement channels noise can act on (the fields of ``auv_env.contracts.Measurement`` but t)
NOISE_CHANNELS = ("depth", "depth_rate", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")


class DisturbanceSource(abc.ABC):
    """Something that produces a disturbance as a function of time."""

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

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Resets every part, each with its own generator spawned from ``rng``."""
        children = rng.spawn(len(self.parts)) if rng is not None else [None] * len(self.parts)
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

    depth: float = 0.0
    depth_rate: float = 0.0
    phi: float = 0.0
    theta: float = 0.0
    psi: float = 0.0
    u: float = 0.0
    v: float = 0.0
    w: float = 0.0
    p: float = 0.0
    q: float = 0.0
    r: float = 0.0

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
