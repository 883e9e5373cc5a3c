"""Peak resident memory of a sweep's worker on the batch engine, and of one run against its estimate.

Usage::

    python benchmarks/batch_memory.py                       # 1,024 x 100 s monte_carlo_disturbance
    python benchmarks/batch_memory.py --runs 128 --batch-sizes 64
    taskset -c 0 python benchmarks/batch_memory.py --runs 256 --batch-sizes 256 \
        --durations 30,100,300 --set plant.timestep=0.01 --set logging.every=10
    taskset -c 0 python benchmarks/batch_memory.py --runs 256 --batch-sizes 64,128,256 \
        --set plant.timestep=0.01        # the throughput of each batch size, files written
    python benchmarks/batch_memory.py --single 250,1000,2000 --scenario scenarios/paper_case1_6dof.toml

Runs the sweep as ``auv sweep --workers 1 --engine batch --batch-size B`` does
(:func:`auv_env.runs.batch.run_many`: one supervised worker process, each run's files written when it
ends) into a temporary folder, deleted afterwards, once per batch size B and duration, pinned to
one core. The worker's peak resident set size is read after it exits (``RUSAGE_CHILDREN``'s
``ru_maxrss`` of a fresh child process per measurement), with its CPU time (``CPU RTF``: simulated
seconds per CPU second of the worker, less sensitive to other load than the wall time). A batch
holds one chunk of its runs' logs (``auv_env.task.metrics.CHUNK`` control samples) and writes
each run's kept rows to a spool file as it goes, so the peak depends on B, not on the duration or
the number of runs. Goal: under 1 GiB per worker at B = 256.

``--single D1,D2,...``: one run of the scenario (its base settings) per duration on the one-run
path with its files written, as ``auv run`` does (:func:`auv_env.runs.batch.execute`), each in a
fresh process: its peak RSS against :func:`auv_env.scenario.cost.log_bytes`, the estimate that
``limits.memory`` is checked against (it should bound the peak).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import resource
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks._cli import scenario_parser  # noqa: E402
from benchmarks.batch_throughput import specs_for  # noqa: E402


def child(scenario: str, overrides: list[str], runs: int, size: int) -> dict:
    """One sweep in this process's worker: wall time, worker peak RSS, the run's columns."""
    from auv_env.runs import batch

    specs = specs_for(scenario, overrides, runs)
    with tempfile.TemporaryDirectory(prefix="auv-mem-") as out:
        t0 = time.perf_counter()
        report = batch.run_many(
            specs, out, workers=1, progress=False, engine="batch", batch_size=size, run_timeout=1e6
        )
        wall = time.perf_counter() - t0
        first = pathlib.Path(out) / specs[0].run_id
        files = sum(f.stat().st_size for f in first.rglob("*") if f.is_file())
    return {
        "runs": len(specs),
        "failed": report.failed,
        "engine": report.engine,
        "wall_s": wall,
        "sim_s": sum(float(s.settings["duration"]) for s in specs),
        "duration": float(specs[0].settings["duration"]),
        "worker_peak_rss_mib": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0,
        "worker_cpu_s": resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime
        + resource.getrusage(resource.RUSAGE_CHILDREN).ru_stime,
        "files_mib_per_run": files / 2**20,
    }


def single(scenario: str, overrides: list[str]) -> dict:
    """One run on the one-run path, files written: its peak RSS and the estimate of its memory."""
    from auv_env.runs import batch
    from auv_env.scenario import cost, expand, load_scenario

    spec = expand(load_scenario(scenario, overrides))[0]
    need, samples, cols = cost.log_bytes(spec.settings)
    with tempfile.TemporaryDirectory(prefix="auv-mem-") as out:
        t0 = time.perf_counter()
        summary = batch.execute(spec, out)
        wall = time.perf_counter() - t0
    return {
        "status": summary["status"],
        "duration": float(spec.settings["duration"]),
        "samples": samples,
        "columns": cols,
        "estimate_mib": need / 2**20,
        "wall_s": wall,
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }


def _singles(args: argparse.Namespace) -> int:
    print(f"scenario {args.scenario}, one run per duration {' '.join('--set ' + o for o in args.overrides)}")
    print(
        f"{'duration s':>10}{'samples':>10}{'columns':>9}{'estimate MiB':>14}{'peak RSS MiB':>14}{'ratio':>7}"
    )
    for d in args.single.split(","):
        cmd = [sys.executable, __file__, "--scenario", args.scenario, "--single-child"]
        cmd += [x for o in [*args.overrides, f"duration={d}"] for x in ("--set", o)]
        r = json.loads(
            subprocess.run(cmd, check=True, capture_output=True, text=True).stdout.splitlines()[-1]
        )
        print(
            f"{r['duration']:>10g}{r['samples']:>10}{r['columns']:>9}{r['estimate_mib']:>14.0f}"
            f"{r['peak_rss_mib']:>14.0f}{r['estimate_mib'] / r['peak_rss_mib']:>7.2f}"
            + (f"  ({r['status']})" if r["status"] != "ok" else "")
        )
    print(
        "estimate: auv_env.scenario.cost.log_bytes; peak RSS: ru_maxrss of the run's process (auv run's path)"
    )
    return 0


def main(argv: list[str] | None = None) -> int:
    """Runs the benchmark and prints its figures."""
    ap = scenario_parser(__doc__, str(ROOT / "scenarios" / "monte_carlo_disturbance.toml"), "sweep scenario")
    ap.add_argument("--runs", type=int, default=1024, help="runs of the sweep (default: %(default)s)")
    ap.add_argument("--batch-sizes", default="64", help="batch sizes, comma-separated (default: %(default)s)")
    ap.add_argument(
        "--durations", default=None, help="durations [s], comma-separated (default: the scenario's)"
    )
    ap.add_argument("--single", default=None, help="one run per duration [s], comma-separated (see above)")
    ap.add_argument("--child", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--single-child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    cpu = sorted(os.sched_getaffinity(0))[0]
    if args.child is not None:
        os.sched_setaffinity(0, {cpu})
        print(json.dumps(child(args.scenario, args.overrides, args.runs, args.child)))
        return 0
    if args.single_child:
        os.sched_setaffinity(0, {cpu})
        print(json.dumps(single(args.scenario, args.overrides)))
        return 0
    if args.single is not None:
        return _singles(args)
    print(f"scenario {args.scenario}, {args.runs} runs {' '.join('--set ' + o for o in args.overrides)}")
    print(f"load average {os.getloadavg()[0]:.2f}; one worker pinned to core {cpu}")
    print(
        f"{'duration s':>10}{'batch size':>11}{'runs':>7}{'wall s':>9}{'agg. RTF':>10}{'CPU RTF':>9}"
        f"{'worker peak RSS MiB':>21}{'files MiB/run':>15}"
    )
    durations = [None] if args.durations is None else args.durations.split(",")
    for duration, size in ((d, int(v)) for d in durations for v in args.batch_sizes.split(",")):
        over = [*args.overrides, *([f"duration={duration}"] if duration is not None else [])]
        cmd = [sys.executable, __file__, "--scenario", args.scenario, "--runs", str(args.runs)]
        cmd += ["--child", str(size)] + [x for o in over for x in ("--set", o)]
        out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
        r = json.loads(out.strip().splitlines()[-1])
        print(
            f"{r['duration']:>10g}{size:>11}{r['runs']:>7}{r['wall_s']:>9.1f}"
            f"{r['sim_s'] / r['wall_s']:>9.0f}x"
            f"{r['sim_s'] / r['worker_cpu_s']:>8.0f}x"
            f"{r['worker_peak_rss_mib']:>21.0f}{r['files_mib_per_run']:>15.2f}"
            + (f"  ({r['failed']} failed)" if r["failed"] else "")
            + (f"  (engine {r['engine']})" if r["engine"] != "batch" else "")
        )
    print(
        "worker peak RSS: ru_maxrss of the sweep's worker process; CPU RTF: simulated s per CPU s of "
        "the worker; files: one run's folder"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
