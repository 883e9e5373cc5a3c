"""The run-cost model takes each plant kind's own step cost (``PlantKind.step_cost_s``).

The built-in kinds keep their numbers (mujoco6dof 35 us, reduced3 200 us a step); a third-party
kind registered by entry point gives its own, and one that declares none costs the slowest
built-in's step.
"""

from __future__ import annotations

import pytest

from auv_env.plants import kinds as plant_kinds
from auv_env.scenario import cost, loads_scenario
from tests.scenario_texts import REDUCED3_SINE_TRACKING
from tests.test_part_registries import _install

SLOW = """
    from auv_env.plants.kinds import PlantKind, Reduced3Kind

    class SlowReduced(Reduced3Kind):
        '''The reduced plant, declared 5 ms a step.'''
        kind = "slow_reduced"
        scenario_doc = "the reduced model, slow"
        step_cost_s = 5e-3

    class Undeclared(Reduced3Kind):
        '''The reduced plant with no step cost of its own.'''
        kind = "undeclared"
        scenario_doc = "the reduced model, cost undeclared"
        step_cost_s = None
"""


def test_the_builtin_kinds_keep_their_step_costs():
    assert plant_kinds.Mujoco6dofKind.step_cost_s == 35e-6
    assert plant_kinds.Reduced3Kind.step_cost_s == 200e-6
    assert cost.STEP_COST_S == {"reduced3": 200e-6, "mujoco6dof": 35e-6}
    assert cost.step_cost("mujoco6dof") == 35e-6 and cost.step_cost("no_such_kind") == 200e-6


def test_a_third_party_kind_gives_its_own_step_cost(tmp_path, monkeypatch):
    _install(
        tmp_path,
        monkeypatch,
        "tp_cost",
        SLOW,
        {"plant": {"slow_reduced": "tp_cost:SlowReduced", "undeclared": "tp_cost:Undeclared"}},
    )
    ctrl = '\n[controller.depth]\nname = "atsmc_ndo"\n'
    text = 'name = "slow"\nduration = 2.0\n' + REDUCED3_SINE_TRACKING + ctrl
    s = loads_scenario(text.replace('kind = "reduced3"', 'kind = "slow_reduced"')).settings
    steps = 2.0 / s["plant"]["timestep"]
    periods = 2.0 / cost.control_period(s)
    assert cost.predicted_wall_time(s) == pytest.approx(steps * 5e-3 + periods * cost.PERIOD_COST_S)
    u = loads_scenario(text.replace('kind = "reduced3"', 'kind = "undeclared"')).settings
    assert cost.predicted_wall_time(u) == pytest.approx(steps * 200e-6 + periods * cost.PERIOD_COST_S)
