"""A scenario chooses its vehicle (``plant.vehicle``): the plant, the controllers and the defaults are its.

The test vehicle ``tests/vehicles/remus_test`` (see tests/test_vehicle.py) has X_prop 5 N, fin limit
0.35 rad, thrust_max 12 N, M_uu_ds -7.5 kg/rad and trim speed 1.7568 m/s; the default vehicle's run
ids and resolved values do not change.
"""

from __future__ import annotations

import pathlib
import re

import numpy as np
import pytest

from auv_env.core.contracts import Command
from auv_env.core.vehicle import load_vehicle
from auv_env.plants.reduced3 import ReducedModel
from auv_env.scenario import build, sweep
from auv_env.scenario.errors import ScenarioError
from auv_env.scenario.load import load_scenario, loads_scenario

TEST_VEHICLE = pathlib.Path(__file__).parent / "vehicles" / "remus_test"
TRIM = 1.7568  # the test vehicle's trim keyframe u [m/s]


def _scenario(tmp_path, kind: str, vehicle: str | None, extra: str = "", name: str = "tv"):
    """A scenario file in tmp_path/scenarios flying ``vehicle`` (None: the key left out)."""
    folder = tmp_path / "scenarios"
    folder.mkdir(exist_ok=True)
    line = "" if vehicle is None else f'vehicle = "{vehicle}"\n'
    text = (
        f'name = "{name}"\nduration = 1.0\n[plant]\nkind = "{kind}"\n{line}'
        '[controller]\nname = "composite"\n[controller.depth]\nname = "atsmc_ndo_sat"\n'
        '[controller.speed]\nname = "constant"\n[reference.speed]\nkind = "constant"\n'
        '[reference.depth]\nkind = "constant"\nvalue = 15.0\n' + extra
    )
    path = folder / f"{name}.toml"
    path.write_text(text)
    return path


def _relative(tmp_path) -> str:
    """The test vehicle's folder relative to tmp_path/scenarios (the scenario file's folder)."""
    import os

    return os.path.relpath(TEST_VEHICLE, tmp_path / "scenarios")


def test_the_resolved_defaults_are_the_scenarios_vehicles(tmp_path):
    sc = load_scenario(_scenario(tmp_path, "mujoco6dof", _relative(tmp_path)))
    s = sc.settings
    assert s["plant"]["vehicle"] == str(TEST_VEHICLE.resolve())  # resolved against the file's folder
    assert s["actuators"]["fin_limit"] == 0.35  # noqa: PLR2004
    assert s["initial"]["nu"] == [TRIM, 0.0, 0.0, 0.0, 0.0, 0.0]
    assert s["plant"]["surge_speed"] == TRIM
    assert s["reference"]["speed"]["value"] == TRIM
    assert s["controller"]["depth"]["delta_max"] == 0.35  # noqa: PLR2004
    assert s["controller"]["speed"]["thrust"] == 5.0  # noqa: PLR2004
    # the same keys with the default vehicle: the default vehicle's numbers, as before
    d = load_scenario(_scenario(tmp_path, "mujoco6dof", None, name="dv")).settings
    v = load_vehicle()
    assert d["plant"]["vehicle"] == "remus100"
    assert d["actuators"]["fin_limit"] == d["controller"]["depth"]["delta_max"] == v.fin_limit
    assert d["initial"]["nu"] == list(v.trim_nu) and d["reference"]["speed"]["value"] == v.trim_speed
    assert d["controller"]["speed"]["thrust"] == v.nominal_thrust and d["plant"]["surge_speed"] == 1.54  # noqa: PLR2004


def test_values_the_scenario_sets_are_kept(tmp_path):
    extra = "[actuators]\nfin_limit = 0.3\n[initial]\nnu = [1.5, 0, 0, 0, 0, 0]\n"
    path = _scenario(tmp_path, "reduced3", str(TEST_VEHICLE), extra)
    s = load_scenario(path, ["controller.depth.delta_max=0.25", "controller.speed.thrust=4.0"]).settings
    assert s["actuators"]["fin_limit"] == 0.3  # noqa: PLR2004
    assert s["initial"]["nu"] == [1.5, 0, 0, 0, 0, 0]
    assert s["controller"]["depth"]["delta_max"] == 0.25  # noqa: PLR2004
    assert s["controller"]["speed"]["thrust"] == 4.0  # noqa: PLR2004
    assert s["reference"]["speed"]["value"] == TRIM  # not set: still the vehicle's
    # a speed PI's thrust limits are the vehicle's (0 N, 12 N) unless set
    pi_sets = ['controller.speed.name="speed_pi"', "controller.speed.thrust_min=1.0"]
    pi = load_scenario(path, pi_sets).settings
    assert (pi["controller"]["speed"]["thrust_min"], pi["controller"]["speed"]["thrust_max"]) == (1.0, 12.0)


def test_plant_and_controller_are_the_test_vehicles(tmp_path):
    for kind in ("mujoco6dof", "reduced3"):
        s = load_scenario(_scenario(tmp_path, kind, str(TEST_VEHICLE), name=kind)).settings
        plant = build.make_plant(s)
        ctl = build.make_controller(s)
        assert plant.vehicle.name == ctl.vehicle.name == "remus_test"
        assert plant.vehicle.folder == TEST_VEHICLE.resolve()
        depth = ctl.children["depth"]
        # the controller's model: the test vehicle's M_uu_ds = -7.5 at the controller's U_c
        assert depth.model.M3 == -7.5 * depth.model.U_c**2 / depth.model.I_eff
        if kind == "reduced3":
            # the plant's model constants are the test vehicle's at its trim speed
            assert plant.model == ReducedModel.from_params(TRIM, load_vehicle(TEST_VEHICLE).params)
            assert plant.fin_limit == 0.35 and plant.applied_command.thrust == 5.0  # noqa: PLR2004
        else:
            assert plant.fin_limit == 0.35  # noqa: PLR2004
            plant.reset()
            plant.advance(0.01, Command(1.0, 0.0, 50.0))
            assert plant.applied_command == Command(0.35, 0.0, 12.0)  # its fin and thrust limits


@pytest.mark.parametrize("kind", ["mujoco6dof", "reduced3"])
def test_a_short_run_flies_the_test_vehicle(tmp_path, kind):
    # full stern plane asked for: the plant clamps it to the test vehicle's 0.35 rad (not the
    # REMUS 100's 0.2618); the thrust left at its default is the test vehicle's nominal 5 N
    folder = tmp_path / "scenarios"
    folder.mkdir()
    path = folder / f"{kind}.toml"
    path.write_text(
        f'name = "{kind}"\nduration = 1.0\n[plant]\nkind = "{kind}"\nvehicle = "{TEST_VEHICLE}"\n'
        '[controller]\nname = "constant"\ndelta_s = -1.0\n'
    )
    s = load_scenario(path).settings
    assert s["controller"]["thrust"] == 5.0  # noqa: PLR2004
    res = build.run(s)
    assert res.status == "ok"
    c = res.columns
    assert np.all(c["delta_s"][1:] == -0.35) and np.all(c["thrust"] == 5.0)  # noqa: PLR2004
    assert c["u"][0] == pytest.approx(TRIM, abs=1e-12)  # starts at its trim speed
    # the stern plane pitches the nose up: M_uu_ds u^2 delta_s > 0 with M_uu_ds = -7.5, delta_s < 0
    assert c["q"][-1] > 0 and c["theta"][-1] > 0
    if kind == "reduced3":
        # the reduced plant's first step: q_dot = M3 delta_s + ... at q = theta = 0, exactly its M3
        m = ReducedModel.from_params(TRIM, load_vehicle(TEST_VEHICLE).params)
        assert m.M3 == -7.5 * TRIM**2 / m.I_eff


def test_the_default_vehicle_keeps_the_run_ids():
    s = load_scenario("scenarios/paper_case1.toml").settings
    assert s["plant"]["vehicle"] == "remus100"
    assert sweep.run_id(s) == "paper_case1-0fe2b1308da8"
    named = load_scenario("scenarios/paper_case1.toml", ['plant.vehicle="remus100"']).settings
    assert sweep.run_id(named) == "paper_case1-0fe2b1308da8"
    other = load_scenario("scenarios/paper_case1.toml", [f'plant.vehicle="{TEST_VEHICLE}"']).settings
    assert sweep.run_id(other) != "paper_case1-0fe2b1308da8"


def test_a_bad_vehicle_is_one_clear_error(tmp_path):
    path = _scenario(tmp_path, "reduced3", "remus200")
    with pytest.raises(ScenarioError) as e:
        load_scenario(path)
    msg = f"{path}: plant.vehicle = \"remus200\": unknown vehicle 'remus200'; known: "
    assert str(e.value).startswith(msg) and "remus100" in str(e.value)[len(msg) :].split(", ")
    missing = tmp_path / "nowhere"
    path = _scenario(tmp_path, "reduced3", "../nowhere", name="rel")
    with pytest.raises(ScenarioError) as e:
        load_scenario(path)
    assert str(e.value) == f'{path}: plant.vehicle = "../nowhere": no vehicle folder at {missing}'
    (tmp_path / "empty").mkdir()
    path = _scenario(tmp_path, "reduced3", "../empty", name="empty")
    with pytest.raises(ScenarioError) as e:
        load_scenario(path)
    assert str(e.value) == (
        f'{path}: plant.vehicle = "../empty": {tmp_path / "empty"}: no vehicle descriptor vehicle.toml'
    )
    with pytest.raises(ScenarioError) as e:
        text = 'duration = 1.0\n[plant]\nkind = "reduced3"\nvehicle = 3\n[controller]\nname = "constant"\n'
        loads_scenario(text, "x.toml")
    assert str(e.value) == "x.toml: plant.vehicle = 3: expected a string, got an integer"


def test_the_guide_scenario_flies_the_test_vehicle():
    root = pathlib.Path(__file__).parent.parent
    guide = (root / "docs" / "guide" / "vehicle.md").read_text()
    section = guide.split("## Vehicles: the descriptor")[1].split("\n## ")[0]
    (block,) = re.findall(r"```toml\n(.*?)```", section, flags=re.S)
    # as if the file were scenarios/test_vehicle_dive.toml
    s = loads_scenario(block, str(root / "scenarios" / "test_vehicle_dive.toml")).settings
    assert s["plant"]["vehicle"] == str(TEST_VEHICLE.resolve())
    assert s["controller"]["depth"]["delta_max"] == s["actuators"]["fin_limit"] == 0.35  # noqa: PLR2004
    assert s["controller"]["speed"]["thrust"] == 5.0 and s["initial"]["nu"][0] == TRIM  # noqa: PLR2004
