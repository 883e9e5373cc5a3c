"""Calls in a child process that can be stopped: a limit past which the child is killed, not waited for.

A :class:`Child` is a persistent Python process started with ``subprocess`` (it works where
``multiprocessing`` children cannot be made, e.g. in a Dask worker, a daemonic process). It imports
the modules it is given once, then runs one call at a time: ``fn(*args, send)``, where ``fn`` and
``args`` are pickled (``fn`` by reference, so it must be a module-level function) and ``send``
streams picklable messages back to the caller while the call runs. The caller watches a deadline
that it may move with each message; past it, the child is killed with SIGKILL, so a busy loop, in
Python or inside a C call that never returns to the interpreter, stops using the CPU at once.

The child exits when its parent does (``PR_SET_PDEATHSIG`` on Linux, and the end of its socket
when idle). :class:`ChildPool` keeps one idle child per concurrent caller of a process, so the
imports are paid once per process, not once per call; a child that was killed or died is replaced
by a fresh one at the next call.
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import math
import multiprocessing.connection
import os
import pickle
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

#: seconds a fresh child may take to import its modules before it counts as lost
START_TIMEOUT_S = 300.0
_DONE = "isolated:done"
_FAILED = "isolated:failed"
_READY = "isolated:ready"


class ChildLost(Exception):  # noqa: N818 (the child process died: an infrastructure failure)
    """The child process died during a call (killed from outside, a crash, out of memory)."""


class ChildTimedOut(Exception):  # noqa: N818 (the call passed its deadline; the child was killed)
    """The call passed its deadline; the child was killed."""


def describe_exit(code: int | None) -> str:
    """A process's exit status in words: ``killed by SIGKILL``, ``exited with status 1``."""
    if code is None:
        return "did not exit"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exited with status {code}"


class Child:
    """One child process that runs calls one at a time (see the module docstring).

    Args:
        preload: modules the child imports before it takes its first call (their import time is
            never a call's time).
    """

    def __init__(self, preload: Sequence[str] = ()):
        #: what the child took from this process when it started: its environment and sys.path
        self.inherited = _inherited()
        mine, theirs = socket.socketpair()
        # the child sees this process's sys.path (as multiprocessing's spawn does), so what imports
        # here (a source tree, a test's plugin folder) imports there
        code = f"import sys; sys.path[:] = {list(sys.path)!r}; import {__name__} as m; m.child_main()"
        argv = [sys.executable, "-c", code, str(theirs.fileno()), str(os.getpid()), *preload]
        try:
            self.proc = subprocess.Popen(argv, pass_fds=[theirs.fileno()], stdin=subprocess.DEVNULL)
        finally:
            theirs.close()
        self.conn = multiprocessing.connection.Connection(mine.detach())
        self.ready = False

    def alive(self) -> bool:
        """Whether the process still runs."""
        return self.proc.poll() is None

    def kill(self) -> None:
        """Kills the process (SIGKILL) and reaps it."""
        if self.proc.poll() is None:
            with contextlib.suppress(OSError):
                self.proc.kill()
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.proc.wait(10)
        self.conn.close()

    def _recv(self, until: float) -> Any:
        """The next message, waiting until ``until`` (monotonic); None when none came by then.

        Raises:
            ChildLost: the child died (its socket ended).
        """
        timeout = until - time.monotonic()
        try:
            if not self.conn.poll(max(0.0, min(timeout, 1.0)) if math.isfinite(timeout) else 1.0):
                return None
            return self.conn.recv()
        except (EOFError, OSError):
            self.kill()
            raise ChildLost(describe_exit(self.proc.returncode)) from None

    def wait_ready(self) -> None:
        """Waits until the child has imported its modules (at most :data:`START_TIMEOUT_S`).

        Raises:
            ChildLost: it died or did not get ready in time.
        """
        until = time.monotonic() + START_TIMEOUT_S
        while not self.ready:
            msg = self._recv(until)
            if msg is None and time.monotonic() > until:
                self.kill()
                raise ChildLost(f"did not start within {START_TIMEOUT_S:g} s")
            if msg is not None and msg[0] == _READY:
                self.ready = True

    def call(
        self,
        fn: Callable[..., None],
        args: tuple,
        on_message: Callable[[Any], None],
        deadline: Callable[[], float],
    ) -> None:
        """Runs ``fn(*args, send)`` in the child; each message it sends goes to ``on_message``.

        Args:
            fn: a module-level function (pickled by reference).
            args: its arguments (picklable).
            on_message: called here with each message, in order, as it arrives.
            deadline: the ``time.monotonic()`` past which the call is stopped, asked again after
                every message and every second (``inf``: none). The child's start-up (its imports)
                comes before the call and never counts against it.

        Raises:
            ChildTimedOut: the deadline passed; the child was killed (the messages it sent before
                were delivered).
            ChildLost: the child died during the call.
            RuntimeError: ``fn`` raised in the child (its type and message, in one line).
        """
        self.wait_ready()
        try:
            self.conn.send_bytes(pickle.dumps((fn, args)))
        except OSError:
            self.kill()
            raise ChildLost(describe_exit(self.proc.returncode)) from None
        failed = None
        while True:
            until = deadline()
            msg = self._recv(until)
            if msg is None:
                if time.monotonic() > until:
                    self.kill()
                    raise ChildTimedOut("the call passed its deadline; its process was killed")
                continue
            if msg[0] == _DONE:
                if failed is not None:
                    raise RuntimeError(failed)
                return
            if msg[0] == _FAILED:
                failed = msg[1]
                continue
            on_message(msg)


def _inherited() -> tuple[dict[str, str], list[str]]:
    """What a child takes from this process when it starts: the environment and ``sys.path``."""
    return dict(os.environ), list(sys.path)


class ChildPool:
    """Idle children of this process, one per concurrent caller, started when first needed."""

    def __init__(self, preload: Sequence[str] = ()):
        self.preload = tuple(preload)
        self.lock = threading.Lock()
        self.idle: list[Child] = []
        atexit.register(self.close)

    @contextlib.contextmanager
    def lease(self) -> Iterator[Child]:
        """An idle live child (or a fresh one) for one call; given back to the pool if it survives.

        An idle child started with another environment or ``sys.path`` than this process has now
        (changed since: a plugin folder, ``AUV_PLUGIN_LIBRARY``) is ended, not reused.
        """
        now = _inherited()
        with self.lock:
            child = None
            while self.idle and child is None:
                c = self.idle.pop()
                if c.alive() and c.inherited == now:
                    child = c
                else:
                    c.kill()
        if child is None:
            child = Child(self.preload)
        try:
            yield child
        except BaseException:
            child.kill()  # a call that did not end cleanly: its child may still be busy
            raise
        if child.alive():
            with self.lock:
                self.idle.append(child)

    def close(self) -> None:
        """Kills every idle child."""
        with self.lock:
            idle, self.idle = self.idle, []
        for c in idle:
            c.kill()


# ------------------------------------------------------------------------------------------
# the child's side


def die_with_parent(parent: int) -> None:
    """Asks the kernel to kill this process when its parent dies (Linux), then checks the parent.

    Used by this module's children and by a local sweep's worker processes.
    """
    with contextlib.suppress(OSError, AttributeError):  # not Linux: the idle loop's EOF remains
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:
        os._exit(0)


def child_main() -> None:
    """The child's loop (``argv``: socket fd, parent pid, modules to import): one call at a time."""
    fd, parent, preload = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3:]
    die_with_parent(parent)
    # a child inherits the signal mask of the thread that started it (a Dask worker's task thread
    # blocks SIGALRM, which stops a run at its limit): cleared, so the limits work as in a process
    signal.pthread_sigmask(signal.SIG_SETMASK, ())
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides; it kills this process
    conn = multiprocessing.connection.Connection(fd)
    for name in preload:
        __import__(name)
    conn.send((_READY,))
    while True:
        try:
            data = conn.recv_bytes()
        except (EOFError, OSError):
            os._exit(0)
        try:
            fn, args = pickle.loads(data)
            fn(*args, conn.send)
        except Exception as exc:  # noqa: BLE001 (reported to the caller in one line)
            conn.send((_FAILED, f"{type(exc).__name__}: {exc}"))
        conn.send((_DONE,))
