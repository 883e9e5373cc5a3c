"""Single-run speed-up: the real-time factor of ``auv run``'s loop here against an older revision.

Usage::

    python benchmarks/single_run_speedup.py --baseline d2116cb     # issue 15's branch point
    python benchmarks/single_run_speedup.py --baseline REV --scenario scenarios/paper_case1.toml
    python benchmarks/single_run_speedup.py --baseline-tree /work/wt/h15base \
        --baseline-plugin /work/wt/h15base/build-local/libremus_hydro.so

The baseline revision is extracted with ``git archive`` into a temporary folder (or
``--baseline-tree`` names a checkout of it) and its own hydrodynamics plugin is built there with
CMake (``--baseline-plugin`` names one already built): the plugin's configuration keys change
between revisions, so a baseline model does not load with this tree's plugin. Each tree's child
process loads its own plugin (``AUV_PLUGIN_LIBRARY``; this tree: the installed one unless that
variable is set). Both trees run the same scenario (recording off: ``logging.hydro = false``, no
files; each tree reads its own copy of a shipped scenario) in fresh child processes pinned to the
same core, alternating, ``--rounds`` times each; the second run of a fresh plant is timed as
``RunResult.real_time_factor`` does (wall clock) and also in CPU time of the process (less
sensitive to other load on a shared machine). Reported: the median real-time factor of each tree
and their ratio, and the same for each process's first run (wall clock, with what a plant pays
once on its first run: this tree compiles its stepping model then, see
``Mujoco6DOF.fast_stepping``). Goal: at least 2x on ``paper_case1_6dof_limited``.
"""

from __future__ import annotations

import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks._cli import scenario_parser  # noqa: E402

CHILD = """
import json, os, sys, time
os.sched_setaffinity(0, {CPU})
sys.path.insert(0, os.getcwd())
from auv_env.scenario import build, load_scenario
sc = load_scenario(SCENARIO, ["logging.hydro=false", "logging.timeseries=false", *OVERRIDES])
o = build.make_run(sc.settings)
w0 = time.perf_counter()
o.run()  # warm-up; its wall time includes what a plant's first run pays once
first = time.perf_counter() - w0
w0, c0 = time.perf_counter(), time.process_time()
r = o.run()
wall, cpu = time.perf_counter() - w0, time.process_time() - c0
print(json.dumps({"status": r.status, "wall_rtf": sc.settings["duration"] / wall,
                  "cpu_rtf": sc.settings["duration"] / cpu, "first_rtf": sc.settings["duration"] / first}))
"""


def _measure(
    tree: pathlib.Path, scenario: str, overrides: list[str], cpu: int, plugin: str | None = None
) -> dict:
    code = (
        CHILD.replace("CPU", str(cpu))
        .replace("SCENARIO", repr(scenario))
        .replace("OVERRIDES", repr(overrides))
    )
    env = dict(os.environ)
    if plugin is not None:
        env["AUV_PLUGIN_LIBRARY"] = plugin
    out = subprocess.run([sys.executable, "-c", code], cwd=tree, capture_output=True, text=True, env=env)
    if out.returncode:
        raise SystemExit(f"{tree}: the run failed:\n{out.stderr.strip()}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def build_plugin(tree: pathlib.Path) -> str:
    """Builds ``tree``'s hydrodynamics plugin with CMake into ``tree/build-bench``; its path."""
    build = tree / "build-bench"
    for cmd in (
        ["cmake", "-S", str(tree), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release"],
        ["cmake", "--build", str(build)],
    ):
        subprocess.run(cmd, check=True, capture_output=True)
    return str(next(build.glob("libremus_hydro*.so")))


def main(argv: list[str] | None = None) -> int:
    """Runs the benchmark and prints its figures."""
    ap = scenario_parser(__doc__, str(ROOT / "scenarios" / "paper_case1_6dof_limited.toml"), "scenario file")
    ap.add_argument("--baseline", default=None, help="git revision to compare against (e.g. d2116cb)")
    ap.add_argument(
        "--baseline-tree", default=None, help="a checkout of the baseline (instead of --baseline)"
    )
    ap.add_argument("--baseline-plugin", default=None, help="the baseline's built plugin (default: build it)")
    ap.add_argument("--rounds", type=int, default=3, help="alternating runs per tree (default: %(default)s)")
    args = ap.parse_args(argv)
    if (args.baseline is None) == (args.baseline_tree is None):
        ap.error("give one of --baseline REV and --baseline-tree PATH")
    cpu = sorted(os.sched_getaffinity(0))[0]
    scenario = str(pathlib.Path(args.scenario).resolve())
    with tempfile.TemporaryDirectory() as tmp:
        if args.baseline_tree is not None:
            base = pathlib.Path(args.baseline_tree).resolve()
            label = str(base)
        else:
            base = pathlib.Path(tmp)
            label = args.baseline
            archive = subprocess.run(
                ["git", "-C", str(ROOT), "archive", args.baseline], capture_output=True, check=True
            )
            subprocess.run(["tar", "-x", "-C", str(base)], input=archive.stdout, check=True)
        plugin = args.baseline_plugin or build_plugin(base)
        res: dict[str, list[dict]] = {"baseline": [], "this tree": []}
        # each tree reads its own copy of a shipped scenario (the schema changes between revisions)
        path = pathlib.Path(scenario)
        rel = path.relative_to(ROOT) if path.is_relative_to(ROOT) else None
        base_scenario = str(base / rel) if rel is not None and (base / rel).exists() else scenario
        for _ in range(args.rounds):
            res["baseline"].append(_measure(base, base_scenario, args.overrides, cpu, plugin))
            res["this tree"].append(_measure(ROOT, scenario, args.overrides, cpu))
    print(f"scenario {args.scenario}, pinned to cpu {cpu}, load average {os.getloadavg()[0]:.2f}")
    med = {}
    for name, rs in res.items():
        med[name] = tuple(statistics.median(r[k] for r in rs) for k in ("wall_rtf", "cpu_rtf", "first_rtf"))
        print(
            f"{name:10} ({label if name == 'baseline' else 'HEAD'}): real-time factor median "
            f"{med[name][0]:.0f}x wall, {med[name][1]:.0f}x CPU; a plant's first run {med[name][2]:.0f}x "
            f"wall ({', '.join(sorted({r['status'] for r in rs}))})"
        )
    ratio = [med["this tree"][i] / med["baseline"][i] for i in range(3)]
    print(f"speed-up: {ratio[0]:.2f}x wall clock, {ratio[1]:.2f}x CPU time (goal >= 2x)")
    print(f"a plant's first run (one-off costs included): {ratio[2]:.2f}x wall clock")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
