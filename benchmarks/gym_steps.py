"""Environment steps per second of auv_testbed/DepthTracking-v0: one env, and Gymnasium's SyncVectorEnv.

Not part of the test run. Usage: python benchmarks/gym_steps.py [--num-envs 1 8 64] [--steps N]
[--scenario FILE] [--set KEY=VALUE ...]

Each env step is one control period (the scenario controller's sample time) with a constant trim
action. ``SyncVectorEnv`` steps N copies of the single env one after the other in this process: the
baseline a vector environment on a batch engine is to beat (vehicle steps per second = N x vector
steps per second). Every N is measured in the same process; the best of three repeats is reported.
"""

from __future__ import annotations

import sys
import time

import gymnasium
import numpy as np
from _cli import scenario_parser

import auv_env  # noqa: F401 (registers the environment)
from auv_env.gym_registration import ENV_ID


def _rate(step, steps: int, repeats: int = 3) -> float:
    best = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(steps):
            step()
        best = max(best, steps / (time.perf_counter() - t0))
    return best


def main(argv: list[str] | None = None) -> int:
    ap = scenario_parser(__doc__, "scenarios/paper_case1_6dof_limited.toml", "scenario")
    ap.add_argument("--num-envs", type=int, nargs="+", default=[1, 8, 64], help="N (default: 1 8 64)")
    ap.add_argument("--steps", type=int, default=200, help="vector steps per repeat (default: 200)")
    args = ap.parse_args(argv)
    single = gymnasium.make(ENV_ID, scenario=args.scenario, overrides=args.overrides)
    trim = np.array([0.0, 0.0, 3.86])[: single.action_space.shape[0]]
    single.reset(seed=0)
    rate = _rate(lambda: single.step(trim), args.steps)
    print(f"single env: {rate:9.0f} steps/s")
    for n in args.num_envs:
        vec = gymnasium.vector.SyncVectorEnv(
            [lambda: gymnasium.make(ENV_ID, scenario=args.scenario, overrides=args.overrides)] * n
        )
        vec.reset(seed=list(range(n)))
        actions = np.tile(trim, (n, 1))
        r = _rate(lambda: vec.step(actions), max(1, args.steps // n))
        print(f"SyncVectorEnv N={n:3d}: {r:9.1f} vector steps/s = {n * r:9.0f} vehicle steps/s")
        vec.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
