"""Peak resident memory of a sweep's worker on the batch engine: bounded by the batch, not the sweep.

Usage::

    python benchmarks/batch_memory.py                       # 1,024 x 100 s monte_carlo_disturbance
    python benchmarks/batch_memory.py --runs 128 --batch-sizes 64

Runs the sweep as ``auv sweep --workers 1 --engine batch --batch-size B`` does
(:func:`auv_env.runs.batch.run_many`: one supervised worker process, each run's files written when it
ends) into a temporary folder, deleted afterwards, once per batch size B, pinned to one core. The
worker's peak resident set size is read after it exits (``RUSAGE_CHILDREN``'s ``ru_maxrss`` of a
fresh child process per measurement). A batch holds its runs' time series while it runs and hands
each run's columns to the writer when it ends, so the peak depends on B and the run's length, not
on the number of runs. Goal: under 1 GiB per worker.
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
        "worker_peak_rss_mib": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0,
        "files_mib_per_run": files / 2**20,
    }


def main(argv: list[str] | None = None) -> int:
    """Runs the benchmark and prints its figures."""
    ap = scenario_parser(__doc__, str(ROOT / "scenarios" / "monte_carlo_disturbance.toml"), "sweep scenario")
    ap.add_argument("--runs", type=int, default=1024, help="runs of the sweep (default: %(default)s)")
    ap.add_argument("--batch-sizes", default="64", help="batch sizes, comma-separated (default: %(default)s)")
    ap.add_argument("--child", type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    cpu = sorted(os.sched_getaffinity(0))[0]
    if args.child is not None:
        os.sched_setaffinity(0, {cpu})
        print(json.dumps(child(args.scenario, args.overrides, args.runs, args.child)))
        return 0
    print(f"scenario {args.scenario}, {args.runs} runs {' '.join('--set ' + o for o in args.overrides)}")
    print(f"load average {os.getloadavg()[0]:.2f}; one worker pinned to core {cpu}")
    print(
        f"{'batch size':>10}{'runs':>7}{'wall s':>9}{'agg. RTF':>10}"
        f"{'worker peak RSS MiB':>21}{'files MiB/run':>15}"
    )
    for size in (int(v) for v in args.batch_sizes.split(",")):
        cmd = [sys.executable, __file__, "--scenario", args.scenario, "--runs", str(args.runs)]
        cmd += ["--child", str(size)] + [x for o in args.overrides for x in ("--set", o)]
        out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
        r = json.loads(out.strip().splitlines()[-1])
        print(
            f"{size:>10}{r['runs']:>7}{r['wall_s']:>9.1f}{r['sim_s'] / r['wall_s']:>9.0f}x"
            f"{r['worker_peak_rss_mib']:>21.0f}{r['files_mib_per_run']:>15.2f}"
            + (f"  ({r['failed']} failed)" if r["failed"] else "")
            + (f"  (engine {r['engine']})" if r["engine"] != "batch" else "")
        )
    print("worker peak RSS: ru_maxrss of the sweep's worker process; files: one run's folder")
    return 0


if __name__ == "__main__":
    sys.exit(main())
