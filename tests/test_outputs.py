"""Result files: atomic writes, summary.json content, timeseries.parquet columns, sweep summary."""

from __future__ import annotations

import hashlib
import json
import math
import os
import pathlib
import subprocess
import sys
import time

import numpy as np
import pyarrow.parquet as pq
import pytest
from scenario_texts import REDUCED3_SINE_TRACKING

from auv_env.core.files import atomic_write_json
from auv_env.core.jsonvalues import from_json_float, to_json
from auv_env.runs import batch, outputs
from auv_env.scenario import loads_scenario, single_run

SCENARIO = f"""\
name = "out"
duration = 1.0
seed = 5

{REDUCED3_SINE_TRACKING}
[controller.depth]
name = "atsmc_ndo"
"""

REQUIRED_COLUMNS = (
    "t",
    "x",
    "y",
    "z",
    "phi",
    "theta",
    "psi",
    "u",
    "v",
    "w",
    "p",
    "q",
    "r",
    "delta_s",
    "delta_r",
    "thrust",
    "delta_s_cmd",
    "delta_r_cmd",
    "thrust_cmd",
    "z_ref",
    "d_out",
)


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("out")
    spec = single_run(loads_scenario(SCENARIO, "out.toml"))
    summary = batch.execute(spec, str(out))
    return out / spec.run_id, spec, summary


def test_run_files_and_no_temporaries(run_folder):
    folder, spec, _ = run_folder
    assert sorted(p.name for p in folder.iterdir()) == ["summary.json", "timeseries.parquet"]
    assert folder.name == spec.run_id


def test_timeseries_holds_every_column(run_folder):
    folder, _, _ = run_folder
    table = pq.read_table(folder / "timeseries.parquet")
    names = table.column_names
    for c in REQUIRED_COLUMNS:
        assert c in names
    assert any(n.startswith("ctrl.") for n in names)
    assert "ctrl.depth.D_out_hat" in names and "ctrl.depth.S1" in names
    assert any(n.startswith("hydro.") for n in names)
    assert table.num_rows == 100  # 1 s at the controller's 0.01 s
    assert table.schema.metadata[b"run_id"] == folder.name.encode()
    cols = outputs.read_timeseries(folder)
    np.testing.assert_allclose(cols["t"], np.arange(100) * 0.01, rtol=0, atol=1e-12)
    assert cols["z"][0] == 4.0 and cols["z_ref"][0] == 5.0


def test_summary_json(run_folder):
    folder, spec, summary = run_folder
    data = json.loads((folder / "summary.json").read_text())
    assert data == to_json(summary)
    assert set(data) == {
        "run_id",
        "scenario",
        "source",
        "status",
        "verdict",  # issue 10: the control verdict beside the status
        "error",
        "failed_at",
        "seed",
        "wall_time_s",
        "real_time_factor",
        "metrics",
        "swept",
        "versions",
        "timeseries",
        "overrides",  # what the command line set (--set, --runs)
        "flags",  # warnings beside the verdict (fin demand, metrics left out)
        "settings",
        "files",
    }
    ts = folder / "timeseries.parquet"
    assert data["files"] == {
        "timeseries.parquet": {
            "size": ts.stat().st_size,
            "sha256": hashlib.sha256(ts.read_bytes()).hexdigest(),
        }
    }
    assert data["run_id"] == spec.run_id and data["scenario"] == "out" and data["source"] == "out.toml"
    assert data["status"] == "ok" and data["error"] is None and data["failed_at"] is None
    assert data["seed"] == 5
    assert data["wall_time_s"] > 0 and data["real_time_factor"] > 0
    assert set(data["versions"]) == {"auv-testbed", "mujoco", "numpy", "python"}
    assert data["versions"]["numpy"] == np.__version__
    assert data["timeseries"] == "timeseries.parquet"
    assert data["settings"]["actuators"]["fin_limit"] == "inf"  # JSON has no inf
    for key in (
        "rms_depth_error",
        "max_depth_error",
        "max_abs_delta_s",
        "saturation_fraction",
        "chattering_index",
    ):
        assert key in data["metrics"]
    assert data["metrics"]["rms_depth_error_late"] is None  # NaN (no sample after 60 s) -> null
    assert outputs.read_summary(folder) == data


def test_to_json_maps_non_finite_numbers():
    assert to_json(
        {
            "a": math.inf,
            "b": -math.inf,
            "c": math.nan,
            "d": np.float64(1.5),
            "e": [np.int64(2), (1.0,)],
            "f": np.bool_(True),
        }
    ) == {"a": "inf", "b": "-inf", "c": None, "d": 1.5, "e": [2, [1.0]], "f": True}
    assert from_json_float(None) != from_json_float(None)  # NaN
    assert from_json_float("inf") == math.inf


def test_atomic_write_replaces_and_leaves_no_temporary(tmp_path):
    p = tmp_path / "a" / "f.json"
    atomic_write_json(p, {"x": 1})
    atomic_write_json(p, {"x": 2})
    assert json.loads(p.read_text()) == {"x": 2}
    assert sorted(os.listdir(p.parent)) == ["f.json"]


def test_a_failed_write_leaves_the_old_file(tmp_path):
    p = tmp_path / "f.json"
    atomic_write_json(p, {"x": 1})
    with pytest.raises(TypeError):
        atomic_write_json(p, {"x": object()})
    assert json.loads(p.read_text()) == {"x": 1}
    assert sorted(os.listdir(tmp_path)) == ["f.json"]


def test_stale_temporaries_are_removed_but_live_ones_kept(tmp_path):
    run = tmp_path / "r-1"
    run.mkdir()
    dead = run / ".timeseries.parquet.999999999.tmp"
    dead.write_bytes(b"half")
    top = tmp_path / ".summary.parquet.999999998.tmp"
    top.write_bytes(b"half")
    live = run / f".summary.json.{os.getppid()}.tmp"  # the parent process is alive
    live.write_bytes(b"half")
    removed = outputs.remove_stale_temporaries(tmp_path)
    assert sorted(p.name for p in removed) == sorted([dead.name, top.name])
    assert not dead.exists() and not top.exists() and live.exists()


def test_stale_temporaries_of_the_named_run_folders_only(tmp_path):
    # a sweep that ends looks into the folders of its runs that did not end ok (and the top level)
    stale = {}
    for name in ("r-1", "r-2"):
        (tmp_path / name).mkdir()
        stale[name] = tmp_path / name / ".failed.json.999999999.tmp"
        stale[name].write_bytes(b"half")
    top = tmp_path / ".r-3.999999998.tmp"
    top.mkdir()
    removed = outputs.remove_stale_temporaries(tmp_path, ["r-1", "missing"])
    assert sorted(p.name for p in removed) == sorted([stale["r-1"].name, top.name])
    assert not stale["r-1"].exists() and stale["r-2"].exists() and not top.exists()
    assert outputs.remove_stale_temporaries(tmp_path) == [stale["r-2"]]


def test_read_summary_refuses_incomplete_runs(tmp_path):
    assert outputs.read_summary(tmp_path / "missing") is None
    (tmp_path / "summary.json").write_text("{not json")
    assert outputs.read_summary(tmp_path) is None
    (tmp_path / "summary.json").write_text(json.dumps({"run_id": "x"}))
    assert outputs.read_summary(tmp_path) is None
    (tmp_path / "summary.json").write_text(json.dumps({"run_id": "x", "status": "failed"}))
    assert outputs.read_summary(tmp_path) == {"run_id": "x", "status": "failed"}


def test_sweep_summary_rows(tmp_path):
    summaries = [
        {
            "run_id": "a",
            "status": "ok",
            "error": None,
            "failed_at": None,
            "seed": 1,
            "wall_time_s": 0.5,
            "real_time_factor": 200.0,
            "swept": {"controller.depth.k1": 1.0, "controller.depth.name": "smc"},
            "metrics": {"rms_depth_error": 0.1, "chattering_index": 2.0},
        },
        {
            "run_id": "b",
            "status": "failed",
            "error": "diverged",
            "failed_at": 3.25,
            "seed": 2,
            "wall_time_s": None,
            "real_time_factor": None,
            "swept": {"controller.depth.k1": 2.0, "controller.depth.name": "atsmc_ndo"},
            "metrics": {"rms_depth_error": None},
        },
    ]
    path = outputs.write_sweep_summary(tmp_path, summaries, ["controller.depth.k1", "controller.depth.name"])
    assert path == tmp_path / "summary.parquet"
    cols = outputs.read_sweep_summary(tmp_path)
    assert list(cols) == [
        "run_id",
        "status",
        "verdict",  # issue 10; summaries without one get the verdict their status implies
        "error",
        "failed_at",
        "seed",
        "wall_time_s",
        "real_time_factor",
        "controller.depth.k1",
        "controller.depth.name",
        "rms_depth_error",
        "chattering_index",
    ]
    assert list(cols["run_id"]) == ["a", "b"] and list(cols["status"]) == ["ok", "failed"]
    assert list(cols["verdict"]) == ["controlled", "diverged"]
    assert list(cols["error"]) == [None, "diverged"]
    assert cols["failed_at"][1] == 3.25 and math.isnan(cols["failed_at"][0])
    assert list(cols["controller.depth.k1"]) == [1.0, 2.0]
    assert list(cols["controller.depth.name"]) == ["smc", "atsmc_ndo"]
    assert cols["rms_depth_error"][0] == 0.1 and math.isnan(cols["rms_depth_error"][1])
    assert math.isnan(cols["chattering_index"][1])
    assert sorted(os.listdir(tmp_path)) == ["summary.parquet"]


def test_a_zombie_writer_counts_as_dead(tmp_path):
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:  # exited but not reaped: a zombie
        state = pathlib.Path(f"/proc/{child.pid}/stat").read_text().rpartition(")")[2].split()[0]
        if state == "Z":
            break
        time.sleep(0.01)
    stale = tmp_path / f".timeseries.parquet.{child.pid}.tmp"
    stale.write_bytes(b"half")
    try:
        assert outputs.remove_stale_temporaries(tmp_path) == [stale]
    finally:
        child.wait()


def test_a_sweeps_unsynced_write_is_the_same_files_without_fsync(run_folder, tmp_path, monkeypatch):
    """write_run(sync=False), as a sweep writes: the same bytes, the same manifest, no fsync."""
    folder, spec, summary = run_folder
    cols = outputs.read_timeseries(folder)
    synced = outputs.write_run(tmp_path / "a", spec.run_id, summary, cols)
    calls = []
    real = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: calls.append(fd) or real(fd))
    unsynced = outputs.write_run(tmp_path / "b", spec.run_id, summary, cols, sync=False)
    assert calls == []
    assert synced["files"] == unsynced["files"]
    for name in ("summary.json", "timeseries.parquet"):
        assert (tmp_path / "a" / spec.run_id / name).read_bytes() == (
            tmp_path / "b" / spec.run_id / name
        ).read_bytes()


def test_summary_json_is_the_json_safe_summary_one_key_a_line(run_folder):
    """summary.json's text: one top-level key a line; the plain (fast) and the converted path agree."""
    folder, _, summary = run_folder
    written = outputs.read_summary(folder)
    safe, text = outputs.summary_json(written)  # plain values: encoded as they are
    assert safe == written and json.loads(text) == written
    assert (folder / "summary.json").read_bytes() == text
    lines = text.decode().splitlines()
    assert lines[0] == "{" and lines[-1] == "}" and len(lines) == len(written) + 2
    # NaN, inf and numpy values: converted first, the same file as for their JSON-safe form
    raw = {**written, "metrics": {"a": float("nan"), "b": np.float32(0.5), "c": np.int64(3)}, "x": math.inf}
    safe, text = outputs.summary_json(raw)
    assert safe == to_json(raw) and safe["metrics"] == {"a": None, "b": 0.5, "c": 3} and safe["x"] == "inf"
    assert text == outputs.summary_json(to_json(raw))[1] and json.loads(text) == safe


def test_write_run_returns_what_summary_json_holds(run_folder, tmp_path):
    folder, spec, summary = run_folder
    cols = outputs.read_timeseries(folder)
    written = outputs.write_run(tmp_path, spec.run_id, {**summary, "failed_at": float("nan")}, cols)
    assert written == outputs.read_summary(tmp_path / spec.run_id) and written["failed_at"] is None
    ts = (tmp_path / spec.run_id / "timeseries.parquet").read_bytes()
    assert (
        written["files"]["timeseries.parquet"]
        == outputs.bytes_record(ts)
        == outputs.file_record(tmp_path / spec.run_id / "timeseries.parquet")
    )


SUMMARY_VALUES = [
    [1.0, None, 2.5], [1, 2, 3], [1, None, 3], [None, None], ["a", None, "bé"], [1, 2.5],
    [float("nan"), 1.0], [True, None], [float("inf"), None], [],
]  # fmt: skip


@pytest.mark.parametrize("values", SUMMARY_VALUES)
def test_a_summary_column_is_what_pa_array_infers(values):
    import pyarrow as pa

    got, want = outputs._column(values), pa.array(values)
    assert got.type == want.type and got.null_count == want.null_count
    assert str(got.to_pylist()) == str(want.to_pylist())  # (NaN compares unequal to itself)


def test_a_summary_column_of_mixed_kinds_raises_as_pa_array_does():
    import pyarrow as pa

    with pytest.raises(pa.ArrowTypeError):
        outputs._column(["x", True])


def test_a_sweep_writes_its_files_without_importing_pandas(tmp_path):
    """pa.array imports pandas (0.4-0.5 s a process); the run files and the sweep summary never call it."""
    code = (
        "import sys\n"
        "from auv_env.runs import engine, outputs\n"
        "from auv_env.scenario import expand, load_scenario, sweep\n"
        "scenario = load_scenario(sys.argv[2],\n"
        "                         ['duration=0.5', 'plant.timestep=0.01'])\n"
        "specs = expand(sweep.first_draws(scenario, 3))\n"
        "done = []\n"
        "def on(spec, summary, columns):\n"
        "    done.append(outputs.write_run(sys.argv[1], spec.run_id, summary, columns, sync=False))\n"
        "engine.simulate_batch(specs, on, spool=sys.argv[1])\n"
        "outputs.write_sweep_summary(sys.argv[1], done, [])\n"
        "print(len(done), 'pandas' in sys.modules)\n"
    )
    scenario = pathlib.Path(__file__).resolve().parents[1] / "scenarios" / "monte_carlo_disturbance.toml"
    cmd = [sys.executable, "-c", code, str(tmp_path), str(scenario)]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["3", "False"]


def test_summary_json_replaces_nonfinite_tokens_outside_strings_only():
    """The encoder's NaN/Infinity tokens made null/"inf"/"-inf": the file and values of the converted copy."""
    import random

    def reference(summary):  # every value converted first, then encoded
        safe = {k: to_json(v) for k, v in summary.items()}
        lines = [f"  {json.dumps(k)}: {json.dumps(v, allow_nan=False)}" for k, v in safe.items()]
        return safe, ("{\n" + ",\n".join(lines) + "\n}\n").encode()

    rng = random.Random(3)
    atoms = [math.nan, math.inf, -math.inf, 0.1, -0.0, 1e300, 3, True, None, "NaN", "x Infinity", "-Infinity"]
    atoms += ['q"\\"NaN', "é-Infinity", '"', 'NaN"NaN']  # escapes, non-ASCII, quotes in strings
    keys = ["a", "NaN", "Infinity", 'k\\"', "ü", 'x"y']

    def value(depth):
        r = rng.random()
        if depth > 3 or r < 0.4:
            return rng.choice(atoms)
        if r < 0.7:
            return [value(depth + 1) for _ in range(rng.randint(0, 4))]
        return {rng.choice(keys) + str(i): value(depth + 1) for i in range(rng.randint(0, 4))}

    for _ in range(2000):
        summary = {f"k{j}": value(0) for j in range(3)}
        assert outputs.summary_json(summary) == reference(summary), summary
    for _ in range(500):  # tables of plain values (a run's metrics): their NaN and inf converted first
        table = {rng.choice(keys) + str(i): rng.choice(atoms) for i in range(rng.randint(0, 8))}
        summary = {"metrics": table}
        assert outputs.summary_json(summary) == reference(summary), summary
    finite = {"iae": 1.5, "n": 3, "ok": True, "name": "NaN"}
    assert outputs.summary_json({"metrics": finite})[0]["metrics"] is finite  # nothing to convert: as it is
    settings = {"limits": {"run_timeout": math.inf}, "x": [-math.inf, math.nan, "NaN"], "s": "Infinity"}
    safe, text = outputs.summary_json({"settings": settings})
    line = '{"limits": {"run_timeout": "inf"}, "x": ["-inf", null, "NaN"], "s": "Infinity"}'
    assert text == b'{\n  "settings": ' + line.encode() + b"\n}\n" and safe == {"settings": json.loads(line)}


def test_a_staged_run_replaces_what_is_at_its_folder_and_a_failed_one_leaves_it(tmp_path):
    """The swap puts the staged folder at the run's folder whatever was there; a failure changes nothing."""
    import os

    import pytest

    from auv_env.runs import outputs

    def staged(final, name, fail=False):
        with outputs._staged(final) as stage:
            (stage / name).write_text(name)
            if fail:
                raise RuntimeError("stop")

    out = tmp_path / "out" / "deeper"  # not there yet: made
    final = out / "run-a"
    staged(final, "first")
    assert sorted(p.name for p in final.iterdir()) == ["first"]
    staged(final, "second")  # a run's folder: replaced whole
    assert sorted(p.name for p in final.iterdir()) == ["second"]
    with pytest.raises(RuntimeError, match="stop"):
        staged(final, "third", fail=True)
    assert sorted(p.name for p in final.iterdir()) == ["second"]
    empty = out / "run-b"
    empty.mkdir()
    staged(empty, "x")
    assert sorted(p.name for p in empty.iterdir()) == ["x"]
    a_file = out / "run-c"
    a_file.write_text("not a folder")
    staged(a_file, "y")
    assert a_file.is_dir() and sorted(p.name for p in a_file.iterdir()) == ["y"]
    target = tmp_path / "elsewhere"
    target.mkdir()
    (target / "kept").write_text("kept")
    link = out / "run-d"
    link.symlink_to(target)
    staged(link, "z")
    assert not link.is_symlink() and sorted(p.name for p in link.iterdir()) == ["z"]
    assert sorted(p.name for p in target.iterdir()) == ["kept"]  # the link's target untouched
    left = out / f".run-e.{os.getpid()}.tmp"  # a stage a killed process of this id left
    left.mkdir()
    (left / "stale").write_text("stale")
    staged(out / "run-e", "w")
    assert sorted(p.name for p in (out / "run-e").iterdir()) == ["w"]
    assert sorted(p.name for p in out.iterdir()) == ["run-a", "run-b", "run-c", "run-d", "run-e"]


def test_a_sweeps_settings_text_is_made_in_pieces_and_is_the_text_of_the_whole():
    """A sweep's summary.json: its settings' text in pieces, byte for byte the whole's.

    The pieces lie around the swept fields and the seed; the file is the text each value encoded
    whole gives.
    """
    from auv_env.runs import engine
    from auv_env.scenario import expand

    mc = pathlib.Path(__file__).resolve().parents[1] / "scenarios" / "monte_carlo_disturbance.toml"
    text = mc.read_text().replace("runs = 16", "runs = 8")
    specs = expand(loads_scenario(text, str(mc), ["duration=0.2", "plant.timestep=0.01"]))
    got = []
    engine.simulate_batch(specs, lambda spec, summary, cols: got.append(summary))
    pieced = outputs._settings_text(tuple(got[0]["swept"]))
    before = pieced.pieced
    for summary in got:
        written, data = outputs.summary_json(summary, ("settings",))
        lines = [f"  {json.dumps(k)}: {json.dumps(to_json(v), allow_nan=False)}" for k, v in summary.items()]
        assert data == ("{\n" + ",\n".join(lines) + "\n}\n").encode()
        assert "settings" not in written
    assert pieced.pieced - before == len(got) - 1
