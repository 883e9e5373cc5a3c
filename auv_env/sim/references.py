"""Reference signals (depth [m], heading [rad], speed [m/s]) as functions of time.

Every signal gives its value and first three time derivatives at t (model-based controllers such
as ``atsmc_ndo`` need z_d', z_d'' and z_d'''). Signals are immutable and hold no state, so one
object can serve any number of runs.

Each signal class is its own typed settings: a frozen dataclass whose fields carry unit, range and
meaning (:func:`auv_env.core.settings.setting`), registered by its ``kind`` in :func:`registry` (with
third-party signals from the entry-point group ``auv_testbed.references``). A scenario's
``[reference.<channel>]`` tables and their documentation are derived from these classes; ``{unit}``
in a field's unit stands for the channel's unit (m, rad, m/s).
"""

from __future__ import annotations

import abc
import bisect
import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

from auv_env.core import registry as registry_lib
from auv_env.core.fields import format_value
from auv_env.core.settings import setting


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
    """A reference signal of time.

    Registered subclasses set :attr:`kind` (the scenario name) and :attr:`scenario_doc`, and are
    frozen dataclasses of their settings.
    """

    #: registry name (``reference.<channel>.kind`` in scenario files)
    kind: ClassVar[str] = ""
    #: what the kind is, one sentence for the scenario docs
    scenario_doc: ClassVar[str] = ""

    @classmethod
    def scenario_problems(cls, table: Mapping[str, Any], path: str) -> list[tuple[str, str]]:
        """Checks among several settings of a resolved table: (key path, message) per problem."""
        return []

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

    kind = "constant"
    scenario_doc = "a constant set point"

    value: float = setting(unit="{unit}", doc="the set point", channel_default=True)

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

    kind = "step"
    scenario_doc = "a step from `before` to `after` at `t_step`"

    before: float = setting(unit="{unit}", doc="value for t < t_step")
    after: float = setting(unit="{unit}", doc="value for t >= t_step")
    t_step: float = setting(0.0, unit="s", doc="time of the step", low=0.0)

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

    kind = "ramp"
    scenario_doc = "`start` until `t_start`, then changing at `rate` until `t_end`, then held"

    start: float = setting(unit="{unit}", doc="value before the ramp")
    rate: float = setting(unit="{unit}/s", doc="slope of the ramp")
    t_start: float = setting(0.0, unit="s", doc="time the ramp starts", low=0.0)
    t_end: float = setting(
        math.inf,
        unit="s",
        doc="time the ramp ends (inf: never; must be after t_start)",
        low=0.0,
        high=math.inf,
        low_open=True,
    )

    def __post_init__(self) -> None:
        if not self.t_end > self.t_start:
            raise ValueError(f"Ramp t_end ({self.t_end!r} s) must be after t_start ({self.t_start!r} s)")

    @classmethod
    def scenario_problems(cls, table: Mapping[str, Any], path: str) -> list[tuple[str, str]]:
        """``t_end`` must be after ``t_start``."""
        t0, t1 = table.get("t_start"), table.get("t_end")
        if isinstance(t0, float) and isinstance(t1, float) and not t1 > t0:
            return [
                (
                    f"{path}.t_end",
                    f"{path}.t_end = {format_value(t1)}: must be after {path}.t_start = {format_value(t0)} s",
                )
            ]
        return []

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

    kind = "sine"
    scenario_doc = "`offset + amplitude sin(2 pi t / period + phase)`"

    offset: float = setting(unit="{unit}", doc="mean value")
    amplitude: float = setting(unit="{unit}", doc="amplitude")
    period: float = setting(unit="s", doc="period", low=0.0, high=math.inf, low_open=True, high_open=True)
    phase: float = setting(0.0, unit="rad", doc="phase at t = 0")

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

    kind = "waypoints"
    scenario_doc = "through (`times[i]`, `values[i]`), held before the first and after the last"

    times: Sequence[float] = setting(
        type="float[]", unit="s", doc="strictly increasing times of the waypoints", low=0.0, min_len=1
    )
    values: Sequence[float] = setting(
        type="float[]", unit="{unit}", doc="values at those times (one per time)", min_len=1
    )
    shape: str = setting(
        "linear",
        doc="`linear` segments, or `smooth` (quintic: continuous first and second derivatives)",
        choices=("linear", "smooth"),
    )

    @classmethod
    def scenario_problems(cls, table: Mapping[str, Any], path: str) -> list[tuple[str, str]]:
        """One value per time; times increasing."""
        t, v = table.get("times"), table.get("values")
        if not (isinstance(t, list) and isinstance(v, list)):
            return []
        if len(t) != len(v):
            return [
                (
                    f"{path}.values",
                    f"{path}.values = {format_value(v)}: expected {len(t)} "
                    f"numbers (one per time in {path}.times), got {len(v)}",
                )
            ]
        if any(b <= a for a, b in zip(t, t[1:])):
            return [(f"{path}.times", f"{path}.times = {format_value(t)}: must be increasing")]
        return []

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


#: the built-in signals, in the order the scenario docs list them
BUILTINS: tuple[type[Signal], ...] = (Constant, Step, Ramp, Sine, Waypoints)


def registry(entry_points: bool = True) -> Any:
    """The reference signals by kind: the built-ins and the entry points of ``auv_testbed.references``."""
    return registry_lib.build("reference", BUILTINS, Signal, entry_points=entry_points)


def make(table: Mapping[str, Any], registry_: Any = None) -> Signal | None:
    """The signal of a resolved ``reference.<channel>`` table (None for kind ``none``).

    Args:
        table: the table: ``kind`` and the kind's settings.
        registry_: the registry to look the kind up in (default: a fresh one).
    """
    kind = table["kind"]
    if kind == "none":
        return None

    cls = registry_lib.lookup(registry, kind, registry_)
    return cls(**{k: v for k, v in table.items() if k != "kind"})
