"""The vehicle descriptor and the physics adapter: numbers from the model files, named access, one reset.

A second vehicle is a folder and a descriptor: ``tests/vehicles/remus_test`` is the REMUS 100 with
changed numbers and names (X_prop 5 N, fin limit 0.35 rad, thrust_max 12 N, M_uu_ds -7.5 kg/rad,
trim speed 1.7568 m/s); its numbers reach the plant, the controllers' model, the limits of the
dm_env and the rendered fins.
"""

from __future__ import annotations

import math
import pathlib
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from auv_env.core import frames
from auv_env.core import plugin as _plugin
from auv_env.core.contracts import Command, Disturbance, InitialState
from auv_env.core.vehicle import load_vehicle, load_vehicle_params
from auv_env.envs.dmenv import make_environment
from auv_env.plants.mujoco6dof import Mujoco6DOF
from auv_env.plants.reduced3 import Reduced3, ReducedModel
from auv_env.scenario import build
from auv_env.scenario.load import load_scenario
from auv_env.sim import model as model_lib
from auv_env.sim import physics
from auv_env.views import render
from controllers.registry import make_composite, make_controller

TEST_VEHICLE = pathlib.Path(__file__).parent / "vehicles" / "remus_test"
START = InitialState(
    position_ned=(1.0, -2.0, 6.0), euler=(0.05, -0.1, 0.7), nu=(1.4, 0.02, -0.03, 0.01, 0.02, -0.01)
)


def _config(path: pathlib.Path) -> dict[str, str]:
    root = ET.parse(path).getroot()
    return {c.get("key"): c.get("value") for c in root.iter("config")}


# ------------------------------------------------------------------------------------------------
# the descriptor's numbers are the model file's


@pytest.mark.parametrize("folder", [None, TEST_VEHICLE])
def test_descriptor_numbers_are_the_model_files(folder):
    v = load_vehicle(folder)
    cfg = _config(v.mjcf)
    assert v.nominal_thrust == float(cfg["X_prop"])
    assert v.fin_limit == float(cfg["fin_limit"])
    assert v.thrust_limits == (float(cfg["thrust_min"]), float(cfg["thrust_max"]))
    assert v.actuators == (cfg["stern_actuator"], cfg["rudder_actuator"], cfg["thrust_actuator"])
    assert v.coef == load_vehicle_params(v.mjcf).coef
    # the trim speed is the trim keyframe's, which is the terminal speed sqrt(X_prop / -X_u|u|) to 4 digits,
    # and the keyframe holds the nominal thrust (the one number the MJCF writes twice, checked here)
    _plugin.load_plugin()
    m = mujoco.MjModel.from_xml_path(str(v.mjcf))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, v.trim_keyframe))
    assert v.trim_speed == d.qvel[0]
    assert v.trim_speed == round(math.sqrt(v.nominal_thrust / -v.coef["X_uabsu"]), 4)
    assert d.ctrl[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, v.actuators[2])] == v.nominal_thrust
    # names: the plugin, the body that carries it, the fins
    assert v.plugin == _plugin.PLUGIN_NAME
    carriers = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in np.flatnonzero(m.body_plugin >= 0)]
    assert carriers == [v.body]
    for fin in v.fins:
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, fin.body) >= 0


def test_the_defaults_of_the_contracts_and_the_schema_are_the_default_vehicles():
    v = load_vehicle()
    assert Command().thrust == v.nominal_thrust == 3.86  # noqa: PLR2004 (the model file's X_prop)
    assert InitialState().nu == v.trim_nu == (1.5436, 0.0, 0.0, 0.0, 0.0, 0.0)
    from auv_env.scenario import schema

    fields = {f.name: f for f in schema.ACTUATORS.fields}
    assert fields["fin_limit"].default == v.fin_limit == 0.2374  # noqa: PLR2004
    assert model_lib.VEHICLE_BODY == v.body
    assert model_lib.ACTUATORS == v.actuators


def test_a_descriptor_error_names_the_file_and_the_key(tmp_path):
    folder = tmp_path / "bad"
    folder.mkdir()
    for f in ("vehicle.xml", "scene.xml"):
        (folder / f).write_text(
            (TEST_VEHICLE / f)
            .read_text()
            .replace("../../../models", str(pathlib.Path(__file__).parent.parent / "models"))
        )
    desc = (TEST_VEHICLE / "vehicle.toml").read_text()
    bad_axis = desc.replace('axis = "y" }\nelevator_port', 'axis = "q" }\nelevator_port')
    (folder / "vehicle.toml").write_text(bad_axis)
    with pytest.raises(ValueError, match=r"vehicle.toml: key 'fins.elevator_starboard.axis' = 'q' must be"):
        load_vehicle(folder)
    (folder / "vehicle.toml").write_text(desc.replace("yaw_fin_top", "no_such_fin"))
    with pytest.raises(ValueError, match=r"key 'fins.no_such_fin': vehicle.xml has no body 'no_such_fin'"):
        load_vehicle(folder)
    (folder / "vehicle.toml").write_text(desc.replace('trim_keyframe = "cruise"\n', ""))
    with pytest.raises(ValueError, match=r"vehicle.toml: missing key 'trim_keyframe'"):
        load_vehicle(folder)
    with pytest.raises(FileNotFoundError, match=r"unknown vehicle 'nemo'; known: remus100"):
        load_vehicle("nemo")


def test_overrides_replace_numbers_and_refuse_unknown_keys():
    v = load_vehicle().with_overrides({"M_uuds": -7.0, "fin_limit": "inf", "terms": "drag"})
    assert v.coef["M_uuds"] == -7.0 and math.isinf(v.fin_limit) and v.params.strings["terms"] == "drag"
    assert load_vehicle().coef["M_uuds"] == -6.15  # noqa: PLR2004 (unchanged: a copy)
    with pytest.raises(KeyError, match="unknown vehicle parameter 'M_nope'"):
        v.with_overrides({"M_nope": 1.0})


# ------------------------------------------------------------------------------------------------
# the physics adapter


def test_named_reads_equal_the_raw_ones():
    plant = Mujoco6DOF(fin_limit=0.2)
    plant.reset(START)
    plant.advance(0.5, Command(0.3, -0.1, 4.0), Disturbance(d_out=7.5, current_ned=(0.2, -0.1, 0.05)))
    m, d, ph = plant.model, plant.data, plant.physics
    adr = m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "hydro_parts")]
    np.testing.assert_array_equal(ph.sensor["parts"], d.sensordata[adr : adr + 48])
    np.testing.assert_array_equal(ph.applied, d.sensordata[adr + 48 : adr + 51])
    np.testing.assert_array_equal(ph.applied, [0.2, -0.1, 4.0])  # the fin limit clamps delta_s
    np.testing.assert_array_equal(ph.sensor["wave_force"], d.sensordata[adr + 51 : adr + 57])
    np.testing.assert_array_equal(ph.sensor["environment"], d.sensordata[adr + 57 : adr + 69])
    assert ph.parts()["disturbance"].tolist() == [0, 0, 0, 0, 7.5, 0]  # the plugin saw D_out as M
    assert d.userdata[7] == ph.userdata["wrench"][4] == 7.5  # noqa: PLR2004
    np.testing.assert_array_equal(d.userdata[0:3], ph.userdata["current"])
    np.testing.assert_array_equal(ph.userdata["current"], (0.2, -0.1, 0.05))
    # the state read against frames' numpy conversions
    row = ph.state_row()
    R = d.xmat[ph.body_id].reshape(3, 3)
    np.testing.assert_allclose(row[1:4], frames.mj_to_ned_vec(d.qpos[0:3]), rtol=0, atol=1e-15)
    euler = frames.euler_from_quat(frames.quat_mj_to_ned(d.qpos[3:7]))
    np.testing.assert_allclose(row[4:7], euler, rtol=0, atol=1e-12)
    np.testing.assert_allclose(row[7:13], frames.body_velocity(R, d.qvel[0:6]), rtol=0, atol=1e-13)
    np.testing.assert_allclose(row[13:19], frames.body_acceleration(R, d.qvel[0:6], d.qacc[0:6]), atol=1e-12)
    np.testing.assert_allclose(row[22:26], frames.quat_mj_to_ned(d.qpos[3:7]), atol=1e-15)
    assert row == plant.row()


def test_fin_bodies_show_the_applied_angles_the_same_way_in_plant_renderer_and_recording():
    plant = Mujoco6DOF()
    plant.advance(0.1, Command(0.2, -0.15, 3.86))
    rows = physics.fin_rows(plant.model)
    for (body, quat), (body2, act, axis, _) in zip(plant.physics.fin_quaternions(0.2, -0.15), rows):
        assert body == body2
        np.testing.assert_allclose(plant.model.body_quat[body], quat, rtol=0, atol=1e-16)
        half = 0.5 * (0.2, -0.15)[act]
        expect = [math.cos(half), 0, 0, 0]
        expect[1 + axis] = math.sin(half)
        np.testing.assert_allclose(quat, expect, rtol=0, atol=1e-16)
    # the renderer's table and quaternions (of a model at rest) are the adapter's
    table = render.fin_table(model_lib.build_model(scene=False))
    ours = plant.physics.fin_quaternions(0.2, -0.15)
    for (b1, q1), (b2, q2) in zip(render.fin_quaternions(table, 0.2, -0.15), ours):
        assert b1 == b2
        np.testing.assert_array_equal(q1, q2)
    # the recording's vectorised turn is the same function
    angles = np.array([0.2, -0.1, 0.0])
    q = physics.fin_turn(np.array([1.0, 0, 0, 0]), 1, angles)
    assert q.shape == (4, 3)
    np.testing.assert_allclose(q[:, 0], physics.fin_turn(np.array([1.0, 0, 0, 0]), 1, 0.2), rtol=0, atol=0)


def test_dm_env_reset_is_the_plants_reset():
    env = make_environment(control_period=0.05, time_limit=1.0)
    ts = env.reset()
    plant = Mujoco6DOF()
    s = plant.reset()
    d = env.physics.data
    np.testing.assert_array_equal(d.qpos, plant.data.qpos)
    np.testing.assert_array_equal(d.qvel, plant.data.qvel)
    np.testing.assert_array_equal(d.ctrl, plant.data.ctrl)
    np.testing.assert_array_equal(d.userdata, plant.data.userdata)
    assert ts.observation["depth"][0] == s.depth
    np.testing.assert_array_equal(ts.observation["attitude"], s.euler)
    np.testing.assert_array_equal(ts.observation["body_velocity"], s.nu[:3])
    np.testing.assert_array_equal(d.ctrl, Command.nominal(load_vehicle()).as_array())


def test_dm_env_applies_the_scenarios_d_out_exactly_as_the_plant():
    over = [
        "disturbance.d_out.kind=constant",
        "disturbance.d_out.d_out=15.0",
        "disturbance.d_out.t_start=0.0",
        "duration=2.0",
    ]
    sc = load_scenario("scenarios/paper_case1_6dof_limited.toml", over)
    env = make_environment(scenario=sc)
    ts = env.reset()
    while not ts.last():
        ts = env.step([0.0, 0.0, 3.86])
    objs = build.make_run(sc.settings)
    plant = objs.plant
    plant.reset(objs.initial)
    s = plant.advance_sampled(2.0, Command(0.0, 0.0, 3.86), objs.disturbance.at, 0.0)
    np.testing.assert_array_equal(ts.observation["attitude"], s.euler)
    assert ts.observation["depth"][0] == s.depth
    plant.reset(objs.initial)
    calm = plant.advance(2.0, Command(0.0, 0.0, 3.86))
    assert s.euler[1] - calm.euler[1] > 0.01  # noqa: PLR2004 (a nose-up moment pitches the nose up)


# ------------------------------------------------------------------------------------------------
# scenario overrides reach the controller's model


def test_a_scenario_override_reaches_the_controllers_model():
    base = build.make_controller(load_scenario("scenarios/paper_case1.toml").settings).children["depth"]
    over = ["plant.overrides.M_uuds=-7.0", "plant.overrides.M_qdot=-5.5"]
    sc = load_scenario("scenarios/paper_case1.toml", over)
    ctl = build.make_controller(sc.settings).children["depth"]
    p = load_vehicle_params()
    U = ctl.model.U_c
    i_eff = p.inertia_origin[1] + 5.5
    assert ctl.model.I_eff == i_eff and ctl.model.M3 == -7.0 * U**2 / i_eff
    assert base.model.M3 == p.coef["M_uuds"] * U**2 / (p.inertia_origin[1] - p.coef["M_qdot"])
    # the plant and the controller see the same model constants (reduced plant)
    plant = build.make_plant(sc.settings)
    assert plant.model == ReducedModel.from_params(plant.U_c, ctl.vehicle.params)
    # a composite's children too (study_case3: depth, heading and speed loops on the 6-DOF plant)
    sc3 = load_scenario("scenarios/study_case3_speed_loop.toml", ["plant.overrides.X_uabsu=-2.0"])
    comp = build.make_controller(sc3.settings)
    assert comp.children["speed"]._x_uu == -2.0  # noqa: PLR2004
    assert comp.vehicle.coef["X_uabsu"] == build.make_plant(sc3.settings).vehicle.coef["X_uabsu"] == -2.0  # noqa: PLR2004


# ------------------------------------------------------------------------------------------------
# a second vehicle is a folder and a descriptor


def test_the_test_vehicles_numbers_take_effect_everywhere():
    v = load_vehicle(TEST_VEHICLE)
    assert (v.name, v.body, v.trim_keyframe) == ("remus_test", "testsub", "cruise")
    assert v.actuators == ("elevator", "yaw_fin", "prop")
    assert (v.nominal_thrust, v.fin_limit, v.thrust_limits, v.trim_speed) == (5.0, 0.35, (0.0, 12.0), 1.7568)
    # the plant: starts at its trim speed with its nominal thrust, clamps to its limits
    plant = Mujoco6DOF(vehicle=v)
    s = plant.reset()
    assert s.nu.tolist() == [1.7568, 0, 0, 0, 0, 0] and plant.applied_command == Command(0.0, 0.0, 5.0)
    assert plant.fin_limit == 0.35  # noqa: PLR2004
    plant.advance(0.1, Command(1.0, -1.0, 50.0))
    assert plant.applied_command == Command(0.35, -0.35, 12.0)
    # its fin moment: M_uu_ds u^2 delta_s with its own M_uu_ds (-7.5) at the applied 0.35 rad
    parts = plant.hydro_parts()
    u = plant.state.nu[0]
    assert parts["fins"][4] == pytest.approx(-7.5 * u * abs(u) * 0.35, rel=1e-9)
    # the rendered fins are its fin bodies, turned to its clamped angles
    for (body, quat), fin in zip(plant.physics.fin_quaternions(0.35, -0.35), v.fins):
        assert mujoco.mj_id2name(plant.model, mujoco.mjtObj.mjOBJ_BODY, body) == fin.body
        np.testing.assert_allclose(plant.model.body_quat[body], quat, rtol=0, atol=1e-16)
    with render.VehicleRenderer(64, 48, vehicle=v) as r:
        r.set_pose((0, 0, 5), (0, 0, 0), delta_s=0.3)
        names = {mujoco.mj_id2name(r.model, mujoco.mjtObj.mjOBJ_BODY, b) for b, *_ in r.physics.fins}
        assert names == {f.body for f in v.fins}
        top = mujoco.mj_name2id(r.model, mujoco.mjtObj.mjOBJ_BODY, "elevator_port")
        np.testing.assert_allclose(r.model.body_quat[top], [math.cos(0.15), 0, math.sin(0.15), 0], atol=1e-15)
    # the controllers' model and nominal thrust
    ctl = make_controller("atsmc_ndo", vehicle=v)
    assert ctl.model.M3 == -7.5 * ctl.model.U_c**2 / ctl.model.I_eff and ctl._thrust == 5.0  # noqa: PLR2004
    comp = make_composite("pid_depth", "heading_pd", None, vehicle=v)
    assert comp.step(_meas(), _ref()).thrust == 5.0  # noqa: PLR2004 (no speed loop: the vehicle's nominal)
    # the dm_env's limits, reset and nominal command
    env = make_environment(vehicle=v, control_period=0.05, time_limit=0.1)
    spec = env.action_spec()
    np.testing.assert_array_equal(spec.maximum, [0.35, 0.35, 12.0])
    ts = env.reset()
    np.testing.assert_array_equal(ts.observation["body_velocity"], [1.7568, 0, 0])
    np.testing.assert_array_equal(env.physics.data.ctrl, [0.0, 0.0, 5.0])
    # the reduced plant
    red = Reduced3(vehicle=v)
    assert red.model.M3 == -7.5 * red.U_c**2 / red.model.I_eff and red.applied_command.thrust == 5.0  # noqa: PLR2004


def _meas():
    from auv_env.core.contracts import Measurement

    return Measurement(0.0, 5.0, 0.0, 0.0, 0.0, 0.0, 1.7568, 0.0, 0.0, 0.0, 0.0, 0.0)


def _ref():
    from auv_env.core.contracts import Reference

    return Reference(depth=5.0)


def test_the_guide_example_flies_the_test_vehicle():
    guide = (pathlib.Path(__file__).parent.parent / "docs" / "guide" / "vehicle.md").read_text()
    section = guide.split("## Vehicles: the descriptor")[1].split("\n## ")[0]
    block = section.split("```python\n")[1].split("```")[0]
    ns: dict = {}
    exec(compile(block.replace("print(", "(lambda *a: a)("), "docs/guide/vehicle.md", "exec"), ns)
    assert ns["plant"].applied_command == Command(0.35, 0.0, 5.0)
    assert ns["controller"].step(_meas(), _ref()).thrust == 5.0  # noqa: PLR2004


def test_a_vehicle_read_again_sees_its_edited_files_and_shares_nothing_mutable(tmp_path):
    """load_vehicle parses a vehicle once per content: an edit is seen, a caller's change is its own."""
    import shutil

    folder = tmp_path / "v"
    shutil.copytree(pathlib.Path(__file__).parent / "vehicles" / "remus_test", folder)
    first = load_vehicle(folder)
    again = load_vehicle(folder)
    assert again.params.coef == first.params.coef and again.params.coef is not first.params.coef
    first.params.coef["X_prop"] = -1.0  # a caller's own copy: nothing cached changes
    first.params.r_G[:] = 9.0
    third = load_vehicle(folder)
    assert third.params.coef["X_prop"] == again.params.coef["X_prop"] != -1.0
    np.testing.assert_array_equal(third.params.r_G, again.params.r_G)
    mjcf = folder / again.mjcf.name
    old = again.params.mass
    mjcf.write_text(mjcf.read_text().replace(f'mass="{old:g}"', 'mass="31.5"', 1))  # same size or not
    assert load_vehicle(folder).params.mass == 31.5
    mjcf.write_text(mjcf.read_text().replace('mass="31.5"', f'mass="{old:g}"', 1))
    assert load_vehicle(folder).params.mass == old


def test_vehicle_of_reads_a_changed_vehicle_again_and_gives_each_caller_its_own(tmp_path):
    """vehicle_of keeps what it read per setting and overrides, checked against the files' stamps."""
    import os
    import shutil

    from auv_env.core import paths
    from auv_env.core.vehicle import vehicle_of

    folder = tmp_path / "veh"
    shutil.copytree(paths.models_dir() / "remus100", folder)
    settings = {"plant": {"vehicle": str(folder), "overrides": {}}, "actuators": {"fin_limit": 0.2}}
    first = vehicle_of(settings)
    assert first.params.coef["fin_limit"] == 0.2
    first.params.coef["fin_limit"] = 9.0  # a caller's change stays its own
    again = vehicle_of(settings)
    assert again.params.coef["fin_limit"] == 0.2 and again.name == first.name
    desc = folder / "vehicle.toml"
    text = desc.read_text()
    desc.write_text(text.replace(f'name = "{first.name}"', 'name = "renamed"', 1))
    st = desc.stat()
    os.utime(desc, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))  # a later time, whatever the clock's grain
    assert vehicle_of(settings).name == "renamed"


def test_vehicle_of_within_files_pinned_reads_the_files_once_and_still_gives_copies(tmp_path, monkeypatch):
    """Inside files_pinned, vehicle_of checks the files' stamps once per vehicle, not per call."""
    import os
    import shutil

    from auv_env.core import paths
    from auv_env.core import vehicle as vehicle_mod

    folder = tmp_path / "veh"
    shutil.copytree(paths.models_dir() / "remus100", folder)
    settings = {"plant": {"vehicle": str(folder), "overrides": {}}, "actuators": {"fin_limit": 0.2}}
    stamps = []
    real = vehicle_mod._stamp
    monkeypatch.setattr(vehicle_mod, "_stamp", lambda v: stamps.append(v.name) or real(v))
    vehicle_mod.vehicle_of(settings)  # read and cached: stamped once
    assert len(stamps) == 1
    with vehicle_mod.files_pinned():
        first = vehicle_mod.vehicle_of(settings)  # checked once against the files
        with vehicle_mod.files_pinned():  # nested: the outer block's
            inner = [vehicle_mod.vehicle_of(settings) for _ in range(5)]
        desc = folder / "vehicle.toml"
        desc.write_text(desc.read_text().replace(f'name = "{first.name}"', 'name = "renamed"', 1))
        st = desc.stat()
        os.utime(desc, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
        during = vehicle_mod.vehicle_of(settings)
    assert len(stamps) == 2
    assert during.name == first.name  # the files as the block first read them
    first.params.coef["fin_limit"] = 9.0  # each caller's copy is its own
    assert all(v.params.coef["fin_limit"] == 0.2 for v in inner)
    assert during.params.coef["fin_limit"] == 0.2
    # shared: the kept vehicle itself (for readers), the one a copy is made from, in a block and out
    with vehicle_mod.files_pinned():
        kept = vehicle_mod.vehicle_of(settings, shared=True)
        assert vehicle_mod.vehicle_of(settings, shared=True) is kept
        copy = vehicle_mod.vehicle_of(settings)
    assert copy is not kept and copy.params.coef == kept.params.coef
    assert copy.params.coef is not kept.params.coef
    assert vehicle_mod.vehicle_of(settings, shared=True).params.coef["fin_limit"] == 0.2
    assert vehicle_mod._PINNED.get() is None
    assert vehicle_mod.vehicle_of(settings).name == "renamed"  # outside: the edit is seen


def test_a_callers_copy_of_a_vehicle_holds_the_fields_replace_gives():
    """The copy vehicle_of hands out holds every field dataclasses.replace would give it.

    Those of the vehicle and of its params; its mutable parts (coefficients, strings, arrays) its
    own, the rest shared.
    """
    import dataclasses

    from auv_env.core import vehicle as vehicle_mod

    kept = vehicle_mod.vehicle_of({"plant": {"overrides": {}}}, shared=True)
    copy = vehicle_mod.vehicle_of({"plant": {"overrides": {}}})
    ref = dataclasses.replace(kept, params=dataclasses.replace(kept.params))
    assert type(copy) is type(kept) and type(copy.params) is type(kept.params)
    assert vars(copy).keys() == vars(ref).keys() and vars(copy.params).keys() == vars(ref.params).keys()
    own = {"coef", "strings", "r_G", "r_B", "inertia_origin", "inertia_cg"}
    for f in dataclasses.fields(kept.params):
        mine, theirs = getattr(copy.params, f.name), getattr(kept.params, f.name)
        assert np.array_equal(mine, theirs) if isinstance(mine, np.ndarray) else mine == theirs, f.name
        assert (mine is not theirs) == (f.name in own), f.name
    for f in dataclasses.fields(kept):
        if f.name != "params":
            assert getattr(copy, f.name) is getattr(kept, f.name), f.name
    with pytest.raises(dataclasses.FrozenInstanceError):
        copy.params.coef = {}
