"""Calls for the child-process tests (``tests/test_dask_timeouts.py``): a module that imports little."""

from __future__ import annotations

import os


def send_then_spin(n: int, send) -> None:
    """Sends ``n`` messages, then loops forever."""
    for i in range(n):
        send(("msg", i))
    while True:
        pass


def send_and_return(n: int, send) -> None:
    """Sends ``n`` messages with this process's id."""
    for i in range(n):
        send(("msg", i, os.getpid()))


def raise_value_error(send) -> None:
    """Raises."""
    raise ValueError("bad value")


def exit_hard(send) -> None:
    """Ends the process at once, with status 7."""
    os._exit(7)
