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

import numpy as np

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
    return np.array([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ])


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
    return np.array([
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ])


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
    return np.array([
        [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
        [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
        [-st, ct * sf, ct * cf],
    ])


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
