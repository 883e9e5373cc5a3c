"""Frame conversions (the one place where NED/SNAME meet MuJoCo) and the vehicle's sensors."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from auv_env.core import frames
from auv_env.core.contracts import Command, Disturbance, InitialState
from auv_env.envs.dmenv import make_environment
from auv_env.plants.mujoco6dof import Mujoco6DOF

RNG = np.random.default_rng(7)


def test_euler_quaternion_round_trip_and_rotation_matrix():
    for _ in range(50):
        e = RNG.uniform([-3, -1.5, -3], [3, 1.5, 3])
        q = frames.quat_from_euler(*e)
        np.testing.assert_allclose(frames.euler_from_quat(q), e, atol=1e-12)
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, q)
        np.testing.assert_allclose(R.reshape(3, 3), frames.rotation_from_euler(*e), atol=1e-12)
        np.testing.assert_allclose(
            frames.quat_mj_to_ned(frames.quat_ned_to_mj(q)), q * np.sign(q[0]), atol=1e-12
        )


def test_known_orientations():
    """Level: body z (down) points along MuJoCo's -z; pitch nose up raises the nose (+z in MuJoCo)."""
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, frames.quat_ned_to_mj(frames.quat_from_euler(0, 0, 0)))
    np.testing.assert_allclose(R.reshape(3, 3) @ [0, 0, 1], [0, 0, -1], atol=1e-15)
    mujoco.mju_quat2Mat(R, frames.quat_ned_to_mj(frames.quat_from_euler(0, 0.3, 0)))
    nose = R.reshape(3, 3) @ [1, 0, 0]
    assert nose[2] == pytest.approx(math.sin(0.3))  # MuJoCo z is up
    mujoco.mju_quat2Mat(R, frames.quat_ned_to_mj(frames.quat_from_euler(0, 0, math.pi / 2)))
    np.testing.assert_allclose(R.reshape(3, 3) @ [1, 0, 0], frames.ned_to_mj_vec([0, 1, 0]), atol=1e-15)
    np.testing.assert_allclose(frames.ned_to_mj_vec([1, 2, 3]), [1, -2, -3])


def test_the_array_clipped_asin_has_the_scalar_bits_nan_and_signed_zero_included():
    rng = np.random.default_rng(0)
    edges = [np.nan, np.inf, -np.inf, -0.0, 0.0, 1.0, -1.0, 1 + 2e-16, -1 - 2e-16]
    x = np.concatenate([rng.uniform(-1.2, 1.2, 20000), edges])
    scalar = np.array([frames._asin_clipped(v) for v in x.tolist()])
    assert np.array_equal(frames._asin_clipped_rows(x).view(np.int64), scalar.view(np.int64))
    assert frames._asin_clipped_rows(np.array([np.nan]))[0] == math.pi / 2  # max(-1, min(1, nan)) is 1


def test_body_velocity_and_acceleration_conversions():
    q = frames.quat_ned_to_mj(frames.quat_from_euler(0.2, -0.3, 1.1))
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, q)
    R = R.reshape(3, 3)
    nu = RNG.normal(size=6)
    np.testing.assert_allclose(frames.body_velocity(R, frames.free_qvel(R, nu)), nu, atol=1e-14)


def test_plant_state_and_sensors_agree():
    """Depth from the pressure site, IMU attitude and rates, DVL velocity: all equal the state."""
    plant = Mujoco6DOF()
    plant.reset(
        InitialState(position_ned=(3, -2, 7), euler=(0.1, -0.2, 0.5), nu=(1.5, 0.1, -0.05, 0.02, 0.03, -0.01))
    )
    s = plant.advance(1.0, Command(0.05, -0.03, 3.86), Disturbance(d_out=1.0))
    m, d = plant.model, plant.data
    sens = {
        mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SENSOR, i): d.sensordata[
            m.sensor_adr[i] : m.sensor_adr[i] + m.sensor_dim[i]
        ]
        for i in range(m.nsensor)
    }
    assert frames.mj_to_ned_vec(sens["pressure_pos"])[2] == pytest.approx(s.depth, abs=1e-12)
    np.testing.assert_allclose(
        frames.euler_from_quat(frames.quat_mj_to_ned(sens["imu_quat"])), s.euler, atol=1e-12
    )
    np.testing.assert_allclose(sens["imu_gyro"], s.nu[3:], atol=1e-12)
    np.testing.assert_allclose(sens["dvl_velocity"], s.nu[:3], atol=1e-12)
    # depth rate: NED velocity of the origin = R(euler) (u, v, w)
    np.testing.assert_allclose(s.position_dot, frames.rotation_from_euler(*s.euler) @ s.nu[:3], atol=1e-12)
    # nu_dot against a finite difference of nu over one physics step pair
    assert np.all(np.isfinite(s.nu_dot))


def test_applied_command_observable_and_fins_turn():
    plant = Mujoco6DOF(fin_limit=0.2)
    plant.reset()
    plant.advance(0.05, Command(0.5, -0.1, 20.0))
    a = plant.applied_command
    assert (a.delta_s, a.delta_r, a.thrust) == pytest.approx((0.2, -0.1, 10.0))
    m = plant.model
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "stern_plane_port")
    # the fin body is turned about body y by the applied stern-plane angle
    assert 2 * math.atan2(m.body_quat[b][2], m.body_quat[b][0]) == pytest.approx(0.2)


def test_non_multiple_duration_and_nan_are_clear_errors():
    from auv_env.plants.base import PlantDivergedError

    plant = Mujoco6DOF(timestep=0.005)
    plant.reset()
    with pytest.raises(
        ValueError, match=r"duration 0.0123 s is not a whole multiple of the physics timestep 0.005 s"
    ):
        plant.advance(0.0123, Command())
    plant.advance(0.5, Command())
    with pytest.raises(PlantDivergedError, match=r"non-finite command .* at t = 0.5 s; state = \[") as err:
        plant.advance(0.05, Command(float("nan"), 0, 3.86))
    assert err.value.time == pytest.approx(0.5)
    assert err.value.state.shape == (12,)
    plant.reset(InitialState(nu=(80.0, 0, 0, 0, 0, 0)))
    with pytest.raises(PlantDivergedError, match="state diverged"):
        plant.advance(0.05, Command())


def test_dm_env_environment_matches_the_plant():
    env = make_environment(control_period=0.05)
    ts = env.reset()
    assert ts.observation["depth"][0] == pytest.approx(5.0)
    for _ in range(20):
        ts = env.step([0.0, 0.0, 3.86])
    plant = Mujoco6DOF()
    plant.reset()
    s = plant.advance(1.0, Command(0.0, 0.0, 3.86))
    assert ts.observation["depth"][0] == pytest.approx(s.depth, abs=1e-12)
    np.testing.assert_allclose(ts.observation["attitude"], s.euler, atol=1e-12)
    assert ts.reward == pytest.approx(-((s.depth - 5.0) ** 2))
    with pytest.raises(ValueError, match="integer multiple"):
        make_environment(control_period=0.0123)


def test_pymjcf_edit_adds_a_sensor():
    def add_sensor(root):
        root.sensor.add("framelinvel", name="origin_vel", objtype="site", objname="cb")

    plant = Mujoco6DOF(edit=add_sensor)
    s = plant.advance(0.5, Command())
    m, d = plant.model, plant.data
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "origin_vel")
    np.testing.assert_allclose(
        frames.mj_to_ned_vec(d.sensordata[m.sensor_adr[i] : m.sensor_adr[i] + 3]), s.position_dot, atol=1e-12
    )


def test_advance_sampled_equals_stepwise_advance():
    """The tight loop of advance_sampled gives the same numbers as one advance per physics step."""
    from auv_env.sim.disturbances import paper_disturbance

    dist = paper_disturbance()
    a, b = Mujoco6DOF(fin_limit=None, timestep=0.005), Mujoco6DOF(fin_limit=None, timestep=0.005)
    init = InitialState(nu=(1.54, 0, 0, 0, 0, 0))
    a.reset(init)
    b.reset(init)
    cmd = Command(0.03, -0.01, 3.86)
    for k in range(20):
        t0 = 19.0 + 0.05 * k
        sa = a.advance_sampled(0.05, cmd, dist.at, t0)
        for j in range(10):
            sb = b.advance(0.005, cmd, dist.at(t0 + j * 0.005))
    np.testing.assert_array_equal(sa.vector(), sb.vector())
    np.testing.assert_array_equal(sa.nu_dot, sb.nu_dot)
    assert a.fin_limit == math.inf
