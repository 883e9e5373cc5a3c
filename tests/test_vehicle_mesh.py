"""A vehicle whose scene MuJoCo cannot compile (a mesh file that does not exist) is refused before running.

The check compiles the vehicle's scene as MuJoCo does, so a mesh resolves through the including
scene's ``<compiler meshdir>``: a path that exists only that way is accepted.
"""

from __future__ import annotations

import pathlib
import shutil

from click.testing import CliRunner

from auv_env import cli
from auv_env.scenario import vehicle_model

MODEL = pathlib.Path(__file__).resolve().parents[1] / "models" / "remus100"


def vehicle_copy(tmp_path: pathlib.Path, mesh: str) -> pathlib.Path:
    folder = tmp_path / "veh"
    shutil.copytree(MODEL, folder)
    xml = folder / "remus100.xml"
    xml.write_text(xml.read_text().replace('file="assets/hull.obj"', f'file="{mesh}"'))
    return folder


def scenario(tmp_path: pathlib.Path, folder: pathlib.Path) -> pathlib.Path:
    p = tmp_path / "s.toml"
    p.write_text(
        f'name = "mesh"\nduration = 0.05\n[plant]\nkind = "mujoco6dof"\nvehicle = "{folder}"\n'
        '[controller]\nname = "constant"\n'
    )
    return p


def test_a_missing_mesh_is_refused_in_one_line_naming_file_line_and_element(tmp_path):
    folder = vehicle_copy(tmp_path, "assets/nosuch.obj")
    s = scenario(tmp_path, folder)
    for verb in ("run", "sweep"):
        res = CliRunner().invoke(cli.main, [verb, str(s), "--out", str(tmp_path / "o")])
        assert res.exit_code == 2, res.output
        assert res.output == (
            f'error: {s}: plant.vehicle = "{folder}": {folder}/remus100.xml:122: '
            f'<mesh name="hull" file="assets/nosuch.obj">: no such file {folder}/assets/nosuch.obj\n'
        )
    assert not (tmp_path / "o").exists()  # refused before anything runs or is written


def test_a_mesh_found_through_the_scenes_meshdir_is_accepted(tmp_path):
    folder = vehicle_copy(tmp_path, "hull.obj")
    assert vehicle_model.compile_problem(folder) == (
        f'{folder}/remus100.xml:122: <mesh name="hull" file="hull.obj">: no such file {folder}/hull.obj'
    )
    # the including scene's compiler puts meshes in assets/: then the vehicle compiles
    scene = folder / "scene.xml"
    scene.write_text(scene.read_text().replace("<include", '<compiler meshdir="assets"/>\n  <include', 1))
    assert vehicle_model.compile_problem(folder) is None


def test_the_shipped_vehicle_compiles():
    assert vehicle_model.compile_problem(MODEL) is None
