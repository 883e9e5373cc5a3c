"""Scenario validation: every class of error with its exact message, and typed --set overrides."""

from __future__ import annotations

import math
import pathlib

import pytest

from auv_env.core import paths
from auv_env.scenario import ScenarioError, expand, load_scenario
from controllers import available_controllers

BASE = """\
duration = 2.0

[plant]
kind = "reduced3"

[controller.depth]
name = "atsmc_ndo"
"""


def write(tmp_path: pathlib.Path, text: str, name: str = "case.toml") -> pathlib.Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def problems(path: pathlib.Path, overrides: tuple[str, ...] = ()) -> list[str]:
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, overrides)
    assert str(info.value) == "\n".join(info.value.problems)
    return info.value.problems


# ------------------------------------------------------------------------------------------
# a valid file resolves to every key


def test_minimal_file_resolves_every_default(tmp_path):
    sc = load_scenario(write(tmp_path, BASE))
    s = sc.settings
    assert s["name"] == "case"  # the file's stem
    assert s["duration"] == 2.0 and s["seed"] == 0
    assert s["plant"] == {
        "kind": "reduced3",
        "vehicle": "remus100",
        "timestep": 0.005,
        "integrator": "RK4",
        "surge_speed": 1.54,
        "overrides": {},
    }
    assert s["actuators"] == {"fin_limit": 0.2374, "fin_tau": 0.0, "fin_rate": math.inf}
    assert s["initial"] == {
        "position": [0.0, 0.0, 5.0],
        "euler": [0.0, 0.0, 0.0],
        "nu": [1.5436, 0.0, 0.0, 0.0, 0.0, 0.0],
    }
    assert s["reference"] == {
        "depth": {"kind": "constant", "value": 5.0},
        "heading": {"kind": "none"},
        "speed": {"kind": "none"},
    }
    assert s["disturbance"] == {
        "d_out": {"kind": "none"},
        "current": {"kind": "none"},
        "waves": {"kind": "none"},
    }
    assert s["noise"] == {"kind": "none"}
    assert s["logging"] == {
        "hydro": True,
        "timeseries": True,
        "columns": ["all"],
        "every": 1,
        "dtype": "float64",
        "rerun": False,
        "camera_rate": 0.0,
        "camera_size": "320x240",
    }
    depth = s["controller"]["depth"]
    assert depth["name"] == "atsmc_ndo"
    assert (depth["k1"], depth["k2"], depth["K_Omega1"], depth["sample_time"]) == (1.2, 1.8, 0.5, 0.01)
    assert s["controller"]["heading"] == {"name": "none"} and s["controller"]["speed"] == {"name": "none"}
    assert sc.sweep is None


# ------------------------------------------------------------------------------------------
# each class of error


def test_unknown_key_with_did_you_mean(tmp_path):
    p = write(tmp_path, BASE + "kk1 = 1.5\n")
    assert problems(p) == [
        f"{p}: unknown key 'controller.depth.kk1' (= 1.5) for name \"atsmc_ndo\"; "
        "did you mean 'controller.depth.k1'?"
    ]


def test_unknown_top_level_key_and_the_missing_one(tmp_path):
    p = write(tmp_path, BASE.replace("duration = 2.0", "durration = 2.0"))
    assert problems(p) == [
        f"{p}: unknown key 'durration' (= 2.0); did you mean 'duration'?",
        f"{p}: missing required key 'duration' (simulated time [s])",
    ]


def test_unknown_table_with_did_you_mean(tmp_path):
    p = write(tmp_path, BASE + '[refrence.depth]\nkind = "constant"\n')
    assert problems(p) == [
        f"{p}: unknown key 'refrence' (= {{depth = {{kind = \"constant\"}}}}); did you mean 'reference'?"
    ]


def test_key_of_another_kind(tmp_path):
    p = write(
        tmp_path, BASE + '[reference.depth]\nkind = "step"\nbefore = 4.0\nafter = 5.0\namplitude = 1.5\n'
    )
    assert problems(p) == [
        f'{p}: unknown key \'reference.depth.amplitude\' (= 1.5) for kind "step"; it belongs to kind "sine"'
    ]


def test_wrong_type(tmp_path):
    p = write(tmp_path, BASE.replace("duration = 2.0", 'duration = "long"'))
    assert problems(p) == [f'{p}: duration = "long": expected a number, got a string']


def test_wrong_type_bool_is_not_a_number_and_float_is_not_an_int(tmp_path):
    p = write(tmp_path, BASE.replace("duration = 2.0", "duration = true\nseed = 1.5"))
    assert problems(p) == [
        f"{p}: duration = true: expected a number, got a boolean",
        f"{p}: seed = 1.5: expected an integer, got a number",
    ]


def test_table_expected(tmp_path):
    p = write(tmp_path, "plant = 3\n" + BASE.replace('[plant]\nkind = "reduced3"\n', ""))
    assert problems(p) == [f"{p}: plant = 3: expected a table, got an integer"]


def test_list_of_wrong_length_and_bad_element(tmp_path):
    p = write(tmp_path, BASE + '[initial]\nposition = [0.0, 4.0]\nnu = [1.5, 0.0, 0.0, 0.0, "x", 0.0]\n')
    assert problems(p) == [
        f"{p}: initial.position = [0.0, 4.0]: expected a list of 3 numbers, got 2",
        f'{p}: initial.nu = [1.5, 0.0, 0.0, 0.0, "x", 0.0]: element [4] = "x": '
        "expected a number, got a string",
    ]


def test_out_of_range(tmp_path):
    p = write(tmp_path, BASE.replace("duration = 2.0", "duration = -1.0") + "[actuators]\nfin_tau = 11.0\n")
    assert problems(p) == [
        f"{p}: duration = -1.0: out of range: must be in (0, 1e+06] s",
        f"{p}: actuators.fin_tau = 11.0: out of range: must be in [0, 10] s",
    ]


def test_nan_is_out_of_range(tmp_path):
    p = write(tmp_path, BASE + "[initial]\nposition = [0.0, 0.0, nan]\n")
    assert problems(p) == [
        f"{p}: initial.position = [0.0, 0.0, nan]: element [2] = nan: expected a finite number"
    ]


def test_not_one_of_the_choices(tmp_path):
    p = write(tmp_path, BASE.replace('kind = "reduced3"', 'kind = "reduced"'))
    assert problems(p) == [
        f'{p}: plant.kind = "reduced": must be one of "reduced3", "mujoco6dof"; did you mean "reduced3"?'
    ]


def test_unknown_controller_name(tmp_path):
    p = write(tmp_path, BASE.replace('name = "atsmc_ndo"', 'name = "atsmc"'))
    names = ", ".join(f'"{n}"' for n in ["none", *available_controllers()])
    assert problems(p) == [
        f'{p}: controller.depth.name = "atsmc": must be one of {names}; did you mean "atsmc_ndo"?'
    ]


def test_missing_required_key(tmp_path):
    p = write(tmp_path, BASE.replace('[plant]\nkind = "reduced3"\n', "[plant]\ntimestep = 0.005\n"))
    msg = problems(p)
    assert msg == [
        f"{p}: missing required key 'plant.kind' (`reduced3`: the paper's eq. (2) (z, theta, q at "
        "constant surge speed); `mujoco6dof`: the full 6-DOF MuJoCo model)"
    ]


def test_missing_required_key_of_a_kind(tmp_path):
    p = write(tmp_path, BASE + '[reference.depth]\nkind = "sine"\noffset = 5.0\namplitude = 1.5\n')
    assert problems(p) == [
        f"{p}: missing required key 'reference.depth.period' for kind \"sine\" (period [s])"
    ]


def test_composite_needs_a_depth_controller(tmp_path):
    p = write(
        tmp_path,
        BASE.replace(
            '[controller.depth]\nname = "atsmc_ndo"\n', '[controller.heading]\nname = "heading_pd"\n'
        ),
    )
    assert problems(p) == [
        f"{p}: missing required key 'controller.depth.name' (registered controller name "
        "(`auv list controllers`), or `none`)"
    ]


def test_controller_refuses_a_setting_at_its_key_path(tmp_path):
    p = write(tmp_path, BASE + "k1 = -1.0\n")
    assert problems(p) == [f"{p}: controller.depth.k1 = -1.0: out of range: must be > 0"]


def test_sample_time_and_duration_must_fit_the_steps(tmp_path):
    p = write(tmp_path, BASE + "sample_time = 0.0075\n")
    assert problems(p) == [
        f"{p}: controller.depth.sample_time = 0.0075: must be a whole multiple of plant.timestep = 0.005 s"
    ]
    p = write(tmp_path, BASE.replace("duration = 2.0", "duration = 2.005"))
    assert problems(p) == [
        f"{p}: duration = 2.005: must be a whole number of control periods "
        "(0.01 s, the controller's sample time)"
    ]


def test_reduced_plant_has_no_fin_dynamics(tmp_path):
    p = write(tmp_path, BASE + "[actuators]\nfin_tau = 0.1\n")
    assert problems(p) == [
        f"{p}: actuators.fin_tau = 0.1: the reduced3 plant has no fin dynamics; leave it at 0.0 or use "
        'plant.kind = "mujoco6dof"'
    ]


def test_vehicle_overrides_are_checked(tmp_path):
    p = write(tmp_path, BASE + '[plant.overrides]\nM_qabq = -150.0\nB = "heavy"\nfin_limit = 0.1\n')
    assert problems(p) == [
        f"{p}: unknown key 'plant.overrides.M_qabq' (= -150.0); did you mean 'M_qabsq'?",
        f'{p}: plant.overrides.B = "heavy": expected a number, got a string',
        f"{p}: key 'plant.overrides.fin_limit' (= 0.1) cannot be overridden; set actuators.fin_limit instead",
    ]


def test_waypoints_and_ramps_are_checked_together(tmp_path):
    p = write(tmp_path, BASE + '[reference.depth]\nkind = "waypoints"\ntimes = [0.0, 10.0]\nvalues = [5.0]\n')
    assert problems(p) == [
        f"{p}: reference.depth.values = [5.0]: expected 2 numbers "
        "(one per time in reference.depth.times), got 1"
    ]
    p = write(
        tmp_path,
        BASE + '[reference.depth]\nkind = "ramp"\nstart = 4.0\nrate = 0.1\nt_start = 5.0\nt_end = 5.0\n',
    )
    assert problems(p) == [f"{p}: reference.depth.t_end = 5.0: must be after reference.depth.t_start = 5.0 s"]


def test_not_toml_and_missing_file(tmp_path):
    p = write(tmp_path, "duration = \n")
    (msg,) = problems(p)
    assert msg.startswith(f"{p}: not valid TOML: ")
    missing = tmp_path / "nope.toml"
    assert problems(missing) == [f"{missing}: no such scenario file"]


# ------------------------------------------------------------------------------------------
# --set


def test_set_values_are_typed_like_the_file(tmp_path):
    p = write(tmp_path, BASE)
    sc = load_scenario(
        p,
        (
            "duration=4",
            "seed=3",
            "actuators.fin_limit=inf",
            "initial.position=[0, 0, 4]",
            "plant.kind=mujoco6dof",
            "logging.hydro=false",
            "controller.depth.k1=1.5",
            'description="a b"',
        ),
    )
    s = sc.settings
    assert s["duration"] == 4.0 and isinstance(s["duration"], float)
    assert s["seed"] == 3 and isinstance(s["seed"], int)
    assert s["actuators"]["fin_limit"] == math.inf
    assert s["initial"]["position"] == [0.0, 0.0, 4.0]
    assert s["plant"]["kind"] == "mujoco6dof"
    assert s["logging"]["hydro"] is False
    assert s["controller"]["depth"]["k1"] == 1.5
    assert s["description"] == "a b"


def test_set_errors_name_the_override(tmp_path):
    p = write(tmp_path, BASE)
    assert problems(p, ("duration=abc",)) == [
        '--set duration=abc: duration = "abc": expected a number, got a string'
    ]
    assert problems(p, ("seed=3.5",)) == ["--set seed=3.5: seed = 3.5: expected an integer, got a number"]
    assert problems(p, ("controller.depth.k1=-2",)) == [
        "--set controller.depth.k1=-2: controller.depth.k1 = -2.0: out of range: must be > 0"
    ]
    assert problems(p, ("controller.depth.kk1=2",)) == [
        "--set controller.depth.kk1=2: unknown key 'controller.depth.kk1' (= 2) for name \"atsmc_ndo\"; "
        "did you mean 'controller.depth.k1'?"
    ]
    assert problems(p, ("nokey",)) == ["--set nokey: expected KEY=VALUE, e.g. controller.depth.k1=1.2"]
    assert problems(p, ("a..b=1",)) == [
        "--set a..b=1: 'a..b' is not a key path (dotted keys, optionally ending in [index])"
    ]
    assert problems(p, ("sweep.runs=3",)) == [
        "--set sweep.runs=3: 'sweep.runs' cannot be set; auv sweep --runs N runs the first N draws"
    ]
    assert problems(p, ("sweep.seed=3",)) == [
        "--set sweep.seed=3: 'sweep.seed' cannot be set; sweep tables are edited in the file"
    ]


def test_set_a_list_element(tmp_path):
    p = write(tmp_path, BASE + '[disturbance.d_out]\nkind = "harmonics"\n')
    sc = load_scenario(p, ("disturbance.d_out.phases[2]=0.5", "initial.position[2]=4"))
    assert sc.settings["disturbance"]["d_out"]["phases"] == [0.0, 0.0, 0.5]
    assert sc.settings["initial"]["position"] == [0.0, 0.0, 4.0]
    assert problems(p, ("initial.position[3]=1",)) == [
        "--set initial.position[3]=1: index [3] is past the end of the 3-element list"
    ]


def test_set_a_kind_drops_the_keys_of_the_old_kind(tmp_path):
    p = write(
        tmp_path, BASE + '[reference.depth]\nkind = "sine"\noffset = 5.0\namplitude = 1.5\nperiod = 20.0\n'
    )
    sc = load_scenario(p, ("reference.depth.kind=constant",))
    assert sc.settings["reference"]["depth"] == {"kind": "constant", "value": 5.0}
    sc = load_scenario(p, ("controller.depth.name=pid_depth",))
    assert sc.settings["controller"]["depth"]["name"] == "pid_depth"
    assert "k1" not in sc.settings["controller"]["depth"]


def test_set_a_whole_table(tmp_path):
    p = write(tmp_path, BASE)
    sc = load_scenario(p, ('disturbance.current={kind="constant", ned=[0.2, -0.1, 0.0]}',))
    assert sc.settings["disturbance"]["current"] == {"kind": "constant", "ned": [0.2, -0.1, 0.0]}


# ------------------------------------------------------------------------------------------
# sweep tables


def test_sweep_table_errors(tmp_path):
    p = write(
        tmp_path,
        BASE + '[sweep]\nrun = 3\n[sweep.grid]\n"controller.depth.kk1" = [1.0]\n"duration" = [-1.0]\n'
        '[sweep.random]\n"seed" = {dist = "gamma"}\n"controller.depth.k2" = {dist = "uniform", low = 1.0}\n',
    )
    assert problems(p) == [
        f"{p}: unknown key 'sweep.run' (= 3); did you mean 'sweep.runs'?",
        f"{p}: sweep.grid.\"controller.depth.kk1\": unknown key 'controller.depth.kk1'; did you mean "
        "'controller.depth.k1'?",
        f'{p}: sweep.grid."duration"[0] = -1.0: out of range: must be in (0, 1e+06] s',
        f'{p}: sweep.random."seed".dist = "gamma": must be one of "uniform", "normal", "choice"',
        f'{p}: missing required key \'sweep.random."controller.depth.k2".high\' for dist "uniform"',
    ]


def test_each_sweep_run_is_validated_before_anything_runs(tmp_path):
    p = write(tmp_path, BASE + '[sweep.grid]\n"controller.depth.k1" = [1.0, -1.0]\n')
    sc = load_scenario(p)
    with pytest.raises(ScenarioError) as info:
        expand(sc)
    assert info.value.problems == [f"{p} [sweep]: controller.depth.k1 = -1.0: out of range: must be > 0"]


# ------------------------------------------------------------------------------------------
# the shipped scenarios


SHIPPED = sorted(paths.scenarios_dir().glob("*.toml"))


def test_the_required_scenarios_are_shipped():
    names = {p.stem for p in SHIPPED}
    assert {
        "paper_case1",
        "paper_case2_smc",
        "paper_case2_no_integral",
        "paper_case1_6dof",
        "paper_case1_6dof_limited",
        "open_loop_trim",
        "monte_carlo_disturbance",
        "gain_sweep_atsmc",
    } <= names


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_shipped_scenario_validates(path):
    sc = load_scenario(path)
    runs = expand(sc)
    assert sc.name == path.stem
    assert len(runs) >= 1
    assert len({r.run_id for r in runs}) == len(runs)


def test_the_paper_scenarios_hold_the_papers_numbers():
    c1 = load_scenario(paths.scenarios_dir() / "paper_case1.toml").settings
    assert c1["plant"]["kind"] == "reduced3" and c1["plant"]["surge_speed"] == 1.54
    assert c1["actuators"]["fin_limit"] == math.inf
    assert c1["initial"]["position"][2] == 4.0 and c1["duration"] == 100.0
    assert c1["reference"]["depth"] == {
        "kind": "sine",
        "offset": 5.0,
        "amplitude": 1.5,
        "period": 20.0,
        "phase": 0.0,
    }
    assert c1["disturbance"]["d_out"] == {"kind": "paper", "scale": 1.0, "t_start": 20.0, "t_end": 40.0}
    assert c1["controller"]["depth"]["name"] == "atsmc_ndo"
    no_int = load_scenario(paths.scenarios_dir() / "paper_case2_no_integral.toml").settings
    assert no_int["controller"]["depth"]["K_Omega1"] == 0.0
    smc = load_scenario(paths.scenarios_dir() / "paper_case2_smc.toml").settings
    assert smc["controller"]["depth"]["name"] == "smc"
    lim = load_scenario(paths.scenarios_dir() / "paper_case1_6dof_limited.toml").settings
    assert lim["actuators"]["fin_limit"] == 0.2374 and lim["plant"]["kind"] == "mujoco6dof"
    assert [lim["controller"][r]["name"] for r in ("depth", "heading", "speed")] == [
        "atsmc_ndo",
        "heading_pd",
        "speed_pi",
    ]
    trim = load_scenario(paths.scenarios_dir() / "open_loop_trim.toml").settings
    assert trim["controller"]["name"] == "constant"
    assert (trim["controller"]["delta_s"], trim["controller"]["delta_r"], trim["controller"]["thrust"]) == (
        0,
        0,
        3.86,
    )
    assert trim["initial"] == {
        "position": [0.0, 0.0, 5.0],
        "euler": [0.0, 0.0, 0.0],
        "nu": [1.5436, 0.0, 0.0, 0.0, 0.0, 0.0],
    }
    assert trim["duration"] == 30.0 and trim["disturbance"]["d_out"]["kind"] == "none"
    mc = load_scenario(paths.scenarios_dir() / "monte_carlo_disturbance.toml")
    assert len(expand(mc)) >= 16 and mc.settings["plant"]["kind"] == "mujoco6dof"
