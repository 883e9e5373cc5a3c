"""The vehicle in the vertical plane, written once in CasADi (the bound and ``nmpc_depth`` share it).

Two models, both with the state ``x = (u, w, q, z, theta)`` (body surge and heave velocity over
ground [m/s], pitch rate [rad/s], depth [m] NED positive down, pitch [rad] positive nose up), the
input ``a = (delta_s, thrust)`` (applied stern plane [rad], thrust [N]) and the disturbance
``d = (D_out, c_n, c_d)`` (pitch moment [N m], north and down water current [m/s]):

- ``mujoco6dof``: the 6-DOF plant's equations (Prestero's combined model as ``src/remus_hydro.c``
  applies it, the rigid body as MuJoCo integrates it) restricted to v = p = r = 0, phi = psi = 0.
  With the relative velocity ``nu_r = nu - R^T v_c`` of a constant current::

      (M_RB + M_A) nu' = tau(nu_r) - C_RB(nu) nu - M_A (omega x R^T v_c)
      z' = -u sin(theta) + w cos(theta),   theta' = q

  where ``tau`` holds the drag, lift, fin, added-mass cross terms (Prestero's tabled ones plus the
  Munk parts of the combined coefficients: together the combined coefficients), thrust,
  hydrostatics (W at r_G, B at r_B) and D_out. The last term comes from the plugin's transport term
  (MuJoCo's free joint holds the world-frame linear velocity): it makes the added mass act on
  nu_r'. The surge, heave and pitch rows decouple exactly from sway, roll and yaw here because
  x_G = y_G = 0 and the added-mass matrix couples only (w, q) and (v, r); the east current (sway) is
  not represented.
- ``reduced3``: the paper's eq. (2) at constant U_c (``auv_env.plants.reduced3``): u' = w' = 0,
  z' = -U_c sin(theta), q' = M_1 q + M_2 sin(theta) + M_3 delta_s + M_4 |q| q + M_5 cos(theta)
  + D_out / I'; thrust and current have no effect.

**Waves** (``PlaneModel(..., waves=field)``, ``mujoco6dof`` only): the plugin's Airy/JONSWAP field
(:class:`auv_env.sim.waves.WaveField`, the same components the plant is given) for a hull *fully
submerged* (submerged fraction 1, every fin and the propeller wet: the plugin's f = 1 exactly).
The state gains the north position ``x_n`` [m] (``x_n' = u cos(theta) + w sin(theta)``: the wave
phase depends on it) and the disturbance gains the time ``t`` [s] (so the quadratic interpolation
of :meth:`PlaneModel.rk4` carries it exactly). As the plugin applies them, at the centre of
buoyancy (the body origin, depth z):

- the orbital velocity ``v_w(x_n, z, t)`` adds to the current (the relative velocity, the added
  mass's transport term);
- the local acceleration ``a_w`` (body axes) gives the force ``(B / g) a_w`` at r_B (Froude-Krylov)
  plus ``M_A [a_w; 0]`` (added mass), for the surge, heave and pitch rows.

Valid only while the whole hull is below the surface: :meth:`PlaneModel.hull_top` gives the height
of the hull above the local wave surface at stations along it, which the bound keeps below 0.

Every number comes from the model file of the scenario's vehicle (``plant.vehicle``, default the
default vehicle's, :func:`auv_env.core.vehicle.load_vehicle`) with the scenario's ``plant.overrides``
applied (:func:`vehicle_for`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np

from auv_env.core.paper_constants import U_C
from auv_env.core.vehicle import VehicleParams, load_vehicle, load_vehicle_params
from auv_env.plants.reduced3 import ReducedModel
from auv_env.sim.disturbances import make_waves

#: state, input and disturbance names, in vector order
STATES = ("u", "w", "q", "z", "theta")
INPUTS = ("delta_s", "thrust")
DISTURBANCES = ("d_out", "current_n", "current_d")
NX, NA, ND = len(STATES), len(INPUTS), len(DISTURBANCES)
#: what the wave model adds: the north position (a state) and the time (a disturbance)
WAVE_STATES = (*STATES, "x_n")
WAVE_DISTURBANCES = (*DISTURBANCES, "t")
#: stations along the hull where :meth:`PlaneModel.hull_top` measures the height above the surface
HULL_STATIONS = 17


def myring_radius(coef: Mapping[str, float], xi: float) -> float:
    """Hull radius [m] at ``xi`` [m] aft of the nose tip (Myring profile, ``hull_*`` of the model file).

    The same profile as the plugin's (``myring_radius`` in ``src/remus_hydro.c``).
    """
    a, aoff, b, cc = coef["hull_a"], coef["hull_a_offset"], coef["hull_b"], coef["hull_c"]
    n, th, dd = coef["hull_n"], coef["hull_theta"], coef["hull_d"]
    l_nose, l_f = a - aoff, a - aoff + b
    if xi <= l_nose:
        e = (xi + aoff - a) / a
        return 0.5 * dd * max(1.0 - e * e, 0.0) ** (1.0 / n)
    if xi <= l_f:
        return 0.5 * dd
    s = xi - l_f
    return (
        0.5 * dd
        - (3 * dd / (2 * cc * cc) - math.tan(th) / cc) * s * s
        + (dd / cc**3 - math.tan(th) / cc**2) * s**3
    )


def hull_length(coef: Mapping[str, float]) -> float:
    """Nose tip to the truncated tail [m]."""
    return coef["hull_a"] - coef["hull_a_offset"] + coef["hull_b"] + coef["hull_c"] - coef["hull_c_offset"]


def wave_kinematics(field: Any, xn: Any, z: Any, t: Any) -> tuple[Any, Any, Any, Any, Any]:
    """(eta, v_n, v_d, a_n, a_d) of a wave field at north ``xn``, depth ``z`` (east 0), time ``t``.

    The plugin's sums (``wave_at`` in ``src/remus_hydro.c``: over water of the field's depth h,
    the profiles cosh(k (h - z)) / sinh(k h) for the horizontal and sinh(k (h - z)) / sinh(k h) for
    the vertical terms, exp(-k z) in deep water; the components' direction cosines); CasADi
    expressions for CasADi arguments. The east components (sway) are left out: the plane model has
    no sway. The depth is used as given (the model holds only for 0 < z < h).
    """
    h = float(getattr(field, "depth", math.inf))
    eta = v_n = v_d = a_n = a_d = 0.0
    for amp, om, k, beta, eps in np.asarray(field.components, dtype=float):
        cb = math.cos(beta)
        th = k * (xn * cb) - om * t + eps
        c, sn = ca.cos(th), ca.sin(th)
        ez = ca.exp(-k * z)
        if math.isinf(h):
            ch = sh = ez
        else:
            eb, den = ca.exp(-k * (2.0 * h - z)), 1.0 - math.exp(-2.0 * k * h)
            ch, sh = (ez + eb) / den, (ez - eb) / den
        aw, av = amp * om * ch, amp * om * sh
        eta += amp * c
        v_n += aw * c * cb
        v_d -= av * sn
        a_n += aw * om * sn * cb
        a_d += av * om * c
    return eta, v_n, v_d, a_n, a_d


def vehicle_for(overrides: Mapping[str, Any] | None = None, vehicle: Any = None) -> VehicleParams:
    """The model file's parameters with coefficient ``overrides`` (a scenario's ``plant.overrides``).

    ``vehicle``: whose model file (a :class:`~auv_env.core.vehicle.Vehicle`, its params, a name or a
    folder); None: the default vehicle.
    """
    if vehicle is None:
        params = load_vehicle_params()
    elif isinstance(vehicle, VehicleParams):
        params = vehicle
    else:
        params = (vehicle if hasattr(vehicle, "params") else load_vehicle(vehicle)).params
    if not overrides:
        return params
    coef, strings = dict(params.coef), dict(params.strings)
    for k, v in overrides.items():
        (strings if isinstance(v, str) else coef)[k] = float(v) if not isinstance(v, str) else v
    return dataclasses.replace(params, coef=coef, strings=strings)


@dataclasses.dataclass(frozen=True)
class Limits:
    """The actuator limits a plan must respect.

    Attributes:
        fin_limit: stern-plane deflection limit [rad] (inf: unlimited).
        fin_rate: stern-plane rate limit [rad/s] (inf: none).
        thrust_min: least thrust [N].
        thrust_max: largest thrust [N].
    """

    fin_limit: float
    fin_rate: float
    thrust_min: float
    thrust_max: float


class PlaneModel:
    """The vertical-plane dynamics as a CasADi function ``f(x, a, d) -> x'``.

    Args:
        kind: ``"mujoco6dof"`` or ``"reduced3"`` (see the module docstring).
        params: vehicle parameters (default: the model file's).
        surge_speed: U_c of the reduced model [m/s] (``reduced3`` only).
        waves: a wave field (:class:`auv_env.sim.waves.WaveField`; ``mujoco6dof`` only). With one of at
            least one component the state is :data:`WAVE_STATES` and the disturbance
            :data:`WAVE_DISTURBANCES`; None or an empty field: :data:`STATES`, :data:`DISTURBANCES`.

    Attributes:
        states: the state names in vector order (``nx`` of them).
        disturbances: the disturbance names in vector order (``nd`` of them).
    """

    def __init__(
        self,
        kind: str = "mujoco6dof",
        params: VehicleParams | None = None,
        surge_speed: float = U_C,
        waves: Any = None,
    ):
        if kind not in ("mujoco6dof", "reduced3"):
            raise ValueError(f"unknown plane model kind {kind!r} (expected 'mujoco6dof' or 'reduced3')")
        self.kind = kind
        self.params = params if params is not None else load_vehicle_params()
        self.surge_speed = float(surge_speed)
        self.waves = waves if waves is not None and waves.n else None
        if self.waves is not None and kind != "mujoco6dof":
            raise ValueError(f"plane model kind {kind!r} has no waves (only 'mujoco6dof' does)")
        self.states = WAVE_STATES if self.waves is not None else STATES
        self.disturbances = WAVE_DISTURBANCES if self.waves is not None else DISTURBANCES
        self.nx, self.nd = len(self.states), len(self.disturbances)
        x, a, d = ca.SX.sym("x", self.nx), ca.SX.sym("a", NA), ca.SX.sym("d", self.nd)
        xdot = self._rhs_6dof(x, a, d) if kind == "mujoco6dof" else self._rhs_reduced(x, a, d)
        #: CasADi Function f(x, a, d) -> x'
        self.f = ca.Function("plane_rhs", [x, a, d], [xdot], ["x", "a", "d"], ["xdot"])
        #: CasADi Function hull_top(x, t) -> heights [m] of the hull above the local surface at
        #: HULL_STATIONS stations (nose tip to tail; < 0: under water); None without waves
        self.hull_top = self._hull_top() if self.waves is not None else None

    # ---------------------------------------------------------------------------------------
    def _rhs_6dof(self, x: ca.SX, a: ca.SX, d: ca.SX) -> ca.SX:
        p, c = self.params, self.params.coef
        u, w, q, z, th = (x[i] for i in range(NX))
        ds, thrust = a[0], a[1]
        d_out, cn, cd = d[0], d[1], d[2]
        s, co = ca.sin(th), ca.cos(th)
        wave_x = wave_z = 0.0  # wave force (X, Z), wave moment M
        wave_m = 0.0
        if self.waves is not None:
            # the wave velocity at the centre of buoyancy joins the current; its acceleration
            # gives the Froude-Krylov force (B/g) a at r_B and the added-mass force M_A [a; 0]
            _, vwn, vwd, awn, awd = wave_kinematics(self.waves, x[5], z, d[3])
            cn, cd = cn + vwn, cd + vwd
            ax_b, az_b = awn * co - awd * s, awn * s + awd * co
            mfk = c["B"] / c["g"]
            xb_, zb_ = float(p.r_B[0]), float(p.r_B[2])
            wave_x = mfk * ax_b - c["X_udot"] * ax_b
            wave_z = mfk * az_b - c["Z_wdot"] * az_b
            wave_m = zb_ * mfk * ax_b - xb_ * mfk * az_b - c["M_wdot"] * az_b
        # current in body axes (psi = phi = 0) and the relative velocity
        cu, cw = cn * co - cd * s, cn * s + cd * co
        ur, wr = u - cu, w - cw
        m = p.mass
        xg, _, zg = (float(v) for v in p.r_G)
        xb, _, zb = (float(v) for v in p.r_B)
        iyy = float(p.inertia_origin[1])
        # hydrodynamic and hydrostatic forces (X, Z, M) as the plugin computes them, nu_r
        down = (-s, co)  # body-frame unit vector pointing down (x, z components)
        fx_h = (c["W"] - c["B"]) * down[0]
        fz_h = (c["W"] - c["B"]) * down[1]
        # y-moment of r x F: r_z F_x - r_x F_z, weight at r_G, buoyancy (-B) at r_B
        my_h = zg * c["W"] * down[0] - xg * c["W"] * down[1] - (zb * c["B"] * down[0] - xb * c["B"] * down[1])
        fx = c["X_uabsu"] * ur * ca.fabs(ur) + c["X_wq"] * wr * q + c["X_qq"] * q * q + thrust + fx_h
        fz = (
            c["Z_wabsw"] * wr * ca.fabs(wr)
            + c["Z_qabsq"] * q * ca.fabs(q)
            + c["Z_uw"] * ur * wr
            + c["Z_uq"] * ur * q
            + c["Z_uuds"] * ur * ur * ds
            + fz_h
        )
        my = (
            c["M_wabsw"] * wr * ca.fabs(wr)
            + c["M_qabsq"] * q * ca.fabs(q)
            + c["M_uw"] * ur * wr
            + c["M_uq"] * ur * q
            + c["M_uuds"] * ur * ur * ds
            + my_h
            + d_out
        )
        # rigid-body Coriolis (Fossen, r_G = (x_G, 0, z_G), v = p = r = 0), moved to the right
        fx -= m * (w * q - xg * q * q)
        fz -= m * (-u * q - zg * q * q)
        my -= m * (zg * w * q + xg * u * q)
        # added mass acting on nu_r' = nu' + omega x R^T v_c: move M_A (omega x c_b) to the right
        ma = np.array(
            [
                [-c["X_udot"], 0.0, 0.0],
                [0.0, -c["Z_wdot"], -c["Z_qdot"]],
                [0.0, -c["M_wdot"], -c["M_qdot"]],
            ]
        )
        oxc = (q * cw, -q * cu)  # (x, z) components of omega x c_b, omega = (0, q, 0)
        rhs = ca.vertcat(
            fx - (ma[0, 0] * oxc[0]) + wave_x,
            fz - (ma[1, 1] * oxc[1]) + wave_z,
            my - (ma[2, 1] * oxc[1]) + wave_m,
        )
        mrb = np.array([[m, 0.0, m * zg], [0.0, m, -m * xg], [m * zg, -m * xg, iyy]])
        minv = np.linalg.inv(mrb + ma)
        nudot = ca.mtimes(ca.DM(minv), rhs)
        zdot = -u * s + w * co
        if self.waves is None:
            return ca.vertcat(nudot, zdot, q)
        return ca.vertcat(nudot, zdot, q, u * co + w * s)

    def _hull_top(self) -> ca.Function:
        """hull_top(x, t): the height above the local surface of the hull's top at each station.

        At ``HULL_STATIONS`` stations evenly from the nose tip to the tail, each with its Myring
        radius: ``-z + x_b sin(theta) + r cos(theta) - eta(x_n + x_b cos(theta), t)`` (the
        plugin's ``E_TOP`` at those stations, phi = 0). The whole hull is under water only if
        every one is below 0 (the plugin checks its quadrature stations and the ends, so this is
        a necessary condition: a constraint on it relaxes, never tightens, "stayed submerged").
        """
        c = self.params.coef
        length = hull_length(c)
        x, t = ca.SX.sym("x", self.nx), ca.SX.sym("t")
        z, th, xn = x[3], x[4], x[5]
        s, co = ca.sin(th), ca.cos(th)
        tops = []
        for xi in np.linspace(0.0, length, HULL_STATIONS):
            xb, r = c["hull_x_nose"] - xi, myring_radius(c, xi)
            eta = wave_kinematics(self.waves, xn + xb * co, 0.0, t)[0]
            tops.append(-z + xb * s + r * co - eta)
        return ca.Function("hull_top", [x, t], [ca.vertcat(*tops)], ["x", "t"], ["top"])

    def _rhs_reduced(self, x: ca.SX, a: ca.SX, d: ca.SX) -> ca.SX:

        mdl = ReducedModel.from_params(self.surge_speed, self.params)
        q, th = x[2], x[4]
        qdot = (
            mdl.M1 * q
            + mdl.M2 * ca.sin(th)
            + mdl.M3 * a[0]
            + mdl.M4 * ca.fabs(q) * q
            + mdl.M5 * ca.cos(th)
            + d[0] / mdl.I_eff
        )
        return ca.vertcat(0.0, 0.0, qdot, -mdl.U_c * ca.sin(th), q)

    # ---------------------------------------------------------------------------------------
    def rk4(self, h: float, substeps: int = 1) -> ca.Function:
        """One step of ``h`` [s] in ``substeps`` RK4 steps: F(x, a0, a1, d0, dm, d1) -> x(t + h).

        The input varies linearly from ``a0`` to ``a1`` over the step (a fin moving at a constant
        rate; pass a0 = a1 for a held input) and the disturbance is quadratic through ``d0``, ``dm``,
        ``d1`` (its values at the start, middle and end of the step).
        """
        x = ca.SX.sym("x", self.nx)
        a0, a1 = ca.SX.sym("a0", NA), ca.SX.sym("a1", NA)
        d0, dm, d1 = ca.SX.sym("d0", self.nd), ca.SX.sym("dm", self.nd), ca.SX.sym("d1", self.nd)

        def a_at(s: float) -> ca.SX:
            return a0 + s * (a1 - a0)

        def d_at(s: float) -> ca.SX:  # Lagrange through s = 0, 1/2, 1
            return d0 * (2 * s - 1) * (s - 1) + dm * 4 * s * (1 - s) + d1 * s * (2 * s - 1)

        hs = h / substeps
        xk = x
        for i in range(substeps):
            s0, sm, s1 = i / substeps, (i + 0.5) / substeps, (i + 1) / substeps
            k1 = self.f(xk, a_at(s0), d_at(s0))
            k2 = self.f(xk + hs / 2 * k1, a_at(sm), d_at(sm))
            k3 = self.f(xk + hs / 2 * k2, a_at(sm), d_at(sm))
            k4 = self.f(xk + hs * k3, a_at(s1), d_at(s1))
            xk = xk + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return ca.Function("plane_rk4", [x, a0, a1, d0, dm, d1], [xk])

    def derivatives(self, x: np.ndarray, a: np.ndarray, d: np.ndarray) -> np.ndarray:
        """The derivatives x' for states ``x`` (n, nx), inputs ``a`` (n, 2), disturbances ``d`` (n, nd)."""
        fm = self.f.map(len(x))
        return np.asarray(fm(np.asarray(x).T, np.asarray(a).T, np.asarray(d).T)).T


def limits_for(settings: Mapping[str, Any], params: VehicleParams) -> Limits:
    """The actuator limits of a resolved scenario.

    The fin limit and rate from its ``actuators`` table, the thrust limits from ``params``, the
    scenario's vehicle's (:attr:`PlaneModel.params` of :func:`model_for`).
    """
    act = settings["actuators"]
    fin_limit = act["fin_limit"]
    fin_limit = math.inf if fin_limit is None else float(fin_limit)
    return Limits(
        fin_limit=fin_limit,
        fin_rate=float(act.get("fin_rate", math.inf)),
        thrust_min=float(params.coef["thrust_min"]),
        thrust_max=float(params.coef["thrust_max"]),
    )


def model_for(settings: Mapping[str, Any]) -> PlaneModel:
    """The plane model of a resolved scenario's plant (kind, surge speed, vehicle, its overrides, waves)."""
    plant = settings["plant"]
    params = vehicle_for(plant.get("overrides"), plant.get("vehicle"))
    waves = make_waves(settings) if plant["kind"] == "mujoco6dof" else None
    return PlaneModel(plant["kind"], params, surge_speed=float(plant.get("surge_speed", U_C)), waves=waves)
