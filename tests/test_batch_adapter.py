"""The batch plant's layout comes from the physics adapter, and its state read is frames.state_row's.

:func:`auv_env.core.frames.state_rows` (the vectorized conversion :class:`MujocoBatch` reads with) must
give :func:`auv_env.core.frames.state_row`'s numbers bit for bit, on any state: random free-joint
states and rotation matrices, both quaternion hemispheres, signed zeros, the pitch clamp at
+-90 deg and non-finite values. The adapter's named layout must be the MJCF's and the plugin's.
"""

from __future__ import annotations

import math
import pathlib

import mujoco
import numpy as np
import pytest

from auv_env.core import frames
from auv_env.core.contracts import InitialState
from auv_env.core.vehicle import load_vehicle_params
from auv_env.plants.batched import MujocoBatch
from auv_env.plants.mujoco6dof import Mujoco6DOF
from auv_env.sim import environment, physics, waves

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _random_states(n: int, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    t = rng.uniform(0, 100, n)
    qpos = rng.normal(0, 10, (n, 7))
    qpos[:, 3:7] /= np.linalg.norm(qpos[:, 3:7], axis=1, keepdims=True)
    qpos[: n // 8, 4] = 0.0  # qx = 0: state_row keeps the sign of -0.0
    qpos[n // 8 : n // 4, 4] = -0.0
    qvel, qacc = rng.normal(0, 2, (n, 6)), rng.normal(0, 5, (n, 6))
    xmat = np.empty((n, 9))
    for i in range(n):
        mujoco.mju_quat2Mat(xmat[i], qpos[i, 3:7])
    xmat[-n // 8 :] = rng.normal(0, 1, (n // 8, 9))  # any matrix: the same arithmetic either way
    return t, qpos, qvel, qacc, xmat


def _scalar_rows(t, qpos, qvel, qacc, xmat) -> np.ndarray:  # noqa: ANN001
    return np.array([
        frames.state_row(t[i], qpos[i].tolist(), qvel[i].tolist(), qacc[i].tolist(), xmat[i].tolist())
        for i in range(len(t))
    ])  # fmt: skip


def test_state_rows_equals_state_row_bit_for_bit_on_random_states():
    t, qpos, qvel, qacc, xmat = _random_states(4000, np.random.default_rng(14))
    got = frames.state_rows(t, qpos, qvel, qacc, xmat)
    want = _scalar_rows(t, qpos, qvel, qacc, xmat)
    assert got.shape == want.shape == (4000, 26)
    assert np.array_equal(got.view(np.uint64), want.view(np.uint64))  # every bit, signed zeros too
    # both hemispheres were drawn, and the NED quaternion's w >= 0 in all
    assert (qpos[:, 4] > 0).any() and (qpos[:, 4] < 0).any() and (got[:, 22] >= 0).all()


def test_state_rows_equals_state_row_at_the_pitch_clamp_and_on_non_finite_values():
    # pitch +-90 deg: 2 (w y - z x) rounds past +-1 and is clamped to asin(+-1)
    h = math.sqrt(0.5)
    quats = [(h, 0.0, h, 0.0), (h, 0.0, -h, 0.0), (0.5, 0.5, 0.5, 0.5), (1.0, 0.0, 0.0, 0.0)]
    qpos = np.array([[1.0, 2.0, 3.0, *frames.quat_ned_to_mj(np.array(q))] for q in quats])
    qpos = np.vstack([qpos, [[0.0, 0.0, 0.0, math.nan, 0.0, 1.0, 0.0]], [[math.inf, 0, 0, 1, 0, 0, 0]]])
    n = len(qpos)
    t, qvel, qacc = np.arange(n, dtype=float), np.ones((n, 6)), np.full((n, 6), -2.0)
    xmat = np.tile(np.eye(3).ravel(), (n, 1))
    got = frames.state_rows(t, qpos, qvel, qacc, xmat)
    want = _scalar_rows(t, qpos, qvel, qacc, xmat)
    finite = np.isfinite(want)
    assert np.array_equal(np.isnan(got), np.isnan(want))
    assert np.array_equal(got[finite].view(np.uint64), want[finite].view(np.uint64))
    assert got[0, 5] == math.pi / 2 and got[1, 5] == -math.pi / 2  # the clamp's exact angles


def test_state_row_fields_name_the_columns_plant_state_reads():
    p = Mujoco6DOF(scene=False)
    nu = (1.4, 0.1, 0.05, 0.0, 0.02, 0.0)
    p.reset(InitialState(position_ned=(1.0, 2.0, 3.0), euler=(0.1, -0.2, 0.3), nu=nu))
    row, state = p.row(), p.state
    for name, cols in frames.STATE_ROW.items():
        assert np.array_equal(np.asarray(row[cols]), np.asarray(getattr(state, name)))


def test_the_adapter_names_the_plugin_layout_of_the_model():
    p = Mujoco6DOF(scene=False, overrides={"B": 302.0})
    ph, m, d = p.physics, p.model, p.data
    sensor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, ph.vehicle.parts_sensor)
    # the layout fills the plugin sensor exactly: its MJCF dimension, from its address
    assert physics.SENSOR_SIZE == m.sensor_dim[sensor]
    assert ph.sensor_block == slice(m.sensor_adr[sensor], m.sensor_adr[sensor] + m.sensor_dim[sensor])
    block = d.sensordata[ph.sensor_block]
    for name, view in ph.sensor.items():
        assert np.shares_memory(view, d.sensordata)
        assert np.array_equal(block[physics.sensor_slice(name)], view)
    assert physics.sensor_slice("environment").stop == physics.SENSOR_SIZE
    assert len(block[physics.sensor_slice("environment")]) == len(environment.ENV_FIELDS)
    # userdata: set_disturbance writes the current at current_index and D_out at d_out_index only
    ph.set_disturbance(7.5, (0.1, -0.2, 0.3))
    ud = d.userdata.copy()
    assert ud[ph.current_index].tolist() == [0.1, -0.2, 0.3] and ud[ph.d_out_index] == 7.5
    ud[ph.current_index], ud[ph.d_out_index] = 0.0, 0.0
    assert not ud.any()
    # the vehicle's numbers (the override reached them), no floor, no waves
    assert (ph.weight, ph.buoyancy) == (load_vehicle_params().coef["W"], 302.0)
    assert ph.floor_geom == -1 and not ph.has_waves
    # forward_views of another data of the model read what the plant's own data holds
    mujoco.mj_forward(m, d)  # with the disturbance just set
    other = mujoco.MjData(m)
    mujoco.mj_setState(m, other, _state(m, d), int(mujoco.mjtState.mjSTATE_INTEGRATION))
    mujoco.mj_forward(m, other)
    for a, b in zip(ph.forward_views(other), ph.forward_views(d)):
        assert np.array_equal(a, b)


def _state(m: mujoco.MjModel, d: mujoco.MjData) -> np.ndarray:
    spec = int(mujoco.mjtState.mjSTATE_INTEGRATION)
    out = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, out, spec)
    return out


def test_floor_and_waves_are_read_from_the_model():
    g = load_vehicle_params().coef["g"]
    p = Mujoco6DOF(scene=False, floor_depth=20.0, waves=waves.regular(1.0, 6.0, 0.0, 0.0, g=g))
    ph = p.physics
    assert ph.floor_geom == mujoco.mj_name2id(p.model, mujoco.mjtObj.mjOBJ_GEOM, environment.FLOOR_GEOM) >= 0
    assert ph.has_waves and "waves" in p.hydro_parts()
    batch = MujocoBatch([p, Mujoco6DOF(scene=False)])
    assert batch.has_waves.tolist() == [True, False]


@pytest.mark.parametrize("module", ["auv_env/plants/batched.py", "auv_env/plants/mujoco6dof.py"])
def test_no_raw_plugin_offsets_outside_the_adapter(module):
    text = (ROOT / module).read_text()
    for raw in ("sensordata[", "userdata[", "ENV_OFFSET", "WAVE_FORCE_OFFSET", "USERDATA_", '"hydro_parts"'):
        assert raw not in text, f"{module} indexes the plugin's layout itself ({raw})"


def test_userdata_rows_are_what_set_disturbance_writes():
    p = Mujoco6DOF(scene=False)
    ph = p.physics
    dist = np.random.default_rng(3).normal(0, 5, (4, 3, 4))  # (periods, steps, D_out + current NED)
    rows = ph.userdata_rows(dist)
    assert rows.shape == (4, 3, p.model.nuserdata)
    for k in range(4):
        for j in range(3):
            ph.set_disturbance(dist[k, j, 0], dist[k, j, 1:4])
            assert np.array_equal(p.data.userdata, rows[k, j])
            ph.clear_disturbance()
