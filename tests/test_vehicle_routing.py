"""Every consumer of a scenario sees the scenario's vehicle (``plant.vehicle`` and ``plant.overrides``).

The test vehicle ``tests/vehicles/remus_test`` differs from the REMUS 100 in its nominal thrust,
fin limit, thrust_max, M_uu_ds and trim speed. The expected numbers here are read from the two
vehicles' MJCF files directly (ElementTree, not :mod:`auv_env.core.vehicle`), so a consumer that still
reads the default vehicle shows up as the REMUS 100's number. The default vehicle's numbers and run
ids are unchanged.
"""

from __future__ import annotations

import math
import pathlib
import types
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from auv_env.analysis import assumptions, report
from auv_env.core.jsonvalues import to_json
from auv_env.core.vehicle import load_vehicle
from auv_env.loop import diagnostics
from auv_env.plants import vplane
from auv_env.scenario import sweep
from auv_env.scenario.errors import ScenarioError
from auv_env.scenario.load import load_scenario
from auv_env.task import depth_task
from auv_env.views import recording

ROOT = pathlib.Path(__file__).resolve().parents[1]
TEST_VEHICLE = ROOT / "tests" / "vehicles" / "remus_test"
TEST_XML = TEST_VEHICLE / "vehicle.xml"
DEFAULT_XML = ROOT / "models" / "remus100" / "remus100.xml"


def _numbers(path: pathlib.Path, keyframe: str) -> dict[str, float]:
    """The plugin config numbers, the rigid body and the keyframe's surge speed of an MJCF file."""
    root = ET.parse(path).getroot()
    out: dict[str, float] = {}
    for c in root.iter("config"):
        try:
            out[c.get("key")] = float(c.get("value"))
        except ValueError:
            pass
    inertial = next(b.find("inertial") for b in root.iter("body") if b.find("plugin") is not None)
    mass = float(inertial.get("mass"))
    r_g = [float(v) for v in inertial.get("pos").split()]
    i_yy = float(inertial.get("diaginertia").split()[1]) + mass * (r_g[0] ** 2 + r_g[2] ** 2)
    out.update(mass=mass, z_G=r_g[2], x_G=r_g[0], I_yy_origin=i_yy)
    key = root.find(f"./keyframe/key[@name='{keyframe}']")
    out["trim_u"] = float(key.get("qvel").split()[0])  # both keyframes are level, heading north
    return out


TV = _numbers(TEST_XML, "cruise")
DV = _numbers(DEFAULT_XML, "trim")


def test_the_two_vehicles_differ_where_the_checks_look():
    # otherwise a consumer reading the wrong vehicle would pass unnoticed
    for key in ("X_prop", "fin_limit", "thrust_max", "M_uuds", "trim_u"):
        assert TV[key] != DV[key], key


def _scenario(tmp_path, vehicle: str | None, kind: str = "mujoco6dof", extra: str = "") -> pathlib.Path:
    """A scenario flying ``vehicle`` (None: the default) with the fin limit and thrust at their defaults."""
    line = "" if vehicle is None else f'vehicle = "{vehicle}"\n'
    text = (
        f'name = "route"\nduration = 1.0\n[plant]\nkind = "{kind}"\n{line}'
        '[controller]\nname = "composite"\n[controller.depth]\nname = "atsmc_ndo_sat"\n'
        '[controller.heading]\nname = "heading_pd"\n'
        '[reference.speed]\nkind = "constant"\n[reference.depth]\nkind = "constant"\nvalue = 6.0\n' + extra
    )
    path = tmp_path / f"route_{kind}_{'default' if vehicle is None else 'test'}.toml"
    path.write_text(text)
    return path


@pytest.fixture
def tv_settings(tmp_path):
    return load_scenario(_scenario(tmp_path, str(TEST_VEHICLE))).settings


@pytest.fixture
def dv_settings(tmp_path):
    return load_scenario(_scenario(tmp_path, None)).settings


def _synthetic(n: int = 200, fin: float = 0.3) -> dict[str, np.ndarray]:
    """Columns of a run (random state), the stern plane held at ``fin`` [rad]."""
    rng = np.random.default_rng(7)
    t = np.arange(n) * 0.01
    names = ("theta", "w", "q", "w_dot", "q_dot", "z_dot", "phi", "psi")
    c = {k: 0.1 * rng.standard_normal(n) for k in names}
    c.update(
        t=t,
        u=1.6 + 0.05 * rng.standard_normal(n),
        delta_s=np.full(n, fin),
        delta_s_cmd=np.full(n, fin),
        delta_r=np.zeros(n),
        thrust=np.full(n, 4.0),
        d_out=np.zeros(n),
        x=1.6 * t,
        y=np.zeros(n),
        z=6.0 + 0.01 * t,
        z_ref=np.full(n, 6.0),
    )
    return c


# ------------------------------------------------------------------------------------------------
# diagnostics and assumptions


def _q_dot_model(cols: dict[str, np.ndarray], v: dict[str, float], u_c: float) -> np.ndarray:
    """Eq. (2)'s right-hand side with the vehicle ``v``'s constants (the fin of the previous row)."""
    i_eff = v["I_yy_origin"] - v["M_qdot"]
    th, q = cols["theta"], cols["q"]
    fin = np.concatenate([[0.0], cols["delta_s"][:-1]])
    return (
        v["M_uq"] * u_c / i_eff * q
        - v["z_G"] * v["W"] / i_eff * np.sin(th)
        + v["M_uuds"] * u_c**2 / i_eff * fin
        + v["M_qabsq"] / i_eff * np.abs(q) * q
        - v["x_G"] * v["W"] / i_eff * np.cos(th)
    )


@pytest.mark.parametrize("which", ["test", "default"])
def test_diag_columns_are_the_scenarios_vehicles(which, tv_settings, dv_settings):
    settings, v = (tv_settings, TV) if which == "test" else (dv_settings, DV)
    u_c = diagnostics.settings_u_c(settings)
    assert u_c == settings["controller"]["depth"]["U_c"]  # the depth controller's model speed
    assert diagnostics.settings_fin_limit(settings) == v["fin_limit"]
    from auv_env.core.vehicle import vehicle_of

    veh = vehicle_of(settings)
    assert veh.params.mass == v["mass"] and veh.nominal_thrust == v["X_prop"]
    result = types.SimpleNamespace(columns=_synthetic(fin=0.3))
    diagnostics.attach(result, settings)
    c = result.columns
    np.testing.assert_allclose(c["diag.q_dot_model"], _q_dot_model(c, v, u_c), rtol=1e-12, atol=1e-15)
    # 0.3 rad: beyond the REMUS 100's fin limit (saturated), within the test vehicle's
    assert np.all(c["diag.fin_saturated"] == (1.0 if 0.3 >= v["fin_limit"] else 0.0))


def test_the_default_vehicles_diag_columns_are_unchanged(dv_settings):
    # attach (the scenario's vehicle) gives bit for bit what add_diagnostics gave with no vehicle
    result = types.SimpleNamespace(columns=_synthetic())
    diagnostics.attach(result, dv_settings)
    u_c, fin = diagnostics.settings_u_c(dv_settings), dv_settings["actuators"]["fin_limit"]
    old = diagnostics.add_diagnostics(_synthetic(), U_c=u_c, fin_limit=fin)
    for name in diagnostics.NAMES:
        if name in old:
            np.testing.assert_array_equal(result.columns[name], old[name], err_msg=name)


def test_a_plant_override_reaches_the_diag_model(tmp_path):
    s = load_scenario(_scenario(tmp_path, str(TEST_VEHICLE)), ["plant.overrides.M_uuds=-9.25"]).settings
    result = types.SimpleNamespace(columns=_synthetic())
    diagnostics.attach(result, s)
    c = result.columns
    expected = _q_dot_model(c, {**TV, "M_uuds": -9.25}, diagnostics.settings_u_c(s))
    np.testing.assert_allclose(c["diag.q_dot_model"], expected, rtol=1e-12, atol=1e-15)


def test_assumption_scales_and_figures_use_the_runs_vehicle(tv_settings, tmp_path, monkeypatch):
    from auv_env.core.vehicle import vehicle_of

    veh = vehicle_of(tv_settings, actuators=False)
    u_c = diagnostics.settings_u_c(tv_settings)
    cols = diagnostics.add_diagnostics(_synthetic(), U_c=u_c, vehicle=veh)
    checks, sc = assumptions.check_run(cols, U_c=u_c, vehicle=veh)
    assert sc["fin_limit"] == TV["fin_limit"]
    assert sc["fin_moment"] == pytest.approx(abs(TV["M_uuds"]) * u_c**2 * TV["fin_limit"], rel=1e-14)
    assert sc["I_eff"] == pytest.approx(TV["I_yy_origin"] - TV["M_qdot"], rel=1e-14)
    # the scale is the vehicle's own fin limit even where the scenario unbounds the fins
    unbounded = dict(tv_settings, actuators={**tv_settings["actuators"], "fin_limit": math.inf})
    assert vehicle_of(unbounded, actuators=False).fin_limit == TV["fin_limit"]
    assert vehicle_of(unbounded).fin_limit == math.inf
    # the fin panel of the figure draws the same limit
    drawn = []
    monkeypatch.setattr(assumptions.plotting, "limit_lines", lambda ax, lo, hi, *a: drawn.append((lo, hi)))
    assumptions.assumption_figure(cols, checks, tmp_path / "a.png", "t", veh.fin_limit)
    assert drawn[-1] == (-TV["fin_limit"], TV["fin_limit"])


# ------------------------------------------------------------------------------------------------
# plant.overrides checks


def test_plant_overrides_are_checked_against_the_scenarios_vehicle(tmp_path):
    # a thrust_min between the two vehicles' thrust_max: fine for the test vehicle, refused for the REMUS
    lo = 0.5 * (DV["thrust_max"] + TV["thrust_max"])
    over = [f"plant.overrides.thrust_min={lo!r}"]
    s = load_scenario(_scenario(tmp_path, str(TEST_VEHICLE)), over).settings
    assert s["plant"]["overrides"]["thrust_min"] == lo
    path = _scenario(tmp_path, None)
    with pytest.raises(ScenarioError) as e:
        load_scenario(path, over)
    why = f"plant.overrides.thrust_min = {lo!r}: must be <= thrust_max = {DV['thrust_max']:g} [N]"
    assert why in str(e.value)
    from auv_env.scenario import plant_checks

    problems: list[tuple[str, str]] = []
    add = lambda k, m: problems.append((k, m))  # noqa: E731
    plant_checks.check_overrides({"thrust_min": lo}, add, load_vehicle(TEST_VEHICLE))
    assert problems == []
    plant_checks.check_overrides({"thrust_min": lo}, add)
    assert [k for k, _ in problems] == ["plant.overrides.thrust_min"]


def test_the_inertia_check_uses_the_scenarios_rigid_body(tmp_path):
    # a copy of the test vehicle 4x as heavy: an added mass Z_wdot = 2 m makes the heave inertia
    # m - Z_wdot of the REMUS 100 (and of the test vehicle, same mass) negative, not the heavy one's
    from auv_env.scenario import plant_checks

    folder = tmp_path / "heavy"
    folder.mkdir()
    for f in ("vehicle.toml", "scene.xml", "vehicle.xml"):
        text = (TEST_VEHICLE / f).read_text().replace("../../../models", str(ROOT / "models"))
        if f == "vehicle.xml":
            text = text.replace(f'mass="{TV["mass"]:g}"', f'mass="{4 * TV["mass"]:g}"')
        (folder / f).write_text(text)
    heavy = _numbers(folder / "vehicle.xml", "cruise")
    assert heavy["mass"] == 4 * TV["mass"] and DV["mass"] == TV["mass"]
    over = {"Z_wdot": 2.0 * TV["mass"]}
    refused: list[str] = []
    plant_checks.check_overrides(over, lambda k, m: refused.append(k))
    assert refused == ["plant.overrides.Z_wdot"]
    coef = {**load_vehicle(folder).coef, **over}
    assert np.linalg.eigvalsh(plant_checks.total_inertia(coef, load_vehicle(folder)))[0] > 0
    kept: list[str] = []
    plant_checks.check_overrides(over, lambda k, m: kept.append(k), load_vehicle(folder))
    assert kept == []
    # through the scenario loader: plant.vehicle decides
    sets = [f"plant.overrides.Z_wdot={over['Z_wdot']!r}"]
    assert load_scenario(_scenario(tmp_path, str(folder)), sets).settings["plant"]["overrides"] == over
    with pytest.raises(ScenarioError, match="plant.overrides.Z_wdot = .*not be positive definite"):
        load_scenario(_scenario(tmp_path, str(TEST_VEHICLE)), sets)


# ------------------------------------------------------------------------------------------------
# the Gym environments and the depth task


def test_gym_env_bounds_and_fixed_thrust_are_the_test_vehicles(tv_settings):
    from auv_env.envs.gym_env import DepthTrackingEnv

    env = DepthTrackingEnv(tv_settings, channels="all", action_scale="physical")
    fin = TV["fin_limit"]
    np.testing.assert_array_equal(env.action_space.high, [fin, fin, TV["thrust_max"]])
    np.testing.assert_array_equal(env.action_space.low, [-fin, -fin, TV["thrust_min"]])
    np.testing.assert_array_equal(env._fixed, [[0.0, 0.0, TV["X_prop"]]])
    assert depth_task.thrust_limits(tv_settings) == (TV["thrust_min"], TV["thrust_max"])
    # channels = "depth": the heading loop flies, the thrust no loop sets is the vehicle's nominal
    env = DepthTrackingEnv(tv_settings, channels="depth", action_scale="physical")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.1]))
    assert info["applied"][2] == TV["X_prop"]
    assert env.action_space.high.tolist() == [TV["fin_limit"]]


def test_gym_env_takes_the_scenarios_overrides(tmp_path):
    from auv_env.envs.gym_env import DepthTrackingEnv

    sets = ["plant.overrides.X_prop=4.25", "plant.overrides.thrust_max=11.0"]
    s = load_scenario(_scenario(tmp_path, str(TEST_VEHICLE)), sets).settings
    env = DepthTrackingEnv(s, channels="all", action_scale="physical")
    assert env.action_space.high[2] == 11.0 and env._fixed[0, 2] == 4.25  # noqa: PLR2004
    assert depth_task.thrust_limits(s) == (TV["thrust_min"], 11.0)


def test_gym_vector_env_holds_the_test_vehicles_thrust(tv_settings):
    from auv_env.envs.gym_vector import DepthTrackingVectorEnv

    env = DepthTrackingVectorEnv(2, tv_settings, channels="depth", engine="batch", action_scale="physical")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.full((2, 1), 0.05))
    np.testing.assert_array_equal(info["applied"][:, 2], [TV["X_prop"]] * 2)
    assert env.single_action_space.high.tolist() == [TV["fin_limit"]]
    env.close()


# ------------------------------------------------------------------------------------------------
# recording and report


def test_the_report_draws_the_test_vehicles_limits(tv_settings, tmp_path):
    lim = report.run_limits(tv_settings)
    assert lim["fin_limit"] == TV["fin_limit"] and lim["thrust"] == (TV["thrust_min"], TV["thrust_max"])
    over = load_scenario(_scenario(tmp_path, str(TEST_VEHICLE)), ["plant.overrides.thrust_max=11.0"]).settings
    assert report.run_limits(over)["thrust"] == (TV["thrust_min"], 11.0)

    as_json = to_json(tv_settings)  # as a summary holds them
    assert report.run_limits(as_json)["thrust"] == (TV["thrust_min"], TV["thrust_max"])


def test_the_recording_draws_the_test_vehicle_and_its_limits(tv_settings, tmp_path, monkeypatch):
    seen = []
    real = recording.panel_ranges

    def spy(columns, **kw):
        seen.append(kw["thrust_limits"])
        return real(columns, **kw)

    monkeypatch.setattr(recording, "panel_ranges", spy)
    path = recording.write_run_recording(tmp_path, "route-test", tv_settings, _synthetic(n=20))
    assert seen == [(TV["thrust_min"], TV["thrust_max"])]
    ents = recording.entity_paths(path)
    fins = {f"/world/auv/fins/{f.body}" for f in load_vehicle(TEST_VEHICLE).fins}
    assert fins <= ents  # the test vehicle's fin bodies, turned to the logged angles
    assert not any("stern_plane" in e for e in ents)  # none of the REMUS 100's


# ------------------------------------------------------------------------------------------------
# the vertical-plane model, the policy controller


def test_vplane_model_is_the_scenarios_vehicle(tv_settings, tmp_path):
    model = vplane.model_for(tv_settings)
    assert model.params.coef["M_uuds"] == TV["M_uuds"] and model.params.coef["X_prop"] == TV["X_prop"]
    lim = vplane.limits_for(tv_settings, model.params)
    assert (lim.fin_limit, lim.thrust_max) == (TV["fin_limit"], TV["thrust_max"])
    over = load_scenario(_scenario(tmp_path, str(TEST_VEHICLE)), ["plant.overrides.M_uuds=-9.25"]).settings
    assert vplane.model_for(over).params.coef["M_uuds"] == -9.25  # noqa: PLR2004
    # the derivatives are the test vehicle's model's, not the REMUS 100's (they differ in M_uu_ds:
    # the pitch acceleration of a fin deflection)
    rng = np.random.default_rng(3)
    x = np.column_stack(
        [
            1.5 + 0.1 * rng.standard_normal(8),
            0.05 * rng.standard_normal((8, 2)),
            np.full(8, 5.0),
            0.1 * rng.standard_normal(8),
        ]
    )
    a, d = np.column_stack([np.full(8, 0.2), np.full(8, TV["X_prop"])]), np.zeros((8, 3))
    ours = model.derivatives(x, a, d)
    np.testing.assert_array_equal(
        ours, vplane.PlaneModel("mujoco6dof", load_vehicle(TEST_VEHICLE).params).derivatives(x, a, d)
    )
    assert np.all(ours[:, 2] != vplane.PlaneModel("mujoco6dof").derivatives(x, a, d)[:, 2])
    # the default vehicle keeps its numbers (no vehicle argument: as before)
    assert vplane.vehicle_for().coef["M_uuds"] == DV["M_uuds"]


def test_the_policy_controller_flies_the_scenarios_drag(tmp_path):
    from auv_env.scenario import build

    path = tmp_path / "policy.toml"
    path.write_text(
        f'name = "p"\nduration = 1.0\n[plant]\nkind = "reduced3"\nvehicle = "{TEST_VEHICLE}"\n'
        '[controller]\nname = "policy"\n[reference.speed]\nkind = "constant"\n'
    )
    from auv_env.core.contracts import Measurement, Reference

    meas = Measurement(0.0, 5.0, 0.0, 0.0, 0.0, 0.0, 1.5, 0.0, 0.0, 0.0, 0.0, 0.0)
    ref = Reference(depth=5.0, speed=2.0)
    for x_uu in (None, -3.5):
        s = load_scenario(path, [] if x_uu is None else [f"plant.overrides.X_uabsu={x_uu}"]).settings
        ctl = build.make_controller(s)
        drag = -(TV["X_uabsu"] if x_uu is None else x_uu)
        assert ctl.step(meas, ref).thrust == pytest.approx(drag * 4.0 + 10.0 * 0.5, rel=1e-14)


# ------------------------------------------------------------------------------------------------
# the default vehicle: unchanged


def test_the_default_vehicles_numbers_are_unchanged(dv_settings):
    from auv_env.envs.gym_env import DepthTrackingEnv

    assert sweep.run_id(load_scenario(ROOT / "scenarios" / "paper_case1.toml").settings) == (
        "paper_case1-0fe2b1308da8"
    )
    env = DepthTrackingEnv(dv_settings, channels="all", action_scale="physical")
    np.testing.assert_array_equal(env.action_space.high, [DV["fin_limit"], DV["fin_limit"], DV["thrust_max"]])
    np.testing.assert_array_equal(env._fixed, [[0.0, 0.0, DV["X_prop"]]])
    assert depth_task.thrust_limits(dv_settings) == (DV["thrust_min"], DV["thrust_max"])
    lim = report.run_limits(dv_settings)
    assert lim["fin_limit"] == DV["fin_limit"] and lim["thrust"] == (DV["thrust_min"], DV["thrust_max"])
    assert report.run_limits(None)["thrust"] == (DV["thrust_min"], DV["thrust_max"])
    assert recording._thrust_limits() == (DV["thrust_min"], DV["thrust_max"])
    assert vplane.model_for(dv_settings).params.coef == vplane.vehicle_for().coef


def test_the_dm_env_of_a_scenario_flies_its_vehicle(tmp_path):
    from auv_env.envs.dmenv import make_environment

    env = make_environment(scenario=_scenario(tmp_path, str(TEST_VEHICLE)), time_limit=0.1)
    spec = env.action_spec()
    np.testing.assert_array_equal(spec.maximum, [TV["fin_limit"], TV["fin_limit"], TV["thrust_max"]])
    ts = env.reset()
    np.testing.assert_array_equal(ts.observation["body_velocity"], [TV["trim_u"], 0.0, 0.0])
    np.testing.assert_array_equal(env.physics.data.ctrl, [0.0, 0.0, TV["X_prop"]])
    assert env.physics.vehicle_physics.vehicle.name == load_vehicle(TEST_VEHICLE).name


def test_auv_render_of_a_run_folder_draws_its_vehicle(tv_settings, tmp_path):
    import json

    import pyarrow as pa
    import pyarrow.parquet as pq

    from auv_env.cli.render import _columns_of
    from auv_env.runs import outputs

    run = tmp_path / "run"
    run.mkdir()
    pq.write_table(pa.table({k: pa.array(v) for k, v in _synthetic(n=10).items()}), run / outputs.TIMESERIES)
    summary = {"status": "ok", "settings": to_json(tv_settings)}
    (run / outputs.SUMMARY).write_text(json.dumps(summary))
    for source in (run, run / outputs.TIMESERIES):
        _, _, vehicle = _columns_of(source, (), None)
        assert vehicle.folder == TEST_VEHICLE.resolve() and vehicle.fin_limit == TV["fin_limit"]


@pytest.mark.parametrize("scenario", ["waves_depth_hold", "near_surface_transit"])
def test_the_wave_field_takes_the_scenarios_gravity(scenario):
    """Deep-water dispersion k = omega^2 / g with the scenario vehicle's g (an override of it too)."""
    from auv_env.sim.disturbances import make_waves

    for extra, g in ((["plant.overrides.g=9.7"], 9.7), ([], load_vehicle().coef["g"])):
        settings = load_scenario(ROOT / "scenarios" / f"{scenario}.toml", extra).settings
        comps = np.asarray(make_waves(settings).components)
        omega, k = comps[:, 1], comps[:, 2]
        assert len(k) >= 1 and np.allclose(k, omega**2 / g, rtol=1e-14, atol=0)
