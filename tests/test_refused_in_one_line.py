"""More bad input, each refused before anything runs: exit status 2, one line naming the file, key and value.

Scenario files that are no files (a FIFO, a device) or nest thousands deep, names that are no
folder names, sweep keys past the end of a list, vehicle folders whose MJCF is malformed or
describes a vehicle that cannot fly, plugin settings out of range, a sea floor the vehicle or the
waves cannot fit above; and nothing is left behind (no output folder).
"""

from __future__ import annotations

import os
import pathlib
import shutil

import pytest
from click.testing import CliRunner

from auv_env import cli
from auv_env.core import paths

BASE = """\
name = "bad"
duration = 0.5

[plant]
kind = "{plant}"

[controller.depth]
name = "constant"
"""


def invoke(*args):
    return CliRunner().invoke(cli.main, [str(a) for a in args])


def refused(res, line, out=None):
    assert res.exit_code == 2, res.output
    assert res.output == f"error: {line}\n"
    if out is not None:
        assert not pathlib.Path(out).exists()


@pytest.mark.parametrize("verb", ["run", "sweep"])
@pytest.mark.parametrize("stem", ["..", ".hidden", "we ird;$x"])
def test_a_file_name_that_is_no_scenario_name_is_refused(tmp_path, verb, stem):
    p = tmp_path / f"{stem}.toml"
    p.write_text(BASE.format(plant="reduced3").replace('name = "bad"\n', ""))
    out = tmp_path / "o"
    refused(
        invoke(verb, p, "--out", out),
        f"{p}: no `name` key, and the file name {stem!r} is not a scenario name (letters, digits, `_`, "
        "`.`, `-`, not starting with `.`); add a `name` key",
        out,
    )


def test_the_same_file_runs_with_a_name_key(tmp_path):
    p = tmp_path / "we ird;$x.toml"
    p.write_text(BASE.format(plant="reduced3"))
    res = invoke("run", p, "--out", tmp_path / "o", "-q")
    assert res.exit_code == 0, res.output
    assert pathlib.Path(res.output.strip()).name.startswith("bad-")


@pytest.mark.parametrize(
    "table, value",
    [("grid", "[1.0, 2.0]"), ("random", '{dist = "choice", values = [1.0, 2.0]}')],
)
def test_a_sweep_key_past_the_end_of_its_list_is_refused(tmp_path, table, value):
    p = tmp_path / "s.toml"
    p.write_text(BASE.format(plant="reduced3") + f'\n[sweep.{table}]\n"initial.position[7]" = {value}\n')
    out = tmp_path / "o"
    res = invoke("sweep", p, "--out", out)
    assert res.exit_code == 2, res.output
    assert res.output.startswith(f"error: {p} [sweep]: 'initial.position[7]' = ")
    assert res.output.endswith(": index [7] is past the end of the 3-element list\n")
    assert res.output.count("\n") == 1 and not out.exists()


@pytest.mark.parametrize(
    "table, value",
    [("grid", "[1.0, 2.0]"), ("random", '{dist = "uniform", low = 0.5, high = 1.5}')],
)
def test_a_sweep_key_that_the_runs_kind_lacks_is_refused(tmp_path, table, value):
    """The default pitch moment (kind none) has no amplitudes: one line naming the key, no folder."""
    p = tmp_path / "s.toml"
    p.write_text(
        BASE.format(plant="reduced3") + f'\n[sweep.{table}]\n"disturbance.d_out.amplitudes[0]" = {value}\n'
    )
    out = tmp_path / "o"
    res = invoke("sweep", p, "--out", out)
    assert res.exit_code == 2, res.output
    assert res.output.startswith(f"error: {p} [sweep]: 'disturbance.d_out.amplitudes[0]' = ")
    assert "is not a key of this run's settings: unknown key 'disturbance.d_out.amplitudes'" in res.output
    assert res.output.count("\n") == 1 and not out.exists()


def test_a_refused_sweep_leaves_no_folder(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(BASE.format(plant="reduced3") + "\n[sweep.grid]\nduration = [1.0, -1.0]\n")
    out = tmp_path / "o"
    refused(
        invoke("sweep", p, "--out", out),
        f'{p}: sweep.grid."duration"[1] = -1.0: out of range: must be in (0, 1e+06] s',
        out,
    )


@pytest.mark.parametrize("where", ["array", "inline-table"])
def test_toml_nested_thousands_deep_is_one_line(tmp_path, where):
    p = tmp_path / "deep.toml"
    deep = "[" * 5000 + "]" * 5000 if where == "array" else "{a = " * 5000 + "1" + "}" * 5000
    p.write_text(BASE.format(plant="reduced3") + f"\n[x]\ny = {deep}\n")
    refused(
        invoke("run", p, "--out", tmp_path / "o"),
        f"{p}: not a scenario: its arrays or tables are nested too deep",
    )


def test_a_deeply_nested_set_value_is_one_line(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(BASE.format(plant="reduced3"))
    res = invoke("run", p, "--out", tmp_path / "o", "--set", "duration=" + "[" * 5000 + "]" * 5000)
    assert (
        res.exit_code == 2
        and res.output.startswith("error: --set duration=[[[[")
        and "Traceback" not in res.output
    )
    assert res.output.count("\n") == 1


@pytest.mark.parametrize("kind", ["fifo", "device"])
def test_a_scenario_that_is_no_regular_file_is_refused(tmp_path, kind):
    if kind == "fifo":
        p = tmp_path / "fifo.toml"
        os.mkfifo(p)
    else:
        p = pathlib.Path("/dev/zero")
    refused(invoke("run", p, "--out", tmp_path / "o"), f"{p}: not a regular file (a pipe, socket or device)")


# ------------------------------------------------------------------------------------------
# vehicle folders


@pytest.fixture()
def vehicle(tmp_path):
    """A copy of the shipped vehicle folder, its MJCF changed by ``edit(text) -> text``; the scenario."""

    def make(edit):
        folder = tmp_path / "vehicle"
        shutil.copytree(paths.models_dir() / "remus100", folder)
        mjcf = folder / "remus100.xml"
        mjcf.write_text(edit(mjcf.read_text()))
        p = tmp_path / "v.toml"
        p.write_text(BASE.format(plant="mujoco6dof").replace("[plant]\n", f"[plant]\nvehicle = '{folder}'\n"))
        return p, folder, mjcf

    return make


def test_a_truncated_mjcf_is_one_line_naming_the_file_and_line(tmp_path, vehicle):
    p, folder, mjcf = vehicle(lambda t: t[: len(t) // 2])
    res = invoke("run", p, "--out", tmp_path / "o")
    assert res.exit_code == 2, res.output
    head = f'error: {p}: plant.vehicle = "{folder}": {mjcf}: not valid XML ('
    assert res.output.startswith(head) and ": line " in res.output and res.output.count("\n") == 1


@pytest.mark.parametrize(
    "old, new, why",
    [
        (
            'mass="30.48"',
            'mass="-30.48"',
            "<body name='remus100'> <inertial> mass = '-30.48': must be a number > 0 [kg]",
        ),
        (
            'diaginertia="0.165290803 3.438290803 3.45"',
            'diaginertia="0.1 3.4 9"',
            "<body name='remus100'> <inertial> diaginertia = '0.1 3.4 9': must be three moments > 0 "
            "[kg m^2], each at most the sum of the other two",
        ),
        (
            'diaginertia="0.165290803 3.438290803 3.45"',
            'diaginertia="0.1 -3.4 3.45"',
            "<body name='remus100'> <inertial> diaginertia = '0.1 -3.4 3.45': must be three moments > 0 "
            "[kg m^2], each at most the sum of the other two",
        ),
    ],
    ids=["negative-mass", "inertia-triangle", "negative-moment"],
)
def test_a_vehicle_that_cannot_fly_is_refused_before_it_runs(tmp_path, vehicle, old, new, why):
    def edit(text):
        assert old in text
        return text.replace(old, new)

    p, folder, mjcf = vehicle(edit)
    res = invoke("run", p, "--out", tmp_path / "o")
    assert res.exit_code == 2, res.output
    assert res.output.startswith(f'error: {p}: plant.vehicle = "{folder}": {mjcf}: {why}')
    assert res.output.count("\n") == 1 and not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "key, value, why",
    [
        ("hull_d", "-0.191", "-0.191: must be > 0 [m] (a hull dimension)"),
        ("hull_a", "0", "0.0: must be > 0 [m] (a hull dimension)"),
        (
            "hull_panels",
            "0",
            "0.0: must be a whole number from 1 to 32 (Gauss-Legendre panels per hull segment)",
        ),
        (
            "hull_panels",
            "2.5",
            "2.5: must be a whole number from 1 to 32 (Gauss-Legendre panels per hull segment)",
        ),
        ("hull_a_offset", "5", "5.0: must be in [0, hull_a = 0.191) [m]"),
        ("hull_n", "-1", "-1.0: must be > 0 (the nose profile's exponent)"),
    ],
)
@pytest.mark.parametrize("plant", ["mujoco6dof", "reduced3"])
def test_hull_settings_out_of_the_plugins_range_are_refused(tmp_path, plant, key, value, why):
    p = tmp_path / "s.toml"
    p.write_text(BASE.format(plant=plant))
    res = invoke("run", p, "--out", tmp_path / "o", "--set", f"plant.overrides.{key}={value}")
    refused(res, f"--set plant.overrides.{key}={value}: plant.overrides.{key} = {why}", tmp_path / "o")


def test_a_thrust_conflict_is_reported_once(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(
        BASE.format(plant="mujoco6dof") + "\n[plant.overrides]\nthrust_min = 50.0\nthrust_max = 10.0\n"
    )
    refused(
        invoke("run", p, "--out", tmp_path / "o"),
        f"{p}: plant.overrides.thrust_max = 10.0: must be >= thrust_min = 50 [N]",
    )


# ------------------------------------------------------------------------------------------
# the sea floor


def test_a_floor_above_the_start_is_refused(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(
        BASE.format(plant="mujoco6dof")
        + "\n[initial]\nposition = [0.0, 0.0, 5.0]\n[environment]\nfloor_depth = 3.0\n"
    )
    refused(
        invoke("run", p, "--out", tmp_path / "o"),
        f"{p}: environment.floor_depth = 3.0: the vehicle starts below the floor "
        "(initial.position[2] = 5.0 m, depth positive down)",
    )


@pytest.mark.parametrize("kind", ["regular", "irregular"])
def test_waves_higher_than_the_water_is_deep_are_refused(tmp_path, kind):
    p = tmp_path / "s.toml"
    p.write_text(
        BASE.format(plant="mujoco6dof")
        + "\n[initial]\nposition = [0.0, 0.0, 0.5]\n[environment]\nfloor_depth = 1.0\n"
        + f'[disturbance.waves]\nkind = "{kind}"\nheight = 10.0\nperiod = 8.0\n'
    )
    refused(
        invoke("run", p, "--out", tmp_path / "o"),
        f"{p}: environment.floor_depth = 1.0: the waves are higher than the water is deep "
        "(disturbance.waves.height = 10.0 m; deep-water waves)",
    )


def test_a_floor_below_the_start_and_the_waves_is_accepted(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(
        BASE.format(plant="mujoco6dof")
        + "\n[initial]\nposition = [0.0, 0.0, 5.0]\n[environment]\nfloor_depth = 20.0\n"
    )
    res = invoke("run", p, "--out", tmp_path / "o", "-q")
    assert res.exit_code == 0, res.output
