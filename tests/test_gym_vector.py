"""The vector environment: env i of make_vec(..., "vector_entry_point") is the single env, bit for bit.

Gymnasium 1.4 ships no checker for vector environments (``gymnasium.utils.env_checker`` checks
single ones), so the reference is Gymnasium's own ``SyncVectorEnv`` over N single environments
(tests/test_gym_env.py checks those with ``check_env``): the same seeds and actions must give the
same observations, rewards, flags and infos, with ``data_equivalence(..., exact=True)``, through
autoresets, in every autoreset mode. Gymnasium's vector wrappers (``DictInfoToList``,
``RecordEpisodeStatistics``) read the infos and the autoreset mode as they read SyncVectorEnv's.
"""

import math

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode

import auv_env  # noqa: F401 (registers the environments)
from auv_env.envs.gym_registration import ENV_ID
from auv_env.envs.gym_vector import DepthTrackingVectorEnv

LIMITED = "scenarios/paper_case1_6dof_limited.toml"
REDUCED = "scenarios/paper_case1.toml"
#: 0.2 s episodes (20 steps) with the paper's D_out from t = 0, noise and a Gauss-Markov current
NOISY = [
    "duration=0.2",
    "disturbance.d_out.t_start=0.0",
    "noise.kind=gaussian",
    "noise.depth=0.02",
    "noise.theta=0.002",
    "noise.q=0.001",
    "disturbance.current.kind=gauss_markov",
    "disturbance.current.sigma=[0.05, 0.05, 0.0]",
    "disturbance.current.tau=5.0",
]
#: a depth error above 0.1 m ends an episode early (at a different step in each env)
TIGHT = {"depth_error": 0.1, "after": 0.0}
#: actions in rad and N (the reduced scenario has no fin limit to normalize onto)
PHYSICAL = {"action_scale": "physical"}


def _pair(n, mode, **kw):
    vec = gymnasium.make_vec(
        ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode=mode, **kw
    )
    sync = gymnasium.make_vec(
        ENV_ID, num_envs=n, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode}, **kw
    )
    return vec, sync


def _same(a, b, what):
    assert data_equivalence(a, b, exact=True), f"{what}:\n{a}\n!=\n{b}"


def _without_reasons(infos):
    """The infos with the ``diverged`` reasons' wording dropped (the batch plant words them its way)."""
    out = {k: v for k, v in infos.items() if k not in ("diverged", "_diverged")}
    if "final_info" in out:
        out["final_info"] = _without_reasons(out["final_info"])
    return out


def _compare(vec, sync, steps, seed, nan_at=None, exact_reasons=True):
    """Steps both with the same random actions; every output equal. Returns the episode ends seen."""
    _same(vec.reset(seed=seed), sync.reset(seed=seed), "reset")
    space = vec.single_action_space
    rng = np.random.default_rng(1)
    ends = 0
    mode = vec.metadata["autoreset_mode"]
    for k in range(steps):
        low = np.where(np.isfinite(space.low), space.low, -0.3)
        high = np.where(np.isfinite(space.high), space.high, 0.3)
        a = rng.uniform(low, high, size=(vec.num_envs, *space.shape))
        if nan_at is not None and k == nan_at:
            a[1, 0] = math.nan  # env 1's plant diverges: terminated, autoreset
        out_v, out_s = vec.step(a), sync.step(a)
        for j, name in enumerate(("obs", "reward", "terminated", "truncated")):
            _same(out_v[j], out_s[j], f"step {k} {name}")
        iv, is_ = out_v[4], out_s[4]
        if not exact_reasons:
            for v, s in ((iv, is_), (iv.get("final_info", {}), is_.get("final_info", {}))):
                if "diverged" in s:
                    _same(v["_diverged"], s["_diverged"], f"step {k} diverged mask")
                    assert all("non-finite command" in str(r) for r in v["diverged"][v["_diverged"]])
            iv, is_ = _without_reasons(iv), _without_reasons(is_)
        _same(iv, is_, f"step {k} infos")
        done = out_v[2] | out_v[3]
        ends += int(done.sum())
        if mode == AutoresetMode.DISABLED and done.any():
            _same(vec.reset(options={"reset_mask": done}), sync.reset(options={"reset_mask": done}), "mask")
    return ends


def test_make_vec_builds_the_batch_env_with_the_single_envs_spaces():
    vec = gymnasium.make_vec(ENV_ID, num_envs=4, scenario=LIMITED, channels="depth")
    single = gymnasium.make(ENV_ID, scenario=LIMITED, channels="depth")
    assert isinstance(vec.unwrapped, DepthTrackingVectorEnv) and vec.unwrapped.engine == "batch"
    assert vec.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert vec.single_observation_space == single.observation_space
    assert vec.single_action_space == single.action_space
    assert vec.action_space.shape == (4, 1) and vec.observation_space.shape == (4, 16)
    np.testing.assert_array_equal(vec.action_space.low, np.full((4, 1), -1.0))
    np.testing.assert_array_equal(single.unwrapped.physical_action_space.low, [-0.2374])
    vec.close()


@pytest.mark.parametrize("mode", list(AutoresetMode))
def test_reduced_plant_equals_sync_vector_env_in_every_autoreset_mode(mode):
    vec, sync = _pair(3, mode, scenario=REDUCED, **PHYSICAL, overrides=["duration=0.2"], loss_limits=TIGHT)
    ends = _compare(vec, sync, 45, seed=11, nan_at=5)
    assert ends >= 6  # the NaN action, early losses and truncations at 20 steps
    vec.close()
    sync.close()


@pytest.mark.parametrize(
    "mode, channels", [(AutoresetMode.NEXT_STEP, "all"), (AutoresetMode.SAME_STEP, "depth")]
)
def test_6dof_plant_equals_sync_vector_env_with_noise_disturbances_and_autoresets(mode, channels):
    vec, sync = _pair(3, mode, scenario=LIMITED, overrides=NOISY, loss_limits=TIGHT, channels=channels)
    assert vec.unwrapped.engine == "batch"
    ends = _compare(vec, sync, 45, seed=[4, 9, 4], nan_at=3, exact_reasons=False)
    assert ends >= 4
    vec.close()
    sync.close()


def test_env_i_with_seed_s_is_the_single_env_with_seed_s():
    """Per-env streams: reset(seed=[s0, s1, s2]) flies env i as the single env with reset(seed=s_i)."""
    seeds = [7, 3, 7]
    vec = gymnasium.make_vec(ENV_ID, num_envs=3, scenario=LIMITED, overrides=NOISY)
    single = gymnasium.make(ENV_ID, scenario=LIMITED, overrides=NOISY)
    trim = np.array([0.05, 0.0, 3.86])

    def fly_vec(seed):
        obs = [vec.reset(seed=seed)[0]]
        for _ in range(10):
            obs.append(vec.step(np.tile(trim, (3, 1)))[0])
        return np.array(obs)  # (steps, env, 16)

    got = fly_vec(seeds)
    for i, s in enumerate(seeds):
        one = [single.reset(seed=s)[0]] + [single.step(trim)[0] for _ in range(10)]
        np.testing.assert_array_equal(got[:, i], np.array(one))
    np.testing.assert_array_equal(got[:, 0], got[:, 2])
    assert np.max(np.abs(got[:, 0] - got[:, 1])) > 1e-4  # different noise streams
    np.testing.assert_array_equal(fly_vec(seeds), got)  # reproducible
    # an int seed s gives env i the seed s + i (as SyncVectorEnv)
    assert vec.reset(seed=3)[1]["seed"].tolist() == [3, 4, 5]
    vec.close()


@pytest.mark.parametrize("scenario", ["waves_depth_hold", "surface_float"])
def test_sea_scenarios_on_the_batch_engine_equal_single_envs(scenario):
    # the batch plant reads the sea: surface, waves (waves_depth_hold), floating at the surface
    kw = dict(scenario=f"scenarios/{scenario}.toml", overrides=["duration=0.1"], channels="depth")
    vec, sync = _pair(2, AutoresetMode.NEXT_STEP, **kw)
    assert vec.unwrapped.engine == "batch"
    assert _compare(vec, sync, 12, seed=0) == 2


def test_gymnasium_vector_wrappers_read_the_infos_and_episodes():
    vec = gymnasium.make_vec(ENV_ID, num_envs=2, scenario=REDUCED, **PHYSICAL, overrides=["duration=0.05"])
    single = gymnasium.make(ENV_ID, scenario=REDUCED, **PHYSICAL, overrides=["duration=0.05"])
    stats = gymnasium.wrappers.vector.RecordEpisodeStatistics(vec)
    lists = gymnasium.wrappers.vector.DictInfoToList(stats)
    _, infos = lists.reset(seed=[5, 5])
    assert infos == [{"t": 0.0, "seed": 5}] * 2
    single.reset(seed=5)
    trim = np.array([0.0, 0.0, 3.86])
    total = 0.0
    for _ in range(5):
        _, _, _, _, infos = lists.step(np.tile(trim, (2, 1)))
        _, r, _, truncated, one = single.step(trim)
        total += r
        for info in infos:
            assert info["reward_parts"] == one["reward_parts"] and info["t"] == one["t"]
    assert truncated
    assert [i["episode"]["r"] for i in infos] == [total, total]
    assert [i["episode"]["l"] for i in infos] == [5, 5]


def test_frames_one_per_env():
    vec = gymnasium.make_vec(
        ENV_ID, num_envs=2, scenario=LIMITED, render_mode="rgb_array", render_size=(64, 48)
    )
    vec.reset(seed=0)
    frames = vec.render()
    assert len(frames) == 2 and all(f.shape == (48, 64, 3) and f.dtype == np.uint8 for f in frames)
    assert frames[0].std() > 5
    vec.close()


def test_bad_options_and_calls_are_named():
    with pytest.raises(ValueError, match=r"num_envs = 0: must be an integer >= 1"):
        DepthTrackingVectorEnv(0, scenario=REDUCED, **PHYSICAL)
    with pytest.raises(ValueError, match=r"engine = 'gpu': must be one of \('auto', 'batch', 'loop'\)"):
        DepthTrackingVectorEnv(2, scenario=REDUCED, **PHYSICAL, engine="gpu")
    with pytest.raises(ValueError, match=r"autoreset_mode = 'Sometimes': must be one of"):
        DepthTrackingVectorEnv(2, scenario=REDUCED, **PHYSICAL, autoreset_mode="Sometimes")
    with pytest.raises(ValueError, match=r"channels = 'fins': must be one of"):
        DepthTrackingVectorEnv(2, scenario=REDUCED, **PHYSICAL, channels="fins")
    vec = DepthTrackingVectorEnv(
        2, scenario=REDUCED, **PHYSICAL, overrides=["duration=0.01"], autoreset_mode=AutoresetMode.DISABLED
    )
    with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\)"):
        vec.step(np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"seed: a list of 3 seeds for num_envs = 2"):
        vec.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match=r"reset_mask'\] must be a bool numpy array of shape \(2,\)"):
        vec.reset(options={"reset_mask": [True, False]})
    vec.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions of shape \(3,\): the vector env takes \(2, 3\)"):
        vec.step(np.zeros(3))
    vec.step(np.zeros((2, 3)))  # one step: both truncated
    with pytest.raises(RuntimeError, match=r"autoreset_mode DISABLED: envs \[0, 1\] ended; reset them"):
        vec.step(np.zeros((2, 3)))


#: the reduced plant measured by a pressure sensor (lag, 20 Hz), an IMU and a DVL (noise, bias), then [noise]
REDUCED_SENSORS = [
    "duration=0.2",
    "sensors.depth.kind=pressure",
    "sensors.depth.depth_noise=0.01",
    "sensors.depth.tau=0.05",
    "sensors.depth.sample_rate=20.0",
    "sensors.attitude.kind=imu",
    "sensors.attitude.attitude_bias=[0.0, 0.01, 0.0]",
    "sensors.attitude.rate_noise=[0.001, 0.002, 0.001]",
    "sensors.velocity.kind=dvl",
    "sensors.velocity.noise=[0.01, 0.0, 0.0]",
    "sensors.velocity.sample_rate=30.0",
    "noise.kind=gaussian",
    "noise.depth=0.01",
]


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_non_ideal_sensors_on_the_batch_engine_equal_sync_vector_env(mode):
    # sensors_realistic: pressure sensor, IMU, DVL with bias, lag and sample rates, read from MuJoCo's
    # sensors (auv_env.sim.sensors_batch); episodes end early (TIGHT) and env 1 diverges: autoresets
    over = ["duration=0.3", "noise.kind=gaussian", "noise.depth=0.01", "noise.q=0.001"]
    kw = dict(
        scenario="scenarios/sensors_realistic.toml", overrides=over, channels="depth", loss_limits=TIGHT
    )
    vec, sync = _pair(3, mode, **kw)
    assert vec.unwrapped.engine == "batch"
    assert _compare(vec, sync, 40, seed=[5, 6, 5], nan_at=3, exact_reasons=False) >= 3
    vec.close()
    sync.close()
    assert DepthTrackingVectorEnv(2, engine="batch", **kw).engine == "batch"


def test_non_ideal_sensors_on_the_reduced_plant_equal_sync_vector_env():
    vec, sync = _pair(3, AutoresetMode.NEXT_STEP, scenario=REDUCED, **PHYSICAL, overrides=REDUCED_SENSORS)
    assert vec.unwrapped.engine == "batch"
    assert _compare(vec, sync, 45, seed=2, nan_at=5) >= 4
    # the measured depth is not the true one (noise, lag): the sensors were stepped
    from auv_env.task import depth_task

    vec.reset(seed=2)
    obs, _, _, _, info = vec.step(np.zeros((3, *vec.single_action_space.shape)))
    measured_error = obs[:, 0] - obs[:, len(depth_task.MEASURED)]
    assert np.all(np.abs(measured_error - info["depth_error"]) > 1e-6)
    vec.close()
    sync.close()


def test_a_sensor_that_reads_its_own_way_takes_the_single_envs():
    from auv_env.envs.gym_vector import sensors_reason
    from auv_env.sim import sensors

    class Quantized(sensors.PressureSensor):
        def read(self, meas, mujoco):
            return np.round(super().read(meas, mujoco), 2)

    reason = sensors_reason(sensors.Sensing({"depth": Quantized(), "velocity": sensors.Dvl()}))
    assert reason == (
        "sensors.depth.kind = 'pressure' reads the truth its own way (a read() the batch engine cannot "
        "vectorize)"
    )
    assert sensors_reason(sensors.Sensing({"depth": sensors.PressureSensor(tau=1.0)})) is None
