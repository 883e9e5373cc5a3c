"""Microseconds per physics step: bare rigid MuJoCo model against the full hydrodynamic model.

Not part of the test run. Usage: python benchmarks/step_cost.py [--steps N]

"bare" is the same vehicle MJCF with the plugin removed (rigid body, no forces): MuJoCo's own
step cost. "full" is the shipped model with every term of Prestero's model applied by the plugin.
"batch" is what the batch engine steps (``auv_env.plants.batched.physics_model``): the full
model with the visual fin and propeller bodies folded into the hull, the command actuators on the
free joint and MuJoCo's sensors off while stepping (the same numbers). All are measured in the
same process, each timing repeated and the best kept, and the ratios are reported.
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000, help="physics steps per timing (default 20000)")
    args = ap.parse_args()
    from auv_env.plants.batched import physics_model
    from auv_env.plants.mujoco6dof import Mujoco6DOF

    print(
        f"{'integrator':<14}{'bare us/step':>14}{'full us/step':>14}{'full/bare':>11}"
        f"{'batch us/step':>15}{'batch/full':>12}"
    )
    for integrator in ("RK4", "Euler"):
        bare = bare_model(integrator)
        full = model_lib.build_model(scene=False, integrator=integrator)
        batch = physics_model(Mujoco6DOF(scene=False, integrator=integrator))
        b = per_step_us(bare, args.steps)
        f = per_step_us(full, args.steps)
        s = per_step_us(batch, args.steps)
        print(f"{integrator:<14}{b:>14.2f}{f:>14.2f}{f / b:>11.2f}{s:>15.2f}{s / f:>12.2f}")


if __name__ == "__main__":
    main()
