"""The batch engine: many runs of a scenario family advanced together, one control period at a time.

:func:`simulate_batch` takes run specs (:class:`~auv_env.scenario.sweep.RunSpec`), groups those it
can advance together (same plant kind and timestep, control period, duration, hydro logging and
controller structure) and runs each group as one batch:

* the physics of all runs of a group in C (:class:`~auv_env.plants.batched.MujocoBatch`:
  ``mujoco.rollout`` with per-step commands and disturbances), or in a loop for plants without a
  batched form (:class:`~auv_env.plants.batched.LoopPlant`);
* the controllers vectorized (:func:`controllers.batched.make_batch`; a third-party scalar
  controller runs as one instance per run, called in a loop);
* references, disturbances and measurement noise tabulated per run before the loop (they do not
  depend on the state), with the arithmetic and the call sequence of the one-run runner
  (:func:`auv_env.loop.runner.run_closed_loop`), so every number is the same bit for bit;
* the sensors of runs with non-ideal ``[sensors]`` (pressure, IMU, DVL) stepped as arrays
  (:class:`~auv_env.sim.sensors_batch.BatchSensors`, MuJoCo's own sensors read on the 6-DOF plant with
  :meth:`~auv_env.plants.batched.MujocoBatch.read_sensors`), ideal and non-ideal runs in one
  batch, with the readings of :class:`auv_env.sim.sensors.Sensing` bit for bit.

For every spec, ``on_result(spec, summary, columns)`` receives what :func:`simulate_one` (the
one-run path, the same as ``auv_env.runs.batch._simulate``) returns for it: the same summary keys and
values (but the timing: a batched run's ``wall_time_s`` is its share, 1/N, of its batch's loop),
the same columns, ``columns`` None when ``logging.timeseries`` is false. A run that fails in a
batch (non-finite command or state, a diverged plant, a controller that raised) is stopped
there and then replayed alone on the one-run path, which records its reason, time and columns up
to the failure exactly as a single run would; the rest of the batch goes on. Specs the engine
cannot batch (settings that do not build, a control period that does not fit the timestep) also
take the one-run path, and so does a run with a sensor that overrides
:meth:`~auv_env.sim.sensors.SensorKind.read` (:func:`auv_env.sim.sensors_batch.batchable`). Nothing a run
does makes :func:`simulate_batch` raise.

Memory: a batch holds one chunk of its runs' logs, :data:`auv_env.task.metrics.CHUNK` control
samples (about 120 float64 columns per sample per run with hydrodynamic logging: about 1 MB per
run), whatever the duration. At the end of each chunk, the runs' rows feed the batch's
:class:`~auv_env.loop.streaming.BatchStreams` (each run's metrics, verdict, diagnostics, all from the
full-rate signals) and, with ``spool`` set (a sweep worker's output folder), are appended to its
``timeseries.parquet`` as a row group, written into the run's staging folder; ``on_result`` then
receives a :class:`~auv_env.runs.logged.SeriesFile`, whose folder :func:`auv_env.runs.outputs.write_run`
commits (the summary last) and swaps in. Without ``spool`` (a caller that wants the columns
in memory) the chunks are kept and joined at the run's end, as large as the run's whole series.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from auv_env.core.columns import hydro_columns
from auv_env.core.seeding import seed_rngs
from auv_env.core.settings import exact_key
from auv_env.core.vehicle import files_pinned
from auv_env.loop import streaming
from auv_env.loop.runner import BASE_COLUMNS, STATE_AND_APPLIED, RunResult
from auv_env.loop.tabulate import tabulate_disturbance, tabulate_signal
from auv_env.plants.base import steps_for, whole_steps
from auv_env.plants.batched import LoopPlant, MujocoBatch
from auv_env.runs import logged, native_loop, outputs
from auv_env.runs.interrupts import RunTimeout
from auv_env.scenario import build
from auv_env.scenario.controllers import registry as controller_registry
from auv_env.scenario.sweep import RunSpec
from auv_env.sim import disturbances as dist_lib
from auv_env.sim import environment, sensors_batch
from auv_env.sim import references as ref_lib
from auv_env.task import metrics as metrics_lib
from auv_env.task import verdict
from controllers import batched

#: the most compiled plants a caller's ``models`` cache keeps between calls of :func:`simulate_batch`
MAX_MODELS = 64

OnResult = Callable[[RunSpec, dict[str, Any], "dict[str, np.ndarray] | None"], None]


# ------------------------------------------------------------------------------------------
# one run, the one-run path


def first_nonfinite(columns: dict[str, Any]) -> tuple[str, float | None] | None:
    """(column, time [s]) of the first NaN or inf in the state and the applied command, if any."""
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


def summarize(
    spec: RunSpec,
    result: RunResult | None,
    exc: BaseException | None = None,
    *,
    error: str | None = None,
    failed_at: float | None = None,
    stream: streaming.RunStream | None = None,
) -> tuple[dict[str, Any], Any]:
    """(summary, columns or None) of a run from its result, or from the exception that stopped it.

    Without a result, ``error`` (default ``"<ExceptionType>: <message>"`` of ``exc``) and
    ``failed_at`` [s] are the failure's. The one summary of a run on either engine
    (:func:`auv_env.runs.batch._simulate` uses it too). ``stream``: the run's
    :class:`~auv_env.loop.streaming.RunStream` where the batch engine fed it (its first non-finite
    value and its verdict's facts, instead of reading the result's columns).
    """
    settings = spec.settings
    want_columns = logged.writes_timeseries(settings.get("logging"))
    columns = None
    if result is not None:
        status, error, failed_at = result.status, result.error, result.failed_at
        metrics, wall, rtf = result.metrics, result.wall_time_s, result.real_time_factor
        columns = result.columns if want_columns else None
        if status == "ok":
            bad = first_nonfinite(result.columns) if stream is None else stream.first_nonfinite()
            if bad is not None:
                status, error, failed_at = "failed", f"non-finite value in column {bad[0]!r}", bad[1]
    else:
        status = "failed"
        error = error if error is not None else f"{type(exc).__name__}: {exc}"
        metrics, wall, rtf = {}, None, None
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
        verdict=_verdict(status, result, stream, settings),
        overrides=spec.overrides,
    )
    return summary, columns


def _verdict(
    status: str, result: RunResult | None, stream: streaming.RunStream | None, settings: dict[str, Any]
) -> str:
    if stream is None:
        return verdict.judge(status, result.columns if status == "ok" and result else None, settings)
    if status != "ok" or not stream.rows:
        return verdict.judge(status, None, settings)
    return verdict.decide(status, stream.facts(), settings)


def simulate_one(
    spec: RunSpec, run_progress: Callable[[float, float], None] | None = None
) -> tuple[dict[str, Any], dict[str, np.ndarray] | None]:
    """Runs one spec on the one-run path: (summary, columns or None). Never raises for a failing run."""
    try:
        result = build.run(spec.settings, progress=run_progress)
    except Exception as exc:  # a run that raises is recorded, not propagated
        return summarize(spec, None, exc)
    return summarize(spec, result)


# ------------------------------------------------------------------------------------------
# a batch


@dataclasses.dataclass
class _Run:
    spec: RunSpec
    objects: Any  # build.RunObjects
    period: float
    n: int
    waves: bool = False


def _model_key(settings: dict[str, Any]) -> bytes | str:
    """What build.make_plant reads: runs with equal keys share one compiled plant.

    The pickle of those tables (exact: types, order, every float's bits; cheaper than their sorted
    JSON), or their JSON where they do not pickle.
    """
    sea = [settings.get("environment", {}), settings["disturbance"].get("waves", {"kind": "none"})]
    parts = [settings["plant"], settings["actuators"], *sea]
    key = exact_key(parts)
    return key if key is not None else json.dumps(parts, sort_keys=True, default=str)


def _controller_key(c: Any) -> Any:
    kids = getattr(c, "children", None)
    if kids is not None:
        return ("composite", tuple((r, _controller_key(k)) for r, k in kids.items()))
    return (type(c).__module__, type(c).__qualname__, c.sample_time)


def _prepare(spec: RunSpec, registry: Any = None, shared: dict[Any, Any] | None = None) -> _Run | None:
    """The run's objects and its loop sizes, or None where only the one-run path can tell what happens.

    ``shared``: the controllers made so far for the runs of one call (:func:`_controller`).
    """
    try:
        settings = spec.settings
        waves = False
        if settings["plant"]["kind"] == "mujoco6dof":  # with waves, the hydro parts end with theirs
            field = dist_lib.make_waves(settings)
            waves = field is not None and field.n > 0
        refs = settings["reference"]
        depth_ref = build.make_signal(refs["depth"])
        if depth_ref is None:  # as build.make_run: hold the initial depth
            depth_ref = ref_lib.Constant(float(settings["initial"]["position"][2]))
        sensing = build.make_sensors(settings)
        if not sensors_batch.batchable(sensing.sensors):  # a sensor of its own reading: one run
            return None
        objs = build.RunObjects(
            plant=None,  # type: ignore[arg-type]  (made per batch: one model per distinct plant)
            controller=_controller(settings, registry, shared),
            depth_ref=depth_ref,
            heading_ref=build.make_signal(refs["heading"]),
            speed_ref=build.make_signal(refs["speed"]),
            disturbance=build.make_disturbance(settings),
            noise=sensing.noise,
            initial=build.make_initial(settings),
            duration=float(settings["duration"]),
            seed=int(settings["seed"]),
            log_hydro=bool(settings["logging"]["hydro"]),
            sensors=sensing if sensing.sensors else None,
        )
        period = float(objs.controller.sample_time)
        steps_for(period, float(settings["plant"]["timestep"]))
        n = whole_steps(objs.duration, period)
        if not n:
            return None
    except RunTimeout:  # the run's alarm: not a reason to run it again alone, without one
        raise
    except Exception:  # the one-run path records exactly what goes wrong
        return None
    return _Run(spec, objs, period, n, waves)


def _controller(settings: dict[str, Any], registry: Any, shared: dict[Any, Any] | None) -> Any:
    """The run's controller: one object for the runs whose tables it is made from are the same objects.

    A controller is made from the ``controller`` table and the vehicle (``plant`` and ``actuators``):
    the runs of a sweep share those tables where they are not swept
    (:mod:`auv_env.scenario.sweep_template`), and their controller is made once, where its batch
    steps no scalar controller (:func:`_steps_scalars`): the batch reads its settings, and never
    steps it or changes it. ``shared`` holds the controllers by the tables' ids (the runs of one call, whose
    tables live while it runs; None: each run its own).
    """
    if shared is None:
        return build.make_controller(settings, registry)
    key = (id(settings["controller"]), id(settings["plant"]), id(settings["actuators"]))
    hit = shared.get(key)
    if hit is not None:
        return hit
    made = build.make_controller(settings, registry)
    if not _steps_scalars(batched.make_batch([made])):
        shared[key] = made
    return made


def _steps_scalars(batch: Any) -> bool:
    """Whether a batch controller steps any of its runs' scalar controllers (a role as a loop)."""
    if isinstance(batch, batched.ScalarLoop):
        return True
    return any(_steps_scalars(kid) for kid in getattr(batch, "_kids", {}).values())


def _batch_controller(runs: list[_Run], registry: Any) -> Any:
    """The batch controller of ``runs``; each run its own controller where the batch steps them.

    A controller shared by runs (:func:`_controller`) is vectorized alone, but the batch of a group
    whose runs differ in what a batch class supports (e.g. ``atsmc_ndo``'s ``alpha_derivatives``)
    steps a role as a loop of its runs' objects: the runs then get a controller each.
    """
    controllers = [r.objects.controller for r in runs]
    batch = batched.make_batch(controllers)
    if len({id(c) for c in controllers}) == len(controllers) or not _steps_scalars(batch):
        return batch
    for r in runs:
        r.objects.controller = build.make_controller(r.spec.settings, registry)
    return batched.make_batch([r.objects.controller for r in runs])


def _draws(objects: Any) -> bool:
    """Whether a run takes numbers from its (noise, disturbance) generators."""
    d = objects.disturbance
    return objects.noise is not None or (d is not None and d.draws)


def _group_key(run: _Run) -> Any:
    s = run.spec.settings
    return (
        s["plant"]["kind"],
        float(s["plant"]["timestep"]),
        run.period,
        run.n,
        run.objects.log_hydro,
        run.waves,
        _controller_key(run.objects.controller),
    )


class _Batch:
    """One group of runs advanced together."""

    def __init__(self, runs: list[_Run], threads: int, models: dict[str, Any]):

        self.runs = runs
        self.size = len(runs)
        first = runs[0]
        self.period, self.n = first.period, first.n
        self.dt = float(first.spec.settings["plant"]["timestep"])
        self.steps = steps_for(self.period, self.dt)
        self.kind = first.spec.settings["plant"]["kind"]
        self.log_hydro = first.objects.log_hydro
        self.waves = first.waves
        if self.kind == "mujoco6dof":
            plants = []
            for r in runs:
                key = _model_key(r.spec.settings)
                if key not in models:
                    models[key] = build.make_plant(r.spec.settings)
                plants.append(models[key])
            self.plant: Any = MujocoBatch(plants, threads=threads, compiled=models)
        else:
            self.plant = LoopPlant([build.make_plant(r.spec.settings) for r in runs])
        self.controller = _batch_controller(runs, models.get(("controller registry",)))
        # the sensor layer of the runs with non-ideal sensors (None: every run measures the truth)
        self.sensors: sensors_batch.BatchSensors | None = None
        if any(r.objects.sensors is not None for r in runs):
            has_mj, self.read_mujoco = sensors_batch.for_plants(self.plant)
            self.sensors = sensors_batch.BatchSensors(
                [r.objects.sensors.sensors if r.objects.sensors is not None else None for r in runs], has_mj
            )

    def _inputs(self, lo: int, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
        """Samples lo .. lo + m - 1 of the inputs that do not depend on the state, per run.

        References (nb, m, 7: z, its three derivatives, psi, psi', u), noise (nb, m, 11), the
        logged disturbance (nb, m, 4) and the one per physics step (nb, m, steps, 4; None on a
        loop plant), as the one-run runner computes them: a run's inputs tabulated in consecutive
        pieces are the same numbers as in one piece (its random generators are drawn in order).
        """
        nb, period, dt, steps = self.size, self.period, self.dt, self.steps
        loop_plant = self.kind != "mujoco6dof"
        refs = np.empty((nb, m, 7))
        cache: dict[Any, np.ndarray] = {}
        noise = np.zeros((nb, m, 11))
        dist_log = np.zeros((nb, m, 4))
        dist_steps = np.zeros((nb, m, steps, 4)) if not loop_plant else None
        for i, r in enumerate(self.runs):
            o = r.objects
            hr = o.heading_ref if o.heading_ref is not None else ref_lib.Constant(float(o.initial.euler[2]))
            sr = o.speed_ref if o.speed_ref is not None else ref_lib.Constant(float(o.initial.nu[0]))
            for sig, cols in ((o.depth_ref, slice(0, 4)), (hr, slice(4, 6)), (sr, slice(6, 7))):
                if sig not in cache:
                    cache[sig] = tabulate_signal(sig, m, period, lo)
                refs[i, :, cols] = cache[sig][:, : cols.stop - cols.start]
            noise_rng, dist_rng = self._rngs[i]
            if o.noise is not None:
                noise[i] = o.noise.std() * noise_rng.standard_normal((m, 11))
            if loop_plant:
                if lo == 0 and o.disturbance is not None:
                    o.disturbance.reset(dist_rng)
            else:
                dist_log[i], dist_steps[i] = tabulate_disturbance(
                    o.disturbance, dist_rng, m, period, dt, steps, lo
                )
        return refs, noise, dist_log, dist_steps

    def run(
        self,
        emit: Callable[[int, RunResult | None], None],
        progress: Callable[[float, float], None] | None,
        spool: str | None = None,
    ) -> None:
        """Runs the batch; ``emit(i, result)`` for each run as it ends (None: replay it alone).

        Every :data:`~auv_env.task.metrics.CHUNK` control samples, the running runs' new rows go to
        the batch's :class:`~auv_env.loop.streaming.BatchStreams` (metrics, verdict, diagnostics)
        and then each run's to its ``timeseries.parquet``, written in ``spool`` as a row group (the
        result's ``columns`` a :class:`~auv_env.runs.logged.SeriesFile`), or, with ``spool`` None,
        kept in memory (the result's ``columns`` the full-rate arrays). Nothing else grows with the
        duration.
        """
        nb, n, period = self.size, self.n, self.period
        loop_plant = self.kind != "mujoco6dof"
        #: the streams of the runs that ended in the batch (what their summaries read), by run
        self.finished: dict[int, streaming.RunStream] = {}
        chunk = min(metrics_lib.CHUNK, n)
        # a run's generators only where it draws (noise, a stochastic disturbance): the others'
        # numbers are the same without them (about 40 us a run to make, 70 us to spawn from)
        self._rngs = [seed_rngs(r.objects.seed) if _draws(r.objects) else (None, None) for r in self.runs]
        dist_live = [r.objects.disturbance for r in self.runs] if loop_plant else []
        has_noise = np.array([r.objects.noise is not None for r in self.runs])
        any_noise = bool(has_noise.any())
        dist_at = [d.at if d is not None else None for d in dist_live]  # LoopPlant samples these

        wall0 = time.perf_counter()
        plant, ctl = self.plant, self.controller
        state = plant.reset([r.objects.initial for r in self.runs])
        ctl.reset()
        sensing = self.sensors
        if sensing is not None:
            sensing.reset(None, [r.objects.seed for r in self.runs])
        # the periods in C where they can be (then into a log of the C loop's own, see below)
        native = self.native = native_loop.NativeLoop.of(plant, ctl, sensing)
        # the logs of one chunk: (sample in the chunk, run, column); none with the C loop
        log_rows = 0 if native is not None else chunk
        base = np.empty((log_rows, nb, len(BASE_COLUMNS)))
        i_applied = BASE_COLUMNS.index("delta_s")
        nwave = plant.state.wave_force.shape[1] if self.waves else 0  # the wave force ends the parts
        nhydro = plant.state.hydro.shape[1] + nwave if self.log_hydro else 0
        hydro = np.empty((log_rows, nb, nhydro)) if self.log_hydro else None
        env = np.empty((log_rows, nb, plant.state.env.shape[1])) if not loop_plant else None
        hydro_names: list[str] = []
        if self.log_hydro:  # the part names as the plant gives them (with waves: "waves" last)
            hydro_names = [c.name for c in hydro_columns(list(plant.plants[0].hydro_parts()))]
        logs = _ChunkLogs(base, hydro, hydro_names, env)
        sinks = _Sinks(self.runs, plant.fin_limits, self.kind == "mujoco6dof", spool)
        sig_names: list[str] | None = None
        sig_log: np.ndarray | None = None
        active = np.ones(nb, dtype=bool)
        progress_every = max(1, n // 200)
        done = 0
        lo = 0
        refs = noise = dist_log = dist_steps = None
        if native is not None:  # the C loop's log: (run, column, sample)
            sig_names = native.sig_names
            logs.signals(sig_names, None)
            logs.runs = native.log(chunk, nhydro, env is not None)
        try:
            k = 0
            while k < n:
                t = k * period
                j = k - lo
                if j == chunk:  # the chunk is full: each running run takes its rows
                    self._flush(sinks, active, chunk, logs)
                    lo, j = k, 0
                if j == 0:
                    refs, noise, dist_log, dist_steps = self._inputs(k, min(chunk, n - k))
                    if native is not None:
                        native.inputs(refs, noise, has_noise, dist_log, dist_steps)
                idx = np.flatnonzero(active)
                if not len(idx):
                    break
                if native is not None:  # up to the chunk's end or the next progress report
                    m = min(chunk - j, n - k, progress_every - k % progress_every)
                    for i, code in native.run(k, j, m, period, active):
                        if code != native_loop.BAD_COMMAND:
                            plant.fail_native(i, code)
                        sinks.drop(i)
                        emit(i, None)
                    k += m
                    done = k
                    if progress is not None and done % progress_every == 0:
                        progress(done * period, n * period)
                    continue
                st = state
                meas_vals = np.concatenate(
                    [st.position_ned[:, 2:3], st.position_dot[:, 2:3], st.euler, st.nu], axis=1
                )  # depth, depth_rate, phi, theta, psi, u, v, w, p, q, r
                if sensing is not None:  # the sensors read the active runs (as the runner: then the noise)
                    meas_vals[idx] = sensing.measure(st.t[idx], meas_vals[idx], idx, self.read_mujoco)
                if any_noise:
                    meas_vals = np.where(has_noise[:, None], meas_vals + noise[:, j], meas_vals)
                mv = meas_vals.T
                meas = batched.BatchMeasurement(st.t, *mv)
                rk = refs[:, j]
                ref = batched.BatchReference(
                    rk[:, 0], rk[:, 1], rk[:, 2], rk[:, 3], rk[:, 4], rk[:, 5], rk[:, 6]
                )
                with np.errstate(all="ignore"):
                    cmd = ctl.step(meas, ref)
                sigs = ctl.signals()
                if sig_names is None:
                    sig_names = list(sigs)
                    sig_log = np.empty((chunk, nb, len(sig_names)))
                    logs.signals(sig_names, sig_log)
                sig_row = sig_log[j] if sig_names else None
                if sig_row is not None:
                    for c, name in enumerate(sig_names):
                        v = sigs.get(name)
                        sig_row[:, c] = math.nan if v is None else v
                row = base[j]
                row[:, 0] = t
                row[:, 1:4] = st.position_ned
                row[:, 4:7] = st.euler
                row[:, 7:13] = st.nu
                row[:, 13:19] = st.nu_dot
                row[:, 19] = st.position_dot[:, 2]
                row[:, 23:26] = cmd
                row[:, 26] = rk[:, 0]
                row[:, 27] = rk[:, 4]
                row[:, 28] = rk[:, 6]
                if loop_plant:  # the one-run order: the logged sample, then the plant's per-step samples
                    for i in idx.tolist():
                        if dist_live[i] is not None:
                            x = dist_live[i].at(t)
                            dist_log[i, j] = (x.d_out, *x.current_ned)
                row[:, 29:33] = dist_log[:, j]
                if hydro is not None:
                    if self.waves:
                        hydro[j, :, : st.hydro.shape[1]] = st.hydro
                        hydro[j, :, st.hydro.shape[1] :] = st.wave_force
                    else:
                        hydro[j] = st.hydro
                if env is not None:
                    env[j] = st.env
                # a run whose command is not finite, or whose controller raised, stops here (as on the
                # one-run path: a signal may be NaN, e.g. a quantity a controller does not have yet)
                bad = ~np.isfinite(cmd).all(axis=1)
                for i in ctl.failed():
                    bad[i] = True
                for i in np.flatnonzero(bad & active):
                    active[i] = False
                    sinks.drop(int(i))
                    emit(int(i), None)
                idx = np.flatnonzero(active)
                if not len(idx):
                    break
                if loop_plant:
                    plant.advance_each(period, cmd[idx], dist_at, t, idx)
                else:
                    plant.advance(period, cmd[idx], dist_steps[idx, j], idx)
                for i in np.flatnonzero(plant.diverged & active):
                    active[i] = False
                    sinks.drop(int(i))
                    emit(int(i), None)
                idx = np.flatnonzero(active)
                state = plant.state
                base[j, idx, i_applied : i_applied + 3] = state.applied[idx]
                done = k + 1
                if progress is not None and done % progress_every == 0:
                    progress(done * period, n * period)
                k += 1
            if done == n and active.any():  # the last chunk
                self._flush(sinks, active, n - lo, logs, last=True)
            wall = time.perf_counter() - wall0
            plant.close()
            self.loop_s = wall
            share = wall / nb
            sim_time = done * period
            for i in np.flatnonzero(active):
                i = int(i)
                columns, met = sinks.finish(i)
                self.finished[i] = sinks.streams.run(i)
                emit(
                    i,
                    RunResult(
                        columns=columns,
                        metrics=met,
                        status="ok",
                        error=None,
                        failed_at=None,
                        wall_time_s=share,
                        real_time_factor=sim_time / share if share > 0 else math.inf,
                    ),
                )
        finally:
            sinks.close()

    def _flush(
        self, sinks: _Sinks, active: np.ndarray, rows: int, logs: _ChunkLogs, last: bool = False
    ) -> None:
        """Hands the first ``rows`` rows of the chunk's logs to each running run's sink.

        The runs of one layout of columns come together, as one (run, column, row) array (up to
        :func:`_runs_per_feed` runs at once): a run's rows are one (column, row) block of all its
        columns (the column names' order), and its columns are that block's rows: the file's pages
        are taken from it as it is. The ``last`` chunk's blocks may be views of the C loop's log,
        which no period writes again.
        """
        native = logs.runs is not None  # the C loop's log: every run logs every signal name
        groups: dict[Any, list[int]] = {}  # the runs by their columns' layout
        layouts: dict[Any, tuple[list[str], np.ndarray | None]] = {}
        for i in np.flatnonzero(active).tolist():
            own = self.controller.run_signal_names(i) if logs.sig_names and not native else None
            key = None if own is None else tuple(own)
            if key not in layouts:
                layouts[key] = logs.layout(own)
            groups.setdefault(key, []).append(i)
        per_feed = _runs_per_feed(rows)
        for key, runs in groups.items():
            names, sig_at = layouts[key]
            for lo in range(0, len(runs), per_feed):
                at = np.array(runs[lo : lo + per_feed], dtype=np.intp)
                view = False  # the blocks are the C loop's log itself (the next chunk's: copied where kept)
                if native:
                    first, end = int(at[0]), int(at[-1]) + 1
                    view = end - first == len(at)  # one stretch of runs: a view; else picked, a copy
                    blocks = logs.runs[first:end, :, :rows] if view else logs.runs[at, :, :rows]
                else:
                    blocks = np.stack([_run_block(logs, i, rows, sig_at) for i in at.tolist()])
                sinks.take(at, names, blocks, copy=view and not last)


#: the most values of one column a feed of :class:`_Sinks` takes at once (its runs' rows)
FEED_VALUES = 1 << 14


def _runs_per_feed(rows: int) -> int:
    """The runs of one feed of ``rows`` rows: their arrays of about :data:`FEED_VALUES` values a column."""
    return max(8, FEED_VALUES // max(rows, 1))


@dataclasses.dataclass
class _ChunkLogs:
    """A batch's logs of one chunk, (sample in the chunk, run, column) each."""

    base: np.ndarray
    hydro: np.ndarray | None
    hydro_names: Sequence[str]
    env: np.ndarray | None
    sig_names: list[str] = dataclasses.field(default_factory=list)
    sig_log: np.ndarray | None = None
    #: the C loop's log of the chunk, (run, column, sample) in the layout's order (None: the above)
    runs: np.ndarray | None = None

    def signals(self, names: list[str], log: np.ndarray | None) -> None:
        """The controller signals' names and their log (known at the first control step)."""
        self.sig_names, self.sig_log = names, log

    def layout(self, own: Sequence[str] | None) -> tuple[list[str], np.ndarray | None]:
        """(a run's column names, the indices of its signals in the signal log; None: all of them).

        ``own``: the signals the run's controller has (None: every logged one).
        """
        names = list(BASE_COLUMNS)
        at = None
        if self.sig_names:
            mine = [c for c, name in enumerate(self.sig_names) if own is None or name in own]
            names += [f"ctrl.{self.sig_names[c]}" for c in mine]
            at = None if len(mine) == len(self.sig_names) else np.array(mine, dtype=np.intp)
        if self.hydro is not None:
            names += list(self.hydro_names)
        if self.env is not None:
            names += list(environment.COLUMNS)
        return names, at


class _Sinks:
    """Where each run of a batch sends its rows: its stream, then its file (or its parts in memory)."""

    def __init__(self, runs: list[_Run], fin_limits: Any, diagnose: bool, spool: str | None):
        self.runs = runs
        self.spool = spool
        self.streams = streaming.BatchStreams([r.spec.settings for r in runs], fin_limits, diagnose)
        self.want = [logged.writes_timeseries(r.spec.settings.get("logging")) for r in runs]
        self.writers: dict[int, logged.SeriesSpool] = {}
        self.parts: dict[int, list[dict[str, np.ndarray]]] = {}

    def take(self, at: np.ndarray, names: list[str], blocks: np.ndarray, copy: bool = False) -> None:
        """The next rows of the runs ``at``: into their streams (diagnostics added), then their files.

        ``blocks``: (run, column, row), the rows of run ``at[r]`` in ``blocks[r]``, its columns in the
        order of ``names``; ``copy``: the rows kept are copied (``blocks`` is written again later;
        else a run's rows and its diagnostics go to its file as they are, a
        :class:`~auv_env.runs.logged.Stacked` block).
        """
        diag = self.streams.feed({name: blocks[:, c] for c, name in enumerate(names)}, at)
        extra = np.stack(list(diag.values()), axis=1) if diag else None  # (run, column, row)
        names = [*names, *diag]
        if copy:  # the log is written again: the rows kept, their diagnostics after them, copied
            blocks = blocks.copy() if extra is None else np.concatenate((blocks, extra), axis=1)
            extra = None
        for r, i in enumerate(at.tolist()):
            if not self.want[i]:
                continue
            if extra is None:
                block: Any = blocks[r]
                columns = dict(zip(names, block))
            else:  # the run's rows and its diagnostics as they are: its file's pages copy them once
                block = logged.Stacked((blocks[r], extra[r]))
                columns = dict(zip(names, (*blocks[r], *extra[r])))
            if self.spool is None:
                self.parts.setdefault(i, []).append(columns)
                continue
            if i not in self.writers:
                spec = self.runs[i].spec
                raw = os.path.join(self.spool, f".{spec.run_id}.raw.{os.getpid()}.tmp")
                self.writers[i] = logged.SeriesSpool(raw, names, spec.run_id, spec.settings.get("logging"))
            self.writers[i].write(columns, block)

    def drop(self, i: int) -> None:
        """Forgets run ``i``'s rows (it failed in the batch and is replayed alone): its file removed."""
        self.parts.pop(i, None)
        self._remove(i)

    def finish(self, i: int) -> tuple[Any, dict[str, float]]:
        """(columns, metrics) of run ``i`` at its end: its finished file, its arrays, or None."""
        met = self.streams.run(i).result()
        if not self.want[i]:
            return None, met
        if self.spool is None:
            parts = self.parts.pop(i, [])
            names = list(parts[0]) if parts else []
            return {k: np.concatenate([p[k] for p in parts]) for k in names}, met
        # written straight into the run's staging folder, which write_run then commits and swaps in
        stage = outputs.stage_folder(self.spool, self.runs[i].spec.run_id)
        outputs.make_stage(stage)
        try:
            return self.writers.pop(i).finish(os.path.join(stage, outputs.TIMESERIES), stage), met
        except BaseException:
            shutil.rmtree(stage, ignore_errors=True)
            raise

    def _remove(self, i: int) -> None:
        w = self.writers.pop(i, None)
        if w is not None:
            w.discard()  # its staging folder is made only when it finishes

    def close(self) -> None:
        """Removes the files of the runs not finished (the batch stopped)."""
        for i in list(self.writers):
            self._remove(i)


def _run_block(logs: _ChunkLogs, i: int, done: int, sig_at: np.ndarray | None) -> np.ndarray:
    """Run ``i``'s first ``done`` rows of the chunk's (sample, run, column) logs: one (column, row) block.

    Its rows are the run's columns in :meth:`_ChunkLogs.layout`'s order: the base columns, the
    controller signals (those at ``sig_at``; None: all), the hydrodynamic parts, the environment.
    The run's rows are gathered first (contiguous runs of the logs' memory), then transposed in
    cache: a strided copy per column reads one element per page and took about 4x as long.
    """
    parts = [logs.base[:done, i]]
    if logs.sig_names:
        parts.append(logs.sig_log[:done, i] if sig_at is None else logs.sig_log[:done, i, sig_at])
    if logs.hydro is not None:
        parts.append(logs.hydro[:done, i])
    if logs.env is not None:
        parts.append(logs.env[:done, i])
    return np.ascontiguousarray(np.concatenate(parts, axis=1).T)


def simulate_batch(
    specs: Sequence[RunSpec],
    on_result: OnResult,
    *,
    run_progress: Callable[[float, float], None] | None = None,
    threads: int = 1,
    min_batch: int = 2,
    stats: dict[str, float] | None = None,
    models: dict[Any, Any] | None = None,
    spool: str | os.PathLike | None = None,
) -> None:
    """Runs the specs together; calls ``on_result(spec, summary, columns)`` as each run ends.

    Args:
        specs: the runs (any scenarios; grouped into batches of runs that can advance together).
        on_result: called once per spec, in order of completion, with what :func:`simulate_one`
            gives for it (``columns`` None when ``logging.timeseries`` is false).
        run_progress: called with (simulated time done, duration) [s] about 200 times per batch.
        threads: rollout threads per batch of 6-DOF runs (1: this thread).
        min_batch: a group of fewer runs takes the one-run path (which is faster for a single run).
        stats: if given, wall times [s] are added to it: ``loop_s`` (the batches' loops), ``step_s``
            (MuJoCo's rollouts: mj_step; a period in one C call, its read included, counts here),
            ``forward_s`` (the end-of-period mj_forward calls made apart from the steps),
            ``native_s`` (the C loop of :mod:`~auv_env.runs.native_loop`: MuJoCo, the controllers
            and the log rows together, where a batch took it); and
            ``batched_runs``, the number of runs whose result came from a batch (not the one-run path).
        models: the compiled plants and stepping models by plant settings, and the controller
            registry, to share with later calls (a sweep worker passes one across its batches: a
            scenario family's model is compiled, and the installed controllers looked up, once per
            worker); emptied when it holds more than :data:`MAX_MODELS` plants.
            None: a fresh one for this call.
        spool: a folder where a batched run's ``timeseries.parquet`` is written chunk by chunk as
            its batch goes (into the run's staging folder there, ``.<run id>.<pid>.tmp``, see
            :func:`~auv_env.runs.outputs.stage_folder`): its ``columns`` are then a
            :class:`~auv_env.runs.logged.SeriesFile` that :func:`~auv_env.runs.outputs.write_run`
            commits in place, or that the caller reads (the batch's memory does not grow with the
            duration). None: the columns in memory.
            Runs on the one-run path give their columns in memory either way.
    """
    with files_pinned():  # the batch's runs read their vehicle's files once
        _simulate_batch(specs, on_result, run_progress, threads, min_batch, stats, models, spool)


def _simulate_batch(
    specs: Sequence[RunSpec],
    on_result: OnResult,
    run_progress: Callable[[float, float], None] | None,
    threads: int,
    min_batch: int,
    stats: dict[str, float] | None,
    models: dict[Any, Any] | None,
    spool: str | os.PathLike | None,
) -> None:
    groups: dict[Any, list[_Run]] = {}
    if models is None:
        models = {}  # one compiled plant per distinct plant settings, shared by the batches
    elif sum(isinstance(k, str) for k in models) > MAX_MODELS:  # a sweep over the plant's settings
        models.clear()

    # one look at the installed entry points per worker (about 10 ms a look), kept with its models
    registry = models.get(("controller registry",)) or models.setdefault(
        ("controller registry",), controller_registry()
    )
    shared: dict[Any, Any] = {}  # the runs' controllers made once (_controller)
    for spec in specs:
        run = _prepare(spec, registry, shared)
        if run is None:
            on_result(spec, *simulate_one(spec))
            continue
        groups.setdefault(_group_key(run), []).append(run)
    for runs in groups.values():
        if len(runs) < min_batch:
            for r in runs:
                on_result(r.spec, *simulate_one(r.spec, run_progress))
            continue
        try:
            batch = _Batch(runs, threads, models)
        except RunTimeout:
            raise
        except Exception:  # e.g. a plant that does not build: each run records its own failure
            for r in runs:
                on_result(r.spec, *simulate_one(r.spec))
            continue
        batched_runs = _run_group(batch, on_result, run_progress, None if spool is None else os.fspath(spool))
        if stats is not None:
            stats["batched_runs"] = stats.get("batched_runs", 0) + batched_runs
            stats["loop_s"] = stats.get("loop_s", 0.0) + getattr(batch, "loop_s", 0.0)
            for key in ("step_s", "forward_s"):
                stats[key] = stats.get(key, 0.0) + getattr(batch.plant, key, 0.0)
            native = getattr(batch, "native", None)
            if native is not None:
                stats["native_s"] = stats.get("native_s", 0.0) + native.loop_s


def _run_group(
    batch: _Batch,
    on_result: OnResult,
    run_progress: Callable[[float, float], None] | None,
    spool: str | None = None,
) -> int:
    """Runs one batch, reporting every run; returns how many results came from the batch itself."""
    reported: set[int] = set()
    from_batch = [0]

    def emit(i: int, result: RunResult | None) -> None:
        spec = batch.runs[i].spec
        reported.add(i)
        if result is None:  # failed in the batch: the one-run path records it exactly
            on_result(spec, *simulate_one(spec))
            return
        from_batch[0] += 1  # its metrics and diagnostics (as build.run's) come from its stream
        on_result(spec, *summarize(spec, result, stream=batch.finished.pop(i)))

    try:
        batch.run(emit, run_progress, spool)
    except RunTimeout:
        raise
    except Exception:  # the engine itself failed: the runs not yet reported go the one-run way
        for i, r in enumerate(batch.runs):
            if i not in reported:
                reported.add(i)
                on_result(r.spec, *simulate_one(r.spec))
    return from_batch[0]


__all__ = ["simulate_batch", "simulate_one", "summarize", "tabulate_disturbance"]
