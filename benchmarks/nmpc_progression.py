"""nmpc_depth on paper_case1_6dof_limited: RMS depth error (t >= 10 s) of one setting, and its speed.

    python3 benchmarks/nmpc_progression.py [--duration S] [--oracle exact|post|current]
        [--series F.npz] [KEY=VALUE ...]
    python3 benchmarks/nmpc_progression.py --plot OUT.png F.npz=LABEL ...

KEY=VALUE are ``nmpc_depth`` settings (``controller.depth.KEY``), e.g. ``disturbance_model=harmonic
horizon=60 fine_steps=10 move_block=5 reference_model=harmonic``. Prints one JSON line: the RMS and
max depth error over t >= 10 s, the RMS over 10-50 s, the wall and CPU time and the real-time
factors (wall: noisy on a shared machine, pin it with ``taskset -c 0`` and compare runs made
together; CPU: the process's own time, less noisy).

``--oracle`` is a diagnostic, not a controller: it replaces the observer's forecast with the true
D_out (``exact``: over the horizon, clairvoyant, including when D_out starts and stops; ``post``:
exact over the horizon, but only once D_out has started, zero before; ``current``: its present
value, held over the horizon: a perfect observer that does not forecast), to measure how much of the
gap to the bound a better disturbance estimate or forecast could close. Those runs are not causal.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # this tree's package, not an installed copy

from auv_env.core import paths  # noqa: E402
from auv_env.scenario import build  # noqa: E402
from auv_env.scenario.load import load_scenario  # noqa: E402
from auv_env.sim.disturbances import paper_disturbance  # noqa: E402
from controllers import nmpc_depth  # noqa: E402


def _oracle(kind: str) -> None:
    src = paper_disturbance()

    def forecast(self, t, tau):  # noqa: ANN001, ANN202 (replaces NmpcDepth._forecast)
        if kind == "post" and t < src.t_start:
            return np.zeros(len(tau))
        if kind == "current":
            return np.full(len(tau), src.at(float(t)).d_out)
        return np.array([src.at(float(t + x)).d_out for x in tau])

    nmpc_depth.NmpcDepth._forecast = forecast


def plot(out: str, items: list[str]) -> None:
    """The depth error of saved runs (``F.npz=LABEL``) over time, the last one in black."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10, 4.2), constrained_layout=True)
    for i, item in enumerate(items):
        path, _, label = item.partition("=")
        d = np.load(path)
        last = i == len(items) - 1
        ax.plot(d["t"], d["e"], label=label, color="k" if last else None, lw=1.4 if last else 1.0)
    ax.axvspan(20, 40, color="0.9", zorder=0, label="D_out acts")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("depth error z - z_d [m]")
    ax.set_title(
        "nmpc_depth on paper_case1_6dof_limited (RMS over t >= 10 s; bound 0.203 m, fin-only 0.274 m)"
    )
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    ax.set_xlim(0, float(d["t"][-1]))
    fig.savefig(out, dpi=110)


def main() -> None:
    """Runs one setting and prints its numbers."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=100.0)
    ap.add_argument("--oracle", choices=("exact", "post", "current"), default=None)
    ap.add_argument("--series", default=None, help="save t and the depth error here (.npz)")
    ap.add_argument("--plot", default=None, metavar="OUT.png", help="plot saved series (F.npz=LABEL ...)")
    ap.add_argument("settings", nargs="*", metavar="KEY=VALUE")
    args = ap.parse_args()
    if args.plot:
        plot(args.plot, args.settings)
        return
    if args.oracle:
        _oracle(args.oracle)
    over = [
        "controller.depth.name=constant",
        "controller.depth.name=nmpc_depth",
        "controller.depth.sample_time=0.2",
        f"duration={args.duration}",
        *(f"controller.depth.{s}" for s in args.settings),
    ]
    sc = load_scenario(paths.scenarios_dir() / "paper_case1_6dof_limited.toml", over)
    t0, c0 = time.perf_counter(), time.process_time()
    r = build.run(sc.settings)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    t = np.asarray(r.columns["t"])
    e = np.asarray(r.columns["z"]) - np.asarray(r.columns["z_ref"])
    w, w2 = t >= 10.0, (t >= 10.0) & (t < 50.0)
    if not w.any():
        raise SystemExit(f"--duration {args.duration} s: the metrics window starts at 10 s")
    if args.series:
        np.savez(args.series, t=t, e=e)
    print(
        json.dumps(
            {
                "settings": args.settings,
                "oracle": args.oracle,
                "status": r.status,
                "rms_depth_error": float(np.sqrt(np.mean(e[w] ** 2))),
                "max_depth_error": float(np.max(np.abs(e[w]))),
                "rms_10_50": float(np.sqrt(np.mean(e[w2] ** 2))),
                "wall_s": wall,
                "cpu_s": cpu,
                "real_time_factor": args.duration / wall,
                "real_time_factor_cpu": args.duration / cpu,
            }
        )
    )


if __name__ == "__main__":
    main()
