"""How a sweep or a run ends early: SIGTERM or SIGINT, a lost scheduler, a full disk, a run's limit.

:class:`Interrupted`, :class:`SchedulerLost`, :class:`WriteFailed` end a sweep; :class:`RunTimeout`
ends a run (its wall-clock limit).

A module of its own, light, so that the command line can turn these into exit statuses without
loading the run machinery (:mod:`auv_env.runs.batch` raises them).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import Any


class Interrupted(Exception):  # noqa: N818 (an event, like KeyboardInterrupt)
    """SIGTERM or SIGINT arrived; the sweep stopped, complete runs are kept.

    Attributes:
        signum: the signal number.
    """

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(f"interrupted by {signal.Signals(signum).name}")


class RunTimeout(Exception):  # noqa: N818 (a run's own failure, recorded with its reason)
    """A run exceeded its wall-clock limit.

    Raised by the run's alarm wherever the run is; the batch engine lets it through the handlers
    that send a run it cannot batch to the one-run path (which would then run it without a limit).
    """


class SchedulerLost(RuntimeError):  # noqa: N818
    """The Dask scheduler went away mid-sweep; nothing was recorded for the runs in flight."""


class WriteFailed(RuntimeError):  # noqa: N818 (an event of the infrastructure)
    """The results could not be written (disk full, read-only or failing disk, quota).

    Never the run's own failure: the sweep stops, nothing is recorded for the run, complete runs
    are kept, and running the same command again (with space freed) finishes the sweep.
    """


@contextlib.contextmanager
def signals_raise() -> Iterator[None]:
    """SIGTERM and SIGINT raise :class:`Interrupted` in this (main) thread while the block runs."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise Interrupted(signum)

    previous = {s: signal.signal(s, handler) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
