"""Microseconds per physics step: bare rigid MuJoCo model against the full hydrodynamic model.

Not part of the test run. Usage::

    python benchmarks/step_cost.py [--steps N] [--period 0.01]
    python benchmarks/step_cost.py --steps 5000 --baseline 7decb0f    # before/after, one run
    taskset -c 0 python benchmarks/step_cost.py --engines 64,256 --timer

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

``--engines 64,256``: only the stepping engines, per run and 10 ms period on one thread at each
batch size: ``mujoco.rollout`` as ``MujocoBatch.advance`` calls it (the state vectors in and out)
against ``mujoco.batch.Batch`` (MuJoCo 4.0: ``rollout`` recording the full-physics state, and
``step`` with the commands written to its bound ``ctrl``), in alternating rounds, best kept, and
whether Batch's end states equal the rollout's bit for bit. ``--timer``: only the stepping
model's RK4 step with the ``mujoco`` bindings' ``mjcb_time`` profiler timer and with it unset in
this process (restored after).

``--baseline REV``: the same step and read timings for an older revision's plugin
(``git show REV:src/remus_hydro.c``, compiled here with the flags of this tree's, as this tree's
is for the comparison) with the stepping model and Python read that revision had (the visual
bodies folded and the sensors cut only), in child processes alternating with this tree's,
``--rounds`` each, best kept: the before/after ratio measured in one run.
"""

from __future__ import annotations

import argparse
import json
import math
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


def engines(sizes: list[int], periods: int, rounds: int) -> None:
    """Prints ``mujoco.rollout`` (what ``MujocoBatch.advance`` steps with) against ``mujoco.batch.Batch``.

    Per run and 10 ms period (one RK4 step of the stepping model, the command and userdata as the
    per-step control vector), one thread, each size's engines timed in alternating rounds of
    ``periods`` periods, best kept; then whether Batch's end states equal the rollout's bit for bit.
    """
    import mujoco.batch
    import mujoco.rollout

    from auv_env.plants import batched, stepping
    from auv_env.plants.mujoco6dof import Mujoco6DOF

    plant = Mujoco6DOF(scene=False, timestep=0.01)
    m = stepping.sensors_off(stepping.physics_model(plant))
    full, spec = batched._FULL, batched.CONTROL_SPEC  # noqa: SLF001
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    nstate, nctrl = mujoco.mj_stateSize(m, full), mujoco.mj_stateSize(m, spec)
    row = np.empty(nstate)
    mujoco.mj_getState(m, d, row, full)
    act = np.asarray(plant.physics.actuator_ids)
    print("\nstepping engines, one thread, us per run and 10 ms period (one RK4 step), best of rounds:")
    print(f"{'runs':>6}{'rollout':>10}{'Batch.rollout':>15}{'Batch.step':>12}{'Batch/rollout':>15}  same")
    for n in sizes:
        control = np.zeros((n, 1, nctrl))
        control[:, 0, act] = (0.05, 0.0, 9.0)
        ro, datas, models = mujoco.rollout.Rollout(nthread=0), [mujoco.MjData(m)], [m] * n
        state0 = np.ascontiguousarray(np.broadcast_to(row, (n, nstate)))
        out = np.empty((n, 1, nstate))
        b = mujoco.batch.Batch(m, n, nthread=1)
        b.reset(keyframe=0)
        bs = mujoco.batch.Batch(m, n, nthread=1)
        bs.reset(keyframe=0)
        b_ctrl = bs.bind("ctrl")
        best = {"rollout": math.inf, "batch": math.inf, "step": math.inf}
        for _ in range(rounds):
            t0 = time.perf_counter()
            for _ in range(periods):
                ro.rollout(
                    models, datas, state0, control, control_spec=spec, nstep=1, skip_checks=True, state=out
                )
                state0[:] = out[:, -1]
            best["rollout"] = min(best["rollout"], time.perf_counter() - t0)
            t0 = time.perf_counter()
            for _ in range(periods):
                got = b.rollout(1, control, control_spec=spec, record=(full,))
            best["batch"] = min(best["batch"], time.perf_counter() - t0)
            t0 = time.perf_counter()
            for _ in range(periods):
                b_ctrl[:, act] = control[:, 0, act]
                bs.step()
            best["step"] = min(best["step"], time.perf_counter() - t0)
        ro.close()
        same = np.array_equal(got[full][:, -1], out[:, -1])
        us = {k: v / periods / n * 1e6 for k, v in best.items()}
        print(
            f"{n:>6}{us['rollout']:>10.2f}{us['batch']:>15.2f}{us['step']:>12.2f}"
            f"{us['batch'] / us['rollout']:>16.2f}x  {'yes' if same else 'NO'}"
        )


def timer_cost(steps: int, rounds: int) -> None:
    """Prints the stepping model's RK4 step with and without the bindings' ``mjcb_time`` (restored after)."""
    import ctypes

    from auv_env.plants import stepping
    from auv_env.plants.mujoco6dof import Mujoco6DOF

    lib = ctypes.CDLL(str(next(pathlib.Path(mujoco.__file__).parent.glob("libmujoco.so.*"))))
    cb = ctypes.c_void_p.in_dll(lib, "mjcb_time")
    m = stepping.sensors_off(stepping.physics_model(Mujoco6DOF(scene=False, timestep=0.01)))
    saved, on, off = cb.value, math.inf, math.inf
    if not saved:
        print("\nmjcb_time is not set in this process: nothing to compare")
        return
    try:
        for _ in range(rounds):
            on = min(on, per_step_us(m, steps, 1))
            cb.value = None
            off = min(off, per_step_us(m, steps, 1))
            cb.value = saved
    finally:
        cb.value = saved
    print(f"\nstepping model, RK4: {on:.2f} us a step with the bindings' mjcb_time timer, {off:.2f} us "
          f"without: {on / off:.2f}x")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=20000, help="physics steps per timing (default 20000)")
    ap.add_argument("--period", type=float, default=0.01, help="control period [s] of the ceiling (0.01)")
    ap.add_argument("--baseline", metavar="REV", help="also time REV's plugin, stepping model and read")
    ap.add_argument("--rounds", type=int, default=3, help="alternating child processes each (--baseline)")
    ap.add_argument(
        "--engines", metavar="SIZES", help="only rollout against mujoco.batch.Batch at these sizes"
    )
    ap.add_argument("--timer", action="store_true", help="only the step with and without mjcb_time")
    ap.add_argument("--child", choices=("before", "after"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.engines or args.timer:
        if args.engines:
            engines([int(x) for x in args.engines.split(",")], max(10, args.steps // 200), args.rounds * 3)
        if args.timer:
            timer_cost(args.steps // 4, args.rounds * 3)
        return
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
