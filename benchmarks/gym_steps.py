"""Vehicle steps per second of auv_testbed/DepthTracking-v0: the batch vector env against SyncVectorEnv.

Not part of the test run. Usage: taskset -c 0 python benchmarks/gym_steps.py [--num-envs 1 8 64]
[--steps N] [--channels all|depth] [--scenario FILE] [--set KEY=VALUE ...]

Each env step is one control period (the scenario controller's sample time) with a constant trim
action. For every N, in the same process: Gymnasium's ``SyncVectorEnv`` over N single envs (the
baseline: N copies stepped one after the other) and the vector env of
``make_vec(..., vectorization_mode="vector_entry_point")`` (N vehicles per call on the batch
engine). Vehicle steps per second = N x vector steps per second; the ratio is vector env /
SyncVectorEnv. For N = 1 the vector env's default engine is the single env's own loop (faster for
one vehicle); the batch engine is measured beside it. Episodes autoreset as they end (NEXT_STEP).
Rates are per second of this process's CPU time (``time.process_time``: the time other jobs take
from a shared core is not counted), the best of three repeats, interleaved; pin the process to one
core (``taskset -c 0``) and read the ratios, not the absolute rates.
"""

from __future__ import annotations

import sys
import time

import gymnasium
import numpy as np
from _cli import scenario_parser

import auv_env  # noqa: F401 (registers the environment)
from auv_env.envs.gym_registration import ENV_ID


def _rates(steppers: list, steps: int, repeats: int = 3) -> list[float]:
    """Best steps per second of each stepper, repeats interleaved (others' load weighs on all alike)."""
    best = [0.0] * len(steppers)
    for _ in range(repeats):
        for i, step in enumerate(steppers):
            t0 = time.process_time()
            for _ in range(steps):
                step()
            best[i] = max(best[i], steps / (time.process_time() - t0))
    return best


def main(argv: list[str] | None = None) -> int:
    ap = scenario_parser(__doc__, "scenarios/paper_case1_6dof_limited.toml", "scenario")
    ap.add_argument("--num-envs", type=int, nargs="+", default=[1, 8, 64], help="N (default: 1 8 64)")
    ap.add_argument(
        "--steps", type=int, default=1280, help="vehicle steps per repeat, split over N (default: 1280)"
    )
    ap.add_argument("--channels", default="all", help="the env's channels option (default: all)")
    args = ap.parse_args(argv)
    kw = dict(
        scenario=args.scenario, overrides=args.overrides, channels=args.channels, action_scale="physical"
    )
    print(f"scenario {args.scenario} {' '.join(args.overrides)} channels={args.channels}")
    print(f"{'N':>4} {'SyncVectorEnv':>14} {'vector env':>12} {'ratio':>6}  engine   (vehicle steps/s)")
    for n in args.num_envs:
        cases = [("sync", {}), ("vector_entry_point", {})]
        if n == 1:  # make_vec's default takes the single env's loop; the batch engine beside it
            cases.append(("vector_entry_point", {"engine": "batch"}))
        envs, steppers = [], []
        for mode, extra in cases:
            vec = gymnasium.make_vec(ENV_ID, num_envs=n, vectorization_mode=mode, **kw, **extra)
            trim = np.array([0.0, 0.0, 3.86])[: vec.single_action_space.shape[0]]
            vec.reset(seed=list(range(n)))
            actions = np.tile(trim, (n, 1))
            envs.append(vec)
            steppers.append(lambda vec=vec, actions=actions: vec.step(actions))
        rates = [n * r for r in _rates(steppers, max(1, args.steps // n))]
        engines = [getattr(v.unwrapped, "engine", "sync") for v in envs]
        for v in envs:
            v.close()
        for r, e in zip(rates[1:], engines[1:]):
            print(f"{n:4d} {rates[0]:14.0f} {r:12.0f} {r / rates[0]:6.2f}  {e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
