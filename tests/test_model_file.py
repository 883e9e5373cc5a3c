"""The model file: single source of the numbers, documented, and strict about bad input."""

from __future__ import annotations

import math
import re

import mujoco
import numpy as np
import pytest

from auv_env.core import paths
from auv_env.core.vehicle import load_vehicle_params
from auv_env.sim import model as model_lib


def test_readme_parameter_table_matches_the_model_file():
    p = load_vehicle_params()
    text = (paths.models_dir() / "remus100" / "README.md").read_text()
    rows = dict(re.findall(r"^\| `(\w+)` \| ([^|]+) \|", text, flags=re.M))
    numeric = {k: v for k, v in p.coef.items()}
    assert set(numeric) <= set(rows), set(numeric) - set(rows)
    for key, value in numeric.items():
        assert float(rows[key]) == value or (math.isinf(value) and rows[key].strip() == "inf"), key


def test_trim_keyframe_is_level_at_5m_with_terminal_speed():
    m = model_lib.build_model(scene=False)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "trim"))
    np.testing.assert_allclose(d.qpos, [0, 0, -5, 0, 1, 0, 0])
    assert d.qvel[0] == pytest.approx(load_vehicle_params().nominal_speed, abs=1e-4)
    assert d.ctrl[2] == pytest.approx(load_vehicle_params()["X_prop"])


def test_gravity_and_fluid_model_are_off():
    m = model_lib.build_model(scene=True)
    assert np.all(m.opt.gravity == 0) and m.opt.density == 0 and m.opt.viscosity == 0


@pytest.mark.parametrize(
    "key, value, message",
    [
        ("Z_wdot", "abc", "config key 'Z_wdot' has malformed value 'abc' (expected a finite number)"),
        ("M_qdot", "inf", "config key 'M_qdot' has malformed value 'inf' (expected a finite number)"),
        ("fin_limit", "-0.1", "config key 'fin_limit' has malformed value '-0.1'"),
        ("terms", "drag wings", "config key 'terms' has malformed value 'drag wings'"),
        ("r_B", "0 0", "config key 'r_B' has malformed value '0 0' (expected three numbers)"),
        ("N_vdot", "2.0", "config key 'N_vdot' has malformed value '2.0' (expected a value equal to Y_rdot"),
        ("stern_actuator", "elevator", "config key 'stern_actuator' names actuator 'elevator'"),
    ],
)
def test_bad_coefficient_stops_loading_naming_the_key(key, value, message):
    with pytest.raises(ValueError) as err:
        model_lib.build_model(scene=False, overrides={key: value})
    assert message in str(err.value)


def test_missing_and_unknown_keys():
    root = model_lib.compose(scene=False)
    model_lib.plugin_config(root)["M_uq"].remove()
    with pytest.raises(ValueError, match=re.escape("missing config key 'M_uq' (expected a number)")):
        model_lib.compile_model(root)
    with pytest.raises(KeyError, match="unknown vehicle parameter 'M_wings'"):
        model_lib.compose(scene=False, overrides={"M_wings": 1.0})


def test_unlimited_fins_accept_inf():
    m = model_lib.build_model(scene=False, overrides={"fin_limit": math.inf})
    d = mujoco.MjData(m)
    d.ctrl[:] = (1.0, -1.0, 3.86)
    mujoco.mj_forward(m, d)
    adr = m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "hydro_parts")]
    np.testing.assert_allclose(d.sensordata[adr + 48 : adr + 51], (1.0, -1.0, 3.86))
