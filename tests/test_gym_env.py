"""auv_testbed/DepthTracking-v0: built from scenario files, checked by Gymnasium, equal to ``auv run``."""

import math
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import auv_env  # noqa: F401 (registers the environment)
from auv_env.envs.gym_env import DEFAULT_SCENARIO
from auv_env.envs.gym_registration import ENV_ID
from auv_env.scenario import build
from auv_env.scenario.errors import ScenarioError
from auv_env.scenario.load import load_scenario
from auv_env.task import depth_task as task
from controllers.policy import linear_depth_feedback, linear_feedback

LIMITED = "scenarios/paper_case1_6dof_limited.toml"
SENSORS = "scenarios/sensors_realistic.toml"
#: actions in rad and N (the policies below output physical commands)
PHYSICAL = {"action_scale": "physical"}
#: 10 s of the limited Case 1 with half the paper's D_out from 2 s, noise and a Gauss-Markov current
NOISY = [
    "duration=10.0",
    "disturbance.d_out.t_start=2.0",
    "disturbance.d_out.scale=0.5",
    "noise.kind=gaussian",
    "noise.depth=0.02",
    "noise.theta=0.002",
    "noise.q=0.001",
    "disturbance.current.kind=gauss_markov",
    "disturbance.current.sigma=[0.05, 0.05, 0.0]",
    "disturbance.current.tau=5.0",
]


def fly(env, policy, seed=None):
    """Runs one episode with ``policy``; (true z per step start, rewards, infos, last flags)."""
    obs, info = env.reset(seed=seed)
    zs, rewards, infos = [], [], []
    while True:
        zs.append(env.unwrapped.plant.state.position_ned[2])
        obs, r, terminated, truncated, info = env.step(policy(obs))
        rewards.append(r)
        infos.append(info)
        if terminated or truncated:
            return np.array(zs), np.array(rewards), infos, (terminated, truncated)


def test_registered_on_import_and_by_module_prefix():
    assert ENV_ID in gymnasium.registry
    env = gymnasium.make("auv_env:" + ENV_ID, scenario=LIMITED)
    assert env.unwrapped.spec.id == ENV_ID
    env.close()


@pytest.mark.parametrize("channels", ["all", "depth"])
def test_gymnasium_env_checker_passes(channels):
    env = gymnasium.make(
        ENV_ID, scenario=LIMITED, channels=channels, render_mode="rgb_array", render_size=(64, 48)
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=channels == "depth")
    assert [str(w.message) for w in caught] == []
    env.close()


def test_made_with_no_arguments_the_checker_gives_no_warning():
    """What a new user tries first: the id alone, Gymnasium's own checker, not one warning."""
    env = gymnasium.make(ENV_ID)
    assert env.unwrapped.settings["name"] == DEFAULT_SCENARIO == "paper_case1_6dof_limited"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []
    vec = gymnasium.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point")
    assert vec.single_action_space == env.action_space
    env.close()
    vec.close()


def test_shipped_scenarios_resolve_by_name_as_auv_run_does():
    by_name = gymnasium.make(ENV_ID, scenario="paper_case1_6dof_limited", overrides=["duration=1.0"])
    by_path = gymnasium.make(ENV_ID, scenario=LIMITED, overrides=["duration=1.0"])
    assert by_name.unwrapped.settings == by_path.unwrapped.settings
    with pytest.raises(
        ScenarioError,
        match=r"paper_case1_6dof_limted: no such scenario file, nor a shipped "
        r"scenario of that name; did you mean paper_case1_6dof_limited",
    ):
        gymnasium.make(ENV_ID, scenario="paper_case1_6dof_limted")


def test_normalized_actions_map_onto_the_actuator_limits():
    """-1 and 1 are the limits, 0 their middle; a normalized run equals the physical run bit for bit."""
    env = gymnasium.make(ENV_ID, scenario=LIMITED, overrides=["duration=0.5"])
    assert env.unwrapped.action_scale == "normalized"
    box = env.unwrapped.physical_action_space
    np.testing.assert_array_equal(box.low, [-0.2374, -0.2374, 0.0])
    np.testing.assert_array_equal(env.unwrapped.physical_action([-1, 0, 1]), [-0.2374, 0.0, 10.0])
    np.testing.assert_array_equal(env.unwrapped.physical_action([1, -1, -1]), [0.2374, -0.2374, 0.0])
    np.testing.assert_array_equal(env.unwrapped.physical_action([0.5, 2.0, 0.0]), [0.1187, 0.2374, 5.0])
    phys = gymnasium.make(ENV_ID, scenario=LIMITED, overrides=["duration=0.5"], **PHYSICAL)
    assert phys.action_space == box
    actions = np.random.default_rng(0).uniform(-1, 1, (50, 3))
    env.reset(seed=1)
    phys.reset(seed=1)
    for a in actions:
        o1, r1, *_, i1 = env.step(a)
        o2, r2, *_, i2 = phys.step(task.to_physical(a, box.low, box.high))
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2
        np.testing.assert_array_equal(i1["applied"], i2["applied"])
    np.testing.assert_allclose(
        task.to_normalized(task.to_physical(actions, box.low, box.high), box.low, box.high),
        actions,
        rtol=0,
        atol=1e-15,
    )
    with pytest.raises(
        ValueError,
        match=r"action_scale = 'normalized': delta_s has no finite limits "
        r"\(-inf, inf\); give the scenario finite actuator limits",
    ):
        gymnasium.make(ENV_ID, scenario="paper_case1")
    with pytest.raises(ValueError, match=r"action_scale = 'newtons': must be one of"):
        gymnasium.make(ENV_ID, action_scale="newtons")


def test_observation_bounds_are_the_euler_ranges_and_the_envelope():
    b = task.OBSERVATION_BOUNDS
    assert b["phi"] == b["psi"] == b["psi_ref"] == (-math.pi, math.pi)
    assert b["theta"] == (-math.pi / 2, math.pi / 2)
    assert np.all(np.isfinite(task.OBSERVATION_LOW)) and np.all(np.isfinite(task.OBSERVATION_HIGH))
    env = gymnasium.make(ENV_ID)
    np.testing.assert_array_equal(env.observation_space.low, task.OBSERVATION_LOW)
    obs = np.zeros(16)
    obs[task.OBSERVATION.index("theta")] = 1.6  # beyond pi/2 (noise at the end of the range)
    obs[task.OBSERVATION.index("psi_ref")] = 3 * math.pi / 2  # a heading reference wound past pi
    obs[task.OBSERVATION.index("u")] = 50.0
    c = dict(zip(task.OBSERVATION, task.clip_observation(obs)))
    assert c["theta"] == math.pi / 2 and c["u"] == task.ENVELOPE_SPEED
    assert c["psi_ref"] == pytest.approx(-math.pi / 2, abs=1e-15)


def test_spaces_come_from_the_scenario_and_the_vehicle_file():
    env = gymnasium.make(ENV_ID, scenario=LIMITED)
    a, o = env.unwrapped.physical_action_space, env.observation_space
    np.testing.assert_array_equal(env.action_space.low, [-1.0, -1.0, -1.0])
    np.testing.assert_array_equal(env.action_space.high, [1.0, 1.0, 1.0])
    # fins +-13.6 deg from [actuators], thrust 0..10 N from models/remus100/remus100.xml
    np.testing.assert_array_equal(a.low, [-0.2374, -0.2374, 0.0])
    np.testing.assert_array_equal(a.high, [0.2374, 0.2374, 10.0])
    assert o.shape == (16,) and o.dtype == np.float64
    obs, info = env.reset()
    m = dict(zip(task.OBSERVATION, obs))
    # the file's initial state and references: z = 4 m, u = 1.54 m/s; z_d = 5 + 1.5 sin(pi t/10)
    assert (m["depth"], m["u"], m["z_ref"], m["u_ref"], m["psi_ref"]) == (4.0, 1.54, 5.0, 1.54, 0.0)
    assert m["z_ref_dot"] == pytest.approx(1.5 * math.pi / 10)
    assert info == {"t": 0.0, "seed": 0}
    depth = gymnasium.make(ENV_ID, scenario=LIMITED, channels="depth", overrides=["actuators.fin_limit=0.1"])
    np.testing.assert_array_equal(depth.unwrapped.physical_action_space.low, [-0.1])
    wide = gymnasium.make(ENV_ID, scenario=LIMITED, overrides=["plant.overrides.thrust_max=20.0"])
    assert wide.unwrapped.physical_action_space.high[2] == 20.0


def test_same_actions_give_the_numbers_of_auv_run_bit_for_bit():
    """The policy controller in a scenario run and the same policy in the env: identical trajectories."""
    settings = load_scenario(LIMITED, [*NOISY, "controller.name=policy"]).settings
    result = build.run(settings)
    assert result.status == "ok"
    env = gymnasium.make(ENV_ID, scenario=LIMITED, overrides=NOISY, control_period=0.01, **PHYSICAL)
    zs, rewards, infos, (terminated, truncated) = fly(env, linear_feedback)
    assert (terminated, truncated) == (False, True)
    assert len(zs) == len(result.t) == 1000
    np.testing.assert_array_equal(zs, result.columns["z"])
    applied = np.array([i["applied"] for i in infos])
    np.testing.assert_array_equal(applied[:, 0], result.columns["delta_s"])
    np.testing.assert_array_equal(applied[:, 2], result.columns["thrust"])
    # the return is minus the integral of the squared depth error (rectangle rule at t_1 .. t_n)
    e = np.array([i["depth_error"] for i in infos])
    np.testing.assert_allclose(
        e[:-1], (result.columns["z"] - result.columns["z_ref"])[1:], rtol=0, atol=1e-12
    )
    assert rewards.sum() == pytest.approx(-0.01 * np.sum(e**2), rel=1e-12)


def test_seeds_reproduce_and_differ():
    env = gymnasium.make(ENV_ID, scenario=LIMITED, overrides=[*NOISY, "duration=1.0"])
    a = fly(env, linear_feedback, seed=3)[0]
    b = fly(env, linear_feedback, seed=3)[0]
    c = fly(env, linear_feedback, seed=4)[0]
    np.testing.assert_array_equal(a, b)
    assert np.max(np.abs(a - c)) > 1e-6


def test_reward_parts_add_up_and_are_the_documented_squares():
    weights = {"depth": 2.0, "heading": 3.0, "speed": 5.0, "fins": 7.0}
    env = gymnasium.make(ENV_ID, scenario=LIMITED, reward_weights=weights, **PHYSICAL)
    env.reset()
    obs, reward, *_, info = env.step(np.array([0.1, -0.05, 3.86]))
    p = info["reward_parts"]
    assert set(p) == set(task.REWARD_PARTS)
    assert reward == pytest.approx(sum(p.values()), rel=1e-15)
    s, dt = env.unwrapped.plant.state, 0.01
    m = dict(zip(task.OBSERVATION, obs))
    assert p["depth"] == pytest.approx(-dt * 2.0 * (s.position_ned[2] - m["z_ref"]) ** 2, rel=1e-12)
    assert p["heading"] == pytest.approx(-dt * 3.0 * s.euler[2] ** 2, rel=1e-12)
    assert p["speed"] == pytest.approx(-dt * 5.0 * (s.nu[0] - 1.54) ** 2, rel=1e-12)
    # the fins are servo-free in this scenario: applied = commanded
    assert p["fins"] == pytest.approx(-dt * 7.0 * (0.1**2 + 0.05**2), rel=1e-12)
    with pytest.raises(ValueError, match="unknown reward part 'depht'; parts: depth, heading"):
        gymnasium.make(ENV_ID, scenario=LIMITED, reward_weights={"depht": 1.0})


def test_lost_terminates_and_the_duration_truncates():
    # a constant full nose-down fin: the vehicle pitches down past 30 deg within 10 s
    env = gymnasium.make(
        ENV_ID,
        scenario=LIMITED,
        overrides=["duration=10.0"],
        reward_weights={"lost": 100.0},
        loss_limits={"pitch": math.radians(30.0)},
    )
    zs, rewards, infos, flags = fly(env, lambda obs: np.array([0.2374, 0.0, 3.86]))
    assert flags == (True, False)
    last = infos[-1]
    assert last["lost"] and env.unwrapped.plant.state.euler[1] < -math.radians(30)
    assert last["reward_parts"]["lost"] == -100.0
    assert not infos[-2]["lost"] and infos[-2]["reward_parts"]["lost"] == 0.0
    # thresholds are options: a 1 cm depth-error limit from t = 0 ends the episode at once
    strict = gymnasium.make(ENV_ID, scenario=LIMITED, loss_limits={"depth_error": 0.01, "after": 0.0})
    strict.reset()
    assert strict.step(np.array([0.0, 0.0, 3.86]))[2] is True
    short = gymnasium.make(ENV_ID, scenario=LIMITED, overrides=["duration=0.5"], control_period=0.05)
    assert fly(short, linear_feedback)[3] == (False, True)
    assert short.unwrapped.n_steps == 10


def test_lost_is_the_verdict_definition():
    limits = task.LossLimits()
    t = np.array([5.0, 10.0, 10.0, 3.0, 50.0])
    e = np.array([6.0, 5.0, -5.01, 0.0, 0.0])
    theta = np.array([0.0, 0.0, 0.0, -math.radians(60.5), math.radians(59.9)])
    np.testing.assert_array_equal(task.lost(t, e, theta, limits), [False, False, True, True, False])


def test_lost_and_the_lost_verdict_differ_only_in_the_pitch_before_t_start():
    """Why ``terminated`` keeps depth_task.lost: the verdict counts the pitch only after t_start.

    Over t >= t_start the two agree sample by sample (any lost sample <=> the verdict ``lost``); a
    pitch beyond 60 deg before t_start ends an episode but leaves the verdict ``controlled``.
    """
    from auv_env.task import verdict

    limits = task.LossLimits()
    th = verdict.thresholds(None)
    assert (limits.depth_error, limits.after, limits.pitch) == (
        th["max_depth_error"],
        th["t_start"],
        th["max_pitch"],
    )
    rng = np.random.default_rng(0)
    t = np.arange(10.0, 30.0, 0.5)
    for _ in range(200):
        e = rng.normal(0, 3.0, t.size)
        theta = rng.normal(0, 0.6, t.size)
        cols = {"t": t, "z": 5.0 + e, "z_ref": np.full(t.size, 5.0), "theta": theta}
        assert task.lost(t, e, theta, limits).any() == (verdict.judge("ok", cols) == "lost")
    early = np.arange(0.0, 30.0, 0.5)
    theta = np.where(early == 3.0, math.radians(70.0), 0.0)
    cols = {"t": early, "z": np.full(early.size, 5.0), "z_ref": np.full(early.size, 5.0), "theta": theta}
    assert task.lost(early, np.zeros(early.size), theta, limits).any()
    assert verdict.judge("ok", cols) == "controlled"


def test_divergence_terminates_with_the_reason():
    env = gymnasium.make(ENV_ID, scenario=LIMITED)
    env.reset()
    obs0 = env.unwrapped._observe()
    env.unwrapped.plant.data.qvel[0] = 80.0  # beyond the plant's 50 m/s divergence bound
    obs, reward, terminated, truncated, info = env.step(np.array([0.0, 0.0, 3.86]))
    assert (terminated, truncated) == (True, False)
    assert "state diverged" in info["diverged"]
    np.testing.assert_array_equal(obs, obs0)


def test_depth_channel_uses_the_scenarios_heading_and_speed_loops():
    """channels='depth' equals a scenario run with the policy in the depth slot of the composite."""
    short = ["duration=8.0"]
    depth_only = [
        "controller.depth.name=policy",
        "controller.depth.channels=depth",
        "controller.depth.policy=controllers.policy:linear_depth_feedback",
    ]
    result = build.run(load_scenario(LIMITED, [*short, *depth_only]).settings)
    env = gymnasium.make(ENV_ID, scenario=LIMITED, channels="depth", overrides=short, **PHYSICAL)
    assert env.action_space.shape == (1,)
    zs, _, infos, flags = fly(env, linear_depth_feedback)
    assert flags == (False, True)
    np.testing.assert_array_equal(zs, result.columns["z"])
    applied = np.array([i["applied"] for i in infos])
    # heading_pd moved the rudder and speed_pi the thrust, as in the scenario run
    np.testing.assert_array_equal(applied[:, 1], result.columns["delta_r"])
    np.testing.assert_array_equal(applied[:, 2], result.columns["thrust"])
    assert np.ptp(applied[:, 2]) > 0.1
    with pytest.raises(ValueError, match=r"control_period = 0.05 s: with channels='depth' it must equal"):
        gymnasium.make(ENV_ID, scenario=LIMITED, channels="depth", control_period=0.05)


def test_reduced_plant_scenario():
    env = gymnasium.make(
        ENV_ID, scenario="scenarios/paper_case1.toml", overrides=["duration=10.0"], **PHYSICAL
    )
    zs, _, _, flags = fly(env, linear_feedback)
    assert flags == (False, True)
    assert env.unwrapped.plant.kind == "reduced3"


def test_bad_options_are_named():
    with pytest.raises(ValueError, match=r"channels = 'fins': must be one of \('all', 'depth'\)"):
        gymnasium.make(ENV_ID, scenario=LIMITED, channels="fins")
    with pytest.raises(
        ValueError, match=r"control_period = 0.0123 s: must be a whole multiple of plant.timestep"
    ):
        gymnasium.make(ENV_ID, scenario=LIMITED, control_period=0.0123)
    with pytest.raises(ValueError, match=r"loss limit pitch = -1.0: must be a number >= 0"):
        gymnasium.make(ENV_ID, scenario=LIMITED, loss_limits={"pitch": -1.0})
    with pytest.raises(ValueError, match=r"unknown loss limit 'pich'; limits: depth_error, after, pitch"):
        gymnasium.make(ENV_ID, scenario=LIMITED, loss_limits={"pich": 1.0})
    with pytest.raises(Exception, match=r"no_such.toml: no such scenario file"):
        gymnasium.make(ENV_ID, scenario="no_such.toml")


def test_rgb_array_frames(tmp_path):
    env = gymnasium.make(ENV_ID, scenario=LIMITED, render_mode="rgb_array", render_size=(160, 120))
    env.reset()
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 5  # not a blank image: the hull and the water
    import imageio.v3 as iio

    iio.imwrite(tmp_path / "frame.png", frame)
    env.close()


def test_task_functions_work_on_batches():
    """The array functions a vector env reuses: N vehicles at once, each row as if alone."""
    rng = np.random.default_rng(0)
    n = 5
    state, ref, applied = rng.normal(size=(n, 4)), rng.normal(size=(n, 5)), rng.normal(size=(n, 3))
    lost = rng.random(n) > 0.5
    w = task.RewardWeights(depth=1.0, heading=2.0, speed=3.0, fins=4.0, lost=5.0)
    batch = task.reward_parts(state, ref, applied, lost, w, 0.05)
    for i in range(n):
        one = task.reward_parts(
            state[i : i + 1], ref[i : i + 1], applied[i : i + 1], lost[i : i + 1], w, 0.05
        )
        for k in task.REWARD_PARTS:
            assert batch[k][i] == one[k][0]
    others = np.tile([0.0, 0.01, 3.86], (n, 1))
    full = task.full_command(applied[:, :1], others, "depth")
    np.testing.assert_array_equal(full[:, 0], applied[:, 0])
    np.testing.assert_array_equal(full[:, 1:], others[:, 1:])
    assert task.observation(rng.normal(size=(n, 11)), ref).shape == (n, 16)


def test_the_guide_example_runs():
    import pathlib
    import re

    guide = (pathlib.Path(__file__).resolve().parents[1] / "docs" / "guide" / "learning.md").read_text()
    section = guide.split("## A Gymnasium environment from a scenario")[1].split("\n## ")[0]
    (block,) = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    ns: dict = {}
    exec(compile(block.replace("print(", "(lambda *a: a)("), "docs/guide/learning.md", "exec"), ns)
    assert ns["frame"].shape == (240, 320, 3)
    assert set(ns["info"]["reward_parts"]) == set(task.REWARD_PARTS)
    ns["env"].close()
    assert ns["obs"].shape == (8, 16) and ns["infos"]["reward_parts"]["_depth"].all()
    ns["vec"].close()


def test_non_ideal_sensors_give_the_measurements_and_commands_of_auv_run_bit_for_bit():
    """sensors_realistic (pressure, IMU, DVL with noise, bias, lag, rates): env == auv run exactly."""
    from controllers.policy import Policy

    short = ["duration=2.0"]
    seen = []

    def recording(obs):
        seen.append(np.array(obs))
        return linear_feedback(obs)

    objs = build.make_run(load_scenario(SENSORS, short).settings)
    assert objs.sensors is not None and set(objs.sensors.sensors) == {"depth", "attitude", "velocity"}
    objs.controller = Policy.wrap(recording, sample_time=0.01)
    result = objs.run()
    assert result.status == "ok" and len(result.t) == 200
    env = gymnasium.make(ENV_ID, scenario=SENSORS, overrides=short, control_period=0.01, **PHYSICAL)
    obs, _ = env.reset()
    observed, applied, zs = [obs], [], []
    while True:
        zs.append(env.unwrapped.plant.state.position_ned[2])
        obs, _, terminated, truncated, info = env.step(linear_feedback(obs))
        applied.append(info["applied"])
        if terminated or truncated:
            break
        observed.append(obs)
    np.testing.assert_array_equal(np.array(observed), np.array(seen))
    applied = np.array(applied)
    for i, c in enumerate(("delta_s", "delta_r", "thrust")):
        np.testing.assert_array_equal(applied[:, i], result.columns[c])
    np.testing.assert_array_equal(zs, result.columns["z"])
    # the sensors are in the observation: the depth reads the true z + 5 cm bias at t = 0 (no lag yet,
    # noise 2 cm), and holds between the pressure sensor's 10 Hz samples
    depth = np.array(observed)[:, 0]
    assert abs(depth[0] - (4.0 + 0.05)) < 5 * 0.02 and depth[0] != 4.05
    np.testing.assert_array_equal(depth[0:10], depth[0])
    assert depth[10] != depth[9]
