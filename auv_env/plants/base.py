"""The plant interface shared by every vehicle model.

All quantities use the paper's frames: NED world (x north, y east, z down), SNAME body axes
(x forward, y starboard, z down), pitch positive nose up, SI units, radians.
"""

from __future__ import annotations

import abc
from collections.abc import Callable

import numpy as np

from auv_env.core.contracts import STATE_NAMES, Command, Disturbance, InitialState, PlantState

__all__ = [
    "STATE_NAMES",
    "Command",
    "Disturbance",
    "InitialState",
    "Plant",
    "PlantDivergedError",
    "PlantState",
]


class PlantDivergedError(RuntimeError):
    """The plant state became non-finite or left its valid range.

    Attributes:
        time: simulation time [s] at which the problem was detected.
        state: the offending state vector (as far as it is known).
    """

    def __init__(self, message: str, time: float, state: np.ndarray):
        super().__init__(
            f"{message} at t = {time:.6g} s; state = {np.array2string(np.asarray(state), precision=6)}"
        )
        self.time = float(time)
        self.state = np.asarray(state, dtype=float).copy()


class Plant(abc.ABC):
    """A vehicle model that can be reset and advanced under a command."""

    #: registry name of the plant kind ("mujoco6dof", "reduced3").
    kind: str = ""

    @property
    @abc.abstractmethod
    def timestep(self) -> float:
        """Physics step [s]; a control period must be a whole multiple of it."""

    @abc.abstractmethod
    def reset(self, initial: InitialState | None = None) -> PlantState:
        """Reset to ``initial`` at t = 0 (None: the plant's vehicle's trim state) and return the state."""

    @abc.abstractmethod
    def advance(
        self, duration: float, command: Command, disturbance: Disturbance = Disturbance()
    ) -> PlantState:
        """Advance by ``duration`` [s] (a whole number of physics steps) holding ``command``.

        Raises:
            ValueError: ``duration`` is not a whole multiple of ``timestep``.
            PlantDivergedError: the state became non-finite or diverged.
        """

    def advance_sampled(
        self, duration: float, command: Command, disturbance_at: Callable[[float], Disturbance], t0: float
    ) -> PlantState:
        """Like :meth:`advance`, with the disturbance sampled at the start of every physics step.

        Args:
            duration: [s], a whole number of physics steps.
            command: held over ``duration``.
            disturbance_at: the disturbance at a time [s].
            t0: the time of the first step [s] (the caller's clock, e.g. k * control_period).
        """
        dt = self.timestep
        state = self.state
        for j in range(steps_for(duration, dt)):
            state = self.advance(dt, command, disturbance_at(t0 + j * dt))
        return state

    @property
    @abc.abstractmethod
    def state(self) -> PlantState:
        """The current state."""

    @property
    @abc.abstractmethod
    def applied_command(self) -> Command:
        """The command the actuators actually apply (after limits, lag and rate limits)."""

    def hydro_parts(self) -> dict[str, np.ndarray]:
        """Parts of the hydrodynamic body force [X, Y, Z, K, M, N] at the current state, by name.

        Plants without such a breakdown return an empty dict.
        """
        return {}

    def hydro_parts_vector(self) -> np.ndarray:
        """The parts of :meth:`hydro_parts` concatenated in its order (6 values per part)."""
        parts = self.hydro_parts()
        return np.concatenate(list(parts.values())) if parts else np.empty(0)


def whole_steps(span: float, step: float) -> int:
    """How many ``step`` make ``span`` (to 1e-9 relative), or 0 where it is not a whole multiple.

    The one rule behind every "whole multiple" check: a duration of control periods, a control
    period of physics steps.
    """
    n = round(span / step)
    return int(n) if n >= 1 and abs(n * step - span) <= 1e-9 * max(1.0, span) else 0


def steps_for(duration: float, timestep: float) -> int:
    """Number of physics steps in ``duration``; refuses a non-integer multiple of ``timestep``."""
    n = whole_steps(duration, timestep)
    if not n:
        raise ValueError(
            f"duration {duration!r} s is not a whole multiple of the physics timestep {timestep!r} s"
        )
    return n
