"""The dm_env environment built from a scenario: the vehicle's limits, the disturbance, the noise."""

import math

import numpy as np
import pytest

from auv_env.core.contracts import Command, InitialState
from auv_env.core.vehicle import load_vehicle_params
from auv_env.envs.dmenv import make_environment
from auv_env.plants.mujoco6dof import Mujoco6DOF
from auv_env.scenario.load import load_scenario
from auv_env.sim import disturbances as dist_lib

LIMITED = "scenarios/paper_case1_6dof_limited.toml"
START = InitialState(position_ned=(0.0, 0.0, 4.0), nu=(1.54, 0.0, 0.0, 0.0, 0.0, 0.0))


def test_without_a_scenario_the_limits_are_the_vehicles():
    vehicle = load_vehicle_params()
    spec = make_environment().action_spec()
    np.testing.assert_array_equal(
        spec.minimum, [-vehicle.fin_limit, -vehicle.fin_limit, vehicle["thrust_min"]]
    )
    np.testing.assert_array_equal(spec.maximum, [vehicle.fin_limit, vehicle.fin_limit, vehicle["thrust_max"]])


def test_a_scenario_sets_limits_timing_and_applies_the_disturbance_every_physics_step():
    sc = load_scenario(LIMITED, ["disturbance.d_out.t_start=0.0", "actuators.fin_limit=0.2", "duration=1.0"])
    env = make_environment(scenario=sc)
    np.testing.assert_array_equal(env.action_spec().maximum, [0.2, 0.2, load_vehicle_params()["thrust_max"]])
    ts = env.reset()
    assert ts.observation["depth"][0] == 4.0
    steps = 0
    while not ts.last():
        ts = env.step([0.0, 0.0, 3.86])
        steps += 1
    assert steps == 100  # 1 s at the controller's 0.01 s
    # the same second on the plant, with the paper's D_out from t = 0 sampled every physics step
    d_out = dist_lib.PitchMoment(dist_lib.PAPER_TERMS, t_start=0.0, t_end=40.0)
    plant = Mujoco6DOF(fin_limit=0.2, timestep=sc.settings["plant"]["timestep"])  # the scenario's 5 ms
    plant.reset(START)
    s = plant.advance_sampled(1.0, Command(0.0, 0.0, 3.86), d_out.at, 0.0)
    np.testing.assert_allclose(ts.observation["attitude"], s.euler, rtol=0, atol=1e-12)
    assert ts.observation["depth"][0] == pytest.approx(s.depth, abs=1e-12)
    # which is far from the undisturbed second
    plant.reset(START)
    assert abs(plant.advance(1.0, Command(0.0, 0.0, 3.86)).euler[1] - s.euler[1]) > 1e-3


def test_noise_is_the_scenarios_and_seeded():
    over = ["duration=0.1", "noise.kind=gaussian", "noise.depth=0.5", "noise.theta=0.01"]
    envs = [make_environment(scenario=load_scenario(LIMITED, over)) for _ in range(2)]
    first = [env.reset().observation for env in envs]
    np.testing.assert_array_equal(first[0]["depth"], first[1]["depth"])  # the scenario's seed
    assert first[0]["depth"][0] != 4.0 and abs(first[0]["depth"][0] - 4.0) < 2.5  # 5 sigma
    assert first[0]["attitude"][1] != 0.0
    np.testing.assert_array_equal(first[0]["body_rates"], [0.0, 0.0, 0.0])  # no noise on p, q, r
    assert envs[1].reset().observation["depth"][0] != first[0]["depth"][0]  # episode 2: another seed


def test_only_the_6dof_plant():
    with pytest.raises(
        ValueError, match=r"plant.kind = 'reduced3': the dm_env environment needs \"mujoco6dof\""
    ):
        make_environment(scenario="scenarios/paper_case1.toml")


def test_the_observation_is_the_sensor_layers_reading():
    # a pressure sensor with a 5 cm bias and a 0.1 s lag: the first sample is the true depth + bias
    # (the lag starts at the first reading), later ones the first-order lag of the MuJoCo pressure
    # sensor's depth, behind the rising vehicle; the ideal IMU and DVL slots read the true state
    over = ["duration=0.2", "sensors.depth.kind=pressure", "sensors.depth.depth_bias=0.05"]
    over.append("sensors.depth.tau=0.1")
    env = make_environment(scenario=load_scenario(LIMITED, over))
    ts = env.reset()
    assert ts.observation["depth"][0] == 4.0 + 0.05
    y, decay = 4.0, math.exp(-0.01 / 0.1)  # the lag state; one control period is 0.01 s
    for _ in range(5):
        ts = env.step([0.1, 0.0, 3.86])
        row = env.physics.state_row()
        assert row[3] < 4.0  # rising
        y = row[3] + decay * (y - row[3])  # y_k = x_k + exp(-h/tau) (y_k-1 - x_k)
        assert ts.observation["depth"][0] == pytest.approx(y + 0.05, abs=1e-12)
        assert ts.observation["depth"][0] > row[3] + 0.05 + 1e-6  # behind the rising vehicle
        np.testing.assert_array_equal(ts.observation["attitude"], row[4:7])
        np.testing.assert_array_equal(ts.observation["body_velocity"], row[7:10])
    # without the lag, every sample is the true depth + bias
    env = make_environment(scenario=load_scenario(LIMITED, [*over[:-1], "sensors.depth.tau=0.0"]))
    env.reset()
    for _ in range(5):
        ts = env.step([0.1, 0.0, 3.86])
        assert ts.observation["depth"][0] == pytest.approx(env.physics.state_row()[3] + 0.05, abs=1e-12)
