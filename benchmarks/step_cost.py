"""Microseconds per physics step: bare rigid MuJoCo model against the full hydrodynamic model.

Not part of the test run. Usage::

    python benchmarks/step_cost.py [--steps N] [--period 0.01]
    python benchmarks/step_cost.py --steps 5000 --baseline 7decb0f    # before/after, one run

"bare" is the same vehicle MJCF with the plugin removed (rigid body, no forces): MuJoCo's own
step cost. "full" is the shipped model with every term of Prestero's model applied by the plugin.
"batch" is what the batch engine steps (``auv_env.plants.stepping.physics_model``, MuJoCo's
sensors off while stepping: the same numbers). All are measured in the same process, each timing
repeated and the best kept, and the ratios are reported.

Then what each cut of ``physics_model`` saves (``stepping.CUTS``, added one at a time to the plant's
model with its sensors off: the visual bodies folded, the sensors but the plugin's, the site
transmission, the unused sites and geoms, the idle stages), and the end-of-period state read
(``mj_setState`` + ``mj_forward`` and the views copied) as ``MujocoBatch.advance`` does it: in C
(the plugin library's ``auv_forward_rows``) and as the Python loop it replaces.

Then the batch engine's MuJoCo ceiling: per run and control period (``--period``), the steps of
the stepping model plus the end-of-period state read, at 5 and 10 ms RK4: the aggregate real-time
factor one core would reach if the batch engine spent nothing but MuJoCo's time (the figure
``benchmarks/batch_throughput.py`` is compared with).

``--baseline REV``: the same step and read timings for an older revision's plugin
(``git show REV:src/remus_hydro.c``, compiled here with the flags of this tree's, as this tree's
is for the comparison) with the stepping model and Python read that revision had (the visual
bodies folded and the sensors cut only), in child processes alternating with this tree's,
``--rounds`` each, best kept: the before/after ratio measured in one run.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import re
import subprocess
import sys
import tempfile
import time

import mujoco
import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import auv_env  # noqa: E402, F401
from auv_env.sim import model as model_lib  # noqa: E402

#: the cuts of the batch's stepping model before this round's (7decb0f's physics_model)
OLD_CUTS = ("fold", "sensors")


def bare_model(integrator: str) -> mujoco.MjModel:
    root = model_lib.compose(scene=False, integrator=integrator)
    xml = root.to_xml_string()
    xml = re.sub(r"<extension>.*?</extension>", "", xml, flags=re.S)
    xml = re.sub(r"<plugin [^>]*/>", "", xml)
    return mujoco.MjModel.from_xml_string(xml, assets=root.get_assets())


def per_step_us(m: mujoco.MjModel, steps: int, repeats: int = 5) -> float:
    d = mujoco.MjData(m)
    best = float("inf")
    for _ in range(repeats):
        mujoco.mj_resetDataKeyframe(m, d, 0)
        t0 = time.perf_counter()
        mujoco.mj_step(m, d, steps)
        best = min(best, (time.perf_counter() - t0) / steps * 1e6)
    return best


def per_read_us(m: mujoco.MjModel, vehicle, reads: int, in_c: bool, repeats: int = 5) -> float:  # noqa: ANN001
    """Microseconds per end-of-period state read, as ``MujocoBatch.advance`` does it (C or Python loop)."""
    from auv_env.plants.batched import _FORWARD, _forward_rows, _offset
    from auv_env.sim.physics import state_read_views

    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    vec = np.empty(mujoco.mj_stateSize(m, _FORWARD))
    mujoco.mj_getState(m, d, vec, _FORWARD)
    vecs = np.ascontiguousarray(np.broadcast_to(vec, (reads, len(vec))))
    v_acc, v_mat, v_sens = state_read_views(m, d, vehicle)
    acc, mat, sens = np.empty((reads, 6)), np.empty((reads, 9)), np.empty((reads, len(v_sens)))
    fn = _forward_rows() if in_c else None
    if in_c and fn is None:
        return float("nan")
    at = (_offset(v_acc, d.qacc, 1), _offset(v_mat, d.xmat, 9), _offset(v_sens, d.sensordata, 1))
    set_state, forward = mujoco.mj_setState, mujoco.mj_forward
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        if fn is not None:
            ptrs = (acc.ctypes.data, mat.ctypes.data, sens.ctypes.data)
            fn(m._address, d._address, reads, vecs.ctypes.data, _FORWARD, len(vec), *at, len(v_sens), *ptrs)
        else:
            for r in range(reads):
                set_state(m, d, vecs[r], _FORWARD)
                forward(m, d)
                acc[r] = v_acc
                mat[r] = v_mat
                sens[r] = v_sens
        best = min(best, (time.perf_counter() - t0) / reads * 1e6)
    return best


def measure(steps: int, cuts: tuple[str, ...], in_c: bool) -> dict[str, float]:
    """Step and read costs [us] with the loaded plugin: full model, stepping model (``cuts``), read."""
    from auv_env.plants import stepping
    from auv_env.plants.mujoco6dof import Mujoco6DOF

    out: dict[str, float] = {}
    for dt in (0.005, 0.01):
        plant = Mujoco6DOF(scene=False, timestep=dt)
        fwd = stepping.physics_model_with(plant, cuts)
        out[f"full_{dt}"] = per_step_us(plant.model, steps)
        out[f"step_{dt}"] = per_step_us(stepping.sensors_off(fwd), steps)
        out[f"read_{dt}"] = per_read_us(fwd, plant.vehicle, max(1000, steps // 4), in_c)
    return out


def ceiling_rtf(step_us: float, read_us: float, dt: float, period: float) -> float:
    return period * 1e6 / (round(period / dt) * step_us + read_us)


def ceiling(steps: int, period: float) -> None:
    """Prints the batch engine's MuJoCo-only ceiling at 5 and 10 ms RK4 for a control ``period`` [s]."""
    from auv_env.plants import batched, stepping
    from auv_env.plants.mujoco6dof import Mujoco6DOF

    print(f"\nbatch engine, MuJoCo only, per run and {period * 1000:g} ms control period (RK4):")
    print(f"{'timestep':<10}{'steps':>6}{'step us':>9}{'read us':>9}{'per period us':>15}{'ceiling RTF':>13}")
    for dt in (0.005, 0.01):
        plant = Mujoco6DOF(scene=False, timestep=dt)
        fwd = stepping.physics_model(plant)
        step = stepping.sensors_off(fwd)  # what the rollout steps
        k = round(period / dt)
        s = per_step_us(step, steps)
        r = per_read_us(fwd, plant.vehicle, max(1000, steps // 4), in_c=batched._forward_rows() is not None)
        total = k * s + r
        print(f"{dt * 1000:<7g} ms{k:>6}{s:>9.2f}{r:>9.2f}{total:>15.2f}{period * 1e6 / total:>12.0f}x")


def breakdown(steps: int) -> None:
    """Prints the RK4 step of the stepping model as each cut is added, and the read in C and Python."""
    from auv_env.plants import stepping
    from auv_env.plants.mujoco6dof import Mujoco6DOF

    plant = Mujoco6DOF(scene=False)
    print("\nstepping model, RK4, each cut added in turn (MuJoCo's sensors off while stepping):")
    print(f"{'model':<34}{'us/step':>9}{'vs plant':>10}")
    plant_us = per_step_us(stepping.sensors_off(plant.model), steps)
    print(f"{'plant model, sensors off':<34}{plant_us:>9.2f}{1:>10.2f}")
    for n in range(1, len(stepping.CUTS) + 1):
        cuts = stepping.CUTS[:n]
        m = stepping.sensors_off(stepping.physics_model_with(plant, cuts))
        us = per_step_us(m, steps)
        print(f"{'+ ' + cuts[-1]:<34}{us:>9.2f}{us / plant_us:>10.2f}")
    fwd = stepping.physics_model(plant)
    reads = max(1000, steps // 4)
    py = per_read_us(fwd, plant.vehicle, reads, in_c=False)
    c = per_read_us(fwd, plant.vehicle, reads, in_c=True)
    print(f"\nend-of-period state read per run: Python loop {py:.2f} us, C loop {c:.2f} us ({py / c:.2f}x)")


def _build(source: str, out: pathlib.Path) -> str:
    """Compiles a plugin source text to ``out`` with this tree's flags (CMakeLists.txt); its path."""
    mj = pathlib.Path(mujoco.__file__).parent
    src = out.with_suffix(".c")
    src.write_text(source)
    lib = next(mj.glob("libmujoco.so.*"))
    cmd = ["gcc", "-O2", "-DNDEBUG", "-fPIC", "-shared", f"-I{mj / 'include'}", str(src), "-o", str(out)]
    cmd += [str(lib), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True)
    return str(out)


def compare(rev: str, steps: int, rounds: int, period: float) -> None:
    """Prints this tree's step and read costs against revision ``rev``'s (see the module docstring)."""
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="step_cost_"))
    old_src = subprocess.run(
        ["git", "show", f"{rev}:src/remus_hydro.c"], cwd=ROOT, check=True, capture_output=True, text=True
    ).stdout
    libs = {
        "before": _build(old_src, tmp / "before.so"),
        "after": _build((ROOT / "src" / "remus_hydro.c").read_text(), tmp / "after.so"),
    }
    best: dict[str, dict[str, float]] = {"before": {}, "after": {}}
    for _ in range(rounds):
        for which, lib in libs.items():
            env = dict(os.environ, AUV_PLUGIN_LIBRARY=lib)
            cmd = [sys.executable, __file__, "--child", which, "--steps", str(steps)]
            res = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=ROOT)
            if res.returncode:
                raise SystemExit(f"the {which} child failed:\n{res.stderr.strip()}")
            for k, v in json.loads(res.stdout.strip().splitlines()[-1]).items():
                best[which][k] = min(best[which].get(k, float("inf")), v)
    b, a = best["before"], best["after"]
    print(f"\nbefore ({rev}: its plugin, stepping model and Python read) against after (this tree), RK4,")
    print(f"best of {rounds} alternating child processes, us (ratio before / after):")
    heads = ("full model step", "stepping model step", "state read", "ceiling RTF")
    print(f"{'timestep':<10}" + "".join(f"{h:>24}" for h in heads))
    for dt in (0.005, 0.01):
        cells = []
        for key in ("full", "step", "read"):
            x, y = b[f"{key}_{dt}"], a[f"{key}_{dt}"]
            cells.append(f"{x:.1f} -> {y:.1f} ({x / y:.2f}x)")
        cb = ceiling_rtf(b[f"step_{dt}"], b[f"read_{dt}"], dt, period)
        ca = ceiling_rtf(a[f"step_{dt}"], a[f"read_{dt}"], dt, period)
        cells.append(f"{cb:.0f}x -> {ca:.0f}x ({ca / cb:.2f}x)")
        print(f"{dt * 1000:<7g} ms" + "".join(f"{c:>24}" for c in cells))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=20000, help="physics steps per timing (default 20000)")
    ap.add_argument("--period", type=float, default=0.01, help="control period [s] of the ceiling (0.01)")
    ap.add_argument("--baseline", metavar="REV", help="also time REV's plugin, stepping model and read")
    ap.add_argument("--rounds", type=int, default=3, help="alternating child processes each (--baseline)")
    ap.add_argument("--child", choices=("before", "after"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        from auv_env.plants.batched import CUTS

        before = args.child == "before"
        print(json.dumps(measure(args.steps, OLD_CUTS if before else CUTS, in_c=not before)))
        return
    from auv_env.plants.mujoco6dof import Mujoco6DOF
    from auv_env.plants.stepping import physics_model, sensors_off

    print(
        f"{'integrator':<14}{'bare us/step':>14}{'full us/step':>14}{'full/bare':>11}"
        f"{'batch us/step':>15}{'batch/full':>12}"
    )
    for integrator in ("RK4", "Euler"):
        bare = bare_model(integrator)
        full = model_lib.build_model(scene=False, integrator=integrator)
        batch = sensors_off(physics_model(Mujoco6DOF(scene=False, integrator=integrator)))
        b = per_step_us(bare, args.steps)
        f = per_step_us(full, args.steps)
        s = per_step_us(batch, args.steps)
        print(f"{integrator:<14}{b:>14.2f}{f:>14.2f}{f / b:>11.2f}{s:>15.2f}{s / f:>12.2f}")
    breakdown(args.steps)
    ceiling(args.steps, args.period)
    if args.baseline:
        compare(args.baseline, args.steps, args.rounds, args.period)


if __name__ == "__main__":
    main()
