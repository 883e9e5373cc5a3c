"""``plant.timestep`` when a scenario does not state it: its plant kind's default physics step.

The 6-DOF plant's default is :data:`auv_env.sim.model.DEFAULT_TIMESTEP` (10 ms, the ``<option>`` of
``models/remus100/remus100.xml``; RK4 at 10 ms stays within 1e-7 m and rad of the reference ODE
over 100 s, ``benchmarks/timestep_study.py``); the reduced plant keeps 5 ms. Every controller's
``sample_time`` must be a whole multiple of the physics step, so the default is the largest of
the kind's default and the shorter steps of :data:`LADDER` that divides every sample time (a
controller at 15 ms flies the 6-DOF plant at 5 ms, one at 2 ms at 2 ms). Where none does, the
kind's default stays and the scenario's check names the controller's ``sample_time`` and
``plant.timestep``. A scenario that states ``plant.timestep`` keeps it.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from auv_env.plants import kinds as plant_kinds
from auv_env.plants.base import whole_steps

#: the physics steps [s] a default is chosen from, longest first (those up to the kind's default)
LADDER = (0.01, 0.005, 0.002, 0.001)


def default_timestep(kind_default: float, sample_times: Iterable[float]) -> float:
    """The largest step of ``kind_default`` and the shorter :data:`LADDER` steps dividing every sample time.

    Args:
        kind_default: the plant kind's default physics step [s].
        sample_times: the controllers' sample times [s].

    Returns:
        That step [s]; ``kind_default`` where none divides them all.
    """
    periods = [float(p) for p in sample_times if isinstance(p, float | int) and p > 0]
    for dt in (kind_default, *(s for s in LADDER if s < kind_default)):
        if all(whole_steps(p, dt) for p in periods):
            return dt
    return kind_default


def apply(settings: dict[str, Any], raw: Mapping[str, Any], sample_times: Iterable[float]) -> None:
    """Sets ``settings["plant"]["timestep"]`` to the kind's default if the scenario does not state it.

    Args:
        settings: the resolved scenario (changed in place).
        raw: the scenario as given (overrides applied): whether it states ``plant.timestep``.
        sample_times: the resolved controllers' sample times [s].
    """
    plant = raw.get("plant")
    if isinstance(plant, Mapping) and "timestep" in plant:
        return

    try:
        kind = plant_kinds.kind_of(settings)
    except LookupError:  # the scenario check reports the unknown kind
        return
    settings["plant"]["timestep"] = default_timestep(kind.default_timestep(), sample_times)
