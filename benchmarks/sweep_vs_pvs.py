"""The user's sweep command end to end against Fossen's pure-numpy PVS, on one core, in one run.

Usage::

    taskset -c 0 python benchmarks/sweep_vs_pvs.py --pvs /path/to/PythonVehicleSimulator
    taskset -c 0 python benchmarks/sweep_vs_pvs.py --pvs DIR --batch-size default,256
    taskset -c 0 python benchmarks/sweep_vs_pvs.py --pvs DIR --plugin installed,build/plugin/libremus_hydro.so

What it times is the command a user types: a copy of the scenario with ``sweep.runs = --runs``
(default: ``monte_carlo_disturbance``, 64 runs of 100 s), run as::

    python -m auv_env.cli sweep COPY --workers 1 --set plant.timestep=0.01 --out TMP [--batch-size B]

in a child process pinned to the first core this process may use, into a fresh folder: start-up,
imports, scenario expansion, the worker's start, the physics, the controllers and every run's
files included. Its real-time factor is the simulated seconds of all runs over the wall time (and
over the CPU time of the command and its worker). The baseline is PVS's step loop
(``benchmarks/pure_numpy_baseline.py``'s ``PVS remus100, step loop``: its ``remus100`` flying its
``depthHeadingAutopilot``, one model evaluation and forward Euler per 20 ms sample, nothing
logged), measured first and again last on the same core; the ratios take both PVS runs together.

``--baseline REV``: the same command of another git revision as an extra line (``baseline``),
alternating with this tree's: the revision is extracted with ``git archive`` and its plugin built
(``--baseline-tree DIR`` and ``--baseline-plugin LIB`` name ones already there); every command runs
from a temporary folder, so each imports its own tree; the last line gives this tree's best wall
time over the baseline's.

``--installed``: the same command of the installed package as an extra line (``installed package``),
alternating with this tree's: run with no ``PYTHONPATH`` from the temporary folder, so it imports
what ``pip install .`` put in site-packages, with the bytecode pip compiled there. This tree's own
line compiles its modules from source at each start where ``PYTHONDONTWRITEBYTECODE`` is set (in
both the command and its worker), which an installed package does not.

``--batch-size``: comma-separated batch sizes, ``default`` for the command as typed (the sweep's
default batch). ``--plugin``: comma-separated plugin libraries to compare, each as
``AUV_PLUGIN_LIBRARY`` for its lines (``installed``: the installed package's library, i.e. the
variable unset). ``--repeat``: each sweep line that many times, alternating, the best kept.
"""

from __future__ import annotations

import itertools
import os
import pathlib
import platform
import re
import resource
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks import pure_numpy_baseline as pnb  # noqa: E402
from benchmarks._cli import scenario_parser  # noqa: E402


def scenario_copy(src: pathlib.Path, runs: int, folder: pathlib.Path) -> tuple[pathlib.Path, float]:
    """A copy of ``src`` with ``runs`` Monte Carlo draws in ``folder``; returns it and its duration [s]."""
    text = src.read_text()
    new, n = re.subn(r"(?m)^(\[sweep\][^\[]*?^runs\s*=\s*)\d+", rf"\g<1>{runs}", text)
    if n != 1:
        raise SystemExit(f"{src}: no [sweep] runs = N line to change")
    m = re.search(r"(?m)^duration\s*=\s*([0-9.eE+-]+)", text)
    if m is None:
        raise SystemExit(f"{src}: no top-level duration")
    out = folder / src.name
    out.write_text(new)
    return out, float(m.group(1))


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def timed(cmd: list[str], env: dict[str, str], cwd: str | None = None) -> tuple[float, float]:
    """(wall, CPU) seconds of ``cmd`` (run in ``cwd``) and its children; exits on a failure."""
    c0, t0 = _children_cpu(), time.perf_counter()
    p = subprocess.run(cmd, env=env, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall, cpu = time.perf_counter() - t0, _children_cpu() - c0
    if p.returncode:
        raise SystemExit(f"failed ({p.returncode}): {' '.join(cmd)}\n{p.stderr[-2000:]}")
    return wall, cpu


def main(argv: list[str] | None = None) -> int:
    """Runs the benchmark and prints its figures."""
    ap = scenario_parser(__doc__, str(ROOT / "scenarios" / "monte_carlo_disturbance.toml"), "sweep scenario")
    ap.add_argument("--pvs", default=None, metavar="DIR", help="a PythonVehicleSimulator checkout")
    ap.add_argument("--baseline", default=None, metavar="REV", help="a git revision to time beside this tree")
    ap.add_argument("--baseline-tree", default=None, metavar="DIR", help="a checkout of the baseline")
    ap.add_argument("--baseline-plugin", default=None, metavar="LIB", help="the baseline's built plugin")
    ap.add_argument("--installed", action="store_true", help="also time the installed package's command")
    ap.add_argument("--pvs-duration", type=float, default=200.0, help="PVS run length [s]")
    ap.add_argument("--runs", type=int, default=64, help="sweep.runs of the copy (default: %(default)s)")
    ap.add_argument("--batch-size", default="default", help="batch sizes, or 'default'")
    ap.add_argument("--plugin", default="", help="plugin libraries to compare ('installed': the package's)")
    ap.add_argument("--repeat", type=int, default=1, help="times each sweep line runs, best kept")
    args = ap.parse_args(argv)
    cpu = sorted(os.sched_getaffinity(0))[0]
    pin = ["taskset", "-c", str(cpu)] if pnb._has_taskset() else []  # noqa: SLF001
    where = pnb.pvs_path(args.pvs)
    if where is None and not pnb.pvs_installed():
        raise SystemExit(f"no --pvs DIR given and no installed {pnb.PACKAGE}")
    pvs_env = dict(os.environ, MPLBACKEND="Agg")
    if where is not None:
        pvs_env["PYTHONPATH"] = os.pathsep.join([where, *filter(None, [pvs_env.get("PYTHONPATH")])])
    n = round(args.pvs_duration / 0.02)
    pvs_cmd = [*pin, sys.executable, "-c", pnb._PVS_DRIVER, "loop", str(n), "0.02"]  # noqa: SLF001
    plugins = [p.strip() for p in args.plugin.split(",") if p.strip()] or [None]
    sizes = [s.strip() for s in args.batch_size.split(",") if s.strip()]
    overrides = ["plant.timestep=0.01", *args.overrides]

    print(f"machine  {platform.machine()}, core {cpu}, Python {platform.python_version()}, "
          f"load average (1, 5, 15 min) {pnb._load()}")  # noqa: SLF001  # fmt: skip
    pvs = [pnb._run_child(pvs_cmd, pvs_env)]  # noqa: SLF001
    with tempfile.TemporaryDirectory() as tmp:
        trees = [(None, ROOT, None)]  # (label, tree, plugin: None = this tree's setting)
        if args.baseline or args.baseline_tree:
            if args.baseline_tree:
                btree = pathlib.Path(args.baseline_tree).resolve()
            else:
                btree = pathlib.Path(tmp) / "baseline"
                btree.mkdir()
                archive = subprocess.run(
                    ["git", "-C", str(ROOT), "archive", args.baseline], capture_output=True, check=True
                )
                subprocess.run(["tar", "-x", "-C", str(btree)], input=archive.stdout, check=True)
            from benchmarks.single_run_speedup import build_plugin

            trees.append(("baseline", btree, args.baseline_plugin or build_plugin(btree)))
        copy, duration = scenario_copy(pathlib.Path(args.scenario), args.runs, pathlib.Path(tmp))
        sim = args.runs * duration
        base = [*pin, sys.executable, "-m", "auv_env.cli", "sweep", str(copy), "--workers", "1"]
        base += sum((["--set", o] for o in overrides), [])
        sets = " ".join("--set " + o for o in overrides)
        name = pathlib.Path(args.scenario).name
        print(f"command  python -m auv_env.cli sweep <{args.runs}-run copy of {name}> --workers 1 {sets} "
              f"--out TMP; {sim:.0f} simulated s")  # fmt: skip
        lines = [(plug, size, ROOT) for plug in plugins for size in sizes]
        lines += [(bplug, size, btree) for label, btree, bplug in trees[1:] for size in sizes]
        if args.installed:
            lines += [("installed", size, None) for size in sizes]
        best: dict[tuple, tuple[float, float]] = {}
        fresh = itertools.count()  # a new output folder for every command (a used one would resume)
        for r in range(max(1, args.repeat)):
            for plug, size, tree in lines:
                env = dict(os.environ)
                if tree is None:  # the installed package: nothing of a tree on the path
                    env.pop("PYTHONPATH", None)
                else:
                    env["PYTHONPATH"] = str(tree)
                env.pop("AUV_PLUGIN_LIBRARY", None)
                if plug not in (None, "installed"):
                    env["AUV_PLUGIN_LIBRARY"] = str(pathlib.Path(plug).resolve())
                elif plug is None and "AUV_PLUGIN_LIBRARY" in os.environ:
                    env["AUV_PLUGIN_LIBRARY"] = os.environ["AUV_PLUGIN_LIBRARY"]
                out = pathlib.Path(tmp) / f"out-{r}-{next(fresh)}"
                cmd = [*base, "--out", str(out)] + ([] if size == "default" else ["--batch-size", size])
                wall, cpu_s = timed(cmd, env, cwd=tmp)
                key = (plug if tree == ROOT else "installed package" if tree is None else "baseline", size)
                old = best.get(key)
                best[key] = (wall, cpu_s) if old is None else (min(old[0], wall), min(old[1], cpu_s))
    pvs.append(pnb._run_child(pvs_cmd, pvs_env))  # noqa: SLF001
    pvs_sim = sum(p["sim_s"] for p in pvs)
    pvs_rtf = pvs_sim / sum(p["wall_s"] for p in pvs)
    pvs_cpu_rtf = pvs_sim / sum(p["cpu_s"] for p in pvs)
    first, last = (p["sim_s"] / p["wall_s"] for p in pvs)
    print(f"PVS remus100, step loop: {pvs_rtf:.1f}x real time (wall), {pvs_cpu_rtf:.1f}x (CPU), "
          f"first {first:.1f}x, last {last:.1f}x")  # fmt: skip
    print(f"{'plugin':>28} {'batch':>8} {'wall s':>8} {'CPU s':>8} {'RTF wall':>9} {'RTF CPU':>8} "
          f"{'/ PVS wall':>10} {'/ PVS CPU':>10}")  # fmt: skip
    for (plug, size), (wall, cpu_s) in best.items():
        name = (
            "as set"
            if plug is None
            else plug
            if plug in ("baseline", "installed package")
            else pathlib.Path(plug).name
        )
        ratio, cratio = sim / wall / pvs_rtf, sim / cpu_s / pvs_cpu_rtf
        print(f"{name[-28:]:>28} {size:>8} {wall:8.2f} {cpu_s:8.2f} {sim / wall:8.1f}x {sim / cpu_s:7.1f}x "
              f"{ratio:9.2f}x {cratio:9.2f}x   goal 5x: {'met' if ratio >= 5 else 'NOT met'}")  # fmt: skip
    for (plug, size), (wall, _) in best.items():
        if plug == "installed package" and (None, size) in best:
            ratio = best[(None, size)][0] / wall
            print(f"batch {size}: the installed package {ratio:.3f}x as fast as this tree (best walls)")
        if plug == "baseline" and (None, size) in best:
            ratio = wall / best[(None, size)][0]
            print(f"batch {size}: this tree {ratio:.3f}x as fast as the baseline (best walls)")
    print(f"load average after (1, 5, 15 min) {pnb._load()}")  # noqa: SLF001
    return 0


if __name__ == "__main__":
    sys.exit(main())
