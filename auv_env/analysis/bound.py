r"""The best achievable depth tracking of a scenario: a clairvoyant optimum (``auv bound``).

The bound is the minimum over every stern-plane and thrust history within the real limits
(deflection, rate, thrust) of the tracking cost

.. math::  J = \int_{t \ge 10} (z - z_d)^2 \, dt + w_\delta \int \dot\delta_s^2 \, dt

on the scenario's vertical-plane model (:mod:`auv_env.plants.vplane`, the same coefficients as the plant),
with the disturbance (D_out, current) known in advance over the whole run. A causal controller
knows less, so its cost cannot be lower (up to the small fin-motion term and the discretization,
see below): the bound says how far a controller is from the best possible.

Transcription: direct multiple shooting over the whole horizon, intervals of ``interval`` [s]
(default 0.1 s), ``substeps`` RK4 steps each; the applied fin is a state at the nodes, linear in
time between them (so its rate is piecewise constant and the rate limit is a linear constraint),
the thrust is held over each interval. The disturbance is sampled where the plant samples it (every
physics step) and enters each interval through its start, middle and end values. The squared
error is integrated with the trapezoidal rule on the nodes. IPOPT (``tol``, exact Hessian) solves
it from a warm start: the model flown by a saturated cascaded PD (depth -> pitch -> fin).

The NLP is an MX graph that maps the SX step over the intervals (not expanded into one SX graph:
the expanded Hessian of 1000 intervals is about 5 million instructions and took minutes to build,
most of a solve). What a draw changes enters as parameters (the initial state, the reference at
the nodes, the disturbance) or bounds (limits, the thrust held or free), so a
:class:`SolverCache` builds one NLP per structure and solves it for every draw of a Monte Carlo
and both thrust modes; ``BoundOptions.jit`` compiles it (once) with the system C compiler.

The optimal inputs are then re-simulated on the plant's timestep and sampled at the controller
sample time of the scenario, and the run metrics (:func:`auv_env.task.metrics.compute_metrics`) are
computed from those samples, so the RMS values use the same windows and rectangle sums as a run's.

With waves (a scenario with ``[disturbance.waves]``) the model is the vertical-plane model with the
plugin's wave field (:mod:`auv_env.plants.vplane`: the north position joins the state, the time the
disturbance), valid while the whole hull is under water; the optimum keeps the hull's top below
the wave surface at every node (:meth:`auv_env.plants.vplane.PlaneModel.hull_top`), so it bounds every run
that stays fully submerged. That constraint is imposed only when the optimum without it breaks the
surface (``hull_constraint = "auto"``: then the two optima are the same).

``w_delta`` (``fin_rate_weight``, default 1e-3 m^2 s^2 / rad^2) only regularizes the fin (an
unweighted optimum may chatter where it does not matter); at 0.1 rad/s of fin motion over 90 s it
adds 1e-3 m^2 s to a tracking cost of order 10 m^2 s.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import time
from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np

from auv_env.core.files import atomic_write_json, atomic_write_parquet, write_png
from auv_env.core.seeding import seed_rngs
from auv_env.plants import vplane
from auv_env.scenario import build
from auv_env.sim import references
from auv_env.task import metrics as metrics_lib

#: the run metrics' main window starts here [s] (``rms_depth_error``: t >= 10 s)
WINDOW_START = 10.0
#: the pitch beyond which a run counts as lost (the leaderboard's verdict) [rad]; the bound keeps within it
MAX_PITCH = math.radians(60.0)
#: a fin within this of its limit counts as saturated in the bound's metrics [rad] (IPOPT stays inside)
SATURATION_TOL = 1e-4


@dataclasses.dataclass(frozen=True)
class BoundOptions:
    """Settings of the optimal-control problem.

    Attributes:
        interval: shooting interval [s] (a whole multiple of the plant timestep).
        substeps: RK4 steps per interval.
        fin_rate_weight: w_delta, weight on the integral of the fin rate squared [m^2 s^2/rad^2].
        tol: IPOPT's convergence tolerance (``tol``).
        max_iter: IPOPT's iteration limit.
        window_start: the cost integrates the squared depth error from this time on [s].
        max_pitch: |theta| stays within this at the nodes from ``window_start`` on [rad] (inf:
            free). Default 60 deg: a run beyond it there is lost, and the unconstrained optimum
            does use steep dives where the horizon ends (it slows the vehicle down).
        thrust: ``"free"`` (any history within the thrust limits: the bound of the issue) or
            ``"nominal"`` (held at X_prop: what the stern plane alone can do).
        hull_clearance: with waves, the hull's top stays at least this far below the local wave
            surface at every node and hull station (:meth:`auv_env.plants.vplane.PlaneModel.hull_top`)
            [m]; 0: the bound of the runs that stay submerged.
        hull_constraint: ``"auto"`` (solve without the hull-top constraint, impose it only if that
            optimum breaks the surface: the same optimum, cheaper) or ``"always"``.
        jit: compile the NLP's functions with the system C compiler (CasADi ``jit``, ``gcc -O1``):
            the same numbers, each IPOPT iteration several times faster, after a compilation of
            one to a few minutes per NLP: worth it for many solves of one structure (a
            :class:`SolverCache` reused over a Monte Carlo's draws).
    """

    interval: float = 0.1
    substeps: int = 2
    fin_rate_weight: float = 1e-3
    tol: float = 1e-8
    max_iter: int = 3000
    window_start: float = WINDOW_START
    max_pitch: float = MAX_PITCH
    thrust: str = "free"
    hull_clearance: float = 0.0
    hull_constraint: str = "auto"
    jit: bool = False

    def __post_init__(self) -> None:
        for name, ok, must in (
            ("interval", self.interval > 0, "> 0 [s]"),
            ("substeps", isinstance(self.substeps, int) and self.substeps >= 1, "an integer >= 1"),
            ("fin_rate_weight", self.fin_rate_weight >= 0, ">= 0"),
            ("tol", self.tol > 0, "> 0"),
            ("max_iter", isinstance(self.max_iter, int) and self.max_iter >= 1, "an integer >= 1"),
            ("max_pitch", self.max_pitch > 0, "> 0 [rad] (inf: free)"),
            ("thrust", self.thrust in ("free", "nominal"), "'free' or 'nominal'"),
            ("hull_clearance", self.hull_clearance >= 0, ">= 0 [m]"),
            ("hull_constraint", self.hull_constraint in ("auto", "always"), "'auto' or 'always'"),
            ("jit", isinstance(self.jit, bool), "True or False"),
        ):
            if not ok:
                raise ValueError(
                    f"BoundOptions.{name} = {getattr(self, name)!r} is out of range: must be {must}"
                )


@dataclasses.dataclass
class BoundResult:
    """The optimum and its re-simulation.

    Attributes:
        scenario: the scenario's name.
        cost: the optimal J [m^2 s].
        cost_tracking: its tracking part [m^2 s].
        cost_fin: its fin-motion part [m^2 s].
        metrics: run metrics of the re-simulated optimum (see :func:`auv_env.task.metrics.compute_metrics`).
        solver: IPOPT's status, success, iterations, tolerance and wall time, and the transcription.
        nodes: the optimal trajectory at the shooting nodes: t, u, w, q, z, theta, delta_s, thrust,
            z_ref, d_out, current_n, current_d.
        columns: the re-simulated optimum at the controller samples (the run column names).
        node_vs_resim: max |z| difference between the nodes and the re-simulation [m].
    """

    scenario: str
    cost: float
    cost_tracking: float
    cost_fin: float
    metrics: dict[str, float]
    solver: dict[str, Any]
    nodes: dict[str, np.ndarray]
    columns: dict[str, np.ndarray]
    node_vs_resim: float

    def summary(self) -> dict[str, Any]:
        """What ``bound.json`` holds."""
        return {
            "scenario": self.scenario,
            "cost": self.cost,
            "cost_tracking": self.cost_tracking,
            "cost_fin": self.cost_fin,
            "rms_depth_error": self.metrics["rms_depth_error"],
            "max_depth_error": self.metrics["max_depth_error"],
            "rms_depth_error_disturbance": self.metrics["rms_depth_error_disturbance"],
            "rms_depth_error_late": self.metrics["rms_depth_error_late"],
            "metrics": self.metrics,
            "solver": self.solver,
            "node_vs_resim_max_abs_z": self.node_vs_resim,
        }


# ------------------------------------------------------------------------------------------
# the scenario's inputs on a time grid


def _dist_rng(seed: int) -> np.random.Generator:
    """The generator the runner hands to the disturbance (the second of :func:`seed_rngs`)."""
    return seed_rngs(seed)[1]


def scenario_inputs(
    settings: Mapping[str, Any], dt: float, n: int, nd: int = vplane.ND
) -> tuple[np.ndarray, np.ndarray]:
    """(z_ref [m], d (n+1, nd)) at t = 0, dt, ..., n dt, sampled in time order as the runner does.

    ``nd`` = 4 (a plane model with waves): the fourth column is the time.
    """
    ref = build.make_signal(settings["reference"]["depth"])
    if ref is None:
        ref = references.Constant(float(settings["initial"]["position"][2]))
    source = build.make_disturbance(settings)
    if source is not None:
        source.reset(_dist_rng(int(settings["seed"])))
    t = np.arange(n + 1) * dt
    z_ref = np.array([ref.at(float(tk)).value for tk in t])
    d = np.zeros((n + 1, nd))
    if nd > vplane.ND:
        d[:, vplane.ND] = t
    if source is not None:
        for k, tk in enumerate(t):
            s = source.at(float(tk))
            d[k] = (s.d_out, s.current_ned[0], s.current_ned[2])
    return z_ref, d


def initial_state(settings: Mapping[str, Any], nx: int = vplane.NX) -> np.ndarray:
    """(u, w, q, z, theta) of the scenario's initial state (and x_n for ``nx`` = 6: with waves)."""
    i = settings["initial"]
    x = [i["nu"][0], i["nu"][2], i["nu"][4], i["position"][2], i["euler"][1], i["position"][0]]
    return np.array(x[:nx], dtype=float)


def _pd_guess(
    step: ca.Function, x0: np.ndarray, z_ref: np.ndarray, d: np.ndarray, lim: vplane.Limits, thrust: float
) -> tuple[np.ndarray, np.ndarray]:
    """Warm start: the model flown by a saturated cascaded PD; (states (N+1, nx), fins (N+1,))."""
    n = len(z_ref) - 1
    fin_lim = min(lim.fin_limit, 0.5)
    xs, ds = np.empty((n + 1, len(x0))), np.zeros(n + 1)
    xs[0] = x0
    for k in range(n):
        u, w, q, z, th = xs[k][: vplane.NX]
        th_d = float(np.clip(0.3 * (z - z_ref[k]), -0.4, 0.4))  # too deep: nose up
        ds[k] = float(np.clip(1.5 * (th - th_d) + 1.5 * q, -fin_lim, fin_lim))
        a = [ds[k], thrust]
        nxt = np.asarray(step(xs[k], a, a, d[2 * k], d[2 * k + 1], d[2 * k + 2])).ravel()
        xs[k + 1] = nxt if np.all(np.isfinite(nxt)) else xs[k]
    ds[n] = ds[n - 1]
    return xs, ds


# ------------------------------------------------------------------------------------------


def warm_start(
    warm: Mapping[str, np.ndarray], t_nodes: np.ndarray, x0: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(states (N+1, nx), fins (N+1,), thrusts (N,)) at ``t_nodes`` from another trajectory.

    ``warm`` holds ``t`` and the columns ``u, w, q, z, theta, delta_s, thrust`` (a
    :attr:`BoundResult.nodes`, e.g. the no-wave optimum, or a run's columns), linearly
    interpolated; a missing ``x_n`` (north position) is integrated from x0's along the path.
    """
    t = np.asarray(warm["t"], dtype=float)
    cols = [np.interp(t_nodes, t, np.asarray(warm[k], dtype=float)) for k in vplane.STATES]
    if len(x0) > vplane.NX:
        if "x_n" in warm:
            cols.append(np.interp(t_nodes, t, np.asarray(warm["x_n"], dtype=float)))
        else:
            u, w, th = cols[0], cols[1], cols[4]
            rate = u * np.cos(th) + w * np.sin(th)
            steps = 0.5 * (rate[1:] + rate[:-1]) * np.diff(t_nodes)
            cols.append(x0[vplane.NX] + np.concatenate([[0.0], np.cumsum(steps)]))
    xs = np.column_stack(cols)
    xs[0] = x0
    ds = np.interp(t_nodes, t, np.asarray(warm["delta_s"], dtype=float))
    th = np.interp(t_nodes[:-1], t, np.asarray(warm["thrust"], dtype=float))
    return xs, ds, th


def _window_weights(t_nodes: np.ndarray, window_start: float, h: float) -> np.ndarray:
    """Trapezoidal weights of the squared error over t >= ``window_start`` at the nodes."""
    n = len(t_nodes) - 1
    wts = np.where(t_nodes >= window_start - 1e-9, h, 0.0)
    first = int(np.argmax(wts > 0)) if np.any(wts > 0) else n
    wts[first] *= 0.5
    wts[-1] *= 0.5
    return wts


#: IPOPT's settings besides the tolerance and iteration limit (BoundOptions)
IPOPT_OPTIONS = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}
#: the C compiler's flags for ``BoundOptions.jit``
JIT_FLAGS = ("-O1",)


class SolverCache:
    """The bound's NLP solvers built so far, by structure; a solve reuses one of the same structure.

    The NLP's structure is the plane model (its coefficients and sea: :attr:`vplane.PlaneModel.f`
    serialized), the number of intervals, the options that shape it (interval, substeps, cost
    window and weight, tolerance, iteration limit, jit) and whether the fin rate limit and the
    hull-top constraint are there. Everything else a draw changes enters as a parameter (the
    initial state, the reference, the disturbance) or a bound (the fin, pitch and thrust limits,
    the thrust held or free, the rate limit's value, the hull clearance), so the draws of a Monte
    Carlo and the free and nominal-thrust bounds of one scenario share one NLP (and, with
    ``BoundOptions.jit``, one compilation). An explicit object: pass the same one to each
    :func:`compute_bound` call that should share it.

    Attributes:
        built: how many NLPs this cache has built.
    """

    def __init__(self) -> None:
        self._solvers: dict[tuple[Any, ...], ca.Function] = {}
        self.built = 0

    def solver(
        self, model: vplane.PlaneModel, options: BoundOptions, n: int, rate_limited: bool, with_hull: bool
    ) -> ca.Function:
        """The IPOPT solver of this structure (built on first use)."""
        o = options
        shape = (o.interval, o.substeps, o.window_start, o.fin_rate_weight, o.tol, o.max_iter, o.jit)
        hull = model.hull_top.serialize() if with_hull else ""
        key = (model.f.serialize(), hull, n, shape, rate_limited, with_hull)
        if key not in self._solvers:
            self._solvers[key] = _build_solver(model, options, n, rate_limited, with_hull)
            self.built += 1
        return self._solvers[key]


def _build_solver(
    model: vplane.PlaneModel, options: BoundOptions, n: int, rate_limited: bool, with_hull: bool
) -> ca.Function:
    """The multiple-shooting NLP (see the module docstring) as an IPOPT solver with parameters.

    Variables: X (nx x N+1), delta (N+1), thrust (N). Parameters: x0 (nx), z_ref (N+1), the
    disturbance at the start, middle and end of each interval (nd x N each, column-major).
    Constraints: x0, the N defects, the N fin increments (if rate limited), the hull tops at the
    nodes (if ``with_hull``).
    """
    nx, nd, h = model.nx, model.nd, options.interval
    t_nodes = np.arange(n + 1) * h
    step = model.rk4(h, options.substeps)
    X = ca.MX.sym("X", nx, n + 1)
    DS = ca.MX.sym("DS", 1, n + 1)
    TH = ca.MX.sym("TH", 1, n)
    P = ca.MX.sym("P", nx + n + 1 + 3 * nd * n)
    x0 = P[:nx]
    z_ref = P[nx : nx + n + 1].T
    off = nx + n + 1
    D0, DM_, D1 = (ca.reshape(P[off + i * nd * n : off + (i + 1) * nd * n], nd, n) for i in range(3))
    a0 = ca.vertcat(DS[:, :-1], TH)
    a1 = ca.vertcat(DS[:, 1:], TH)
    x_next = step.map(n, "serial")(X[:, :-1], a0, a1, D0, DM_, D1)
    g = [ca.reshape(X[:, 0] - x0, -1, 1), ca.reshape(X[:, 1:] - x_next, -1, 1)]
    dds = DS[:, 1:] - DS[:, :-1]
    if rate_limited:
        g.append(ca.reshape(dds, -1, 1))
    if with_hull:  # the model holds only with the whole hull under water: its top below the surface
        tops = model.hull_top.map(n + 1, "serial")(X, ca.DM(t_nodes).T)
        g.append(ca.reshape(tops, -1, 1))
    wts = _window_weights(t_nodes, options.window_start, h)
    e = X[3, :] - z_ref
    j_track = ca.sum2(ca.DM(wts).T * e**2)
    j_fin = options.fin_rate_weight * ca.sumsqr(dds) / h
    w = ca.vertcat(ca.reshape(X, -1, 1), ca.reshape(DS, -1, 1), ca.reshape(TH, -1, 1))
    nlp = {"x": w, "p": P, "f": j_track + j_fin, "g": ca.vertcat(*g)}
    opts: dict[str, Any] = {
        "ipopt.tol": options.tol,
        "ipopt.max_iter": options.max_iter,
        **IPOPT_OPTIONS,
        # the MX graph maps the SX step over the intervals: expanding it into one SX graph made
        # IPOPT's Hessian of 1000 intervals 5 million instructions, minutes to build
        "expand": False,
    }
    if options.jit:
        opts.update({"jit": True, "compiler": "shell", "jit_options": {"flags": list(JIT_FLAGS)}})
    return ca.nlpsol("bound", "ipopt", nlp, opts)


def compute_bound(
    settings: Mapping[str, Any],
    options: BoundOptions = BoundOptions(),
    warm: Mapping[str, np.ndarray] | None = None,
    cache: SolverCache | None = None,
) -> BoundResult:
    """Solves the scenario's clairvoyant optimal-tracking problem (see the module docstring).

    Args:
        settings: a resolved scenario (:func:`auv_env.scenario.load.load_scenario`).
        options: the transcription and solver settings.
        warm: a trajectory to start IPOPT from (see :func:`warm_start`; default: the model flown
            by a saturated cascaded PD).
        cache: the NLPs built so far (:class:`SolverCache`): a scenario family (the draws of a
            Monte Carlo, the free and the nominal thrust) builds its NLP once and solves it per
            draw; default: a new one (this call builds its own).

    Raises:
        ValueError: the interval is not a whole multiple of the plant timestep, or the duration not a
            whole number of intervals.
    """
    model = vplane.model_for(settings)
    lim = vplane.limits_for(settings, model.params)
    dt = float(settings["plant"]["timestep"])
    duration = float(settings["duration"])
    h = options.interval
    per = round(h / dt)
    if per < 1 or abs(per * dt - h) > 1e-9 * h or per % 2:
        raise ValueError(f"bound interval {h!r} s must be an even multiple of plant.timestep = {dt!r} s")
    n = round(duration / h)
    if abs(n * h - duration) > 1e-9 * max(1.0, duration):
        raise ValueError(f"duration {duration!r} s is not a whole number of bound intervals ({h!r} s)")
    fine_n = n * per
    nx = model.nx
    z_ref_fine, d_fine = scenario_inputs(settings, dt, fine_n, model.nd)
    half = per // 2
    d_half = d_fine[::half]  # values at t = 0, h/2, h, ...
    z_ref = z_ref_fine[::per]
    t_nodes = np.arange(n + 1) * h
    thrust_nom = float(model.params.coef["X_prop"])
    reduced = model.kind == "reduced3"

    step = model.rk4(h, options.substeps)
    x0 = initial_state(settings, nx)
    if warm is None:
        x_guess, ds_guess = _pd_guess(step, x0, z_ref, d_half, lim, thrust_nom)
        th_guess = np.full(n, np.clip(thrust_nom, lim.thrust_min, lim.thrust_max))
    else:
        x_guess, ds_guess, th_guess = warm_start(warm, t_nodes, x0)

    wts = _window_weights(t_nodes, options.window_start, h)
    fin = lim.fin_limit if math.isfinite(lim.fin_limit) else 1e20
    # the pitch bound holds where the verdict looks (t >= window_start)
    pitch_lim = np.where(t_nodes >= options.window_start - 1e-9, options.max_pitch, np.inf)
    free = np.full((n + 1, nx - vplane.NX), np.inf)
    x_lo = np.column_stack([np.full((n + 1, 4), -np.inf), -pitch_lim, -free]).ravel()
    x_hi = np.column_stack([np.full((n + 1, 4), np.inf), pitch_lim, free]).ravel()
    lbx = np.concatenate([x_lo, np.full(n + 1, -fin), np.full(n, lim.thrust_min)])
    ubx = np.concatenate([x_hi, np.full(n + 1, fin), np.full(n, lim.thrust_max)])
    if reduced or options.thrust == "nominal":  # eq. (2) has no thrust: hold it at the nominal value
        lbx[-n:] = ubx[-n:] = thrust_nom
    if math.isfinite(lim.fin_rate):  # the servo state starts at 0 (plugin reset)
        lbx[nx * (n + 1)] = ubx[nx * (n + 1)] = 0.0
    w0 = np.concatenate([x_guess.T.ravel(order="F"), ds_guess, np.clip(th_guess, lbx[-n:], ubx[-n:])])
    nxs = nx * (n + 1)
    # the parameters: the initial state, the reference at the nodes, the disturbance at the
    # start, middle and end of each interval (column-major, as the NLP reads them)
    d_at = (d_half[0:-1:2], d_half[1::2], d_half[2::2])
    par = np.concatenate([x0, z_ref, *(d.ravel() for d in d_at)])
    rate_limited = math.isfinite(lim.fin_rate)
    cache = cache if cache is not None else SolverCache()

    def solve(with_hull: bool, start: np.ndarray) -> tuple[dict[str, Any], dict[str, Any]]:
        solver = cache.solver(model, options, n, rate_limited, with_hull)
        lo = [np.zeros(nx * (n + 1))]
        hi = [np.zeros(nx * (n + 1))]
        if rate_limited:
            lo.append(np.full(n, -lim.fin_rate * h))
            hi.append(np.full(n, lim.fin_rate * h))
        if with_hull:
            lo.append(np.full(vplane.HULL_STATIONS * (n + 1), -np.inf))
            hi.append(np.full(vplane.HULL_STATIONS * (n + 1), -options.hull_clearance))
        out = solver(x0=start, p=par, lbx=lbx, ubx=ubx, lbg=np.concatenate(lo), ubg=np.concatenate(hi))
        return out, solver.stats()

    def node_top(wv: np.ndarray) -> float:
        xs_ = wv[:nxs].reshape((n + 1, nx)).T
        return float(np.max(np.asarray(model.hull_top.map(n + 1)(xs_, t_nodes))))

    wall0 = time.perf_counter()
    # the hull-top constraint is costly (stations x wave components at every node): solve without
    # it first; if that optimum keeps the hull under water it is also the optimum with it (the
    # constrained problem's feasible set holds it and is smaller); otherwise re-solve with it
    hull = "none (no waves)"
    with_hull = model.hull_top is not None and options.hull_constraint == "always"
    sol, stats = solve(with_hull, w0)
    wopt = np.asarray(sol["x"]).ravel()
    if model.hull_top is not None:
        hull = "imposed"
        if not with_hull:
            hull = "inactive (the optimum without it keeps the hull under water)"
            if node_top(wopt) > -options.hull_clearance:
                hull = "imposed (the optimum without it broke the surface)"
                first_iter = int(stats["iter_count"])
                sol, stats = solve(True, wopt)
                stats["iter_count"] = int(stats["iter_count"]) + first_iter
                wopt = np.asarray(sol["x"]).ravel()
    wall = time.perf_counter() - wall0
    x_opt = wopt[:nxs].reshape((n + 1, nx))
    ds_opt = wopt[nxs : nxs + n + 1]
    th_opt = wopt[nxs + n + 1 :]
    e_opt = x_opt[:, 3] - z_ref
    cost_track = float(np.sum(wts * e_opt**2))
    cost_fin = float(options.fin_rate_weight * np.sum(np.diff(ds_opt) ** 2) / h)

    columns, z_fine_nodes = _resimulate(settings, model, ds_opt, th_opt, x_opt, z_ref_fine, d_fine, per)
    met = metrics_lib.compute_metrics(columns, fin_limit=lim.fin_limit)
    if math.isfinite(lim.fin_limit):
        met["saturation_fraction"] = float(
            np.mean(np.abs(columns["delta_s"]) >= lim.fin_limit - SATURATION_TOL)
        )
    met["max_abs_theta"] = float(np.max(np.abs(columns["theta"])))
    if "env.hull_top" in columns:
        met["max_hull_top"] = float(np.max(columns["env.hull_top"]))
    nodes = {
        "t": t_nodes,
        **{name: x_opt[:, i] for i, name in enumerate(model.states)},
        "delta_s": ds_opt,
        "thrust": np.append(th_opt, th_opt[-1]),
        "z_ref": z_ref,
        "d_out": d_fine[::per, 0],
        "current_n": d_fine[::per, 1],
        "current_d": d_fine[::per, 2],
    }
    solver_info = {
        "solver": "ipopt",
        "status": stats["return_status"],
        "success": bool(stats["success"]),
        "iterations": int(stats["iter_count"]),
        "tol": options.tol,
        "wall_time_s": wall,
        # where the time went: IPOPT's calls of the NLP's functions and derivatives [s]
        "evaluation_s": float(sum(v for k, v in stats.items() if k.startswith("t_wall_nlp_"))),
        "nlps_built": cache.built,
        "transcription": "direct multiple shooting, RK4",
        "intervals": n,
        **dataclasses.asdict(options),
        "model": model.kind,
        "waves": model.waves is not None,
        "hull_constraint": hull,
        "warm_start": "given trajectory" if warm is not None else "saturated cascaded PD",
        "limits": dataclasses.asdict(lim),
    }
    return BoundResult(
        scenario=str(settings["name"]),
        cost=float(sol["f"]),
        cost_tracking=cost_track,
        cost_fin=cost_fin,
        metrics=met,
        solver=solver_info,
        nodes=nodes,
        columns=columns,
        node_vs_resim=float(np.max(np.abs(z_fine_nodes - x_opt[:, 3]))),
    )


def _resimulate(
    settings: Mapping[str, Any],
    model: vplane.PlaneModel,
    ds: np.ndarray,
    th: np.ndarray,
    x_nodes: np.ndarray,
    z_ref_fine: np.ndarray,
    d_fine: np.ndarray,
    per: int,
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The optimum on the plant timestep, each interval from its node.

    Returns:
        The columns at the controller samples, and z at the end of each interval (its node's next).
    """
    x0 = x_nodes[0]
    dt = float(settings["plant"]["timestep"])
    n = len(th)
    fine_n = n * per
    s = (np.arange(fine_n + 1) % per) / per
    k = np.minimum(np.arange(fine_n + 1) // per, n - 1)
    s[-1] = 1.0
    ds_fine = ds[k] + s * (ds[k + 1] - ds[k])
    th_fine = th[k]
    # each interval restarts from its node (as the transcription does), then physics steps of dt:
    # fin linear between the ends of each step, the disturbance at the step's ends (midpoint: mean)
    step = model.rk4(dt, 1)
    inner = step.mapaccum("interval", per)
    a0 = np.vstack([ds_fine[:-1], th_fine[:-1]])
    a1 = np.vstack([ds_fine[1:], th_fine[:-1]])
    d0, d1 = d_fine[:-1].T, d_fine[1:].T
    out = inner.map(n)(x_nodes[:-1].T, a0, a1, d0, 0.5 * (d0 + d1), d1)
    xs = np.empty((fine_n + 1, model.nx))
    xs[0] = x0
    xs[1:] = np.asarray(out).T
    ends = xs[per::per, 3]
    # controller samples: every per_ctrl physics steps
    ctrl_dt = _sample_time(settings)
    per_ctrl = max(1, round(ctrl_dt / dt))
    idx = np.arange(0, fine_n, per_ctrl)
    cols = {
        "t": idx * dt,
        "u": xs[idx, 0],
        "w": xs[idx, 1],
        "q": xs[idx, 2],
        "z": xs[idx, 3],
        "theta": xs[idx, 4],
        "delta_s": ds_fine[idx],
        "delta_s_cmd": ds_fine[idx],
        "thrust": th_fine[idx],
        "z_ref": z_ref_fine[idx],
        "d_out": d_fine[idx, 0],
        "current_n": d_fine[idx, 1],
        "current_d": d_fine[idx, 2],
    }
    if model.hull_top is not None:  # the height of the hull's top above the local surface
        tops = np.asarray(model.hull_top.map(len(idx))(xs[idx].T, idx * dt))
        cols["x_n"] = xs[idx, vplane.NX]
        cols["env.hull_top"] = np.max(tops, axis=0)
    return cols, np.concatenate([[x0[3]], ends])


def _sample_time(settings: Mapping[str, Any]) -> float:
    """The depth controller's sample time [s] (the run metrics' sample spacing)."""
    ctrl = settings["controller"]
    table = ctrl.get("depth", ctrl) if ctrl.get("name") == "composite" else ctrl
    return float(table.get("sample_time", 0.01))


# ------------------------------------------------------------------------------------------
# outputs


def write_bound(result: BoundResult, out_dir: str | pathlib.Path) -> pathlib.Path:
    """Writes ``bound.json``, ``trajectory.parquet`` (nodes), ``samples.parquet`` and ``bound.png``."""
    import pyarrow as pa

    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_parquet(out / "trajectory.parquet", pa.table(result.nodes))
    atomic_write_parquet(out / "samples.parquet", pa.table(result.columns))
    figure(result, out / "bound.png")
    return atomic_write_json(out / "bound.json", result.summary())


def figure(result: BoundResult, path: pathlib.Path) -> pathlib.Path:
    """Depth and reference, depth error, optimal fin and thrust, D_out over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = result.columns
    t = c["t"]
    fig, ax = plt.subplots(4, 1, figsize=(10, 8.5), sharex=True, constrained_layout=True)
    ax[0].plot(t, c["z_ref"], "k--", lw=1, label="z_d")
    ax[0].plot(t, c["z"], lw=1.2, label="optimal z")
    ax[0].invert_yaxis()
    ax[0].set_ylabel("depth z [m]")
    ax[0].legend(loc="upper right")
    ax[0].set_title(
        f"{result.scenario}: the clairvoyant optimum, RMS depth error (t >= 10 s) "
        f"{result.metrics['rms_depth_error']:.3g} m ({result.solver['status']})"
    )
    ax[1].plot(t, c["z"] - c["z_ref"], lw=1.2)
    ax[1].axvline(WINDOW_START, color="0.6", lw=0.8, ls=":")
    ax[1].set_ylabel("z - z_d [m]")
    lim = result.solver["limits"]["fin_limit"]
    ax[2].plot(t, np.degrees(c["delta_s"]), lw=1.2)
    if math.isfinite(lim):
        for s in (-1, 1):
            ax[2].axhline(s * math.degrees(lim), color="r", lw=0.8, ls="--")
    ax[2].set_ylabel("stern plane [deg]")
    ax3 = ax[3]
    ax3.plot(t, c["d_out"], color="tab:gray", lw=1.0, label="D_out [N m]")
    ax3.plot(t, c["thrust"], color="tab:green", lw=1.0, label="thrust [N]")
    ax3.legend(loc="upper right")
    ax3.set_xlabel("t [s]")
    for a in ax:
        a.grid(alpha=0.3)
    write_png(fig, path, dpi=110)
    plt.close(fig)
    return path
