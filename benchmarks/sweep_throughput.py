"""Sweep throughput with 1 and 2 local workers, and peak memory per worker.

Usage::

    python benchmarks/sweep_throughput.py                       # monte_carlo_disturbance, 16 runs
    python benchmarks/sweep_throughput.py --workers 1,2,4 --set duration=50
    python benchmarks/sweep_throughput.py --scenario scenarios/gain_sweep_atsmc.toml

Each worker count runs the whole sweep in a fresh child process (so memory figures do not mix),
into a fresh temporary folder, with the files written as a user's sweep writes them. One worker
runs the runs in that process (as ``auv sweep --workers 1`` does); more use the process pool
(spawned workers, their start-up included in the time). Reported per worker count: wall time,
runs per second, simulated seconds per wall second, the speed-up over one worker, and the peak
resident memory of a worker (the largest ``ru_maxrss`` among the worker processes). Goal: at least
1.8x with 2 workers on 2 cores.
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

from benchmarks._cli import scenario_parser  # noqa: E402


def child(scenario: str, overrides: list[str], workers: int) -> dict:
    """Runs the sweep once (in this process) and returns its figures."""
    from auv_env.runs import batch
    from auv_env.scenario import expand, load_scenario

    specs = expand(load_scenario(scenario, overrides))
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        report = batch.run_many(specs, out, workers=workers, progress=False)
        wall = time.perf_counter() - t0
    self_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # MiB (Linux: KiB)
    kids_rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    sim = sum(s.settings["duration"] for s in specs)
    return {
        "workers": workers,
        "runs": len(specs),
        "failed": report.failed,
        "wall_s": wall,
        "runs_per_s": len(specs) / wall,
        "sim_s_per_wall_s": sim / wall,
        "worker_peak_rss_mib": self_rss if workers == 1 else kids_rss,
        "main_peak_rss_mib": self_rss,
    }


def main(argv: list[str] | None = None) -> int:
    """Runs the benchmark and prints its figures."""
    ap = scenario_parser(__doc__, str(ROOT / "scenarios" / "monte_carlo_disturbance.toml"), "sweep scenario")
    ap.add_argument("--workers", default="1,2", help="comma-separated worker counts (default: %(default)s)")
    ap.add_argument("--child", type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child is not None:
        print(json.dumps(child(args.scenario, args.overrides, args.child)))
        return 0

    counts = [int(w) for w in args.workers.split(",")]
    print(f"scenario {args.scenario} {' '.join('--set ' + o for o in args.overrides)}")
    print(
        f"machine  {platform.machine()}, {len(os.sched_getaffinity(0))} cores available, "
        f"Python {platform.python_version()}, load average {os.getloadavg()[0]:.2f}"
    )
    results = []
    for w in counts:
        cmd = [sys.executable, __file__, "--scenario", args.scenario, "--child", str(w)]
        for o in args.overrides:
            cmd += ["--set", o]
        res = subprocess.run(cmd, capture_output=True, text=True, check=True)
        results.append(json.loads(res.stdout.strip().splitlines()[-1]))
    base = results[0]["wall_s"] if results and results[0]["workers"] == 1 else None
    print(
        f"{'workers':>7} {'runs':>5} {'failed':>6} {'wall [s]':>9} {'runs/s':>7} {'sim s/s':>8} "
        f"{'speed-up':>8} {'peak RSS/worker [MiB]':>22}"
    )
    for r in results:
        speed = f"{base / r['wall_s']:.2f}x" if base else "-"
        print(
            f"{r['workers']:>7} {r['runs']:>5} {r['failed']:>6} {r['wall_s']:>9.2f} {r['runs_per_s']:>7.2f} "
            f"{r['sim_s_per_wall_s']:>8.0f} {speed:>8} {r['worker_peak_rss_mib']:>22.0f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
