r"""``nmpc_depth``: nonlinear model-predictive depth control on the vertical-plane model.

At every sample the controller solves a finite-horizon optimal-control problem on
:mod:`auv_env.plants.vplane` (the 6-DOF plant's equations in the vertical plane, the model
file's coefficients) from the measured state (u, w, q, z, theta)::

    min  sum_k (z_k - z_d,k)^2 h + w_rate sum_k (delta_k - delta_k-1)^2 / h + w_end (z_N - z_d,N)^2
         + w_pitch sum_k s_k^2 h
    s.t. x_k+1 = RK4(x_k, delta_k, thrust, D_out_hat),  |delta_k| <= delta_max,
         |delta_k - delta_k-1| <= fin_rate h,  |theta_k| <= theta_max + s_k,  s_k >= 0

over ``horizon`` steps of one sample time h, the stern plane held over each step (as the runner
holds it), the thrust at the vehicle's nominal value (a speed controller holds the speed; this one
sets only the stern plane). The first move is applied. Warm start: the previous solution shifted
by one step.

The solver (``solver``): ``"sqp"`` (default) is the Gauss-Newton SQP of
:mod:`controllers.nmpc_sqp`: the cost is quadratic, so each iteration linearizes the RK4 steps,
condenses the node states away and solves a dense QP in the fin moves and pitch slacks with a QP
solver of the CasADi wheel (``qp_solver``, default ``daqp``); ``sqp_iter`` iterations per sample
(default 2: a real-time iteration with one more), each iterate's states the model rolled out under
its fin plan. Converged, it gives IPOPT's optimum (``tests/test_nmpc_sqp.py``: to 1e-6 rad in the
fins); on ``paper_case1_6dof_limited`` it costs about a tenth of IPOPT's CPU time per sample for the
same tracking. ``"ipopt"``: the same NLP (multiple shooting, in SX) solved by IPOPT to ``tol``
within ``max_iter`` iterations (the controller before the SQP).

The future reference is the Taylor series of the reference's value and its three derivatives
(what :class:`~auv_env.core.contracts.Reference` carries); for the paper's sine over a 3 s horizon it is
within 2 cm of the true reference, but metres off over 12 s: ``reference_model = "harmonic"`` takes
the reference as an offset plus a sinusoid whose frequency follows from the derivatives
(omega^2 = -z_d(3) / z_d(1)), exact for a sine, the quadratic Taylor series for a constant or a ramp.

Move blocking (``fine_steps``, ``move_block``): the first ``fine_steps`` steps have a fin move each,
then one move per ``move_block`` steps, so that a long horizon keeps few fin variables.

The disturbance is not known: an NDO (discrete disturbance observer) estimates a pitch moment
D_out_hat from the one-step prediction error of the pitch rate,
``D_out_hat += ndo_gain (q_measured - q_predicted) / (dq/dD_out)``, which also absorbs what the
model lacks (roll coupling, the speed loop's thrust). Over the horizon the estimate is held
(``disturbance_model = "constant"``) or extrapolated with its filtered rate of change (``"ramp"``).

The thrust (``thrust_observer_gain`` > 0): the speed loop moves the thrust (1.7-9 N on the paper's
task), which the prediction at ``thrust`` does not know; the thrust observer estimates the thrust
applied over the last step from the surge prediction error (``thrust_hat += gain (u_measured -
u_predicted) / (du/dthrust)``, within the vehicle's thrust limits) and the prediction holds it.
Off by default: with the causal disturbance estimate it tracks worse (0.98 m against 0.88 m RMS on
the paper's task); with the true future D_out it helps (``docs/bound.md``).

``disturbance_model = "harmonic"`` assumes D_out = b(t) + sum_i a_i(t) sin(2 pi t / T_i + phi_i)
with the periods T_i given (``disturbance_periods``, default the paper's 20, 30, 40 s: the family
of the paper's D_out and of ``monte_carlo_disturbance``), the bias b and the amplitudes and
phases unknown, drifting as random walks (``kf_bias_noise``, ``kf_harmonic_noise``). A linear
Kalman filter on (b, and two states per harmonic, rotating at 2 pi / T_i) takes as its measurement
the moment that explains the last step's pitch-rate prediction error (the step's mean, taken at
its middle, ``kf_measurement_noise``), and predicts D_out over the horizon from its estimate. It
knows nothing of when D_out starts or stops (it sees D_out only through the pitch rate).

Signals: ``D_out_hat`` [N m], ``thrust_hat`` [N] (the thrust the prediction assumes), ``solve_time``
[s] (wall clock of the solve, logged with ``log_solve_time = true``: it is not reproducible, so it
is off by default and absent), ``iterations`` (SQP iterations or IPOPT's), ``solved`` (``sqp``: 1
if every QP was solved; ``ipopt``: 1 if IPOPT converged; else 0, and the returned iterate is used),
``z_pred_end`` (predicted depth at the horizon's end [m]).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from auv_env.core.contracts import Command
from controllers.base import (
    Controller,
    ControllerSettings,
    Measurement,
    Reference,
    clip,
    require,
    require_choice,
    require_finite,
    require_limit,
    vehicle_fin_limit,
    vehicle_thrust,
)
from controllers.qp_solvers import QP_OPTIONS

#: the signals ``nmpc_depth`` logs
SIGNALS = ("D_out_hat", "thrust_hat", "solve_time", "iterations", "solved", "z_pred_end")


@dataclasses.dataclass(frozen=True)
class NmpcDepthSettings(ControllerSettings):
    """Settings of ``nmpc_depth``.

    Attributes:
        sample_time: controller sample time, also the prediction step [s].
        horizon: prediction horizon [steps] (>= 2).
        substeps: RK4 steps per prediction step (>= 1).
        w_rate: weight on the squared fin rate [m^2 s^2/rad^2] (>= 0).
        w_end: weight on the squared depth error at the horizon's end [s] (>= 0).
        delta_max: stern-plane limit [rad] (> 0; default the vehicle's fin limit).
        fin_rate: stern-plane rate limit [rad/s] (> 0; inf: none).
        thrust: thrust assumed in the prediction [N] (> 0; default the vehicle's X_prop).
        theta_max: soft bound on the predicted pitch [rad] (in (0, pi/2)).
        w_pitch: weight on the squared excess of pitch over ``theta_max`` [m^2/rad^2] (>= 0).
        ndo_gain: gain of the disturbance observer per sample [-] (in [0, 1]; 0: no estimate).
        thrust_observer_gain: gain per sample of the thrust observer [-] (in [0, 1]; 0: the
            prediction assumes ``thrust``; > 0: the thrust the speed loop applies, estimated from
            the surge prediction error and held over the horizon).
        disturbance_model: the estimate over the horizon: ``"constant"`` (held) or ``"ramp"``
            (extrapolated with its filtered rate of change).
        rate_filter: per-sample smoothing factor of that rate [-] (in (0, 1]).
        disturbance_periods: ``"harmonic"`` only: the periods of D_out's harmonics, comma-separated
            [s] (the paper's D_out family).
        kf_bias_noise: ``"harmonic"``: process noise of the observer's bias [N m / s^0.5] (>= 0).
        kf_harmonic_noise: ``"harmonic"``: process noise of each harmonic's two states
            [N m / s^0.5] (>= 0).
        kf_measurement_noise: ``"harmonic"``: standard deviation of one step's measured moment
            [N m] (> 0).
        move_block: steps per fin move after the first ``fine_steps`` (1: a move every step) (>= 1).
        fine_steps: the first steps with a move each, when ``move_block`` > 1 (>= 0).
        reference_model: the future reference: ``"taylor"`` (cubic Taylor series of the sample) or
            ``"harmonic"`` (offset + sinusoid fitted to the sample's derivatives).
        solver: ``"sqp"`` (the Gauss-Newton SQP of :mod:`controllers.nmpc_sqp`) or ``"ipopt"``.
        qp_solver: ``"sqp"``: the QP solver of the CasADi wheel (``daqp``, ``qpoases``, ``osqp``).
        sqp_iter: ``"sqp"``: SQP iterations per sample (>= 1; 1: the real-time iteration).
        max_iter: ``"ipopt"``: IPOPT's iteration limit per sample (>= 1).
        step_tol: ``"sqp"``: stop iterating when no fin move or slack changes by more [rad] (> 0).
        tol: ``"ipopt"``: IPOPT's tolerance (> 0).
        log_solve_time: whether to log each solve's wall-clock time as the signal ``solve_time``
            (off by default: a wall-clock signal makes two runs differ; absent when off).
    """

    sample_time: float = 0.2
    horizon: int = 30
    substeps: int = 2
    w_rate: float = 1e-3
    w_end: float = 1.0
    delta_max: float = dataclasses.field(default_factory=vehicle_fin_limit)
    fin_rate: float = math.inf
    thrust: float = dataclasses.field(default_factory=vehicle_thrust)
    theta_max: float = 0.6
    w_pitch: float = 100.0
    ndo_gain: float = 0.3
    thrust_observer_gain: float = 0.0
    disturbance_model: str = "ramp"
    rate_filter: float = 0.05
    disturbance_periods: str = "20, 30, 40"
    reference_model: str = "taylor"
    kf_bias_noise: float = 10.0
    kf_harmonic_noise: float = 1.0
    kf_measurement_noise: float = 1.0
    move_block: int = 1
    fine_steps: int = 0
    solver: str = "sqp"
    qp_solver: str = "daqp"
    sqp_iter: int = 2
    max_iter: int = 50
    step_tol: float = 1e-4
    tol: float = 1e-6
    log_solve_time: bool = False

    def validate(self) -> None:
        """Raises :class:`~controllers.base.SettingsError` naming the first bad setting."""
        super().validate()
        for name in ("horizon", "substeps", "max_iter", "sqp_iter"):
            v = getattr(self, name)
            require(self, name, isinstance(v, int) and not isinstance(v, bool) and v >= 1, "an integer >= 1")
        require(self, "horizon", self.horizon >= 2, "an integer >= 2")
        require_finite(self, "w_rate", "w_end", "thrust", "ndo_gain", "tol")
        require_finite(self, "theta_max", "w_pitch")
        require(self, "theta_max", 0 < self.theta_max < math.pi / 2, "in (0, pi/2) [rad]")
        for name in ("w_rate", "w_end", "w_pitch"):
            require(self, name, getattr(self, name) >= 0, ">= 0")
        require_limit(self, "delta_max")
        require(self, "fin_rate", self.fin_rate > 0, "> 0 [rad/s] (inf: none)")
        require(self, "thrust", self.thrust > 0, "> 0 [N]")
        require(self, "ndo_gain", 0 <= self.ndo_gain <= 1, "in [0, 1]")
        require_finite(self, "thrust_observer_gain")
        require(self, "thrust_observer_gain", 0 <= self.thrust_observer_gain <= 1, "in [0, 1]")
        require(self, "tol", self.tol > 0, "> 0")
        require(self, "log_solve_time", isinstance(self.log_solve_time, bool), "true or false")
        require_choice(self, "disturbance_model", ("constant", "ramp", "harmonic"))
        require(
            self,
            "disturbance_periods",
            isinstance(self.disturbance_periods, str) and _periods(self.disturbance_periods) is not None,
            "comma-separated periods > 0 [s], e.g. '20, 30, 40'",
        )
        require_choice(self, "reference_model", ("taylor", "harmonic"))
        require_choice(self, "solver", ("sqp", "ipopt"))
        require_choice(self, "qp_solver", tuple(QP_OPTIONS))
        require_finite(self, "step_tol")
        require(self, "step_tol", self.step_tol > 0, "> 0")
        require_finite(self, "kf_bias_noise", "kf_harmonic_noise", "kf_measurement_noise")
        for name in ("kf_bias_noise", "kf_harmonic_noise"):
            require(self, name, getattr(self, name) >= 0, ">= 0 [N m / s^0.5]")
        require(self, "kf_measurement_noise", self.kf_measurement_noise > 0, "> 0 [N m]")
        for name in ("move_block", "fine_steps"):
            v = getattr(self, name)
            require(self, name, isinstance(v, int) and not isinstance(v, bool) and v >= 0, "an integer >= 0")
        require(self, "move_block", self.move_block >= 1, "an integer >= 1")
        require_finite(self, "rate_filter")
        require(self, "rate_filter", 0 < self.rate_filter <= 1, "in (0, 1]")


class NmpcDepth(Controller):
    """Receding-horizon optimal control of the stern plane (SQP or IPOPT), with a pitch-moment NDO."""

    name = "nmpc_depth"
    settings_class = NmpcDepthSettings
    channels = frozenset({"delta_s"})

    def _configure(self, settings: ControllerSettings) -> None:
        assert isinstance(settings, NmpcDepthSettings)
        s = settings
        n, h = s.horizon, s.sample_time
        # casadi (a heavy optional dependency) loads only when an nmpc_depth controller is built
        from controllers import nmpc_problem

        blk = _blocks(n, s.fine_steps, s.move_block)
        nlp = nmpc_problem.build(s, self.vehicle.params, blk)
        self._step, self._nx, self._nb, self._nw, self._ng_dyn = nlp.step, nlp.nx, nlp.nb, nlp.nw, nlp.ng_dyn
        self._blk, self._block_first = blk, nlp.block_first
        self._lbg, self._ubg, self._lbx, self._ubx = nlp.lbg, nlp.ubg, nlp.lbx, nlp.ubx
        self._sqp, self._solver = nlp.sqp, nlp.solver
        self._tau = h * np.arange(n + 1)
        coef = self.vehicle.params.coef
        self._thrust_range = (float(coef["thrust_min"]), float(coef["thrust_max"]))
        self._omega = np.array([2 * math.pi / T for T in _periods(s.disturbance_periods) or ()], dtype=float)

    def reset(self) -> None:
        """Clears the warm start, the observer and the last command."""
        self._w0: np.ndarray | None = None
        self._lam_g: np.ndarray | None = None
        self._lam_x: np.ndarray | None = None
        self._d_hat = 0.0
        self._d_rate = 0.0
        # (state, applied fin, D_out used over the step: start, middle, end) of the last sample
        self._prev: tuple[np.ndarray, float, tuple[float, float, float]] | None = None
        s = self.settings
        assert isinstance(s, NmpcDepthSettings)
        m = len(_periods(s.disturbance_periods) or ())
        self._ref_omega = 0.0
        #: the harmonic observer's state (bias, then (x1, x2) per period: D_out = bias + sum x1)
        self._xi = np.zeros(1 + 2 * m)
        self._P = np.diag([s.kf_measurement_noise**2 * 100.0] * (1 + 2 * m))
        self._delta = 0.0
        self._thrust_hat = s.thrust
        self._signals: dict[str, float] = {}

    @staticmethod
    def _state(meas: Measurement) -> np.ndarray:
        return np.array([meas.u, meas.w, meas.q, meas.depth, meas.theta])

    def step(self, meas: Measurement, ref: Reference) -> Command:
        """The stern-plane command [rad] of the first optimal move; advances the observer, warm start."""
        s = self.settings
        assert isinstance(s, NmpcDepthSettings)
        n = s.horizon
        x = self._state(meas)
        # NDO: the pitch-rate prediction error of the last step, mapped to a pitch moment
        if self._prev is not None and s.ndo_gain > 0:
            xp, dp, prof = self._prev
            pred, sens, sens_u = self._step(xp, [dp, self._thrust_hat], *([v, 0.0, 0.0] for v in prof))
            if s.thrust_observer_gain > 0 and abs(float(sens_u)) > 0:
                # the thrust the speed loop applied over the last step, from the surge prediction error
                self._thrust_hat += s.thrust_observer_gain * (meas.u - float(pred[0])) / float(sens_u)
                self._thrust_hat = min(max(self._thrust_hat, self._thrust_range[0]), self._thrust_range[1])
            b = float(sens)
            if abs(b) > 0:
                innov = (meas.q - float(pred[2])) / b
                if s.disturbance_model == "harmonic":
                    self._kalman(prof[1] + innov)
                else:
                    step_d = s.ndo_gain * innov
                    self._d_hat += step_d
                    if s.disturbance_model == "ramp":
                        beta = s.rate_filter
                        self._d_rate += beta * (step_d / s.sample_time - self._d_rate)
        tau = self._tau
        zd = self._reference_forecast(ref, tau)
        nb = self._nb
        if self._w0 is None:
            xs = np.tile(x, n + 1)
            w0 = np.concatenate([xs, np.full(nb, self._delta), np.zeros(n)])
        else:
            # shift the previous solution by one step, its first node replaced by the measurement
            # (the fin plan step by step, then back onto the blocks: each block's first step)
            nx = self._nx
            xs = self._w0[: nx * (n + 1)].reshape(n + 1, nx)
            ds = self._w0[nx * (n + 1) : nx * (n + 1) + nb][self._blk]
            sl = self._w0[nx * (n + 1) + nb :]
            xs = np.vstack([x, xs[2:], xs[-1:]])
            ds = np.concatenate([ds[1:], ds[-1:]])[self._block_first]
            sl = np.concatenate([sl[1:], sl[-1:]])
            w0 = np.concatenate([xs.ravel(), ds, sl])
        d_pred = self._forecast(meas.t, tau)
        p = np.concatenate([x, [self._delta], zd, d_pred, [self._thrust_hat]])
        t0 = time.perf_counter()
        if self._sqp is not None:
            lam = None if self._lam_x is None else (self._lam_x, self._lam_g)
            stage = (np.full(n, self._thrust_hat),)
            res = self._sqp.solve(w0, x, self._delta, zd, d_pred, lam, s.sqp_iter, s.step_tol, stage)
            wall = time.perf_counter() - t0
            wopt, ok, iters = res.w, res.solved, res.iterations
            lam_g, lam_x = res.lam_g, res.lam_x
        else:
            args = {"x0": w0, "p": p, "lbx": self._lbx, "ubx": self._ubx, "lbg": self._lbg, "ubg": self._ubg}
            if self._lam_g is not None:
                args["lam_g0"], args["lam_x0"] = self._lam_g, self._lam_x
            sol = self._solver(**args)
            wall = time.perf_counter() - t0
            stats = self._solver.stats()
            wopt = np.asarray(sol["x"]).ravel()
            ok, iters = bool(stats["success"]), int(stats["iter_count"])
            lam_g, lam_x = np.asarray(sol["lam_g"]).ravel(), np.asarray(sol["lam_x"]).ravel()
        finite = bool(np.all(np.isfinite(wopt)))
        ok = ok and finite
        if finite:  # a failed QP's multipliers are not a warm start
            self._w0 = wopt
            self._lam_g, self._lam_x = (lam_g, lam_x) if ok else (None, None)
            delta = float(wopt[self._nx * (n + 1)])
        else:  # keep the last command and restart cold
            self._w0 = self._lam_g = self._lam_x = None
            delta = self._delta
        delta = clip(delta, s.delta_max)
        self._prev = (x, delta, (float(d_pred[0]), 0.5 * float(d_pred[0] + d_pred[1]), float(d_pred[1])))
        if s.disturbance_model != "harmonic":  # the NDO's own step model: its estimate held
            self._prev = (x, delta, (self._d_hat,) * 3)
        self._delta = delta
        self._signals = {
            "D_out_hat": self._d_hat,
            "thrust_hat": self._thrust_hat,
            "iterations": float(iters),
            "solved": 1.0 if ok else 0.0,
            "z_pred_end": float(wopt[self._nx * n + 3]) if finite else math.nan,
        }
        if s.log_solve_time:
            self._signals["solve_time"] = wall
        return Command(delta_s=delta, delta_r=0.0, thrust=s.thrust)

    def signals(self) -> dict[str, float]:
        """The signals of the last sample (see :data:`SIGNALS`)."""
        return dict(self._signals)

    # ---------------------------------------------------------------------------------------
    def _rotation(self, dt: float) -> np.ndarray:
        """The harmonic observer's transition over ``dt`` [s] (bias held, each pair rotated)."""
        m = len(self._omega)
        phi = np.eye(1 + 2 * m)
        for i, om in enumerate(self._omega):
            c, sn = math.cos(om * dt), math.sin(om * dt)
            phi[1 + 2 * i : 3 + 2 * i, 1 + 2 * i : 3 + 2 * i] = [[c, sn], [-sn, c]]
        return phi

    def _kalman(self, y: float) -> None:
        """One Kalman step of the harmonic observer with ``y``, D_out measured over the last step [N m].

        The measurement is the step's mean moment, taken at the step's middle (h/2 before now).
        """
        s = self.settings
        assert isinstance(s, NmpcDepthSettings)
        h = s.sample_time
        m = len(self._omega)
        phi = self._rotation(h)
        q = np.diag([s.kf_bias_noise**2] + [s.kf_harmonic_noise**2] * (2 * m)) * h
        xi = phi @ self._xi
        p = phi @ self._P @ phi.T + q
        hv = np.zeros(1 + 2 * m)
        hv[0] = 1.0
        hv[1::2] = 1.0
        hm = hv @ self._rotation(-h / 2)
        sv = float(hm @ p @ hm) + s.kf_measurement_noise**2
        k = p @ hm / sv
        xi = xi + k * (y - float(hm @ xi))
        self._P = p - np.outer(k, hm @ p)
        self._xi = xi
        self._d_hat = float(hv @ xi)

    def _reference_forecast(self, ref: Reference, tau: np.ndarray) -> np.ndarray:
        """z_d at ``t + tau`` [m] from the reference's value and derivatives at ``t``.

        ``taylor``: the cubic Taylor series. ``harmonic``: the reference taken as an offset plus a
        sinusoid, whose frequency is omega^2 = -z_d(3) / z_d(1) (kept from the last sample where
        z_d(1) is not about zero): z_d + z_d(1) sin(omega tau) / omega + z_d(2) (1 - cos(omega tau))
        / omega^2, exact for a sine, and the quadratic Taylor series for omega = 0 (a constant or
        a ramp).
        """
        s = self.settings
        assert isinstance(s, NmpcDepthSettings)
        z, z1, z2, z3 = ref.depth, ref.depth_dot, ref.depth_ddot, ref.depth_dddot
        if s.reference_model == "taylor":
            return z + z1 * tau + z2 * tau**2 / 2 + z3 * tau**3 / 6
        if abs(z1) > 1e-6:
            self._ref_omega = math.sqrt(max(-z3 / z1, 0.0))
        om = self._ref_omega
        if om * tau[-1] < 1e-6:
            return z + z1 * tau + z2 * tau**2 / 2
        return z + z1 * np.sin(om * tau) / om + z2 * (1 - np.cos(om * tau)) / om**2

    def _forecast(self, t: float, tau: np.ndarray) -> np.ndarray:
        """D_out over the horizon, at ``t + tau`` [N m], from what the observer knows at ``t``."""
        s = self.settings
        assert isinstance(s, NmpcDepthSettings)
        if s.disturbance_model != "harmonic":
            return self._d_hat + self._d_rate * tau
        xi = self._xi
        out = np.full(len(tau), xi[0])
        for i, om in enumerate(self._omega):
            out += np.cos(om * tau) * xi[1 + 2 * i] + np.sin(om * tau) * xi[2 + 2 * i]
        return out


def _periods(text: str) -> tuple[float, ...] | None:
    """The periods [s] of a comma-separated list, or None if it is not one of positive numbers."""
    try:
        vals = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        return None
    return vals if vals and all(math.isfinite(v) and v > 0 for v in vals) else None


def _blocks(n: int, fine_steps: int, move_block: int) -> np.ndarray:
    """The block index of each of the ``n`` steps (``fine_steps`` single steps, then blocks)."""
    k = np.arange(n)
    fine = min(fine_steps, n) if move_block > 1 else n
    return np.where(k < fine, k, fine + (k - fine) // move_block)


def solve_time_summary(columns: dict[str, np.ndarray]) -> dict[str, float]:
    """Mean, 95th percentile and max of a run's ``solve_time`` signal [s] (NaN without one)."""
    for key in ("ctrl.solve_time", "ctrl.depth.solve_time"):
        if key in columns:
            st = np.asarray(columns[key])
            st = st[np.isfinite(st)]
            if len(st):
                return {
                    "solve_time_mean": float(np.mean(st)),
                    "solve_time_p95": float(np.percentile(st, 95)),
                    "solve_time_max": float(np.max(st)),
                }
    return {"solve_time_mean": math.nan, "solve_time_p95": math.nan, "solve_time_max": math.nan}
