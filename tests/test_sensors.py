"""The sensor layer (auv_env/sim/sensors.py).

Ideal by default (today's numbers bit for bit), noise and bias statistics, the first-order lag's
step response, sample-and-hold, MuJoCo's sensors against the true state.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_env.core.contracts import Command, Disturbance, InitialState, Measurement
from auv_env.plants.mujoco6dof import Mujoco6DOF
from auv_env.scenario import build, loads_scenario
from auv_env.scenario.sweep import run_id
from auv_env.sim import sensors
from auv_env.sim.disturbances import MeasurementNoise
from tests.scenario_texts import REDUCED3_SINE_TRACKING

BASE = (
    'name = "sensing"\nduration = 4.0\n'
    + REDUCED3_SINE_TRACKING
    + '\n[controller.depth]\nname = "atsmc_ndo"\n[disturbance.d_out]\nkind = "paper"\nt_start = 1.0\n'
    + '[noise]\nkind = "gaussian"\ndepth = 0.01\nq = 0.002\n'
)
ZERO_SENSORS = (
    '[sensors.depth]\nkind = "pressure"\n[sensors.attitude]\nkind = "imu"\n[sensors.velocity]\nkind = "dvl"\n'
)


def _truth(t: float, **values: float) -> Measurement:
    fields = dict.fromkeys(Measurement.FIELDS[1:], 0.0)
    fields.update(values)
    return Measurement(t, *fields.values())


def test_default_sensors_are_ideal_and_keep_run_ids():
    sc = loads_scenario(BASE)
    assert sc.settings["sensors"] == {s: {"kind": "ideal"} for s in ("depth", "attitude", "velocity")}
    objs = build.make_run(sc.settings)
    assert objs.sensors is None and isinstance(objs.noise, MeasurementNoise)
    explicit = loads_scenario(BASE + '[sensors.depth]\nkind = "ideal"\n')
    assert run_id(explicit.settings) == run_id(sc.settings)  # ideal sensors are not hashed
    assert run_id(loads_scenario(BASE + ZERO_SENSORS).settings) != run_id(sc.settings)


def test_zero_setting_sensors_give_the_ideal_run_bit_for_bit():
    """Pressure, IMU and DVL with no noise, bias, lag or rate: the same run, the white noise's draws too."""
    ideal = build.run(loads_scenario(BASE).settings)
    zero = build.run(loads_scenario(BASE + ZERO_SENSORS).settings)
    assert ideal.status == zero.status == "ok"
    for name, col in ideal.columns.items():
        assert np.array_equal(col, zero.columns[name], equal_nan=True), name


def test_zero_setting_sensors_on_the_6dof_plant_read_the_state_to_rounding():
    text = BASE.replace('kind = "reduced3"', 'kind = "mujoco6dof"').replace(
        "duration = 4.0", "duration = 1.0"
    )
    text = text.replace('[noise]\nkind = "gaussian"', '[noise]\nkind = "none"').replace(
        "depth = 0.01\nq = 0.002\n", ""
    )
    ideal = build.run(loads_scenario(text).settings)
    zero = build.run(loads_scenario(text + ZERO_SENSORS).settings)
    for name in ("z", "theta", "q", "delta_s_cmd"):
        np.testing.assert_allclose(zero.columns[name], ideal.columns[name], rtol=0, atol=1e-9, err_msg=name)


def test_mujoco_sensors_agree_with_the_true_state():
    plant = Mujoco6DOF(scene=False)
    plant.reset(
        InitialState(position_ned=(3, -2, 7), euler=(0.1, -0.2, 2.5), nu=(1.5, 0.1, -0.05, 0.02, 0.03, -0.01))
    )
    s = plant.advance(0.5, Command(0.05, -0.03, 3.86), Disturbance(d_out=1.0))
    truth = sensors.mujoco_truth(plant)
    ideal = Measurement.from_state(s)
    for ch in Measurement.FIELDS[1:]:
        assert truth[ch] == pytest.approx(getattr(ideal, ch), abs=1e-12), ch
    # a plant without MuJoCo sensors: the true state
    assert sensors.mujoco_truth(object()) is None


def test_noise_and_bias_statistics():
    """Mean and standard deviation of bias + noise over N samples, within 5 standard errors."""
    n = 10000
    sensor = sensors.PressureSensor(depth_noise=0.1, depth_bias=0.3, depth_rate_noise=0.02)
    st = sensors.SensorState(sensor, np.random.default_rng(11))
    x = np.array([5.0, 0.2])
    y = np.array([st.sample(0.01 * k, x) for k in range(n)])
    assert abs(y[:, 0].mean() - 5.3) < 5 * 0.1 / math.sqrt(n)
    assert abs(y[:, 0].std(ddof=1) - 0.1) < 5 * 0.1 / math.sqrt(2 * n)
    assert abs(y[:, 1].mean() - 0.2) < 5 * 0.02 / math.sqrt(n)
    assert abs(y[:, 1].std(ddof=1) - 0.02) < 5 * 0.02 / math.sqrt(2 * n)
    # in a run the draws are the sensor's own generator's: seed and slot fix them
    sensing = sensors.Sensing({"depth": sensor})
    sensing.reset(None, seed=11)
    rng = np.random.default_rng(np.random.SeedSequence(11, spawn_key=(sensors.SPAWN_KEY, 0)))
    expected = 5.0 + 0.3 + 0.1 * rng.standard_normal(2)[0]
    assert sensing.measure(None, _truth(0.0, depth=5.0)).depth == expected


def test_first_order_lag_step_response():
    """Input 0 at t = 0, then 1: y(t_k) = 1 - exp(-t_k / tau) at every sample time."""
    tau, h = 0.4, 0.05
    st = sensors.SensorState(sensors.PressureSensor(tau=tau), np.random.default_rng(0))
    assert st.sample(0.0, np.array([0.0, 0.0]))[0] == 0.0
    for k in range(1, 60):
        y = st.sample(k * h, np.array([1.0, 0.0]))
        assert y[0] == pytest.approx(1.0 - math.exp(-k * h / tau), abs=1e-12)


def test_the_lag_takes_the_short_way_round_for_angles():
    st = sensors.SensorState(sensors.Imu(tau=1.0), np.random.default_rng(0))
    st.sample(0.0, np.array([0.0, 0.0, math.pi - 0.01, 0.0, 0.0, 0.0]))
    y = st.sample(1.0, np.array([0.0, 0.0, -math.pi + 0.01, 0.0, 0.0, 0.0]))
    # from +pi - 0.01 to -pi + 0.01 is +0.02 the short way: e^-1 of it is left
    assert y[2] == pytest.approx(-math.pi + 0.01 - 0.02 * math.exp(-1.0), abs=1e-12)


def test_sample_and_hold_at_the_rate():
    """A 4 Hz DVL read every 0.05 s: new samples at t = 0, 0.25, 0.5, ..., held in between."""
    sensing = sensors.Sensing({"velocity": sensors.Dvl(sample_rate=4.0)})
    sensing.reset(None, 0)
    times = [0.05 * k for k in range(41)]
    u = [sensing.measure(None, _truth(t, u=1.0 + t)).u for t in times]
    for t, value in zip(times, u):
        last_sample = math.floor(t * 4.0 + 1e-9) / 4.0
        assert value == pytest.approx(1.0 + last_sample, abs=1e-12), t
    assert len(set(u)) == 9  # t = 0, 0.25, ..., 2.0


def test_a_realistic_suite_on_the_6dof_plant_reads_mujoco_and_stays_in_bounds():
    from auv_env.core import paths

    sc = loads_scenario(
        (paths.scenarios_dir() / "sensors_realistic.toml").read_text(), overrides=["duration=2"]
    )
    objs = build.make_run(sc.settings)
    assert sorted(objs.sensors.sensors) == ["attitude", "depth", "velocity"]
    res = objs.run()
    assert res.status == "ok" and np.all(np.isfinite(res.columns["z"]))


def test_sensors_refuse_a_wrong_slot_and_bad_settings():
    with pytest.raises(ValueError, match=r"sensor 'dvl' \(slot 'velocity'\) cannot fill slot 'depth'"):
        sensors.Sensing({"depth": sensors.Dvl()})
    with pytest.raises(ValueError, match=r"Dvl.sample_rate = 0.0: out of range: must be in \(0, inf\] Hz"):
        sensors.Dvl(sample_rate=0.0)


def test_the_batch_engine_gives_the_one_run_result_with_sensors():
    """Non-ideal sensors run in a batch (auv_env.sim.sensors_batch): the one-run result, bit for bit."""
    from auv_env.runs import engine
    from auv_env.scenario import expand

    text = BASE + '[sensors.depth]\nkind = "pressure"\ndepth_noise = 0.01\n[sweep.grid]\n"seed" = [1, 2]\n'
    specs = expand(loads_scenario(text.replace("duration = 4.0", "duration = 1.0")))
    got, stats = {}, {}
    engine.simulate_batch(
        specs, lambda spec, summary, cols: got.__setitem__(spec.run_id, cols), min_batch=1, stats=stats
    )
    assert stats["batched_runs"] == len(specs)
    for spec in specs:
        _, cols = engine.simulate_one(spec)
        assert np.array_equal(cols["delta_s_cmd"], got[spec.run_id]["delta_s_cmd"])
    assert not np.array_equal(got[specs[0].run_id]["delta_s_cmd"], got[specs[1].run_id]["delta_s_cmd"])
