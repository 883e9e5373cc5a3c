"""The sea in scenario files: keys, defaults, exact errors, events in the results (issue 11)."""

from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest

from auv_env.core import paths
from auv_env.scenario import ScenarioError, build, load_scenario, single_run
from auv_env.sim import environment

BASE = """\
duration = 2.0

[plant]
kind = "{kind}"

[controller.depth]
name = "atsmc_ndo"
"""


def _write(tmp_path: pathlib.Path, text: str) -> pathlib.Path:
    p = tmp_path / "sea.toml"
    p.write_text(text)
    return p


def _problems(path: pathlib.Path) -> list[str]:
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    return info.value.problems


def test_defaults_surface_on_no_floor_no_waves_no_surfacing(tmp_path):
    s = load_scenario(_write(tmp_path, BASE.format(kind="mujoco6dof"))).settings
    assert s["environment"] == {"surface": True, "floor_depth": math.inf, "allow_surfacing": False}
    assert s["disturbance"]["waves"] == {"kind": "none"}
    assert environment.scene_levels(s) == {"surface_depth": 0.0, "floor_depth": None}


def test_irregular_waves_resolve_every_key(tmp_path):
    text = (
        BASE.format(kind="mujoco6dof")
        + '[disturbance.waves]\nkind = "irregular"\nheight = 1.0\nperiod = 6.0\n'
    )
    w = load_scenario(_write(tmp_path, text)).settings["disturbance"]["waves"]
    assert w == {
        "kind": "irregular",
        "height": 1.0,
        "period": 6.0,
        "spectrum": "jonswap",
        "gamma": 3.3,
        "components": 32,
        "direction": 0.0,
        "seed": 0,
    }


@pytest.mark.parametrize(
    "kind, extra, message",
    [
        (
            "reduced3",
            '[disturbance.waves]\nkind = "regular"\nheight = 1.0\nperiod = 6.0\n',
            'disturbance.waves.kind = "regular": the reduced3 plant has no waves; '
            'use plant.kind = "mujoco6dof"',
        ),
        (
            "mujoco6dof",
            '[disturbance.waves]\nkind = "regular"\nheight = 1.0\nperiod = 6.0\n'
            "[environment]\nsurface = false\n",
            'disturbance.waves.kind = "regular": waves need the free surface; set environment.surface = true',
        ),
        (
            "reduced3",
            "[environment]\nfloor_depth = 20.0\n",
            "environment.floor_depth = 20.0: the reduced3 plant has no sea floor; "
            'use plant.kind = "mujoco6dof"',
        ),
        (
            "mujoco6dof",
            '[disturbance.waves]\nkind = "regular"\nperiod = 6.0\n',
            "disturbance.waves.height",
        ),
        ("mujoco6dof", "[environment]\nfloor_depth = -3.0\n", "environment.floor_depth = -3.0: out of range"),
    ],
)
def test_bad_sea_settings_give_one_line_naming_file_key_and_value(tmp_path, kind, extra, message):
    p = _write(tmp_path, BASE.format(kind=kind) + extra)
    probs = _problems(p)
    assert len(probs) == 1 and probs[0].startswith(f"{p}: ") and message in probs[0], probs


def test_plant_overrides_refuse_the_sea_keys(tmp_path):
    p = _write(tmp_path, BASE.format(kind="mujoco6dof") + '[plant.overrides]\nwaves = "none"\n')
    (msg,) = _problems(p)
    assert "plant.overrides.waves" in msg and "set disturbance.waves instead" in msg


def test_surface_float_scenario_records_broaching_and_floating():
    s = load_scenario(paths.scenarios_dir() / "surface_float.toml", ["duration=40.0"])
    result = build.run(single_run(s).settings)
    c, m = result.columns, result.metrics
    on = np.nonzero(c["env.broached"] > 0.5)[0]
    assert len(on) and c["z"][on[0]] < 0.1  # it breaks the surface near the top
    assert m["env.broached_first_t"] == pytest.approx(c["t"][on[0]])
    assert m["env.floating_time"] > 10.0 and m["env.floor_contact_time"] == 0.0
    assert math.isnan(m["env.floor_contact_first_t"])
    assert np.all(c["env.eta"] == 0.0)  # calm water


def test_floor_scenario_records_the_contact(tmp_path):
    text = (
        "duration = 20.0\n"
        '[plant]\nkind = "mujoco6dof"\n[plant.overrides]\nB = 280.0\n'
        "[initial]\nposition = [0.0, 0.0, 9.0]\nnu = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n"
        '[controller]\nname = "constant"\nsample_time = 0.1\nthrust = 0.0\n'
        "[environment]\nfloor_depth = 10.0\n"
    )
    result = build.run(single_run(load_scenario(_write(tmp_path, text))).settings)
    assert result.metrics["env.floor_contact_time"] > 5.0
    assert result.columns["z"].max() < 10.0


def test_scene_model_puts_the_seabed_at_the_floor_depth(tmp_path):
    import mujoco

    text = BASE.format(kind="mujoco6dof") + "[environment]\nfloor_depth = 12.5\n"
    m = environment.scene_model(load_scenario(_write(tmp_path, text)).settings)
    assert environment.floor_depth(m) == 12.5
    gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, environment.SURFACE_GEOM)
    assert m.geom_pos[gid][2] == environment.SURFACE_DEPTH
