r"""The paper's controller: adaptive terminal sliding mode control with a nonlinear disturbance observer.

Chen, Wei, Zeng, Han, Jia (2016), "Adaptive Terminal Sliding Mode NDO-Based Control of
Underactuated AUV in Vertical Plane". Equation numbers below are the paper's. The model is the
reduced plant of eq. (2) (see :mod:`auv_env.plants.reduced3`), states x1 = z, x2 = theta,
x3 = q, with the constants M_1..M_5 computed from the vehicle's model file at the setting ``U_c``.

Control law, evaluated at every sample from the measured z, theta, q and the reference
z_d, z_d', z_d'', z_d''' (errata of the paper fixed as noted)::

    NDO (5):     D2_hat = f + h(x),  h(x) = h1 z + h2 theta + h3 q,
                 f'     = -T (G(x) + E delta_s + J (f + h(x))),  T = [h1, h2, h3]
                 G(x)   = [-U_c sin(theta), q, M_1 q + M_2 sin(theta) + M_4 |q| q + M_5 cos(theta)]
                 (erratum: the paper's eq. (4) prints M_1 x_1; eq. (2) has M_1 x_3)
                 D_out_hat = (I_yy - M_qdot) D2_hat
    (9)          S1 = z - z_d
    (10), (11)   D1_hat' = eps1 S1,   Omega_1' = S1
    (13)         alpha_1 = (k1 S1 + D1_hat + K_Omega1 Omega_1 - z_d') / U_c
    (14)         S2 = theta - alpha_1
    (15)         alpha_2 = -k2 S2 + alpha_1' + U_c S1     (erratum: the paper prints U_c e_1)
    (16)         S3 = q - alpha_2
    (17)         sigma = S3 + int (m1 sig^r1(S3) + m2 sig^r2(S3)) dt
    (18)         Psi_hat' = eps2 sigma
    (19)         delta_s = -(1/M_3) (M_1 q + M_2 sin(theta) + M_4 |q| q + M_5 cos(theta) + Psi_hat
                                     + D2_hat - alpha_2' + m1 sig^r1(S3) + m2 sig^r2(S3)
                                     + L_weight |W_sigma| sign(sigma))
                 W_sigma' = L_W W_sigma + K_sigma sigma,  W_sigma(0) = 0

with sig^r(x) = |x|^r sign(x) and sign(0) = 0. G's first row is -U_c x2 + D_1 with the known
D_1 = U_c (x2 - sin x2), i.e. -U_c sin(theta).

Derivatives of the virtual controls (``alpha_derivatives="analytic"``, the default). The paper does
not say how alpha_1' and alpha_2' are obtained. Along the model (2) they are known functions of the
measured state, the reference and the controller's own states, because every quantity in alpha_1 has
a known derivative: S1' = z' - z_d' with z' = -U_c sin(theta) (eq. 2; or the measured depth rate,
setting ``depth_rate="measured"``), D1_hat' = eps1 S1 (10) and Omega_1' = S1 (11). Hence::

    alpha_1'  = (k1 S1' + (eps1 + K_Omega1) S1 - z_d'') / U_c
    alpha_1'' = (k1 S1'' + (eps1 + K_Omega1) S1' - z_d''') / U_c,   S1'' = -U_c cos(theta) q - z_d''
    S2'       = q - alpha_1'
    alpha_2'  = -k2 S2' + alpha_1'' + U_c S1'

None of them involves q' (so delta_s does not appear on the right: no algebraic loop). On the
reduced plant they are exact; on the 6-DOF plant they neglect w and surge changes, as the paper's
model does. With ``alpha_derivatives="filter"`` each of alpha_1 and alpha_2 goes through a
second-order command filter (natural frequency ``filter_omega``, damping ``filter_zeta``) whose
rate output replaces the analytic derivative; the surfaces S2 and S3 still use the unfiltered
alpha_1 and alpha_2 (the filter is used as a differentiator only).

Discrete time. The controller is sampled every ``sample_time``; the command is held in between.
At each sample it computes the command from the current measurement and states, then advances all
its internal states (f, D1_hat, Omega_1, the integral in sigma, Psi_hat, W_sigma) by one forward-Euler
step of length ``sample_time`` using the derivatives at this sample, including the (clipped) command
just issued. f starts at -h(x(0)) so that D2_hat(0) = 0; the other states start at 0. The command
filters are discretized exactly (zero-order hold) and start at rest at the first sample's value.

The command is limited to +-``delta_max`` (default unlimited, as in the paper); the NDO uses the
limited value. The signal ``delta_s_unsat`` is eq. (19) before that limit.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from auv_env.core.contracts import Command
from auv_env.core.paper_constants import U_C
from auv_env.plants.reduced3 import ReducedModel
from controllers import batched
from controllers.base import (
    Controller,
    ControllerSettings,
    Measurement,
    Reference,
    require,
    require_choice,
    require_finite,
    require_limit,
)

SIGNALS = (
    "S1",
    "S2",
    "S3",
    "sigma",
    "W_sigma",
    "D1_hat",
    "D2_hat",
    "D_out_hat",
    "Psi_hat",
    "Omega_1",
    "alpha_1",
    "alpha_2",
    "alpha_1_dot",
    "alpha_2_dot",
    "delta_s_unsat",
)


@dataclasses.dataclass(frozen=True)
class SlidingGains:
    """The gains the sliding-mode core runs with (after a controller's own settings are applied)."""

    U_c: float
    h1: float
    h2: float
    h3: float
    k1: float
    k2: float
    eps1: float
    eps2: float
    m1: float
    m2: float
    r1: float
    r2: float
    L_W: float
    K_sigma: float
    L_weight: float
    K_Omega1: float
    adaptive_w: bool
    analytic: bool
    model_depth_rate: bool
    filter_omega: float
    filter_zeta: float
    delta_max: float


@dataclasses.dataclass(frozen=True)
class SlidingSettings(ControllerSettings):
    """Settings shared by ``atsmc_ndo`` and ``smc`` (see :class:`AtsmcNdoSettings` for their meaning)."""

    U_c: float = U_C
    h1: float = 1.0
    h2: float = 1.0
    h3: float = 1.0
    k1: float = 1.2
    k2: float = 1.8
    eps1: float = 0.1
    eps2: float = 0.01
    L_weight: float = 1.0
    K_Omega1: float = 0.5
    alpha_derivatives: str = "analytic"
    depth_rate: str = "model"
    filter_omega: float = 20.0
    filter_zeta: float = 1.0
    delta_max: float = math.inf

    def validate(self) -> None:
        """Raises :class:`~controllers.base.SettingsError` naming the first bad setting."""
        super().validate()
        require_finite(
            self,
            "U_c",
            "h1",
            "h2",
            "h3",
            "k1",
            "k2",
            "eps1",
            "eps2",
            "L_weight",
            "K_Omega1",
            "filter_omega",
            "filter_zeta",
        )
        for name in (
            "U_c",
            "h1",
            "h2",
            "h3",
            "k1",
            "k2",
            "eps1",
            "eps2",
            "L_weight",
            "filter_omega",
            "filter_zeta",
        ):
            require(self, name, getattr(self, name) > 0, "> 0")
        require(self, "K_Omega1", self.K_Omega1 >= 0, ">= 0 (0 removes the integral part, Case 2)")
        require_choice(self, "alpha_derivatives", ("analytic", "filter"))
        require_choice(self, "depth_rate", ("model", "measured"))
        require_limit(self, "delta_max")


@dataclasses.dataclass(frozen=True)
class AtsmcNdoSettings(SlidingSettings):
    """Settings of ``atsmc_ndo``; defaults are the paper's Case 1.

    Attributes:
        sample_time: controller sample time [s] (default 0.01; the paper does not state one).
        U_c: the constant surge speed the model assumes [m/s].
        h1: NDO gain on depth, h(x) = h1 z + h2 theta + h3 q [rad/(m s^2)] (> 0).
        h2: NDO gain on pitch [1/s^2] (> 0).
        h3: NDO gain on pitch rate [1/s]: the estimate's error decays as exp(-h3 t) (> 0).
        k1: depth surface gain [1/s] (> 0).
        k2: pitch surface gain [1/s] (> 0).
        eps1: adaptation gain of D1_hat [1/s^2] (> 0).
        eps2: adaptation gain of Psi_hat [1/s^2] (> 0).
        m1: gain of sig^r1(S3) in sigma and delta_s [(rad/s^2)/(rad/s)^r1] (>= 0; the paper asks >= 1,
            ``smc`` uses 0).
        m2: gain of sig^r2(S3) [(rad/s^2)/(rad/s)^r2] (>= 0).
        r1: exponent of the first reaching term [-] (>= 1).
        r2: exponent of the second reaching term [-] (in (0, 1)).
        L_W: leak of the weighted integral W_sigma [1/s] (< 0).
        K_sigma: input gain of W_sigma [1/s] (> 0); W_sigma has the unit of sigma [rad/s].
        L_weight: switching gain on |W_sigma| sign(sigma) [1/s] (> 0).
        K_Omega1: gain of the depth-error integral Omega_1 [1/s^2] (>= 0; 0 is Case 2's "without Omega_1").
        alpha_derivatives: ``"analytic"`` (default) or ``"filter"`` (command filter).
        depth_rate: z' in the analytic derivatives: ``"model"`` (-U_c sin theta, default) or
            ``"measured"`` (the measured depth rate).
        filter_omega: command-filter natural frequency [rad/s] (> 0).
        filter_zeta: command-filter damping ratio (> 0).
        delta_max: limit on the stern-plane command [rad] (default inf: unlimited, as in the paper).

    """

    m1: float = 1.1
    m2: float = 1.1
    r1: float = 1.2
    r2: float = 0.5
    L_W: float = -1.0
    K_sigma: float = 1.0

    def validate(self) -> None:
        """Raises :class:`~controllers.base.SettingsError` naming the first bad setting."""
        super().validate()
        require_finite(self, "m1", "m2", "r1", "r2", "L_W", "K_sigma")
        require_reaching_law(self)
        require(self, "K_sigma", self.K_sigma > 0, "> 0")


def require_reaching_law(s: Any) -> None:
    """The ranges of m1, m2 (>= 0), r1 (>= 1), r2 (in (0, 1)) and L_W (< 0), in that order."""
    require(s, "m1", s.m1 >= 0, ">= 0")
    require(s, "m2", s.m2 >= 0, ">= 0")
    require(s, "r1", s.r1 >= 1, ">= 1")
    require(s, "r2", 0 < s.r2 < 1, "in (0, 1)")
    require(s, "L_W", s.L_W < 0, "< 0")


def sliding_gains(
    s: SlidingSettings,
    *,
    m1: float,
    m2: float,
    r1: float,
    r2: float,
    L_W: float,  # noqa: N803 (the paper's symbol)
    K_sigma: float,  # noqa: N803
    adaptive_w: bool,
) -> SlidingGains:
    """The core's gains: the settings ``atsmc_ndo`` and ``smc`` share, plus the reaching law given."""
    return SlidingGains(
        U_c=s.U_c,
        h1=s.h1,
        h2=s.h2,
        h3=s.h3,
        k1=s.k1,
        k2=s.k2,
        eps1=s.eps1,
        eps2=s.eps2,
        m1=m1,
        m2=m2,
        r1=r1,
        r2=r2,
        L_W=L_W,
        K_sigma=K_sigma,
        L_weight=s.L_weight,
        K_Omega1=s.K_Omega1,
        adaptive_w=adaptive_w,
        analytic=s.alpha_derivatives == "analytic",
        model_depth_rate=s.depth_rate == "model",
        filter_omega=s.filter_omega,
        filter_zeta=s.filter_zeta,
        delta_max=float(s.delta_max),
    )


class _CommandFilter:
    """Second-order filter y'' = w^2 (u - y) - 2 zeta w y', zero-order-hold discretized; gives y'."""

    def __init__(self, omega: float, zeta: float, dt: float):
        import scipy.linalg  # here, not at import: every command that reads a scenario imports this module

        a = np.array([[0.0, 1.0], [-(omega**2), -2.0 * zeta * omega]])
        b = np.array([[0.0], [omega**2]])
        big = np.zeros((3, 3))
        big[:2, :2], big[:2, 2:] = a * dt, b * dt
        e = scipy.linalg.expm(big)
        self._ad = e[:2, :2].copy()
        self._bd = e[:2, 2].copy()
        self._x: np.ndarray | None = None

    def reset(self) -> None:
        self._x = None

    def rate(self, u: float) -> float:
        """The filtered rate at this sample; then propagates one sample with ``u`` held."""
        if self._x is None:
            self._x = np.array([u, 0.0])
        out = float(self._x[1])
        self._x = self._ad @ self._x + self._bd * u
        return out


class AtsmcNdo(Controller):
    """ATSMC + NDO depth controller (stern plane), eqs. (5), (9)-(19); see the module docstring."""

    name = "atsmc_ndo"
    settings_class = AtsmcNdoSettings
    channels = frozenset({"delta_s"})
    #: vectorized (:mod:`controllers.batched`): set below, after the batch class
    batch_class: ClassVar[type[batched.BatchController] | None] = None

    def _configure(self, settings: ControllerSettings) -> None:
        self._g = self._gains(settings)
        self.model = ReducedModel.from_params(self._g.U_c, self.vehicle.params)
        self._thrust = self.vehicle.nominal_thrust
        self._filters = tuple(
            _CommandFilter(self._g.filter_omega, self._g.filter_zeta, settings.sample_time) for _ in range(2)
        )
        # the step's constants as plain tuples (unpacked once per step)
        g, mdl = self._g, self.model
        self._gt = (
            g.U_c, g.h1, g.h2, g.h3, g.k1, g.k2, g.eps1, g.eps2, g.m1, g.m2, g.r1, g.r2, g.L_W,
            g.K_sigma, g.L_weight, g.K_Omega1,
        )  # fmt: skip
        self._gflags = (g.adaptive_w, g.analytic, g.model_depth_rate, g.delta_max, g.eps1 + g.K_Omega1)
        self._mt = (mdl.M1, mdl.M2, mdl.M3, mdl.M4, mdl.M5, mdl.I_eff)
        self._ts = settings.sample_time

    @staticmethod
    def _gains(s: ControllerSettings) -> SlidingGains:
        assert isinstance(s, AtsmcNdoSettings)
        return sliding_gains(
            s, m1=s.m1, m2=s.m2, r1=s.r1, r2=s.r2, L_W=s.L_W, K_sigma=s.K_sigma, adaptive_w=True
        )

    def reset(self) -> None:
        """Zeroes the internal states and restarts the command filters (NDO state: set at the first step)."""
        self._f: float | None = None  # NDO internal state; set from h(x(0)) at the first sample
        self._d1_hat = 0.0
        self._omega1 = 0.0
        self._sig_int = 0.0
        self._psi_hat = 0.0
        self._w_sigma = 0.0
        for f in self._filters:
            f.reset()
        self._sig: tuple[float, ...] = ()  # the latest step's signals, in SIGNALS order

    def step(self, meas: Measurement, ref: Reference) -> Command:
        """The stern-plane command [rad] of eq. (19) for this sample; advances the internal states."""
        return Command(*self._fast_step(meas, ref))

    def _fast_step(self, meas: Measurement, ref: Reference) -> tuple[float, float, float]:
        """:meth:`step`'s channels as a tuple (delta_s, delta_r, thrust); the runner's fast path.

        Plain floats and local names (the gains unpacked from one tuple, ``sig`` and ``sign``
        written out): this runs once per control period, where Python's call and attribute costs
        dominate; the arithmetic is the same, operation by operation.
        """
        uc, h1, h2, h3, k1, k2, eps1, eps2, m1, m2, r1, r2, L_W, K_sigma, L_weight, K_Omega1 = self._gt
        adaptive_w, analytic, model_depth_rate, delta_max, eps1_k = self._gflags
        M1, M2, M3, M4, M5, I_eff = self._mt
        ts = self._ts
        z, th, q = meas.depth, meas.theta, meas.q
        sin_t, cos_t = math.sin(th), math.cos(th)
        h_x = h1 * z + h2 * th + h3 * q
        f = self._f
        if f is None:
            f = self._f = -h_x
        d1_hat, omega1, sig_int, psi_hat = self._d1_hat, self._omega1, self._sig_int, self._psi_hat
        # surfaces and virtual controls, eqs. (9)-(16)
        z_dot = -uc * sin_t if model_depth_rate else meas.depth_rate
        zd, zd1 = ref.depth, ref.depth_dot
        s1 = z - zd
        s1_dot = z_dot - zd1
        alpha1 = (k1 * s1 + d1_hat + K_Omega1 * omega1 - zd1) / uc
        if analytic:
            alpha1_dot = (k1 * s1_dot + eps1_k * s1 - ref.depth_ddot) / uc
        else:
            alpha1_dot = self._filters[0].rate(alpha1)
        s2 = th - alpha1
        alpha2 = -k2 * s2 + alpha1_dot + uc * s1
        if analytic:
            s1_ddot = -uc * cos_t * q - ref.depth_ddot
            alpha1_ddot = (k1 * s1_ddot + eps1_k * s1_dot - ref.depth_dddot) / uc
            alpha2_dot = -k2 * (q - alpha1_dot) + alpha1_ddot + uc * s1_dot
        else:
            alpha2_dot = self._filters[1].rate(alpha2)
        s3 = q - alpha2
        # terminal surface (17), weighted switching gain, control law (19); sig^r(x) = |x|^r sign(x)
        sigma = s3 + sig_int
        sign_s3 = float((s3 > 0) - (s3 < 0))
        abs_s3 = abs(s3)
        reach = m1 * (abs_s3**r1 * sign_s3) + m2 * (abs_s3**r2 * sign_s3)
        w_sigma = self._w_sigma if adaptive_w else 1.0
        d2_hat = f + h_x
        g3 = M1 * q + M2 * sin_t + M4 * abs(q) * q + M5 * cos_t
        sign_sigma = float((sigma > 0) - (sigma < 0))
        switch = L_weight * abs(w_sigma) * sign_sigma
        delta_unsat = -(g3 + psi_hat + d2_hat - alpha2_dot + reach + switch) / M3
        delta = min(max(delta_unsat, -delta_max), delta_max)
        self._sig = (
            s1, s2, s3, sigma, w_sigma, d1_hat, d2_hat, d2_hat * I_eff, psi_hat, omega1,
            alpha1, alpha2, alpha1_dot, alpha2_dot, delta_unsat,
        )  # fmt: skip
        # advance the internal states one forward-Euler step of length ts
        f_dot = -(h1 * (-uc * sin_t) + h2 * q + h3 * (g3 + M3 * delta + d2_hat))
        self._f = f + ts * f_dot
        self._d1_hat = d1_hat + ts * eps1 * s1
        self._omega1 = omega1 + ts * s1
        self._sig_int = sig_int + ts * reach
        self._psi_hat = psi_hat + ts * eps2 * sigma
        if adaptive_w:
            self._w_sigma += ts * (L_W * self._w_sigma + K_sigma * sigma)
        return (delta, 0.0, self._thrust)

    def signals(self) -> dict[str, float]:
        """The internal signals of the last sample, by name (see :data:`SIGNALS`)."""
        return dict(zip(SIGNALS, self._sig))


class AtsmcNdoBatch(batched.BatchController):
    """``atsmc_ndo`` (and ``smc``) for N runs at once, the scalar :meth:`AtsmcNdo.step` array by array.

    Only the analytic alpha derivatives are vectorized; runs with ``alpha_derivatives = "filter"``
    go through :class:`~controllers.batched.ScalarLoop`.
    """

    @classmethod
    def supports(cls, controllers: Sequence[Controller]) -> bool:
        """Analytic alpha derivatives only (the command filters stay scalar)."""
        return all(c._g.analytic for c in controllers)  # type: ignore[attr-defined]

    def reset(self) -> None:
        """Zeroes the internal states (the NDO state is set at the first step)."""
        cs = self.controllers
        gains = [c._g for c in cs]  # type: ignore[attr-defined]
        models = [c.model for c in cs]  # type: ignore[attr-defined]

        def g(name: str) -> np.ndarray:
            return np.array([float(getattr(x, name)) for x in gains])

        def m(name: str) -> np.ndarray:
            return np.array([float(getattr(x, name)) for x in models])

        self._k = {n: g(n) for n in ("U_c", "h1", "h2", "h3", "k1", "k2", "eps1", "eps2", "m1", "m2")}
        self._k.update({n: g(n) for n in ("r1", "r2", "L_W", "K_sigma", "L_weight", "K_Omega1", "delta_max")})
        self._m = {n: m(n) for n in ("M1", "M2", "M3", "M4", "M5", "I_eff")}
        self._adaptive = gains[0].adaptive_w  # a class property (atsmc_ndo: True, smc: False)
        self._model_rate = np.array([x.model_depth_rate for x in gains])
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
        """Eq. (19) for every run; advances the internal states (see :meth:`AtsmcNdo.step`)."""
        k, mdl, ts = self._k, self._m, self.sample_time
        uc = k["U_c"]
        z, th, q = meas.depth, meas.theta, meas.q
        sin_t, cos_t = batched.libm(math.sin, th), batched.libm(math.cos, th)
        h_x = k["h1"] * z + k["h2"] * th + k["h3"] * q
        if self._f is None:
            self._f = -h_x
        z_dot = np.where(self._model_rate, -uc * sin_t, meas.depth_rate)
        s1 = z - ref.depth
        s1_dot = z_dot - ref.depth_dot
        alpha1 = (k["k1"] * s1 + self._d1_hat + k["K_Omega1"] * self._omega1 - ref.depth_dot) / uc
        alpha1_dot = (k["k1"] * s1_dot + (k["eps1"] + k["K_Omega1"]) * s1 - ref.depth_ddot) / uc
        s2 = th - alpha1
        alpha2 = -k["k2"] * s2 + alpha1_dot + uc * s1
        s1_ddot = -uc * cos_t * q - ref.depth_ddot
        alpha1_ddot = (k["k1"] * s1_ddot + (k["eps1"] + k["K_Omega1"]) * s1_dot - ref.depth_dddot) / uc
        alpha2_dot = -k["k2"] * (q - alpha1_dot) + alpha1_ddot + uc * s1_dot
        s3 = q - alpha2
        sigma = s3 + self._sig_int
        reach = k["m1"] * batched.sig(s3, k["r1"]) + k["m2"] * batched.sig(s3, k["r2"])
        w_sigma = self._w_sigma if self._adaptive else np.ones(self.n)
        d2_hat = self._f + h_x
        g3 = mdl["M1"] * q + mdl["M2"] * sin_t + mdl["M4"] * np.abs(q) * q + mdl["M5"] * cos_t
        delta_unsat = (
            -(
                g3
                + self._psi_hat
                + d2_hat
                - alpha2_dot
                + reach
                + k["L_weight"] * np.abs(w_sigma) * batched.sign(sigma)
            )
            / mdl["M3"]
        )
        delta = batched.clip(delta_unsat, k["delta_max"])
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
        }
        f_dot = -(k["h1"] * (-uc * sin_t) + k["h2"] * q + k["h3"] * (g3 + mdl["M3"] * delta + d2_hat))
        self._f = self._f + ts * f_dot
        self._d1_hat = self._d1_hat + ts * k["eps1"] * s1
        self._omega1 = self._omega1 + ts * s1
        self._sig_int = self._sig_int + ts * reach
        self._psi_hat = self._psi_hat + ts * k["eps2"] * sigma
        if self._adaptive:
            self._w_sigma = self._w_sigma + ts * (k["L_W"] * self._w_sigma + k["K_sigma"] * sigma)
        return batched.commands(self.n, delta, 0.0, self._thrust)

    def signals(self) -> dict[str, np.ndarray]:
        """The internal signals of the last sample (see :data:`SIGNALS`), each ``(N,)``."""
        return dict(self._signals)


AtsmcNdo.batch_class = AtsmcNdoBatch
