"""Independent reference implementation of Prestero's combined nonlinear 6-DOF REMUS 100 model.

Written from ``shared/reference/remus100.md`` alone, apart from the project's C plugin, so that tests
can check the MuJoCo plant against it. Plain numpy + scipy; speed is not a goal, clarity is.

Frames and units (SI throughout):
    * World: NED (x north, y east, z down), position of the body origin [m].
    * Body: SNAME axes (x forward, y starboard, z down), origin at the centre of buoyancy.
    * Attitude: ZYX Euler angles (phi roll, theta pitch, psi yaw) [rad]; ``R = Rz(psi) Ry(theta) Rx(phi)``
      maps body vectors to NED.
    * State ``x = [x_n, y_e, z_d, phi, theta, psi, u, v, w, p, q, r]`` (velocities in the body frame,
      [m/s] and [rad/s]).
    * Generalized force ``tau = [X, Y, Z, K, M, N]`` in the body frame about the origin [N], [N m].

Equations:
    ``(M_RB + M_A) nu_dot = -C_RB(nu) nu - M_A [omega x v_c; 0] + tau(nu_r, eta, controls)``,
    with ``v_c = R^T c_ned`` the constant current in the body frame and ``nu_r = nu - [v_c; 0]``.
    ``tau`` is the sum of the parts in :data:`TERMS` (see :func:`force_parts`).

The sea (``sea=``, a :class:`Sea`; None: unbounded, calm water as before): a free surface at NED
depth 0 displaced by deep-water Airy wave components. The hull (Myring profile, Prestero Table 2.1)
is cut into thin slices; each circular slice is cut by the local waterline plane (a circular
segment), which gives the submerged fraction ``f = V_sub / V_hull`` and the centroid of the wet
part. Then: buoyancy ``f_B B`` at ``r_B`` plus the move of the wet part's centroid, both with the
buoyancy weight ``1 + alpha (x - x_c)`` along the hull (``f_B`` the weighted wet fraction; the
weight puts the submerged hull's centroid at ``r_B``, conservatively); ``M_A``, the added-mass velocity
terms, drag and lift times ``f``; fins and propeller times the wet fraction of the slice at their
station; the wave orbital velocity at the origin adds to the current (relative velocity) and the
wave acceleration ``a`` adds ``f (B/g) a`` at the centre of buoyancy and ``f M_A [a; 0]``.

Cross terms, two variants (``cross_terms=``):
    * ``"tabled"`` (default, Prestero): the added-mass cross terms exactly as tabled (X_wq ... N_pq, no K
      terms) plus the combined lift/Munk coefficients (Y_uv ... N_ur) as tabled.
    * ``"exact"``: the added-mass cross terms are replaced by Fossen's ``-C_A(nu_r) nu_r`` built from
      ``M_A``, and the combined coefficients lose their added-mass parts (see
      :func:`added_mass_parts_of_combined`) so that nothing is counted twice. With the canonical
      numbers the two variants differ only in M_rp / N_pq (tabled +-4.86 against
      ``K_pdot - N_rdot = 4.8096``) and in K (zero here for both). The exact variant conserves
      kinetic energy when no dissipative or external term acts.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping

import numpy as np
from scipy.integrate import solve_ivp

TERMS: tuple[str, ...] = ("hydrostatics", "drag", "cross", "lift", "fins", "prop", "disturbance")
"""Names of the parts of ``tau``; pass a subset as ``terms=`` to switch the others off."""

CROSS_TERM_VARIANTS: tuple[str, ...] = ("tabled", "exact")

# rows grouped as in Prestero's tables (not reformatted)
# fmt: off
_COEF_KEYS: tuple[str, ...] = (
    "X_udot", "Y_vdot", "Z_wdot", "K_pdot", "M_qdot", "N_rdot", "Y_rdot", "N_vdot", "Z_qdot", "M_wdot",
    "X_wq", "X_qq", "X_vr", "X_rr", "Y_wp", "Y_pq", "Z_vp", "Z_rp", "M_vp", "M_rp", "N_wp", "N_pq",
    "X_uabsu", "Y_vabsv", "Y_rabsr", "Z_wabsw", "Z_qabsq", "K_pabsp", "M_wabsw", "M_qabsq", "N_vabsv",
    "N_rabsr",
    "Y_uv", "Y_ur", "Z_uw", "Z_uq", "M_uw", "M_uq", "N_uv", "N_ur",
    "Y_uudr", "Z_uuds", "M_uuds", "N_uudr",
    "X_prop", "K_prop",
)
# fmt: on
PARAM_KEYS: tuple[str, ...] = ("m", "W", "B", "r_G", "r_B", "I0") + _COEF_KEYS
"""Every key of a parameter dict (see :func:`canonical_params`)."""

_VECTOR_KEYS = ("r_G", "r_B", "I0")


# --------------------------------------------------------------------------------------------------
# parameters


def canonical_params() -> dict:
    """The canonical REMUS 100 parameters, typed in from ``remus100.md`` (column "canonical").

    Returns:
        dict with the keys of :data:`PARAM_KEYS`: ``m`` [kg], ``W``, ``B`` [N], ``r_G``, ``r_B``
        (body frame, relative to the origin = centre of buoyancy) [m], ``I0`` = (Ixx, Iyy, Izz)
        about the body origin [kg m^2], and the hydrodynamic coefficients in SNAME notation
        (``X_uabsu`` is X_u|u|, ``Z_uuds`` is Z_uu_ds, ...), SI units as in the document.
    """
    # rows grouped as in Prestero's tables (not reformatted)
    # fmt: off
    return {
        # mass, geometry
        "m": 30.48, "W": 299.0, "B": 306.0,
        "r_G": np.array([0.0, 0.0, 0.0196]), "r_B": np.array([0.0, 0.0, 0.0]),
        "I0": np.array([0.177, 3.45, 3.45]),
        # added mass (mass matrix)
        "X_udot": -0.93, "Y_vdot": -35.5, "Z_wdot": -35.5, "K_pdot": -0.0704, "M_qdot": -4.88,
        "N_rdot": -4.88, "Y_rdot": 1.93, "N_vdot": 1.93, "Z_qdot": -1.93, "M_wdot": -1.93,
        # added-mass cross terms
        "X_wq": -35.5, "X_qq": -1.93, "X_vr": 35.5, "X_rr": -1.93,
        "Y_wp": 35.5, "Y_pq": 1.93,
        "Z_vp": -35.5, "Z_rp": 1.93,
        "M_vp": -1.93, "M_rp": 4.86,
        "N_wp": -1.93, "N_pq": -4.86,
        # quadratic drag
        "X_uabsu": -1.62, "Y_vabsv": -131.0, "Y_rabsr": 0.632, "Z_wabsw": -131.0, "Z_qabsq": -0.632,
        "K_pabsp": -0.130, "M_wabsw": 3.18, "M_qabsq": -188.0, "N_vabsv": -3.18, "N_rabsr": -94.0,
        # combined lift (body + fins + Munk)
        "Y_uv": -28.6, "Y_ur": 5.22, "Z_uw": -28.6, "Z_uq": -5.22, "M_uw": 24.0, "M_uq": -2.00,
        "N_uv": -24.0, "N_ur": -2.00,
        # fins
        "Y_uudr": 9.64, "Z_uuds": -9.64, "M_uuds": -6.15, "N_uudr": -6.15,
        # propulsion
        "X_prop": 3.86, "K_prop": -0.543,
    }
    # fmt: on


def params_from_vehicle(vp) -> dict:
    """Builds a parameter dict from the model file's numbers.

    Args:
        vp: an ``auv_env.core.vehicle.VehicleParams`` (``.mass`` [kg], ``.r_G``, ``.r_B`` [m],
            ``.inertia_origin`` [kg m^2] about the body origin, ``.coef`` keyed as in
            :data:`PARAM_KEYS`, including ``W`` and ``B`` [N]).

    Returns:
        dict with the keys of :data:`PARAM_KEYS` (see :func:`canonical_params`).

    Raises:
        KeyError: a coefficient is missing from ``vp.coef``.
    """
    p = {
        "m": float(vp.mass),
        "W": float(vp.coef["W"]),
        "B": float(vp.coef["B"]),
        "r_G": np.array(vp.r_G, dtype=float),
        "r_B": np.array(vp.r_B, dtype=float),
        "I0": np.array(vp.inertia_origin, dtype=float),
    }
    for key in _COEF_KEYS:
        p[key] = float(vp.coef[key])
    return p


def with_changes(params: Mapping, **changes) -> dict:
    """A copy of ``params`` with some entries replaced (e.g. ``B=params["W"]``).

    Raises:
        KeyError: a name in ``changes`` is not a parameter key.
    """
    unknown = set(changes) - set(PARAM_KEYS)
    if unknown:
        raise KeyError(f"unknown parameter(s): {sorted(unknown)}")
    p = {k: (np.array(v, dtype=float) if k in _VECTOR_KEYS else v) for k, v in params.items()}
    for k, v in changes.items():
        p[k] = np.array(v, dtype=float) if k in _VECTOR_KEYS else float(v)
    return p


# --------------------------------------------------------------------------------------------------
# kinematics


def skew(a: np.ndarray) -> np.ndarray:
    """Cross-product matrix: ``skew(a) @ b == np.cross(a, b)``."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def rotation(phi: float, theta: float, psi: float) -> np.ndarray:
    """Rotation matrix body -> NED for ZYX Euler angles, ``R = Rz(psi) Ry(theta) Rx(phi)``.

    Args:
        phi: roll [rad].
        theta: pitch [rad], positive nose up.
        psi: yaw [rad].

    Returns:
        (3, 3) array; ``v_ned = R @ v_body``.
    """
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    rz = np.array([[cp, -sp, 0.0], [sp, cp, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[ct, 0.0, st], [0.0, 1.0, 0.0], [-st, 0.0, ct]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cf, -sf], [0.0, sf, cf]])
    return rz @ ry @ rx


def euler_rate_matrix(phi: float, theta: float) -> np.ndarray:
    """``T(phi, theta)`` with ``[phi, theta, psi]_dot = T @ [p, q, r]`` (singular at theta = +-pi/2).

    Args:
        phi: roll [rad].
        theta: pitch [rad].

    Returns:
        (3, 3) array.
    """
    cf, sf = math.cos(phi), math.sin(phi)
    ct, tt = math.cos(theta), math.tan(theta)
    return np.array([[1.0, sf * tt, cf * tt], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])


# --------------------------------------------------------------------------------------------------
# mass matrices and Coriolis terms


def rigid_body_mass_matrix(params: Mapping) -> np.ndarray:
    """``M_RB`` about the body origin, CG at ``r_G`` (Fossen): ``[[m I, -m S(r_G)], [m S(r_G), I0]]``.

    Units: [kg], [kg m], [kg m^2]; body frame.
    """
    m, s = params["m"], skew(np.asarray(params["r_G"], dtype=float))
    mrb = np.zeros((6, 6))
    mrb[:3, :3] = m * np.eye(3)
    mrb[:3, 3:] = -m * s
    mrb[3:, :3] = m * s
    mrb[3:, 3:] = np.diag(params["I0"])
    return mrb


def added_mass_matrix(params: Mapping) -> np.ndarray:
    """``M_A`` = minus the table of acceleration coefficients (body frame, SI)."""
    p = params
    ma = np.zeros((6, 6))
    ma[0, 0] = p["X_udot"]
    ma[1, 1], ma[1, 5] = p["Y_vdot"], p["Y_rdot"]
    ma[2, 2], ma[2, 4] = p["Z_wdot"], p["Z_qdot"]
    ma[3, 3] = p["K_pdot"]
    ma[4, 2], ma[4, 4] = p["M_wdot"], p["M_qdot"]
    ma[5, 1], ma[5, 5] = p["N_vdot"], p["N_rdot"]
    return -ma


def mass_matrix(params: Mapping) -> np.ndarray:
    """``M_RB + M_A`` (6, 6), body frame about the origin."""
    return rigid_body_mass_matrix(params) + added_mass_matrix(params)


def rigid_body_coriolis_force(nu: np.ndarray, params: Mapping) -> np.ndarray:
    """``C_RB(nu) nu`` from Newton-Euler about the origin (CG at ``r_G``).

    ``[m (w x v + w x (w x r_G)); w x (I0 w) + m r_G x (w x v)]``; surge reproduces Prestero's
    ``m[-v r + w q - x_G(q^2 + r^2) + y_G p q + z_G p r]``.

    Args:
        nu: body velocity [u, v, w, p, q, r] [m/s, rad/s].
        params: parameter dict.

    Returns:
        (6,) body-frame force/moment [N, N m] (to be subtracted on the right-hand side).
    """
    v, w = nu[:3], nu[3:]
    m, r_g, i0 = params["m"], np.asarray(params["r_G"], dtype=float), np.asarray(params["I0"], dtype=float)
    wxv = np.cross(w, v)
    f = m * (wxv + np.cross(w, np.cross(w, r_g)))
    t = np.cross(w, i0 * w) + m * np.cross(r_g, wxv)
    return np.concatenate([f, t])


def added_mass_coriolis_force(nu_r: np.ndarray, params: Mapping) -> np.ndarray:
    """Exact added-mass velocity force ``-C_A(nu_r) nu_r`` from ``M_A`` (Fossen / Kirchhoff).

    With ``[a1; a2] = M_A nu_r``: force ``a1 x w``, moment ``a1 x v_r + a2 x w``.

    Args:
        nu_r: body velocity relative to the water [m/s, rad/s].
        params: parameter dict.

    Returns:
        (6,) body-frame force/moment [N, N m] (already with the sign of a right-hand-side term).
    """
    a = added_mass_matrix(params) @ nu_r
    a1, a2 = a[:3], a[3:]
    v, w = nu_r[:3], nu_r[3:]
    return np.concatenate([np.cross(a1, w), np.cross(a1, v) + np.cross(a2, w)])


def added_mass_cross_coefficients(params: Mapping) -> dict:
    """Prestero-style cross-term coefficients implied by ``M_A`` (what ``-C_A nu`` expands to).

    Returns:
        dict ``X_wq, X_qq, X_vr, X_rr, Y_wp, Y_pq, Z_vp, Z_rp, M_vp, M_rp, N_wp, N_pq`` (comparable
        with the tabled values) and the K-row products ``K_vw, K_rw, K_qv, K_qr`` that the table
        omits (they vanish for an axisymmetric hull, ``Y_vdot = Z_wdot``, ``Y_rdot = -Z_qdot``,
        ``M_qdot = N_rdot``).
    """
    p = params
    # rows grouped by force component (not reformatted)
    # fmt: off
    return {
        "X_wq": p["Z_wdot"], "X_qq": p["Z_qdot"], "X_vr": -p["Y_vdot"], "X_rr": -p["Y_rdot"],
        "Y_wp": -p["Z_wdot"], "Y_pq": -p["Z_qdot"],
        "Z_vp": p["Y_vdot"], "Z_rp": p["Y_rdot"],
        "M_vp": -p["N_vdot"], "M_rp": p["K_pdot"] - p["N_rdot"],
        "N_wp": p["M_wdot"], "N_pq": p["M_qdot"] - p["K_pdot"],
        "K_vw": p["Z_wdot"] - p["Y_vdot"], "K_rw": -p["Y_rdot"] - p["M_wdot"],
        "K_qv": p["Z_qdot"] + p["N_vdot"], "K_qr": p["N_rdot"] - p["M_qdot"],
    }
    # fmt: on


def added_mass_parts_of_combined(params: Mapping) -> dict:
    """The added-mass (Munk) parts of the combined u-coefficients, implied by ``M_A``.

    Returns:
        dict ``Y_uv, Y_ur, Z_uw, Z_uq, M_uw, M_uq, N_uv, N_ur``: ``Y_ur = X_udot``,
        ``Z_uq = -X_udot``, ``M_uw = X_udot - Z_wdot`` (Munk), ``M_uq = -Z_qdot``,
        ``N_uv = Y_vdot - X_udot`` (Munk), ``N_ur = Y_rdot``, the others zero.
    """
    p = params
    # rows grouped by force component (not reformatted)
    # fmt: off
    return {
        "Y_uv": 0.0, "Y_ur": p["X_udot"], "Z_uw": 0.0, "Z_uq": -p["X_udot"],
        "M_uw": p["X_udot"] - p["Z_wdot"], "M_uq": -p["Z_qdot"],
        "N_uv": p["Y_vdot"] - p["X_udot"], "N_ur": p["Y_rdot"],
    }
    # fmt: on


def tabled_cross_force(nu_r: np.ndarray, params: Mapping) -> np.ndarray:
    """Prestero's added-mass cross terms exactly as tabled (no K terms).

    Args:
        nu_r: body velocity relative to the water [m/s, rad/s].
        params: parameter dict.

    Returns:
        (6,) body-frame force/moment [N, N m].
    """
    p = params
    u, v, w, pp, q, r = nu_r
    return np.array(
        [
            p["X_wq"] * w * q + p["X_qq"] * q * q + p["X_vr"] * v * r + p["X_rr"] * r * r,
            p["Y_wp"] * w * pp + p["Y_pq"] * pp * q,
            p["Z_vp"] * v * pp + p["Z_rp"] * r * pp,
            0.0,
            p["M_vp"] * v * pp + p["M_rp"] * r * pp,
            p["N_wp"] * w * pp + p["N_pq"] * pp * q,
        ]
    )


def combined_lift_force(nu_r: np.ndarray, coefs: Mapping) -> np.ndarray:
    """The combined u-terms ``Y_uv u v + Y_ur u r``, ``Z_uw u w + Z_uq u q``, M and N alike.

    Args:
        nu_r: body velocity relative to the water [m/s, rad/s].
        coefs: mapping with ``Y_uv, Y_ur, Z_uw, Z_uq, M_uw, M_uq, N_uv, N_ur``.

    Returns:
        (6,) body-frame force/moment [N, N m].
    """
    u, v, w, _, q, r = nu_r
    c = coefs
    return np.array(
        [
            0.0,
            c["Y_uv"] * u * v + c["Y_ur"] * u * r,
            c["Z_uw"] * u * w + c["Z_uq"] * u * q,
            0.0,
            c["M_uw"] * u * w + c["M_uq"] * u * q,
            c["N_uv"] * u * v + c["N_ur"] * u * r,
        ]
    )


# --------------------------------------------------------------------------------------------------
# the sea: free surface and waves


_STATIONS: dict = {}


@dataclasses.dataclass(frozen=True)
class Sea:
    """Free surface (NED depth 0) and linear waves around the hull, over water of depth ``depth``.

    Attributes:
        hull: Myring profile ``a, a_offset, b, c, c_offset, n, theta, d`` [m, -, rad] and ``x_nose``
            (nose tip ahead of the origin) [m].
        g: gravity [m/s^2] (displaced mass ``B / g``).
        waves: (n, 5) components: amplitude [m], omega [rad/s], k [rad/m], direction toward [rad],
            phase [rad]; ``eta = sum a cos(k (x cos b + y sin b) - omega t + phase)``.
        x_fin: body x of the fins [m].
        x_prop: body x of the propeller [m].
        slices: number of equal slices of the hull (midpoint rule).
        x_b: body x of the centre of buoyancy [m] (Prestero's r_B): the buoyancy weight
            ``1 + alpha (x - x_c)`` along the hull moves the displaced volume's centroid x_c there.
        depth: water depth h [m] (inf: deep water); the orbital motion follows
            cosh(k (h - z)) / sinh(k h) (horizontal) and sinh(k (h - z)) / sinh(k h) (vertical).
    """

    hull: Mapping
    g: float
    waves: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 5)))
    x_fin: float = -0.638
    x_prop: float = -0.73
    slices: int = 4000
    depth: float = math.inf
    x_b: float = 0.0

    def length(self) -> float:
        """Hull length [m]: a + b + c - a_offset - c_offset."""
        h = self.hull
        return h["a"] + h["b"] + h["c"] - h["a_offset"] - h["c_offset"]

    def radius(self, xi: float) -> float:
        """Hull radius [m] at ``xi`` [m] aft of the nose tip (Myring nose, cylinder, cubic tail)."""
        h = self.hull
        d, a, n = h["d"], h["a"], h["n"]
        l_nose = a - h["a_offset"]
        if xi <= l_nose:
            return 0.5 * d * max(0.0, 1.0 - ((xi - l_nose) / a) ** 2) ** (1.0 / n)
        if xi <= l_nose + h["b"]:
            return 0.5 * d
        s, c, tt = xi - l_nose - h["b"], h["c"], math.tan(h["theta"])
        return 0.5 * d - (1.5 * d / c**2 - tt / c) * s**2 + (d / c**3 - tt / c**2) * s**3

    def stations(self) -> tuple[np.ndarray, float, np.ndarray]:
        """Slice centres (body x) [m], slice width [m], radii [m]."""
        key = (tuple(sorted(self.hull.items())), self.slices)
        if key not in _STATIONS:
            n = self.slices
            width = self.length() / n
            xi = (np.arange(n) + 0.5) * width
            _STATIONS[key] = (self.hull["x_nose"] - xi, width, np.array([self.radius(v) for v in xi]))
        return _STATIONS[key]

    def elevation(self, t: float, north: float, east: float) -> float:
        """Upward surface elevation [m]."""
        a, w, k, b, e = np.asarray(self.waves, dtype=float).reshape(-1, 5).T
        return float(np.sum(a * np.cos(k * (north * np.cos(b) + east * np.sin(b)) - w * t + e)))

    def kinematics(self, t: float, pos_ned: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Orbital velocity and local acceleration (NED) at a point; above depth 0 those at depth 0."""
        a, w, k, b, e = np.asarray(self.waves, dtype=float).reshape(-1, 5).T
        th = k * (pos_ned[0] * np.cos(b) + pos_ned[1] * np.sin(b)) - w * t + e
        z = min(max(float(pos_ned[2]), 0.0), self.depth)
        if math.isinf(self.depth):
            amp = vamp = a * w * np.exp(-k * z)
        else:  # the textbook forms (moderate k h only)
            h = self.depth
            amp = a * w * np.cosh(k * (h - z)) / np.sinh(k * h)
            vamp = a * w * np.sinh(k * (h - z)) / np.sinh(k * h)
        horiz = np.array([np.cos(b), np.sin(b)])
        vel = np.array(
            [
                np.sum(amp * np.cos(th) * horiz[0]),
                np.sum(amp * np.cos(th) * horiz[1]),
                -np.sum(vamp * np.sin(th)),
            ]
        )
        acc = np.array(
            [
                np.sum(amp * w * np.sin(th) * horiz[0]),
                np.sum(amp * w * np.sin(th) * horiz[1]),
                np.sum(vamp * w * np.cos(th)),
            ]
        )
        return vel, acc


def wet_slices(r: np.ndarray, depth: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray]:
    """(wet area [m^2], wet centroid offset along the slice's upward direction [m]) of circles.

    Each circle's centre lies ``depth`` below the waterline; ``s`` is the vertical component of the
    slice plane's upward direction. The dry part is a circular segment of central angle
    ``alpha = 2 acos(h / r)``, ``h = depth / s``: area ``r^2 (alpha - sin alpha) / 2``, centroid
    ``4 r sin^3(alpha / 2) / (3 (alpha - sin alpha))`` from the centre.
    """
    r = np.asarray(r, dtype=float)
    depth = np.asarray(depth, dtype=float)
    full = math.pi * r * r
    if s < 1e-12:
        return np.where(depth > 0, full, 0.0), np.zeros_like(r)
    h = np.clip(depth / s / np.where(r > 0, r, 1.0), -1.0, 1.0)
    alpha = 2.0 * np.arccos(h)
    dry = 0.5 * r * r * (alpha - np.sin(alpha))
    with np.errstate(invalid="ignore", divide="ignore"):
        ybar = np.where(dry > 0, 4.0 * r * np.sin(0.5 * alpha) ** 3 / (3.0 * (alpha - np.sin(alpha))), 0.0)
        wet = full - dry
        off = np.where(wet > 0, -dry * ybar / wet, 0.0)
    return wet, off


def submersion(x: np.ndarray, t: float, sea: Sea) -> dict:
    """How much of the hull is under the local surface, at state ``x`` and time ``t``.

    Returns:
        dict: ``fraction`` f [-], ``shift`` (move of the centre of buoyancy, body frame) [m],
        ``fin_wet``, ``prop_wet`` (wet fraction of the slice at the fin and propeller stations) [-],
        ``top`` (height of the highest slice top above the local surface) [m].
    """
    x = np.asarray(x, dtype=float)
    rot = rotation(*x[3:6])
    up_b = rot.T @ np.array([0.0, 0.0, -1.0])
    s = math.hypot(up_b[1], up_b[2])
    xs, width, rs = sea.stations()
    v0 = float(np.sum(math.pi * rs**2) * width)
    xc0 = float(np.sum(math.pi * rs**2 * xs) * width) / v0
    axis = rot[:, 0]

    def below_surface(xb: np.ndarray) -> np.ndarray:
        p = x[0:3][None, :] + np.asarray(xb)[:, None] * axis[None, :]
        a, w, k, b, e = np.asarray(sea.waves, dtype=float).reshape(-1, 5).T
        th = k[None, :] * (p[:, :1] * np.cos(b)[None, :] + p[:, 1:2] * np.sin(b)[None, :]) - w * t + e
        eta = np.sum(a[None, :] * np.cos(th), axis=1)
        return eta + p[:, 2]

    depth = below_surface(xs)
    wet, off = wet_slices(rs, depth, s)
    vol = float(np.sum(wet) * width)
    # the buoyancy weight along the hull: total V0, centroid at x_b when submerged
    full = math.pi * rs**2
    alpha = v0 / width * (sea.x_b - xc0) / float(np.sum(full * (xs - xc0) ** 2))
    wts = 1.0 + alpha * (xs - xc0)
    bvol = float(np.sum(wet * wts))
    shift = np.zeros(3)
    if bvol > 0:
        shift[0] = float(np.sum(wet * wts * xs)) / bvol - sea.x_b
        if s >= 1e-12:
            shift[1:] = float(np.sum(wet * wts * off)) / bvol * up_b[1:] / s
    stations = np.array([sea.x_fin, sea.x_prop])
    r_st = np.array([sea.radius(min(max(sea.hull["x_nose"] - xb, 0.0), sea.length())) for xb in stations])
    wet_st, _ = wet_slices(r_st, below_surface(stations), s)
    return {
        "fraction": vol / v0,
        "buoyancy_fraction": bvol * width / v0,
        "shift": shift,
        "fin_wet": float(wet_st[0] / (math.pi * r_st[0] ** 2)),
        "prop_wet": float(wet_st[1] / (math.pi * r_st[1] ** 2)),
        "top": float(np.max(-depth + rs * s)),
    }


# --------------------------------------------------------------------------------------------------
# forces and the right-hand side


def _controls(controls: Mapping | None) -> tuple[float, float, float, float, np.ndarray]:
    c = {} if controls is None else controls
    unknown = set(c) - {"delta_s", "delta_r", "thrust", "d_out", "current_ned"}
    if unknown:
        raise KeyError(f"unknown control(s): {sorted(unknown)}")
    cur = np.asarray(c.get("current_ned", (0.0, 0.0, 0.0)), dtype=float)
    if cur.shape != (3,):
        raise ValueError(f"current_ned must hold 3 numbers, got {cur!r}")
    return (
        float(c.get("delta_s", 0.0)),
        float(c.get("delta_r", 0.0)),
        float(c.get("thrust", 0.0)),
        float(c.get("d_out", 0.0)),
        cur,
    )


def _check_options(cross_terms: str, terms: Iterable[str]) -> frozenset:
    if cross_terms not in CROSS_TERM_VARIANTS:
        raise ValueError(f"cross_terms must be one of {CROSS_TERM_VARIANTS}, got {cross_terms!r}")
    terms = frozenset(terms)
    unknown = terms - set(TERMS)
    if unknown:
        raise ValueError(f"unknown term(s) {sorted(unknown)}; known: {TERMS}")
    return terms


def force_parts(
    x: np.ndarray,
    params: Mapping,
    controls: Mapping | None = None,
    *,
    cross_terms: str = "tabled",
    terms: Iterable[str] = TERMS,
    sea: Sea | None = None,
    t: float = 0.0,
) -> dict:
    """Every part of the right-hand side of ``(M_RB + M_A) nu_dot = ...``, by name.

    Args:
        x: state (12,), see the module docstring.
        params: parameter dict (:func:`canonical_params`).
        controls: ``delta_s`` stern plane [rad] (positive: nose-down moment), ``delta_r`` rudder
            [rad], ``thrust`` [N] along body x, ``d_out`` pitch disturbance moment [N m] (body y),
            ``current_ned`` constant current (3,) [m/s] in NED. Missing entries are zero. No
            saturation is applied.
        cross_terms: ``"tabled"`` or ``"exact"`` (see the module docstring).
        terms: the parts of ``tau`` to include (subset of :data:`TERMS`); the others are zero.
        sea: the free surface and waves (None: unbounded calm water); then the mass matrix is
            ``M_RB + f M_A`` (see :func:`mass_matrix_at`).
        t: time [s] (for the waves).

    Returns:
        dict of (6,) body-frame arrays [N, N m]: the parts of :data:`TERMS` (``hydrostatics``,
        ``drag``, ``cross`` (added-mass velocity terms), ``lift`` (combined u-terms), ``fins``,
        ``prop``, ``disturbance``), ``coriolis_rb`` (``-C_RB(nu) nu``), ``current_inertia``
        (``-f M_A [omega x v_c; 0]``), ``waves`` (the wave acceleration's Froude-Krylov and
        added-mass force, zero without waves) and ``total`` (their sum); and ``fraction``, the
        submerged fraction f (a float, 1 without a sea).
    """
    terms = _check_options(cross_terms, terms)
    p = params
    delta_s, delta_r, thrust, d_out, c_ned = _controls(controls)
    x = np.asarray(x, dtype=float)
    phi, theta, psi = x[3:6]
    nu = x[6:12]
    rot = rotation(phi, theta, psi)
    frac, shift, fin_wet, prop_wet = 1.0, np.zeros(3), 1.0, 1.0
    b_frac = 1.0
    a_wave = np.zeros(3)
    if sea is not None:
        sub = submersion(x, t, sea)
        frac, shift, fin_wet, prop_wet = sub["fraction"], sub["shift"], sub["fin_wet"], sub["prop_wet"]
        b_frac = sub["buoyancy_fraction"]
        if len(sea.waves):
            v_wave, a_wave = sea.kinematics(t, x[0:3])
            c_ned = c_ned + v_wave
    v_c = rot.T @ c_ned
    nu_r = nu - np.concatenate([v_c, np.zeros(3)])
    u, v, w, pp, q, r = nu_r
    zero = np.zeros(6)
    parts: dict[str, np.ndarray] = {}

    g_b = rot.T @ np.array([0.0, 0.0, 1.0])
    r_g = np.asarray(p["r_G"], dtype=float)
    r_b = np.asarray(p["r_B"], dtype=float) + shift
    b_sub = b_frac * p["B"]
    parts["hydrostatics"] = np.concatenate(
        [(p["W"] - b_sub) * g_b, np.cross(r_g, p["W"] * g_b) + np.cross(r_b, -b_sub * g_b)]
    )

    parts["drag"] = np.array(
        [
            p["X_uabsu"] * u * abs(u),
            p["Y_vabsv"] * v * abs(v) + p["Y_rabsr"] * r * abs(r),
            p["Z_wabsw"] * w * abs(w) + p["Z_qabsq"] * q * abs(q),
            p["K_pabsp"] * pp * abs(pp),
            p["M_wabsw"] * w * abs(w) + p["M_qabsq"] * q * abs(q),
            p["N_vabsv"] * v * abs(v) + p["N_rabsr"] * r * abs(r),
        ]
    )

    if cross_terms == "tabled":
        parts["cross"] = tabled_cross_force(nu_r, p)
        parts["lift"] = combined_lift_force(nu_r, p)
    else:
        parts["cross"] = added_mass_coriolis_force(nu_r, p)
        am = added_mass_parts_of_combined(p)
        parts["lift"] = combined_lift_force(nu_r, {k: p[k] - am[k] for k in am})

    parts["fins"] = np.array(
        [
            0.0,
            p["Y_uudr"] * u * u * delta_r,
            p["Z_uuds"] * u * u * delta_s,
            0.0,
            p["M_uuds"] * u * u * delta_s,
            p["N_uudr"] * u * u * delta_r,
        ]
    )

    k_prop = p["K_prop"] * thrust / p["X_prop"] if p["X_prop"] != 0.0 else 0.0
    parts["prop"] = np.array([thrust, 0.0, 0.0, k_prop, 0.0, 0.0])
    parts["disturbance"] = np.array([0.0, 0.0, 0.0, 0.0, d_out, 0.0])

    # the water's share of the hull
    for name in ("drag", "cross", "lift"):
        parts[name] = frac * parts[name]
    parts["fins"] = fin_wet * parts["fins"]
    parts["prop"] = prop_wet * parts["prop"]

    for name in TERMS:
        if name not in terms:
            parts[name] = zero.copy()

    parts["coriolis_rb"] = -rigid_body_coriolis_force(nu, p)
    omega = nu[3:]
    m_a = frac * added_mass_matrix(p)
    parts["current_inertia"] = -m_a @ np.concatenate([np.cross(omega, v_c), np.zeros(3)])
    # wave acceleration: Froude-Krylov at the centre of buoyancy and the added-mass force
    waves = zero.copy()
    if sea is not None and len(sea.waves):
        a_b = rot.T @ a_wave
        if "hydrostatics" in terms:
            fk = b_sub / sea.g * a_b
            waves += np.concatenate([fk, np.cross(r_b, fk)])
        waves += m_a @ np.concatenate([a_b, np.zeros(3)])
    parts["waves"] = waves
    parts["total"] = sum((parts[k] for k in (*TERMS, "coriolis_rb", "current_inertia", "waves")), zero.copy())
    parts["fraction"] = frac
    return parts


def mass_matrix_at(x: np.ndarray, params: Mapping, sea: Sea | None = None, t: float = 0.0) -> np.ndarray:
    """``M_RB + f M_A`` at a state (f = 1 without a sea)."""
    frac = 1.0 if sea is None else submersion(x, t, sea)["fraction"]
    return rigid_body_mass_matrix(params) + frac * added_mass_matrix(params)


def nu_dot(
    x: np.ndarray,
    params: Mapping,
    controls: Mapping | None = None,
    *,
    cross_terms: str = "tabled",
    terms: Iterable[str] = TERMS,
) -> np.ndarray:
    """Body acceleration ``[u, v, w, p, q, r]_dot`` [m/s^2, rad/s^2] (arguments as :func:`force_parts`)."""
    f = force_parts(x, params, controls, cross_terms=cross_terms, terms=terms)["total"]
    return np.linalg.solve(mass_matrix(params), f)


def rhs(
    t: float,
    x: np.ndarray,
    params: Mapping,
    controls: Mapping | None = None,
    *,
    cross_terms: str = "tabled",
    terms: Iterable[str] = TERMS,
) -> np.ndarray:
    """State derivative ``dx/dt`` (12,) for ``solve_ivp``; the model is time-invariant.

    Args:
        t: time [s] (unused).
        x: state (12,): NED position [m], ZYX Euler angles [rad], body velocities [m/s, rad/s].
        params: parameter dict (:func:`canonical_params`).
        controls: see :func:`force_parts`.
        cross_terms: ``"tabled"`` or ``"exact"``.
        terms: parts of ``tau`` to include.

    Returns:
        (12,) ``[R nu_1, T nu_2, nu_dot]``.
    """
    x = np.asarray(x, dtype=float)
    phi, theta, psi = x[3:6]
    out = np.empty(12)
    out[0:3] = rotation(phi, theta, psi) @ x[6:9]
    out[3:6] = euler_rate_matrix(phi, theta) @ x[9:12]
    out[6:12] = nu_dot(x, params, controls, cross_terms=cross_terms, terms=terms)
    return out


def simulate(
    x0: np.ndarray,
    t_final: float,
    params: Mapping,
    controls: Mapping | None = None,
    t_eval: np.ndarray | None = None,
    rtol: float = 1e-11,
    atol: float = 1e-12,
    *,
    cross_terms: str = "tabled",
    terms: Iterable[str] = TERMS,
    sea: Sea | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Integrates :func:`rhs` from t = 0 with scipy's DOP853 (controls constant over the run).

    Args:
        x0: initial state (12,).
        t_final: end time [s].
        params: parameter dict, see :func:`force_parts`.
        controls: held constant, see :func:`force_parts`.
        t_eval: output times [s] (default: the solver's steps).
        rtol: relative tolerance of the solver.
        atol: absolute tolerance of the solver.
        cross_terms: ``"tabled"`` or ``"exact"``, see :func:`force_parts`.
        terms: the parts of ``tau`` to include, see :func:`force_parts`.
        sea: free surface and waves (see :func:`force_parts`); None: unbounded calm water.

    Returns:
        ``(t, X)``: times (n,) [s] and states (n, 12).

    Raises:
        RuntimeError: the solver failed.
    """
    terms = _check_options(cross_terms, terms)
    _controls(controls)
    minv = np.linalg.inv(mass_matrix(params))

    m_a = added_mass_matrix(params)
    m_rb = rigid_body_mass_matrix(params)

    def f(t, x):
        phi, theta, psi = x[3:6]
        out = np.empty(12)
        out[0:3] = rotation(phi, theta, psi) @ x[6:9]
        out[3:6] = euler_rate_matrix(phi, theta) @ x[9:12]
        if sea is None:
            out[6:12] = minv @ force_parts(x, params, controls, cross_terms=cross_terms, terms=terms)["total"]
        else:
            parts = force_parts(x, params, controls, cross_terms=cross_terms, terms=terms, sea=sea, t=t)
            m = m_rb + parts["fraction"] * m_a
            out[6:12] = np.linalg.solve(m, parts["total"])
        return out

    sol = solve_ivp(
        f,
        (0.0, float(t_final)),
        np.asarray(x0, dtype=float),
        method="DOP853",
        t_eval=t_eval,
        rtol=rtol,
        atol=atol,
    )
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    return sol.t, sol.y.T


def kinetic_energy(nu: np.ndarray, params: Mapping) -> float:
    """``0.5 nu^T (M_RB + M_A) nu`` [J] (body + entrained water)."""
    nu = np.asarray(nu, dtype=float)
    return 0.5 * float(nu @ mass_matrix(params) @ nu)


def potential_energy(x: np.ndarray, params: Mapping) -> float:
    """Hydrostatic potential ``-W z_CG + B z_CB`` [J] (NED, z down: weight pulls down, buoyancy up)."""
    x = np.asarray(x, dtype=float)
    rot = rotation(*x[3:6])
    z_g = x[2] + (rot @ np.asarray(params["r_G"], dtype=float))[2]
    z_b = x[2] + (rot @ np.asarray(params["r_B"], dtype=float))[2]
    return -params["W"] * z_g + params["B"] * z_b


def trim_state(depth: float = 5.0, u: float = 1.5436) -> np.ndarray:
    """Level, straight state at a depth and surge speed (north-pointing, everything else zero).

    This is the nominal operating point, not an equilibrium of the full model (W != B needs a
    heave velocity or a trim fin angle, and the vehicle is open-loop unstable).

    Args:
        depth: depth of the body origin [m], NED z positive down.
        u: surge speed [m/s] (default sqrt(X_prop / -X_u|u|)).

    Returns:
        (12,) state.
    """
    x = np.zeros(12)
    x[2] = depth
    x[6] = u
    return x
