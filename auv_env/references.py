"""Reference signals (depth [m], heading [rad], speed [m/s]) as functions of time.

Every signal gives its value and first three time derivatives at t (model-based controllers such
as ``atsmc_ndo`` need z_d', z_d'' and z_d'''). Signals are immutable and hold no state, so one
object can serve any number of runs.
"""

from __future__ import annotations

import abc
import bisect
import dataclasses
import math
from collections.abc import Sequence


@dataclasses.dataclass(frozen=True)
class RefValue:
    """A reference and its derivatives at one time.

    Attributes:
        value: the reference (units of the signal).
        d1: first time derivative [unit/s].
        d2: second time derivative [unit/s^2].
        d3: third time derivative [unit/s^3].

    """

    value: float
    d1: float = 0.0
    d2: float = 0.0
    d3: float = 0.0


class Signal(abc.ABC):
    """A reference signal of time."""

    @abc.abstractmethod
    def at(self, t: float) -> RefValue:
        """Value and derivatives at time ``t`` [s]."""

    def __call__(self, t: float) -> float:
        """The value at time ``t`` [s]."""
        return self.at(t).value


@dataclasses.dataclass(frozen=True)
class Constant(Signal):
    """A constant reference.

    Attributes:
        value: the reference (units of the signal).

    """

    value: float

    def at(self, t: float) -> RefValue:
        """``value`` at any ``t`` [s], derivatives zero."""
        return RefValue(float(self.value))


@dataclasses.dataclass(frozen=True)
class Step(Signal):
    """A step from ``before`` to ``after`` at ``t_step``.

    The derivatives are zero everywhere (the impulse at ``t_step`` is not represented).

    Attributes:
        before: value for t < t_step.
        after: value for t >= t_step.
        t_step: step time [s].

    """

    before: float
    after: float
    t_step: float = 0.0

    def at(self, t: float) -> RefValue:
        """``before`` for ``t`` < ``t_step`` [s], ``after`` from then on; derivatives zero."""
        return RefValue(float(self.after if t >= self.t_step else self.before))


@dataclasses.dataclass(frozen=True)
class Ramp(Signal):
    """``start`` until ``t_start``, then changing at ``rate`` until ``t_end``, then constant.

    Attributes:
        start: initial value.
        rate: slope [unit/s].
        t_start: ramp start [s].
        t_end: ramp end [s] (inf: never ends).

    """

    start: float
    rate: float
    t_start: float = 0.0
    t_end: float = math.inf

    def __post_init__(self) -> None:
        if not self.t_end > self.t_start:
            raise ValueError(f"Ramp t_end ({self.t_end!r} s) must be after t_start ({self.t_start!r} s)")

    def at(self, t: float) -> RefValue:
        """The ramp's value at ``t`` [s], with slope ``rate`` [unit/s] while it ramps."""
        if t < self.t_start:
            return RefValue(float(self.start))
        if t >= self.t_end:
            return RefValue(float(self.start + self.rate * (self.t_end - self.t_start)))
        return RefValue(float(self.start + self.rate * (t - self.t_start)), float(self.rate))


@dataclasses.dataclass(frozen=True)
class Sine(Signal):
    """offset + amplitude sin(2 pi t / period + phase).

    Attributes:
        offset: mean value.
        amplitude: amplitude.
        period: period [s] (> 0).
        phase: phase [rad].

    """

    offset: float
    amplitude: float
    period: float
    phase: float = 0.0

    def __post_init__(self) -> None:
        if not self.period > 0:
            raise ValueError(f"Sine period must be > 0 s, got {self.period!r}")

    def at(self, t: float) -> RefValue:
        """The sine's value and its first three derivatives at ``t`` [s]."""
        w = 2.0 * math.pi / self.period
        s, c = math.sin(w * t + self.phase), math.cos(w * t + self.phase)
        a = self.amplitude
        return RefValue(self.offset + a * s, a * w * c, -a * w * w * s, -a * w**3 * c)


@dataclasses.dataclass(frozen=True)
class Waypoints(Signal):
    """Values at given times, joined linearly or smoothly; constant before the first and after the last.

    With ``shape="smooth"`` each segment is a quintic "smoothstep" with zero first and second
    derivative at both ends, so the reference and its first two derivatives are continuous.

    Attributes:
        times: strictly increasing times [s].
        values: the values at ``times``.
        shape: ``"linear"`` or ``"smooth"``.

    """

    times: Sequence[float]
    values: Sequence[float]
    shape: str = "linear"

    def __post_init__(self) -> None:
        object.__setattr__(self, "times", tuple(float(t) for t in self.times))
        object.__setattr__(self, "values", tuple(float(v) for v in self.values))
        if len(self.times) < 1 or len(self.times) != len(self.values):
            raise ValueError(
                f"Waypoints need as many values as times (>= 1), got {len(self.times)} and {len(self.values)}"
            )
        if any(b <= a for a, b in zip(self.times, self.times[1:])):
            raise ValueError(f"Waypoints times must increase strictly, got {self.times}")
        if self.shape not in ("linear", "smooth"):
            raise ValueError(f"Waypoints shape must be 'linear' or 'smooth', got {self.shape!r}")

    def at(self, t: float) -> RefValue:
        """The interpolated value at ``t`` [s] and its derivatives (up to the third if smooth)."""
        ts, vs = self.times, self.values
        if t <= ts[0]:
            return RefValue(vs[0])
        if t >= ts[-1]:
            return RefValue(vs[-1])
        i = bisect.bisect_right(ts, t) - 1
        dt, dv = ts[i + 1] - ts[i], vs[i + 1] - vs[i]
        s = (t - ts[i]) / dt
        if self.shape == "linear":
            return RefValue(vs[i] + dv * s, dv / dt)
        # quintic smoothstep: p(s) = 10 s^3 - 15 s^4 + 6 s^5
        p = s**3 * (10 - 15 * s + 6 * s * s)
        p1 = 30 * s * s * (1 - s) ** 2
        p2 = 60 * s * (1 - s) * (1 - 2 * s)
        p3 = 60 * (1 - 6 * s + 6 * s * s)
        return RefValue(vs[i] + dv * p, dv * p1 / dt, dv * p2 / dt**2, dv * p3 / dt**3)


def paper_depth_reference() -> Sine:
    """The paper's desired depth z_d = 5 + 1.5 sin(pi t / 10) [m] (period 20 s)."""
    return Sine(offset=5.0, amplitude=1.5, period=20.0)
