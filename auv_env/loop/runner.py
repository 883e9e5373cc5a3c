"""Closed-loop runs: a controller flying a plant, with references, disturbances and noise.

Timing: the controller is called every ``control_period`` (its own sample time), the plant is
advanced one physics step at a time in between, with the command held and the disturbance sampled
at the start of every physics step. Row k of the log holds the state at t_k = k * control_period,
the measurement-based command computed at t_k, and the actuator output the plant applied over
[t_k, t_k+1) (read at the end of that interval). Everything is preallocated; the same inputs give
the same numbers bit for bit.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable

import numpy as np

from auv_env.core.columns import BASE_COLUMNS, hydro_columns
from auv_env.core.contracts import CHANNELS, Measurement, Reference
from auv_env.core.seeding import seed_rngs
from auv_env.loop import tabulate
from auv_env.plants.base import (
    STATE_NAMES,
    Command,
    Disturbance,
    InitialState,
    Plant,
    PlantDivergedError,
    steps_for,
)
from auv_env.plants.batched import env_signals
from auv_env.sim.disturbances import DisturbanceSource, MeasurementNoise
from auv_env.sim.references import Constant, Signal
from auv_env.sim.sensors import Sensing
from auv_env.task import metrics as metrics_lib

#: the columns of the state (x ... r) and of the applied command (delta_s, delta_r, thrust)
from controllers.base import Controller
from controllers.composite import fast_step_of

#: the columns of the state (x ... r) and of the applied command (delta_s, delta_r, thrust)
STATE_AND_APPLIED = (*STATE_NAMES, *CHANNELS)

#: the fewest physics steps of a run for which the runner compiles the 6-DOF plant's stepping model
#: (``Mujoco6DOF.fast_stepping``; once per plant, reused by its later runs): about where stepping it
#: saves what compiling it costs (measured on ``paper_case1_6dof_limited`` at 5 ms: a 0.11 s
#: compile against 0.08-0.13 s saved per 30 s run, i.e. per 6,000 steps, CPU time)
FAST_STEPPING_MIN_STEPS = 5000


@dataclasses.dataclass
class RunResult:
    """The log and metrics of one run.

    Attributes:
        columns: time series by name, one row per control sample: t [s]; x, y, z [m] (NED);
            phi, theta, psi [rad]; u, v, w [m/s]; p, q, r [rad/s]; their derivatives ``*_dot``;
            z_dot [m/s]; applied delta_s, delta_r [rad], thrust [N]; commanded ``*_cmd``;
            z_ref [m], psi_ref [rad], u_ref [m/s]; d_out [N m]; current_n/e/d [m/s];
            ``ctrl.<signal>`` per controller signal; ``hydro.<part>.<X|Y|Z|K|M|N>`` [N, N m]
            per hydrodynamic part of the plant.
        metrics: see :func:`auv_env.task.metrics.compute_metrics`.
        status: ``"ok"`` or ``"failed"``.
        error: why the run failed (None if it did not).
        failed_at: simulation time [s] of the failure (None if it did not fail).
        wall_time_s: wall-clock duration of the run [s].
        real_time_factor: simulated seconds per wall-clock second.

    """

    columns: dict[str, np.ndarray]
    metrics: dict[str, float]
    status: str
    error: str | None
    failed_at: float | None
    wall_time_s: float
    real_time_factor: float

    @property
    def t(self) -> np.ndarray:
        """The sample times [s]."""
        return self.columns["t"]


def _rows(logs: list[tuple[list[str], np.ndarray]], lo: int, hi: int) -> dict[str, np.ndarray]:
    """Rows lo..hi-1 of the run's logs (pairs of column names and their block) as columns (copies)."""
    return {name: log[lo:hi, i].copy() for names, log in logs for i, name in enumerate(names)}


def _observe(observer, logs, observed: int, done: int) -> int:  # noqa: ANN001
    """Passes the rows logged since ``observed`` (up to ``done``) to ``observer``; returns ``done``."""
    if done > observed:
        observer(_rows(logs, observed, done))
    return done


def _extra_logs(plant, n: int, log_hydro: bool):  # noqa: ANN001, ANN202
    """The hydro-part and ``env.*`` log blocks of a run of ``n`` periods, and the plant's env reader.

    Returns:
        (hydro names, hydro block, env reader or None, env names, env block); the ``env.*``
        columns (water surface, floor, waves) come from plants that model the sea.
    """
    hydro_names = [c.name for c in hydro_columns(list(plant.hydro_parts()))] if log_hydro else []
    env_of = getattr(plant, "environment", None)
    env_names = list(env_of()) if env_of is not None else []
    hydro_log = np.full((n, len(hydro_names)), np.nan)
    return hydro_names, hydro_log, env_of, env_names, np.full((n, len(env_names)), np.nan)


def run_closed_loop(
    plant: Plant,
    controller: Controller,
    *,
    duration: float,
    control_period: float | None = None,
    depth_ref: Signal,
    heading_ref: Signal | None = None,
    speed_ref: Signal | None = None,
    disturbance: DisturbanceSource | None = None,
    noise: MeasurementNoise | None = None,
    sensors: Sensing | None = None,
    seed: int = 0,
    initial: InitialState = InitialState(),
    log_hydro: bool = True,
    progress: Callable[[float, float], None] | None = None,
    observer: Callable[[dict[str, np.ndarray]], None] | None = None,
) -> RunResult:
    """Runs ``controller`` on ``plant`` for ``duration`` seconds.

    Args:
        plant: the vehicle model (reset to ``initial`` here).
        controller: the controller (reset here).
        duration: simulated time [s]; a whole number of control periods.
        control_period: controller period [s]; None: the controller's sample time. It must equal the
            controller's sample time and be a whole multiple of the plant's timestep.
        depth_ref: desired depth [m] (value and derivatives).
        heading_ref: desired heading [rad]; None holds the initial heading.
        speed_ref: desired surge speed [m/s]; None holds the initial surge speed ``initial.nu[0]``.
        disturbance: disturbance source (None: none).
        noise: white measurement noise added after the sensors (None: none).
        sensors: the sensor layer (:class:`auv_env.sim.sensors.Sensing`; None: ideal sensors, the
            measurement is the true state); its own ``noise`` is replaced by ``noise``.
        seed: seeds the noise and any stochastic disturbance that has no seed of its own.
        initial: initial state.
        log_hydro: log the plant's hydrodynamic force parts.
        progress: called with (simulated time done [s], duration [s]) about 200 times per run.
        observer: called with the rows logged since its last call (column name -> array, the
            runner's own columns), about 200 times per run and once at the end (e.g. to stream
            a run live, see ``auv_env.views.recording.LiveStream``).

    Returns:
        The run's :class:`RunResult`. A :class:`PlantDivergedError`, a non-finite command, or any
        exception the controller, the plant or the disturbance raises (``OverflowError``,
        ``ValueError: math domain error``, ...) ends the run with status ``"failed"``, its reason
        (``"<ExceptionType>: <message>"``) and the time of the control period it happened in; the
        columns keep the samples whose control period completed.

    Raises:
        ValueError: the control period is not a whole multiple of the plant timestep, differs from
            the controller's sample time, or ``duration`` is not a whole number of periods.

    """
    dt = plant.timestep
    period = controller.sample_time if control_period is None else float(control_period)
    try:
        steps_for(period, dt)
    except ValueError:
        raise ValueError(
            f"control period {period!r} s is not a whole multiple of the plant timestep {dt!r} s"
        ) from None
    if abs(period - controller.sample_time) > 1e-12 * max(1.0, period):
        raise ValueError(
            f"control period {period!r} s differs from the controller's sample time "
            f"{controller.sample_time!r} s ({type(controller).__name__})"
        )
    n = round(duration / period)
    if n < 1 or abs(n * period - duration) > 1e-9 * max(1.0, duration):
        raise ValueError(f"duration {duration!r} s is not a whole number of control periods ({period!r} s)")

    heading_ref = heading_ref if heading_ref is not None else Constant(float(initial.euler[2]))
    speed_ref = speed_ref if speed_ref is not None else Constant(float(initial.nu[0]))
    noise_rng, dist_rng = seed_rngs(seed)
    sensing = Sensing(sensors.sensors if sensors is not None else None, noise)
    sensing.reset(noise_rng, seed)

    fast = getattr(plant, "advance_table", None) is not None and plant.data.userdata.shape[0] >= 9
    stepping = False  # step the plant's stepping model (Mujoco6DOF.fast_stepping)
    if fast and sensing.ideal:  # nothing reads MuJoCo's own sensors
        # compiled once per plant before the clock starts, where the run is long enough to pay
        # for it (or it is there already); the numbers are the same either way
        long_run = n * steps_for(period, dt) >= FAST_STEPPING_MIN_STEPS
        stepping = plant.prepare_fast_stepping(build=long_run)
    wall0 = time.perf_counter()
    if fast:
        loop = _fast_loop(
            plant, controller, n, period, depth_ref, heading_ref, speed_ref, disturbance, sensing,
            dist_rng, initial, log_hydro, progress, duration, observer, stepping,
        )  # fmt: skip
    else:
        if disturbance is not None:
            disturbance.reset(dist_rng)
        loop = _loop(
            plant, controller, n, period, depth_ref, heading_ref, speed_ref, disturbance, sensing,
            initial, log_hydro, progress, duration, observer,
        )  # fmt: skip
    logs, status, error, failed_at, done = loop
    wall = time.perf_counter() - wall0

    columns = _rows(logs, 0, done)
    met = metrics_lib.compute_metrics(columns, fin_limit=getattr(plant, "fin_limit", None))
    sim_time = done * period
    return RunResult(
        columns=columns,
        metrics=met,
        status=status,
        error=error,
        failed_at=failed_at,
        wall_time_s=wall,
        real_time_factor=sim_time / wall if wall > 0 else math.inf,
    )


def _logs(base, sig_names, sig_log, hydro_names, hydro_log, env_names, env_log):  # noqa: ANN001, ANN202
    """The run's log blocks as (column names, block) pairs, in column order."""
    logs = [(list(BASE_COLUMNS), base)]
    if sig_log is not None:
        logs.append(([f"ctrl.{name}" for name in sig_names], sig_log))
    logs.append((hydro_names, hydro_log))
    logs.append((env_names, env_log))
    return logs


def _loop(
    plant, controller, n, period, depth_ref, heading_ref, speed_ref, disturbance, sensing,
    initial, log_hydro, progress, duration, observer,
):  # fmt: skip  # noqa: ANN001, ANN202
    """The loop for any plant: references and disturbances sampled as the loop goes."""
    state = plant.reset(initial)
    controller.reset()
    # one preallocated block per column group; a row is written with one numpy call
    base = np.full((n, len(BASE_COLUMNS)), np.nan)
    i_applied = BASE_COLUMNS.index("delta_s")
    sig_names: list[str] | None = None
    sig_log: np.ndarray | None = None
    hydro_names, hydro_log, env_of, env_names, env_log = _extra_logs(plant, n, log_hydro)
    observed = 0  # rows already passed to the observer
    status, error, failed_at = "ok", None, None
    done = 0
    no_dist = Disturbance()
    nan = math.nan
    progress_every = max(1, n // 200)
    for k in range(n):
        t = k * period
        meas = sensing.measure(plant, Measurement.from_state(state))
        zr, hr, sr = depth_ref.at(t), heading_ref.at(t), speed_ref.at(t)
        ref = Reference.from_samples(zr, hr, sr)
        try:
            cmd = controller.step(meas, ref)
            sigs = controller.signals()
        except Exception as exc:  # e.g. OverflowError, ValueError('math domain error'): this run fails
            status, error, failed_at = "failed", f"{type(exc).__name__}: {exc}", t
            break
        if sig_names is None:
            sig_names = list(sigs)
            sig_log = np.full((n, len(sig_names)), np.nan)
        try:
            dist = disturbance.at(t) if disturbance is not None else no_dist
        except Exception as exc:
            status, error, failed_at = "failed", f"{type(exc).__name__}: {exc}", t
            break
        base[k] = (
            t,
            *state.position_ned,
            *state.euler,
            *state.nu,
            *state.nu_dot,
            state.position_dot[2],
            nan,
            nan,
            nan,
            cmd.delta_s,
            cmd.delta_r,
            cmd.thrust,
            zr.value,
            hr.value,
            sr.value,
            dist.d_out,
            *dist.current_ned,
        )
        sig_log[k] = [sigs.get(name, nan) for name in sig_names]
        if log_hydro:
            hydro_log[k] = plant.hydro_parts_vector()
        if env_names:
            env_log[k] = list(env_of().values())
        if not all(math.isfinite(v) for v in (cmd.delta_s, cmd.delta_r, cmd.thrust)):
            status, error, failed_at = (
                "failed",
                f"non-finite command {cmd} from {type(controller).__name__}",
                t,
            )
            break
        try:
            if disturbance is None:
                state = plant.advance(period, cmd, no_dist)
            else:
                state = plant.advance_sampled(period, cmd, disturbance.at, t)
        except PlantDivergedError as exc:
            status, error, failed_at = "failed", str(exc), exc.time
            break
        except Exception as exc:  # anything else the plant or a disturbance raises ends this run only
            status, error, failed_at = "failed", f"{type(exc).__name__}: {exc}", t
            break
        applied: Command = plant.applied_command
        base[k, i_applied : i_applied + 3] = (applied.delta_s, applied.delta_r, applied.thrust)
        done = k + 1
        if progress is not None and done % progress_every == 0:
            try:
                progress(done * period, duration)
            except Exception as exc:  # e.g. the run's wall-clock limit: it fails, keeping its rows
                status, error, failed_at = "failed", f"{type(exc).__name__}: {exc}", done * period
                break
        if observer is not None and done % progress_every == 0:
            logs = _logs(base, sig_names, sig_log, hydro_names, hydro_log, env_names, env_log)
            observed = _observe(observer, logs, observed, done)
    logs = _logs(base, sig_names, sig_log, hydro_names, hydro_log, env_names, env_log)
    if observer is not None:
        _observe(observer, logs, observed, done)
    return logs, status, error, failed_at, done


def _signal_table(sig: Signal, n: int, period: float) -> list[list[float]]:
    """:func:`~auv_env.loop.tabulate.tabulate_signal` as lists of floats (the same numbers, less numpy).

    A :class:`~auv_env.sim.references.Constant` (its own class, whose ``at`` ignores the time) is
    sampled once.
    """
    if type(sig) is Constant:
        r = sig.at(0.0)
        return [[float(r.value), float(r.d1), float(r.d2), float(r.d3)]] * n
    out = []
    for k in range(n):
        r = sig.at(k * period)
        out.append([float(r.value), float(r.d1), float(r.d2), float(r.d3)])
    return out


def _fast_loop(
    plant, controller, n, period, depth_ref, heading_ref, speed_ref, disturbance, sensing,
    dist_rng, initial, log_hydro, progress, duration, observer, stepping,
):  # fmt: skip  # noqa: ANN001, ANN202
    """The loop for the 6-DOF plant: the same numbers as :func:`_loop`, less Python per period.

    References and disturbances do not depend on the state: they are tabulated first
    (:mod:`auv_env.loop.tabulate`, the same arithmetic and call order), the plant steps through a
    table of its per-step inputs (one MuJoCo call for a period whose inputs do not change) and
    hands back its state as plain floats. A period's log row is one tuple appended to a list
    (the blocks are built when the run ends, or when the observer asks); the ``env.*`` signals are
    computed from the plugin's environment blocks after the loop with the arithmetic of
    :func:`auv_env.sim.environment.signals` (:func:`auv_env.plants.batched.env_signals`); the visual
    fin bodies are turned once, at the end.
    """
    dt = plant.timestep
    steps = steps_for(period, dt)
    zr_t = _signal_table(depth_ref, n, period)
    hr_t = _signal_table(heading_ref, n, period)
    sr_t = _signal_table(speed_ref, n, period)
    dist_log, dist_steps = tabulate.tabulate_disturbance(disturbance, dist_rng, n, period, dt, steps)
    ud = plant.physics.userdata_rows(dist_steps)  # the plugin's inputs by the adapter's layout
    uniform = (ud == ud[:, :1]).all(axis=(1, 2)).tolist()  # periods whose inputs do not change

    plant.reset(initial)
    row = plant.row()
    nrow = len(row)
    if stepping:  # nothing reads MuJoCo's own sensors: step what the physics needs
        plant.fast_stepping()
    controller.reset()
    nbase = len(BASE_COLUMNS)
    # per period: the state row at its start, the applied command at its end, the command
    state_rows: list[tuple[float, ...]] = []
    applied_rows: list[list[float]] = []
    cmd_rows: list[tuple[float, float, float]] = []
    sig_names: list[str] | None = None
    sig_rows: list[list[float]] = []
    hydro_names, hydro_log, env_of, env_names, _ = _extra_logs(plant, n, log_hydro)
    phys = plant.physics
    env_view = plant.environment_view()
    env_raw = np.full((n, len(env_view)), np.nan) if env_names else None
    floor = np.zeros(n, dtype=bool)
    has_floor = phys.floor_geom >= 0
    weight, buoyancy = phys.weight, phys.buoyancy

    def logs_of(lo: int, hi: int) -> list[tuple[list[str], np.ndarray]]:
        """The log blocks of rows lo..hi-1 (:func:`_logs`' pairs)."""
        k = hi - lo
        base = np.empty((k, nbase))  # BASE_COLUMNS: t, state, *_dot, z_dot, applied, command, refs, dist
        base[:, 0] = np.arange(lo, hi) * period  # k * period, as the loop's t
        states = np.array(state_rows[lo:hi], dtype=float).reshape(k, nrow)
        base[:, 1:19], base[:, 19] = states[:, 1:19], states[:, 21]  # x ... r_dot, z_dot
        base[:, 20:23] = np.array(applied_rows[lo:hi], dtype=float).reshape(k, 3)
        base[:, 23:26] = np.array(cmd_rows[lo:hi], dtype=float).reshape(k, 3)
        base[:, 26:29] = refs[lo:hi]
        base[:, 29:33] = dist_log[lo:hi]
        sig_log = None
        if sig_names is not None:
            sig_log = np.array(sig_rows[lo:hi], dtype=float).reshape(hi - lo, len(sig_names))
        env_log = np.empty((hi - lo, len(env_names)))
        if env_names:
            env_log = env_signals(env_raw[lo:hi], np.full(k, weight), np.full(k, buoyancy), floor[lo:hi])
        return _logs(base, sig_names, sig_log, hydro_names, hydro_log[lo:hi], env_names, env_log)

    observed = 0  # rows already passed to the observer
    applied = plant.applied_view()
    status, error, failed_at = "ok", None, None
    done = 0
    nan = math.nan
    isfinite = math.isfinite
    progress_every = max(1, n // 200)
    ideal = sensing.ideal
    advance = plant.advance_table
    fast_step = fast_step_of(controller)  # the shipped controllers' tuple step, or None
    new_object = object.__new__
    append_state, append_applied, append_cmd = state_rows.append, applied_rows.append, cmd_rows.append
    append_sig = sig_rows.append
    refs = np.array([(z[0], h[0], s[0]) for z, h, s in zip(zr_t, hr_t, sr_t)], dtype=float).reshape(n, 3)
    for k in range(n):
        t = k * period
        # the true state and the references as contract objects, built without their dataclass
        # __init__ (the same attributes in the same order: equal objects; a frozen dataclass's
        # __init__ costs more than the rest of the period's bookkeeping)
        meas = new_object(Measurement)
        m = meas.__dict__
        m["t"], m["depth"], m["depth_rate"] = row[0], row[3], row[21]
        m["phi"], m["theta"], m["psi"], m["u"], m["v"], m["w"], m["p"], m["q"], m["r"] = row[4:13]
        if not ideal:
            meas = sensing.measure(plant, meas)
        zr, hr, sr = zr_t[k], hr_t[k], sr_t[k]
        ref = new_object(Reference)
        m = ref.__dict__
        m["depth"], m["depth_dot"], m["depth_ddot"], m["depth_dddot"] = zr
        m["heading"], m["heading_dot"], m["speed"] = hr[0], hr[1], sr[0]
        try:
            if fast_step is not None:
                c = fast_step(meas, ref)
                vals = controller._sig  # type: ignore[attr-defined]
                if sig_names is None:
                    sig_names = list(controller.signals())
            else:
                cmd = controller.step(meas, ref)
                sigs = controller.signals()
                c = (cmd.delta_s, cmd.delta_r, cmd.thrust)
        except Exception as exc:  # e.g. OverflowError, ValueError('math domain error'): this run fails
            status, error, failed_at = "failed", f"{type(exc).__name__}: {exc}", t
            break
        if fast_step is None:
            if sig_names is None:
                sig_names = list(sigs)
            vals = list(sigs.values())
            if len(vals) != len(sig_names) or list(sigs) != sig_names:  # other keys: by name
                vals = [sigs.get(name, nan) for name in sig_names]
        if log_hydro:
            hydro_log[k] = plant.hydro_parts_vector()
        if env_raw is not None:
            env_raw[k] = env_view
            if has_floor:
                floor[k] = plant.floor_contact()
        if not (isfinite(c[0]) and isfinite(c[1]) and isfinite(c[2])):
            cmd = Command(*c) if fast_step is not None else cmd
            status, error, failed_at = (
                "failed",
                f"non-finite command {cmd} from {type(controller).__name__}",
                t,
            )
            break
        try:
            new = advance(c, ud[k], uniform=uniform[k], show_fins=False)
        except PlantDivergedError as exc:
            status, error, failed_at = "failed", str(exc), exc.time
            break
        except Exception as exc:  # anything else the plant raises ends this run only
            status, error, failed_at = "failed", f"{type(exc).__name__}: {exc}", t
            break
        append_state(row)
        append_applied(applied.tolist())
        append_cmd(c)
        append_sig(vals)
        row = new
        done = k + 1
        if done % progress_every == 0:
            if progress is not None:
                try:
                    progress(done * period, duration)
                except Exception as exc:  # e.g. the run's wall-clock limit: it fails, keeping its rows
                    status, error, failed_at = "failed", f"{type(exc).__name__}: {exc}", done * period
                    break
            if observer is not None:
                observer(_rows(logs_of(observed, done), 0, done - observed))
                observed = done
    plant.show_fins()
    if observer is not None and done > observed:
        observer(_rows(logs_of(observed, done), 0, done - observed))
    return logs_of(0, done), status, error, failed_at, done
