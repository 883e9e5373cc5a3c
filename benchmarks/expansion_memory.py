"""The memory and time of a sweep's expanded runs, their settings' tables shared or each run's whole.

Usage::

    python benchmarks/expansion_memory.py                 # 2,000 runs of monte_carlo_disturbance
    python benchmarks/expansion_memory.py --runs 20000

The scenario (default: ``monte_carlo_disturbance``, ``--set duration=1 --set plant.timestep=0.01``)
with ``sweep.runs = N`` is expanded as ``auv sweep`` expands it (its heap frozen,
:mod:`auv_env.runs.frozen_heap`), twice each way, alternating: with the runs sharing the tables of
their settings they have alike (:mod:`auv_env.scenario.sweep_template`, what ``expand`` does) and
with every run's settings a whole copy of their own. Reported: the memory the expanded runs hold
(``tracemalloc``, in a third expansion each way: the bytes allocated and still held when it ends)
and the expansion's wall time without ``tracemalloc`` (the faster of the two), per run.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time
import tracemalloc

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SCENARIO = ROOT / "scenarios" / "monte_carlo_disturbance.toml"


def main(argv: list[str] | None = None) -> int:
    """Measures and prints the figures."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=2000, help="runs (default: %(default)s)")
    args = ap.parse_args(argv)
    from auv_env.runs.frozen_heap import frozen_heap
    from auv_env.scenario import loads_scenario
    from auv_env.scenario import sweep as sweep_lib

    text = SCENARIO.read_text().replace("runs = 16", f"runs = {args.runs}")
    overrides = ["duration=1", "plant.timestep=0.01"]
    walls: dict[bool, float] = {}
    held: dict[bool, int] = {}

    def expanded(share: bool, traced: bool) -> float:
        sc = loads_scenario(text, str(SCENARIO), overrides)
        with frozen_heap():
            if traced:
                tracemalloc.start()
            t0 = time.perf_counter()
            specs, _ = sweep_lib._expanded(sc, args.runs, None, share=share)  # noqa: SLF001
            wall = time.perf_counter() - t0
            if traced:
                held[share] = tracemalloc.get_traced_memory()[0]
                tracemalloc.stop()
            del specs
        return wall

    for _ in range(2):  # the time without tracemalloc, alternating
        for share in (True, False):
            walls[share] = min(walls.get(share, float("inf")), expanded(share, traced=False))
    for share in (True, False):
        expanded(share, traced=True)
    print(f"{SCENARIO.name}: {args.runs} runs, --set {' --set '.join(overrides)}")
    for share in (True, False):
        label = "tables shared" if share else "whole copies"
        print(f"{label:>14}: {held[share] / args.runs / 1024:6.1f} kB a run, "
              f"{1e6 * walls[share] / args.runs:7.1f} us a run")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
