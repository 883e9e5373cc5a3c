"""What running each Dask batch in a child process costs: per batch, and once per worker.

Usage::

    taskset -c 0 python benchmarks/dask_isolation.py                  # paper_case1, 1 s runs
    taskset -c 0 python benchmarks/dask_isolation.py --batch 8 --set duration=5

A Dask worker runs each batch in a child process (``auv_env.runs.isolated``), so that a run past
its limit can be killed. This measures, in one process, alternating batch by batch: the batch run
in this process as the engine runs it (``batch.simulate_pool``, the Parquet bytes encoded as a
worker encodes them), and the same batch through ``batch.execute_remote`` (the worker's path: the
specs pickled to the warm child, the summaries and Parquet bytes pickled back). Reported: the median
time of each, their difference (the per-batch overhead) and ratio, and the child's start-up (its
imports, paid once per worker and after each killed run).
"""

from __future__ import annotations

import json
import pathlib
import statistics
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks._cli import scenario_parser  # noqa: E402


def main() -> None:
    ap = scenario_parser(__doc__, "scenarios/paper_case1.toml", "scenario")
    ap.add_argument("--batch", type=int, default=1, help="runs per batch (default: %(default)s)")
    ap.add_argument("--repeats", type=int, default=15, help="batches of each kind (default: %(default)s)")
    args = ap.parse_args()

    from auv_env.runs import batch, isolated, outputs
    from auv_env.scenario import expand, load_scenario

    spec = expand(load_scenario(args.scenario, ["duration=1", *args.overrides]))[0]
    specs = [spec] * args.batch
    limits = [600.0] * args.batch

    def in_process() -> None:
        def on_result(s, summary, columns):
            if columns is not None:
                outputs.encode_timeseries(columns, s.run_id, s.settings.get("logging"))

        batch.simulate_pool(specs, on_result, limits=limits)

    t0 = time.perf_counter()
    child = isolated.Child(("auv_env.runs.batch", "pyarrow.parquet"))
    child.wait_ready()
    child.kill()
    start_s = time.perf_counter() - t0  # the process and its imports, until it is ready
    in_process()
    batch.execute_remote(specs, limits, "pool")  # warms the pooled child and its first model
    local, remote = [], []
    for _ in range(args.repeats):
        t = time.perf_counter()
        in_process()
        local.append(time.perf_counter() - t)
        t = time.perf_counter()
        batch.execute_remote(specs, limits, "pool")
        remote.append(time.perf_counter() - t)
    a, b = statistics.median(local), statistics.median(remote)
    print(
        json.dumps(
            {
                "scenario": args.scenario,
                "runs_per_batch": args.batch,
                "in_process_ms": round(1e3 * a, 1),
                "in_child_ms": round(1e3 * b, 1),
                "overhead_ms_per_batch": round(1e3 * (b - a), 1),
                "ratio": round(b / a, 3),
                "child_start_s": round(start_s, 2),
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
