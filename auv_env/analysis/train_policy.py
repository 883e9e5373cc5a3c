"""Training ``nn_depth``'s weights with the tuner's CMA-ES, every candidate flown on the batch engine.

:func:`train` is :func:`auv_env.analysis.tune.tune` over the network's 55 weights (each searched
in [-8, 8], starting from :func:`controllers.nn_depth.linear_start`, a PD pitch-depth loop, which is flown
as the first candidate, so the result is never worse than it on the training runs): each
generation writes every candidate's weights file and flies candidates x training runs as one
:func:`~auv_env.runs.batch.run_many` call, scored by the tuner's objective (mean RMS depth error over
t >= 10 s plus a penalty per run not ``controlled``). Everything is seeded: the same command gives
the same weights. Resume, history, convergence figure: as ``auv tune``.

Command (the shipped weights' command, seed, budget and wall time are in the weights file's
``training`` table and in docs/guide/learning.md)::

    python3 -m auv_env.analysis.train_policy --out runs/train-nn_depth --popsize 8 --generations 8 \
        --seed 1 --sigma0 0.01 --install
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import pathlib
import time
from collections.abc import Sequence
from typing import Any

from auv_env.analysis import tune as tune_lib
from controllers import nn_depth

#: the training runs: (scenario, draws): the paper's 6-DOF task (one run, 100 s)
TRAINING = (("paper_case1_6dof_limited", (0, 1)),)
#: each weight's search range
RANGE = (-8.0, 8.0)


def setup_of(
    popsize: int, generations: int, seed: int, sigma0: float, overrides: Sequence[str] = ()
) -> tune_lib.TuneSetup:
    """The tuning setup of a training (the weights as 55 params ``nn_depth.w<i>``)."""
    params = tuple(tune_lib.Param(f"nn_depth.w{i:02d}", *RANGE) for i in range(nn_depth.N_WEIGHTS))
    x0 = tuple(p.unit(w) for p, w in zip(params, nn_depth.linear_start()))
    return tune_lib.TuneSetup(
        scenario="+".join(f"{s}[{a}:{b}]" for s, (a, b) in TRAINING),
        params=params,
        controller="nn_depth",
        overrides=tuple(overrides),
        draws=(0, 1),
        popsize=popsize,
        generations=generations,
        sigma0=sigma0,
        seed=seed,
        x0=x0,
        include_start=True,
    )


def train(
    out: str | pathlib.Path,
    *,
    popsize: int = 8,
    generations: int = 8,
    seed: int = 1,
    sigma0: float = 0.01,
    overrides: Sequence[str] = (),
    training: Sequence[tuple[str, tuple[int, int]]] = TRAINING,
    workers: int | None = None,
    progress: Any = None,
) -> tuple[list[float], tune_lib.TuneResult]:
    """Trains the weights; returns (the best weights, the tuning's result). Outputs go into ``out``."""
    folder = pathlib.Path(out)
    setup = setup_of(popsize, generations, seed, sigma0, overrides)
    wdir = folder / "weights"
    wdir.mkdir(parents=True, exist_ok=True)
    bases = {}
    for scen, _ in training:
        one = dataclasses.replace(setup, scenario=scen)
        bases[scen] = tune_lib.base_overrides(one)

    def weights_file(values: Sequence[float]) -> pathlib.Path:
        text = json.dumps([float(v) for v in values])
        p = wdir / f"{hashlib.sha256(text.encode()).hexdigest()[:16]}.json"
        if not p.is_file():
            nn_depth.save_net(p, values)
        return p

    def specs_of(values: Sequence[float]) -> list[Any]:
        path = weights_file(values).resolve()
        out_specs = []
        for scen, draws in training:
            over = [*bases[scen], f"controller.depth.weights={json.dumps(str(path))}"]
            out_specs += tune_lib.run_specs(scen, over, draws)
        return out_specs

    def evaluate(g: int, cands: list[list[float]]) -> tuple[list[float], list[dict[str, int]]]:
        scores, counts, _ = tune_lib.fly(
            setup, specs_of, folder / "runs" / f"gen_{g:04d}", cands, workers=workers
        )
        return scores, counts

    result = tune_lib.tune(setup, folder, evaluate=evaluate, progress=progress)
    best = [result.best[p.key] for p in setup.params]
    return best, result


def main(argv: Sequence[str] | None = None) -> int:
    """The training command (``--help``)."""
    ap = argparse.ArgumentParser(
        prog="python3 -m auv_env.analysis.train_policy", description=__doc__.split("\n")[0]
    )
    ap.add_argument(
        "--out", type=pathlib.Path, default=pathlib.Path("runs/train-nn_depth"), help="output folder"
    )
    ap.add_argument("--popsize", type=int, default=8, help="candidates per generation [8]")
    ap.add_argument("--generations", type=int, default=8, help="generations [8]")
    ap.add_argument("--seed", type=int, default=1, help="CMA-ES's seed [1]")
    ap.add_argument("--sigma0", type=float, default=0.01, help="initial step, fraction of each range [0.01]")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--workers", "-j", type=int, default=None, help="local worker processes")
    ap.add_argument("--install", action="store_true", help="write the best weights to the shipped file")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    best, result = train(
        args.out,
        popsize=args.popsize,
        generations=args.generations,
        seed=args.seed,
        sigma0=args.sigma0,
        overrides=args.overrides,
        workers=args.workers,
        progress=lambda line: print(line, flush=True),
    )
    wall = time.perf_counter() - t0
    start = [r for r in result.history if r["generation"] == 0]
    meta = {
        "training": {
            "command": "python3 -m auv_env.analysis.train_policy "
            f"--popsize {args.popsize} --generations {args.generations} --seed {args.seed} "
            f"--sigma0 {args.sigma0}" + "".join(f" --set {o}" for o in args.overrides),
            "runs": [f"{s} draws {a}-{b - 1}" for s, (a, b) in TRAINING],
            "objective": tune_lib.Objective().describe(),
            "score": result.score,
            "generation_1_best": min(r["score"] for r in start) if start else None,
            "candidates_flown": len(result.history),
            "wall_s_this_call": round(wall, 1),
        }
    }
    path = nn_depth.save_net(args.out / "nn_depth.json", best, **meta)
    print(
        f"best score {result.score:.4g} (generation {result.generation + 1}); weights: {path}; {wall:.0f} s"
    )
    if args.install:
        print(f"installed: {nn_depth.save_net(nn_depth.SHIPPED, best, **meta)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
