"""What a run will cost before it starts: wall time, memory of its time series, its time limit.

The wall-time model is deliberately simple: a cost per physics step (each plant kind declares
its own, ``PlantKind.step_cost_s`` in ``auv_env/plants/kinds.py``) and a cost per
control period (controller, measurement, logging), measured on this project's machine kind (2
cores, x86_64; ``atsmc_ndo`` with hydrodynamic logging under load from other processes, see
``benchmarks/fault_campaign.py``). It errs on the slow side; it only has to tell a run of
seconds from a run of hours, and give each run a wall-clock limit it cannot reach by accident.

The memory model bounds the peak resident memory of a run on the one-run path (``auv run``, the
``pool`` engine), which holds its whole time series: the runner preallocates every column for the
whole duration, copies the columns once at the end, and tabulates its inputs (references, noise,
disturbances) for the whole run; the file is then written one row group at a time. Measured with
``benchmarks/batch_memory.py --single`` (6-DOF ``monte_carlo_disturbance``, 250 to 4,000 s), the
peak is the process itself (:data:`PROCESS_BYTES`) plus about 31 bytes per logged value
(:data:`BYTES_PER_VALUE` is the bound). A sweep's batch worker holds one chunk of each run's
logs, whatever the duration (``auv_env.runs.engine``), so the one-run figure bounds it too.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Mapping
from typing import Any

from auv_env.core.columns import BASE_COLUMNS
from auv_env.core.plugin import HYDRO_PARTS
from auv_env.plants import kinds as plant_kinds

#: wall time of one physics step [s] of each built-in plant kind (their ``step_cost_s``:
#: mujoco6dof 35 us, reduced3 200 us); :func:`step_cost` asks a scenario's kind, built in or not
STEP_COST_S = {k.kind: k.step_cost_s for k in plant_kinds.BUILTINS}
#: wall time of one control period outside the physics [s] (controller, measurement, log row)
PERIOD_COST_S = 500e-6
#: the default wall-clock limit of a run: this many times its predicted wall time ...
TIMEOUT_FACTOR = 10.0
#: ... plus this margin [s] (process start, model compilation, a loaded machine)
TIMEOUT_MARGIN_S = 60.0
#: predicted wall times above this [s] are worth a warning before the run starts
WARN_WALL_S = 600.0
#: columns a run logs besides the fixed ones and the hydrodynamic parts (controller signals,
#: the 6-DOF plant's diagnostics), an upper estimate
EXTRA_COLUMNS = 40
#: peak memory of a one-run process per logged value [bytes]: the float64 log preallocated, its copy
#: as columns, the tabulated inputs (an upper bound of the measured 26-31 bytes)
BYTES_PER_VALUE = 36
#: peak memory of the process beside the run's log [bytes] (interpreter, NumPy, MuJoCo, the model;
#: measured 200-330 MiB on the 6-DOF plant)
PROCESS_BYTES = 384 * 2**20


def control_period(settings: Mapping[str, Any]) -> float:
    """The run's control period [s]: the shortest controller sample time (0.01 s if none is set)."""
    ctrl = settings.get("controller", {})
    slots = [ctrl[k] for k in ("depth", "heading", "speed") if isinstance(ctrl.get(k), Mapping)]
    slots = slots if ctrl.get("name") == "composite" else [ctrl]
    times = [
        s["sample_time"] for s in slots if isinstance(s.get("sample_time"), float) and s["sample_time"] > 0
    ]
    return min(times) if times else 0.01


def step_cost(kind: str) -> float:
    """Wall time of one physics step of plant ``kind`` [s]: its ``step_cost_s``.

    A kind that declares none, or that is not registered, costs the slowest built-in kind's step.
    """
    try:
        declared = plant_kinds.kind_of({"kind": kind}).step_cost_s
    except LookupError:
        declared = None
    return declared if declared is not None else max(STEP_COST_S.values())


def predicted_wall_time(settings: Mapping[str, Any], period: float | None = None) -> float:
    """Predicted wall time of a run [s] (see the module docstring for the model)."""
    plant = settings["plant"]
    period = period if period is not None else control_period(settings)
    duration = float(settings["duration"])
    steps = duration / plant["timestep"]
    return steps * step_cost(plant["kind"]) + duration / period * PERIOD_COST_S


def default_run_timeout(settings: Mapping[str, Any]) -> float:
    """The wall-clock limit of a run without ``limits.run_timeout`` [s]: 60 s + 10 x its predicted time."""
    return TIMEOUT_MARGIN_S + TIMEOUT_FACTOR * predicted_wall_time(settings)


def run_timeout(settings: Mapping[str, Any]) -> float:
    """The run's wall-clock limit [s]: ``limits.run_timeout``, or :func:`default_run_timeout` if 0."""
    limit = float(settings.get("limits", {}).get("run_timeout", 0.0) or 0.0)
    return limit if limit > 0 else default_run_timeout(settings)


def log_columns(settings: Mapping[str, Any]) -> int:
    """An upper estimate of the number of columns a run logs."""
    hydro = 6 * len(HYDRO_PARTS) if settings.get("logging", {}).get("hydro", True) else 0
    return len(BASE_COLUMNS) + hydro + EXTRA_COLUMNS


def log_bytes(settings: Mapping[str, Any], period: float | None = None) -> tuple[float, int, int]:
    """(peak bytes, samples, columns) of a process running the run on the one-run path.

    Peak bytes: :data:`PROCESS_BYTES` plus ``samples x columns x`` :data:`BYTES_PER_VALUE`, an
    upper bound of the measured peak resident memory (see the module docstring).
    """
    period = period if period is not None else control_period(settings)
    samples = int(math.ceil(float(settings["duration"]) / period))
    cols = log_columns(settings)
    return PROCESS_BYTES + float(samples) * cols * BYTES_PER_VALUE, samples, cols


def memory_limit(settings: Mapping[str, Any]) -> tuple[float, str]:
    """(bytes, how it was set) a run's time series may take: ``limits.memory`` [MiB] or half the RAM."""
    mib = float(settings.get("limits", {}).get("memory", 0.0) or 0.0)
    if mib > 0:
        return mib * 2**20, f"limits.memory = {mib:g} MiB"
    return physical_memory() / 2, "limits.memory = 0: half of this machine's memory"


@functools.cache
def physical_memory() -> int:
    """This machine's memory [bytes] (8 GiB where the system does not tell), asked once a process.

    ``SC_PHYS_PAGES`` is a ``sysinfo`` call each time, which a sweep's expansion made for every run.
    """
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover (not POSIX)
        return 8 * 2**30


def gib(n: float) -> str:
    """Bytes as GiB (or MiB below 1 GiB), for messages."""
    return f"{n / 2**30:.3g} GiB" if n >= 2**30 else f"{n / 2**20:.3g} MiB"


def wall_text(seconds: float) -> str:
    """A duration for people: ``42 s``, ``12 min``, ``3.5 h``, ``9.1 days``."""
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    if seconds < 172800:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} days"


def warnings(settings: Mapping[str, Any], source: str, timeout: float | None = None) -> list[str]:
    """Warnings about a run that will take long (one line each, naming the keys).

    ``timeout`` is the limit given on the command line, if any (it replaces the scenario's).
    """
    wall = predicted_wall_time(settings)
    if wall <= WARN_WALL_S:
        return []
    dt, duration = settings["plant"]["timestep"], settings["duration"]
    return [
        f"{source}: plant.timestep = {dt!r} with duration = {duration!r}: about {wall_text(wall)} of "
        f"wall time predicted per run ({duration / dt:.3g} physics steps); its time limit is "
        + (
            f"{wall_text(timeout)} (--run-timeout)"
            if timeout
            else f"{wall_text(run_timeout(settings))} (limits.run_timeout)"
        )
    ]
