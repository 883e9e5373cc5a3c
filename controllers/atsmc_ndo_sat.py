r"""A saturation-aware ATSMC + NDO for the full 6-DOF vehicle with real fins.

The paper's controller (:mod:`controllers.atsmc_ndo`, Chen et al. 2016) is designed on the reduced
model of eq. (2) with unbounded fins. On the full 6-DOF plant with the REMUS 100's +-13.6 deg
stern plane it saturates almost all the time and its integral and adaptive states wind up
(``docs/assumptions.md``). This variant keeps the paper's structure (NDO, surfaces S1, S2, S3, the
terminal surface sigma, the adaptive D1_hat and Psi_hat, the weighted switching gain W_sigma, the
integral Omega_1) and changes only what the fin limit and the 6-DOF physics make necessary:

1. **The fin limit is known.** The command is clipped to +-``delta_max`` (default: the vehicle's
   fin limit from the model file) and the NDO is driven by the clipped (applied) fin angle, so the
   missing fin moment is not mistaken for a disturbance (the paper's version, told nothing, lets
   D_out_hat run away to 10^6 N m).
2. **A bounded virtual pitch command.** ``alpha_1 = theta_max tanh(a_1 / theta_max)`` with a_1 the
   paper's eq. (13); equal to eq. (13) for small errors, never beyond ``theta_max``. Default
   0.5 rad: the steepest climb whose steady trim still leaves a margin on the fin is about 24 deg
   of pitch (trim fin -0.226 of 0.237 rad at 1.54 m/s), and the paper's reference needs about
   -21 deg (dive) to +16 deg (climb); the bound stops the initial 1 m error from asking for the
   -62 deg that eq. (13) gives at t = 0.
3. **A bounded pitch-rate command.** ``alpha_2 = q_max tanh(a_2 / q_max)``, a_2 from eq. (15). The
   fins can turn the vehicle only slowly (nose-up authority beyond trim is about 1.2 N m at 1.54 m/s),
   so asking for more pitch rate than the fin can stop only overshoots.
4. **No backstepping cross term by default.** Eq. (15)'s ``U_c S_1`` (which cancels -U_c S1 S2 in the
   Lyapunov step 22) is proportional to the depth error: with 1 m of error it asks for 1.5 rad/s of
   pitch rate whatever the pitch, and drives the vehicle past the angles the fins can hold.
   ``cross_term = "paper"`` restores it.
5. **Conditional-integration anti-windup.** While the fin is saturated in direction s = sign(delta_unsat),
   an integrator is held whenever its increment would push delta_unsat further in direction s:
   Psi_hat (d delta/d Psi_hat = -1/M_3 > 0), W_sigma (d delta/d|W_sigma| has the sign of sigma),
   Omega_1 and D1_hat (their effect on delta through alpha_1 has the sign of -1); the integral in
   sigma is held whenever the fin is saturated (S3 cannot follow the reaching law then). Omega_1 and
   D1_hat are also held while alpha_1 sits beyond its bound and S1 pushes it further.
6. **The pitch model with the measured u and w** (``pitch_model = "measured"``, default). Eq. (2)
   assumes w = 0 and u = U_c; the 6-DOF vehicle flies with an angle of attack, and the Munk moment
   M_uw u w (24 kg u w) is as large as the fins' whole authority at w = 0.1 m/s. The model becomes
   ``(I_yy - M_qdot) q' = M_uq u q + M_q|q| q|q| - z_G W sin(theta) - x_G W cos(theta) + M_uw u w +
   M_w|w| w|w| + M_uu_ds u^2 delta_s + D_out``, every coefficient from the model file, u and w measured
   (u floored at 0.3 m/s). ``pitch_model = "paper"`` keeps eq. (2) at U_c.

Everything else is eq. (5)-(19) as in ``atsmc_ndo`` (analytic alpha derivatives, forward Euler at the
sample time, f(0) = -h(x(0)), the other states 0). The analytic derivatives include the tanh bounds:
alpha_1' = sech^2(a_1/theta_max) a_1', alpha_1'' = sech^2 (a_1'' - 2 tanh a_1'^2 / theta_max),
alpha_2' = sech^2(a_2/q_max) a_2'.

Gains. The paper's Case 1 gains (k1 = 1.2, k2 = 1.8, m1 = m2 = 1.1, h3 = 1) ask for pitch
accelerations ten times what the fins can give; the defaults here come from a search on the study's
cases 2 and 3 (``docs/assumptions.md``), rounded: k1 = 0.85, k2 = 0.35, m1 = m2 = 0.5, K_Omega1 = 0.25,
eps1 = 0.15, h3 = 7 (a faster NDO: the lumped pitch disturbance of the 6-DOF plant changes within a
second), L_weight = 1. On the reduced plant with unlimited fins and small errors the law reduces to
the paper's with these gains (and no cross term).
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

import numpy as np

from auv_env.core.contracts import Command
from auv_env.core.paper_constants import U_C
from auv_env.plants.reduced3 import ReducedModel
from controllers import atsmc_ndo, batched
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
    sig,
    sign,
    vehicle_fin_limit,
)

#: floor on the measured surge speed in the controller's model [m/s] (keeps M_3(u) away from 0)
U_MIN = 0.3

#: those of ``atsmc_ndo``, then whether the fin is saturated (1/0) and how many integrators are held
SIGNALS = (*atsmc_ndo.SIGNALS, "saturated", "held")


@dataclasses.dataclass(frozen=True)
class AtsmcNdoSatSettings(ControllerSettings):
    """Settings of ``atsmc_ndo_sat`` (symbols as in ``atsmc_ndo``; defaults tuned for the 6-DOF plant).

    Attributes:
        sample_time: controller sample time [s].
        U_c: the surge speed of the outer-loop model (eq. 13) [m/s] (> 0).
        h1: NDO gain on depth [rad/(m s^2)] (> 0).
        h2: NDO gain on pitch [1/s^2] (> 0).
        h3: NDO gain on pitch rate [1/s]: the estimate's error decays as exp(-h3 t) (> 0).
        k1: depth surface gain [1/s] (> 0).
        k2: pitch surface gain [1/s] (> 0).
        eps1: adaptation gain of D1_hat [1/s^2] (> 0).
        eps2: adaptation gain of Psi_hat [1/s^2] (> 0).
        m1: gain of sig^r1(S3) [(rad/s^2)/(rad/s)^r1] (>= 0).
        m2: gain of sig^r2(S3) [(rad/s^2)/(rad/s)^r2] (>= 0).
        r1: exponent of the first reaching term [-] (>= 1).
        r2: exponent of the second reaching term [-] (in (0, 1)).
        L_W: leak of the weighted integral W_sigma [1/s] (< 0).
        K_sigma: input gain of W_sigma [1/s] (> 0).
        L_weight: switching gain on abs(W_sigma) sign(sigma) [1/s] (> 0).
        K_Omega1: gain of the depth-error integral Omega_1 [1/s^2] (>= 0).
        delta_max: stern-plane limit the controller knows and commands within [rad] (> 0; default the
            vehicle's fin limit, 0.2374).
        theta_max: bound on the virtual pitch command alpha_1 [rad] (in (0, pi/2)).
        q_max: bound on the virtual pitch-rate command alpha_2 [rad/s] (> 0).
        anti_windup: ``"conditional"`` (hold the integrators that would push the fin further into its
            limit) or ``"none"``.
        pitch_model: ``"measured"`` (eq. 2 plus the Munk and w terms, measured u and w) or ``"paper"``
            (eq. 2 at U_c).
        cross_term: ``"none"`` (default) or ``"paper"`` (eq. 15's U_c S1 in alpha_2).
        depth_rate: z' in the analytic derivatives: ``"model"`` (-U_c sin theta) or ``"measured"``.

    """

    U_c: float = U_C
    h1: float = 1.0
    h2: float = 1.0
    h3: float = 7.0
    k1: float = 0.85
    k2: float = 0.35
    eps1: float = 0.15
    eps2: float = 0.01
    m1: float = 0.5
    m2: float = 0.5
    r1: float = 1.2
    r2: float = 0.5
    L_W: float = -1.0
    K_sigma: float = 1.0
    L_weight: float = 1.0
    K_Omega1: float = 0.25
    delta_max: float = dataclasses.field(default_factory=vehicle_fin_limit)
    theta_max: float = 0.5
    q_max: float = 0.3
    anti_windup: str = "conditional"
    pitch_model: str = "measured"
    cross_term: str = "none"
    depth_rate: str = "model"

    def validate(self) -> None:
        """Raises :class:`~controllers.base.SettingsError` naming the first bad setting."""
        super().validate()
        names = (
            "U_c",
            "h1",
            "h2",
            "h3",
            "k1",
            "k2",
            "eps1",
            "eps2",
            "m1",
            "m2",
            "r1",
            "r2",
            "L_W",
            "K_sigma",
            "L_weight",
            "K_Omega1",
            "theta_max",
            "q_max",
        )
        require_finite(self, *names)
        for name in ("U_c", "h1", "h2", "h3", "k1", "k2", "eps1", "eps2", "K_sigma", "L_weight", "q_max"):
            require(self, name, getattr(self, name) > 0, "> 0")
        atsmc_ndo.require_reaching_law(self)
        require(self, "K_Omega1", self.K_Omega1 >= 0, ">= 0")
        require_limit(self, "delta_max")
        require(self, "theta_max", 0 < self.theta_max < math.pi / 2, "in (0, pi/2) [rad]")
        require_choice(self, "anti_windup", ("conditional", "none"))
        require_choice(self, "pitch_model", ("measured", "paper"))
        require_choice(self, "cross_term", ("none", "paper"))
        require_choice(self, "depth_rate", ("model", "measured"))


class AtsmcNdoSat(Controller):
    """Saturation-aware ATSMC + NDO (bounded alpha_1/alpha_2, known fin limit, anti-windup)."""

    name = "atsmc_ndo_sat"
    settings_class = AtsmcNdoSatSettings
    channels = frozenset({"delta_s"})
    #: vectorized (:mod:`controllers.batched`): set below, after the batch class
    batch_class: ClassVar[type[batched.BatchController] | None] = None

    def _configure(self, settings: ControllerSettings) -> None:
        assert isinstance(settings, AtsmcNdoSatSettings)
        params = self.vehicle.params
        self.model = ReducedModel.from_params(settings.U_c, params)
        self._thrust = self.vehicle.nominal_thrust
        c, ie = params.coef, self.model.I_eff
        # the measured-u,w pitch model, per unit pitch inertia (I_yy - M_qdot)
        self._a_uq = c["M_uq"] / ie
        self._a_uw = c["M_uw"] / ie
        self._a_ww = c["M_wabsw"] / ie
        self._a_ds = c["M_uuds"] / ie

    def reset(self) -> None:
        """Zeroes the internal states (the NDO state is set from the first measurement)."""
        self._f: float | None = None  # NDO internal state; f(0) = -h(x(0)) so that D2_hat(0) = 0
        self._d1_hat = 0.0
        self._omega1 = 0.0
        self._sig_int = 0.0
        self._psi_hat = 0.0
        self._w_sigma = 0.0
        self._signals: dict[str, float] = {}

    def _pitch_model(self, meas: Measurement, sin_t: float, cos_t: float) -> tuple[float, float]:
        """(g3, M3): the modelled pitch acceleration without the fin [rad/s^2] and per rad of fin."""
        mdl, q = self.model, meas.q
        s = self.settings
        assert isinstance(s, AtsmcNdoSatSettings)
        if s.pitch_model == "paper":
            g3 = mdl.M1 * q + mdl.M2 * sin_t + mdl.M4 * abs(q) * q + mdl.M5 * cos_t
            return g3, mdl.M3
        u, w = max(meas.u, U_MIN), meas.w
        g3 = (
            self._a_uq * u * q
            + mdl.M2 * sin_t
            + mdl.M4 * abs(q) * q
            + mdl.M5 * cos_t
            + self._a_uw * u * w
            + self._a_ww * w * abs(w)
        )
        return g3, self._a_ds * u * u

    def step(self, meas: Measurement, ref: Reference) -> Command:
        """The stern-plane command [rad] for this sample; advances the internal states one sample."""
        g, mdl, ts = self.settings, self.model, self.sample_time
        assert isinstance(g, AtsmcNdoSatSettings)
        uc = g.U_c
        z, th, q = meas.depth, meas.theta, meas.q
        sin_t, cos_t = math.sin(th), math.cos(th)
        h_x = g.h1 * z + g.h2 * th + g.h3 * q
        if self._f is None:
            self._f = -h_x
        # outer loop: eq. (9), (13) with the tanh bound, analytic derivatives
        z_dot = -uc * sin_t if g.depth_rate == "model" else meas.depth_rate
        s1 = z - ref.depth
        s1_dot = z_dot - ref.depth_dot
        s1_ddot = -uc * cos_t * q - ref.depth_ddot
        kk = g.eps1 + g.K_Omega1
        a1 = (g.k1 * s1 + self._d1_hat + g.K_Omega1 * self._omega1 - ref.depth_dot) / uc
        a1_d = (g.k1 * s1_dot + kk * s1 - ref.depth_ddot) / uc
        a1_dd = (g.k1 * s1_ddot + kk * s1_dot - ref.depth_dddot) / uc
        tm = g.theta_max
        t1 = math.tanh(a1 / tm)
        sech1 = 1.0 - t1 * t1
        alpha1 = tm * t1
        alpha1_dot = sech1 * a1_d
        alpha1_ddot = sech1 * (a1_dd - 2.0 * t1 * a1_d * a1_d / tm)
        # pitch loop: eq. (14), (15) with the tanh bound
        s2 = th - alpha1
        cross = 1.0 if g.cross_term == "paper" else 0.0
        a2 = -g.k2 * s2 + alpha1_dot + cross * uc * s1
        a2_d = -g.k2 * (q - alpha1_dot) + alpha1_ddot + cross * uc * s1_dot
        t2 = math.tanh(a2 / g.q_max)
        alpha2 = g.q_max * t2
        alpha2_dot = (1.0 - t2 * t2) * a2_d
        s3 = q - alpha2
        # terminal surface (17), control law (19) with the fin limit
        sigma = s3 + self._sig_int
        reach = g.m1 * sig(s3, g.r1) + g.m2 * sig(s3, g.r2)
        w_sigma = self._w_sigma
        d2_hat = self._f + h_x
        g3, m3 = self._pitch_model(meas, sin_t, cos_t)
        switching = g.L_weight * abs(w_sigma) * sign(sigma)
        delta_unsat = -(g3 + self._psi_hat + d2_hat - alpha2_dot + reach + switching) / m3
        delta = clip(delta_unsat, g.delta_max)
        sat_dir = sign(delta_unsat) if delta != delta_unsat else 0.0
        # integrator increments, then the anti-windup holds
        d_omega = ts * s1
        d_d1 = ts * g.eps1 * s1
        d_sig = ts * reach
        d_psi = ts * g.eps2 * sigma
        d_w = ts * (g.L_W * w_sigma + g.K_sigma * sigma)
        hold_outer = hold_sig = hold_psi = hold_w = False
        if g.anti_windup == "conditional":
            if sat_dir != 0.0:
                hold_sig = True
                hold_psi = sat_dir * d_psi * (-1.0 / m3) > 0  # d delta / d Psi_hat = -1/M3 > 0
                hold_w = sat_dir * sign(sigma) * sign(w_sigma + d_w) * (abs(w_sigma + d_w) - abs(w_sigma)) > 0
                hold_outer = sat_dir * s1 < 0  # d delta / d Omega_1 < 0, increment S1 dt
            if abs(a1) > tm and a1 * s1 > 0:  # alpha_1 beyond its bound and S1 pushes it further
                hold_outer = True
        self._signals = {
            "S1": s1,
            "S2": s2,
            "S3": s3,
            "sigma": sigma,
            "W_sigma": w_sigma,
            "D1_hat": self._d1_hat,
            "D2_hat": d2_hat,
            "D_out_hat": d2_hat * mdl.I_eff,
            "Psi_hat": self._psi_hat,
            "Omega_1": self._omega1,
            "alpha_1": alpha1,
            "alpha_2": alpha2,
            "alpha_1_dot": alpha1_dot,
            "alpha_2_dot": alpha2_dot,
            "delta_s_unsat": delta_unsat,
            "saturated": 1.0 if sat_dir != 0.0 else 0.0,
            "held": float(hold_outer + hold_sig + hold_psi + hold_w),
        }
        # NDO (5) driven by the applied (clipped) fin; forward Euler
        f_dot = -(g.h1 * z_dot + g.h2 * q + g.h3 * (g3 + m3 * delta + d2_hat))
        self._f += ts * f_dot
        if not hold_outer:
            self._omega1 += d_omega
            self._d1_hat += d_d1
        if not hold_sig:
            self._sig_int += d_sig
        if not hold_psi:
            self._psi_hat += d_psi
        if not hold_w:
            self._w_sigma += d_w
        return Command(delta_s=delta, delta_r=0.0, thrust=self._thrust)

    def signals(self) -> dict[str, float]:
        """The internal signals of the last sample, by name (see :data:`SIGNALS`)."""
        return dict(self._signals)


class AtsmcNdoSatBatch(batched.BatchController):
    """``atsmc_ndo_sat`` for N runs at once, the scalar :meth:`AtsmcNdoSat.step` array by array."""

    def reset(self) -> None:
        """Zeroes the internal states (the NDO state is set at the first step)."""
        names = ("U_c", "h1", "h2", "h3", "k1", "k2", "eps1", "eps2", "m1", "m2", "r1", "r2", "L_W")
        names += ("K_sigma", "L_weight", "K_Omega1", "delta_max", "theta_max", "q_max")
        self._k = {n: self.array(n) for n in names}
        cs = self.controllers
        self._m = {n: np.array([float(getattr(c.model, n)) for c in cs]) for n in ("M1", "M2", "M3", "M4")}
        self._m.update({n: np.array([float(getattr(c.model, n)) for c in cs]) for n in ("M5", "I_eff")})
        for a in ("_a_uq", "_a_uw", "_a_ww", "_a_ds"):
            self._m[a] = np.array([float(getattr(c, a)) for c in cs])
        self._paper_model = self.flag("pitch_model", "paper")
        self._conditional = self.flag("anti_windup", "conditional")
        self._cross = np.where(self.flag("cross_term", "paper"), 1.0, 0.0)
        self._model_rate = self.flag("depth_rate", "model")
        self._thrust = np.array([float(c._thrust) for c in cs])  # type: ignore[attr-defined]
        n = self.n
        self._f: np.ndarray | None = None
        self._d1_hat = np.zeros(n)
        self._omega1 = np.zeros(n)
        self._sig_int = np.zeros(n)
        self._psi_hat = np.zeros(n)
        self._w_sigma = np.zeros(n)
        self._signals: dict[str, np.ndarray] = {}

    def step(self, meas: batched.BatchMeasurement, ref: batched.BatchReference) -> np.ndarray:
        """The stern-plane command of every run; advances the states (see :meth:`AtsmcNdoSat.step`)."""
        g, mdl, ts = self._k, self._m, self.sample_time
        uc = g["U_c"]
        z, th, q = meas.depth, meas.theta, meas.q
        sin_t, cos_t = batched.libm(math.sin, th), batched.libm(math.cos, th)
        h_x = g["h1"] * z + g["h2"] * th + g["h3"] * q
        if self._f is None:
            self._f = -h_x
        z_dot = np.where(self._model_rate, -uc * sin_t, meas.depth_rate)
        s1 = z - ref.depth
        s1_dot = z_dot - ref.depth_dot
        s1_ddot = -uc * cos_t * q - ref.depth_ddot
        kk = g["eps1"] + g["K_Omega1"]
        a1 = (g["k1"] * s1 + self._d1_hat + g["K_Omega1"] * self._omega1 - ref.depth_dot) / uc
        a1_d = (g["k1"] * s1_dot + kk * s1 - ref.depth_ddot) / uc
        a1_dd = (g["k1"] * s1_ddot + kk * s1_dot - ref.depth_dddot) / uc
        tm = g["theta_max"]
        t1 = batched.libm(math.tanh, a1 / tm)
        sech1 = 1.0 - t1 * t1
        alpha1 = tm * t1
        alpha1_dot = sech1 * a1_d
        alpha1_ddot = sech1 * (a1_dd - 2.0 * t1 * a1_d * a1_d / tm)
        s2 = th - alpha1
        cross = self._cross
        a2 = -g["k2"] * s2 + alpha1_dot + cross * uc * s1
        a2_d = -g["k2"] * (q - alpha1_dot) + alpha1_ddot + cross * uc * s1_dot
        t2 = batched.libm(math.tanh, a2 / g["q_max"])
        alpha2 = g["q_max"] * t2
        alpha2_dot = (1.0 - t2 * t2) * a2_d
        s3 = q - alpha2
        sigma = s3 + self._sig_int
        reach = g["m1"] * batched.sig(s3, g["r1"]) + g["m2"] * batched.sig(s3, g["r2"])
        w_sigma = self._w_sigma
        d2_hat = self._f + h_x
        # the pitch model: eq. (2) at U_c, or with the measured u (floored) and w
        g3_paper = mdl["M1"] * q + mdl["M2"] * sin_t + mdl["M4"] * np.abs(q) * q + mdl["M5"] * cos_t
        u, w = np.maximum(meas.u, U_MIN), meas.w
        g3_meas = (
            mdl["_a_uq"] * u * q
            + mdl["M2"] * sin_t
            + mdl["M4"] * np.abs(q) * q
            + mdl["M5"] * cos_t
            + mdl["_a_uw"] * u * w
            + mdl["_a_ww"] * w * np.abs(w)
        )
        g3 = np.where(self._paper_model, g3_paper, g3_meas)
        m3 = np.where(self._paper_model, mdl["M3"], mdl["_a_ds"] * u * u)
        sgn_sigma = batched.sign(sigma)
        switching = g["L_weight"] * np.abs(w_sigma) * sgn_sigma
        delta_unsat = -(g3 + self._psi_hat + d2_hat - alpha2_dot + reach + switching) / m3
        delta = batched.clip(delta_unsat, g["delta_max"])
        sat_dir = np.where(delta != delta_unsat, batched.sign(delta_unsat), 0.0)
        d_omega = ts * s1
        d_d1 = ts * g["eps1"] * s1
        d_sig = ts * reach
        d_psi = ts * g["eps2"] * sigma
        d_w = ts * (g["L_W"] * w_sigma + g["K_sigma"] * sigma)
        sat = self._conditional & (sat_dir != 0.0)
        hold_sig = sat
        hold_psi = sat & (sat_dir * d_psi * (-1.0 / m3) > 0)
        w_new = w_sigma + d_w
        hold_w = sat & (sat_dir * sgn_sigma * batched.sign(w_new) * (np.abs(w_new) - np.abs(w_sigma)) > 0)
        hold_outer = (sat & (sat_dir * s1 < 0)) | (self._conditional & (np.abs(a1) > tm) & (a1 * s1 > 0))
        self._signals = {
            "S1": s1,
            "S2": s2,
            "S3": s3,
            "sigma": sigma,
            "W_sigma": w_sigma,
            "D1_hat": self._d1_hat,
            "D2_hat": d2_hat,
            "D_out_hat": d2_hat * mdl["I_eff"],
            "Psi_hat": self._psi_hat,
            "Omega_1": self._omega1,
            "alpha_1": alpha1,
            "alpha_2": alpha2,
            "alpha_1_dot": alpha1_dot,
            "alpha_2_dot": alpha2_dot,
            "delta_s_unsat": delta_unsat,
            "saturated": np.where(sat_dir != 0.0, 1.0, 0.0),
            "held": hold_outer * 1.0 + hold_sig + hold_psi + hold_w,
        }
        f_dot = -(g["h1"] * z_dot + g["h2"] * q + g["h3"] * (g3 + m3 * delta + d2_hat))
        self._f = self._f + ts * f_dot
        self._omega1 = np.where(hold_outer, self._omega1, self._omega1 + d_omega)
        self._d1_hat = np.where(hold_outer, self._d1_hat, self._d1_hat + d_d1)
        self._sig_int = np.where(hold_sig, self._sig_int, self._sig_int + d_sig)
        self._psi_hat = np.where(hold_psi, self._psi_hat, self._psi_hat + d_psi)
        self._w_sigma = np.where(hold_w, self._w_sigma, w_new)
        return batched.commands(self.n, delta, 0.0, self._thrust)

    def signals(self) -> dict[str, np.ndarray]:
        """The internal signals of the last sample (see :data:`SIGNALS`), each ``(N,)``."""
        return dict(self._signals)


AtsmcNdoSat.batch_class = AtsmcNdoSatBatch
