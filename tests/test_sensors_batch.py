"""The sensor layer in a batch (auv_env/sim/sensors_batch.py) reads what the one-run path reads, bit for bit.

:class:`~auv_env.sim.sensors_batch.BatchSensors` against N :class:`~auv_env.sim.sensors.Sensing` fed the same
true values; the batch engine against the one-run path on ``sensors_realistic`` (several seeds in
one batch) and on scenarios with each sensor option alone (noise, bias, lag, rate), ideal and
non-ideal runs mixed in one batch, on the 6-DOF plant (MuJoCo's own sensors: a rollout's runs and a
run on its own data, a floor's contacts) and on the reduced plant (the true state). The vector
environment's side is in tests/test_gym_vector.py.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest
from test_engine import _check_identical

from auv_env.core.contracts import Command, Disturbance, InitialState, Measurement
from auv_env.plants.batched import MujocoBatch
from auv_env.plants.mujoco6dof import Mujoco6DOF
from auv_env.scenario import expand, loads_scenario
from auv_env.sim import sensors, sensors_batch
from tests.scenario_texts import REDUCED3_SINE_TRACKING

ROOT = pathlib.Path(__file__).resolve().parents[1]
REALISTIC = (ROOT / "scenarios" / "sensors_realistic.toml").read_text()
IDEAL = "".join(f'[sensors.{s}]\nkind = "ideal"\n' for s in sensors.SLOTS)
#: each sensor option alone, on every slot (and the three sensors of sensors_realistic together)
OPTIONS = {
    "noise": {
        "depth": "depth_noise = 0.02\ndepth_rate_noise = 0.01",
        "attitude": "attitude_noise = [0.002, 0.002, 0.005]\nrate_noise = [0.002, 0.0, 0.002]",
        "velocity": "noise = [0.01, 0.01, 0.0]",
    },
    "bias": {
        "depth": "depth_bias = 0.05",
        "attitude": "attitude_bias = [0.0, 0.005, 0.0]\nrate_bias = [0.0, 0.001, 0.0]",
        "velocity": "bias = [0.005, 0.0, 0.0]",
    },
    "lag": {"depth": "tau = 0.1", "attitude": "tau = 0.03", "velocity": "tau = 0.2"},
    "rate": {
        "depth": "sample_rate = 10.0",
        "attitude": "sample_rate = 30.0",
        "velocity": "sample_rate = 7.0",
    },
}
KINDS = {"depth": "pressure", "attitude": "imu", "velocity": "dvl"}


def _with_sensors(base: str, option: str) -> str:
    tables = "".join(f'[sensors.{s}]\nkind = "{KINDS[s]}"\n{OPTIONS[option][s]}\n' for s in sensors.SLOTS)
    return base + tables


def _specs(texts, seeds=(1,)):
    grid = '[sweep.grid]\n"seed" = [' + ", ".join(str(s) for s in seeds) + "]\n"
    return [spec for t in texts for spec in expand(loads_scenario(t + grid))]


def _no_sensors(text: str) -> str:
    """sensors_realistic's text without its [sensors] tables."""
    return text[: text.index("[sensors.depth]")]


# ------------------------------------------------------------------------------------------
# the layer itself


def _bits(a):
    return np.asarray(a, dtype=float).view(np.int64)


def test_batch_sensors_equal_one_sensing_per_run_with_resets_and_subsets():
    """Mixed slots, ideal runs, inexact clocks (t += h), subsets of rows and mid-run resets."""
    runs = [
        {"depth": sensors.PressureSensor(depth_noise=0.02, depth_bias=0.05, tau=0.1, sample_rate=10.0),
         "attitude": sensors.Imu(attitude_noise=(0.01, 0.01, 0.02), tau=0.3, sample_rate=7.0),
         "velocity": sensors.Dvl(noise=(0.01, 0.0, 0.0), sample_rate=3.0)},
        {},
        {"attitude": sensors.Imu(attitude_bias=(0.0, 0.005, 0.0), rate_noise=(0.002,) * 3, tau=0.05)},
        {"depth": sensors.PressureSensor(tau=0.2)},
        {"velocity": sensors.Dvl(bias=(0.005, 0.0, 0.0), tau=1.0, sample_rate=50.0)},
        {"depth": sensors.PressureSensor(depth_noise=0.1), "attitude": sensors.Imu(tau=2.0)},
    ]  # fmt: skip
    n = len(runs)
    seeds = [3, 4, 5, 6, 7, 3]
    batch = sensors_batch.BatchSensors(runs)
    batch.reset(None, seeds)
    ones = [sensors.Sensing(r) for r in runs]
    for one, s in zip(ones, seeds):
        one.reset(None, s)
    rng = np.random.default_rng(0)
    t = np.zeros(n)
    changed = 0
    for k in range(400):
        truth = rng.standard_normal((n, 11))
        truth[:, 2:5] = rng.uniform(-math.pi, math.pi, (n, 3))  # angles near +-pi: the wrapped lag
        rows = np.arange(n) if k % 3 else np.array([0, 2, 5])
        if k == 150:  # runs 1 and 4 restart with new seeds
            batch.reset(np.array([1, 4]), [11, 12])
            ones[1].reset(None, 11)
            ones[4].reset(None, 12)
            t[[1, 4]] = 0.0
        got = batch.measure(t[rows], truth[rows], rows)
        for r, i in enumerate(rows.tolist()):
            want = ones[i].measure(None, Measurement(float(t[i]), *truth[i])).as_tuple()[1:]
            np.testing.assert_array_equal(_bits(got[r]), _bits(want), err_msg=f"step {k} run {i}")
            changed += int(not np.array_equal(got[r], truth[i]))
        t[rows] += 0.01
    assert changed > 0.7 * 400 * 5  # every non-ideal run reads something else than the truth


def test_truth_rows_is_mujoco_truth_bit_for_bit_and_the_batch_reads_mujocos_sensors():
    plant = Mujoco6DOF(scene=False)
    init = InitialState(position_ned=(3, -2, 7), euler=(0.1, -0.2, 2.9), nu=(1.5, 0.1, -0.05, 0.2, 0.3, -0.4))
    plant.reset(init)
    batch = MujocoBatch([plant, plant])
    batch.reset([InitialState(), init])
    raw, want = [], []
    for k in range(60):
        s = plant.advance(0.05, Command(0.2, -0.2, 3.86), Disturbance(d_out=5.0))
        got = sensors.mujoco_sensors(plant)
        raw.append(np.concatenate([got[name] for name in sensors_batch.MUJOCO_SENSORS]))
        want.append(list(sensors.mujoco_truth(plant).values()))
        if k == 0:  # the state agrees with the sensors to rounding (the sites sit at the origin)
            truth = Measurement.from_state(s).as_tuple()[1:]
            np.testing.assert_allclose(want[0], truth, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(_bits(sensors.truth_rows(np.array(raw))), _bits(want))
    # the batch's reading of MuJoCo's sensors is the one-run plant's data after its mj_forward
    one = Mujoco6DOF(scene=False)
    one.reset(init)
    for _ in range(5):
        batch.advance(0.05, np.array([[0.0, 0.0, 3.86], [0.2, -0.2, 3.86]]))
        one.advance(0.05, Command(0.2, -0.2, 3.86))
        got = sensors.mujoco_sensors(one)
        expect = np.concatenate([got[name] for name in sensors_batch.MUJOCO_SENSORS])
        has, reader = sensors_batch.for_plants(batch)
        assert has.tolist() == [True, True]
        np.testing.assert_array_equal(_bits(reader(np.array([1]))[0]), _bits(expect))

    # read_sensors hands each run's data to the reader (here: the vehicle's MuJoCo height)
    def height(m, d):
        return d.sensordata[sensors.sensor_span(m, "pressure_pos")][2:]

    z = batch.read_sensors(np.array([0, 1]), height)[:, 0]
    np.testing.assert_array_equal(-z, batch.state.position_ned[:, 2])
    batch.close()


def test_bad_sensors_are_refused_by_name():
    with pytest.raises(ValueError, match=r"sensor 'dvl' \(slot 'velocity'\) cannot fill slot 'depth'"):
        sensors_batch.BatchSensors([{"depth": sensors.Dvl()}])

    class Quantized(sensors.PressureSensor):
        def read(self, meas, mujoco):
            return np.round(super().read(meas, mujoco), 2)

    assert not sensors_batch.batchable({"depth": Quantized()})
    with pytest.raises(ValueError, match=r"overrides read\(\) cannot be batched"):
        sensors_batch.BatchSensors([{}, {"depth": Quantized()}])
    with pytest.raises(ValueError, match=r"reset needs one seed per row: 2 rows, 1 seeds"):
        sensors_batch.BatchSensors([{}, {"depth": sensors.PressureSensor()}]).reset(None, [1])


# ------------------------------------------------------------------------------------------
# the batch engine against the one-run path


def test_sensors_realistic_is_batched_bit_identical_several_seeds_in_one_batch():
    text = REALISTIC.replace("duration = 100.0", "duration = 1.5")
    specs = _specs([text], seeds=(1, 2, 3))
    stats = {}
    got = _check_identical(specs, stats=stats)
    assert stats["batched_runs"] == len(specs)
    theta = [got[s.run_id][1]["delta_s_cmd"] for s in specs]
    assert not np.array_equal(theta[0], theta[1])  # own draws per run


@pytest.mark.parametrize("plant", ["mujoco6dof", "reduced3"])
def test_each_sensor_option_in_one_batch_with_ideal_runs_is_bit_identical(plant):
    if plant == "mujoco6dof":
        base = _no_sensors(REALISTIC).replace("duration = 100.0", "duration = 0.6")
        base = base.replace("t_start = 20.0", "t_start = 0.3")  # D_out during the run
        base += '[noise]\nkind = "gaussian"\ndepth = 0.01\n'
    else:
        base = 'name = "sb"\nduration = 1.0\n' + REDUCED3_SINE_TRACKING
        base += '\n[controller.depth]\nname = "atsmc_ndo"\n'
        base += '[disturbance.d_out]\nkind = "paper"\nt_start = 0.3\n'
        base += '[noise]\nkind = "gaussian"\ndepth = 0.01\nq = 0.002\n'
    # ideal, then noise (two seeds: own draws), bias, lag, rate: one batch
    specs = _specs([base + IDEAL]) + _specs([_with_sensors(base, "noise")], seeds=(1, 2))
    specs += _specs([_with_sensors(base, option) for option in ("bias", "lag", "rate")])
    stats = {}
    got = _check_identical(specs, stats=stats)
    assert stats["batched_runs"] == len(specs)
    assert all(s["status"] == "ok" for s, _ in got.values())
    # every option changes what the controller does (against the ideal run of the same seed)
    cmd = [got[s.run_id][1]["delta_s_cmd"] for s in specs]
    for j in range(1, len(specs)):
        assert not np.array_equal(cmd[j], cmd[0]), specs[j].settings["sensors"]
    assert not np.array_equal(cmd[1], cmd[2])  # the two seeds of the noisy sensors


def test_sensors_on_a_run_with_contacts_read_its_own_data_bit_identical():
    # a heavy vehicle sinking onto a floor at 2.05 m: MuJoCo's contacts, each run on its own MjData
    text = (ROOT / "scenarios" / "surface_float.toml").read_text()
    text = text.replace("duration = 150.0", "duration = 1.5")
    text = text.replace("[plant]\n", "[plant]\noverrides = { B = 280.0 }\n")
    text = text.replace("allow_surfacing", "floor_depth = 2.05\nallow_surfacing")
    specs = _specs([_with_sensors(text, "noise"), _with_sensors(text, "lag")], seeds=(4,))
    stats = {}
    got = _check_identical(specs, stats=stats)
    assert stats["batched_runs"] == len(specs)
    assert all(got[s.run_id][0]["metrics"]["env.floor_contact_time"] > 0 for s in specs)


def test_a_sensor_that_reads_its_own_way_takes_the_one_run_path(monkeypatch):
    from auv_env.runs import engine
    from auv_env.scenario import build

    class Quantized(sensors.PressureSensor):
        def read(self, meas, mujoco):
            return np.round(super().read(meas, mujoco), 1)

    real = build.make_sensors

    def make_sensors(settings):
        return sensors.Sensing({"depth": Quantized()}, real(settings).noise)

    monkeypatch.setattr(build, "make_sensors", make_sensors)
    base = 'name = "q"\nduration = 0.5\n' + REDUCED3_SINE_TRACKING
    specs = _specs([base + '\n[controller.depth]\nname = "atsmc_ndo"\n'], seeds=(1, 2))
    stats, got = {}, {}
    engine.simulate_batch(
        specs, lambda spec, s, c: got.__setitem__(spec.run_id, (s, c)), min_batch=1, stats=stats
    )
    assert stats.get("batched_runs", 0) == 0  # both on the one-run path, with their quantized depth
    assert all(got[s.run_id][0]["status"] == "ok" and len(got[s.run_id][1]["z"]) == 50 for s in specs)
