"""The batch engine against pure-numpy simulators: Fossen's Python Vehicle Simulator and our model in numpy.

Usage::

    taskset -c 0 python benchmarks/pure_numpy_baseline.py --pvs /path/to/PythonVehicleSimulator
    taskset -c 0 python benchmarks/pure_numpy_baseline.py              # an installed python_vehicle_simulator
    taskset -c 0 python benchmarks/pure_numpy_baseline.py --no-pvs --set duration=10 --batch-size 16

One invocation, every figure from a fresh child process pinned to the first core this process may
use (run it under ``taskset -c 0``), one after the other. Reported per line: simulated seconds of
all its runs, wall time, the aggregate real-time factor (simulated seconds of all runs per wall
second) and the same per CPU second of the child (less sensitive to other load); then the ratios
of the batch engine and of the one-at-a-time engine to each pure-numpy baseline, and the load
average (1, 5, 15 min) before and after.

The lines:

* ``PVS remus100, step loop``: the Python Vehicle Simulator (github.com/cybergalactic/
  PythonVehicleSimulator, Fossen's pure-numpy marine-craft simulator), run as an external program,
  not part of this project: its ``remus100`` class flying its own ``depthHeadingAutopilot`` (PID
  depth with a pitch inner loop, integral sliding-mode heading with a 3rd-order reference model)
  with the arguments and the 20 ms sample time of its ``main.py`` (z_d 30 m, psi_d 50 deg,
  1525 rpm, a 0.5 m/s current from 170 deg), ``--pvs-duration`` seconds (default 200 s, its
  ``main.py``'s N = 10,000 samples). Each sample is one call of the autopilot, one of
  ``remus100.dynamics`` (one evaluation of its 6-DOF model, then forward Euler for the velocities
  and the actuator states) and one of ``gnc.attitudeEuler`` (forward Euler for position and
  attitude, with the new velocities): 50 model evaluations per simulated second, nothing logged.
  Measured first and again last (``..., again``); the ratios take the two together (their
  simulated seconds over their wall or CPU seconds), since the load drifts over an invocation.
* ``PVS remus100, simulate()``: the same through its own main loop ``lib.simulate`` (no plotting,
  no animation), which also logs every sample with ``np.vstack`` onto a growing table (a cost
  that grows with the run's length: quadratic in N).
* ``numpy closed loop, our model``: this project's 6-DOF model (Prestero's REMUS 100, the
  independent reference ODE of the tests, ``tests/reference/prestero_ode.py``, written for
  clarity, not speed) flown in a pure-numpy loop by the scenario's own controllers (the scalar
  ``controllers`` composite, one call per control period), references, disturbance and actuator
  limits, RK4 at the scenario's physics step: 4 model evaluations per step (400 per simulated
  second at 10 ms); ``--numpy-runs`` runs of the sweep. Its depth is compared with the one-run
  engine's for the first run (printed: the largest difference) to show it is the same closed loop.
* ``one at a time`` and ``batch B``: ``benchmarks/batch_throughput.py``'s measurement (``child``):
  ``auv_env.runs.engine.simulate_one`` in a loop (the pool engine's per-run path, files not written;
  ``--runs`` runs) and ``auv_env.runs.engine.simulate_batch`` in batches of B (``--batch-size``; B
  draws of the sweep), with the share of the batch loop in MuJoCo.

Defaults: ``monte_carlo_disturbance`` at the 10 ms physics step (``--set plant.timestep=0.01``
is added unless ``--set plant.timestep=...`` is given) and 40 s runs (``--set duration=40``
likewise), batch 256, 16 runs one at a time, 1 run of the numpy loop. Without ``--pvs`` and
without an installed ``python_vehicle_simulator`` (or with ``--no-pvs``) the PVS lines are skipped
with a message and the rest runs.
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
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks._cli import scenario_parser  # noqa: E402

PACKAGE = "python_vehicle_simulator"
LOOP = "PVS remus100, step loop"

# The PVS measurement, run as its own program (`python -c`) with PVS on its path: it calls PVS's
# public API (the vehicle class, its autopilot and dynamics, gnc.attitudeEuler, lib.simulate).
_PVS_DRIVER = """
import json, sys, time
import numpy as np
from python_vehicle_simulator.vehicles import remus100
from python_vehicle_simulator.lib.mainLoop import simulate
from python_vehicle_simulator.lib.gnc import attitudeEuler
mode, n, dt = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
vehicle = remus100("depthHeadingAutopilot", 30, 50, 1525, 0.5, 170)  # main.py's vehicle 9
t0, c0 = time.perf_counter(), time.process_time()
if mode == "simulate":
    _, data = simulate(n, dt, vehicle)
    eta = data[-1, :6]
else:
    eta, nu, u_actual = np.zeros(6), vehicle.nu, vehicle.u_actual
    for i in range(n + 1):  # as simulate(): samples 0..n
        u_control = vehicle.depthHeadingAutopilot(eta, nu, dt)
        nu, u_actual = vehicle.dynamics(eta, nu, u_actual, u_control, dt)
        eta = attitudeEuler(eta, nu, dt)
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
print(json.dumps({"wall_s": wall, "cpu_s": cpu, "sim_s": n * dt, "runs": 1, "depth": float(eta[2]),
                  "psi_deg": float(np.degrees(eta[5]))}))
"""


def pvs_path(arg: str | None) -> str | None:
    """The folder to put on ``sys.path`` for PVS, from ``--pvs``; None: use the installed package.

    Args:
        arg: ``--pvs``: a checkout of PythonVehicleSimulator (its ``src/`` holds the package), its
            ``src`` folder, or the package folder itself; None: not given.

    Returns:
        The folder holding ``python_vehicle_simulator/``, or None for ``arg`` None.

    Raises:
        SystemExit: ``arg`` names no folder with the package in one of those places.
    """
    if arg is None:
        return None
    d = pathlib.Path(arg).expanduser().resolve()
    for cand in (d / "src", d, *([d.parent] if d.name == PACKAGE else [])):
        if (cand / PACKAGE / "vehicles" / "remus100.py").is_file():
            return str(cand)
    raise SystemExit(
        f"--pvs {arg}: no {PACKAGE}/vehicles/remus100.py in it, in its src/, or as the folder itself"
    )


def pvs_installed() -> bool:
    """Whether ``python_vehicle_simulator`` is importable without ``--pvs``."""
    import importlib.util

    return importlib.util.find_spec(PACKAGE) is not None


def numpy_loop(spec, dt: float) -> tuple[dict, "object"]:  # noqa: ANN001
    """One run of the scenario spec in pure numpy: the reference ODE, RK4 at ``dt``, the scalar controllers.

    Returns:
        ({"sim_s": ...}, depth (n,) [m] at each control period's start, as the runner logs ``z``).
    """
    import numpy as np

    sys.path.insert(0, str(ROOT / "tests"))
    from reference import prestero_ode as ref

    from auv_env.core.contracts import Measurement, Reference
    from auv_env.core.vehicle import vehicle_of
    from auv_env.loop.tabulate import tabulate_disturbance
    from auv_env.plants.base import steps_for, whole_steps
    from auv_env.scenario import build
    from auv_env.sim import references as ref_lib

    s = spec.settings
    vehicle = vehicle_of(s)
    params = ref.params_from_vehicle(vehicle.params)
    fin_lim = float(vehicle.fin_limit)
    t_lo, t_hi = (float(v) for v in vehicle.thrust_limits)
    controller = build.make_controller(s)
    initial = build.make_initial(s)
    refs = s["reference"]
    depth_ref = build.make_signal(refs["depth"]) or ref_lib.Constant(float(initial.position_ned[2]))
    heading_ref = build.make_signal(refs["heading"]) or ref_lib.Constant(float(initial.euler[2]))
    speed_ref = build.make_signal(refs["speed"]) or ref_lib.Constant(float(initial.nu[0]))
    period = float(controller.sample_time)
    steps = steps_for(period, dt)
    n = whole_steps(float(s["duration"]), period)
    _, dist = tabulate_disturbance(
        build.make_disturbance(s), np.random.default_rng(int(s["seed"])), n, period, dt, steps
    )
    minv = np.linalg.inv(ref.mass_matrix(params))

    def f(x, controls):  # noqa: ANN001, ANN202
        phi, theta, psi = x[3:6]
        out = np.empty(12)
        out[0:3] = ref.rotation(phi, theta, psi) @ x[6:9]
        out[3:6] = ref.euler_rate_matrix(phi, theta) @ x[9:12]
        out[6:12] = minv @ ref.force_parts(x, params, controls)["total"]
        return out

    x = np.array([*initial.position_ned, *initial.euler, *initial.nu], dtype=float)
    controller.reset()
    depth = np.empty(n)
    for k in range(n):
        t = k * period
        depth[k] = x[2]
        depth_rate = float((ref.rotation(*x[3:6]) @ x[6:9])[2])
        meas = Measurement(t, float(x[2]), depth_rate, *(float(v) for v in x[3:12]))
        r = Reference.from_samples(depth_ref.at(t), heading_ref.at(t), speed_ref.at(t))
        cmd = controller.step(meas, r)
        controls = {
            "delta_s": min(max(cmd.delta_s, -fin_lim), fin_lim),
            "delta_r": min(max(cmd.delta_r, -fin_lim), fin_lim),
            "thrust": min(max(cmd.thrust, t_lo), t_hi),
        }
        for j in range(steps):
            controls["d_out"], controls["current_ned"] = dist[k, j, 0], dist[k, j, 1:]
            k1 = f(x, controls)
            k2 = f(x + 0.5 * dt * k1, controls)
            k3 = f(x + 0.5 * dt * k2, controls)
            k4 = f(x + dt * k3, controls)
            x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        if not np.all(np.isfinite(x)):
            raise SystemExit(f"numpy loop: {spec.run_id} went non-finite at t = {t:g} s")
    return {"sim_s": n * period}, depth


def child(args: argparse.Namespace) -> dict:
    """One measurement in this (pinned) process: ``numpy`` or batch_throughput's ``one`` / ``batch:B``."""
    from benchmarks import batch_throughput as bt

    if args.child != "numpy":
        return bt.child(args.scenario, args.overrides, args.runs, args.child, "all")
    import numpy as np

    from auv_env.runs import engine

    specs = bt.specs_for(args.scenario, args.overrides, args.runs)
    dt = float(specs[0].settings["plant"]["timestep"])
    t0, c0 = time.perf_counter(), time.process_time()
    sim, depth0 = 0.0, None
    for spec in specs:
        res, depth = numpy_loop(spec, dt)
        sim += res["sim_s"]
        depth0 = depth if depth0 is None else depth0
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    summary, cols = engine.simulate_one(specs[0])  # the same run on the one-run engine, untimed
    diff = float(np.max(np.abs(cols["z"][: len(depth0)] - depth0))) if summary["status"] == "ok" else None
    return {"runs": len(specs), "wall_s": wall, "cpu_s": cpu, "sim_s": sim, "depth_diff_m": diff,
            "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}  # fmt: skip


def _run_child(cmd: list[str], env: dict | None = None) -> dict:
    p = subprocess.run(cmd, stdout=subprocess.PIPE, text=True, env=env)
    if p.returncode:
        raise SystemExit(f"child failed ({p.returncode}): {' '.join(cmd[:4])} ...")
    return json.loads(p.stdout.strip().splitlines()[-1])


def _pinned(cpu: int) -> list[str]:
    return ["taskset", "-c", str(cpu)] if _has_taskset() else []


def _has_taskset() -> bool:
    import shutil

    return shutil.which("taskset") is not None


def _load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def main(argv: list[str] | None = None) -> int:
    """Runs the benchmark and prints its figures."""
    ap = scenario_parser(__doc__, str(ROOT / "scenarios" / "monte_carlo_disturbance.toml"), "sweep scenario")
    ap.add_argument("--pvs", default=None, metavar="DIR", help="a PythonVehicleSimulator checkout")
    ap.add_argument("--no-pvs", action="store_true", help="skip the PVS lines")
    ap.add_argument(
        "--pvs-duration", type=float, default=200.0, help="PVS run length [s] (default: %(default)s)"
    )
    ap.add_argument(
        "--pvs-dt", type=float, default=0.02, help="PVS sample time [s] (default: %(default)s, its main.py's)"
    )
    ap.add_argument("--no-pvs-simulate", action="store_true", help="skip the PVS simulate() line")
    ap.add_argument("--runs", type=int, default=16, help="runs one at a time (default: %(default)s)")
    ap.add_argument("--batch-size", type=int, default=256, help="batch size B; B runs (default: %(default)s)")
    ap.add_argument(
        "--numpy-runs", type=int, default=1, help="runs of the numpy loop; 0 skips it (default: %(default)s)"
    )
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if not any(o.startswith("plant.timestep=") for o in args.overrides):
        args.overrides.append("plant.timestep=0.01")
    if not any(o.startswith("duration=") for o in args.overrides):
        args.overrides.append("duration=40")
    dt = float([o for o in args.overrides if o.startswith("plant.timestep=")][-1].split("=", 1)[1])
    cpu = sorted(os.sched_getaffinity(0))[0]
    if args.child is not None:
        os.sched_setaffinity(0, {cpu})
        print(json.dumps(child(args)))
        return 0

    print(f"scenario {args.scenario} {' '.join('--set ' + o for o in args.overrides)}")
    print(f"machine  {platform.machine()}, core {cpu} of {len(os.sched_getaffinity(0))} available, "
          f"Python {platform.python_version()}, load average (1, 5, 15 min) {_load()}")  # fmt: skip
    lines: list[tuple[str, list[str], dict | None]] = []
    if args.no_pvs:
        print("PVS: skipped (--no-pvs)")
    else:
        where = pvs_path(args.pvs)
        if where is None and not pvs_installed():
            print(f"PVS: skipped: no --pvs DIR given and no installed {PACKAGE} (see the module docstring)")
        else:
            env = dict(os.environ, MPLBACKEND="Agg")
            if where is not None:
                env["PYTHONPATH"] = os.pathsep.join([where, *filter(None, [env.get("PYTHONPATH")])])
            n = round(args.pvs_duration / args.pvs_dt)
            pv = [sys.executable, "-c", _PVS_DRIVER]
            print(f"PVS: {PACKAGE} from {where or 'the installed package'}, {n} samples of {args.pvs_dt:g} s")
            lines.append((LOOP, [*pv, "loop", str(n), str(args.pvs_dt)], env))
            if not args.no_pvs_simulate:
                lines.append(("PVS remus100, simulate()", [*pv, "simulate", str(n), str(args.pvs_dt)], env))
    me = [
        sys.executable,
        __file__,
        "--scenario",
        args.scenario,
        *sum((["--set", o] for o in args.overrides), []),
    ]
    one_label = "one at a time (pool engine)"
    if args.numpy_runs > 0:
        lines.append(
            ("numpy closed loop, our model", [*me, "--runs", str(args.numpy_runs), "--child", "numpy"], None)
        )
    lines.append((one_label, [*me, "--runs", str(args.runs), "--child", "one"], None))
    b = args.batch_size
    batch_label = f"batch engine, batch {b}"
    lines.append((batch_label, [*me, "--runs", str(b), "--child", f"batch:{b}"], None))
    if lines[0][0] == LOOP:  # PVS again at the end: the load drifts over the invocation
        lines.append((LOOP + ", again", *lines[0][1:]))

    print(f"{'':34}{'runs':>5}{'sim s':>9}{'wall s':>9}{'agg. RTF':>10}{'CPU RTF':>9}  notes")
    rtf: dict[str, float] = {}
    cpu_rtf: dict[str, float] = {}
    pvs_runs: list[dict] = []
    share = None
    for label, cmd, env in lines:
        r = _run_child(_pinned(cpu) + cmd, env)
        rtf[label], cpu_rtf[label] = r["sim_s"] / r["wall_s"], r["sim_s"] / r["cpu_s"]
        if label.startswith(LOOP):  # the ratios take both PVS step-loop lines together
            pvs_runs.append(r)
            sim = sum(v["sim_s"] for v in pvs_runs)
            rtf[LOOP] = sim / sum(v["wall_s"] for v in pvs_runs)
            cpu_rtf[LOOP] = sim / sum(v["cpu_s"] for v in pvs_runs)
        note = ""
        if label.startswith("PVS"):
            note = f"end depth {r['depth']:.2f} m, heading {r['psi_deg']:.1f} deg"
        elif "depth_diff_m" in r:
            d = r["depth_diff_m"]
            note = "one-run engine differs" if d is None else f"depth within {d:.1e} m of the engine's run"
        elif r.get("mujoco_share") is not None:
            note = f"MuJoCo {100 * r['mujoco_share']:.0f} % of the loop"
            share = r["mujoco_share"]
        if r.get("failed"):
            note += f" ({r['failed']} failed)"
        print(f"{label:34}{r['runs']:5d}{r['sim_s']:9.0f}{r['wall_s']:9.2f}{rtf[label]:9.1f}x"
              f"{r['sim_s'] / r['cpu_s']:8.1f}x  {note}", flush=True)  # fmt: skip

    for name, table in (("wall clock", rtf), ("per CPU second of the child", cpu_rtf)):
        batch, one = table[batch_label], table[one_label]
        print(f"ratios of the aggregate real-time factors, {name}:")
        print(f"  {'batch engine / one at a time':46}{batch / one:7.2f}x")
        for label in (LOOP, "PVS remus100, simulate()", "numpy closed loop, our model"):
            if label in table:
                x, shown = table[label], label + (" (both)" if label == LOOP else "")
                print(
                    f"  {'batch engine / ' + shown:46}{batch / x:7.2f}x   one at a time / it {one / x:6.2f}x"
                )
        for label in (LOOP, "PVS remus100, simulate()"):
            if label in table:
                met = "met" if batch >= 5 * table[label] else "NOT met"
                shown = label + (" (both)" if label == LOOP else "")
                print(f"  goal, batch engine >= 5x {shown} on one core: {met}")
    if LOOP in rtf and "PVS remus100, simulate()" in rtf:
        x = cpu_rtf[LOOP] / cpu_rtf["PVS remus100, simulate()"]
        print(f"PVS simulate() takes {x:.2f}x the CPU time of its step loop (its per-sample np.vstack log)")
    if LOOP in rtf and share:
        print(
            f"bound: were the batch loop MuJoCo alone ({100 * share:.0f} % now), the batch engine would run "
            f"{rtf[batch_label] / share / rtf[LOOP]:.2f}x PVS's step loop (wall clock)"
        )
    if LOOP in rtf:
        ours = 4.0 / dt  # RK4: four model evaluations a step
        pvs = 1.0 / args.pvs_dt  # one evaluation of remus100.dynamics a sample
        label = LOOP
        print(
            f"model evaluations per simulated second: PVS {pvs:g} (forward Euler, {args.pvs_dt * 1e3:g} ms), "
            f"ours {ours:g} (RK4, {dt * 1e3:g} ms); per evaluation the batch engine runs "
            f"{ours / pvs * rtf[batch_label] / rtf[label]:.1f}x as fast as {label} (wall clock)"
        )
    print(f"load average after (1, 5, 15 min) {_load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
