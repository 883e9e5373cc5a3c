"""The cost of writing one run's ``timeseries.parquet``: the C pages, the Python pages, Arrow's writer.

Usage::

    taskset -c 0 python benchmarks/series_encoder.py            # a 1 s and a 100 s run's file
    taskset -c 0 python benchmarks/series_encoder.py --repeat 7

The columns are those of one run of ``monte_carlo_disturbance`` (100 s, ``plant.timestep = 0.01``,
default logging: 118 float64 columns at every 10 ms sample), and of its first 101 samples (a 1 s
run). Each file is written to memory, in the same invocation and alternating:

* ``C pages``: :func:`auv_env.runs.logged.encode`, the float columns' pages and chunks by the plugin
  library's ``auv_parquet_columns`` (``src/parquet_pages.c``), as every run's file is written;
* ``Python pages``: the same encoder with ``AUV_NATIVE_PARQUET=0`` (Arrow's Snappy, a Python loop
  over the columns);
* ``Arrow's writer``: ``pyarrow.parquet.write_table`` of the same table (the general writer).

Printed: the CPU time of a file [ms] (best of ``--repeat`` rounds of many files), the file's size,
and each one's ratio to the C pages' time. The SHA-256 a sweep takes of the bytes it writes is not
counted (the same for each).
"""

from __future__ import annotations

import argparse
import io
import os
import pathlib
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def run_columns() -> dict:
    """A 100 s run's full-rate columns (the one-run path)."""
    from auv_env.runs import engine
    from auv_env.scenario import expand, load_scenario

    scenario = load_scenario(ROOT / "scenarios" / "monte_carlo_disturbance.toml", ["plant.timestep=0.01"])
    summary, columns = engine.simulate_one(expand(scenario)[0])
    if summary["status"] != "ok":
        raise SystemExit(f"the run failed: {summary.get('error')}")
    return columns


def main(argv: list[str] | None = None) -> int:
    """Measures and prints the figures."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=5, help="rounds, the best kept (default: %(default)s)")
    args = ap.parse_args(argv)
    import pyarrow.parquet as pq

    from auv_env.runs import logged, parquet_file

    full = run_columns()
    short = {k: v[:101].copy() for k, v in full.items()}
    rid = "monte_carlo_disturbance-0123456789ab"

    def c_pages(cols: dict) -> bytes:
        return logged.encode(cols, rid)

    def python_pages(cols: dict) -> bytes:
        os.environ["AUV_NATIVE_PARQUET"] = "0"
        parquet_file._native.cache_clear()
        try:
            return logged.encode(cols, rid)
        finally:
            del os.environ["AUV_NATIVE_PARQUET"]
            parquet_file._native.cache_clear()

    def arrow(cols: dict) -> bytes:
        buf = io.BytesIO()
        pq.write_table(logged.table(cols, rid), buf, row_group_size=logged.ROW_GROUP)
        return buf.getvalue()

    if parquet_file._native() is None:
        raise SystemExit("the plugin library lacks auv_parquet_columns: rebuild the package")
    ways = {"C pages": c_pages, "Python pages": python_pages, "Arrow's writer": arrow}
    print(f"timeseries.parquet of a monte_carlo_disturbance run: {len(full)} columns, CPU time a file")
    print(f"{'':>16} {'1 s (101 rows)':>26} {'100 s (10,001 rows)':>26}")
    best: dict = {}
    sizes: dict = {}
    for _ in range(args.repeat):
        for label, cols, count in (("1 s", short, 400), ("100 s", full, 8)):
            for name, fn in ways.items():
                fn(cols)
                t0 = time.process_time()
                for _ in range(count):
                    data = fn(cols)
                cost = (time.process_time() - t0) / count
                best[(name, label)] = min(best.get((name, label), cost), cost)
                sizes[(name, label)] = len(data)
    for name in ways:
        cells = []
        for label in ("1 s", "100 s"):
            ms = 1e3 * best[(name, label)]
            ratio = best[(name, label)] / best[("C pages", label)]
            cells.append(f"{ms:7.3f} ms {ratio:5.2f}x {sizes[(name, label)] / 1e3:7.1f} kB")
        print(f"{name:>16} " + " ".join(f"{c:>26}" for c in cells))
    return 0


if __name__ == "__main__":
    sys.exit(main())
