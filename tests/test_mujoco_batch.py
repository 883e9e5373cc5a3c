"""MujocoBatch on its own: N runs stepped by MuJoCo's rollout equal N one-run plants, bit for bit.

The public API the Gymnasium vector environment builds on (reset, advance, BatchState), on a
thread pool, with runs of different models (calm water and waves) and per-step disturbances.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_env.core.contracts import InitialState
from auv_env.core.vehicle import load_vehicle_params
from auv_env.plants.batched import MujocoBatch, env_signals, physics_model
from auv_env.plants.mujoco6dof import Mujoco6DOF
from auv_env.sim import environment, waves

G = load_vehicle_params().coef["g"]
#: the physics step these tests were written for (two steps per 10 ms period)
DT = 0.005


def _plants():
    calm = Mujoco6DOF(scene=False, timestep=DT)
    sea = Mujoco6DOF(scene=False, timestep=DT, waves=waves.regular(1.5, 5.0, 0.0, 0.0, g=G))
    singles = [Mujoco6DOF(scene=False, timestep=DT), Mujoco6DOF(scene=False, timestep=DT, waves=sea.waves)]
    return [calm, sea, calm], singles


def test_the_batch_equals_one_run_plants_bit_for_bit_on_two_threads():
    plants, (calm1, sea1) = _plants()
    singles = [calm1, sea1, Mujoco6DOF(scene=False, timestep=DT)]
    initials = [
        InitialState(position_ned=(0.0, 0.0, 1.5), nu=(1.5, 0, 0, 0, 0, 0)),
        InitialState(position_ned=(0.0, 0.0, 2.0), euler=(0.05, 0.1, 0.3), nu=(1.4, 0, 0.1, 0, 0, 0)),
        InitialState(position_ned=(5.0, 1.0, 8.0), nu=(1.0, 0.1, 0, 0.01, 0, 0)),
    ]
    batch = MujocoBatch(plants, threads=2)
    state = batch.reset(initials)
    for p, init in zip(singles, initials):
        p.reset(init)
    rng = np.random.default_rng(1)
    steps = 2
    for k in range(40):
        cmd = rng.uniform(-0.2, 0.2, (3, 3)) + np.array([0.0, 0.0, 9.0])
        dist = rng.normal(0.0, 1.0, (3, steps, 4)) * np.array([5.0, 0.1, 0.1, 0.01])
        for i, p in enumerate(singles):
            ud = np.zeros((steps, p.data.userdata.shape[0]))
            ud[:, 0:3], ud[:, 7] = dist[i, :, 1:4], dist[i, :, 0]
            p.advance_table(tuple(cmd[i]), ud)
        state = batch.advance(0.01, cmd, dist)
        for i, p in enumerate(singles):
            row = p.row()
            assert state.t[i] == row[0]
            assert np.array_equal(state.position_ned[i], row[1:4])
            assert np.array_equal(state.euler[i], row[4:7])
            assert np.array_equal(state.nu[i], row[7:13])
            assert np.array_equal(state.nu_dot[i], row[13:19])
            assert np.array_equal(state.quat[i], row[22:26])
            assert np.array_equal(state.applied[i], p.applied_view())
            parts = p.hydro_parts_vector()
            assert np.array_equal(state.hydro[i], parts[:48])
            assert np.array_equal(state.wave_force[i], p.wave_force())
            assert list(state.env[i]) == list(p.environment().values())
    assert not batch.diverged.any()
    assert list(batch.has_waves) == [False, True, False]
    assert state.env[1, 6:9].any() and not state.env[0, 6:9].any()  # orbital velocity only under waves
    batch.close()


def test_advancing_some_runs_leaves_the_others_and_a_bad_command_fails_its_run_only():
    plants, _ = _plants()
    batch = MujocoBatch(plants)
    batch.reset([InitialState()] * 3)
    before = batch.state.position_ned.copy()
    cmd = np.array([[0.0, 0.0, 9.0], [math.nan, 0.0, 9.0]])
    state = batch.advance(0.01, cmd, None, idx=np.array([0, 1]))
    assert list(batch.diverged) == [False, True, False]
    assert batch.errors[1] == "non-finite command at t = 0 s"
    assert np.array_equal(state.position_ned[1:], before[1:])  # run 1 failed, run 2 not advanced
    assert state.t.tolist() == [0.01, 0.0, 0.0]
    batch.close()


def test_env_signals_is_environment_signals_row_by_row():
    rng = np.random.default_rng(3)
    raw = rng.uniform(-1, 1, (200, len(environment.ENV_FIELDS)))
    raw[:, 0] = rng.integers(0, 2, 200)  # surface on / off
    raw[:, 1] = rng.uniform(0, 1, 200)  # fraction
    raw[::7, 1] = 1.0
    w = rng.choice([299.0, 301.0], 200)
    b = np.full(200, 306.0)
    floor = rng.integers(0, 2, 200).astype(bool)
    got = env_signals(raw, w, b, floor)
    for i in range(200):
        want = environment.signals(raw[i], weight=w[i], buoyancy=b[i], floor_contact=bool(floor[i]))
        assert tuple(got[i]) == want


def test_the_stepping_model_folds_the_visual_bodies_and_keeps_the_state_layout():
    import mujoco

    p = Mujoco6DOF(scene=False, timestep=DT)
    m = physics_model(p)
    full = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
    assert m.nbody == 2 and p.model.nbody == 7  # world and hull; the fins and propeller folded in
    assert mujoco.mj_stateSize(m, full) == mujoco.mj_stateSize(p.model, full)
    assert list(m.sensor_type) == [mujoco.mjtSensor.mjSENS_PLUGIN]  # the plugin's only (issue 15)
    # the actuators transmit to the free joint (no site Jacobian per stage); with the free surface
    # the plugin is told the sites of the fins' and propeller's wet fraction by name
    assert list(m.actuator_trntype) == [mujoco.mjtTrn.mjTRN_JOINT] * 3
    deep = physics_model(Mujoco6DOF(scene=False, timestep=DT, surface=False))
    assert list(deep.actuator_trntype) == [mujoco.mjtTrn.mjTRN_JOINT] * 3


def test_a_batch_refuses_mixed_timesteps():
    with pytest.raises(ValueError, match="share one timestep"):
        MujocoBatch([Mujoco6DOF(scene=False, timestep=DT), Mujoco6DOF(scene=False, timestep=2 * DT)])
