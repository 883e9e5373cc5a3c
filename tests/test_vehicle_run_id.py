"""A vehicle given by path enters a run's id by its content, not by where its folder lies.

A scenario and a copy of ``tests/vehicles/remus_test`` in two different folders give the same run
id; a changed number in the vehicle's MJCF gives another; the default vehicle keeps its ids.
"""

from __future__ import annotations

import pathlib
import shutil

from auv_env.scenario import sweep
from auv_env.scenario.load import load_scenario
from auv_env.scenario.vehicle_defaults import content_digest

TEST_VEHICLE = pathlib.Path(__file__).parent / "vehicles" / "remus_test"
SCENARIO = (
    'name = "moved"\nduration = 1.0\n[plant]\nkind = "reduced3"\nvehicle = "remus_test"\n'
    '[controller]\nname = "atsmc_ndo_sat"\n[reference.depth]\nkind = "constant"\nvalue = 15.0\n'
)


def _copy(root: pathlib.Path) -> pathlib.Path:
    """A scenario file and a copy of the test vehicle beside it, under ``root``; the scenario's path."""
    root.mkdir(parents=True)
    shutil.copytree(TEST_VEHICLE, root / "remus_test")
    # its hull mesh is the repository's REMUS one, by a path relative to tests/vehicles/: absolute here
    xml = root / "remus_test" / "vehicle.xml"
    hull = (TEST_VEHICLE / "../../../models/remus100/assets/hull.obj").resolve()
    xml.write_text(xml.read_text().replace('"../../../models/remus100/assets/hull.obj"', f'"{hull}"'))
    path = root / "moved.toml"
    path.write_text(SCENARIO.replace('"remus_test"', '"./remus_test"'))
    return path


def test_a_copied_scenario_and_vehicle_keep_the_run_id_and_a_changed_number_changes_it(tmp_path):
    a = load_scenario(_copy(tmp_path / "a")).settings
    b_path = _copy(tmp_path / "elsewhere" / "deeper" / "b")
    b = load_scenario(b_path).settings
    assert a["plant"]["vehicle"] != b["plant"]["vehicle"]  # two absolute folders
    assert sweep.run_id(a) == sweep.run_id(b)
    # the same folder by an absolute path: the same id
    absolute = load_scenario(_copy(tmp_path / "c"), [f'plant.vehicle="{b["plant"]["vehicle"]}"']).settings
    assert sweep.run_id(absolute) == sweep.run_id(b)
    # one number of the MJCF (the body mass) changed in b's copy: another id
    xml = b_path.parent / "remus_test" / "vehicle.xml"
    text = xml.read_text()
    assert text.count('mass="30.48"') == 1
    xml.write_text(text.replace('mass="30.48"', 'mass="30.49"'))
    b2 = load_scenario(b_path).settings
    assert sweep.run_id(b2) != sweep.run_id(a)
    # the folders' digests differ by that number alone
    assert content_digest(xml.parent) != content_digest(tmp_path / "a" / "remus_test")


def test_the_digest_covers_the_descriptor_the_mjcf_and_the_scene_only(tmp_path):
    folder = tmp_path / "v"
    shutil.copytree(TEST_VEHICLE, folder)
    base = content_digest(folder)
    (folder / "README.md").write_text("notes")  # not a model file: the same digest
    assert content_digest(folder) == base
    for name in ("vehicle.toml", "vehicle.xml", "scene.xml"):
        f = folder / name
        text = f.read_text()
        f.write_text(text + "\n<!-- -->\n" if name.endswith(".xml") else text + "\n# x\n")
        assert content_digest(folder) != base, name
        f.write_text(text)
        assert content_digest(folder) == base


def test_the_default_and_named_vehicles_keep_their_ids():
    s = load_scenario("scenarios/paper_case1.toml").settings
    assert sweep.run_id(s) == "paper_case1-0fe2b1308da8"
    test = load_scenario("scenarios/paper_case1.toml", [f'plant.vehicle="{TEST_VEHICLE}"']).settings
    assert sweep.run_id(test) != "paper_case1-0fe2b1308da8"
