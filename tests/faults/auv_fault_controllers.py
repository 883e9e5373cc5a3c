"""Test fixture: a controller that injects faults into chosen runs of a sweep (a third-party plugin).

``faulty`` behaves exactly like ``constant`` (same settings, same commands), so a sweep with
faults has the same run ids and results as a clean one. Which runs fault, how and how often comes
from the JSON file named by ``$AUV_FAULT_PLAN`` (no plan: no fault), keyed by the run's
``delta_s`` written with ``%.6g``::

    {"0.01": {"fault": "kill", "at": 0.3, "times": 1}}

Faults at simulated time ``at`` [s]: ``hang`` (sleeps, interruptible by signals), ``hang_hard``
(sleeps with SIGALRM blocked, as C code that never returns to the interpreter), ``spin`` (a busy
loop), ``spin_c`` (a busy loop inside one long C call, a NumPy sum that no signal interrupts),
``crash`` (a segmentation fault of the interpreter), ``kill`` (SIGKILL to its own process,
as the OOM killer does), ``kill_group`` (SIGKILL to its whole process group: the sweep that runs it
and every worker, as ``kill -9 -PGID`` does), ``raise`` (ValueError), ``overflow`` (OverflowError).
``times``: how many tries of the run fault (-1: every try); tries are counted with files beside the
plan, each holding the pid of the process that made it.
"""

from __future__ import annotations

import ctypes
import faulthandler
import json
import os
import pathlib
import signal
import time

import numpy as np

from controllers.constant import ConstantCommand

PLAN_ENV = "AUV_FAULT_PLAN"


def _plan_entry(key: str) -> tuple[dict | None, pathlib.Path | None]:
    path = os.environ.get(PLAN_ENV)
    if not path:
        return None, None
    plan = json.loads(pathlib.Path(path).read_text())
    return plan.get(key), pathlib.Path(path).parent


def _claim_try(folder: pathlib.Path, key: str, times: int) -> bool:
    """Counts this try; True if it is one of the first ``times`` (always, for -1)."""
    n = 0
    while True:
        try:
            fd = os.open(folder / f"try-{key}-{n}", os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            os.write(fd, str(os.getpid()).encode())  # the process that made the try
            os.close(fd)
            break
        except FileExistsError:
            n += 1
    return times < 0 or n < times


class Faulty(ConstantCommand):
    """``constant`` with faults injected by plan (see the module docstring)."""

    name = "faulty"

    def reset(self) -> None:
        """Reads this run's entry of the plan."""
        self.key = f"{self.settings.delta_s:.6g}"
        self.entry, self.folder = _plan_entry(self.key)
        self.armed = self.entry is not None

    def step(self, meas, ref):
        """The constant command; the fault, when its time comes."""
        if self.armed and meas.t >= self.entry.get("at", 0.0):
            self.armed = False
            if _claim_try(self.folder, self.key, int(self.entry.get("times", -1))):
                self._fault(self.entry["fault"])
        return super().step(meas, ref)

    def _fault(self, kind: str) -> None:
        if kind == "hang":
            time.sleep(3600)
        elif kind == "hang_hard":
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGALRM})
            time.sleep(3600)
        elif kind == "spin":
            while True:
                pass
        elif kind == "spin_c":
            np.broadcast_to(np.float64(1.0), (1 << 50,)).sum()  # 2**50 additions, no memory
        elif kind == "crash":
            faulthandler.disable()  # no traceback dump (pytest enables it): a plain crash
            ctypes.string_at(0)
        elif kind == "kill":
            os.kill(os.getpid(), signal.SIGKILL)
        elif kind == "kill_group":
            os.killpg(os.getpgrp(), signal.SIGKILL)
        elif kind == "raise":
            raise ValueError("injected fault")
        elif kind == "overflow":
            raise OverflowError("math range error")
        else:
            raise AssertionError(f"unknown fault {kind!r}")
