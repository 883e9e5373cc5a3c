"""MuJoCo's profiler timer, switched off in the worker processes this project starts.

The ``mujoco`` Python bindings set MuJoCo's ``mjcb_time`` to a clock at import, and MuJoCo calls
it around every timed stage of a step to fill ``MjData.timer``. For the 6-DOF stepping model that
clock is a large share of a step (``benchmarks/step_cost.py --timer``). No physics reads it: the
state after a step is the same bit for bit with or without it.

:func:`switch_off` clears it. Only the processes the sweep machinery starts for itself call it (a
local sweep's worker processes, a Dask worker's child process for its batches), so a user's own
process keeps MuJoCo's profiler as the bindings set it.
"""

from __future__ import annotations

import ctypes
import pathlib

import mujoco


def _timer_pointer() -> ctypes.c_void_p | None:
    """``mjcb_time`` of the MuJoCo library the bindings loaded, or None where it is not found."""
    try:
        lib = next(pathlib.Path(mujoco.__file__).parent.glob("libmujoco.so*"))
        return ctypes.c_void_p.in_dll(ctypes.CDLL(str(lib)), "mjcb_time")
    except (StopIteration, OSError, ValueError):  # another platform or packaging: left as it is
        return None


def is_on() -> bool:
    """Whether MuJoCo's profiler timer is set in this process (False where it cannot be read)."""
    cb = _timer_pointer()
    return bool(cb is not None and cb.value)


def switch_off() -> bool:
    """Clears MuJoCo's profiler timer in this process; whether there was one to clear."""
    cb = _timer_pointer()
    if cb is None or not cb.value:
        return False
    cb.value = None
    return True
