"""What a short run of a sweep costs, part by part, as a sweep worker runs it (in this process).

Usage::

    taskset -c 0 python benchmarks/run_overhead.py                  # 2,048 runs of 1 s
    taskset -c 0 python benchmarks/run_overhead.py --runs 512 --set duration=5

The runs are ``monte_carlo_disturbance``'s (``--set plant.timestep=0.01 --set duration=1``),
expanded as ``auv sweep`` expands them, then run in batches of 256 by
:func:`auv_env.runs.engine.simulate_batch` with the output folder as its spool, each run's files
written by :func:`auv_env.runs.outputs.write_run` as a sweep worker writes them. The wall time of
each part is summed over the runs (a part's time includes the parts it calls) and printed per run:

* ``expansion``: the sweep's expansion and validation (the sweep process's share);
* ``set-up``: a run's objects (``_prepare``: controllers, references, disturbance, sensors) and its
  share of its batch's (``_Batch``: the plants, the batched controller);
* ``periods in C``: the classical autopilot's periods (:mod:`auv_env.runs.native_loop`): the physics,
  the controllers and the log rows;
* ``chunk to streams and spool``: each chunk's rows to the run's streams (metrics, verdict,
  diagnostics) and its spool (``_Batch._flush``);
* ``timeseries.parquet``: the run's file written from its spool and hashed (``SeriesSpool.finish``);
* ``summary and commit``: the run's summary and ``write_run`` (``summary.json``, the folder);
* ``all of the batch engine``: :func:`~auv_env.runs.engine.simulate_batch` with the files.

What a sweep adds beyond this (the worker's start, the reports to the sweep process, the index,
``summary.parquet``) is in ``benchmarks/campaign.py --short-vs-long``'s times.
"""

from __future__ import annotations

import argparse
import collections
import pathlib
import shutil
import sys
import tempfile
import time
from typing import Any

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.batch_throughput import specs_for  # noqa: E402

SCENARIO = ROOT / "scenarios" / "monte_carlo_disturbance.toml"


def main(argv: list[str] | None = None) -> int:
    """Measures and prints the figures."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=2048, help="runs (default: %(default)s)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="another override")
    args = ap.parse_args(argv)
    from auv_env.core import mujoco_timer
    from auv_env.runs import engine, logged, native_loop, outputs

    mujoco_timer.switch_off()  # as a sweep worker
    spent: collections.Counter[str] = collections.Counter()

    def timed(owner: Any, name: str, label: str) -> None:
        real = getattr(owner, name)

        def wrapper(*a: Any, **k: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return real(*a, **k)
            finally:
                spent[label] += time.perf_counter() - t0

        setattr(owner, name, wrapper)

    for owner, name, label in (
        (engine, "_prepare", "set-up"),
        (engine._Batch, "__init__", "set-up"),
        (native_loop.NativeLoop, "run", "periods in C"),
        (engine._Batch, "_flush", "chunk to streams and spool"),
        (logged.SeriesSpool, "finish", "timeseries.parquet"),
        (engine, "summarize", "summary and commit"),
        (outputs, "write_run", "summary and commit"),
    ):
        timed(owner, name, label)
    overrides = ["plant.timestep=0.01", "duration=1", *args.set]
    t0 = time.perf_counter()
    specs = specs_for(str(SCENARIO), overrides, args.runs)
    spent["expansion"] = time.perf_counter() - t0
    out = tempfile.mkdtemp(prefix="auv-overhead-")
    failed = [0]

    def on_result(spec: Any, summary: dict, columns: Any) -> None:
        failed[0] += summary["status"] != "ok"
        outputs.write_run(out, spec.run_id, summary, columns, sync=False, with_settings=False)

    models: dict = {}
    t0 = time.perf_counter()
    for j in range(0, len(specs), 256):
        engine.simulate_batch(specs[j : j + 256], on_result, models=models, spool=out)
    spent["all of the batch engine"] = time.perf_counter() - t0
    shutil.rmtree(out, ignore_errors=True)
    print(f"{SCENARIO.name}: {len(specs)} runs, --set {' --set '.join(overrides)} ({failed[0]} failed)")
    for label in (
        "expansion", "set-up", "periods in C", "chunk to streams and spool", "timeseries.parquet",
        "summary and commit", "all of the batch engine",
    ):  # fmt: skip
        print(f"{label:>28} {1e3 * spent[label] / len(specs):7.3f} ms a run")
    return 0


if __name__ == "__main__":
    sys.exit(main())
