"""Nothing already computed is lost, whatever the input or the fault.

Limits too long for the OS timers, a failed rerun of a complete run, a disk that fills before or
during a sweep: the complete results stay as they were, the failure is reported in one line with
its exit status (2 bad input, 3 infrastructure), and a plain re-run finishes what was left.
"""

from __future__ import annotations

import errno
import json
import os
import pathlib
import subprocess
import uuid

import pytest
from click.testing import CliRunner
from fault_fixtures import Plan, fault_plan, grid_scenario  # noqa: F401 (a fixture)

from auv_env import cli
from auv_env.runs import batch, outputs
from auv_env.runs import index as run_index
from auv_env.runs.interrupts import WriteFailed
from auv_env.scenario import expand, loads_scenario

VALUES = [0.0, 0.01, 0.02, 0.03]


def specs(values=VALUES, extra=""):
    return expand(loads_scenario(grid_scenario("g", values) + extra, "g.toml"))


def one_spec(delta_s=0.0):
    return specs([delta_s])[0]


def invoke(*args: str):
    return CliRunner().invoke(cli.main, [str(a) for a in args])


def files_of(folder: pathlib.Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


# ------------------------------------------------------------------------------------------
# limits past the OS timers


@pytest.mark.parametrize("limit", [1e10, 1e300, float("inf")])
@pytest.mark.parametrize("engine", ["pool", "batch"])
def test_a_limit_past_the_os_timers_is_a_long_limit(tmp_path, fault_plan, limit, engine):  # noqa: F811
    report = batch.run_many(specs(), tmp_path, workers=1, progress=False, engine=engine, run_timeout=limit)
    assert [s["status"] for s in report.summaries] == ["ok"] * len(VALUES)
    assert batch.timeout_of(specs()[0], limit) == batch.MAX_LIMIT_S == 1e9


def test_a_scenario_limit_past_the_os_timers_is_a_long_limit(tmp_path, fault_plan):  # noqa: F811
    for value in ("1e10", "1e300"):
        runs = specs(extra=f"\n[limits]\nrun_timeout = {value}\n")
        assert batch.timeout_of(runs[0]) == 1e9
        report = batch.run_many(runs, tmp_path / value, workers=1, progress=False, engine="pool")
        assert report.failed == 0


def test_a_dask_batch_with_the_longest_limits_runs(fault_plan):  # noqa: F811
    # the cluster worker's thread join: the sum of the limits of a batch, past the OS timers
    got = batch.execute_remote(specs(), [batch.MAX_LIMIT_S] * len(VALUES), "pool")
    assert [s["status"] for _, s, _ in got] == ["ok"] * len(VALUES)


@pytest.mark.parametrize("verb", ["run", "sweep"])
def test_run_timeout_nan_is_refused(tmp_path, verb):
    p = tmp_path / "s.toml"
    p.write_text(grid_scenario("n", [0.0]).replace('"faulty"', '"constant"'))
    res = invoke(verb, p, "--out", tmp_path / "o", "--run-timeout", "nan")
    assert res.exit_code == 2, res.output
    assert res.output == (
        "error: Invalid value for '--run-timeout': 'nan' is not a number of seconds (NaN); give a "
        f"number > 0, or inf (see 'auv {verb} --help')\n"
    )
    assert not (tmp_path / "o").exists()


def test_auv_run_with_an_infinite_limit_completes(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(grid_scenario("n", [0.0]).split("[sweep.grid]")[0].replace('"faulty"', '"constant"'))
    res = invoke("run", p, "--out", tmp_path / "o", "--run-timeout", "inf", "-q")
    assert res.exit_code == 0, res.output
    folder = pathlib.Path(res.output.strip())
    assert outputs.read_summary(folder)["status"] == "ok"


# ------------------------------------------------------------------------------------------
# a failed run never replaces a complete one


@pytest.mark.parametrize(
    "fault, kw, error",
    [
        ("raise", {}, "ValueError: injected fault"),
        ("hang", {"run_timeout": 1.0}, "timeout: the run exceeded its wall-clock limit of 1 s"),
        ("crash", {"retries": 0}, "worker died: this run killed its worker process each of the 1 times"),
    ],
    ids=["raise", "timeout", "culprit"],
)
def test_a_failed_run_keeps_the_complete_result_of_its_id(tmp_path, fault_plan, fault, kw, error):  # noqa: F811
    spec = one_spec(0.01)
    first = batch.run_many([spec], tmp_path, workers=1, progress=False, force=True)
    assert first.summaries[0]["status"] == "ok"
    folder = tmp_path / spec.run_id
    before = files_of(folder)
    fault_plan.set({0.01: {"fault": fault, "at": 0.3}})
    again = batch.run_many([spec], tmp_path, workers=1, progress=False, force=True, **kw)
    s = again.summaries[0]
    assert s["status"] == "failed" and s["failed_file"] == outputs.FAILED
    assert error in s["error"]
    kept = json.loads((folder / outputs.FAILED).read_text())
    assert kept["status"] == "failed" and kept["error"] == s["error"] and kept["run_id"] == spec.run_id
    # the complete result is byte for byte as it was, still complete, and a sweep skips it
    after = files_of(folder)
    assert after.pop(outputs.FAILED) and after == before
    assert batch.completed_summary(tmp_path, spec)["status"] == "ok"
    assert batch.run_many([spec], tmp_path, workers=1, progress=False).skipped == 1
    # a complete new run replaces the folder, failed.json with it
    fault_plan.set({})
    batch.run_many([spec], tmp_path, workers=1, progress=False, force=True)
    assert sorted(p.name for p in folder.iterdir()) == [outputs.SUMMARY, outputs.TIMESERIES]


def test_auv_run_reports_a_failure_beside_the_complete_result(tmp_path):
    p = tmp_path / "long.toml"
    p.write_text(
        grid_scenario("long", [0.0], duration=30.0).split("[sweep.grid]")[0].replace('"faulty"', '"constant"')
    )
    out = tmp_path / "o"
    ok = invoke("run", p, "--out", out, "-q")
    assert ok.exit_code == 0, ok.output
    folder = pathlib.Path(ok.output.strip())
    before = files_of(folder)
    res = CliRunner().invoke(cli.main, ["run", str(p), "--out", str(out), "--run-timeout", "0.01"])
    assert res.exit_code == 1, res.output
    assert res.stdout.splitlines()[0].startswith(f"failed  {folder.name}  verdict=diverged")
    assert (
        f"note: the complete earlier result in {folder} is kept; this failure is in {folder / 'failed.json'}"
        in res.stderr
    )
    after = files_of(folder)
    assert after.pop("failed.json") and after == before


def test_a_failed_run_replaces_an_earlier_failure(tmp_path, fault_plan):  # noqa: F811
    spec = one_spec(0.01)
    fault_plan.set({0.01: {"fault": "raise", "at": 0.3}})
    batch.run_many([spec], tmp_path, workers=1, progress=False, force=True)
    batch.run_many([spec], tmp_path, workers=1, progress=False, force=True)
    folder = tmp_path / spec.run_id
    assert outputs.read_summary(folder)["status"] == "failed"
    assert not (folder / outputs.FAILED).exists()


# ------------------------------------------------------------------------------------------
# a disk that fills


def _enospc_for(run_id: str, flag: pathlib.Path):
    """``outputs.write_run`` failing with ENOSPC for ``run_id`` while ``flag`` exists."""
    real = outputs.write_run

    def write_run(out_dir, rid, *args, **kw):
        if rid == run_id and flag.exists():
            raise OSError(errno.ENOSPC, "No space left on device", str(pathlib.Path(out_dir) / rid))
        return real(out_dir, rid, *args, **kw)

    return write_run


@pytest.mark.parametrize("engine", [("pool", 1), ("batch", 2)], ids=["pool", "batch-engine"])
def test_a_write_failure_stops_the_sweep_and_a_rerun_finishes_it(tmp_path, fault_plan, monkeypatch, engine):  # noqa: F811
    runs = specs()
    victim = runs[2].run_id
    flag = tmp_path / "disk-full"
    flag.touch()
    out = tmp_path / "o"
    # forked workers inherit the patched writer
    monkeypatch.setattr(outputs, "write_run", _enospc_for(victim, flag))
    with pytest.raises(WriteFailed) as e:
        batch.run_many(runs, out, workers=2, progress=False, engine=engine[0], batch_size=engine[1])
    assert str(e.value) == (
        f"could not write the results of {victim} into {out} (No space left on device: {out / victim}); "
        "the sweep stopped and recorded nothing for that run; complete runs are kept (free space, "
        "then run the same command again)"
    )
    # nothing recorded as a run's failure; no temporaries left
    written = [outputs.read_summary(d) for d in out.iterdir() if d.is_dir()]
    assert all(s is not None and s["status"] == "ok" for s in written)
    assert not (out / victim).exists()
    assert list(out.glob("**/*.tmp")) == []
    flag.unlink()  # space freed: the same call finishes the sweep
    report = batch.run_many(runs, out, workers=2, progress=False, engine=engine[0], batch_size=engine[1])
    assert report.failed == 0 and report.skipped == len(written)
    assert [s["status"] for s in report.summaries] == ["ok"] * len(runs)


def test_a_folder_that_cannot_take_the_lock_is_infrastructure(tmp_path, fault_plan, monkeypatch):  # noqa: F811
    import contextlib

    @contextlib.contextmanager
    def full(out_dir):
        raise OSError(errno.ENOSPC, "No space left on device")
        yield

    monkeypatch.setattr(outputs, "sweep_lock", full)
    with pytest.raises(WriteFailed) as e:
        batch.run_many(specs()[:1], tmp_path, workers=1, progress=False)
    assert str(e.value) == (
        f"{tmp_path}: cannot start writing there (No space left on device); nothing was run (free "
        "space, then run the same command again)"
    )


def test_a_full_disk_at_the_sweep_summary_is_one_line_and_exit_3(tmp_path, monkeypatch):
    p = tmp_path / "s.toml"
    p.write_text(grid_scenario("d", [0.0, 0.01]).replace('"faulty"', '"constant"'))
    out = tmp_path / "o"

    def full(out_dir, *a, **k):
        raise OSError(errno.ENOSPC, "No space left on device", str(out / "summary.parquet"))

    monkeypatch.setattr(outputs, "write_sweep_summary", full)
    res = CliRunner().invoke(cli.main, ["sweep", str(p), "--out", str(out), "-j", "1", "--no-progress"])
    assert res.exit_code == 3, res.output
    assert res.stderr.splitlines()[-1] == (
        f"error: {out / 'summary.parquet'}: No space left on device; nothing more was written (free "
        "space, then run the same command again)"
    )


@pytest.fixture()
def small_tmpfs(tmp_path):
    """A 3 MiB tmpfs (root only; skipped where it cannot be mounted); ``resize(mib)`` frees space."""
    where = tmp_path / f"tmpfs-{uuid.uuid4().hex[:6]}"
    where.mkdir()
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3m", "tmpfs", str(where)], capture_output=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.decode().strip()}")

    def resize(mib: int) -> None:
        subprocess.run(["mount", "-o", f"remount,size={mib}m", str(where)], check=True)

    try:
        yield where, resize
    finally:
        subprocess.run(["umount", "-l", str(where)], check=False)


def test_a_sweep_that_fills_a_real_disk_stops_with_exit_3_and_a_rerun_finishes(tmp_path, small_tmpfs):
    where, resize = small_tmpfs
    values = [round(0.001 * i, 3) for i in range(24)]
    p = tmp_path / "sw.toml"
    p.write_text(grid_scenario("sw", values, duration=20.0).replace('"faulty"', '"constant"'))
    out = where / "o"
    args = ["sweep", str(p), "--out", str(out), "-j", "2", "--no-progress"]
    res = CliRunner().invoke(cli.main, args)
    assert res.exit_code == 3, res.output
    last = res.stderr.splitlines()[-1]
    # whichever write meets the full disk first: a run's files (a worker's), or the index (this process's)
    index_full = (
        f"error: {out / run_index.INDEX}: No space left on device; nothing more was written (free space, "
        "then run the same command again)"
    )
    run_full = (
        last.startswith("error: could not write the results of sw-") and "No space left on device" in last
    )
    assert run_full or last == index_full, last
    done = [outputs.read_summary(d) for d in out.iterdir() if d.is_dir()]
    assert 0 < len(done) < 24 and all(s["status"] == "ok" for s in done)
    resize(64)
    res = CliRunner().invoke(cli.main, args)
    assert res.exit_code == 0, res.output
    first = res.stdout.splitlines()[0]
    assert first.startswith("24 runs: 24 controlled") and f"; 0 failed ({len(done)} already complete" in first


def test_a_disk_full_before_the_start_is_one_line_and_exit_3(tmp_path, small_tmpfs):
    where, _ = small_tmpfs
    with open(where / "fill", "wb") as f:
        with pytest.raises(OSError):
            while True:
                f.write(b"\0" * 65536)
                f.flush()
    p = tmp_path / "s.toml"
    p.write_text(grid_scenario("full", [0.0, 0.01]).replace('"faulty"', '"constant"'))
    for verb in ("sweep", "run"):
        out = where / verb
        res = CliRunner().invoke(cli.main, [verb, str(p), "--out", str(out)])
        assert res.exit_code == 3, res.output
        assert res.stderr.splitlines()[-1] == (
            f"error: {out}: cannot start writing there (No space left on device); nothing was run "
            "(free space, then run the same command again)"
        )


# ------------------------------------------------------------------------------------------
# the leaderboard's results file


@pytest.fixture()
def stored_results(tmp_path):
    """A copy of the shipped results file, its page beside it; (results, markdown, bytes before)."""
    from auv_env.analysis import leaderboard

    res = tmp_path / "lb" / "results.json"
    res.parent.mkdir()
    res.write_bytes(leaderboard.results_path().read_bytes())
    md = tmp_path / "leaderboard.md"
    return res, md, res.read_bytes()


@pytest.mark.parametrize(
    "args, line",
    [
        (["--runs", "0"], "--runs 0: Monte Carlo runs must be at least 1"),
        (["--only", "monte_carlo", "--runs", "-3"], "--runs -3: Monte Carlo runs must be at least 1"),
        (["--workers", "0"], "--workers 0: must be at least 1"),
        (["--run-timeout", "nan"], "--run-timeout nan: must be a number of seconds > 0"),
        (["--runs", "abc"], "argument --runs: invalid int value: 'abc' (see 'auv leaderboard --help')"),
        (["--bogus"], "unrecognized arguments: --bogus (see 'auv leaderboard --help')"),
        (
            ["--only", "nosuch"],
            "--only nosuch: no such benchmark; known: paper_reduced, paper_6dof_speed, paper_6dof_thrust, "
            "monte_carlo, waves_depth_hold, near_surface_transit, monte_carlo_waves",
        ),
        (["--merge", "/nonexistent.json"], "--merge /nonexistent.json: no such results file"),
        (
            ["--add", "pid_depth", "--set", "nosuch=1", "--no-bound"],
            "--set controller.nosuch=1: unknown key 'controller.nosuch' (= 1) for name \"pid_depth\"; did "
            "you mean 'controller.name'?",
        ),
    ],
)
def test_bad_leaderboard_calls_are_refused_before_anything_runs(stored_results, monkeypatch, args, line):
    from auv_env.analysis import leaderboard

    res, md, before = stored_results

    def never(*a, **k):
        raise AssertionError("nothing may run")

    monkeypatch.setattr(leaderboard, "run_benchmark", never)
    monkeypatch.setattr(leaderboard, "bound_benchmark", never)
    got = invoke("leaderboard", *args, "--results", res, "--markdown", md)
    assert got.exit_code == 2, got.output
    assert got.output == f"error: {line}\n"
    assert res.read_bytes() == before and not md.exists()


def test_an_unknown_controller_for_the_leaderboard_is_one_line(stored_results):
    res, md, before = stored_results
    got = invoke("leaderboard", "--add", "nosuch", "--results", res, "--markdown", md)
    assert got.exit_code == 2, got.output
    assert got.output.startswith("error: --add nosuch: unknown controller 'nosuch'")
    assert got.output.count("\n") == 1 and res.read_bytes() == before and not md.exists()


@pytest.mark.parametrize(
    "text, why",
    [
        ("{bad", "not JSON: Expecting property name enclosed in double quotes: line 1 column 2 (char 1)"),
        ("[1, 2]", 'expected {"bounds": {...}, "runs": {...}}, a table per benchmark'),
        ('{"runs": {"x": 3}}', 'expected {"bounds": {...}, "runs": {...}}, a table per benchmark'),
        ("[" * 100_000 + "]" * 100_000, "not JSON: maximum recursion depth exceeded"),
    ],
    ids=["broken", "a-list", "a-number-for-a-table", "nested-100000-deep"],
)
@pytest.mark.parametrize("option", ["--results", "--merge"])
def test_a_broken_results_file_is_one_line(tmp_path, stored_results, text, why, option):
    res, md, before = stored_results
    bad = tmp_path / "bad.json"
    bad.write_text(text)
    args = ["--render", "--results", bad] if option == "--results" else ["--merge", bad, "--results", res]
    got = invoke("leaderboard", *args, "--markdown", md)
    assert got.exit_code == 2, got.output
    prefix = "--merge " if option == "--merge" else ""
    assert got.output.startswith(f"error: {prefix}{bad}: not a results file (")
    assert why in got.output and got.output.count("\n") == 1
    assert bad.read_text() == text and res.read_bytes() == before and not md.exists()


def test_a_stopped_bound_never_replaces_a_bound_over_more_runs(stored_results, monkeypatch):
    from auv_env.analysis import leaderboard

    res, md, before = stored_results
    stored = json.loads(before)["bounds"]["monte_carlo"]
    assert stored["runs"] == 16

    def first_draw_then_stopped(bench, keep=None, progress=None, rows=None):
        progress({**stored, "runs": 1, "per_run_rms": stored["per_run_rms"][:1]})
        raise KeyboardInterrupt

    monkeypatch.setattr(leaderboard, "bound_benchmark", first_draw_then_stopped)
    with pytest.raises(KeyboardInterrupt):
        leaderboard.main(
            ["--bounds-only", "--only", "monte_carlo", "--results", str(res), "--markdown", str(md)]
        )
    assert res.read_bytes() == before


# ------------------------------------------------------------------------------------------
# a hung batch


def test_a_stalled_batch_is_due_after_one_runs_limit_not_the_sum(fault_plan):  # noqa: F811
    runs = specs()
    w = object.__new__(batch._Worker)  # its deadline alone, without a process
    w.task = batch._Task(runs, alone=False)
    w.pending = {s.run_id: s for s in runs}
    w.limits = {s.run_id: 10.0 + i for i, s in enumerate(runs)}
    w.limit = sum(w.limits.values())
    w.started, w.seen = 100.0, 130.0
    # the last heartbeat plus the longest limit of the runs still to finish, before the summed limits
    assert w.deadline() == 130.0 + 13.0 + batch.KILL_GRACE_S
    del w.pending[runs[3].run_id]
    assert w.deadline() == 130.0 + 12.0 + batch.KILL_GRACE_S
    w.seen = 200.0  # a batch that keeps reporting still ends at its summed limits
    assert w.deadline() == 100.0 + 46.0 + batch.KILL_GRACE_S
    # a run alone: its own limit, however often it reports
    w.task = batch._Task(runs[:1], alone=True)
    w.pending, w.limit = {runs[0].run_id: runs[0]}, 10.0
    assert w.deadline() == 100.0 + 10.0 + batch.KILL_GRACE_S


@pytest.mark.parametrize("engine", [("pool", 6), ("batch", 6)], ids=["pool-batch-of-6", "batch-engine"])
def test_a_hung_batch_is_found_within_about_one_runs_limit(tmp_path, fault_plan, engine):  # noqa: F811
    # SIGALRM blocked: only the supervisor's deadline can stop it. Six runs of a 10 s limit: the
    # summed deadline would be 62 s before the retries alone even start
    values = [0.0, 0.01, 0.02, 0.03, 0.04, 0.05]
    fault_plan.set({0.02: {"fault": "hang_hard", "at": 0.3}})
    runs = specs(values)
    report = batch.run_many(
        runs, tmp_path, workers=1, progress=False, engine=engine[0], batch_size=engine[1], run_timeout=10.0
    )
    bad = [s for s in report.summaries if s["status"] == "failed"]
    assert [s["swept"]["controller.delta_s"] for s in bad] == [0.02]
    assert "timeout: the run exceeded its wall-clock limit of 10 s" in bad[0]["error"]
    # the stall (about 12 s), then the culprit alone (about 12 s); the summed limits alone are 62 s
    assert report.wall_time_s < 50.0


def test_a_runs_alarm_lost_in_a_finalizer_fires_again_until_the_run_stops():
    """An exception raised inside a ``__del__`` is dropped; the limit still stops the run."""
    import gc
    import time

    from auv_env.runs.interrupts import RunTimeout

    class Finalized:
        def __del__(self):  # where the first alarm lands, and is lost
            t0 = time.monotonic()
            while time.monotonic() - t0 < 0.05:
                pass

    lost = []
    t0 = time.monotonic()
    with pytest.raises(RunTimeout, match="limit of 0.01 s"):
        with batch._alarm(0.01):
            Finalized()  # its __del__ runs now, across the limit
            lost.append(time.monotonic() - t0)
            while time.monotonic() - t0 < 5.0:  # a run that goes on
                gc.collect(0)
    assert lost and lost[0] >= 0.01  # the first alarm fired inside __del__ and was dropped
    assert time.monotonic() - t0 < 0.01 + 0.05 + 2 * batch.ALARM_REPEAT_S + 0.5
