"""Running many scenario runs: a local process pool or a Dask cluster, losing nothing.

* Every run is independent and deterministic, so the results (time series and metrics) are the
  same whatever the number of workers or the executor.
* A run that diverges, produces NaN or raises is recorded as failed with its reason (in its
  ``summary.json``); the other runs go on.
* A run is complete when its ``summary.json`` holds a status. Starting a sweep again skips the
  complete runs; files are written atomically (see :mod:`auv_env.outputs`), so a sweep killed at
  any moment (even by ``kill -9``) leaves no half-written file, and stale temporaries are removed
  when it starts again.
* Local pool: ``workers`` processes (default: one per core); with one worker the runs execute in
  this process. Dask: ``scheduler`` is the address of a ``dask.distributed`` scheduler
  (``tcp://host:port``); its workers need this package importable. They send each run's results
  back and this process writes the files, so the cluster needs no shared file system.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import io
import multiprocessing
import os
import pathlib
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from auv_env import outputs
from auv_env.scenario.sweep import RunSpec


def default_workers() -> int:
    """One worker per core available to this process."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover (not Linux)
        return max(1, os.cpu_count() or 1)


def _simulate(
    spec: RunSpec, run_progress: Callable[[float, float], None] | None = None, run_observer: Any = None
) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """Runs one spec: (summary, columns or None). Never raises for a failing run."""
    from auv_env.scenario import build

    settings = spec.settings
    want_columns = bool(settings.get("logging", {}).get("timeseries", True))
    columns = None
    try:
        # the observer only when there is one: build.run's two-argument form stays the common call
        extra = {"observer": run_observer} if run_observer is not None else {}
        result = build.run(settings, progress=run_progress, **extra)
        status, error, failed_at = result.status, result.error, result.failed_at
        metrics, wall, rtf = result.metrics, result.wall_time_s, result.real_time_factor
        columns = result.columns if want_columns else None
        if status == "ok":
            bad = _first_nonfinite(result.columns)
            if bad is not None:
                status, error, failed_at = "failed", f"non-finite value in column {bad[0]!r}", bad[1]
    except Exception as exc:  # a run that raises is recorded, not propagated
        status, error, failed_at = "failed", f"{type(exc).__name__}: {exc}", None
        metrics, wall, rtf = {}, None, None
    from auv_env import verdict

    summary = outputs.make_summary(
        run_id=spec.run_id,
        settings=settings,
        swept=spec.swept,
        source=spec.source,
        status=status,
        error=error,
        failed_at=failed_at,
        metrics=metrics,
        wall_time_s=wall,
        real_time_factor=rtf,
        timeseries=columns is not None,
        verdict=verdict.judge(status, result.columns if status == "ok" else None, settings),
    )
    return summary, columns


def _first_nonfinite(columns: dict[str, Any]) -> tuple[str, float | None] | None:
    """(column, time [s]) of the first NaN or inf in the state and the applied command, if any."""
    import numpy as np

    from auv_env.runner import STATE_AND_APPLIED

    t = columns.get("t")
    for name in STATE_AND_APPLIED:
        col = columns.get(name)
        if col is None or not len(col):
            continue
        bad = ~np.isfinite(col)
        if bad.any():
            i = int(np.argmax(bad))
            return name, float(t[i]) if t is not None else None
    return None


def execute(
    spec: RunSpec,
    out_dir: str,
    run_progress: Callable[[float, float], None] | None = None,
    run_observer: Any = None,
) -> dict[str, Any]:
    """Runs one spec and writes its files into ``out_dir``; returns its summary.

    ``run_progress`` is called with (simulated time done, duration) [s] during the run,
    ``run_observer`` with each block of new rows (see ``auv_env.runner.run_closed_loop``).
    """
    summary, columns = _simulate(spec, run_progress, run_observer)
    outputs.write_run(out_dir, spec.run_id, summary, columns)
    return summary


def execute_remote(spec: RunSpec) -> tuple[dict[str, Any], bytes | None]:
    """Runs one spec on a cluster worker; returns its summary and its time series as Parquet bytes."""
    import pyarrow.parquet as pq

    summary, columns = _simulate(spec)
    if columns is None:
        return summary, None
    buf = io.BytesIO()
    pq.write_table(outputs.timeseries_table(columns, {"run_id": spec.run_id}), buf)
    return summary, buf.getvalue()


def _write_remote(out_dir: pathlib.Path, spec: RunSpec, summary: dict[str, Any], data: bytes | None) -> None:
    d = outputs.run_dir(out_dir, spec.run_id)
    if data is not None:
        outputs.atomic_write_bytes(d / outputs.TIMESERIES, data)
        if spec.settings.get("logging", {}).get("rerun"):
            from auv_env import recording  # run.rrd (logging.rerun = true), written here on the client

            recording.write_run_recording(d, spec.run_id, spec.settings, outputs.read_timeseries(d))
    outputs.atomic_write_json(d / outputs.SUMMARY, summary)


def _failed_summary(spec: RunSpec, exc: BaseException) -> dict[str, Any]:
    return outputs.make_summary(
        run_id=spec.run_id,
        settings=spec.settings,
        swept=spec.swept,
        source=spec.source,
        status="failed",
        error=f"{type(exc).__name__}: {exc}",
        failed_at=None,
        metrics={},
        wall_time_s=None,
        real_time_factor=None,
        timeseries=False,
    )


@dataclasses.dataclass
class BatchReport:
    """What a batch did.

    Attributes:
        summaries: every run's summary, in the order of the specs, as its summary.json holds it
            (NaN as None, inf as "inf").
        skipped: how many runs were already complete and not run again.
        failed: how many runs (skipped ones included) have status ``failed``.
        wall_time_s: wall-clock time of this batch [s].
    """

    summaries: list[dict[str, Any]]
    skipped: int
    failed: int
    wall_time_s: float


class _Progress:
    """A tqdm bar (runs done, failed, rate, time left), shown only after a few seconds."""

    def __init__(self, total: int, initial: int, failed: int, enabled: bool, delay: float = 2.0):
        self.failed = failed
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
            self.bar.set_postfix(failed=failed, refresh=False)

    def update(self, summary: dict[str, Any]) -> None:
        if summary.get("status") != "ok":
            self.failed += 1
        if self.bar is not None:
            self.bar.set_postfix(failed=self.failed, refresh=False)
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def completed_summary(out_dir: pathlib.Path, spec: RunSpec) -> dict[str, Any] | None:
    """The summary of ``spec``'s run if it is complete in ``out_dir``, else None."""
    s = outputs.read_summary(outputs.run_dir(out_dir, spec.run_id))
    if s is None or s.get("run_id") != spec.run_id:
        return None
    return s


def run_many(
    specs: Sequence[RunSpec],
    out_dir: str | os.PathLike,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    rerun_failed: bool = False,
    on_done: Callable[[dict[str, Any]], None] | None = None,
    progress_delay: float = 2.0,
    run_progress: Callable[[float, float], None] | None = None,
    run_observer: Any = None,
) -> BatchReport:
    """Runs every spec not already complete in ``out_dir``.

    Args:
        specs: the runs (ids unique).
        out_dir: output folder; each run writes ``out_dir/<run id>/``.
        workers: local worker processes (default: one per core; 1 runs in this process).
            Ignored with ``scheduler``.
        scheduler: address of a Dask scheduler (``tcp://host:port``), or None for the local pool.
        progress: show a progress bar (after a few seconds) on stderr.
        rerun_failed: run again the runs recorded as failed.
        on_done: called with each new summary as its run completes.
        progress_delay: seconds before the progress bar appears (short batches show none).
        run_progress: for runs executed in this process (one worker, no scheduler): called with
            (simulated time done, duration) [s] during each run.
        run_observer: for runs executed in this process: called with each block of new rows
            (see ``auv_env.runner.run_closed_loop``).

    Returns:
        A :class:`BatchReport`.

    Raises:
        ValueError: ``workers`` < 1 or duplicate run ids.
    """
    if workers is not None and workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    ids = [s.run_id for s in specs]
    if len(set(ids)) != len(ids):
        raise ValueError("duplicate run ids in a batch")
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    outputs.remove_stale_temporaries(out)
    t0 = time.perf_counter()
    results: dict[str, dict[str, Any]] = {}
    todo: list[RunSpec] = []
    for spec in specs:
        s = completed_summary(out, spec)
        if s is not None and not (rerun_failed and s["status"] == "failed"):
            results[spec.run_id] = s
        else:
            todo.append(spec)
    skipped = len(results)
    prior_failed = sum(1 for s in results.values() if s["status"] != "ok")
    bar = _Progress(len(specs), skipped, prior_failed, progress, progress_delay)

    def done(spec: RunSpec, summary: dict[str, Any]) -> None:
        summary = outputs.to_json(summary)  # as summary.json holds it, whether new or read back
        results[spec.run_id] = summary
        bar.update(summary)
        if on_done is not None:
            on_done(summary)

    try:
        if not todo:
            pass
        elif scheduler is not None:
            _run_dask(todo, out, scheduler, done)
        else:
            n = min(workers or default_workers(), len(todo))
            if n == 1:
                for spec in todo:
                    try:
                        summary = execute(spec, str(out), run_progress, run_observer)
                    except Exception as exc:  # writing failed: record it in the main process
                        summary = _failed_summary(spec, exc)
                        outputs.write_run(out, spec.run_id, summary, None)
                    done(spec, summary)
            else:
                _run_pool(todo, out, n, done)
    finally:
        bar.close()
    # temporaries of writers that died meanwhile (e.g. orphaned workers of a killed sweep)
    outputs.remove_stale_temporaries(out)
    summaries = [results[i] for i in ids if i in results]
    failed = sum(1 for s in summaries if s["status"] != "ok")
    return BatchReport(summaries, skipped, failed, time.perf_counter() - t0)


def _run_pool(
    todo: Iterable[RunSpec], out: pathlib.Path, n: int, done: Callable[[RunSpec, dict], None]
) -> None:
    # fork where available: workers inherit the imported modules (MuJoCo, dm_control, the plugin
    # registration) instead of importing them anew (about 2 s per worker with spawn, which cost a
    # 16-run sweep a fifth of its 2-worker speed-up); the parent starts no threads before this
    if "fork" in multiprocessing.get_all_start_methods():
        import auv_env.plants.mujoco6dof  # noqa: F401  (loaded once, inherited by the workers)
        import auv_env.plants.reduced3  # noqa: F401
        from auv_env.scenario import build  # noqa: F401

        ctx = multiprocessing.get_context("fork")
    else:  # pragma: no cover (not Linux)
        ctx = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(max_workers=n, mp_context=ctx) as pool:
        futures = {pool.submit(execute, spec, str(out)): spec for spec in todo}
        try:
            for fut in concurrent.futures.as_completed(futures):
                spec = futures[fut]
                try:
                    summary = fut.result()
                except Exception as exc:  # the worker died or the result could not come back
                    summary = _failed_summary(spec, exc)
                    outputs.write_run(out, spec.run_id, summary, None)
                done(spec, summary)
        except BaseException:
            for f in futures:
                f.cancel()
            raise


def _run_dask(
    todo: Sequence[RunSpec], out: pathlib.Path, scheduler: str, done: Callable[[RunSpec, dict], None]
) -> None:
    from dask.distributed import Client, as_completed

    with Client(scheduler, set_as_default=False) as client:
        futures = {}
        for spec in todo:
            fut = client.submit(execute_remote, spec, key=f"auv-run-{spec.run_id}", pure=False, retries=0)
            futures[fut] = spec
        try:
            for fut in as_completed(list(futures), loop=client.loop):
                spec = futures[fut]
                try:
                    summary, data = fut.result()
                    _write_remote(out, spec, summary, data)
                except Exception as exc:
                    summary = _failed_summary(spec, exc)
                    outputs.write_run(out, spec.run_id, summary, None)
                done(spec, summary)
                fut.release()
        except BaseException:
            client.cancel(list(futures))
            raise
