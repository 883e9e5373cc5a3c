"""The physics step when a scenario does not state it (issue 15): 10 ms for the 6-DOF plant.

The 6-DOF plant's default is the ``<option timestep>`` of the vehicle MJCF (10 ms: RK4 there is
within 1e-7 m and rad of the reference ODE over 100 s, ``benchmarks/timestep_study.py``); the
reduced plant keeps 5 ms; a controller whose sample time 10 ms does not divide gets the largest
of 5, 2 and 1 ms that does; a scenario that states ``plant.timestep`` keeps it.
"""

from __future__ import annotations

import inspect
import pathlib

import mujoco
import pytest

from auv_env.envs.dmenv import make_environment
from auv_env.plants.mujoco6dof import Mujoco6DOF
from auv_env.scenario import ScenarioError, load_scenario, loads_scenario
from auv_env.scenario.timestep_default import default_timestep
from auv_env.sim import model as model_lib

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _scenario(kind: str, controller: str = "", duration: float = 0.06, plant: str = "") -> str:
    return (
        f'name = "t"\nduration = {duration}\n[plant]\nkind = "{kind}"\n{plant}'
        f'[controller]\nname = "pid_depth"\n{controller}'
    )


def test_the_6dof_default_is_the_vehicle_mjcf_option_10_ms():
    assert model_lib.DEFAULT_TIMESTEP == 0.01
    m = mujoco.MjModel.from_xml_path(str(ROOT / "models" / "remus100" / "remus100.xml"))
    assert m.opt.timestep == model_lib.DEFAULT_TIMESTEP
    assert Mujoco6DOF(scene=False).timestep == 0.01
    assert model_lib.build_model(scene=False).opt.timestep == 0.01
    assert inspect.signature(make_environment).parameters["timestep"].default == 0.01


@pytest.mark.parametrize(("kind", "want"), [("mujoco6dof", 0.01), ("reduced3", 0.005)])
def test_a_scenario_without_plant_timestep_gets_its_plant_kinds_default(kind, want):
    assert loads_scenario(_scenario(kind)).settings["plant"]["timestep"] == want


@pytest.mark.parametrize(
    ("sample_time", "duration", "want"),
    [
        (0.02, 0.06, 0.01),
        (0.015, 0.06, 0.005),
        (0.005, 0.06, 0.005),
        (0.002, 0.06, 0.002),
        (0.003, 0.06, 0.001),
    ],
)
def test_a_sample_time_10_ms_does_not_divide_gets_the_largest_step_that_does(sample_time, duration, want):
    text = _scenario("mujoco6dof", f"sample_time = {sample_time}\n", duration)
    assert loads_scenario(text).settings["plant"]["timestep"] == want


def test_a_composite_needs_a_step_dividing_every_sample_time():
    text = (
        'name = "t"\nduration = 0.06\n[plant]\nkind = "mujoco6dof"\n[controller]\nname = "composite"\n'
        '[controller.depth]\nname = "pid_depth"\nsample_time = 0.03\n'
        '[controller.heading]\nname = "heading_pd"\nsample_time = 0.015\n'
    )
    assert loads_scenario(text).settings["plant"]["timestep"] == 0.005


def test_a_stated_timestep_is_kept_and_a_bad_one_is_refused_naming_both_keys():
    text = _scenario("mujoco6dof", plant="timestep = 0.005\n")
    assert loads_scenario(text).settings["plant"]["timestep"] == 0.005
    bad = _scenario("mujoco6dof", "sample_time = 0.02\n", plant="timestep = 0.015\n")
    with pytest.raises(
        ScenarioError,
        match=r"controller.sample_time = 0.02: must be a whole multiple of "
        r"plant.timestep = 0.015 s",
    ):
        loads_scenario(bad)


def test_no_step_of_the_ladder_divides_keeps_the_default_and_says_so():
    text = _scenario("mujoco6dof", "sample_time = 0.0013\n", 0.0013 * 40)
    with pytest.raises(
        ScenarioError,
        match=r"controller.sample_time = 0.0013: must be a whole multiple of "
        r"plant.timestep = 0.01 s",
    ):
        loads_scenario(text)
    assert default_timestep(0.01, [0.0013]) == 0.01


def test_the_shipped_scenarios_keep_5_ms_but_surface_float():
    # their numbers (tests, docs, the leaderboard) are established at 5 ms; surface_float's checks
    # are thresholds (it rises, broaches, floats) and it states no step: the 6-DOF default
    for path in sorted((ROOT / "scenarios").glob("*.toml")):
        want = 0.01 if path.stem == "surface_float" else 0.005
        assert load_scenario(path).settings["plant"]["timestep"] == want, path.name
        assert ("\ntimestep = 0.005" in path.read_text()) == (want == 0.005), path.name


def test_the_schema_documents_the_default():
    from auv_env.scenario import schema

    field = next(f for f in schema.PLANT.fields if f.name == "timestep")
    assert field.default == 0.01
    assert "reduced3 0.005" in field.doc
