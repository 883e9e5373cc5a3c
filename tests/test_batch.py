"""Batches: the same results with 1 or 2 local workers and on a real local Dask cluster.

Failing runs are recorded while the others finish; a sweep killed with SIGKILL resumes without loss.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest
from fault_fixtures import fault_plan, grid_scenario  # noqa: F401 (a fixture)
from scenario_texts import REDUCED3_SINE_TRACKING

from auv_env.core.jsonvalues import to_json
from auv_env.runs import batch, outputs
from auv_env.scenario import ScenarioError, expand, loads_scenario

SWEEP = f"""\
name = "b"
duration = 1.0

{REDUCED3_SINE_TRACKING}
[disturbance.d_out]
kind = "paper"
t_start = 0.5

[noise]
kind = "gaussian"
depth = 0.01

[controller.depth]
name = "atsmc_ndo"

[sweep.grid]
"controller.depth.k1" = [1.0, 1.4]
"plant.kind" = ["reduced3", "mujoco6dof"]
"""


def specs_of(text: str, source: str = "b.toml"):
    return expand(loads_scenario(text, source))


def read_all(out, specs):
    """Every run's (summary without timings/versions, columns) by run id."""
    res = {}
    for s in specs:
        d = out / s.run_id
        summary = json.loads((d / "summary.json").read_text())
        for k in ("wall_time_s", "real_time_factor", "versions"):
            summary.pop(k)
        res[s.run_id] = (summary, outputs.read_timeseries(d))
    return res


def assert_same(a, b):
    assert a.keys() == b.keys()
    for rid in a:
        (sa, ca), (sb, cb) = a[rid], b[rid]
        assert sa == sb
        assert ca.keys() == cb.keys()
        for k in ca:
            assert np.array_equal(ca[k], cb[k], equal_nan=True), (rid, k)


@pytest.fixture(scope="module")
def one_worker(tmp_path_factory):
    specs = specs_of(SWEEP)
    out = tmp_path_factory.mktemp("w1")
    report = batch.run_many(specs, out, workers=1, progress=False)
    return specs, out, report


def test_one_worker_runs_everything(one_worker):
    specs, out, report = one_worker
    assert len(specs) == 4
    assert report.skipped == 0 and report.failed == 0
    assert [s["run_id"] for s in report.summaries] == [s.run_id for s in specs]
    assert {s["status"] for s in report.summaries} == {"ok"}
    # the noise made each run's numbers its own
    z = [outputs.read_timeseries(out / s.run_id)["z"] for s in specs]
    assert not np.array_equal(z[0], z[2])


def test_two_workers_give_identical_results(one_worker, tmp_path):
    specs, out1, _ = one_worker
    report = batch.run_many(specs, tmp_path, workers=2, progress=False)
    assert report.failed == 0 and [s["run_id"] for s in report.summaries] == [s.run_id for s in specs]
    assert_same(read_all(out1, specs), read_all(tmp_path, specs))


def test_a_local_dask_cluster_gives_identical_results(one_worker, tmp_path, local_dask_cluster):
    specs, out1, _ = one_worker
    report = batch.run_many(specs, tmp_path, scheduler=local_dask_cluster.scheduler_address, progress=False)
    assert report.failed == 0 and [s["run_id"] for s in report.summaries] == [s.run_id for s in specs]
    assert_same(read_all(out1, specs), read_all(tmp_path, specs))


def test_complete_runs_are_skipped(one_worker):
    specs, out, first = one_worker
    before = {s.run_id: (out / s.run_id / "summary.json").stat().st_mtime_ns for s in specs}
    report = batch.run_many(specs, out, workers=2, progress=False)
    assert report.skipped == 4 and report.failed == 0
    # from the sweep index: each summary as summary.json holds it, less its settings (as the first time)
    assert all("settings" not in s for s in first.summaries)
    assert report.summaries == first.summaries
    on_disk = [outputs.read_summary(out / s.run_id) for s in specs]
    assert report.summaries == [{k: v for k, v in s.items() if k != "settings"} for s in on_disk]
    assert [s["settings"] for s in on_disk] == [json.loads(json.dumps(to_json(s.settings))) for s in specs]
    assert {s.run_id: (out / s.run_id / "summary.json").stat().st_mtime_ns for s in specs} == before


DIVERGING = """\
name = "d"
duration = 1.0

[plant]
kind = "reduced3"

[initial]
nu = [1.54, 0.0, 0.0, 0.0, 0.2, 0.0]

[controller]
name = "constant"

[sweep.grid]
"plant.overrides.M_qabsq" = [-188.0, 188.0]
"""


def test_failing_runs_are_recorded_and_the_others_finish(tmp_path, fault_plan):  # noqa: F811
    # a controller that raises (at t = 0); negative pitch damping makes a run diverge
    fault_plan.set({0.05: {"fault": "raise", "at": 0.0}})
    specs = specs_of(grid_scenario("f", [0.0, 0.05]), "f.toml") + specs_of(DIVERGING, "d.toml")
    report = batch.run_many(specs, tmp_path, workers=2, progress=False)
    status = {
        s["swept"].get("controller.delta_s", s["swept"].get("plant.overrides.M_qabsq")): s
        for s in report.summaries
    }
    assert report.failed == 2
    assert status[0.0]["status"] == "ok" and status[-188.0]["status"] == "ok"
    raised = status[0.05]
    assert (
        raised["status"] == "failed"
        and "ValueError" in raised["error"]
        and "injected fault" in raised["error"]
    )
    diverged = status[188.0]
    assert diverged["status"] == "failed"
    assert diverged["error"].startswith("reduced3: non-finite or diverged state at t = 0.235 s; state = ")
    assert diverged["failed_at"] == pytest.approx(0.235)
    # the failed run keeps the samples before the failure
    cols = outputs.read_timeseries(tmp_path / diverged["run_id"])
    assert 0 < len(cols["t"]) < 100 and cols["t"][-1] < diverged["failed_at"]
    for s in report.summaries:
        assert outputs.read_summary(tmp_path / s["run_id"])["status"] == s["status"]
    # started again, the failed runs are skipped, or rerun on request
    again = batch.run_many(specs, tmp_path, workers=1, progress=False)
    assert again.skipped == 4 and again.failed == 2
    rerun = batch.run_many(specs, tmp_path, workers=1, progress=False, rerun_failed=True)
    assert rerun.skipped == 2 and rerun.failed == 2


def test_a_malformed_plugin_setting_is_refused_at_load():
    # the plugin's config rules are checked in Python before anything runs (formerly a failed run)
    text = DIVERGING.replace(
        '"plant.overrides.M_qabsq" = [-188.0, 188.0]', '"plant.overrides.terms" = ["nonsense"]'
    )
    with pytest.raises(ScenarioError) as e:
        specs_of(text, "d.toml")
    assert str(e.value) == (
        'd.toml [sweep]: plant.overrides.terms = "nonsense": expected "all", "none" or names from: '
        "added_mass drag lift fins propulsion hydrostatics"
    )


def test_nan_in_a_run_is_recorded_as_failed(tmp_path, monkeypatch):
    from auv_env.scenario import build

    real_run = build.run

    def nan_run(settings, progress=None):
        result = real_run(settings)
        if settings["controller"]["depth"]["k1"] == 1.4:
            result.columns["theta"][37:] = np.nan
        return result

    monkeypatch.setattr(build, "run", nan_run)
    specs = specs_of(SWEEP.replace('"plant.kind" = ["reduced3", "mujoco6dof"]\n', ""))
    # the pool engine: the patched build.run is the one-run path's (the batch engine steps these runs itself)
    report = batch.run_many(specs, tmp_path, workers=1, progress=False, engine="pool")
    by_k1 = {s["swept"]["controller.depth.k1"]: s for s in report.summaries}
    assert by_k1[1.0]["status"] == "ok"
    assert by_k1[1.4]["status"] == "failed"
    assert by_k1[1.4]["error"] == "non-finite value in column 'theta'"
    assert by_k1[1.4]["failed_at"] == pytest.approx(0.37)


def _complete(out):
    return sorted(p.parent.name for p in out.glob("*/summary.json") if outputs.read_summary(p) is not None)


KILLER = 0.04  # the 5th of 10 runs kills the sweep's whole process group (the sweep and its workers)


def test_a_sweep_killed_with_sigkill_resumes_without_loss(tmp_path, fault_plan):  # noqa: F811
    """SIGKILL at a known point (a gate, not a timer): the 5th run kills the sweep and its workers.

    One worker and the pool engine run the grid in order, so exactly the 4 runs before the killer
    are complete when it fires; the same command then finishes the other 6, and nothing is lost.
    """
    values = [0.0, 0.01, 0.02, 0.03, KILLER, 0.05, 0.06, 0.07, 0.08, 0.09]
    scenario = tmp_path / "k.toml"
    scenario.write_text(grid_scenario("k", values, duration=20.0))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "auv_env.cli", "sweep", str(scenario), "--out", str(out), "--no-progress"]
    fault_plan.set({KILLER: {"fault": "kill_group", "at": 10.0, "times": 1}})
    proc = subprocess.Popen(
        [*cmd, "--workers", "1", "--engine", "pool"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    try:
        proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert fault_plan.tries(KILLER) == 1
    done_before = _complete(out)
    assert len(done_before) == 4
    assert not (out / "summary.parquet").exists()
    for d in out.iterdir():  # every file there is whole: summaries parse, parquet files read
        if d.is_dir():
            for f in d.iterdir():
                if f.name == "timeseries.parquet":
                    pq.read_table(f)
                elif f.name == "summary.json":
                    json.loads(f.read_text())
    res = subprocess.run([*cmd, "--workers", "2"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("10 runs: ") and "; 0 failed (4 already complete" in res.stdout
    assert len(_complete(out)) == 10
    assert list(out.glob("**/*.tmp")) == []
    cols = outputs.read_sweep_summary(out)
    assert sorted(cols["run_id"]) == _complete(out) and set(cols["status"]) == {"ok"}
    for rid in cols["run_id"]:
        assert pq.read_table(out / rid / "timeseries.parquet").num_rows == 2000


def test_progress_bar_shows_done_failed_rate_and_time_left(tmp_path, capsys):
    specs = specs_of(DIVERGING, "d.toml")
    batch.run_many(specs, tmp_path, workers=1, progress=True, progress_delay=0.0)
    err = capsys.readouterr().err
    final = err.replace("\r", "\n").strip().splitlines()[-1]
    # e.g. "runs: 100%|##########| 2/2 [00:00<00:00, 9.1run/s, 1 controlled, 0 lost, 0 surfaced, 1 diverged;
    # 1 failed]": the verdict counts beside the failures
    assert final.startswith("runs: 100%") and " 2/2 [" in final
    assert "run/s, 1 controlled, 0 lost, 0 surfaced, 1 diverged; 1 failed]" in final
    assert "<00:00" in final  # elapsed<remaining
