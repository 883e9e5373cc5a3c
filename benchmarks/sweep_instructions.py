"""The instructions `auv sweep` executes per run, counted by callgrind (not moved by other work).

Usage::

    python benchmarks/sweep_instructions.py                       # 1 s runs: 128 and 384 of them
    python benchmarks/sweep_instructions.py --baseline-tree DIR   # and another checkout, the same counts
    python benchmarks/sweep_instructions.py --duration 100 --runs 2,6
    python benchmarks/sweep_instructions.py --short-vs-long       # 2,000 x 1 s and 20 x 100 s themselves
    python benchmarks/sweep_instructions.py --expansion --runs 200,1000   # the expansion alone

It runs the command a user types, on a copy of the scenario (default: ``monte_carlo_disturbance``)
with ``sweep.runs = N``::

    python -m auv_env.cli sweep COPY --workers 1 --set plant.timestep=0.01 --set duration=D
        --no-progress --run-timeout 3600 --out TMP

under ``valgrind --tool=callgrind`` (the sweep process and its forked worker, each counted) for two
run counts N1 < N2, from each tree's root (so each imports its own code). Reported per tree: the
instructions of all its processes at N1 and N2, the cost of a run (I(N2) - I(N1)) / (N2 - N1), and
the fixed part (start-up, imports) I(N1) - N1 x that. Callgrind counts the instructions executed,
which do not depend on the other work on the machine, so two trees compare to a fraction of a
percent in one invocation; they leave out what an instruction count does not see (cache misses,
time in the kernel's disk work, waiting). Each command takes about 50x its usual time; the
``(N1, N2)`` pairs of all trees run two at a time.

``--expansion`` counts the sweep's expansion alone instead (``auv_env.scenario.expand`` of the
copy with ``duration = 1`` and ``plant.timestep = 0.01`` in one process, its heap frozen as
``auv sweep`` freezes it), at N1 and N2 runs: a run's share of it and the fixed part.

``--short-vs-long`` counts instead the two sweeps ``benchmarks/campaign.py --short-vs-long`` times
(2,000 runs of 1 s and 20 runs of 100 s, the same simulated time) and their ratio.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import os
import pathlib
import re
import subprocess
import sys
import tempfile
from typing import Any

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.sweep_vs_pvs import scenario_copy  # noqa: E402

SCENARIO = ROOT / "scenarios" / "monte_carlo_disturbance.toml"


def total_instructions(folder: pathlib.Path) -> int:
    """The instructions of every callgrind output file in ``folder`` (each process's ``totals:`` line)."""
    total = 0
    for path in sorted(folder.glob("cg.*")):
        m = re.search(r"^(?:totals|summary): (\d+)", path.read_text(errors="replace"), re.MULTILINE)
        if m is None:
            raise SystemExit(f"{path}: no totals line (did the process end normally?)")
        total += int(m.group(1))
    return total


def counted(tree: pathlib.Path, scenario: pathlib.Path, duration: float, work: pathlib.Path) -> int:
    """The instructions of one sweep of ``scenario`` run from ``tree`` (output and counts in ``work``)."""
    work.mkdir(parents=True)
    cmd = ["valgrind", "--tool=callgrind", "--trace-children=yes", f"--callgrind-out-file={work}/cg.%p"]
    cmd += [sys.executable, "-m", "auv_env.cli", "sweep", str(scenario), "--workers", "1"]
    cmd += ["--set", "plant.timestep=0.01", "--set", f"duration={duration:g}", "--no-progress"]
    cmd += ["--run-timeout", "3600", "--out", str(work / "out")]
    env = dict(os.environ, PYTHONPATH=str(tree))
    p = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True)
    if p.returncode:
        raise SystemExit(f"failed ({p.returncode}) in {tree}: {' '.join(cmd)}\n{p.stderr[-2000:]}")
    files = len(list(work.glob("cg.*")))
    if files < 2:  # the sweep process and at least one worker
        raise SystemExit(f"{tree}: {files} process counted, not the sweep's and its worker's")
    return total_instructions(work)


#: the expansion alone, as ``auv sweep`` makes it (its heap frozen): argv[1] the scenario copy
_EXPAND = """
import sys
from auv_env.runs.frozen_heap import frozen_heap
from auv_env.scenario import expand, load_scenario
with frozen_heap():
    expand(load_scenario(sys.argv[1], ["duration=1", "plant.timestep=0.01"]), max_runs=10**6)
"""


def counted_expansion(tree: pathlib.Path, scenario: pathlib.Path, work: pathlib.Path) -> int:
    """The instructions of one process that expands ``scenario`` (a sweep) with ``tree``'s code."""
    work.mkdir(parents=True)
    cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={work}/cg.%p"]
    cmd += [sys.executable, "-c", _EXPAND, str(scenario)]
    p = subprocess.run(
        cmd, cwd=tree, env=dict(os.environ, PYTHONPATH=str(tree)), capture_output=True, text=True
    )
    if p.returncode:
        raise SystemExit(f"failed ({p.returncode}) in {tree}: the expansion\n{p.stderr[-2000:]}")
    return total_instructions(work)


def count_sweeps(
    scenario: pathlib.Path,
    trees: dict[str, pathlib.Path],
    sweeps: dict[Any, tuple[int, float]],
    expansion: bool = False,
) -> dict[tuple[str, Any], int]:
    """Each tree's instructions for each sweep (label -> (runs, duration [s])), two sweeps at a time.

    ``expansion``: the sweeps' expansions alone (:data:`_EXPAND`), not the sweeps.
    """
    with tempfile.TemporaryDirectory() as tmp:
        jobs = {}
        for i, name in enumerate(trees):
            for j, (label, (runs, duration)) in enumerate(sweeps.items()):
                folder = pathlib.Path(tmp) / f"{i}-{j}"
                folder.mkdir()
                copy = scenario_copy(scenario, runs, folder)[0]
                jobs[(name, label)] = (trees[name], copy, duration, folder / "work")
        with concurrent.futures.ThreadPoolExecutor(2) as pool:
            if expansion:
                jobs = {key: (tree, copy, work) for key, (tree, copy, _, work) in jobs.items()}
            count = counted_expansion if expansion else counted
            futures = {key: pool.submit(count, *job) for key, job in jobs.items()}
            return {key: f.result() for key, f in futures.items()}


def main(argv: list[str] | None = None) -> int:
    """Counts and prints the figures."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default=str(SCENARIO), help="sweep scenario (default: %(default)s)")
    ap.add_argument("--runs", default="128,384", help="the two run counts N1,N2 (default: %(default)s)")
    ap.add_argument("--duration", type=float, default=1.0, help="each run's duration [s] (default: 1)")
    ap.add_argument("--baseline-tree", default=None, metavar="DIR", help="another checkout to count beside")
    ap.add_argument("--short-vs-long", action="store_true", help="count 2,000 x 1 s and 20 x 100 s")
    ap.add_argument(
        "--expansion", action="store_true", help="count the sweep's expansion alone (in one process)"
    )
    args = ap.parse_args(argv)
    scenario = pathlib.Path(args.scenario)
    trees = {"this tree": ROOT}
    if args.baseline_tree:
        trees["baseline"] = pathlib.Path(args.baseline_tree).resolve()
    if args.short_vs_long:
        got = count_sweeps(scenario, trees, {"2000 x 1 s": (2000, 1.0), "20 x 100 s": (20, 100.0)})
        print(f"auv sweep {scenario.name}: 2,000 x 1 s and 20 x 100 s, --set plant.timestep=0.01 -j 1; "
              "instructions (callgrind)")  # fmt: skip
        print(f"{'tree':>10} {'2000 x 1 s':>18} {'20 x 100 s':>18} {'ratio':>8}")
        for name in trees:
            a, b = got[(name, "2000 x 1 s")], got[(name, "20 x 100 s")]
            print(f"{name:>10} {a:>18,} {b:>18,} {a / b:>8.4f}")
        return 0
    n1, n2 = (int(x) for x in args.runs.split(","))
    if not 0 < n1 < n2:
        raise SystemExit(f"--runs: two counts 0 < N1 < N2, got {args.runs}")
    got = count_sweeps(scenario, trees, {n: (n, args.duration) for n in (n1, n2)}, args.expansion)
    what = "the expansion of" if args.expansion else "auv sweep"
    print(f"{what} {scenario.name} with sweep.runs = {n1} and {n2}, --set "
          f"duration={args.duration:g} --set plant.timestep=0.01 -j 1; instructions (callgrind)")  # fmt: skip
    print(f"{'tree':>10} {'at N1':>16} {'at N2':>16} {'a run':>14} {'fixed':>16}")
    per = {}
    for name in trees:
        a, b = got[(name, n1)], got[(name, n2)]
        per[name] = (b - a) / (n2 - n1)
        print(f"{name:>10} {a:>16,} {b:>16,} {per[name]:>14,.0f} {a - n1 * per[name]:>16,.0f}")
    if "baseline" in per:
        print(f"a run: this tree {per['this tree'] / per['baseline']:.4f}x the baseline's instructions")
    return 0


if __name__ == "__main__":
    sys.exit(main())
