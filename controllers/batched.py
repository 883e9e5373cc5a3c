"""Controllers stepped for many runs at once: batched measurements in, batched commands out.

The interface users implement stays the scalar one of :mod:`controllers.base`. A controller class
declares that it is vectorized by setting ``batch_class`` (in its own class body: a subclass that
changes ``step`` does not inherit it) to a :class:`BatchController` subclass. That class is built
from N scalar controllers of the declaring class (their settings may differ run by run: every
setting becomes an ``(N,)`` array) and its :meth:`BatchController.step` takes a
:class:`BatchMeasurement` and a :class:`BatchReference` (each field an ``(N,)`` array) and returns
the ``(N, 3)`` command (delta_s [rad], delta_r [rad], thrust [N]), with the controller's internal
state held as ``(N,)`` arrays.

:func:`make_batch` picks the vectorized class where every controller of the batch has one (and it
``supports`` their settings), and otherwise :class:`ScalarLoop`: one scalar controller per run,
called in a loop (third-party controllers need nothing more to run in a batch).

Same numbers. A vectorized step must give, run by run, the numbers of the scalar step bit for bit:
it repeats the scalar arithmetic operation by operation (numpy's +, -, *, / and comparisons are the
IEEE operations Python's floats use), and evaluates the transcendental functions with the C
library's (:func:`libm`: numpy's own ``tanh``, ``exp``, ``arcsin`` and ``power`` differ from it in
the last bit for a few percent of arguments).
"""

from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from auv_env.core import libm as libm_rows
from auv_env.core.contracts import Measurement, Reference
from controllers.base import Controller


@dataclasses.dataclass
class BatchMeasurement:
    """What the sensors of N runs report at one sample; each field an ``(N,)`` array.

    Fields and units as in :class:`auv_env.core.contracts.Measurement` (paper frames, SI, radians).
    """

    t: np.ndarray
    depth: np.ndarray
    depth_rate: np.ndarray
    phi: np.ndarray
    theta: np.ndarray
    psi: np.ndarray
    u: np.ndarray
    v: np.ndarray
    w: np.ndarray
    p: np.ndarray
    q: np.ndarray
    r: np.ndarray

    def row(self, i: int) -> Measurement:
        """Run ``i``'s scalar :class:`~auv_env.core.contracts.Measurement`."""
        return Measurement(*(float(getattr(self, f)[i]) for f in Measurement.FIELDS))


@dataclasses.dataclass
class BatchReference:
    """The references of N runs at one sample; each field an ``(N,)`` array.

    Fields and units as in :class:`auv_env.core.contracts.Reference`; ``speed`` is NaN where a run's
    reference carries no speed (the scalar ``None``).
    """

    depth: np.ndarray
    depth_dot: np.ndarray
    depth_ddot: np.ndarray
    depth_dddot: np.ndarray
    heading: np.ndarray
    heading_dot: np.ndarray
    speed: np.ndarray

    def row(self, i: int) -> Reference:
        """Run ``i``'s scalar :class:`~auv_env.core.contracts.Reference`."""
        sp = float(self.speed[i])
        return Reference(
            depth=float(self.depth[i]),
            depth_dot=float(self.depth_dot[i]),
            depth_ddot=float(self.depth_ddot[i]),
            depth_dddot=float(self.depth_dddot[i]),
            heading=float(self.heading[i]),
            heading_dot=float(self.heading_dot[i]),
            speed=None if math.isnan(sp) else sp,
        )


class BatchController(abc.ABC):
    """N controllers of one class stepped together.

    Args:
        controllers: the N scalar controllers (one per run), all with the same sample time.

    Attributes:
        n: the number of runs.
        sample_time: the common sample time [s].
        channels: the command channels set (as the scalar class's).
    """

    def __init__(self, controllers: Sequence[Controller]):
        if not controllers:
            raise ValueError("a batch needs at least one controller")
        ts = {c.sample_time for c in controllers}
        if len(ts) != 1:
            raise ValueError(f"the controllers of a batch must share one sample time, got {sorted(ts)}")
        self.controllers = list(controllers)
        self.n = len(controllers)
        self.sample_time = float(controllers[0].sample_time)
        self.channels = controllers[0].channels
        self.reset()

    @classmethod
    def supports(cls, controllers: Sequence[Controller]) -> bool:
        """Whether this class can step ``controllers`` (no for a setting it cannot vectorize)."""
        return True

    def array(self, name: str) -> np.ndarray:
        """The setting ``name`` of every run as an ``(N,)`` float array."""
        return np.array([float(getattr(c.settings, name)) for c in self.controllers])

    def flag(self, name: str, value: Any) -> np.ndarray:
        """``(N,)`` booleans: where the setting ``name`` equals ``value``."""
        return np.array([getattr(c.settings, name) == value for c in self.controllers])

    @abc.abstractmethod
    def reset(self) -> None:
        """Clears every run's internal state (as the scalar ``reset``)."""

    @abc.abstractmethod
    def step(self, meas: BatchMeasurement, ref: BatchReference) -> np.ndarray:
        """The ``(N, 3)`` command (delta_s, delta_r [rad], thrust [N]); advances every run's state."""

    def signals(self) -> dict[str, np.ndarray]:
        """Internal signals of the latest step by name, each an ``(N,)`` array."""
        return {}

    def run_signal_names(self, i: int) -> list[str] | None:
        """The signal names run ``i`` logs (None: every name of :meth:`signals`)."""
        return None

    def failed(self) -> dict[int, BaseException]:
        """Runs whose controller raised, by index, with the exception (vectorized classes: none)."""
        return {}


def commands(n: int, delta_s: Any = 0.0, delta_r: Any = 0.0, thrust: Any = 0.0) -> np.ndarray:
    """An ``(n, 3)`` command array from per-channel values (scalars or ``(n,)`` arrays)."""
    out = np.empty((n, 3))
    out[:, 0], out[:, 1], out[:, 2] = delta_s, delta_r, thrust
    return out


def libm(fn: Callable[[float], float], x: np.ndarray) -> np.ndarray:
    """``fn`` (a ``math`` function) applied element by element: the C library's result, bit for bit.

    ``x``: a 1-D array. :func:`auv_env.core.libm.rows` (a C loop for ``asin``, ``sin``, ``cos``,
    ``tanh``; Python's ``math`` for any other function and wherever ``math`` would decide).
    """
    return libm_rows.rows(fn, x)


def _pow_or_inf(a: float, r: float) -> float:
    try:
        return a**r
    except OverflowError:  # the scalar controller raises here; the batch flags the run (non-finite)
        return math.inf


def libm_pow(a: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``a ** r`` element by element with the C library's ``pow`` (inf where Python would overflow)."""
    try:
        return np.array(list(map(pow, a.tolist(), r.tolist())), dtype=float)
    except OverflowError:
        return np.array(list(map(_pow_or_inf, a.tolist(), r.tolist())), dtype=float)


def sign(x: np.ndarray) -> np.ndarray:
    """:func:`controllers.base.sign` element by element (-1.0, 0.0 or 1.0; 0.0 for NaN)."""
    return (x > 0) * 1.0 - (x < 0)


def sig(x: np.ndarray, r: np.ndarray) -> np.ndarray:
    """:func:`controllers.base.sig`: abs(x) ** r * sign(x), element by element."""
    return libm_pow(np.abs(x), r) * sign(x)


def clip(x: np.ndarray, limit: np.ndarray) -> np.ndarray:
    """:func:`controllers.base.clip`: min(max(x, -limit), limit), element by element."""
    return np.minimum(np.maximum(x, -limit), limit)


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """:func:`controllers.base.wrap_angle`: (a + pi) mod 2 pi - pi (numpy's mod is Python's)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class ScalarLoop(BatchController):
    """Any controllers in a batch: one scalar controller per run, called in a loop.

    A run whose controller raises gets a NaN command from then on (the engine stops it and records
    the failure); :meth:`failed` names it with the exception.
    """

    def reset(self) -> None:
        """Resets every run's controller."""
        for c in self.controllers:
            c.reset()
        self._names: list[list[str] | None] = [None] * self.n
        self._all: list[str] = []
        self._sigs: list[dict[str, float]] = [{} for _ in range(self.n)]
        self._failed: dict[int, BaseException] = {}

    def step(self, meas: BatchMeasurement, ref: BatchReference) -> np.ndarray:
        """Steps each run's controller on its row of ``meas`` and ``ref``."""
        out = np.full((self.n, 3), math.nan)
        for i, c in enumerate(self.controllers):
            if i in self._failed:
                continue
            try:
                cmd = c.step(meas.row(i), ref.row(i))
                sigs = c.signals()
            except Exception as exc:  # recorded per run; the others go on
                self._failed[i] = exc
                continue
            out[i] = (cmd.delta_s, cmd.delta_r, cmd.thrust)
            self._sigs[i] = sigs
            if self._names[i] is None:
                self._names[i] = list(sigs)
                self._all.extend(k for k in sigs if k not in self._all)
        return out

    def signals(self) -> dict[str, np.ndarray]:
        """Every run's signals, by name ((N,) arrays, NaN where a run has no such signal)."""
        nan = math.nan
        return {k: np.array([s.get(k, nan) for s in self._sigs]) for k in self._all}

    def run_signal_names(self, i: int) -> list[str] | None:
        """The names of run ``i``'s first signals (the scalar runner logs those)."""
        return self._names[i] or []

    def failed(self) -> dict[int, BaseException]:
        """Runs whose controller raised."""
        return dict(self._failed)


def batch_class_of(cls: type) -> type[BatchController] | None:
    """The vectorized class ``cls`` declares in its own body (None if it declares none)."""
    return cls.__dict__.get("batch_class")


def make_batch(controllers: Sequence[Controller]) -> BatchController:
    """The batch of ``controllers``: their shared vectorized class if it supports them, else a loop."""
    types = {type(c) for c in controllers}
    if len(types) == 1:
        bc = batch_class_of(types.pop())
        if bc is not None and bc.supports(controllers):
            return bc(controllers)
    return ScalarLoop(controllers)


def is_vectorized(controllers: Sequence[Controller]) -> bool:
    """Whether :func:`make_batch` steps ``controllers`` vectorized (not as a :class:`ScalarLoop`)."""
    return not isinstance(make_batch(controllers), ScalarLoop)
