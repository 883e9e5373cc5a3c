"""Faults injected into sweeps: hanging, crashing and killing runs, signals, damaged files.

Every sweep here ends, and its ``summary.parquet`` equals a clean sweep's except for the runs that
are themselves at fault (recorded as failed, with their reason): infrastructure failures are
retried, hangs time out, the culprit alone is blamed. The fault-injecting controller ``faulty``
(``tests/faults/``) behaves like ``constant`` so the runs' ids and numbers match the clean sweep.
"""

from __future__ import annotations

import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from fault_fixtures import FAULTS_DIR, Plan, fault_plan, grid_scenario  # noqa: F401 (a fixture)

from auv_env.runs import batch, outputs
from auv_env.scenario import ScenarioError, expand, loads_scenario

VALUES = [0.0, 0.01, 0.02, 0.03, 0.04, 0.05]
CULPRIT = 0.02
TIMINGS = ("wall_time_s", "real_time_factor")

# engine, batch size: the pool engine one run per worker task, the pool engine with batches of 3
# (a fault then hits runs that are not to blame), and the batch engine where it exists
ENGINES = [
    pytest.param(("pool", 1), id="pool"),
    pytest.param(("pool", 3), id="pool-batches-of-3"),
    pytest.param(("batch", 3), id="batch-engine"),
]


@pytest.fixture(params=ENGINES)
def engine(request):
    name, size = request.param
    if name == "batch":
        pytest.importorskip("auv_env.runs.engine")
    return name, size


def specs():
    return expand(loads_scenario(grid_scenario("g", VALUES), "g.toml"))


def sweep(out, engine=("pool", 1), workers=2, **kw):
    name, size = engine
    report = batch.run_many(specs(), out, workers=workers, progress=False, engine=name, batch_size=size, **kw)
    outputs.write_sweep_summary(out, report.summaries, ["controller.delta_s"])
    return report


def table(out):
    """summary.parquet by column, timings left out (the only thing that differs between equal runs)."""
    return {k: v for k, v in outputs.read_sweep_summary(out).items() if k not in TIMINGS}


def assert_rows_equal(a, b, skip_ids=()):
    keep_a = [i for i, r in enumerate(a["run_id"]) if r not in skip_ids]
    keep_b = [i for i, r in enumerate(b["run_id"]) if r not in skip_ids]
    assert list(a) == list(b)
    for k in a:
        x, y = a[k][keep_a], b[k][keep_b]
        if x.dtype.kind == "f":
            assert np.array_equal(x, y, equal_nan=True), k
        else:
            assert list(x) == list(y), k


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """The sweep without faults: summary.parquet and each run's time series."""
    out = tmp_path_factory.mktemp("clean")
    with pytest.MonkeyPatch.context() as mp:
        mp.syspath_prepend(str(FAULTS_DIR))
        mp.delenv("AUV_FAULT_PLAN", raising=False)
        report = sweep(out)
    assert report.failed == 0
    return out, {s["run_id"]: outputs.read_timeseries(out / s["run_id"]) for s in report.summaries}


def culprit_id():
    return next(s.run_id for s in specs() if s.swept["controller.delta_s"] == CULPRIT)


def assert_same_series(out, clean_series, skip_ids=()):
    for rid, cols in clean_series.items():
        if rid in skip_ids:
            continue
        got = outputs.read_timeseries(out / rid)
        assert got.keys() == cols.keys()
        for k in cols:
            assert np.array_equal(got[k], cols[k], equal_nan=True), (rid, k)


@pytest.mark.parametrize("fault", ["kill", "crash"])
def test_a_worker_lost_once_is_retried_and_nothing_is_lost(tmp_path, fault_plan, clean, engine, fault):  # noqa: F811
    # SIGKILL (as the OOM killer sends) or a segmentation fault of the interpreter, on the first try
    fault_plan.set({CULPRIT: {"fault": fault, "at": 0.3, "times": 1}})
    report = sweep(tmp_path, engine)
    assert report.failed == 0 and report.skipped == 0
    assert fault_plan.tries(CULPRIT) == 2  # the fault, then a clean retry on a fresh worker
    assert_rows_equal(table(tmp_path), table(clean[0]))
    assert_same_series(tmp_path, clean[1])
    assert list(tmp_path.glob("**/*.tmp")) == []


def test_a_run_that_kills_its_worker_every_time_is_named_the_culprit(tmp_path, fault_plan, clean, engine):  # noqa: F811
    fault_plan.set({CULPRIT: {"fault": "crash", "at": 0.3}})
    report = sweep(tmp_path, engine)
    assert report.failed == 1
    bad = next(s for s in report.summaries if s["status"] == "failed")
    assert bad["run_id"] == culprit_id()
    assert bad["error"] == (
        "worker died: this run killed its worker process each of the 3 times it ran alone (killed by "
        "SIGSEGV); the run is the culprit (a crash in its controller or plant, or out of memory)"
    )
    # in a batch of several, one more try: the batch's, which does not count against its runs
    assert fault_plan.tries(CULPRIT) == 1 + batch.DEFAULT_RETRIES + (engine[1] > 1)
    # the runs that shared its batch or its worker are not blamed: the same as the clean sweep
    assert_rows_equal(table(tmp_path), table(clean[0]), skip_ids={culprit_id()})
    assert_same_series(tmp_path, clean[1], skip_ids={culprit_id()})
    # a restart keeps the verdict (the failure is the run's own)
    again = batch.run_many(specs(), tmp_path, workers=2, progress=False)
    assert again.skipped == 6 and again.failed == 1


def test_a_hanging_run_times_out_and_the_sweep_finishes(tmp_path, fault_plan, clean, engine):  # noqa: F811
    # a controller that sleeps at t = 0.3 s; with one worker, the runs after it still run
    fault_plan.set({CULPRIT: {"fault": "hang", "at": 0.3}})
    t0 = time.monotonic()
    report = sweep(tmp_path, engine, workers=1, run_timeout=2.0)
    assert time.monotonic() - t0 < 60
    assert report.failed == 1
    bad = next(s for s in report.summaries if s["status"] == "failed")
    assert bad["run_id"] == culprit_id()
    # (a runner that records a controller's exception may prefix the reason: only its text is fixed)
    assert "timeout: the run exceeded its wall-clock limit of 2 s (limits.run_timeout)" in bad["error"]
    assert bad["failed_at"] == pytest.approx(0.3)  # the simulated time it had reached
    # a timeout is the run's own failure: not retried. The batch engine takes no per-run limit: its
    # batch passes the hard deadline, and the unfinished runs are run again alone (the culprit times out)
    assert fault_plan.tries(CULPRIT) == (1 if engine[0] == "pool" else 2)
    assert_rows_equal(table(tmp_path), table(clean[0]), skip_ids={culprit_id()})
    # the timed-out run keeps its time series up to the period it hung in
    kept = outputs.read_timeseries(outputs.run_dir(tmp_path, culprit_id()))
    assert kept["t"][0] == 0.0 and kept["t"][-1] == pytest.approx(0.3 - 0.01)


def test_a_run_stuck_outside_python_is_killed_at_its_hard_deadline(tmp_path, fault_plan, clean):  # noqa: F811
    # SIGALRM blocked, as in C code that never returns: the supervisor kills the worker
    fault_plan.set({CULPRIT: {"fault": "hang_hard", "at": 0.3}})
    report = sweep(tmp_path, ("pool", 1), run_timeout=1.0)
    bad = [s for s in report.summaries if s["status"] == "failed"]
    assert [s["run_id"] for s in bad] == [culprit_id()]
    assert bad[0]["error"] == (
        "timeout: the run exceeded its wall-clock limit of 1 s (limits.run_timeout); its worker was killed"
    )
    assert_rows_equal(table(tmp_path), table(clean[0]), skip_ids={culprit_id()})


def test_a_controller_that_raises_is_recorded_with_its_reason(tmp_path, fault_plan, clean):  # noqa: F811
    fault_plan.set({CULPRIT: {"fault": "overflow", "at": 0.3}, 0.04: {"fault": "raise", "at": 0.0}})
    report = sweep(tmp_path)
    errors = {s["swept"]["controller.delta_s"]: s["error"] for s in report.summaries if s["status"] != "ok"}
    assert "OverflowError" in errors[CULPRIT] and "math range error" in errors[CULPRIT]
    assert "ValueError" in errors[0.04] and "injected fault" in errors[0.04]
    assert fault_plan.tries(CULPRIT) == 1 and fault_plan.tries(0.04) == 1


def test_damaged_runs_are_recomputed_on_restart(tmp_path, fault_plan, clean):  # noqa: F811
    sweep(tmp_path)
    ids = [s.run_id for s in specs()]
    ts = tmp_path / ids[1] / "timeseries.parquet"
    ts.write_bytes(ts.read_bytes()[:-100])  # truncated since
    (tmp_path / ids[4] / "timeseries.parquet").unlink()  # deleted since
    data = bytearray((tmp_path / ids[5] / "timeseries.parquet").read_bytes())
    data[len(data) // 2] ^= 0xFF  # same size, one byte changed
    (tmp_path / ids[5] / "timeseries.parquet").write_bytes(bytes(data))
    report = sweep(tmp_path)
    assert sorted(report.damaged) == sorted([ids[1], ids[4], ids[5]])
    assert report.skipped == 3 and report.failed == 0
    assert_rows_equal(table(tmp_path), table(clean[0]))
    assert_same_series(tmp_path, clean[1])


def test_a_run_folder_is_replaced_only_by_a_complete_run(tmp_path):
    text = grid_scenario("r", [0.0]).split("[sweep.grid]")[0].replace('"faulty"', '"constant"')
    spec = expand(loads_scenario(text, "r.toml"))[0]
    first = batch.run_many([spec], tmp_path, workers=1, progress=False).summaries[0]
    folder = tmp_path / spec.run_id
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    # a new run of the same id that cannot be written: the old folder stays as it was
    real = outputs.write_summary_file

    def failing(path, text, sync=True):
        if pathlib.Path(path).name == "summary.json":
            raise OSError(28, "No space left on device")
        return real(path, text, sync)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(outputs, "write_summary_file", failing)
        with pytest.raises(OSError):
            outputs.write_run(tmp_path, spec.run_id, first, outputs.read_timeseries(folder))
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [".lock", "index.jsonl", spec.run_id]
    # a complete new run replaces it
    forced = batch.run_many([spec], tmp_path, workers=1, progress=False, force=True)
    assert forced.skipped == 0 and outputs.verify_run(folder, outputs.read_summary(folder)) is None


def test_a_swap_killed_halfway_is_undone_on_restart(tmp_path):
    run = tmp_path / "r-1"
    run.mkdir()
    (run / "summary.json").write_text("{}")
    dead = 999999999
    os.replace(run, tmp_path / f".r-1.old.{dead}.tmp")  # killed between the two renames
    (tmp_path / f".r-2.{dead}.tmp").mkdir()  # a half-written new folder
    outputs.remove_stale_temporaries(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r-1"]
    assert (run / "summary.json").read_text() == "{}"


def test_one_sweep_per_output_folder(tmp_path, fault_plan):  # noqa: F811
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time; from auv_env.runs import outputs\n"
            "with outputs.sweep_lock(sys.argv[1]):\n    print('held', flush=True); time.sleep(60)",
            str(tmp_path),
        ],
        stdout=subprocess.PIPE,
        text=True,
        cwd=os.getcwd(),
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(outputs.FolderBusyError) as e:
            batch.run_many(specs()[:1], tmp_path, workers=1, progress=False)
        assert str(e.value).startswith(
            f"{tmp_path}: another sweep is writing into this folder (pid {holder.pid}, since "
        )
        assert str(e.value).endswith("); wait for it to finish or use another --out")
    finally:
        holder.kill()
        holder.wait()
    # the lock dies with its holder (even killed)
    with outputs.sweep_lock(tmp_path):
        pass


def test_unsafe_run_names_are_refused():
    with pytest.raises(ScenarioError) as e:
        loads_scenario(
            'name = ".."\nduration = 1.0\n[plant]\nkind = "reduced3"\n[controller]\nname = "constant"\n'
        )
    assert e.value.problems[0].startswith('<string>: name = "..": ')
    for bad in ("..", ".", ".hidden", "a/b", ""):
        with pytest.raises(ValueError, match="is not a safe folder name"):
            outputs.run_dir("/tmp", bad)


# ------------------------------------------------------------------------------------------
# signals and orphans (the CLI in a subprocess)


def _children(pid):
    """Pids whose parent is ``pid``."""
    kids = []
    for stat in pathlib.Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rpartition(")")[2].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            kids.append(int(stat.parent.name))
    return kids


def _alive(pid):
    try:
        state = pathlib.Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0]
    except OSError:
        return False
    return state != "Z"


def _start_hanging_sweep(tmp_path, plan):
    scenario = tmp_path / "g.toml"
    scenario.write_text(grid_scenario("g", VALUES))
    out = tmp_path / "out"
    plan.set({CULPRIT: {"fault": "hang", "at": 0.3}})
    cmd = [sys.executable, "-m", "auv_env.cli", "sweep", str(scenario), "--out", str(out), "--workers", "2"]
    proc = subprocess.Popen(
        [*cmd, "--no-progress", "--engine", "pool"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    deadline = time.monotonic() + 60
    # wait until the hanging run has started (its try is counted) and its worker is the one stuck
    while time.monotonic() < deadline and plan.tries(CULPRIT) == 0:
        time.sleep(0.05)
    time.sleep(0.3)  # the other worker goes on with the remaining runs
    return proc, out, cmd


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_sigterm_and_sigint_stop_the_whole_process_tree(tmp_path, fault_plan, clean, sig):  # noqa: F811
    proc, out, cmd = _start_hanging_sweep(tmp_path, fault_plan)
    try:
        workers = _children(proc.pid)
        assert proc.poll() is None and len(workers) >= 1
        os.kill(proc.pid, sig)  # the main process alone, as a batch scheduler does
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 128 + sig
    what = "terminated (SIGTERM)" if sig == signal.SIGTERM else "interrupted (SIGINT)"
    assert err.strip().splitlines()[-1] == (
        f"{what}; complete runs are kept, workers stopped (run the same command again to finish)"
    )
    deadline = time.monotonic() + 10
    while any(_alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(_alive(w) for w in workers), "orphaned workers"
    assert not (out / "summary.parquet").exists()
    assert list(out.glob("**/*.tmp")) == []
    if sig == signal.SIGINT:
        return
    # without the fault the same command finishes what is left, equal to the clean sweep
    fault_plan.set({})
    res = subprocess.run([*cmd, "--no-progress"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert_rows_equal(table(out), table(clean[0]))


def test_workers_exit_when_the_main_process_is_killed(tmp_path, fault_plan):  # noqa: F811
    proc, _, _ = _start_hanging_sweep(tmp_path, fault_plan)
    try:
        workers = _children(proc.pid)
        assert len(workers) >= 1
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        deadline = time.monotonic() + 10
        while any(_alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not any(_alive(w) for w in workers), "orphaned workers"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


# ------------------------------------------------------------------------------------------
# Dask (a local cluster on loopback)


def test_dask_retries_a_lost_worker_and_times_out_a_hang(tmp_path, fault_plan, clean, local_dask_cluster):  # noqa: F811
    fault_plan.set({0.01: {"fault": "kill", "at": 0.3, "times": 1}, CULPRIT: {"fault": "hang", "at": 0.3}})
    report = batch.run_many(
        specs(),
        tmp_path,
        scheduler=local_dask_cluster.scheduler_address,
        progress=False,
        run_timeout=5.0,
        engine="pool",  # one run per task: the try count below is exact (a batch reruns its unfinished runs)
    )
    outputs.write_sweep_summary(tmp_path, report.summaries, ["controller.delta_s"])
    bad = [s for s in report.summaries if s["status"] == "failed"]
    assert [s["run_id"] for s in bad] == [culprit_id()]
    # the run's process on the worker is stopped where it is, as on a local worker
    assert "timeout: the run exceeded its wall-clock limit of 5 s (limits.run_timeout)" in bad[0]["error"]
    assert bad[0]["failed_at"] == pytest.approx(0.3)
    assert fault_plan.tries(0.01) == 2  # killed once, then done on a fresh worker
    assert_rows_equal(table(tmp_path), table(clean[0]), skip_ids={culprit_id()})
    assert_same_series(tmp_path, clean[1], skip_ids={culprit_id()})


def test_summary_json_records_sizes_and_checksums(tmp_path, clean):
    out = clean[0]
    for d in out.iterdir():
        if d.is_dir():
            s = json.loads((d / "summary.json").read_text())
            ts = d / "timeseries.parquet"
            assert s["files"] == {"timeseries.parquet": outputs.file_record(ts)}
            assert s["files"]["timeseries.parquet"]["size"] == ts.stat().st_size


def test_the_plan_fixture_itself(tmp_path):
    plan = Plan(tmp_path)
    plan.set({0.5: {"fault": "raise"}})
    assert json.loads(plan.path.read_text()) == {"0.5": {"fault": "raise"}}
    assert plan.tries(0.5) == 0
