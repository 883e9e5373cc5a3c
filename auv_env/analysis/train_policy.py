"""Training ``nn_depth``'s weights: behaviour cloning, then the tuner's CMA-ES on the batch engine.

:func:`clone` clones :data:`EXPERT` (``atsmc_ndo_sat``, the best shipped controller on the paper's
6-DOF task) DAgger-style on :data:`CLONING`: iteration i flies 0.5^i of the expert's fin plus the
rest of the network's last fit, the expert stepped in the shadow of the flown states
(:class:`Shadow`), and refits the network to every (input, expert fin) pair so far (:func:`fit`,
full-batch Adam in numpy). :func:`train` is :func:`auv_env.analysis.tune.tune` over the network's
55 weights (each searched in [-8, 8], starting from the cloned weights, or
:func:`controllers.nn_depth.linear_start` without cloning, flown as the first candidate, so the
result is never worse than the start on the training runs): each generation writes every
candidate's weights file and flies candidates x training runs as one
:func:`~auv_env.runs.batch.run_many` call, scored by the tuner's objective (mean RMS depth error
over t >= 10 s plus a penalty per run not ``controlled``). Everything is seeded: the same command
gives the same weights. Resume (the cloning kept in ``OUT/cloned.json``), history, convergence
figure: as ``auv tune``.

The sea stage (``--sea-generations N``) goes on from the first CMA-ES's best: N more generations
that search only the network's output side (:data:`SEA_SEARCHED`: the linear path and the hidden
units' output weights; the hidden layer is held) on :data:`SEA_TRAINING`, the training runs plus
near_surface_transit's irregular sea at wave seeds no benchmark flies (:data:`SEA_SEEDS`), each
run's RMS divided by the best hand-set controller's on its task (:data:`SEA_SCALES`) and the three
tasks (the speed loop, constant thrust, the sea) weighing alike (:data:`SEA_WEIGHTS`), in
``OUT/sea``. The disturbance stage (``--disturbance-generations N``) then searches the same weights
on :data:`DISTURBANCE_TRAINING`, the sea stage's runs plus monte_carlo_disturbance's draws
:data:`DISTURBANCE_DRAWS` (pitch moments mostly beyond the fin), the four tasks weighing alike, in
``OUT/disturbance``. Each stage starts from the one before it and resumes on its own.

Command (the shipped weights' command, seed, budget and wall time are in the weights file's
``training`` table and in docs/guide/learning.md)::

    python3 -m auv_env.analysis.train_policy --out runs/train-nn_depth --popsize 10 --generations 4 \
        --seed 1 --sigma0 0.01 --clone-iterations 4 --sea-generations 24 --disturbance-generations 16 \
        --install
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import pathlib
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from auv_env.analysis import tune as tune_lib
from auv_env.core.contracts import Command
from auv_env.scenario import build
from auv_env.scenario.errors import ScenarioError
from controllers import nn_depth
from controllers.base import Controller, Measurement, Reference, SettingsError
from controllers.composite import Composite

#: a training run: (scenario, its draws [start, stop), overrides of this run only); a pair
#: (scenario, draws) has no overrides of its own
TrainingRun = tuple[str, tuple[int, int], tuple[str, ...]]
#: the training runs: the paper's 6-DOF task, with the speed loop and with constant thrust (one run
#: of 100 s each)
TRAINING: tuple[TrainingRun, ...] = (
    ("paper_case1_6dof_limited", (0, 1), ()),
    ("study_case2_limited", (0, 1), ()),
)
#: each weight's search range
RANGE = (-8.0, 8.0)

#: the sea stage's wave seeds: near_surface_transit's irregular sea (JONSWAP, Hs 1 m, Tp 6 s) drawn
#: with seeds that no benchmark flies (near_surface_transit flies seed 0, monte_carlo_waves 0-15)
SEA_SEEDS = (100, 101, 102, 103, 104)
#: the sea stage's runs: the training runs and one run of near_surface_transit per sea seed
SEA_TRAINING: tuple[TrainingRun, ...] = TRAINING + tuple(
    ("near_surface_transit", (0, 1), (f"disturbance.waves.seed={s}",)) for s in SEA_SEEDS
)
#: the sea stage's divisor of each run's RMS: the best hand-set leaderboard row's RMS on the task
#: of the run [m] (``atsmc_ndo_sat`` 0.735 on paper_6dof_speed, ``nmpc_depth`` 1.231 on
#: paper_6dof_thrust, ``pid_depth`` 0.248 on near_surface_transit), so the score is the mean
#: multiple of the best hand-set controller and the small RMS of a run at sea weighs as much as
#: the paper task's
SEA_SCALES = (0.735, 1.231, *(0.248,) * len(SEA_SEEDS))
#: the sea stage's weight of each run in the mean: the three tasks weigh alike (each paper run as
#: much as the sea runs together)
SEA_WEIGHTS = (float(len(SEA_SEEDS)), float(len(SEA_SEEDS)), *(1.0,) * len(SEA_SEEDS))

#: the disturbance stage's draws of monte_carlo_disturbance (the tuner's draws, not the
#: leaderboard's 0-15): pitch moments D_out of random size and phase, most beyond the fin
DISTURBANCE_DRAWS = (16, 20)
#: the disturbance stage's runs: the sea stage's and the Monte Carlo's draws
DISTURBANCE_TRAINING: tuple[TrainingRun, ...] = SEA_TRAINING + (
    ("monte_carlo_disturbance", DISTURBANCE_DRAWS, ()),
)
_ND = DISTURBANCE_DRAWS[1] - DISTURBANCE_DRAWS[0]  # how many draws
#: its divisors: the sea stage's, and the best hand-set row's mean RMS on the Monte Carlo for each
#: draw (``nmpc_depth``, 3.35 m)
DISTURBANCE_SCALES = (*SEA_SCALES, *(3.35,) * _ND)
#: its weights: the four tasks (the speed loop, constant thrust, the sea, the pitch moment) weigh alike
DISTURBANCE_WEIGHTS = tuple(
    [float(len(SEA_SEEDS) * _ND)] * 2 + [float(_ND)] * len(SEA_SEEDS) + [float(len(SEA_SEEDS))] * _ND
)
#: the weights the sea and disturbance stages search (indices into the flat vector): the linear
#: path a and c and the hidden units' output weights v; the hidden layer's W and b keep the values
#: of the first CMA-ES
SEA_SEARCHED = (
    *range(len(nn_depth.FEATURES) + 1),
    *range(nn_depth.N_WEIGHTS - nn_depth.HIDDEN, nn_depth.N_WEIGHTS),
)


def training_runs(training: Sequence[Sequence[Any]]) -> tuple[TrainingRun, ...]:
    """``training``'s runs as (scenario, draws, overrides) triples (a pair has no overrides)."""
    out = []
    for run in training:
        scen, draws, *rest = run
        out.append((str(scen), (int(draws[0]), int(draws[1])), tuple(rest[0]) if rest else ()))
    return tuple(out)


def runs_label(training: Sequence[Sequence[Any]]) -> str:
    """The runs as one text (the tuning setup's ``scenario``): ``name[a:b]``, a run's overrides in braces."""
    return "+".join(
        f"{s}{'{' + ','.join(o) + '}' if o else ''}[{a}:{b}]" for s, (a, b), o in training_runs(training)
    )


def setup_of(
    popsize: int,
    generations: int,
    seed: int,
    sigma0: float,
    overrides: Sequence[str] = (),
    start: Sequence[float] | None = None,
    training: Sequence[Sequence[Any]] = TRAINING,
    searched: Sequence[int] | None = None,
    objective: tune_lib.Objective | None = None,
) -> tune_lib.TuneSetup:
    """The tuning setup of a training (weights as params ``nn_depth.w<i>``), from ``start``.

    ``start`` None: :func:`controllers.nn_depth.linear_start`. ``searched``: the indices of the
    weights searched (None: all 55); the others keep ``start``'s values. ``objective`` None: the
    tuner's default.
    """
    start = nn_depth.linear_start() if start is None else start
    idx = range(nn_depth.N_WEIGHTS) if searched is None else searched
    params = tuple(tune_lib.Param(f"nn_depth.w{i:02d}", *RANGE) for i in idx)
    x0 = tuple(p.unit(start[i]) for p, i in zip(params, idx))
    return tune_lib.TuneSetup(
        scenario=runs_label(training),
        params=params,
        controller="nn_depth",
        overrides=tuple(overrides),
        draws=(0, 1),
        popsize=popsize,
        generations=generations,
        sigma0=sigma0,
        seed=seed,
        objective=tune_lib.Objective() if objective is None else objective,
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
    training: Sequence[Sequence[Any]] = TRAINING,
    workers: int | None = None,
    progress: Any = None,
    start: Sequence[float] | None = None,
    searched: Sequence[int] | None = None,
    objective: tune_lib.Objective | None = None,
) -> tuple[list[float], tune_lib.TuneResult]:
    """Trains the weights from ``start``; returns (the best weights, the tuning's result) into ``out``.

    ``training``: the runs, (scenario, draws) or (scenario, draws, overrides of that run);
    ``searched``, ``objective``: as for :func:`setup_of` (``objective.scales`` and ``weights``: one
    per run, in the order of ``training``'s runs).
    """
    folder = pathlib.Path(out)
    runs = training_runs(training)
    start = nn_depth.linear_start() if start is None else [float(w) for w in start]
    idx = list(range(nn_depth.N_WEIGHTS)) if searched is None else [int(i) for i in searched]
    setup = setup_of(popsize, generations, seed, sigma0, overrides, start, runs, idx, objective)
    wdir = folder / "weights"
    wdir.mkdir(parents=True, exist_ok=True)
    bases = []
    for scen, _, own in runs:
        one = dataclasses.replace(setup, scenario=scen, overrides=(*setup.overrides, *own))
        bases.append(tune_lib.base_overrides(one))

    def weights_of(values: Sequence[float]) -> list[float]:
        w = list(start)
        for i, v in zip(idx, values):
            w[i] = float(v)
        return w

    def weights_file(values: Sequence[float]) -> pathlib.Path:
        text = json.dumps([float(v) for v in values])
        p = wdir / f"{hashlib.sha256(text.encode()).hexdigest()[:16]}.json"
        if not p.is_file():
            nn_depth.save_net(p, values)
        return p

    def specs_of(values: Sequence[float]) -> list[Any]:
        path = weights_file(weights_of(values)).resolve()
        out_specs = []
        for (scen, draws, _), base in zip(runs, bases):
            over = [*base, f"controller.depth.weights={json.dumps(str(path))}"]
            out_specs += tune_lib.run_specs(scen, over, draws)
        return out_specs

    def evaluate(g: int, cands: list[list[float]]) -> tuple[list[float], list[dict[str, int]]]:
        scores, counts, _ = tune_lib.fly(
            setup, specs_of, folder / "runs" / f"gen_{g:04d}", cands, workers=workers
        )
        return scores, counts

    result = tune_lib.tune(setup, folder, evaluate=evaluate, progress=progress)
    best = weights_of([result.best[p.key] for p in setup.params])
    return best, result


# ------------------------------------------------------------------------------------------
# behaviour cloning (DAgger) from the expert, the start of the CMA-ES fine-tuning

#: the controller the network is cloned from: the best shipped one on the training task
EXPERT = "atsmc_ndo_sat"
#: the runs the cloning collects its (input, expert fin) pairs on
CLONING = (("paper_case1_6dof_limited", (0, 1)), ("study_case2_limited", (0, 1)))


class Shadow(Controller):
    """Flies ``beta`` expert + (1 - beta) learner on the stern plane and records what the learner sees.

    Both controllers are stepped every sample with the same measurement and reference (the expert
    keeps its own observer and integrators along the flown trajectory); each sample records the
    learner's inputs (:meth:`controllers.nn_depth.NnDepth.inputs`) and the expert's fin command.
    """

    name = "nn_depth_shadow"
    settings_class = nn_depth.NnDepthSettings
    channels = frozenset({"delta_s"})

    def __init__(self, learner: nn_depth.NnDepth, expert: Controller, beta: float):
        if abs(learner.sample_time - expert.sample_time) > 1e-12:
            raise ValueError(
                f"expert sample time {expert.sample_time!r} s differs from the learner's "
                f"{learner.sample_time!r} s"
            )
        self.learner, self.expert, self.beta = learner, expert, float(beta)
        self.x: list[list[float]] = []
        self.y: list[float] = []
        super().__init__(learner.settings, vehicle=learner.vehicle)

    def reset(self) -> None:
        """Resets both controllers (the records are kept)."""
        self.learner.reset()
        self.expert.reset()

    def step(self, meas: Measurement, ref: Reference) -> Command:
        """The mixed stern plane [rad]; records (learner inputs, expert fin)."""
        x = self.learner.inputs(meas, ref)
        de = self.expert.step(meas, ref).delta_s
        cl = self.learner.step(meas, ref)
        self.x.append(x)
        self.y.append(de)
        return Command(delta_s=self.beta * de + (1.0 - self.beta) * cl.delta_s, delta_r=0.0, thrust=cl.thrust)


def collect(
    weights: Sequence[float],
    beta: float,
    folder: pathlib.Path,
    runs: Sequence[tuple[str, tuple[int, int]]] = CLONING,
    expert: str = EXPERT,
    overrides: Sequence[str] = (),
) -> tuple[np.ndarray, np.ndarray, list[float]]:
    """Flies ``runs`` with the shadow controller; returns (inputs (n, 6), expert fin (n,), RMS per run)."""
    folder.mkdir(parents=True, exist_ok=True)
    path = nn_depth.save_net(folder / "collect.json", weights).resolve()
    xs, ys, rms = [], [], []
    for scen, draws in runs:
        one = tune_lib.TuneSetup(  # the params are not flown here: only the controller switch is used
            scenario=scen,
            params=(tune_lib.Param("nn_depth.w00", *RANGE),),
            controller="nn_depth",
            overrides=tuple(overrides),
            draws=draws,
        )
        over = [*tune_lib.base_overrides(one), f"controller.depth.weights={json.dumps(str(path))}"]
        ex = dataclasses.replace(one, controller=expert)
        learn_specs = tune_lib.run_specs(scen, over, draws)
        expert_specs = tune_lib.run_specs(scen, tune_lib.base_overrides(ex), draws)
        for ls, es in zip(learn_specs, expert_specs):
            objs = build.make_run(ls.settings)
            kids = objs.controller.children
            shadow = Shadow(kids["depth"], build.make_controller(es.settings).children["depth"], beta)
            objs.controller = Composite(depth=shadow, heading=kids.get("heading"), speed=kids.get("speed"))
            res = objs.run()
            rms.append(float(res.metrics.get("rms_depth_error", float("nan"))))
            xs.append(np.array(shadow.x))
            ys.append(np.array(shadow.y))
    return np.concatenate(xs), np.concatenate(ys), rms


def _unpack(w: np.ndarray) -> tuple[np.ndarray, float, np.ndarray, np.ndarray, np.ndarray]:
    k, h = len(nn_depth.FEATURES), nn_depth.HIDDEN
    return w[:k], w[k], w[k + 1 : k + 1 + h * k].reshape(h, k), w[k + 1 + h * k : k + 1 + h * k + h], w[-h:]


def fit(
    x: np.ndarray,
    y: np.ndarray,
    delta_max: float,
    start: Sequence[float],
    *,
    iterations: int = 3000,
    rate: float = 0.01,
    l2: float = 1e-4,
) -> list[float]:
    """Least squares of the network's fin on the expert's fin y [rad].

    Adam on mean (tanh(pre) - y / delta_max)^2 + l2 |w|^2 (pre: the tanh's argument of the network).

    Full batch, deterministic (no sampling): the same data and start give the same weights. The
    weights are kept in the training's range (:data:`RANGE`).
    """
    w = np.array(start, dtype=float)
    t = np.clip(y / delta_max, -1.0, 1.0)
    m, v2 = np.zeros_like(w), np.zeros_like(w)
    n = len(t)
    for i in range(1, iterations + 1):
        a, c, wm, b, v = _unpack(w)
        hid = np.tanh(x @ wm.T + b)
        o = np.tanh(x @ a + c + hid @ v)
        g_pre = 2.0 / n * (o - t) * (1.0 - o * o)
        g_z = g_pre[:, None] * v[None, :] * (1.0 - hid * hid)
        grad = np.concatenate([x.T @ g_pre, [g_pre.sum()], (g_z.T @ x).ravel(), g_z.sum(0), hid.T @ g_pre])
        grad += 2.0 * l2 * w
        m = 0.9 * m + 0.1 * grad
        v2 = 0.999 * v2 + 0.001 * grad * grad
        w = w - rate * (m / (1 - 0.9**i)) / (np.sqrt(v2 / (1 - 0.999**i)) + 1e-8)
        w = np.clip(w, *RANGE)
    return [float(z) for z in w]


def fit_loss(x: np.ndarray, y: np.ndarray, delta_max: float, weights: Sequence[float]) -> float:
    """The RMS of the network's fin minus the expert's over the data [rad]."""
    a, c, wm, b, v = _unpack(np.asarray(weights, dtype=float))
    o = delta_max * np.tanh(x @ a + c + np.tanh(x @ wm.T + b) @ v)
    return float(np.sqrt(np.mean((o - y) ** 2)))


def clone(
    out: str | pathlib.Path,
    *,
    iterations: int = 4,
    seed: int = 1,
    runs: Sequence[tuple[str, tuple[int, int]]] = CLONING,
    expert: str = EXPERT,
    fit_iterations: int = 3000,
    overrides: Sequence[str] = (),
    progress: Any = None,
) -> tuple[list[float], list[dict[str, Any]]]:
    """Behaviour cloning of ``expert`` with DAgger; returns (the weights, one record per iteration).

    Iteration 0 flies the expert alone (beta = 1) and records the learner's inputs along its
    trajectory; iteration i >= 1 flies beta = 0.5^i expert + (1 - beta) of the last fit, so the
    data come more and more from the states the learner itself reaches. Every iteration's data
    are kept (aggregated) and the network is refitted to all of them (:func:`fit`, from the last
    fit; the first fit from :func:`controllers.nn_depth.linear_start` with the hidden weights drawn
    from ``seed``). Deterministic: the same arguments give the same weights.
    """
    folder = pathlib.Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    dmax = nn_depth.NnDepthSettings().delta_max
    rng = np.random.default_rng(seed)
    w = np.array(nn_depth.linear_start(dmax))
    k, h = len(nn_depth.FEATURES), nn_depth.HIDDEN
    w[k + 1 : k + 1 + h * k] = rng.normal(0.0, 0.5, h * k)
    w[-h:] = rng.normal(0.0, 0.1, h)
    weights = [float(z) for z in w]
    xs, ys, records = [], [], []
    for i in range(iterations):
        beta = 0.5**i
        x, y, rms = collect(weights, beta, folder, runs, expert, overrides)
        xs.append(x)
        ys.append(y)
        weights = fit(np.concatenate(xs), np.concatenate(ys), dmax, weights, iterations=fit_iterations)
        rec = {
            "iteration": i,
            "beta": beta,
            "samples": int(sum(len(a) for a in ys)),
            "flown_rms": rms,
            "fit_rms_rad": fit_loss(np.concatenate(xs), np.concatenate(ys), dmax, weights),
        }
        records.append(rec)
        if progress:
            progress(
                f"cloning iteration {i}: beta {beta:.3g}, {rec['samples']} samples, fit RMS "
                f"{rec['fit_rms_rad']:.4f} rad, flown RMS " + ", ".join(f"{r:.3f}" for r in rms) + " m"
            )
    return weights, records


def _by_generation(result: tune_lib.TuneResult) -> list[list[dict[str, Any]]]:
    gens: dict[int, list[dict[str, Any]]] = {}
    for r in result.history:
        gens.setdefault(int(r["generation"]), []).append(r)
    return [gens[g] for g in sorted(gens)]


def _run_text(run: Sequence[Any]) -> str:
    ((scen, (a, b), own),) = training_runs([run])
    return f"{scen} draws {a}-{b - 1}" + (f" with {', '.join(own)}" if own else "")


def _stage_record(
    result: tune_lib.TuneResult,
    training: Sequence[Sequence[Any]],
    searched: Sequence[int] | None,
    objective: tune_lib.Objective,
) -> dict[str, Any]:
    """What the weights file's ``training`` table says of a CMA-ES stage (``searched`` None: all weights)."""
    first = [r for r in result.history if r["generation"] == 0]
    return {
        "runs": [_run_text(r) for r in training],
        **({} if searched is None else {"searched": [f"w{i:02d}" for i in searched]}),
        "objective": objective.describe(),
        "score": result.score,
        "start_score": first[0]["score"] if first else None,
        "candidates_flown": len(result.history),
        # each generation's wall time as flown (a resumed call replays the generations flown)
        "wall_s_cma_es": round(sum(max(r["wall_s"] for r in gen) for gen in _by_generation(result)), 1),
    }


def main(argv: Sequence[str] | None = None) -> int:
    """The training command (``--help``).

    A bad setting (an override, a weights value, a tuning argument) prints one ``error:`` line
    naming it and returns 2, as the ``auv`` commands do; what finished before it stays in ``--out``.
    """
    try:
        return _main(argv)
    except (ScenarioError, SettingsError, tune_lib.TuneError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


def _main(argv: Sequence[str] | None) -> int:
    ap = argparse.ArgumentParser(
        prog="python3 -m auv_env.analysis.train_policy", description=__doc__.split("\n")[0]
    )
    ap.add_argument(
        "--out", type=pathlib.Path, default=pathlib.Path("runs/train-nn_depth"), help="output folder"
    )
    ap.add_argument("--popsize", type=int, default=8, help="candidates per generation [8]")
    ap.add_argument("--generations", type=int, default=8, help="generations [8]")
    ap.add_argument("--seed", type=int, default=1, help="CMA-ES's and the cloning's seed [1]")
    ap.add_argument("--sigma0", type=float, default=0.01, help="initial step, fraction of each range [0.01]")
    ap.add_argument(
        "--clone-iterations",
        type=int,
        default=4,
        help=f"DAgger iterations of behaviour cloning from {EXPERT} before CMA-ES [4]; 0: start from "
        "the linear start",
    )
    ap.add_argument("--fit-iterations", type=int, default=3000, help="Adam steps of each cloning fit [3000]")
    ap.add_argument(
        "--sea-generations",
        type=int,
        default=0,
        help="generations of the sea stage after the first CMA-ES [0: none]: the linear path and the "
        f"output weights searched on the training runs and near_surface_transit at wave seeds "
        f"{', '.join(map(str, SEA_SEEDS))}, each run's RMS over the best hand-set row's, the three tasks "
        "weighing alike",
    )
    ap.add_argument(
        "--disturbance-generations",
        type=int,
        default=0,
        help="generations of the disturbance stage after the sea stage (or the first CMA-ES without "
        "one) [0: none]: the sea stage's "
        f"runs and monte_carlo_disturbance's draws {DISTURBANCE_DRAWS[0]}-{DISTURBANCE_DRAWS[1] - 1}, "
        "the four tasks weighing alike",
    )
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--workers", "-j", type=int, default=None, help="local worker processes")
    ap.add_argument("--install", action="store_true", help="write the best weights to the shipped file")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    start, cloning, t_clone = None, [], 0.0
    if args.clone_iterations > 0:
        cached = args.out / "cloned.json"
        key = {"iterations": args.clone_iterations, "seed": args.seed, "fit": args.fit_iterations}
        key.update(expert=EXPERT, runs=[list(map(str, r)) for r in CLONING], overrides=list(args.overrides))
        doc = json.loads(cached.read_text()) if cached.is_file() else {}
        if doc.get("key") == key:  # a resumed training: the cloning is deterministic, keep it
            start, cloning, t_clone = doc["weights"], doc["cloning"], doc["wall_s"]
        else:
            start, cloning = clone(
                args.out,
                iterations=args.clone_iterations,
                seed=args.seed,
                fit_iterations=args.fit_iterations,
                overrides=args.overrides,
                progress=lambda line: print(line, flush=True),
            )
            t_clone = time.perf_counter() - t0
            files_doc = {"key": key, "weights": start, "cloning": cloning, "wall_s": t_clone}
            cached.write_text(json.dumps(files_doc, indent=1) + "\n")
    best, result = train(
        args.out,
        popsize=args.popsize,
        generations=args.generations,
        seed=args.seed,
        sigma0=args.sigma0,
        overrides=args.overrides,
        workers=args.workers,
        progress=lambda line: print(line, flush=True),
        start=start,
    )
    stages: list[tuple[str, tune_lib.TuneResult, tuple[TrainingRun, ...], tune_lib.Objective]] = []
    for name, generations, runs, scales, weights in (
        ("sea", args.sea_generations, SEA_TRAINING, SEA_SCALES, SEA_WEIGHTS),
        ("disturbance", args.disturbance_generations, DISTURBANCE_TRAINING, DISTURBANCE_SCALES,
         DISTURBANCE_WEIGHTS),
    ):  # fmt: skip
        if generations <= 0:
            continue
        objective = tune_lib.Objective(scales=scales, weights=weights)
        best, res = train(
            args.out / name,
            popsize=args.popsize,
            generations=generations,
            seed=args.seed,
            sigma0=args.sigma0,
            overrides=args.overrides,
            training=runs,
            workers=args.workers,
            progress=lambda line, name=name: print(f"{name} stage: {line}", flush=True),
            start=best,
            searched=SEA_SEARCHED,
            objective=objective,
        )
        stages.append((name, res, runs, objective))
    wall = time.perf_counter() - t0
    command = (
        "python3 -m auv_env.analysis.train_policy "
        f"--popsize {args.popsize} --generations {args.generations} --seed {args.seed} "
        f"--sigma0 {args.sigma0} --clone-iterations {args.clone_iterations} "
        f"--fit-iterations {args.fit_iterations}"
        + (f" --sea-generations {args.sea_generations}" if args.sea_generations > 0 else "")
        + (
            f" --disturbance-generations {args.disturbance_generations}"
            if args.disturbance_generations > 0
            else ""
        )
        + "".join(f" --set {o}" for o in args.overrides)
    )
    meta = {
        "training": {
            "command": command,
            "cloning": {
                "expert": EXPERT,
                "runs": [f"{s} draws {a}-{b - 1}" for s, (a, b) in CLONING],
                "iterations": cloning,
            }
            if args.clone_iterations > 0
            else None,
            **_stage_record(result, TRAINING, None, tune_lib.Objective()),
            "wall_s_cloning": round(t_clone, 1),
            "wall_s_this_call": round(wall, 1),
            "stages": {
                name: _stage_record(res, runs, SEA_SEARCHED, objective)
                for name, res, runs, objective in stages
            },
        }
    }
    path = nn_depth.save_net(args.out / "nn_depth.json", best, **meta)
    last = stages[-1][1] if stages else result
    print(f"best score {last.score:.4g} (generation {last.generation + 1}); weights: {path}; {wall:.0f} s")
    if args.install:
        print(f"installed: {nn_depth.save_net(nn_depth.SHIPPED, best, **meta)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
