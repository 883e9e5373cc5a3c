"""A run past its limit on Dask costs nothing afterwards: it runs in a child process that is stopped.

Each Dask batch runs in a child process of the worker (``auv_env.runs.isolated``); a busy loop,
in Python or inside one long C call, is recorded as a timeout and its CPU use ends with it: the
workers are idle afterwards, the other runs complete, and the cluster takes the next sweep.
"""

from __future__ import annotations

import os
import time

import isolated_calls as calls
import psutil
import pytest
from fault_fixtures import fault_plan, grid_scenario  # noqa: F401 (a fixture)

from auv_env.runs import batch, isolated
from auv_env.scenario import expand, loads_scenario

VALUES = [0.0, 0.01, 0.02, 0.03]
SPINNER = 0.01


def specs(values=VALUES, name="g"):
    return expand(loads_scenario(grid_scenario(name, values), "g.toml"))


def cpu_seconds(pids: list[int]) -> float:
    """User + system CPU time [s] of these processes and all their descendants, now."""
    total = 0.0
    for pid in pids:
        try:
            root = psutil.Process(pid)
            procs = [root, *root.children(recursive=True)]
        except psutil.NoSuchProcess:
            continue
        for p in procs:
            try:
                t = p.cpu_times()
            except psutil.NoSuchProcess:
                continue
            total += t.user + t.system
    return total


def wait_until_idle(pids: list[int], deadline_s: float = 60.0, window: float = 0.5) -> float:
    """Waits until the processes (and descendants) use under 10 % of a core in all; returns that use."""
    end = time.monotonic() + deadline_s
    while True:
        before = cpu_seconds(pids)
        time.sleep(window)  # the measuring window of a CPU rate, not a wait for a condition
        use = (cpu_seconds(pids) - before) / window
        if use < 0.1 or time.monotonic() > end:
            return use


@pytest.mark.parametrize(
    ("fault", "ending"),
    [
        ("spin", ""),  # a Python busy loop: the alarm stops it in its child, as on a local worker
        ("spin_c", "; its process was killed"),  # one long C call: only a kill stops it
    ],
)
def test_a_busy_loop_past_its_limit_on_dask_leaves_the_workers_idle(
    tmp_path,
    fault_plan,  # noqa: F811
    local_dask_cluster,
    fault,
    ending,
):
    from dask.distributed import Client

    fault_plan.set({SPINNER: {"fault": fault, "at": 0.3}})
    address = local_dask_cluster.scheduler_address
    report = batch.run_many(
        specs(), tmp_path / "a", scheduler=address, progress=False, run_timeout=2.0, engine="pool"
    )
    by_delta = {s["swept"]["controller.delta_s"]: s for s in report.summaries}
    assert [d for d, s in by_delta.items() if s["status"] == "failed"] == [SPINNER], report.summaries
    error = by_delta[SPINNER]["error"]
    assert error.endswith(f"the run exceeded its wall-clock limit of 2 s (limits.run_timeout){ending}")
    assert fault_plan.tries(SPINNER) == 1  # a timeout is the run's own failure: not retried
    # the other runs complete, with the numbers of a local worker
    local = batch.run_many(specs([0.0, 0.02, 0.03]), tmp_path / "local", workers=1, progress=False)
    for s in local.summaries:
        assert by_delta[s["swept"]["controller.delta_s"]]["metrics"] == s["metrics"]
    with Client(address, set_as_default=False) as client:
        pids = list(client.run(os.getpid).values())
    assert len(pids) == 2
    # the workers and every process below them go back to idle: nothing spins on after the sweep
    assert wait_until_idle(pids) < 0.1
    # and the same cluster takes the next sweep, on both workers
    again = batch.run_many(
        specs([0.1, 0.2, 0.3, 0.4], "h"), tmp_path / "b", scheduler=address, progress=False, engine="pool"
    )
    assert again.failed == 0 and len(again.summaries) == 4


def test_a_batch_of_several_on_dask_retries_a_spinning_run_alone(tmp_path, fault_plan, local_dask_cluster):  # noqa: F811
    # the batch engine, one batch of 4: the batch passes its deadline, its unfinished runs go alone
    fault_plan.set({SPINNER: {"fault": "spin_c", "at": 0.3}})
    report = batch.run_many(
        specs(),
        tmp_path,
        scheduler=local_dask_cluster.scheduler_address,
        progress=False,
        run_timeout=2.0,
        engine="batch",
        batch_size=4,
    )
    bad = [s for s in report.summaries if s["status"] == "failed"]
    assert [s["swept"]["controller.delta_s"] for s in bad] == [SPINNER]
    assert bad[0]["error"] == (
        "timeout: the run exceeded its wall-clock limit of 2 s (limits.run_timeout); its process was killed"
    )
    assert fault_plan.tries(SPINNER) == 2  # in its batch, then alone


def test_a_run_that_kills_its_process_every_time_is_the_culprit_on_dask(
    tmp_path,
    fault_plan,  # noqa: F811
    local_dask_cluster,
):
    fault_plan.set({SPINNER: {"fault": "kill", "at": 0.3, "times": -1}})
    report = batch.run_many(
        specs([0.0, SPINNER]),
        tmp_path,
        scheduler=local_dask_cluster.scheduler_address,
        progress=False,
        engine="pool",
        retries=1,
    )
    bad = [s for s in report.summaries if s["status"] == "failed"]
    assert [s["swept"]["controller.delta_s"] for s in bad] == [SPINNER]
    assert bad[0]["error"] == (
        "worker died: this run killed its process on a Dask worker each of the 2 times it ran alone "
        "(killed by SIGKILL); the run is the culprit (a crash in its controller or plant, or out of memory)"
    )
    assert fault_plan.tries(SPINNER) == 2


# ------------------------------------------------------------------------------------------
# the child process itself


def after(seconds: float):
    """A deadline ``seconds`` after its first reading (the call's start)."""
    start = []

    def deadline() -> float:
        if not start:
            start.append(time.monotonic())
        return start[0] + seconds

    return deadline


def test_a_child_past_its_deadline_is_killed_after_delivering_its_messages():
    pool = isolated.ChildPool()
    got = []
    with pool.lease() as child:
        with pytest.raises(isolated.ChildTimedOut):
            child.call(calls.send_then_spin, (3,), got.append, after(2.0))
        assert not child.alive() and child.proc.returncode == -9
    assert got == [("msg", 0), ("msg", 1), ("msg", 2)]
    assert pool.idle == []  # a killed child is not given back


def test_a_child_is_reused_and_reports_a_raise_in_one_line():
    pool = isolated.ChildPool()
    got = []
    try:
        with pool.lease() as child:
            child.call(calls.send_and_return, (2,), got.append, lambda: float("inf"))
            with pytest.raises(RuntimeError, match=r"^ValueError: bad value$"):
                child.call(calls.raise_value_error, (), got.append, lambda: float("inf"))
            child.call(calls.send_and_return, (1,), got.append, lambda: float("inf"))
        assert [m[:2] for m in got] == [("msg", 0), ("msg", 1), ("msg", 0)]
        assert {m[2] for m in got} == {child.proc.pid} and child.proc.pid != os.getpid()
        assert pool.idle == [child]
        with pool.lease() as again:
            assert again is child
    finally:
        pool.close()
    assert not child.alive()


def test_a_child_that_dies_is_lost_with_its_exit_status():
    pool = isolated.ChildPool()
    with pytest.raises(isolated.ChildLost, match=r"^exited with status 7$"), pool.lease() as child:
        child.call(calls.exit_hard, (), print, lambda: float("inf"))
    assert pool.idle == []


def test_a_pooled_child_started_with_another_environment_is_not_reused(monkeypatch):
    """A child keeps the environment and sys.path it started with: after a change, a fresh one."""
    pool = isolated.ChildPool()
    try:
        with pool.lease() as first:
            pass
        with pool.lease() as same:
            assert same is first  # nothing changed: reused
        monkeypatch.setenv("AUV_TEST_POOLED_CHILD", "1")
        with pool.lease() as fresh:
            got = []
            fresh.call(calls.send_and_return, (1,), got.append, lambda: float("inf"))
        assert fresh is not first and not first.alive() and pool.idle == [fresh]
        monkeypatch.syspath_prepend(os.getcwd())
        with pool.lease() as other:
            assert other is not fresh and not fresh.alive()
    finally:
        pool.close()
