"""A campaign measured: N short runs, summary only, on the local pool and on a Dask LocalCluster.

Usage::

    python benchmarks/campaign.py                              # 2,000 runs of 1 s, 1 worker
    python benchmarks/campaign.py --runs 100000 --workers 2    # the 10^5-run campaign
    taskset -c 0 python benchmarks/campaign.py --executors local
    python benchmarks/campaign.py --short-vs-long              # auv sweep: 2,000 x 1 s against 20 x 100 s

The campaign is ``monte_carlo_disturbance`` (6-DOF, random disturbance and current) with
``sweep.runs = N``, ``duration = 1``, ``plant.timestep = 0.01`` and ``logging.columns = []`` (each
run writes its ``summary.json`` only), expanded and run as ``auv sweep`` does, into a fresh folder,
then run again (the resume: nothing left to do). Each executor runs in a fresh child process.
Reported per executor: the wall time of the expansion, of the sweep and of the resume (each also
per run), the runs' own share of their batches' loops (``wall_time_s`` summed), the rest per run
(the fixed cost: set-up, controllers, files, supervision; in worker time, ``workers`` x the
sweep's wall time less the loops, per run), the disk per run (every file of the
output folder, ``summary.parquet`` and the index included) and the peak resident memory of a
worker process and of the process that runs the sweep.

``--short-vs-long`` times ``auv sweep`` itself, as a user types it, on one core (``taskset -c 0``,
``--workers 1``, ``--set plant.timestep=0.01``, default logging: every column): 2,000 runs of 1 s
against 20 runs of 100 s of ``monte_carlo_disturbance`` (the same simulated time), each in a fresh
output folder, ``--repeat`` times, alternating; then the 2,000-run command again on its complete
output (the resume). Reported: wall and CPU time (user + system of the command and its workers) of
each, their ratios, and the short sweep's cost per run beyond the long one's per simulated second.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import resource
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SCENARIO = ROOT / "scenarios" / "monte_carlo_disturbance.toml"
OVERRIDES = ["duration=1", "plant.timestep=0.01", "logging.columns=[]"]


def _disk(folder: pathlib.Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())


def child(runs: int, executor: str, workers: int) -> dict:
    """Runs the campaign once in this process (local workers or a LocalCluster) and its resume."""
    from auv_env.runs import batch, outputs
    from auv_env.scenario import expand, loads_scenario

    text = SCENARIO.read_text().replace("runs = 16", f"runs = {runs}")
    t0 = time.perf_counter()
    specs = expand(loads_scenario(text, str(SCENARIO), OVERRIDES), max_runs=max(runs, 1))
    expand_s = time.perf_counter() - t0
    cluster = None
    kw: dict = {"workers": workers}
    if executor == "dask":
        from dask.distributed import LocalCluster

        cluster = LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40
        )
        kw = {"scheduler": cluster.scheduler_address}
    try:
        with tempfile.TemporaryDirectory() as tmp:
            out = pathlib.Path(tmp)
            t1 = time.perf_counter()
            report = batch.run_many(specs, out, progress=False, **kw)
            outputs.write_sweep_summary(out, report.summaries, [])
            sweep_s = time.perf_counter() - t1
            t2 = time.perf_counter()
            again = batch.run_many(specs, out, progress=False, **kw)
            resume_s = time.perf_counter() - t2
            disk = _disk(out)
            if cluster is not None:
                from dask.distributed import Client

                with Client(cluster) as c:
                    rss = max(c.run(lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss).values())
            else:  # the supervised workers are this process's children
                rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    finally:
        if cluster is not None:
            cluster.close()
    loop = sum(s.get("wall_time_s") or 0.0 for s in report.summaries)
    return {
        "executor": executor,
        "workers": workers,
        "runs": len(specs),
        "failed": report.failed,
        "skipped_on_resume": again.skipped,
        "expand_s": expand_s,
        "sweep_s": sweep_s,
        "resume_s": resume_s,
        "loop_s": loop,
        "disk_bytes": disk,
        "worker_peak_rss_mib": rss / 1024.0,
        "main_peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }


def _timed_sweep(scenario: pathlib.Path, out: pathlib.Path, extra: list[str]) -> tuple[float, float]:
    """(wall, CPU) seconds of one ``auv sweep`` on core 0 (CPU: user + system, workers included)."""
    cmd = ["taskset", "-c", "0", sys.executable, "-m", "auv_env.cli", "sweep", str(scenario)]
    cmd += ["--set", "plant.timestep=0.01", *extra, "-j", "1", "--no-progress", "--out", str(out)]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def short_vs_long(repeat: int) -> int:
    """``auv sweep``: 2,000 runs of 1 s against 20 runs of 100 s, on one core; prints the figures."""
    print(
        f"auv sweep {SCENARIO.name} with sweep.runs = 2000 (--set duration=1) and = 20 (100 s), "
        "--set plant.timestep=0.01 -j 1, taskset -c 0"
    )
    print(
        f"machine  {platform.machine()}, {len(os.sched_getaffinity(0))} cores available, "
        f"Python {platform.python_version()}, load average {os.getloadavg()[0]:.2f}"
    )
    text = SCENARIO.read_text()
    print(f"{'':>4} {'2000 x 1 s [s]':>18} {'20 x 100 s [s]':>18} {'ratio':>13} {'resume [s]':>18}")
    cols = [("wall", 8), ("CPU", 9)] * 2 + [("wall", 6), ("CPU", 6)] + [("wall", 8), ("CPU", 9)]
    print(f"{'':>4} " + " ".join(f"{name:>{width}}" for name, width in cols))
    with tempfile.TemporaryDirectory() as tmp:
        folder = pathlib.Path(tmp)
        short, long_ = folder / "mc2000.toml", folder / "mc20.toml"
        short.write_text(text.replace("runs = 16", "runs = 2000"))
        long_.write_text(text.replace("runs = 16", "runs = 20"))
        for i in range(repeat):
            s = _timed_sweep(short, folder / f"short{i}", ["--set", "duration=1"])
            r = _timed_sweep(short, folder / f"short{i}", ["--set", "duration=1"])
            ll = _timed_sweep(long_, folder / f"long{i}", [])
            print(
                f"{i + 1:>4} {s[0]:>8.1f} {s[1]:>9.1f} {ll[0]:>8.1f} {ll[1]:>9.1f} {s[0] / ll[0]:>6.2f} "
                f"{s[1] / ll[1]:>6.2f} {r[0]:>8.1f} {r[1]:>9.1f}"
            )
            for name in (f"short{i}", f"long{i}"):
                subprocess.run(["rm", "-rf", str(folder / name)], check=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Runs the benchmark and prints its figures."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=2000, help="runs of 1 s (default: %(default)s)")
    ap.add_argument("--workers", type=int, default=1, help="worker processes (default: %(default)s)")
    ap.add_argument("--executors", default="local,dask", help="comma-separated (default: %(default)s)")
    ap.add_argument(
        "--short-vs-long", action="store_true", help="auv sweep: 2,000 x 1 s against 20 x 100 s (one core)"
    )
    ap.add_argument("--repeat", type=int, default=2, help="--short-vs-long repeats (default: %(default)s)")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.short_vs_long:
        return short_vs_long(args.repeat)
    if args.child is not None:
        print(json.dumps(child(args.runs, args.child, args.workers)))
        return 0
    print(
        f"campaign {SCENARIO.name} {' '.join('--set ' + o for o in OVERRIDES)} --set sweep.runs={args.runs}"
    )
    print(
        f"machine  {platform.machine()}, {len(os.sched_getaffinity(0))} cores available, "
        f"Python {platform.python_version()}, load average {os.getloadavg()[0]:.2f}"
    )
    head = (
        f"{'executor':>8} {'workers':>7} {'runs':>7} {'expand [ms/run]':>15} {'sweep [s]':>9} "
        f"{'[ms/run]':>8} {'fixed [ms/run]':>14} {'resume [ms/run]':>15} {'disk [kB/run]':>13} "
        f"{'peak RSS/worker [MiB]':>21} {'main [MiB]':>10}"
    )
    print(head)
    for ex in args.executors.split(","):
        cmd = [
            sys.executable,
            __file__,
            "--runs",
            str(args.runs),
            "--workers",
            str(args.workers),
            "--child",
            ex,
        ]
        res = subprocess.run(cmd, capture_output=True, text=True, check=True)
        r = json.loads(res.stdout.strip().splitlines()[-1])
        n = r["runs"]
        print(
            f"{ex:>8} {r['workers']:>7} {n:>7} {1e3 * r['expand_s'] / n:>15.2f} {r['sweep_s']:>9.1f} "
            f"{1e3 * r['sweep_s'] / n:>8.2f} {1e3 * (r['workers'] * r['sweep_s'] - r['loop_s']) / n:>14.2f} "
            f"{1e3 * r['resume_s'] / n:>15.3f} {r['disk_bytes'] / n / 1e3:>13.1f} "
            f"{r['worker_peak_rss_mib']:>21.0f} {r['main_peak_rss_mib']:>10.0f}",
            flush=True,
        )
        print(f"         {json.dumps(r)}", flush=True)
        assert r["failed"] == 0 and r["skipped_on_resume"] == n, r
    return 0


if __name__ == "__main__":
    sys.exit(main())
