"""The ``policy`` controller: a callable obs -> action flown by ``auv run``, ``auv sweep`` and reports."""

import json
import textwrap

import numpy as np
import pytest
from click.testing import CliRunner
from scenario_texts import REDUCED3_SINE_TRACKING

from auv_env import cli
from auv_env.loop.runner import run_closed_loop
from auv_env.plants.reduced3 import Reduced3
from auv_env.runs import outputs
from auv_env.sim.references import Constant
from auv_env.task.depth_task import OBSERVATION
from controllers import SettingsError, make_controller
from controllers.composite import Composite
from controllers.policy import Policy, linear_feedback

AGENT = """
    import numpy as np

    class Agent:
        '''Stern plane from the observation; counts its resets and calls.'''

        def __init__(self):
            self.resets = 0
            self.calls = 0

        def reset(self):
            self.resets += 1

        def __call__(self, obs):
            self.calls += 1
            depth, theta, q, z_ref = obs[0], obs[3], obs[10], obs[11]
            return np.array([2.0 * (theta - 0.3 * (depth - z_ref)) + 1.5 * q])

    agent = Agent()
    wrong_size = lambda obs: np.zeros(2)
    not_callable = 3
"""


def invoke(*args):
    return CliRunner().invoke(cli.main, list(args), catch_exceptions=False)


@pytest.fixture()
def agent_module(tmp_path, monkeypatch):
    (tmp_path / "my_agents.py").write_text(textwrap.dedent(AGENT))
    monkeypatch.syspath_prepend(str(tmp_path))
    import importlib
    import sys

    sys.modules.pop("my_agents", None)
    return importlib.import_module("my_agents")


def scenario(tmp_path, controller):
    p = tmp_path / "p.toml"
    p.write_text(f'name = "p"\nduration = 2.0\n\n{REDUCED3_SINE_TRACKING}\n{controller}')
    return p


def test_the_policy_sees_the_environments_observation_and_its_action_is_the_command(agent_module):
    seen = []

    def fn(obs):
        seen.append(np.array(obs))
        return np.array([0.01, -0.02, 4.0])

    run = run_closed_loop(Reduced3(), Policy.wrap(fn), duration=0.05, depth_ref=Constant(6.0))
    assert len(seen) == 5 and seen[0].shape == (len(OBSERVATION),)
    obs = dict(zip(OBSERVATION, seen[0]))
    # the reduced plant flies at its U_c = 1.54 m/s; the speed reference holds the initial u
    assert (obs["depth"], obs["z_ref"], obs["u"], obs["u_ref"]) == (5.0, 6.0, 1.54, 1.5436)
    np.testing.assert_array_equal(run.columns["delta_s_cmd"], 0.01)
    np.testing.assert_array_equal(run.columns["delta_r_cmd"], -0.02)
    np.testing.assert_array_equal(run.columns["thrust_cmd"], 4.0)
    np.testing.assert_array_equal(run.columns["ctrl.action.delta_s"], 0.01)


def test_a_depth_policy_goes_in_a_composite_and_is_reset(agent_module):
    ctrl = make_controller("policy", policy="my_agents:agent", channels="depth")
    assert ctrl.channels == {"delta_s"}
    both = Composite(depth=ctrl, heading=make_controller("heading_pd"))
    before = agent_module.agent.resets
    run = run_closed_loop(Reduced3(), both, duration=1.0, depth_ref=Constant(5.0))
    assert run.status == "ok"
    assert agent_module.agent.resets == before + 1  # every run starts with the policy's reset()
    assert agent_module.agent.calls == 100  # once per 0.01 s sample


def test_auv_run_flies_a_policy_named_in_a_scenario(tmp_path, agent_module):
    p = scenario(
        tmp_path, '[controller.depth]\nname = "policy"\npolicy = "my_agents:agent"\nchannels = "depth"\n'
    )
    res = invoke("run", str(p), "--out", str(tmp_path / "out"))
    assert res.exit_code == 0, res.output
    folder = res.output.strip().splitlines()[1].removeprefix("results: ")
    run_dir = tmp_path / "out" / folder.rsplit("/", 1)[-1]
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["status"] == "ok"
    import pyarrow.parquet as pq

    ts = pq.read_table(run_dir / "timeseries.parquet").to_pydict()
    # the logged command is the policy's action, and the stern plane pulls the vehicle down to z_d
    np.testing.assert_array_equal(ts["ctrl.depth.action.delta_s"], ts["delta_s_cmd"])
    assert ts["z"][-1] - ts["z"][0] > 0.1


def test_auv_sweep_compares_a_policy_with_the_others_in_one_report(tmp_path):
    text = (
        '[controller.depth]\nname = "pid_depth"\n\n'
        '[sweep.grid]\n"controller.depth.name" = ["pid_depth", "policy"]\n'
    )
    p = scenario(tmp_path, text)
    out = tmp_path / "sweep"
    res = invoke("sweep", str(p), "--out", str(out), "--workers", "1", "--no-progress")
    assert res.exit_code == 0, res.output
    assert "; 0 failed (" in res.output
    cols = outputs.read_sweep_summary(out)
    assert list(cols["controller.depth.name"]) == ["pid_depth", "policy"]
    assert invoke("report", str(out)).exit_code == 0
    md = (out / "report" / "report.md").read_text()
    assert "| `controller.depth.name` |" in md or "controller.depth.name" in md
    assert "policy" in md and "pid_depth" in md


def test_bad_policies_are_named(tmp_path, agent_module):
    with pytest.raises(
        SettingsError, match=r"PolicySettings.policy = 'my_agents' is out of range: must be an import"
    ):
        make_controller("policy", policy="my_agents")
    with pytest.raises(SettingsError, match=r"policy = 'no_such_module:f' cannot be loaded: No module named"):
        make_controller("policy", policy="no_such_module:f")
    with pytest.raises(
        SettingsError, match=r"policy = 'my_agents:nothing' cannot be loaded: .*has no attribute"
    ):
        make_controller("policy", policy="my_agents:nothing")
    with pytest.raises(SettingsError, match=r"my_agents:not_callable is int, not a callable"):
        make_controller("policy", policy="my_agents:not_callable")
    with pytest.raises(SettingsError, match=r"PolicySettings.channels = 'fins' is out of range"):
        make_controller("policy", channels="fins")
    ctrl = make_controller("policy", policy="my_agents:wrong_size")
    # the runner records a controller's exception as the run's failure (issue 9), at t = 0
    res = run_closed_loop(Reduced3(), ctrl, duration=0.01, depth_ref=Constant(5.0))
    assert (res.status, res.failed_at) == ("failed", 0.0)
    assert res.error.startswith("ValueError: policy ")
    assert res.error.endswith("returned 2 values; channels = 'all' needs 3: delta_s, delta_r, thrust")
    p = scenario(tmp_path, '[controller.depth]\nname = "policy"\npolicy = "nope:f"\n')
    res = invoke("run", str(p), "--out", str(tmp_path / "o"))
    assert res.exit_code == 2
    assert "controller.depth" in res.output and "nope:f" in res.output


def test_the_default_policy_is_the_documented_linear_feedback():
    obs = np.zeros(len(OBSERVATION))
    o = dict(zip(OBSERVATION, range(len(OBSERVATION))))
    obs[o["depth"]], obs[o["z_ref"]], obs[o["theta"]], obs[o["q"]] = 6.0, 5.0, 0.1, 0.02
    obs[o["psi_ref"]], obs[o["r"]], obs[o["u_ref"]], obs[o["u"]] = 0.5, 0.01, 1.5, 1.4
    ds, dr, thrust = linear_feedback(obs)
    assert ds == pytest.approx(2.0 * (0.1 - 0.3) + 1.5 * 0.02)
    assert dr == pytest.approx(-(0.5 - 0.01))
    # the drag at u_d = 1.5 m/s with X_u|u| = -1.62 kg/m (models/remus100/remus100.xml), plus 10 (u_d - u)
    assert thrust == pytest.approx(1.62 * 1.5**2 + 10.0 * 0.1)
    assert make_controller("policy").settings.policy == "controllers.policy:linear_feedback"
