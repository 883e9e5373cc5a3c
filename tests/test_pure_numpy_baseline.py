"""benchmarks/pure_numpy_baseline.py: where ``--pvs DIR`` finds the Python Vehicle Simulator."""

from __future__ import annotations

import pytest

from benchmarks.pure_numpy_baseline import PACKAGE, pvs_path


def test_pvs_path_takes_a_checkout_its_src_or_the_package_folder(tmp_path):
    pkg = tmp_path / "src" / PACKAGE
    (pkg / "vehicles").mkdir(parents=True)
    (pkg / "vehicles" / "remus100.py").write_text("")
    src = str(tmp_path / "src")
    assert [pvs_path(str(d)) for d in (tmp_path, tmp_path / "src", pkg)] == [src, src, src]
    assert pvs_path(None) is None  # not given: the installed package, if any


def test_pvs_path_refuses_a_folder_without_the_vehicle(tmp_path):
    (tmp_path / PACKAGE).mkdir()
    with pytest.raises(SystemExit) as err:
        pvs_path(str(tmp_path))
    assert str(err.value) == (
        f"--pvs {tmp_path}: no {PACKAGE}/vehicles/remus100.py in it, in its src/, or as the folder itself"
    )
