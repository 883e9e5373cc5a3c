"""The one place where the paper's frames meet MuJoCo's.

Paper (user-facing) frames: NED world (x north, y east, z down = depth) and SNAME body axes
(x forward, y starboard, z down), ZYX Euler angles (roll phi, pitch theta nose up, yaw psi).

MuJoCo frames in this project: the world is z-up with x north, y west, z up, i.e. NED turned a
half turn about x. The vehicle body frame *is* the SNAME frame (the MJCF is written in SNAME
axes), so body-frame vectors (body velocities, rates, forces, moments) need no conversion. Only
world-frame quantities do: positions, world velocities, orientations and the current.

Quaternions are (w, x, y, z) and rotate body vectors into the world frame.
"""

from __future__ import annotations

import math

import numpy as np

from auv_env.core import libm

#: rotation between NED and the MuJoCo world (its own inverse): a half turn about x
R_NED_MJ = np.diag([1.0, -1.0, -1.0])
#: the same rotation as a quaternion (w, x, y, z)
Q_NED_MJ = np.array([0.0, 1.0, 0.0, 0.0])


def ned_to_mj_vec(v_ned: np.ndarray) -> np.ndarray:
    """A world-frame vector (position, velocity, current) from NED to MuJoCo's world."""
    return R_NED_MJ @ np.asarray(v_ned, dtype=float)


def mj_to_ned_vec(v_mj: np.ndarray) -> np.ndarray:
    """A world-frame vector from MuJoCo's world to NED."""
    return R_NED_MJ @ np.asarray(v_mj, dtype=float)


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b of (w, x, y, z) quaternions."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def quat_mj_to_ned(q_mj: np.ndarray) -> np.ndarray:
    """Body orientation: MuJoCo world quaternion -> NED quaternion (sign chosen with w >= 0)."""
    q = quat_mul(Q_NED_MJ, np.asarray(q_mj, dtype=float))
    return q if q[0] >= 0 else -q


def quat_ned_to_mj(q_ned: np.ndarray) -> np.ndarray:
    """Body orientation: NED quaternion -> MuJoCo world quaternion."""
    return quat_mul(Q_NED_MJ * np.array([1, -1, -1, -1]), np.asarray(q_ned, dtype=float))


def quat_from_euler(phi: float, theta: float, psi: float) -> np.ndarray:
    """ZYX Euler angles [rad] -> quaternion (w, x, y, z), body to NED."""
    cr, sr = np.cos(phi / 2), np.sin(phi / 2)
    cp, sp = np.cos(theta / 2), np.sin(theta / 2)
    cy, sy = np.cos(psi / 2), np.sin(psi / 2)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def euler_from_quat(q: np.ndarray) -> np.ndarray:
    """Quaternion (w, x, y, z), body to NED -> ZYX Euler angles (phi, theta, psi) [rad]."""
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    phi = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    theta = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    psi = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([phi, theta, psi])


def rotation_from_euler(phi: float, theta: float, psi: float) -> np.ndarray:
    """ZYX rotation matrix, body to NED (Fossen's R(Theta))."""
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    return np.array(
        [
            [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
            [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
            [-st, ct * sf, ct * cf],
        ]
    )


def body_velocity(R_mj: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """Free-joint qvel (world linear, body angular) -> SNAME body velocities (u, v, w, p, q, r)."""
    return np.concatenate([R_mj.T @ qvel[:3], qvel[3:6]])


def free_qvel(R_mj: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """SNAME body velocities (u, v, w, p, q, r) -> free-joint qvel (world linear, body angular)."""
    nu = np.asarray(nu, dtype=float)
    return np.concatenate([R_mj @ nu[:3], nu[3:6]])


def body_acceleration(R_mj: np.ndarray, qvel: np.ndarray, qacc: np.ndarray) -> np.ndarray:
    """Free-joint qacc -> time derivative of the body velocities, d/dt (u, v, w, p, q, r).

    The linear part is d/dt (R^T v_world) = R^T a_world - omega x v_body.
    """
    v_b = R_mj.T @ qvel[:3]
    omega = qvel[3:6]
    return np.concatenate([R_mj.T @ qacc[:3] - np.cross(omega, v_b), qacc[3:6]])


def _body_motion(xmat, vx, vy, vz, p, q, r, ax, ay, az):  # noqa: ANN001, ANN202
    """(u, v, w) = R^T v and their derivatives R^T a - omega x v_b, on floats or arrays alike.

    ``xmat``: the rotation matrix's nine entries, row-major (floats, or one array per entry).
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = xmat
    u = r00 * vx + r10 * vy + r20 * vz
    v = r01 * vx + r11 * vy + r21 * vz
    w = r02 * vx + r12 * vy + r22 * vz
    ud = r00 * ax + r10 * ay + r20 * az - (q * w - r * v)
    vd = r01 * ax + r11 * ay + r21 * az - (r * u - p * w)
    wd = r02 * ax + r12 * ay + r22 * az - (p * v - q * u)
    return u, v, w, ud, vd, wd


def euler_zyx(nw, nx, ny, nz, atan2, asin_clipped):  # noqa: ANN001, ANN202
    """ZYX Euler angles (phi, theta, psi) of a unit quaternion, with the given atan2 and clipped asin."""
    phi = atan2(2 * (nw * nx + ny * nz), 1 - 2 * (nx * nx + ny * ny))
    theta = asin_clipped(2 * (nw * ny - nz * nx))
    psi = atan2(2 * (nw * nz + nx * ny), 1 - 2 * (ny * ny + nz * nz))
    return phi, theta, psi


def _asin_clipped(s: float) -> float:
    return math.asin(max(-1.0, min(1.0, s)))


def _asin_clipped_rows(s: np.ndarray) -> np.ndarray:
    """:func:`_asin_clipped` over an array, bit for bit: the clip on the array, the asin by ``math``.

    ``max(-1.0, min(1.0, nan))`` is 1.0 (a comparison with NaN is false), so a NaN maps to 1.0 here
    too; clipping moves no bits otherwise.
    """
    s = np.asarray(s, dtype=float)
    c = np.clip(s, -1.0, 1.0)
    c[np.isnan(s)] = 1.0
    return _libm(math.asin, c)


def state_row(
    time: float, qpos: list[float], qvel: list[float], qacc: list[float], xmat: list[float]
) -> tuple[float, ...]:
    """The vehicle's state in the paper's frames from its free joint, as plain floats.

    Plain floats, not arrays: a plant reads this once per control period, where numpy's per-call
    cost would dominate.

    Args:
        time: simulation time [s].
        qpos: free-joint qpos (MuJoCo world position [m], world quaternion w, x, y, z).
        qvel: free-joint qvel (world linear [m/s], body angular [rad/s]).
        qacc: free-joint qacc (world linear [m/s^2], body angular [rad/s^2]).
        xmat: the body's rotation matrix (body to MuJoCo world), row-major, 9 values.

    Returns:
        (t, x, y, z, phi, theta, psi, u, v, w, p, q, r, u_dot ... r_dot, x_dot, y_dot, z_dot, quaternion
        w, x, y, z): NED position [m], ZYX Euler angles [rad], SNAME body velocities [m/s, rad/s],
        their derivatives, the NED velocity [m/s] and the body-to-NED quaternion (w >= 0).
    """
    # _body_motion, euler_zyx and _asin_clipped written out (the same operations in the same order):
    # this runs once per control period, where Python's call costs count
    x, y, z, qw, qx, qy, qz = qpos[0:7]
    vx, vy, vz, p, q, r = qvel
    ax, ay, az, pd, qd, rd = qacc
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = xmat
    u = r00 * vx + r10 * vy + r20 * vz
    v = r01 * vx + r11 * vy + r21 * vz
    w = r02 * vx + r12 * vy + r22 * vz
    ud = r00 * ax + r10 * ay + r20 * az - (q * w - r * v)
    vd = r01 * ax + r11 * ay + r21 * az - (r * u - p * w)
    wd = r02 * ax + r12 * ay + r22 * az - (p * v - q * u)
    # NED quaternion = (0 1 0 0) * q_mj, see quat_mj_to_ned
    nw, nx, ny, nz = -qx, qw, -qz, qy
    if nw < 0:
        nw, nx, ny, nz = -nw, -nx, -ny, -nz
    atan2 = math.atan2
    phi = atan2(2 * (nw * nx + ny * nz), 1 - 2 * (nx * nx + ny * ny))
    theta = math.asin(max(-1.0, min(1.0, 2 * (nw * ny - nz * nx))))
    psi = atan2(2 * (nw * nz + nx * ny), 1 - 2 * (ny * ny + nz * nz))
    return (
        float(time), x, -y, -z, phi, theta, psi, u, v, w, p, q, r,
        ud, vd, wd, pd, qd, rd, vx, -vy, -vz, nw, nx, ny, nz,
    )  # fmt: skip


#: where each field of a :func:`state_row` (and of each row of :func:`state_rows`) sits
STATE_ROW = {
    "t": 0,
    "position_ned": slice(1, 4),
    "euler": slice(4, 7),
    "nu": slice(7, 13),
    "nu_dot": slice(13, 19),
    "position_dot": slice(19, 22),
    "quat": slice(22, 26),
}


def _libm(fn, *xs: np.ndarray) -> np.ndarray:  # noqa: ANN001
    """``fn`` (a scalar ``math`` function) over 1-D arrays, element by element: the scalar's exact bits."""
    return libm.rows(fn, *xs)


def state_rows(
    time: np.ndarray, qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray, xmat: np.ndarray
) -> np.ndarray:
    """:func:`state_row` for N states at once, bit for bit the same numbers, (N, 26).

    The same arithmetic in the same order, on arrays (numpy's element-wise ``+``, ``-``, ``*``
    round as Python's floats do); the angles go through the scalar ``math`` functions, as
    :func:`state_row` computes them (numpy's ``arctan2`` may differ in the last bit).

    Args:
        time: simulation times [s], (N,).
        qpos: free-joint qpos, (N, >= 7).
        qvel: free-joint qvel, (N, 6).
        qacc: free-joint qacc, (N, 6).
        xmat: the body's rotation matrices, row-major, (N, 9).

    Returns:
        One :func:`state_row` per row, its fields at :data:`STATE_ROW`.
    """
    qpos, qvel = np.asarray(qpos, dtype=float), np.asarray(qvel, dtype=float)
    qacc, xmat = np.asarray(qacc, dtype=float), np.asarray(xmat, dtype=float)
    x, y, z, qw, qx, qy, qz = qpos[:, 0:7].T
    vx, vy, vz, p, q, r = qvel.T
    ax, ay, az, pd, qd, rd = qacc.T
    u, v, w, ud, vd, wd = _body_motion(xmat.T, vx, vy, vz, p, q, r, ax, ay, az)
    flip = -qx < 0  # state_row's ``if nw < 0``: the sign with w >= 0
    nw = np.where(flip, qx, -qx)
    nx = np.where(flip, -qw, qw)
    ny = np.where(flip, qz, -qz)
    nz = np.where(flip, -qy, qy)
    phi, theta, psi = euler_zyx(nw, nx, ny, nz, lambda a, b: _libm(math.atan2, a, b), _asin_clipped_rows)
    cols = (
        np.asarray(time, dtype=float), x, -y, -z, phi, theta, psi, u, v, w, p, q, r,
        ud, vd, wd, pd, qd, rd, vx, -vy, -vz, nw, nx, ny, nz,
    )  # fmt: skip
    out = np.empty((len(qvel), len(cols)))
    for j, c in enumerate(cols):
        out[:, j] = c
    return out
