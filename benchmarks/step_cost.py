"""Microseconds per physics step: bare rigid MuJoCo model against the full hydrodynamic model.

Not part of the test run. Usage: python benchmarks/step_cost.py [--steps N] [--period 0.01]

"bare" is the same vehicle MJCF with the plugin removed (rigid body, no forces): MuJoCo's own
step cost. "full" is the shipped model with every term of Prestero's model applied by the plugin.
"batch" is what the batch engine steps (``auv_env.plants.batched.physics_model``): the full
model with the visual fin and propeller bodies folded into the hull, of MuJoCo's sensors only the
plugin's, and those off while stepping (the same numbers; with the free surface, as here, the
actuators keep their sites). All are measured in the same process, each timing repeated and the
best kept, and the ratios are reported.

Then the batch engine's MuJoCo ceiling: per run and control period (``--period``), the steps of
the stepping model plus the end-of-period state read (``mj_setState`` and ``mj_forward`` on the
same model, as ``MujocoBatch.advance`` calls them from Python, and the views copied), at 5 and
10 ms RK4: the aggregate real-time factor one core would reach if the batch engine spent nothing
but MuJoCo's time (the figure ``benchmarks/batch_throughput.py`` is compared with).
"""

from __future__ import annotations

import argparse
import pathlib
import re
import sys
import time

import mujoco

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

import auv_env  # noqa: E402, F401
from auv_env import model as model_lib  # noqa: E402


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


def per_read_us(m: mujoco.MjModel, vehicle, reads: int, repeats: int = 5) -> float:  # noqa: ANN001
    """Microseconds per end-of-period state read, as ``MujocoBatch.advance`` does it (from Python)."""
    import numpy as np

    from auv_env.physics import state_read_views
    from auv_env.plants.batched import _FORWARD

    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    vec = np.empty(mujoco.mj_stateSize(m, _FORWARD))
    mujoco.mj_getState(m, d, vec, _FORWARD)
    v_acc, v_mat, v_sens = state_read_views(m, d, vehicle)
    acc, mat, sens = np.empty((reads, 6)), np.empty((reads, 9)), np.empty((reads, len(v_sens)))
    set_state, forward = mujoco.mj_setState, mujoco.mj_forward
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for r in range(reads):
            set_state(m, d, vec, _FORWARD)
            forward(m, d)
            acc[r] = v_acc
            mat[r] = v_mat
            sens[r] = v_sens
        best = min(best, (time.perf_counter() - t0) / reads * 1e6)
    return best


def ceiling(steps: int, period: float) -> None:
    """Prints the batch engine's MuJoCo-only ceiling at 5 and 10 ms RK4 for a control ``period`` [s]."""
    from auv_env.plants import batched
    from auv_env.plants.mujoco6dof import Mujoco6DOF

    print(f"\nbatch engine, MuJoCo only, per run and {period * 1000:g} ms control period (RK4):")
    print(f"{'timestep':<10}{'steps':>6}{'step us':>9}{'read us':>9}{'per period us':>15}{'ceiling RTF':>13}")
    for dt in (0.005, 0.01):
        plant = Mujoco6DOF(scene=False, timestep=dt)
        fwd = batched.physics_model(plant)
        step = batched._sensors_off(fwd)  # noqa: SLF001 (what the rollout steps)
        k = round(period / dt)
        s = per_step_us(step, steps)
        r = per_read_us(fwd, plant.vehicle, max(1000, steps // 4))
        total = k * s + r
        print(f"{dt * 1000:<7g} ms{k:>6}{s:>9.2f}{r:>9.2f}{total:>15.2f}{period * 1e6 / total:>12.0f}x")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000, help="physics steps per timing (default 20000)")
    ap.add_argument("--period", type=float, default=0.01, help="control period [s] of the ceiling (0.01)")
    args = ap.parse_args()
    from auv_env.plants.batched import _sensors_off, physics_model
    from auv_env.plants.mujoco6dof import Mujoco6DOF

    print(
        f"{'integrator':<14}{'bare us/step':>14}{'full us/step':>14}{'full/bare':>11}"
        f"{'batch us/step':>15}{'batch/full':>12}"
    )
    for integrator in ("RK4", "Euler"):
        bare = bare_model(integrator)
        full = model_lib.build_model(scene=False, integrator=integrator)
        batch = _sensors_off(physics_model(Mujoco6DOF(scene=False, integrator=integrator)))
        b = per_step_us(bare, args.steps)
        f = per_step_us(full, args.steps)
        s = per_step_us(batch, args.steps)
        print(f"{integrator:<14}{b:>14.2f}{f:>14.2f}{f / b:>11.2f}{s:>15.2f}{s / f:>12.2f}")
    ceiling(args.steps, args.period)


if __name__ == "__main__":
    main()
