"""The column table (auv_env/core/columns.py) against what runs write, and the one output pipeline.

The table must describe every column of a real run's ``timeseries.parquet`` in the order the file
holds them; recordings and reports must take their groups and units from it; and the two ways a
run's files reach the disk (written where it ran from its columns, or by the Dask client from the
Parquet bytes a worker sent) must give the same files, committed summary-last.
"""

from __future__ import annotations

import json
import os
import pathlib
import signal
import subprocess
import sys
import textwrap
import time

import pyarrow.parquet as pq
import pytest
from scenario_texts import REDUCED3_SINE_TRACKING

from auv_env.core import columns
from auv_env.core.plugin import HYDRO_PARTS
from auv_env.loop import diagnostics, runner
from auv_env.runs import batch, outputs
from auv_env.scenario import load_scenario, loads_scenario, single_run
from auv_env.sim import environment
from auv_env.views import recording

ROOT = pathlib.Path(__file__).resolve().parents[1]

REDUCED3 = f"""\
name = "columns_reduced3"
duration = 0.5
seed = 3

{REDUCED3_SINE_TRACKING}
[controller.depth]
name = "atsmc_ndo"
"""


def _written_columns(spec, out: pathlib.Path) -> list[str]:
    summary = batch.execute(spec, str(out))
    assert summary["status"] == "ok", summary["error"]
    return pq.read_table(out / spec.run_id / outputs.TIMESERIES).column_names


@pytest.fixture(scope="module")
def six_dof_waves(tmp_path_factory):
    """The shipped regular-waves scenario (6-DOF, surface on), cut to 0.2 s."""
    scn = load_scenario(ROOT / "scenarios" / "waves_depth_hold.toml", ["duration=0.2"])
    return _written_columns(single_run(scn), tmp_path_factory.mktemp("waves"))


@pytest.fixture(scope="module")
def reduced3(tmp_path_factory):
    spec = single_run(loads_scenario(REDUCED3, "columns_reduced3.toml"))
    return _written_columns(spec, tmp_path_factory.mktemp("reduced3"))


def _blocks(names: list[str]) -> dict[str, list[str]]:
    """A run's columns split into the runner's blocks, each in file order (after the key, run_id)."""
    assert names[: len(columns.KEY)] == ["run_id"]
    names = names[len(columns.KEY) :]
    fixed = names[: len(columns.BASE_COLUMNS)]
    rest = names[len(columns.BASE_COLUMNS) :]
    out = {"fixed": fixed}
    for prefix in ("ctrl", "hydro", "env", "diag"):
        out[prefix] = [n for n in rest if n.split(".", 1)[0] == prefix]
    assert sum(map(len, out.values())) == len(names), "a column outside the table's blocks"
    # the blocks follow each other in the runner's order: fixed, ctrl, hydro, env, then diag
    assert rest == out["ctrl"] + out["hydro"] + out["env"] + out["diag"]
    return out


def test_six_dof_run_with_waves_writes_exactly_the_tables_columns(six_dof_waves):
    b = _blocks(six_dof_waves)
    assert tuple(b["fixed"]) == columns.BASE_COLUMNS
    # the plugin's parts, then the wave acceleration's force (a sea with waves)
    assert b["hydro"] == [c.name for c in columns.hydro_columns((*HYDRO_PARTS, "waves"))]
    assert b["env"] == [c.name for c in columns.ENV]  # the sea's columns, all nine, in order
    assert b["diag"] and set(b["diag"]) <= {c.name for c in columns.DIAG}
    assert b["diag"] == [c.name for c in columns.DIAG if c.name in b["diag"]]  # table order
    assert "ctrl.depth.D_out_hat" in b["ctrl"]
    for name in six_dof_waves:  # every column has an entry with a unit and a known group
        col = columns.lookup(name)
        assert col.group in columns.GROUPS
        assert col.unit or col.group == "controller"


def test_reduced3_run_writes_exactly_the_tables_columns(reduced3):
    b = _blocks(reduced3)
    assert tuple(b["fixed"]) == columns.BASE_COLUMNS
    parts = ("damping", "restoring", "fins")
    assert b["hydro"] == [c.name for c in columns.hydro_columns(parts)]
    assert b["env"] == [] and b["diag"] == []
    assert "ctrl.D_out_hat" in b["ctrl"] or "ctrl.depth.D_out_hat" in b["ctrl"]
    for name in reduced3:
        assert columns.lookup(name).group in columns.GROUPS
    assert columns.unit("hydro.restoring.M") == "N m" and columns.unit("hydro.fins.Z") == "N"


def test_hydro_part_docs_cover_every_plants_parts():
    from auv_env.plants.reduced3 import Reduced3

    assert set(HYDRO_PARTS) <= set(columns.HYDRO_PART_DOCS)
    assert set(Reduced3().hydro_parts()) <= set(columns.HYDRO_PART_DOCS)


def test_the_modules_that_name_columns_take_them_from_the_table():
    assert runner.BASE_COLUMNS is columns.BASE_COLUMNS
    assert environment.COLUMNS == tuple(c.name for c in columns.ENV)
    assert diagnostics.NAMES == tuple(c.name for c in columns.DIAG)
    assert not hasattr(runner, "_AXES") and not hasattr(recording, "_AXES")


def test_recording_groups_labels_and_units_are_the_tables():
    assert recording.PLOT_GROUPS == columns.plot_groups()
    grouped = [col for entries in recording.PLOT_GROUPS.values() for col, _ in entries]
    assert len(grouped) == len(set(grouped))
    for group, entries in recording.PLOT_GROUPS.items():
        for name, label in entries:
            col = columns.lookup(name)
            assert col.group == group
            assert label.endswith(f"[{col.unit}]"), (name, label)
    # every fixed column but t, x and y is in one panel (those two go to /plots/other as before)
    assert set(columns.BASE_COLUMNS) - set(grouped) == {"t", "x", "y"}
    # the labels the recordings had before the table, kept
    assert dict(recording.PLOT_GROUPS["attitude"])["psi"] == "psi (unwrapped) [rad]"
    assert dict(recording.PLOT_GROUPS["disturbance"]) == {"d_out": "D_out [N m]"}
    assert dict(recording.PLOT_GROUPS["current"])["current_d"] == "down [m/s]"


def test_units_are_si_and_consistent():
    assert columns.unit("z") == "m" and columns.unit("theta") == "rad" and columns.unit("q") == "rad/s"
    assert columns.unit("q_dot") == "rad/s^2" and columns.unit("w_dot") == "m/s^2"
    assert columns.unit("thrust") == columns.unit("thrust_cmd") == "N"
    for name in ("delta_s", "delta_r", "phi", "psi", "psi_ref"):
        assert columns.unit(name) == "rad"
    assert [columns.AXIS_UNITS[a] for a in columns.AXES] == ["N"] * 3 + ["N m"] * 3
    with pytest.raises(KeyError, match=r"column 'nonsense' is not in the column table"):
        columns.lookup("nonsense")


def test_outputs_doc_table_is_generated_from_the_table():
    doc = (ROOT / "docs" / "outputs.md").read_text(encoding="utf-8")
    assert columns.rewrite(doc) == doc, "run python -m auv_env.core.columns --write"
    for c in (*columns.KEY, *columns.BASE, *columns.ENV, *columns.DIAG):
        assert f"| `{c.name}` | {c.unit} |" in doc


# ------------------------------------------------------------------------------------------------
# one output pipeline


@pytest.fixture(scope="module")
def one_run():
    spec = single_run(loads_scenario(REDUCED3, "columns_reduced3.toml"))
    summary, cols = batch._simulate(spec)
    return spec, summary, cols


def _files(folder: pathlib.Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_written_here_or_sent_as_bytes_gives_identical_files(tmp_path, one_run):
    spec, summary, cols = one_run
    here = outputs.write_run(tmp_path / "here", spec.run_id, summary, cols)
    data = outputs.encode_timeseries(cols, spec.run_id)
    sent = outputs.write_run(tmp_path / "sent", spec.run_id, summary, None, timeseries_bytes=data)
    assert here == sent
    a, b = _files(tmp_path / "here" / spec.run_id), _files(tmp_path / "sent" / spec.run_id)
    assert sorted(a) == ["summary.json", "timeseries.parquet"]
    assert a == b  # byte for byte, summary.json included


def test_the_dask_workers_bytes_equal_the_local_files(tmp_path, one_run):
    """execute_remote (what a Dask worker runs) and execute (in process) agree on the time series."""
    spec = one_run[0]
    local = batch.execute(spec, str(tmp_path / "local"))
    [(rid, summary, data)] = batch.execute_remote([spec])
    assert rid == spec.run_id
    remote = outputs.write_run(tmp_path / "remote", rid, summary, None, timeseries_bytes=data)
    a, b = _files(tmp_path / "local" / rid), _files(tmp_path / "remote" / rid)
    assert a["timeseries.parquet"] == b["timeseries.parquet"]
    assert local["files"] == remote["files"]
    timing = ("wall_time_s", "real_time_factor")
    strip = {k: v for k, v in json.loads(a["summary.json"]).items() if k not in timing}
    assert strip == {k: v for k, v in json.loads(b["summary.json"]).items() if k not in timing}


_KILLED_WRITE = """
import os, pathlib, sys, time
sys.path.insert(0, {root!r})
from auv_env.runs import outputs
real = outputs.write_summary_file
def slow(path, text, sync=True):
    if pathlib.Path(path).name == "summary.json":
        print("staged", flush=True)
        time.sleep(60)
    return real(path, text, sync)
outputs.write_summary_file = slow
outputs.write_run(sys.argv[1], "r-1", {{"status": "ok", "run_id": "r-1"}}, {{"t": [0.0, 1.0]}})
"""


def test_a_write_killed_before_its_summary_leaves_no_run(tmp_path):
    """A writer killed (SIGKILL) while committing the summary leaves no run; a restart cleans up."""
    script = textwrap.dedent(_KILLED_WRITE.format(root=str(ROOT)))
    proc = subprocess.Popen([sys.executable, "-c", script, str(tmp_path)], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "staged"
        stage = tmp_path / f".r-1.{proc.pid}.tmp"
        assert sorted(p.name for p in stage.iterdir()) == ["timeseries.parquet"]  # data first
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert not (tmp_path / "r-1").exists()
    assert outputs.read_summary(tmp_path / "r-1") is None
    deadline = time.monotonic() + 5
    while outputs.remove_stale_temporaries(tmp_path) == [] and stage.exists() and time.monotonic() < deadline:
        time.sleep(0.05)  # the killed process may not be reaped yet
    assert list(tmp_path.iterdir()) == []


def test_a_failed_commit_keeps_the_previous_run(tmp_path, one_run, monkeypatch):
    spec, summary, cols = one_run
    outputs.write_run(tmp_path, spec.run_id, summary, cols)
    before = _files(tmp_path / spec.run_id)
    real = outputs.write_summary_file

    def failing(path, text, sync=True):
        if pathlib.Path(path).name == outputs.SUMMARY:
            raise OSError(28, "No space left on device")
        return real(path, text, sync)

    monkeypatch.setattr(outputs, "write_summary_file", failing)
    with pytest.raises(OSError, match="No space left"):
        # a new complete run (a failed one would go to failed.json beside the ok run)
        outputs.write_run(tmp_path, spec.run_id, {**summary, "wall_time_s": 1.0}, {"t": [0.0]})
    assert _files(tmp_path / spec.run_id) == before
    assert [p.name for p in tmp_path.iterdir()] == [spec.run_id]
