"""Cost of the sea in the plugin: physics steps per second deep, at the surface and in waves.

Each case steps the 6-DOF plant (RK4, 5 ms) from a fixed state for ``--seconds`` of simulated time
and reports steps per second and the ratio to the first case (deep, calm), measured in the same
process. Pin it to one core for stable ratios: ``taskset -c 0 python benchmarks/sea_cost.py``.
"""

from __future__ import annotations

import argparse
import math
import time

from auv_env.core.contracts import Command, InitialState
from auv_env.core.vehicle import load_vehicle_params
from auv_env.plants.mujoco6dof import Mujoco6DOF
from auv_env.sim import waves as waves_lib


def main() -> None:
    """Prints one line per case."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated time per case [s]")
    args = ap.parse_args()
    g = load_vehicle_params().coef["g"]
    sea32 = waves_lib.irregular(1.0, 6.0, components=32, direction=math.pi, seed=0, g=g)
    cases = [
        ("deep, calm, surface off", dict(surface=False), 5.0),
        ("deep, calm, surface on", dict(), 5.0),
        ("floating, calm", dict(), 0.08),
        ("deep, 32-component sea", dict(waves=sea32), 5.0),
        ("floating, 32-component sea", dict(waves=sea32), 0.08),
    ]
    base = None
    for label, kwargs, depth in cases:
        p = Mujoco6DOF(**kwargs)
        p.reset(InitialState(position_ned=(0.0, 0.0, depth), nu=(0.0,) * 6))
        n = round(args.seconds / p.timestep)
        t0 = time.perf_counter()
        p.advance(args.seconds, Command(0.0, 0.0, 0.0))
        rate = n / (time.perf_counter() - t0)
        base = base or rate
        print(f"{label:30s} {rate:9.0f} steps/s  ratio {rate / base:5.2f}")


if __name__ == "__main__":
    main()
