"""``nn_depth``: a small neural-network depth policy on the stern plane, numpy only.

Inputs (what the vehicle measures, and the reference; never D_out), each divided by a fixed
scale (:data:`SCALES`)::

    x = (e_z / 1 m, e_z' / 0.5 m/s, theta / 0.3 rad, q / 0.2 rad/s, I / 5 m s, z_d' / 0.5 m/s)
    e_z = depth - z_d,  e_z' = depth_rate - z_d',  I = clip(int e_z dt, +-int_limit)

One hidden layer of :data:`HIDDEN` tanh units beside a linear path::

    delta_s = delta_max tanh(a . x + c + v . tanh(W x + b))

(55 weights: a (6), c, W (6 x 6), b (6), v (6)). The integral I is the only state; it advances
by forward Euler at the sample time and holds at +-int_limit. Positive delta_s pitches the nose
down, as every depth controller here.

The weights live in a JSON file (``weights``; default the shipped ``controllers/weights/nn_depth.json``,
trained with ``python3 -m auv_env.analysis.train_policy``: its command, seed, budget and wall time are
in the file's ``training`` table and in docs/guide/learning.md). The forward pass is written as sums of
products in a fixed order and the tanh is the C library's (:func:`controllers.batched.libm`), so
the vectorized class (N runs, each with its own weights) gives the scalar class's numbers bit for bit.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import pathlib
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from auv_env.core.contracts import Command
from auv_env.core.paper_constants import U_C
from controllers import batched
from controllers.base import (
    Controller,
    ControllerSettings,
    Measurement,
    Reference,
    SettingsError,
    require,
    require_finite,
    require_limit,
    vehicle_fin_limit,
)

#: the input features, in order, and their scales (feature / scale is the network's input)
FEATURES = ("e_z", "e_z_dot", "theta", "q", "int_e_z", "z_ref_dot")
SCALES = (1.0, 0.5, 0.3, 0.2, 5.0, 0.5)
#: hidden tanh units
HIDDEN = 6
#: the shipped weights
SHIPPED = pathlib.Path(__file__).resolve().parent / "weights" / "nn_depth.json"
#: how many weights the network has
N_WEIGHTS = len(FEATURES) + 1 + HIDDEN * len(FEATURES) + 2 * HIDDEN


@dataclasses.dataclass(frozen=True)
class Net:
    """The network's weights (see the module docstring): a (6,), c, W (6, 6), b (6,), v (6,)."""

    a: tuple[float, ...]
    c: float
    W: tuple[tuple[float, ...], ...]  # noqa: N815 (the matrix's usual symbol)
    b: tuple[float, ...]
    v: tuple[float, ...]

    @classmethod
    def from_vector(cls, w: Sequence[float]) -> Net:
        """From the flat vector a, c, W (row by row), b, v (the order CMA-ES trains)."""
        w = [float(x) for x in w]
        if len(w) != N_WEIGHTS:
            raise ValueError(f"{len(w)} weights: nn_depth has {N_WEIGHTS}")
        k, h = len(FEATURES), HIDDEN
        a, c = w[:k], w[k]
        rest = w[k + 1 :]
        rows = tuple(tuple(rest[j * k : (j + 1) * k]) for j in range(h))
        rest = rest[h * k :]
        return cls(tuple(a), c, rows, tuple(rest[:h]), tuple(rest[h:]))

    def vector(self) -> list[float]:
        """The flat vector (:meth:`from_vector`'s order)."""
        return [*self.a, self.c, *(x for row in self.W for x in row), *self.b, *self.v]


def linear_start(delta_max: float | None = None) -> list[float]:
    """The weights the training starts from: the linear path of a PD pitch-depth loop, no hidden part.

    delta_s ~ 2 (theta - 0.3 e_z + z_d' / 1.54) + 1.5 q - 0.04 int e_z (``pid_depth``'s default
    gains and its feedforward at the paper's 1.54 m/s, without its limits), written in the scaled
    inputs and divided by ``delta_max`` (the tanh's argument; None: the default vehicle's fin limit).
    """
    delta_max = vehicle_fin_limit() if delta_max is None else delta_max
    a = [-0.6 * SCALES[0], 0.0, 2.0 * SCALES[2], 1.5 * SCALES[3], -0.04 * SCALES[4], 2.0 / U_C * SCALES[5]]
    a = [x / delta_max for x in a]
    return [*a, 0.0, *([0.0] * (HIDDEN * len(FEATURES))), *([0.0] * HIDDEN), *([0.0] * HIDDEN)]


@functools.cache
def _read(path: str) -> Net:
    data = json.loads(pathlib.Path(path).read_text())
    return Net.from_vector(data["weights"])


def load_net(path: str | pathlib.Path) -> Net:
    """The network in a weights file (JSON with a flat ``weights`` list; read once per process).

    Raises:
        SettingsError: the file is missing or holds no valid weights (naming the file).
    """
    p = pathlib.Path(path) if str(path) else SHIPPED
    try:
        return _read(str(p.resolve()))
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise SettingsError(f"weights = {str(path)!r}: not an nn_depth weights file ({e})") from None


def save_net(path: str | pathlib.Path, weights: Sequence[float], **meta: Any) -> pathlib.Path:
    """Writes a weights file: ``weights`` (flat), the features, scales and ``meta`` (e.g. ``training``)."""
    Net.from_vector(weights)
    doc = {"features": list(FEATURES), "scales": list(SCALES), "hidden": HIDDEN, **meta}
    doc["weights"] = [float(x) for x in weights]
    p = pathlib.Path(path)
    p.write_text(json.dumps(doc, indent=1) + "\n")
    return p


@dataclasses.dataclass(frozen=True)
class NnDepthSettings(ControllerSettings):
    """Settings of ``nn_depth``.

    Attributes:
        sample_time: controller sample time [s].
        weights: a weights file (JSON, :func:`save_net`); "" is the shipped, trained one.
        delta_max: stern-plane limit [rad], the output's scale (> 0; default the vehicle's fin limit).
        int_limit: the depth-error integral's limit [m s] (> 0).
    """

    weights: str = ""
    delta_max: float = dataclasses.field(default_factory=vehicle_fin_limit)
    int_limit: float = 20.0

    def validate(self) -> None:
        """Raises :class:`SettingsError` naming the first bad setting (a weights file that does not load)."""
        super().validate()
        require_limit(self, "delta_max")
        require(self, "delta_max", math.isfinite(self.delta_max), "finite [rad] (the output's scale)")
        require_finite(self, "int_limit")
        require(self, "int_limit", self.int_limit > 0, "> 0 [m s]")
        load_net(self.weights)


def _forward(x: list[Any], net: Net, tanh: Any) -> Any:
    """The tanh argument a.x + c + v.tanh(W x + b), summed in a fixed order (x: scalars or arrays)."""
    k = len(FEATURES)
    out = net.c
    for i in range(k):
        out = out + net.a[i] * x[i]
    for j in range(HIDDEN):
        s = net.b[j]
        for i in range(k):
            s = s + net.W[j][i] * x[i]
        out = out + net.v[j] * tanh(s)
    return out


class NnDepth(Controller):
    """The learned depth policy: stern plane from the measured depth, pitch and their rates."""

    name = "nn_depth"
    #: vectorized (:mod:`controllers.batched`): set below, after the batch class
    batch_class: ClassVar[type[batched.BatchController] | None] = None
    settings_class = NnDepthSettings
    channels = frozenset({"delta_s"})

    def _configure(self, settings: ControllerSettings) -> None:
        assert isinstance(settings, NnDepthSettings)
        self._net = load_net(settings.weights)
        self._thrust = self.vehicle.nominal_thrust

    def reset(self) -> None:
        """Zeroes the integral."""
        self._int = 0.0
        self._signals: dict[str, float] = {}

    def inputs(self, meas: Measurement, ref: Reference) -> list[float]:
        """The network's inputs now: :data:`FEATURES` / :data:`SCALES` (the integral before this step)."""
        feats = [
            meas.depth - ref.depth,
            meas.depth_rate - ref.depth_dot,
            meas.theta,
            meas.q,
            self._int,
            ref.depth_dot,
        ]
        return [f / sc for f, sc in zip(feats, SCALES)]

    def step(self, meas: Measurement, ref: Reference) -> Command:
        """The stern-plane command [rad] (rudder 0, nominal thrust); advances the integral one sample."""
        s = self.settings
        assert isinstance(s, NnDepthSettings)
        e = meas.depth - ref.depth
        x = self.inputs(meas, ref)
        pre = _forward(x, self._net, math.tanh)
        delta = s.delta_max * math.tanh(pre)
        self._signals = {"e_z": e, "int_e_z": self._int, "nn_out": pre}
        self._int = min(max(self._int + self.sample_time * e, -s.int_limit), s.int_limit)
        return Command(delta_s=delta, delta_r=0.0, thrust=self._thrust)

    def signals(self) -> dict[str, float]:
        """The last sample's depth error [m], its integral [m s] and the tanh's argument."""
        return dict(self._signals)


class NnDepthBatch(batched.BatchController):
    """``nn_depth`` for N runs at once (each run its own weights), the scalar step array by array."""

    def reset(self) -> None:
        """Zeroes every run's integral; stacks the runs' weights."""
        nets = [c._net for c in self.controllers]  # type: ignore[attr-defined]
        vecs = np.array([n.vector() for n in nets])  # (N, N_WEIGHTS)
        k, h = len(FEATURES), HIDDEN
        cols = [vecs[:, i] for i in range(vecs.shape[1])]
        self._net = Net(
            tuple(cols[:k]),
            cols[k],
            tuple(tuple(cols[k + 1 + j * k : k + 1 + (j + 1) * k]) for j in range(h)),
            tuple(cols[k + 1 + h * k : k + 1 + h * k + h]),
            tuple(cols[k + 1 + h * k + h :]),
        )
        self._dmax = self.array("delta_max")
        self._ilim = self.array("int_limit")
        self._thrust = np.array([float(c._thrust) for c in self.controllers])  # type: ignore[attr-defined]
        self._int = np.zeros(self.n)
        self._signals: dict[str, np.ndarray] = {}

    def step(self, meas: batched.BatchMeasurement, ref: batched.BatchReference) -> np.ndarray:
        """The stern-plane command of every run; advances the integrals (see :meth:`NnDepth.step`)."""
        e = meas.depth - ref.depth
        feats = [e, meas.depth_rate - ref.depth_dot, meas.theta, meas.q, self._int, ref.depth_dot]
        x = [f / sc for f, sc in zip(feats, SCALES)]

        def tanh(a: np.ndarray) -> np.ndarray:
            return batched.libm(math.tanh, np.asarray(a, dtype=float))

        pre = _forward(x, self._net, tanh)
        delta = self._dmax * tanh(pre)
        self._signals = {"e_z": e, "int_e_z": self._int, "nn_out": pre}
        self._int = np.minimum(np.maximum(self._int + self.sample_time * e, -self._ilim), self._ilim)
        return batched.commands(self.n, delta, 0.0, self._thrust)

    def signals(self) -> dict[str, np.ndarray]:
        """The last sample's signals (as the scalar's), each ``(N,)``."""
        return dict(self._signals)


NnDepth.batch_class = NnDepthBatch
