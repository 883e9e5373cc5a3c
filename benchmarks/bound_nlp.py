"""Where the bound's time goes: building the NLP against IPOPT's iterations, three ways.

For one scenario (default: the first draw of ``monte_carlo_disturbance``, ``--set duration=30``
for a quick look) it builds the bound's NLP and solves it from the same warm start:

- ``expanded``: the NLP expanded into one SX graph (what ``auv_env.analysis.bound`` did before: IPOPT's
  Hessian of 1000 intervals became about 5 million SX instructions, built before the first
  iteration);
- ``mx``: the MX graph mapping the SX step over the intervals (``auv_env.analysis.bound`` now);
- ``jit``: the same, compiled by the system C compiler (``BoundOptions.jit``, ``gcc -O1``).

Each line: the build time (with the compilation), IPOPT's time, of which the calls of the NLP's
functions and derivatives, the iterations and the RMS (the same to the solver's tolerance). Then
the same NLP solved again for a second draw (``--second``; the parameters changed, nothing
rebuilt). Wall times in the same process; pin it (``taskset -c 0``) for stable ratios.
"""

from __future__ import annotations

import time

import casadi as ca

from auv_env.analysis import bound, leaderboard
from benchmarks._cli import scenario_parser


def main() -> None:
    """Prints one line per way."""
    ap = scenario_parser(__doc__, "scenarios/monte_carlo_disturbance.toml", "scenario (a sweep: its draws)")
    ap.add_argument("--draw", type=int, default=0, help="which draw of a sweep [0]")
    ap.add_argument("--second", type=int, default=1, help="the draw solved second on the same NLP [1]")
    ap.add_argument("--ways", default="expanded,mx,jit", help="comma-separated subset of expanded,mx,jit")
    args = ap.parse_args()
    bench = leaderboard.Benchmark(
        "b",
        "b",
        args.scenario.split("/")[-1],
        runs=max(args.draw, args.second) + 1,
        overrides=tuple(args.overrides),
    )
    draws = leaderboard.benchmark_settings(bench)
    nlpsol = ca.nlpsol
    for way in args.ways.split(","):
        built = {}

        def timed(name, plugin, nlp, opts, way=way, built=built):
            t0 = time.perf_counter()
            s = nlpsol(name, plugin, nlp, {**opts, "expand": way == "expanded"})
            built["s"] = time.perf_counter() - t0
            return s

        bound.ca.nlpsol = timed
        cache = bound.SolverCache()
        opts = bound.BoundOptions(jit=way == "jit")
        for k in (args.draw, args.second):
            built.clear()
            r = bound.compute_bound(draws[k], opts, cache=cache)
            b = built.get("s", 0.0)
            print(
                f"{way:9s} draw {k}: build {b:7.1f} s, IPOPT {r.solver['wall_time_s'] - b:7.1f} s "
                f"(evaluations {r.solver['evaluation_s']:6.1f} s), {r.solver['iterations']} iterations, "
                f"RMS {r.metrics['rms_depth_error']:.10g} m, {r.solver['status']}",
                flush=True,
            )
    bound.ca.nlpsol = nlpsol


if __name__ == "__main__":
    main()
