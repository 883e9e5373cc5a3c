"""Depth, heading and speed controllers presented as one.

The stern plane comes from the depth controller, the rudder from the heading controller and the
thrust from the speed controller. A missing role leaves its channel at a fixed value (rudder 0,
the vehicle's nominal thrust). Children may run at different sample times: the composite runs at
the shortest, which must divide the others; a slower child is stepped when its time comes and its
last output is held in between. Signals are named ``<role>.<signal>`` (``depth.S1``, ...).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import ClassVar

import numpy as np

from auv_env.core.contracts import Command, Measurement, Reference
from auv_env.core.vehicle import Vehicle
from controllers import batched
from controllers.base import Controller, ControllerSettings

_ROLES = (("depth", "delta_s"), ("heading", "delta_r"), ("speed", "thrust"))


FastStep = Callable[[Measurement, Reference], tuple[float, float, float]]


def fast_step_of(controller: Controller) -> FastStep | None:
    """The controller's fast step, where it has one that is its ``step`` and ``signals`` (else None).

    The fast step (``_fast_step(meas, ref)``, the runner's per-period path) returns ``step``'s
    command as a tuple (delta_s [rad], delta_r [rad], thrust [N]) and leaves the step's signals as a
    tuple ``controller._sig``, in the order of the names of ``signals()`` (the same names at every
    step); ``step`` and ``signals`` are built on it. The shipped ``atsmc_ndo`` (and ``smc``),
    ``heading_pd`` and ``speed_pi`` have one, and a composite of such children. A subclass that
    overrides ``step`` or ``signals`` (below the class that defines the fast step) has none: it
    runs through its own ``step``, as any third-party controller does.
    """
    cls = type(controller)
    owner = next((c for c in cls.__mro__ if "_fast_step" in vars(c)), None)
    if owner is None or cls.step is not owner.step or cls.signals is not owner.signals:
        return None
    if isinstance(controller, Composite) and controller._fast_plan is None:
        return None
    return controller._fast_step  # type: ignore[attr-defined]


@dataclasses.dataclass(frozen=True)
class CompositeSettings(ControllerSettings):
    """Settings of a composite: only its sample time [s], derived from the children."""


class Composite(Controller):
    """Depth + heading + speed controllers flown together.

    Args:
        depth: controller of the stern plane (must set ``delta_s``), or None.
        heading: controller of the rudder (must set ``delta_r``), or None.
        speed: controller of the thrust (must set ``thrust``), or None.

    Raises:
        ValueError: no child, a child that does not set its role's channel, or sample times
            that are not whole multiples of the shortest.

    """

    name = "composite"
    settings_class = CompositeSettings
    #: vectorized (:mod:`controllers.batched`): set below, after the batch class
    batch_class: ClassVar[type[batched.BatchController] | None] = None

    def __init__(
        self,
        depth: Controller | None = None,
        heading: Controller | None = None,
        speed: Controller | None = None,
        vehicle: Vehicle | None = None,
    ):
        self.children: dict[str, Controller] = {}
        for (role, channel), child in zip(_ROLES, (depth, heading, speed)):
            if child is None:
                continue
            if channel not in child.channels:
                raise ValueError(
                    f"{type(child).__name__} cannot be the {role} controller: it does not set {channel}"
                )
            self.children[role] = child
        if not self.children:
            raise ValueError("a composite needs at least one of depth, heading, speed")
        base = min(c.sample_time for c in self.children.values())
        self._every: dict[str, int] = {}
        for role, child in self.children.items():
            ratio = round(child.sample_time / base)
            if abs(ratio * base - child.sample_time) > 1e-9 * child.sample_time:
                raise ValueError(
                    f"{role} controller sample time {child.sample_time!r} s is not a whole multiple "
                    f"of the shortest child's {base!r} s"
                )
            self._every[role] = ratio
        if vehicle is None:  # the children's (they were built for one vehicle)
            vehicle = next(iter(self.children.values())).vehicle
        self._fixed = Command.nominal(vehicle)
        self._plan = [(role, child, self._every[role]) for role, child in self.children.items()]
        # the fast path (:func:`fast_step_of`) where every child has one: (channel index, child,
        # every, its fast step) per child
        fast = [(child, fast_step_of(child)) for child in self.children.values()]
        self._fast_plan: tuple[tuple[int, Controller, int, FastStep], ...] | None = None
        if all(f is not None for _, f in fast):
            index = {role: i for i, (role, _) in enumerate(_ROLES)}
            self._fast_plan = tuple(
                (index[role], child, self._every[role], f) for role, (child, f) in zip(self.children, fast)
            )
        super().__init__(CompositeSettings(sample_time=base), vehicle=vehicle)

    @classmethod
    def from_params(cls, **params: object) -> Composite:
        """Not available: a composite is built from controllers (see ``registry.make_composite``)."""
        raise TypeError(
            "a Composite is built from its children: Composite(depth=..., heading=..., speed=...) "
            "or controllers.make_composite(depth_name, heading_name, speed_name)"
        )

    @property
    def channels(self) -> frozenset[str]:  # type: ignore[override]
        """The channels of the roles present (of ``delta_s``, ``delta_r``, ``thrust``)."""
        return frozenset(ch for role, ch in _ROLES if role in self.children)

    def reset(self) -> None:
        """Resets every child and the sample count, and forgets the children's held outputs."""
        for child in self.children.values():
            child.reset()
        self._k = 0
        self._last: dict[str, Command] = {}
        self._out = [self._fixed.delta_s, self._fixed.delta_r, self._fixed.thrust]  # the fast step's
        self._sig: tuple[float, ...] = ()

    def step(self, meas: Measurement, ref: Reference) -> Command:
        """Steps each child whose sample has come; their channels (fins [rad], thrust [N]) in one command."""
        k, last = self._k, self._last
        for role, child, every in self._plan:
            if k % every == 0:
                last[role] = child.step(meas, ref)
        self._k = k + 1
        fixed = self._fixed
        ds = last["depth"].delta_s if "depth" in last else fixed.delta_s
        dr = last["heading"].delta_r if "heading" in last else fixed.delta_r
        th = last["speed"].thrust if "speed" in last else fixed.thrust
        return Command(delta_s=ds, delta_r=dr, thrust=th)

    def signals(self) -> dict[str, float]:
        """The children's signals of their latest steps, named ``<role>.<signal>``."""
        return {f"{role}.{k}": v for role, child in self.children.items() for k, v in child.signals().items()}

    def _fast_step(self, meas: Measurement, ref: Reference) -> tuple[float, float, float]:
        """:meth:`step` on the children's fast steps (:func:`fast_step_of`), as a tuple.

        The signals go to ``self._sig``: the children's, in :meth:`signals`' order (a slower
        child's held from its latest step, as :meth:`signals` gives them).
        """
        k, out, sig = self._k, self._out, ()
        for i, child, every, fast in self._fast_plan:  # type: ignore[union-attr]
            if k % every == 0:
                out[i] = fast(meas, ref)[i]
            sig += child._sig  # type: ignore[attr-defined]
        self._k = k + 1
        self._sig = sig
        return (out[0], out[1], out[2])


class CompositeBatch(batched.BatchController):
    """N composites of the same shape (same roles, same child sample times) stepped together.

    Each role's children form their own batch (:func:`controllers.batched.make_batch`: vectorized
    where the child class is, a loop otherwise).
    """

    @classmethod
    def supports(cls, controllers: Sequence[Controller]) -> bool:
        """Same roles and the same child sample times in every composite."""
        shapes = {tuple((r, c._every[r]) for r in c.children) for c in controllers}  # type: ignore[attr-defined]
        return len(shapes) == 1

    def reset(self) -> None:
        """Builds (once) and resets each role's batch, the sample count and the held outputs."""
        first = self.controllers[0]
        assert isinstance(first, Composite)
        if not hasattr(self, "_kids"):
            self._kids = {
                role: batched.make_batch([c.children[role] for c in self.controllers])  # type: ignore[attr-defined]
                for role in first.children
            }
            self._every = dict(first._every)
            self._fixed = np.array([first._fixed.delta_s, first._fixed.delta_r, first._fixed.thrust])
        for kid in self._kids.values():
            kid.reset()
        self._k = 0
        self._last: dict[str, np.ndarray] = {}

    def step(self, meas: batched.BatchMeasurement, ref: batched.BatchReference) -> np.ndarray:
        """Steps each role whose sample has come; their channels in one ``(N, 3)`` command."""
        for role, kid in self._kids.items():
            if self._k % self._every[role] == 0:
                self._last[role] = kid.step(meas, ref)
        self._k += 1
        out = np.empty((self.n, 3))
        out[:] = self._fixed
        for i, (role, _) in enumerate(_ROLES):
            if role in self._last:
                out[:, i] = self._last[role][:, i]
        return out

    def signals(self) -> dict[str, np.ndarray]:
        """The children's signals, named ``<role>.<signal>``."""
        return {f"{role}.{k}": v for role, kid in self._kids.items() for k, v in kid.signals().items()}

    def run_signal_names(self, i: int) -> list[str] | None:
        """Run ``i``'s names (a looped child logs the names of that run's own first step)."""
        names = []
        for role, kid in self._kids.items():
            own = kid.run_signal_names(i)
            names += [f"{role}.{k}" for k in (own if own is not None else kid.signals())]
        return names

    def failed(self) -> dict[int, BaseException]:
        """Runs whose child controller raised."""
        out: dict[int, BaseException] = {}
        for kid in self._kids.values():
            out.update(kid.failed())
        return out


Composite.batch_class = CompositeBatch
