"""Running many scenario runs on supervised local workers or a Dask cluster, losing nothing.

* Every run is independent and deterministic, so the results (time series and metrics) are the
  same whatever the number of workers, the engine or the executor.
* A run's own failure (it diverges, produces NaN, its controller or plant raises, or it exceeds
  its wall-clock limit) is recorded as failed with its reason (in its ``summary.json``); the
  other runs go on.
* Infrastructure failures (a worker process killed by the OOM killer or ``kill -9``, a crash of
  the interpreter, a lost Dask worker) are not the run's fault: the unfinished runs are retried on
  a fresh worker, one per worker, up to ``retries`` times; only a run that kills its worker every
  time is recorded as failed, named as the culprit. ``workers=1`` runs in one supervised worker
  process too, so a crash cannot end the sweep.
* A run is complete when its ``summary.json`` holds a status and its files match the sizes and
  checksums recorded there. Starting a sweep again skips complete runs and recomputes damaged
  ones; files are written atomically (see :mod:`auv_env.runs.outputs`).
* A results file that cannot be written (disk full, read-only or failing disk) is the
  infrastructure's failure too, never the run's: the sweep stops (:class:`WriteFailed`) with
  nothing recorded for that run, and running it again finishes it.
* SIGTERM and SIGINT stop the whole process tree (:class:`Interrupted`); workers also exit when
  their parent dies (``PR_SET_PDEATHSIG`` and a parent check).

Execution: each worker receives a batch of specs and runs it with an engine function
``engine(specs, on_result, run_progress=None)``: ``pool`` is a loop over :func:`_simulate` (one
run at a time), ``batch`` is ``auv_env.runs.engine.simulate_batch`` (runs stepped together), used when
that module is available. The worker writes each run's files as it ends (``on_result``), so a
batch killed at its deadline keeps the runs it finished; the others are retried one per worker,
so that only the culprit is recorded as timed out.

Dask: ``scheduler`` is the address of a ``dask.distributed`` scheduler (``tcp://host:port``); its
workers need this package importable. They send each run's results back and this process writes
the files, so the cluster needs no shared file system.
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import functools
import math
import multiprocessing
import multiprocessing.connection
import os
import pathlib
import shutil
import signal
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

# imported here, before any clock starts, so that forked workers inherit them and a fresh worker's
# imports are not a run's time
import auv_env.plants.mujoco6dof  # noqa: F401
import auv_env.plants.reduced3  # noqa: F401
from auv_env.core import mujoco_timer
from auv_env.runs import engine, isolated, outputs
from auv_env.runs import index as run_index
from auv_env.runs.engine import simulate_batch
from auv_env.runs.frozen_heap import frozen_heap
from auv_env.runs.interrupts import RunTimeout, SchedulerLost, WriteFailed, signals_raise
from auv_env.scenario import build, cost
from auv_env.scenario.sweep import RunSpec
from auv_env.task import verdict as verdict_lib

ENGINES = ("batch", "pool")
#: runs per batch of the ``batch`` engine (the ``pool`` engine takes one run at a time): the fastest
#: size measured (per CPU second, 20 s runs at 10 ms: 254x at 64, 274x at 128, 304x at 256;
#: ``benchmarks/batch_memory.py``); a worker's memory does not grow with the runs' duration
DEFAULT_BATCH_SIZE = 256
#: retries of a run whose worker died (so a run is tried at most ``1 + DEFAULT_RETRIES`` times alone)
DEFAULT_RETRIES = 2
#: a hard deadline this much after the soft one (the run's limit) kills a worker that did not stop
KILL_GRACE_S = 2.0
#: seconds between a worker's heartbeats (its engine's progress reports) when no one shows progress
HEARTBEAT_S = 0.5
#: a worker reports its written runs together, in one message of at most this many runs, sent when
#: it is full, when the first run in it has waited :data:`RESULTS_WAIT_S`, and before any other
#: message (a message per run cost a 1 s run 0.1-0.3 ms of pickling and process switches)
RESULTS_PER_MESSAGE = 64
#: the longest time [s] a written run waits in its worker before the parent hears of it
RESULTS_WAIT_S = 0.2
#: the longest wall-clock limit [s] (about 31.7 years): a longer one, ``inf`` included, is this one,
#: since the OS timers behind a limit (SIGALRM's ``setitimer``, a thread's join) overflow above ~1e9 s
MAX_LIMIT_S = 1e9

Engine = Callable[..., None]


def default_workers() -> int:
    """One worker per core available to this process."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover (not Linux)
        return max(1, os.cpu_count() or 1)


def timeout_of(spec: RunSpec, override: float | None = None) -> float:
    """The wall-clock limit of one run [s]: ``override``, else the scenario's, else derived.

    See :func:`auv_env.scenario.cost.default_run_timeout` for the derived limit.
    """
    limit = float(override) if override is not None else cost.run_timeout(spec.settings)
    return clamp_limit(limit)


def clamp_limit(limit: float) -> float:
    """``limit`` [s] capped at :data:`MAX_LIMIT_S` (``inf`` too), so that no OS timer overflows."""
    return min(float(limit), MAX_LIMIT_S)


# ------------------------------------------------------------------------------------------
# one run


def _timeout_text(limit: float) -> str:
    return f"timeout: the run exceeded its wall-clock limit of {limit:.6g} s (limits.run_timeout)"


def _simulate(
    spec: RunSpec,
    run_progress: Callable[[float, float], None] | None = None,
    deadline: float | None = None,
    limit: float | None = None,
    run_observer: Any = None,
) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """Runs one spec: (summary, columns or None). Never raises for a failing run.

    Args:
        spec: the run.
        run_progress: called with (simulated time done, duration) [s] during the run.
        deadline: ``time.monotonic()`` after which the run stops with a timeout (checked whenever
            the runner reports progress, about 200 times per run), or None.
        limit: the wall-clock limit behind ``deadline`` [s], for the message.
        run_observer: called with each block of new rows (see ``auv_env.loop.runner.run_closed_loop``),
            e.g. a live Rerun stream, or None.
    """
    settings = spec.settings
    last = [0.0]

    def progress(done: float, total: float) -> None:
        last[0] = done
        if deadline is not None and time.monotonic() > deadline:
            raise RunTimeout(_timeout_text(limit if limit is not None else math.nan))
        if run_progress is not None:
            run_progress(done, total)

    try:
        # the observer only when there is one: build.run's two-argument form stays the common call
        extra = {"observer": run_observer} if run_observer is not None else {}
        result = build.run(settings, progress=progress, **extra)
    except RunTimeout as exc:
        return engine.summarize(spec, None, exc, error=str(exc), failed_at=last[0])
    except Exception as exc:  # a run that raises is recorded, not propagated
        return engine.summarize(spec, None, exc)
    return engine.summarize(spec, result)


def _failed_summary(spec: RunSpec, error: str, failed_at: float | None = None) -> dict[str, Any]:
    return outputs.make_summary(
        run_id=spec.run_id,
        settings=spec.settings,
        swept=spec.swept,
        source=spec.source,
        status="failed",
        error=error,
        failed_at=failed_at,
        metrics={},
        wall_time_s=None,
        real_time_factor=None,
        timeseries=False,
        overrides=spec.overrides,
    )


def write_failure_text(exc: OSError) -> str:
    """An OSError of a write, in one line: its reason and the file (``No space left on device: f``)."""
    why = exc.strerror or str(exc) or type(exc).__name__
    return f"{why}: {exc.filename}" if getattr(exc, "filename", None) else why


def _write_failed_text(run_id: str, out: pathlib.Path, why: str) -> str:
    return (
        f"could not write the results of {run_id} into {out} ({why}); the sweep stopped and "
        "recorded nothing for that run; complete runs are kept (free space, then run the same "
        "command again)"
    )


def _write(
    out: pathlib.Path,
    spec: RunSpec,
    summary: dict[str, Any],
    columns: dict | None,
    timeseries_bytes: bytes | None = None,
    sync: bool = True,
) -> dict[str, Any]:
    """:func:`outputs.write_run` in this process (the summary without its settings, as a sweep keeps it).

    An OSError (a disk full) stops the sweep.

    Raises:
        WriteFailed: the files could not be written (nothing is recorded for the run).
    """
    try:
        return outputs.write_run(
            out, spec.run_id, summary, columns, timeseries_bytes=timeseries_bytes, sync=sync,
            with_settings=False,
        )  # fmt: skip
    except OSError as exc:
        raise WriteFailed(_write_failed_text(spec.run_id, out, write_failure_text(exc))) from None


def execute(
    spec: RunSpec, out_dir: str, run_progress: Callable[[float, float], None] | None = None
) -> dict[str, Any]:
    """Runs one spec in this process and writes its files into ``out_dir``; returns its summary.

    ``run_progress`` is called with (simulated time done, duration) [s] during the run. No wall-clock
    limit and no isolation: :func:`run_many` provides those.
    """
    summary, columns = _simulate(spec, run_progress)
    return outputs.write_run(out_dir, spec.run_id, summary, columns)


# ------------------------------------------------------------------------------------------
# engines


#: how often a run's alarm fires again after its limit while the run goes on [s]
ALARM_REPEAT_S = 0.1


@contextlib.contextmanager
def _alarm(limit: float | None) -> Iterator[None]:
    """SIGALRM armed to raise :class:`RunTimeout` after ``limit`` s (main thread only) while inside.

    Armed inside the block's own ``try``: an alarm that fires at once (a limit of a nanosecond) is
    raised from the ``with`` statement, where the caller's ``except RunTimeout`` is, and the
    previous handler is back whatever happens. The alarm fires again every
    :data:`ALARM_REPEAT_S` while the block goes on: Python runs a signal's handler wherever the
    main thread is, and an exception raised in a finalizer (a ``__del__``, a weak reference's
    callback, which the collector may run at any moment) is printed and dropped, so a single
    alarm could be lost and the run go on with no limit.
    """
    if limit is None or threading.current_thread() is not threading.main_thread():
        yield
        return

    def on_alarm(signum: int, frame: Any) -> None:
        raise RunTimeout(_timeout_text(limit))

    previous = signal.signal(signal.SIGALRM, on_alarm)
    try:
        signal.setitimer(signal.ITIMER_REAL, clamp_limit(limit), ALARM_REPEAT_S)
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def simulate_pool(
    specs: Sequence[RunSpec],
    on_result: Callable[[RunSpec, dict, dict | None], None],
    *,
    run_progress: Callable[[float, float], None] | None = None,
    limits: Sequence[float] | None = None,
    run_observer: Any = None,
) -> None:
    """The ``pool`` engine: the runs one after the other, each with its own wall-clock limit.

    Args:
        specs: the runs.
        on_result: called with (spec, summary, columns) as each run ends.
        run_progress: called with (simulated time done, duration) [s] during each run.
        limits: each run's wall-clock limit [s] (None: none). The limit interrupts a controller
            that sleeps (SIGALRM, main thread) and a loop that reports progress.
        run_observer: passed to each run (see :func:`_simulate`).
    """
    for i, spec in enumerate(specs):
        limit = limits[i] if limits is not None else None
        deadline = time.monotonic() + limit if limit is not None else None
        try:
            with _alarm(limit):
                summary, columns = _simulate(spec, run_progress, deadline, limit, run_observer)
        except RunTimeout as exc:  # the alarm arrived outside the run's own try
            summary, columns = _failed_summary(spec, str(exc)), None
        on_result(spec, summary, columns)


def resolve_engine(engine: str) -> tuple[str, Engine]:
    """The engine function for ``engine`` (``batch`` or ``pool``), and the name actually used.

    Raises:
        ValueError: an unknown engine name.
    """
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if engine == "batch":
        return "batch", simulate_batch
    return "pool", simulate_pool


def _run_engine(
    name: str,
    fn: Engine,
    specs: Sequence[RunSpec],
    on_result: Callable[[RunSpec, dict, dict | None], None],
    limits: Sequence[float],
    run_progress: Callable[[float, float], None] | None,
) -> None:
    if name == "pool":
        fn(specs, on_result, run_progress=run_progress, limits=limits)
        return
    # the batch engine steps its runs together: a limit applies to a batch of one run (the
    # supervisor gives a batch of several a deadline and retries its unfinished runs alone)
    try:
        with _alarm(limits[0] if len(specs) == 1 else None):
            fn(specs, on_result, run_progress=run_progress)
    except RunTimeout as exc:
        on_result(specs[0], _failed_summary(specs[0], str(exc)), None)


# ------------------------------------------------------------------------------------------
# supervised local workers


def _worker_main(
    conn: Any,
    parent: int,
    out_dir: str,
    engine: str,
    want_progress: bool,
    known: Sequence[RunSpec] = (),
) -> None:
    """A worker: runs the batches it receives, writes each run's files as it ends, reports back.

    ``known``: the sweep's specs as the worker was forked with them; a batch of those comes as
    their positions in it (a batch of others, or of a spawned worker's, as the specs themselves).
    """
    isolated.die_with_parent(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides; it kills this process
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    mujoco_timer.switch_off()  # this process is the sweep's own: no profiler clock in every step
    name, fn = resolve_engine(engine)
    if name == "batch":  # the compiled models stay with the worker, from one batch to the next
        fn = functools.partial(fn, models={}, spool=out_dir)  # series written as the batch goes
    last = [0.0]
    # the progress reports are also the heartbeat the parent's stall deadline watches
    every = 0.1 if want_progress else HEARTBEAT_S
    written_runs: list[tuple[str, dict]] = []  # reported together (RESULTS_PER_MESSAGE)
    first_written = [0.0]

    def report_written() -> None:
        if written_runs:
            conn.send(("results", written_runs.copy()))
            written_runs.clear()

    def send(msg: tuple) -> None:
        """Sends ``msg`` after the written runs not yet reported (the parent sees them in order)."""
        report_written()
        conn.send(msg)

    def progress(done: float, total: float) -> None:
        now = time.monotonic()
        waited = bool(written_runs) and now - first_written[0] > RESULTS_WAIT_S
        if waited or now - last[0] > every or (want_progress and done >= total):
            last[0] = now
            send(("progress", done, total))

    while True:
        while not conn.poll(1.0):
            if os.getppid() != parent:
                os._exit(0)
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            os._exit(0)
        if msg is None:
            os._exit(0)
        specs, limits = msg
        if isinstance(specs, _Known):
            specs = [known[i] for i in specs.at]

        def on_result(spec: RunSpec, summary: dict, columns: dict | None) -> None:
            signal.setitimer(signal.ITIMER_REAL, 0)  # no timeout while writing
            try:
                written = outputs.write_run(
                    out_dir, spec.run_id, summary, columns, sync=False, with_settings=False
                )
            except OSError as exc:  # the disk's failure, not the run's: the parent stops the sweep
                send(("write_failed", spec.run_id, write_failure_text(exc)))
                return
            except Exception as exc:  # noqa: BLE001 (a write that fails is reported with its reason)
                send(("write_error", spec.run_id, f"{type(exc).__name__}: {exc}"))
                return
            now = time.monotonic()
            if not written_runs:
                first_written[0] = now
            written_runs.append((spec.run_id, written))
            if len(written_runs) >= RESULTS_PER_MESSAGE or now - first_written[0] > RESULTS_WAIT_S:
                report_written()

        try:
            _run_engine(name, fn, specs, on_result, limits, progress)
        except Exception as exc:  # noqa: BLE001 (the engine itself failed: the parent retries alone)
            send(("engine_error", f"{type(exc).__name__}: {exc}"))
        send(("done",))


@dataclasses.dataclass
class _Task:
    specs: list[RunSpec]
    alone: bool  # a retry of one run (after its batch's worker died or timed out)


@dataclasses.dataclass(frozen=True)
class _Known:
    """A batch of specs a forked worker has: their positions in the sweep's specs."""

    at: list[int]


class _Worker:
    def __init__(
        self,
        ctx: Any,
        out: pathlib.Path,
        engine: str,
        want_progress: bool,
        known: Sequence[RunSpec] = (),
        positions: Mapping[int, int] | None = None,
    ):
        """A worker process; forked, it starts with the sweep's specs ``known`` (``positions``: by id).

        ``positions`` maps the id of each spec of ``known`` to its place there; ``known`` holds them
        alive, so an id found there is that spec.
        """
        self.conn, child = ctx.Pipe()
        # a forked worker inherits the specs (not pickled): its batches are sent as their positions
        self.positions = positions if positions is not None and ctx.get_start_method() == "fork" else None
        known = known if self.positions is not None else ()
        self.proc = ctx.Process(
            target=_worker_main,
            args=(child, os.getpid(), str(out), engine, want_progress, known),
            daemon=True,
        )
        self.proc.start()
        child.close()
        self.task: _Task | None = None
        self.pending: dict[str, RunSpec] = {}
        self.limits: dict[str, float] = {}
        self.limit = 0.0
        self.started = self.seen = 0.0

    def assign(self, task: _Task, limits: list[float]) -> None:
        self.task = task
        self.pending = {s.run_id: s for s in task.specs}
        self.limits = {s.run_id: x for s, x in zip(task.specs, limits, strict=True)}
        self.limit = sum(limits)
        self.started = self.seen = time.monotonic()
        at = [self.positions.get(id(s)) for s in task.specs] if self.positions is not None else [None]
        # the specs' positions where the worker has them all (not their pickle), else the specs
        sent: Any = task.specs if None in at else _Known(at)  # type: ignore[arg-type]
        self.conn.send((sent, limits))

    def deadline(self) -> float:
        """When the task is overdue: its runs' summed limits; for a batch, also a stall.

        A batch of several runs that reports no progress and no result for as long as the longest
        limit of its unfinished runs is stuck: it is found within about one run's limit, not the
        sum of them (its unfinished runs are then retried alone, which does not count against them).
        """
        if self.task is None:
            return math.inf
        hard = self.started + self.limit + KILL_GRACE_S
        if len(self.task.specs) == 1 or not self.pending:
            return hard
        return min(hard, self.seen + max(self.limits[r] for r in self.pending) + KILL_GRACE_S)

    def kill(self) -> None:
        if self.proc.is_alive():
            with contextlib.suppress(OSError):
                os.kill(self.proc.pid, signal.SIGKILL)
        self.proc.join(5)
        self.conn.close()

    def stop(self) -> None:
        """Ends an idle worker by its own exit (told there is no more work), else kills it.

        A process that exits (not killed) lets a tool that watches it finish its work: callgrind
        writes the worker's counts (``benchmarks/sweep_instructions.py``). A worker that has not
        exited within :data:`KILL_GRACE_S`, or a busy one, is killed.
        """
        if self.task is None and self.proc.is_alive():
            with contextlib.suppress(OSError):
                self.conn.send(None)
                self.proc.join(KILL_GRACE_S)
        self.kill()


class _Supervisor:
    """Hands batches to worker processes, watches their deadlines, replaces the dead."""

    def __init__(
        self,
        out: pathlib.Path,
        n: int,
        engine: str,
        limit_of: Callable[[RunSpec], float],
        retries: int,
        done: Callable[[RunSpec, dict[str, Any]], None],
        run_progress: Callable[[float, float], None] | None,
        notes: list[str],
    ):
        if "fork" in multiprocessing.get_all_start_methods():
            # fork: workers inherit the imported modules (MuJoCo, dm_control, the plugin registration,
            # the plants: all imported by this module) instead of importing them anew (about 2 s
            # per worker with spawn)

            self.ctx = multiprocessing.get_context("fork")
        else:  # pragma: no cover (not Linux)
            self.ctx = multiprocessing.get_context("spawn")
        self.out, self.n, self.engine = out, n, engine
        self.limit_of, self.retries, self.done = limit_of, retries, done
        self.run_progress, self.notes = run_progress, notes
        self.queue: collections.deque[_Task] = collections.deque()
        self.workers: list[_Worker] = []
        self.known: list[RunSpec] = []  # the sweep's specs, which a forked worker starts with
        self.positions: dict[int, int] = {}  # their positions there, by id
        self.deaths: dict[str, list[str]] = collections.defaultdict(list)

    def run(self, batches: list[list[RunSpec]]) -> None:
        self.queue.extend(_Task(b, alone=False) for b in batches)
        self.known = [s for b in batches for s in b]
        self.positions = {id(s): i for i, s in enumerate(self.known)}
        # the specs and modules out of the collector's traversals, here and in the forked workers
        with frozen_heap():
            try:
                while self.queue or any(w.task is not None for w in self.workers):
                    self._start_tasks()
                    self._wait()
            finally:  # idle workers told to end (the sweep is done), busy ones (it was stopped) killed
                for w in self.workers:
                    w.stop()
                self.workers.clear()

    def _start_tasks(self) -> None:
        for w in [w for w in self.workers if w.task is None and not w.proc.is_alive()]:
            w.kill()  # died while idle (killed from outside): replaced below
            self.workers.remove(w)
        idle = [w for w in self.workers if w.task is None]
        while self.queue and (idle or len(self.workers) < self.n):
            if idle:
                w = idle.pop()
            else:
                w = _Worker(
                    self.ctx, self.out, self.engine, self.run_progress is not None, self.known, self.positions
                )
                self.workers.append(w)
            task = self.queue.popleft()
            try:
                w.assign(task, [self.limit_of(s) for s in task.specs])
            except OSError:  # the worker died before it could take the task: a fresh one takes it
                self.queue.appendleft(task)
                w.kill()
                self.workers.remove(w)

    def _wait(self) -> None:
        busy = [w for w in self.workers if w.task is not None]
        timeout = max(0.0, min(w.deadline() for w in busy) - time.monotonic()) if busy else 0.0
        ready = multiprocessing.connection.wait(
            [w.conn for w in busy] + [w.proc.sentinel for w in busy], timeout=min(timeout, 1.0)
        )
        for w in busy:
            if w.conn in ready:
                self._drain(w)
        now = time.monotonic()
        for w in list(self.workers):
            if w.task is None:
                continue
            if not w.proc.is_alive():
                self._drain(w)
                if w.task is not None:
                    self._lost(w, isolated.describe_exit(w.proc.exitcode), timed_out=False)
            elif now > w.deadline():
                self._drain(w)
                if w.task is not None:
                    self._lost(w, "deadline", timed_out=True)

    def _drain(self, w: _Worker) -> None:
        """Handles every message the worker sent (also those left by a worker that died since)."""
        while True:
            try:
                if not w.conn.poll(0):
                    return
                msg = w.conn.recv()
            except (EOFError, OSError):
                return
            kind = msg[0]
            w.seen = time.monotonic()  # any message: the worker's batch is moving
            if kind == "progress":
                if self.run_progress is not None:
                    self.run_progress(msg[1], msg[2])
            elif kind == "results":  # runs written and committed by the worker, in order
                for run_id, written in msg[1]:
                    spec = w.pending.pop(run_id, None)
                    if spec is not None:
                        self.done(spec, written)
            elif kind == "write_error":
                spec = w.pending.pop(msg[1], None)
                if spec is not None:
                    self._record(spec, _failed_summary(spec, f"could not write the results: {msg[2]}"))
            elif kind == "write_failed":
                raise WriteFailed(_write_failed_text(msg[1], self.out, msg[2]))
            elif kind == "engine_error":
                self.notes.append(f"engine error, runs retried alone: {msg[1]}")
            elif kind == "done":
                task, unfinished = w.task, list(w.pending.values())
                w.task, w.pending = None, {}
                if unfinished:  # an engine that did not report every run: retry them alone
                    assert task is not None
                    self._retry(unfinished, task, "the engine returned without this run's result")

    def _record(self, spec: RunSpec, summary: dict[str, Any]) -> None:
        summary = _write(self.out, spec, summary, None)
        self.done(spec, summary)

    def _lost(self, w: _Worker, why: str, timed_out: bool) -> None:
        """A worker died or passed its deadline with runs unfinished."""
        task, unfinished, limit = w.task, list(w.pending.values()), w.limit
        assert task is not None
        w.kill()
        self.workers.remove(w)
        if timed_out and len(task.specs) == 1:  # the run's own failure
            spec = task.specs[0]
            self._record(spec, _failed_summary(spec, _timeout_text(limit) + "; its worker was killed"))
            return
        self._retry(unfinished, task, why)

    def _retry(self, unfinished: list[RunSpec], task: _Task, why: str) -> None:
        if len(task.specs) > 1:
            # which run is to blame is not known: each is tried alone, and this try does not count
            self.queue.extendleft(_Task([s], alone=True) for s in reversed(unfinished))
            return
        for spec in unfinished:
            self.deaths[spec.run_id].append(why)
            if len(self.deaths[spec.run_id]) <= self.retries:
                self.queue.appendleft(_Task([spec], alone=True))
                continue
            tries = len(self.deaths[spec.run_id])
            error = (
                f"worker died: this run killed its worker process each of the {tries} times it ran alone "
                f"({why}); the run is the culprit (a crash in its controller or plant, or out of memory)"
            )
            self._record(spec, _failed_summary(spec, error))


# ------------------------------------------------------------------------------------------
# Dask


def execute_remote(
    specs: Sequence[RunSpec] | RunSpec, limits: Sequence[float] | None = None, engine: str = "pool"
) -> list[tuple[str, dict[str, Any] | None, bytes | None]]:
    """Runs a batch as a cluster worker does; returns (run id, summary, Parquet bytes) per run.

    The batch runs in a child process of this one (:mod:`auv_env.runs.isolated`, reused from one
    batch to the next), with the local workers' limits: a run alone past its limit (plus
    :data:`KILL_GRACE_S`) has its child killed and is recorded as timed out, so it uses no CPU
    afterwards; a run still unfinished in a batch of several at the batch's deadline (its summed
    limits, or a stall as long as the longest limit of its unfinished runs) is reported with a
    None summary, and the client retries it alone.

    Raises:
        auv_env.runs.isolated.ChildLost: the child died (a crash, out of memory): an
            infrastructure failure, which the client retries.
    """
    return _execute_in_child(specs, limits, engine)


def _remote_task(
    specs: Sequence[RunSpec], limits: Sequence[float], engine: str
) -> list[tuple[str, dict[str, Any] | None, bytes | None]]:
    """What the client submits to a Dask worker: :func:`execute_remote`."""
    return _execute_in_child(specs, limits, engine)


def _execute_in_child(
    specs: Sequence[RunSpec] | RunSpec, limits: Sequence[float | None] | None, engine: str
) -> list[tuple[str, dict[str, Any] | None, bytes | None]]:
    """:func:`execute_remote`: the batch in a pooled child, its deadline watched here."""
    specs = [specs] if isinstance(specs, RunSpec) else list(specs)
    limits = list(limits) if limits is not None else [None] * len(specs)
    pending = {s.run_id: x for s, x in zip(specs, limits, strict=True)}
    results: dict[str, tuple[dict[str, Any], bytes | None]] = {}
    clock: dict[str, float | None] = {"sent": None, "started": None, "seen": None, "ending": None}

    def on_message(msg: tuple) -> None:
        now = clock["seen"] = time.monotonic()
        if msg[0] == "started":  # the warm-up is done: the runs' clock starts
            clock["started"] = now
        elif msg[0] == "ending":  # a run ended (past its limit, maybe): its results are encoded
            clock["ending"] = now
        elif msg[0] == "result":
            results[msg[1]] = (msg[2], msg[3])
            pending.pop(msg[1], None)

    def deadline() -> float:
        if clock["sent"] is None:
            clock["sent"] = time.monotonic()
        if any(x is None for x in limits):
            return math.inf
        total = clamp_limit(sum(x for x in limits if x is not None))
        if clock["started"] is None:  # a fresh child's warm-up (its first model, the registries)
            return clock["sent"] + total + _SETUP_S
        start = clock["started"]
        hard = start + total + KILL_GRACE_S
        if clock["ending"] is not None:  # a run that stopped is not killed while its files are encoded
            hard = max(hard, clock["ending"] + _SETUP_S)
        if len(specs) == 1 or not pending:
            return hard
        # a batch that reports nothing for as long as the longest limit of its unfinished runs is stuck
        seen = clock["seen"] or start
        return min(hard, seen + max(x for x in pending.values() if x is not None) + KILL_GRACE_S)

    why = None
    with _CHILDREN.lease() as child:
        try:
            child.call(_child_batch, (specs, limits, engine), on_message, deadline)
        except isolated.ChildTimedOut:
            why = "timeout"
        except RuntimeError as exc:  # the engine itself failed: runs alone, or this one recorded
            why = f"the engine failed: {exc}"
    out: list[tuple[str, dict[str, Any] | None, bytes | None]] = []
    for spec, limit in zip(specs, limits, strict=True):
        if spec.run_id in results:
            out.append((spec.run_id, *results[spec.run_id]))
        elif len(specs) > 1:
            out.append((spec.run_id, None, None))  # the client retries it alone
        elif why == "timeout":
            text = _timeout_text(limit if limit is not None else math.nan) + "; its process was killed"
            out.append((spec.run_id, _failed_summary(spec, text), None))
        else:
            error = why or "the engine returned without this run's result"
            out.append((spec.run_id, _failed_summary(spec, error), None))
    return out


def _child_batch(
    specs: list[RunSpec], limits: list[float | None], engine: str, send: Callable[[tuple], None]
) -> None:
    """A batch in the child process: ``started`` after the warm-up, heartbeats, each run's result.

    The child runs it in its main thread, so the local workers' limits apply as they do there
    (SIGALRM for a run that sleeps, the progress check for a loop).
    """
    mujoco_timer.switch_off()  # this child is the sweep's own: no profiler clock in every step
    _warm_up(specs[0])
    send(("started",))
    name, fn = resolve_engine(engine)
    last = [time.monotonic()]

    def progress(done: float, total: float) -> None:
        now = time.monotonic()
        if now - last[0] > HEARTBEAT_S:
            last[0] = now
            send(("progress",))

    def on_result(spec: RunSpec, summary: dict, columns: dict | None) -> None:
        signal.setitimer(signal.ITIMER_REAL, 0)  # no timeout while encoding
        send(("ending", spec.run_id))
        logging = spec.settings.get("logging")
        data = outputs.encode_timeseries(columns, spec.run_id, logging) if columns is not None else None
        send(("result", spec.run_id, summary, data))

    if name == "pool":
        _run_engine(name, fn, specs, on_result, limits, progress)
        return
    spool = tempfile.mkdtemp(prefix="auv-series-")  # the batch engine's series, written as it goes
    try:
        _run_engine(name, functools.partial(fn, spool=spool), specs, on_result, limits, progress)
    finally:
        shutil.rmtree(spool, ignore_errors=True)


_WARM: set[str] = set()
#: seconds a child's warm-up (see :func:`_warm_up`), or the encoding of a run's results that ended,
#: may take beyond the limits before the child is killed
_SETUP_S = 60.0
#: this process's child processes for Dask batches, one per thread running them
_CHILDREN = isolated.ChildPool(preload=("auv_env.runs.batch", "pyarrow.parquet"))


def _warm_up(spec: RunSpec) -> None:
    """Builds one run's objects once per worker process and plant kind, before any clock starts.

    A fresh cluster worker's first run otherwise pays for reading the model, the controller
    registry and first calls into the libraries, which on a loaded machine can exceed a short limit.
    """
    kind = spec.settings["plant"]["kind"]
    if kind in _WARM:
        return

    with contextlib.suppress(Exception):  # a run that cannot be built fails in its own right later
        build.make_run(spec.settings)
    _WARM.add(kind)


def check_scheduler(address: str, timeout: float = 3.0) -> None:
    """Checks that a Dask scheduler answers at ``address`` (``tcp://host:port``).

    Raises:
        ValueError: a malformed address, nothing listening there, or no scheduler answering within
            ``timeout`` seconds (one line, naming the address).
    """
    import socket
    import urllib.parse

    u = urllib.parse.urlsplit(address if "://" in address else f"tcp://{address}")
    if u.scheme not in ("tcp", "tls"):  # inproc://, ucx://: left to Dask
        return
    try:
        port = u.port
    except ValueError:
        port = None
    if not u.hostname or port is None or u.path not in ("", "/"):
        raise ValueError(f"--scheduler {address}: not a scheduler address; expected tcp://host:port")
    try:
        with socket.create_connection((u.hostname, port), timeout=timeout):
            pass
    except OSError as e:
        why = e.strerror or type(e).__name__
        raise ValueError(f"--scheduler {address}: cannot connect ({why})") from None
    if u.scheme == "tls":
        return
    import asyncio

    from distributed.comm.core import CommClosedError, connect

    async def handshake() -> None:
        comm = await connect(address if "://" in address else f"tcp://{address}", timeout=timeout)
        try:
            await comm.write({"op": "identity"})
            reply = await asyncio.wait_for(comm.read(), timeout)
        finally:
            await comm.close()
        if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
            raise OSError("it is not a Dask scheduler")

    try:
        asyncio.run(asyncio.wait_for(handshake(), timeout + 1))
    except (OSError, CommClosedError, asyncio.TimeoutError, TimeoutError) as e:
        why = str(e) or "no answer"
        if isinstance(e, asyncio.TimeoutError | TimeoutError):
            why = f"no answer within {timeout:g} s"
        raise ValueError(f"--scheduler {address}: no Dask scheduler answered ({why})") from None


def _run_dask(
    batches: list[list[RunSpec]],
    out: pathlib.Path,
    scheduler: str,
    engine: str,
    limit_of: Callable[[RunSpec], float],
    retries: int,
    done: Callable[[RunSpec, dict], None],
    notes: list[str],
) -> None:
    from dask.distributed import Client, as_completed

    def write(spec: RunSpec, summary: dict[str, Any], data: bytes | None) -> None:
        done(spec, _write(out, spec, summary, None, data, sync=False))

    deaths: dict[str, int] = collections.defaultdict(int)
    with Client(scheduler, set_as_default=False, timeout="10s") as client:
        futures: dict[Any, list[RunSpec]] = {}
        seq = iter(range(1 << 62))

        def submit(specs: list[RunSpec]) -> Any:
            key = f"auv-{specs[0].run_id}-{len(specs)}-{next(seq)}"
            fut = client.submit(
                _remote_task, specs, [limit_of(s) for s in specs], engine, key=key, pure=False, retries=0
            )
            futures[fut] = specs
            return fut

        ac = as_completed([submit(b) for b in batches], loop=client.loop)
        try:
            for fut in ac:
                specs = futures.pop(fut)
                try:
                    results = fut.result()
                except Exception as exc:  # noqa: BLE001 (never the run's own: execute_remote catches those)
                    if client.status not in ("running", "connecting") or "scheduler" in str(exc).lower():
                        raise SchedulerLost(
                            f"lost the Dask scheduler {scheduler} ({type(exc).__name__}: {exc})"
                        ) from None
                    if len(specs) > 1:
                        for s in specs:
                            ac.add(submit([s]))
                        continue
                    spec = specs[0]
                    deaths[spec.run_id] += 1
                    if deaths[spec.run_id] <= retries:
                        ac.add(submit([spec]))
                    else:
                        n = deaths[spec.run_id]
                        if isinstance(exc, isolated.ChildLost):  # its process on the worker died
                            error = (
                                f"worker died: this run killed its process on a Dask worker each of the "
                                f"{n} times it ran alone ({exc}); the run is the culprit (a crash in its "
                                "controller or plant, or out of memory)"
                            )
                        else:
                            error = (
                                f"worker died: this run lost its Dask worker each of the {n} times it "
                                f"ran alone ({type(exc).__name__}); the run is the culprit"
                            )
                        write(spec, _failed_summary(spec, error), None)
                    continue
                by_id = {s.run_id: s for s in specs}
                for rid, summary, data in results:
                    if summary is None:
                        ac.add(submit([by_id[rid]]))  # unfinished in a batch at its deadline: alone
                    else:
                        write(by_id[rid], summary, data)
                fut.release()
        except BaseException:
            with contextlib.suppress(Exception):
                client.cancel(list(futures))
            raise


# ------------------------------------------------------------------------------------------
# the batch


@dataclasses.dataclass
class BatchReport:
    """What a batch did.

    Attributes:
        summaries: every run's summary, in the order of the specs, as its summary.json holds it
            (NaN as None, inf as "inf"), without its ``settings`` (they stay in its summary.json;
            the spec holds them too).
        skipped: how many runs were already complete and not run again.
        failed: how many runs (skipped ones included) have status ``failed``.
        wall_time_s: wall-clock time of this batch [s].
        damaged: run ids found complete but with damaged files (recomputed).
        engine: the engine used (``batch`` or ``pool``; ``batch`` falls back to ``pool`` when
            ``auv_env.runs.engine`` is missing).
        notes: things worth telling the user (one line each).
    """

    summaries: list[dict[str, Any]]
    skipped: int
    failed: int
    wall_time_s: float
    damaged: list[str] = dataclasses.field(default_factory=list)
    engine: str = "pool"
    notes: list[str] = dataclasses.field(default_factory=list)


class _Progress:
    """A tqdm bar (runs done, verdict counts, failed, rate, time left), shown only after a few seconds."""

    def __init__(
        self, total: int, initial: int, failed: int, enabled: bool, delay: float = 2.0, verdicts: Any = ()
    ):
        self.failed = failed
        self.verdicts = collections.Counter(verdicts)  # counted as runs end: O(1) a run, not O(runs)
        self.bar = None
        if enabled and total:
            from tqdm import tqdm

            self.bar = tqdm(
                total=total,
                initial=initial,
                unit="run",
                delay=delay,
                file=sys.stderr,
                dynamic_ncols=True,
                desc="runs",
                smoothing=0.1,
            )
            self.bar.set_postfix_str(self.text(), refresh=False)

    def text(self) -> str:
        """The bar's counts: ``3 controlled, 2 lost, 0 surfaced, 0 diverged; 0 failed``."""
        return verdict_lib.counts_text(self.verdicts, self.failed)

    def update(self, summary: dict[str, Any]) -> None:
        if summary.get("status") != "ok":
            self.failed += 1
        self.verdicts[verdict_lib.of_summary(summary)] += 1
        if self.bar is not None:
            self.bar.set_postfix_str(self.text(), refresh=False)
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def completed_summary(out_dir: pathlib.Path, spec: RunSpec) -> dict[str, Any] | None:
    """The summary of ``spec``'s run if it is complete in ``out_dir`` (files verified), else None."""
    folder = outputs.run_dir(out_dir, spec.run_id)
    s = outputs.read_summary(folder)
    if s is None or s.get("run_id") != spec.run_id:
        return None
    if outputs.verify_run(folder, s) is not None:
        return None
    return s


def _entries(out: pathlib.Path) -> set[str]:
    """The names in the output folder (none where it is not there yet): one listing, not a look a run.

    On a fresh sweep of 2,000 runs, looking for each run's folder (its summary read twice) cost about
    40 us a run in the sweep process.
    """
    try:
        return set(os.listdir(out))
    except OSError:  # not there (or not readable: no run of it could be read either)
        return set()


def _batches(todo: list[RunSpec], size: int, workers: int) -> list[list[RunSpec]]:
    """``todo`` in batches of at most ``size``, small enough to keep every worker busy."""
    size = max(1, min(size, math.ceil(len(todo) / max(1, workers))))
    return [todo[i : i + size] for i in range(0, len(todo), size)]


@contextlib.contextmanager
def _start_writing(out: pathlib.Path) -> Iterator[None]:
    """Creates ``out`` and holds its sweep lock; a disk that cannot take the lock file stops here.

    Raises:
        WriteFailed: the folder or its lock file cannot be written (disk full, read-only).
        outputs.FolderBusyError: another sweep holds the lock.
    """
    with contextlib.ExitStack() as stack:
        try:
            out.mkdir(parents=True, exist_ok=True)
            stack.enter_context(outputs.sweep_lock(out))
        except OSError as exc:
            raise WriteFailed(
                f"{out}: cannot start writing there ({write_failure_text(exc)}); nothing was run "
                "(free space, then run the same command again)"
            ) from None
        yield


def run_many(
    specs: Sequence[RunSpec],
    out_dir: str | os.PathLike,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    rerun_failed: bool = False,
    force: bool = False,
    on_done: Callable[[dict[str, Any]], None] | None = None,
    progress_delay: float = 2.0,
    run_progress: Callable[[float, float], None] | None = None,
    engine: str = "batch",
    batch_size: int | None = None,
    run_timeout: float | None = None,
    retries: int = DEFAULT_RETRIES,
    run_observer: Any = None,
    verify: bool = False,
) -> BatchReport:
    """Runs every spec not already complete in ``out_dir``.

    Args:
        specs: the runs (ids unique).
        out_dir: output folder; each run writes ``out_dir/<run id>/``.
        workers: local worker processes (default: one per core). Ignored with ``scheduler``.
        scheduler: address of a Dask scheduler (``tcp://host:port``), or None for local workers.
        progress: show a progress bar (after a few seconds) on stderr.
        rerun_failed: run again the runs recorded as failed.
        force: run every spec, complete or not (a complete run's folder is replaced when the new
            run completes).
        on_done: called with each new summary as its run completes.
        progress_delay: seconds before the progress bar appears (short batches show none).
        run_progress: called with (simulated time done, duration) [s] during each run (local
            workers only; meant for a single run).
        engine: ``batch`` (runs stepped together by ``auv_env.runs.engine``, if available; else
            ``pool``) or ``pool`` (one run at a time per worker).
        batch_size: runs per batch (default: :data:`DEFAULT_BATCH_SIZE` for ``batch``, 1 for
            ``pool``).
        run_timeout: wall-clock limit of every run [s] (default: each run's ``limits.run_timeout``,
            or one derived from its predicted cost).
        retries: how many times a run whose worker died is retried alone before it is recorded as
            the culprit.
        run_observer: called with each block of new rows of every run (see
            ``auv_env.loop.runner.run_closed_loop``), e.g. a live Rerun stream. The runs then execute in
            this process, one after the other (the stream's connection lives here), with their
            wall-clock limits but without a worker's isolation. Ignored with ``scheduler``.
        verify: check every complete run's files against their recorded sizes and SHA-256 (else
            a run the sweep index holds counts as complete while its files keep the sizes and
            modification times the index records: see :mod:`auv_env.runs.index`).

    Returns:
        A :class:`BatchReport`.

    Raises:
        ValueError: ``workers`` < 1, ``batch_size`` < 1, ``run_timeout`` <= 0, ``retries`` < 0,
            an unknown engine, or duplicate run ids.
        outputs.FolderBusyError: another sweep is writing into ``out_dir``.
        Interrupted: SIGTERM or SIGINT (complete runs are kept; workers are stopped).
        SchedulerLost: the Dask scheduler went away (nothing recorded for the runs in flight).
        WriteFailed: a results file could not be written (disk full, read-only): nothing recorded
            for that run; the runs complete before it are kept.
    """
    if workers is not None and workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if batch_size is not None and batch_size < 1:
        raise ValueError(f"batch_size must be >= 1, got {batch_size}")
    if run_timeout is not None and not run_timeout > 0:  # NaN too
        raise ValueError(f"run_timeout must be > 0 [s], got {run_timeout}")
    if retries < 0:
        raise ValueError(f"retries must be >= 0, got {retries}")
    used_engine, _ = resolve_engine(engine)
    notes: list[str] = []
    if used_engine != engine:
        notes.append(f"engine {engine!r} is not available (no auv_env.runs.engine); using {used_engine!r}")
    size = batch_size or (DEFAULT_BATCH_SIZE if used_engine == "batch" else 1)
    ids = [s.run_id for s in specs]
    if len(set(ids)) != len(ids):
        raise ValueError("duplicate run ids in a batch")
    for i in ids:
        outputs.check_run_name(i)
    out = pathlib.Path(out_dir)
    t0 = time.perf_counter()
    with _start_writing(out), signals_raise():
        outputs.remove_stale_temporaries(out)
        idx = run_index.Index(out)
        results: dict[str, dict[str, Any]] = {}
        todo: list[RunSpec] = []
        damaged: list[str] = []
        present = _entries(out) if not force else set()  # a run not listed has no folder to read
        for spec in specs:
            if not force and spec.run_id not in present:
                todo.append(spec)
                continue
            s = None if force or verify else idx.complete(spec.run_id)
            if s is None and not force:
                s = completed_summary(out, spec)
                if s is not None:  # complete, checked in full: indexed for the next resume
                    idx.add(s)
                    s = {k: v for k, v in s.items() if k != "settings"}
            if s is not None and not (rerun_failed and s["status"] == "failed"):
                results[spec.run_id] = s
            else:
                if not force and s is None and outputs.read_summary(outputs.run_dir(out, spec.run_id)):
                    damaged.append(spec.run_id)
                todo.append(spec)
        if damaged:
            notes.append(f"{len(damaged)} complete runs had damaged or missing files; recomputed")
        skipped = len(results)
        prior_failed = sum(1 for s in results.values() if s["status"] != "ok")
        prior = [verdict_lib.of_summary(s) for s in results.values()]
        bar = _Progress(len(specs), skipped, prior_failed, progress, progress_delay, prior)

        def done(spec: RunSpec, summary: dict[str, Any]) -> None:
            # as summary.json holds it (outputs.write_run returns it so), whether new or read back
            idx.add(summary)  # after the run's folder is committed and swapped in
            results[spec.run_id] = summary
            bar.update(summary)
            if on_done is not None:
                on_done(summary)

        def limit_of(spec: RunSpec) -> float:
            return timeout_of(spec, run_timeout)

        try:
            if not todo:
                pass
            elif run_observer is not None and scheduler is None:

                def on_result(spec: RunSpec, summary: dict[str, Any], columns: dict | None) -> None:
                    done(spec, _write(out, spec, summary, columns))

                limits = [limit_of(s) for s in todo]
                simulate_pool(
                    todo, on_result, run_progress=run_progress, limits=limits, run_observer=run_observer
                )
            elif scheduler is not None:
                # Dask batches: one per run unless the batch engine steps several together
                n = len(todo) if used_engine == "pool" else max(1, math.ceil(len(todo) / size))
                _run_dask(
                    _batches(todo, size, n), out, scheduler, used_engine, limit_of, retries, done, notes
                )
            else:
                n = min(workers or default_workers(), len(todo))
                sup = _Supervisor(out, n, used_engine, limit_of, retries, done, run_progress, notes)
                sup.run(_batches(todo, size, n))
        finally:
            bar.close()
            idx.close()
            # temporaries of writers that died meanwhile (killed workers): in the output folder, and in
            # the folders of runs that did not end ok (a failed rerun's failed.json is written there)
            unfinished = [s.run_id for s in todo if results.get(s.run_id, {}).get("status") != "ok"]
            outputs.remove_stale_temporaries(out, unfinished)
    summaries = [results[i] for i in ids if i in results]
    failed = sum(1 for s in summaries if s["status"] != "ok")
    return BatchReport(summaries, skipped, failed, time.perf_counter() - t0, damaged, used_engine, notes)
