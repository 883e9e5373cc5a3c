"""The batch engine's state read in the paper's frames in C (the plugin library's ``auv_state_rows``).

:meth:`auv_env.plants.batched.MujocoBatch._read` converts the runs' MuJoCo states with it instead of
:func:`auv_env.core.frames.state_rows` (numpy). Checked here bit for bit against ``state_rows`` and
the one-run plant's scalar :func:`auv_env.core.frames.state_row` on random states, every quaternion
sign, gimbal lock (the asin argument at and just past +-1) and signed zeros; a row whose angle
argument is not finite makes the C function refuse the call (the numpy path then decides, as it
does for the one-run plant); and a batch stepped with it equals one that converts in numpy.
"""

from __future__ import annotations

import ctypes
import math

import mujoco
import numpy as np

from auv_env.core import frames
from auv_env.core.contracts import InitialState
from auv_env.core.vehicle import load_vehicle_params
from auv_env.plants import batched
from auv_env.plants.mujoco6dof import Mujoco6DOF
from auv_env.sim import waves

T_COL, Q_COL, V_COL, STRIDE = 0, 1, 8, 16  # a full-physics-like row: time, qpos (7), qvel (6), more


def _bits(a) -> np.ndarray:  # noqa: ANN001
    return np.ascontiguousarray(a, dtype=float).view(np.int64)


def _c(phys: np.ndarray, qacc: np.ndarray, xmat: np.ndarray) -> tuple[int, np.ndarray]:
    fn = batched._state_rows_c()  # noqa: SLF001 (the function under test)
    out = np.full((len(phys), 26), np.nan)
    got = fn(
        len(phys), phys.ctypes.data, STRIDE, T_COL, Q_COL, V_COL, qacc.ctypes.data, xmat.ctypes.data,
        out.ctypes.data,
    )  # fmt: skip
    return got, out


def _states(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random rows: positions, unit quaternions of every sign, velocities, accelerations, rotations."""
    rng = np.random.default_rng(seed)
    phys = rng.normal(0.0, 3.0, (n, STRIDE))
    quat = rng.normal(0.0, 1.0, (n, 4))
    quat /= np.linalg.norm(quat, axis=1)[:, None]
    # gimbal lock: 2 (nw ny - nz nx) at +-1 (nw = -qx, ny = -qz, nz = qy): qx = -qz = 1/sqrt(2)
    h = math.sqrt(0.5)
    quat[:8] = [
        (0.0, h, 0.0, -h), (0.0, -h, 0.0, h), (0.0, h, 0.0, h), (h, 0.0, h, 0.0),
        (0.0, 0.0, 0.0, 1.0), (1.0, -0.0, 0.0, 0.0), (-0.0, -0.0, 1.0, 0.0), (0.5, -0.5, 0.5, -0.5),
    ]  # fmt: skip
    phys[:, Q_COL + 3 : Q_COL + 7] = quat
    phys[:, T_COL] = rng.uniform(0.0, 100.0, n)
    phys[8, V_COL : V_COL + 6] = [0.0, -0.0, 0.0, -0.0, 0.0, -0.0]
    qacc = rng.normal(0.0, 1.0, (n, 6))
    xmat = np.empty((n, 9))
    for i in range(n):
        mujoco.mju_quat2Mat(xmat[i], quat[(i + 3) % n])  # any rotation: the read does not tie them
    return phys, qacc, xmat


def test_the_c_function_is_the_one_taken():
    assert batched._state_rows_c() is not None  # noqa: SLF001 (the plugin library exports it)


def test_the_c_state_read_equals_state_rows_and_state_row_bit_for_bit():
    phys, qacc, xmat = _states(600, 3)
    got, out = _c(phys, qacc, xmat)
    assert got == len(phys)
    want = frames.state_rows(
        phys[:, T_COL], phys[:, Q_COL : Q_COL + 7], phys[:, V_COL : V_COL + 6], qacc, xmat
    )
    assert np.array_equal(_bits(out), _bits(want))
    for i in range(0, len(phys), 7):  # the one-run plant's scalar read, row by row
        row = frames.state_row(
            phys[i, T_COL], phys[i, Q_COL : Q_COL + 7].tolist(), phys[i, V_COL : V_COL + 6].tolist(),
            qacc[i].tolist(), xmat[i].tolist(),
        )  # fmt: skip
        assert np.array_equal(_bits(out[i]), _bits(row)), i
    assert np.all(out[:, 22] >= 0.0)  # w >= 0
    assert abs(out[0, 5]) == math.pi / 2 and abs(out[1, 5]) == math.pi / 2  # theta at gimbal lock


def test_a_quaternion_just_past_gimbal_lock_is_clipped_as_in_python():
    phys, qacc, xmat = _states(16, 4)
    h = math.nextafter(math.sqrt(0.5), 1.0)  # 2 (nw ny - nz nx) rounds to just above 1
    phys[9, Q_COL + 3 : Q_COL + 7] = (0.0, h, 0.0, -h)
    phys[10, Q_COL + 3 : Q_COL + 7] = (0.0, -h, 0.0, h)
    got, out = _c(phys, qacc, xmat)
    assert got == len(phys)
    assert 2 * (h * h + h * h) > 1.0  # the asin argument's size for both rows: past the clip
    want = frames.state_rows(
        phys[:, T_COL], phys[:, Q_COL : Q_COL + 7], phys[:, V_COL : V_COL + 6], qacc, xmat
    )
    assert np.array_equal(_bits(out), _bits(want))
    assert abs(out[9, 5]) == math.pi / 2 and abs(out[10, 5]) == math.pi / 2


def test_a_non_finite_angle_argument_refuses_the_call_and_the_batch_falls_back_to_numpy():
    phys, qacc, xmat = _states(12, 5)
    phys[4, Q_COL + 4] = math.inf
    phys[6, Q_COL + 5] = math.nan
    with np.errstate(invalid="ignore"):
        got, _ = _c(phys, qacc, xmat)
    assert got == -1
    batch = batched.MujocoBatch([Mujoco6DOF(scene=False)])
    full = np.zeros((len(phys), batch._nstate))  # noqa: SLF001
    full[:, batch._t_col] = phys[:, T_COL]  # noqa: SLF001
    full[:, batch._qpos_cols] = phys[:, Q_COL : Q_COL + 7]  # noqa: SLF001
    full[:, batch._qvel_cols] = phys[:, V_COL : V_COL + 6]  # noqa: SLF001
    with np.errstate(invalid="ignore"):  # inf * 0 in the numpy path
        table = batch._state_rows(full, qacc, xmat)  # noqa: SLF001
        want = frames.state_rows(
            phys[:, T_COL], phys[:, Q_COL : Q_COL + 7], phys[:, V_COL : V_COL + 6], qacc, xmat
        )
    assert np.array_equal(_bits(table), _bits(want))
    batch.close()


def test_a_bad_layout_is_refused():
    fn = batched._state_rows_c()  # noqa: SLF001
    buf = np.zeros((2, STRIDE))
    out = np.zeros((2, 26))
    p = buf.ctypes.data
    assert fn(2, p, 10, T_COL, Q_COL, V_COL, p, p, out.ctypes.data) == -1  # qvel past the row
    assert fn(-1, p, STRIDE, T_COL, Q_COL, V_COL, p, p, out.ctypes.data) == -1
    assert isinstance(fn, ctypes._CFuncPtr)  # noqa: SLF001


def test_a_batch_converting_in_c_equals_one_converting_in_numpy():
    g = load_vehicle_params().coef["g"]
    calm, sea = Mujoco6DOF(scene=False), Mujoco6DOF(scene=False, waves=waves.regular(1.0, 5.0, g=g))
    plants = [calm, sea, calm, sea]
    initials = [
        InitialState(position_ned=(0.0, 0.0, 0.3 * i), euler=(0.1, -0.4 * i, 2.9), nu=(1.5, 0, 0.1, 0, 0, 0))
        for i in range(4)
    ]
    in_c, in_numpy = batched.MujocoBatch(plants), batched.MujocoBatch(plants)
    assert in_c._c_rows is not None  # noqa: SLF001
    in_numpy._c_rows = None  # noqa: SLF001
    rng = np.random.default_rng(6)
    for b in (in_c, in_numpy):
        b.reset(initials)
    for _ in range(5):  # all runs, then some (in another order)
        for idx in (np.arange(4), np.array([3, 0, 1])):
            cmd = rng.uniform(-0.2, 0.2, (len(idx), 3)) + (0, 0, 9.0)
            dist = rng.uniform(-1, 1, (len(idx), 1, 4))
            a, b = in_c.advance(0.01, cmd, dist, idx=idx), in_numpy.advance(0.01, cmd, dist, idx=idx)
            for field in ("t", "position_ned", "euler", "quat", "nu", "nu_dot", "position_dot", "env"):
                assert np.array_equal(_bits(getattr(a, field)), _bits(getattr(b, field))), field
    in_c.close()
    in_numpy.close()
