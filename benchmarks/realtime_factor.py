"""Real-time factor of a scenario's closed loop on one core, with recording off.

Usage::

    python benchmarks/realtime_factor.py                                  # paper_case1_6dof_limited
    python benchmarks/realtime_factor.py --scenario scenarios/paper_case1.toml --repeats 5
    python benchmarks/realtime_factor.py --profile                        # where the time goes

"Recording off" means ``logging.hydro = false`` (no hydrodynamic parts logged) and no files written;
the runner's preallocated state/command columns are still filled (they are how a run is judged).
The process is pinned to one core. Reported: the real-time factor of the simulation loop
(``RunResult.real_time_factor``: simulated seconds per wall-clock second of ``run_closed_loop``),
median and best of the repeats, and the one-off cost of building the run's objects (plant compile,
controller). Goal: at least 500x for ``paper_case1_6dof_limited.toml``.
"""

from __future__ import annotations

import cProfile
import os
import pathlib
import platform
import pstats
import statistics
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from auv_env.scenario import build, load_scenario  # noqa: E402
from benchmarks._cli import scenario_parser  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    """Runs the benchmark and prints its figures."""
    ap = scenario_parser(__doc__, str(ROOT / "scenarios" / "paper_case1_6dof_limited.toml"), "scenario file")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs (default: %(default)s)")
    ap.add_argument("--cpu", type=int, default=None, help="core to pin to (default: the first allowed)")
    ap.add_argument("--profile", action="store_true", help="print the top functions of one profiled run")
    args = ap.parse_args(argv)

    allowed = sorted(os.sched_getaffinity(0))
    cpu = args.cpu if args.cpu is not None else allowed[0]
    os.sched_setaffinity(0, {cpu})
    sc = load_scenario(args.scenario, ["logging.hydro=false", "logging.timeseries=false", *args.overrides])
    settings = sc.settings

    t0 = time.perf_counter()
    objs = build.make_run(settings)
    build_s = time.perf_counter() - t0
    # the 6-DOF plant's stepping model (what its loop steps), compiled once per plant before the
    # loop's clock starts (the runner does it on the plant's first run; here separately, timed)
    prepare = getattr(objs.plant, "prepare_fast_stepping", None)
    t0 = time.perf_counter()
    stepping = prepare() if prepare is not None else False
    stepping_s = time.perf_counter() - t0

    once = objs.run  # the closed loop alone (build.run adds the diag.* columns)
    once()  # warm-up
    rtf, walls, status = [], [], set()
    for _ in range(args.repeats):
        r = once()
        rtf.append(r.real_time_factor)
        walls.append(r.wall_time_s)
        status.add(r.status)
    plant = settings["plant"]
    print(f"scenario          {sc.source} ({sc.name})")
    print(
        f"plant             {plant['kind']}, {plant['integrator']}, dt = {plant['timestep']} s; "
        f"controller period {objs.controller.sample_time} s; duration {settings['duration']} s"
    )
    print(
        f"machine           {platform.processor() or platform.machine()}, pinned to cpu {cpu}, "
        f"Python {platform.python_version()}, load average {os.getloadavg()[0]:.2f}"
    )
    print(f"status            {', '.join(sorted(status))}")
    print(f"build (once)      {build_s * 1e3:.0f} ms")
    if stepping:
        print(f"stepping model    {stepping_s * 1e3:.0f} ms (once per plant, before its first loop)")
    print(
        f"loop wall time    median {statistics.median(walls):.3f} s, best {min(walls):.3f} s "
        f"({args.repeats} runs)"
    )
    steps = settings["duration"] / plant["timestep"]
    periods = settings["duration"] / objs.controller.sample_time
    print(
        f"per physics step  {statistics.median(walls) / steps * 1e6:.1f} us (all costs included); "
        f"per control period {statistics.median(walls) / periods * 1e6:.1f} us"
    )
    print(f"real-time factor  median {statistics.median(rtf):.0f}x, best {max(rtf):.0f}x (goal >= 500x)")
    if args.profile:
        prof = cProfile.Profile()
        prof.enable()
        once()
        prof.disable()
        pstats.Stats(prof).sort_stats("tottime").print_stats(18)
    return 0


if __name__ == "__main__":
    sys.exit(main())
