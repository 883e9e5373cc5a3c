"""Small helpers for tests that drive the raw MuJoCo model."""

from __future__ import annotations

import mujoco
import numpy as np

from auv_env.core import frames
from auv_env.sim import model as model_lib


def vehicle_model(*, integrator="RK4", timestep=0.005, overrides=None, cg=None, edit=None):
    """Compiles the bare vehicle with coefficient overrides; ``cg`` moves the centre of gravity."""
    root = model_lib.compose(scene=False, timestep=timestep, integrator=integrator, overrides=overrides)
    if cg is not None:
        root.find("body", "remus100").inertial.pos = list(cg)
    if edit is not None:
        edit(root)
    m = model_lib.compile_model(root)
    return m, mujoco.MjData(m)


def set_state(m, d, *, pos_ned=(0, 0, 5), euler=(0, 0, 0), nu=(0, 0, 0, 0, 0, 0), ctrl=(0, 0, 0)):
    mujoco.mj_resetData(m, d)
    q_mj = frames.quat_ned_to_mj(frames.quat_from_euler(*euler))
    d.qpos[:3] = frames.ned_to_mj_vec(pos_ned)
    d.qpos[3:7] = q_mj
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, q_mj)
    d.qvel[:6] = frames.free_qvel(R.reshape(3, 3), nu)
    d.ctrl[:3] = ctrl
    mujoco.mj_forward(m, d)


def body_nu(d) -> np.ndarray:
    R = d.xmat[1].reshape(3, 3)
    return frames.body_velocity(R, d.qvel[:6])


def full_M(m, d) -> np.ndarray:
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    return M


def added_mass_body(p) -> np.ndarray:
    """Fossen's body-frame M_A from the model file's coefficients (VehicleParams)."""
    c = p.coef
    Ma = np.zeros((6, 6))
    Ma[0, 0] = -c["X_udot"]
    Ma[1, 1], Ma[1, 5] = -c["Y_vdot"], -c["Y_rdot"]
    Ma[2, 2], Ma[2, 4] = -c["Z_wdot"], -c["Z_qdot"]
    Ma[3, 3] = -c["K_pdot"]
    Ma[4, 2], Ma[4, 4] = -c["M_wdot"], -c["M_qdot"]
    Ma[5, 1], Ma[5, 5] = -c["N_vdot"], -c["N_rdot"]
    return Ma


def rigid_mass_body(p) -> np.ndarray:
    """Fossen's body-frame M_RB about the origin."""
    S = np.array([[0, -p.r_G[2], p.r_G[1]], [p.r_G[2], 0, -p.r_G[0]], [-p.r_G[1], p.r_G[0], 0]])
    M = np.zeros((6, 6))
    M[:3, :3] = p.mass * np.eye(3)
    M[:3, 3:] = -p.mass * S
    M[3:, :3] = p.mass * S
    M[3:, 3:] = np.diag(p.inertia_origin)
    return M
