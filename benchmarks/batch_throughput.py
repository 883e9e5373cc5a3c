"""Aggregate real-time factor of a Monte Carlo batch: the batch engine against one run at a time.

Usage::

    python benchmarks/batch_throughput.py                          # 64 x 100 s monte_carlo_disturbance
    python benchmarks/batch_throughput.py --set duration=10 --sizes 1,16,64,256
    python benchmarks/batch_throughput.py --scenario scenarios/sensors_realistic.toml --runs 16 \
        --sizes 16 --no-two-workers --set duration=10   # a scenario without [sweep]: N seeds of it
    taskset -c 0 python benchmarks/batch_throughput.py --sizes 64,256 --timesteps 0.005,0.01 --no-two-workers

Every figure comes from a fresh child process pinned to one core (``taskset``-like, with
``os.sched_setaffinity``), run one after the other in this one invocation:

* ``one at a time``: ``auv_env.runs.engine.simulate_one`` in a loop over the specs, i.e. what
  ``auv_env.runs.batch._simulate`` (the pool engine of ``auv sweep``) does per run, files not written;
* ``batch B``: ``auv_env.runs.engine.simulate_batch`` over the same specs in chunks of B runs
  (``min_batch=1``: B = 1 goes through the batch engine too); a size B above the sweep's runs
  runs B draws of the same scenario in one batch (the line says so);
* ``2 workers``: the specs split in two halves, each half in its own process on its own core,
  for both engines (wall time of the slower half).

With ``--spool`` the batches write each run's series chunk by chunk into a temporary folder, as a
sweep worker does (``simulate_batch(spool=...)``), and drop the files; without it they keep the
columns in memory.

With ``--timesteps`` the lines are repeated for each physics step (``--set plant.timestep=...``),
each block with its own one-at-a-time line, all in this one invocation.

Reported per line: wall time, aggregate real-time factor (simulated seconds of all runs per wall
second), its ratio to one-at-a-time at the same step (``x one``) and to the first one-at-a-time
line (``x first``), the share of the batch loop's wall time spent in MuJoCo (the rollouts'
``mj_step`` and the end-of-period ``mj_forward``) and in ``mj_step`` alone (``-`` where a period
runs in one C call, ``auv_advance_rows``, which is timed as a whole), and the peak resident
memory of the worker (``ru_maxrss``). ``sweep`` runs more than the scenario's 16 draws by setting
``[sweep] runs`` in the scenario text (a scenario without ``[sweep]`` gets one: N seeds of
it). Goal: the batch engine at 500x or more on one core.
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


def specs_for(scenario: str, overrides: list[str], runs: int) -> list:
    """The sweep's specs with ``[sweep] runs`` set to ``runs``."""
    import re

    from auv_env.scenario import expand, loads_scenario

    text = pathlib.Path(scenario).read_text()
    text, n = re.subn(r"(?m)^runs\s*=\s*\d+", f"runs = {runs}", text)
    if n == 0 and not re.search(r"(?m)^\[sweep", text):  # a scenario without a sweep: N seeds of it
        text, n = text + f"\n[sweep]\nruns = {runs}\n", 1
    if n != 1:
        raise SystemExit(f"{scenario}: no single '[sweep] runs = N' line to set")
    return expand(loads_scenario(text, scenario, overrides))


def child(scenario: str, overrides: list[str], runs: int, mode: str, part: str, spool: bool = False) -> dict:
    """One measurement in this process (pinned to one core): mode ``one`` or ``batch:<B>``."""
    from auv_env.runs import engine, logged

    if mode.startswith("batch:"):
        runs = max(runs, int(mode.split(":")[1]))
    specs = specs_for(scenario, overrides, runs)
    if part != "all":
        i, k = (int(v) for v in part.split("/"))
        specs = specs[i::k]
    stats: dict[str, float] = {}
    failed = 0

    def on_result(spec, summary, columns) -> None:  # noqa: ANN001
        nonlocal failed
        failed += summary["status"] != "ok"
        if isinstance(columns, logged.SeriesFile):  # written as a sweep worker writes it: dropped
            os.unlink(columns.path)

    t0, c0 = time.perf_counter(), time.process_time()
    if mode == "one":
        for spec in specs:
            on_result(spec, *engine.simulate_one(spec))
    else:
        size = int(mode.split(":")[1])
        with tempfile.TemporaryDirectory(prefix="auv-spool-") as d:
            for j in range(0, len(specs), size):
                engine.simulate_batch(
                    specs[j : j + size], on_result, min_batch=1, stats=stats, spool=d if spool else None
                )
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {
        "runs": len(specs),
        "failed": failed,
        "wall_s": wall,
        "cpu_s": cpu,
        "sim_s": sum(float(s.settings["duration"]) for s in specs),
        "mujoco_share": (stats.get("step_s", 0.0) + stats.get("forward_s", 0.0)) / stats["loop_s"]
        if stats.get("loop_s") and not stats.get("native_s")
        else None,
        # the classical autopilot's C loop (MuJoCo, the controllers and the log rows, timed as one)
        "native_share": stats["native_s"] / stats["loop_s"] if stats.get("native_s") else None,
        # mj_step alone only where the read was timed apart (a period in one C call times both as one)
        "step_share": stats.get("step_s", 0.0) / stats["loop_s"]
        if stats.get("loop_s") and stats.get("forward_s", 0.0) > 0
        else None,
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }


def _share(mujoco: list[float], native: list[float]) -> str:
    """The MuJoCo column: MuJoCo's mean share, or the C loop's (``C``), or ``-``."""
    if mujoco:
        return f"{100 * sum(mujoco) / len(mujoco):.0f} %"
    return f"C {100 * sum(native) / len(native):.0f} %" if native else "-"


def _spawn(
    args: argparse.Namespace, overrides: list[str], mode: str, part: str, cpu: int
) -> subprocess.Popen:
    cmd = [sys.executable, __file__, "--scenario", args.scenario, "--runs", str(args.runs)]
    cmd += ["--child", mode, "--part", part, "--cpu", str(cpu)] + (["--spool"] if args.spool else [])
    for o in overrides:
        cmd += ["--set", o]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)


def _result(p: subprocess.Popen) -> dict:
    out, _ = p.communicate()
    if p.returncode:
        raise SystemExit(f"child failed ({p.returncode})")
    return json.loads(out.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    """Runs the benchmark and prints its figures."""
    ap = scenario_parser(__doc__, str(ROOT / "scenarios" / "monte_carlo_disturbance.toml"), "sweep scenario")
    ap.add_argument("--runs", type=int, default=64, help="runs of the sweep (default: %(default)s)")
    ap.add_argument("--sizes", default="1,16,64,256", help="batch sizes (default: %(default)s)")
    ap.add_argument("--no-two-workers", action="store_true", help="skip the 2-worker lines")
    ap.add_argument(
        "--timesteps", default=None, help="physics steps [s], comma-separated (default: the scenario's)"
    )
    ap.add_argument(
        "--spool",
        action="store_true",
        help="batches write their series as a sweep worker does (then drop them)",
    )
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--part", default="all", help=argparse.SUPPRESS)
    ap.add_argument("--cpu", type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    allowed = sorted(os.sched_getaffinity(0))
    if args.child is not None:
        os.sched_setaffinity(0, {args.cpu if args.cpu is not None else allowed[0]})
        print(json.dumps(child(args.scenario, args.overrides, args.runs, args.child, args.part, args.spool)))
        return 0

    print(f"scenario {args.scenario}, {args.runs} runs {' '.join('--set ' + o for o in args.overrides)}")
    print(
        f"machine  {platform.machine()}, {len(allowed)} cores available, Python {platform.python_version()}, "
        f"load average {os.getloadavg()[0]:.2f}"
    )
    steps = [None] if args.timesteps is None else [float(v) for v in args.timesteps.split(",")]
    print(
        f"{'':40}{'wall s':>9}{'agg. RTF':>10}{'x one':>8}{'x first':>9}{'CPU RTF':>9}{'MuJoCo':>8}"
        f"{'step':>7}{'RSS MiB':>9}"
    )
    first = None
    for dt in steps:
        over = list(args.overrides) + ([f"plant.timestep={dt}"] if dt is not None else [])
        tag = f"{dt * 1000:g} ms, " if dt is not None else ""
        lines = [(f"{tag}one at a time, 1 core", [("one", "all", allowed[0])])]
        for b in (int(v) for v in args.sizes.split(",")):
            label = f"{tag}batch {b}, 1 core" + (f" ({b} runs)" if b > args.runs else "")
            lines.append((label, [(f"batch:{b}", "all", allowed[0])]))
        if not args.no_two_workers and len(allowed) >= 2:
            lines.append(
                (f"{tag}one at a time, 2 workers", [("one", f"{i}/2", allowed[i]) for i in range(2)])
            )
            big = min(args.runs // 2, max(int(v) for v in args.sizes.split(",")))
            lines.append(
                (f"{tag}batch {big}, 2 workers", [(f"batch:{big}", f"{i}/2", allowed[i]) for i in range(2)])
            )
        base_rtf = None
        for label, parts in lines:
            procs = [_spawn(args, over, mode, part, cpu) for mode, part, cpu in parts]
            res = [_result(p) for p in procs]
            wall = max(r["wall_s"] for r in res)
            sim = sum(r["sim_s"] for r in res)
            cpu = max(r["cpu_s"] for r in res)
            rtf = sim / wall
            if base_rtf is None:
                base_rtf = rtf
            if first is None:
                first = rtf
            share = [r["mujoco_share"] for r in res if r["mujoco_share"] is not None]
            native = [r["native_share"] for r in res if r["native_share"] is not None]
            step = [r["step_share"] for r in res if r["step_share"] is not None]
            cpu_rtf = sim / cpu / len(res)
            print(
                f"{label:40}{wall:9.2f}{rtf:9.0f}x{rtf / base_rtf:7.2f}x{rtf / first:8.2f}x{cpu_rtf:8.0f}x"
                f"{_share(share, native):>8}"
                f"{(f'{100 * sum(step) / len(step):.0f} %' if step else '-'):>7}"
                f"{max(r['peak_rss_mib'] for r in res):9.0f}"
                + (f"  ({sum(r['failed'] for r in res)} failed)" if any(r["failed"] for r in res) else ""),
                flush=True,
            )
    print(
        "agg. RTF: simulated seconds of all runs per wall second; CPU RTF: per CPU second of a worker "
        "(less sensitive to other load); MuJoCo/step: share of the batch loop's wall time in MuJoCo "
        "(mj_step + mj_forward) and in mj_step alone (-: the period in one C call, timed as a whole; "
        "C: the classical autopilot's C loop, MuJoCo, the controllers and the log rows timed as one)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
