"""Tuning a controller's numeric settings with CMA-ES over a scenario's runs, on the batch engine.

:func:`tune` searches the settings named by :class:`Param` s (any scenario key, e.g. a registered
controller's gain ``controller.depth.kp_z``) with CMA-ES (the ``cma`` package, in the unit cube
[0, 1]^d mapped onto each setting's range, linearly or logarithmically). Each generation's
candidates x draws are one list of runs flown by :func:`auv_env.runs.batch.run_many` (the batch
engine, on local workers or a Dask scheduler, as ``auv sweep`` flies them) into the generation's
own folder, so an interrupted generation keeps its finished runs.

The objective (:class:`Objective`, smaller is better) of a candidate is the mean over its runs of
the run's metric (default ``rms_depth_error``: the RMS depth error over t >= 10 s [m]; a failed
run, with no metric, counts ``failed_value``), divided by the run's scale where the objective gives
one per run, plus ``penalty`` for every run whose verdict is not ``controlled``; a weighted mean
where the objective gives a weight per run.

Tuning draws and evaluation draws are disjoint index ranges of the scenario's sweep (a Monte
Carlo's draw i is the same run whatever the sweep's size): by default draws 16-31 tune and 0-15
(the leaderboard's) evaluate.

Resume: the setup is kept in ``tune.json`` and every finished generation in ``history.parquet``;
a restart with the same setup (``generations`` may grow: the same search goes on) replays the
finished generations into a fresh CMA-ES with the same seed (its samples come from a generator of
its own, so the replay asks for the same candidates, checked bit for bit) and flies only what is
missing, so an interrupted tuning ends where an uninterrupted one does.

Outputs in the output folder: ``tune.json``, ``history.parquet`` (one row per candidate),
``best.toml`` (the best settings as a TOML table to paste into a scenario), ``convergence.png``,
``runs/gen_NNNN/`` (the runs' summaries) and, after an evaluation, ``evaluation.json``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import pathlib
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from auv_env.core import files
from auv_env.runs import batch
from auv_env.scenario import sweep as sweep_lib
from auv_env.scenario.controllers import default_registry
from auv_env.scenario.load import find_scenario, load_scenario

__all__ = [
    "DEFAULT_EVALUATION_DRAWS",
    "DEFAULT_TUNING_DRAWS",
    "Objective",
    "Param",
    "TuneSetup",
    "TuneError",
    "TuneResult",
    "best_table",
    "evaluate_settings",
    "fly",
    "run_specs",
    "tune",
]

#: draws [start, stop) of a sweep scenario that tune, and that evaluate, by default
DEFAULT_TUNING_DRAWS = (16, 32)
DEFAULT_EVALUATION_DRAWS = (0, 16)
#: the verdict a run must have to escape the penalty
GOOD = "controlled"


class TuneError(ValueError):
    """Bad tuning input (one line naming the option and its value)."""


# ------------------------------------------------------------------------------------------
# what is searched, and how it is scored


@dataclasses.dataclass(frozen=True)
class Param:
    """One searched setting: a scenario key and its range.

    Attributes:
        key: the scenario key path (``controller.depth.kp_z``).
        low: the range's low end (in the setting's own unit).
        high: its high end (> low).
        log: search log(value) (both ends > 0): for gains spanning decades.
    """

    key: str
    low: float
    high: float
    log: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.low < self.high):
            raise TuneError(f"--param {self.key}={self.low!r}:{self.high!r}: need finite LOW < HIGH")
        if self.log and self.low <= 0:
            raise TuneError(f"--param {self.key}={self.low!r}:{self.high!r}:log: a log range needs LOW > 0")

    @classmethod
    def parse(cls, text: str, slot: str = "controller.depth") -> Param:
        """``KEY=LOW:HIGH`` or ``KEY=LOW:HIGH:log``; a KEY without ``controller.`` is in ``slot``.

        Raises:
            TuneError: not of that form, or not numbers.
        """
        key, sep, rng = text.partition("=")
        parts = rng.split(":")
        if not sep or not key or len(parts) not in (2, 3) or (len(parts) == 3 and parts[2] != "log"):
            raise TuneError(f"--param {text!r}: expected KEY=LOW:HIGH or KEY=LOW:HIGH:log")
        try:
            low, high = float(parts[0]), float(parts[1])
        except ValueError:
            raise TuneError(f"--param {text!r}: LOW and HIGH must be numbers") from None
        key = key.strip()
        if not key.startswith("controller."):
            key = f"{slot}.{key}"
        return cls(key, low, high, len(parts) == 3)

    def value(self, u: float) -> float:
        """The setting at unit coordinate ``u`` in [0, 1]."""
        u = min(1.0, max(0.0, float(u)))
        if self.log:
            return float(math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low))))
        return float(self.low + u * (self.high - self.low))

    def unit(self, v: float) -> float:
        """The unit coordinate of setting ``v`` (clipped to [0, 1])."""
        if self.log:
            u = (math.log(v) - math.log(self.low)) / (math.log(self.high) - math.log(self.low))
        else:
            u = (v - self.low) / (self.high - self.low)
        return min(1.0, max(0.0, float(u)))


@dataclasses.dataclass(frozen=True)
class Objective:
    """A candidate's score over its runs (smaller is better).

    ``sum_i w_i (metric_i / scale_i + penalty * [verdict_i != "controlled"]) / sum_i w_i``, a failed
    run's metric taken as ``failed_value``; every scale and weight is 1 (the plain mean) unless
    ``scales`` or ``weights`` give one per run.

    Attributes:
        metric: a run metric of ``summary.json`` (default ``rms_depth_error``: RMS of z - z_d over
            t >= 10 s [m]).
        penalty: added per run that is not ``controlled`` (the metric's unit, or the scaled
            metric's where ``scales`` are given).
        failed_value: the metric of a run that has none (a failed run; the metric's unit).
        scales: each run's metric is divided by its scale (the candidate's runs in order; None:
            all 1), so that runs whose metrics differ in size weigh alike: for example each run's
            metric as a multiple of a reference controller's.
        weights: each run's weight in the mean (the candidate's runs in order; None: all 1).
    """

    metric: str = "rms_depth_error"
    penalty: float = 1.0
    failed_value: float = 5.0
    scales: tuple[float, ...] | None = None
    weights: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        for name in ("scales", "weights"):
            given = getattr(self, name)
            if given is None:
                continue
            values = tuple(float(x) for x in given)
            if not values or not all(math.isfinite(x) and x > 0 for x in values):
                raise TuneError(f"objective {name} {list(given)!r}: need finite numbers > 0")
            object.__setattr__(self, name, values)
        if self.scales is not None and self.weights is not None and len(self.scales) != len(self.weights):
            raise TuneError(f"objective: {len(self.scales)} scales but {len(self.weights)} weights")

    def describe(self) -> str:
        """One line for humans."""
        what = self.metric
        if self.scales is not None:
            what = f"{self.metric} / scale (scales {', '.join(f'{x:g}' for x in self.scales)})"
        mean = (
            "mean"
            if self.weights is None
            else f"weighted mean (weights {', '.join(f'{x:g}' for x in self.weights)})"
        )
        return (
            f"{mean} {what} + {self.penalty:g} per run not controlled "
            f"(a failed run's {self.metric} counts {self.failed_value:g})"
        )

    def per_run(self, summary: Mapping[str, Any], scale: float = 1.0) -> float:
        """One run's part (its metric divided by ``scale``)."""
        m = summary.get("metrics", {}).get(self.metric)
        m = float(m) if isinstance(m, (int, float)) and math.isfinite(m) else self.failed_value
        return m / scale + (self.penalty if summary.get("verdict") != GOOD else 0.0)

    def of(self, summaries: Sequence[Mapping[str, Any]]) -> float:
        """The candidate's score over its runs.

        Raises:
            TuneError: ``scales`` or ``weights`` that are not one per run.
        """
        for name in ("scales", "weights"):
            given = getattr(self, name)
            if given is not None and len(given) != len(summaries):
                raise TuneError(f"objective: {len(given)} {name} for {len(summaries)} runs")
        scales = self.scales or (1.0,) * len(summaries)  # a metric / 1.0 is the metric itself
        parts = [self.per_run(s, x) for s, x in zip(summaries, scales)]
        if self.weights is None:
            return float(np.mean(parts))
        return float(np.dot(self.weights, parts) / sum(self.weights))


@dataclasses.dataclass(frozen=True)
class TuneSetup:
    """Everything that defines a tuning (kept in ``tune.json``; a resume must match it).

    Attributes:
        scenario: the scenario file or shipped name.
        params: the searched settings.
        controller: the registered controller flown in ``slot`` (None: the scenario's own).
        overrides: ``--set`` overrides applied to the scenario.
        draws: the tuning draws [start, stop) of the scenario's sweep ((0, 1) for a single run).
        popsize: candidates per generation.
        generations: how many generations.
        sigma0: CMA-ES's initial step in the unit cube.
        seed: CMA-ES's seed.
        objective: the score.
        x0: the start in the unit cube (None: the scenario's values of the settings, clipped).
        include_start: fly the start itself as the first generation's first candidate (the best
            is then never worse than the start on the tuning draws).
    """

    scenario: str
    params: tuple[Param, ...]
    controller: str | None = None
    overrides: tuple[str, ...] = ()
    draws: tuple[int, int] = DEFAULT_TUNING_DRAWS
    popsize: int = 8
    generations: int = 10
    sigma0: float = 0.25
    seed: int = 1
    objective: Objective = Objective()
    x0: tuple[float, ...] | None = None
    include_start: bool = False

    def __post_init__(self) -> None:
        if not self.params:
            raise TuneError("give at least one --param KEY=LOW:HIGH")
        keys = [p.key for p in self.params]
        if len(set(keys)) != len(keys):
            raise TuneError(f"--param: a key given twice ({', '.join(keys)})")
        a, b = self.draws
        if not (0 <= a < b):
            raise TuneError(f"--draws {a}:{b}: need 0 <= START < STOP")
        if self.popsize < 2:
            raise TuneError(f"--popsize {self.popsize}: must be >= 2")
        if self.generations < 1:
            raise TuneError(f"--generations {self.generations}: must be >= 1")
        if not (0 < self.sigma0 <= 1):
            raise TuneError(f"--sigma0 {self.sigma0!r}: must be in (0, 1]")

    def to_json(self) -> dict[str, Any]:
        """A JSON-able dict (``tune.json``)."""
        d = dataclasses.asdict(self)
        d["params"] = [dataclasses.asdict(p) for p in self.params]
        return json.loads(json.dumps(d))

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> TuneSetup:
        """The setup from :meth:`to_json`'s dict."""
        d = dict(d)
        d["params"] = tuple(Param(**p) for p in d["params"])
        d["objective"] = Objective(**d["objective"])  # scales: a list in JSON, a tuple here
        d["overrides"] = tuple(d["overrides"])
        d["draws"] = tuple(d["draws"])
        d["x0"] = None if d.get("x0") is None else tuple(d["x0"])
        return cls(**d)

    def key(self) -> dict[str, Any]:
        """What a resume must match (:meth:`to_json` without ``generations``, defaults omitted)."""
        d = self.to_json()
        d.pop("generations")
        if not d["include_start"]:
            d.pop("include_start")
        return d


# ------------------------------------------------------------------------------------------
# the runs of a candidate


def slot_of(settings: Mapping[str, Any]) -> str:
    """Where a depth controller sits: ``controller.depth`` in a composite, else ``controller``."""
    return "controller.depth" if settings["controller"].get("name") == "composite" else "controller"


def controller_overrides(slot: str, name: str) -> list[str]:
    """``--set`` overrides that fly the registered controller ``name`` in ``slot`` on its defaults.

    Naming another controller drops the keys it does not have; passing through ``constant`` first
    drops the scenario's gains that the new one shares: it starts from its own defaults.

    Raises:
        TuneError: no controller of that name is registered.
    """
    reg = default_registry()
    try:
        cls = reg.get(name)
    except Exception:
        raise TuneError(f"--controller {name!r}: no such registered controller") from None
    st = cls.settings_class().sample_time
    return [f"{slot}.name=constant", f"{slot}.name={name}", f"{slot}.sample_time={st!r}"]


def base_overrides(setup: TuneSetup) -> list[str]:
    """The scenario's overrides with the controller switch (without the searched values)."""
    out = list(setup.overrides)
    if setup.controller is not None:
        sc = load_scenario(find_scenario(setup.scenario), out)
        out += controller_overrides(slot_of(sc.settings), setup.controller)
    return out + ["logging.timeseries=false"]


def run_specs(scenario: str, overrides: Sequence[str], draws: tuple[int, int]) -> list[sweep_lib.RunSpec]:
    """The runs ``draws`` [start, stop) of the scenario with ``overrides``.

    A sweep's draw i is the same run whatever the sweep's size (each draw has its own generator):
    the sweep is extended to ``stop`` draws and cut to ``start:stop``. A scenario without a sweep
    is one run: only draws (0, 1).

    Raises:
        TuneError: draws a single-run scenario does not have.
        ScenarioError: a bad override (the message names it).
    """
    sc = load_scenario(find_scenario(scenario), list(overrides))
    a, b = draws
    if sc.sweep is None:
        if (a, b) != (0, 1):
            raise TuneError(f"--draws {a}:{b}: scenario {sc.name} is one run (no [sweep]); use 0:1")
        return [sweep_lib.single_run(sc)]
    if sc.sweep["grid"]:
        raise TuneError(f"scenario {sc.name}: its sweep has a grid; tune over a Monte Carlo (sweep.random)")
    sc = dataclasses.replace(sc, sweep={**sc.sweep, "runs": b})
    return sweep_lib.expand(sc, max_runs=max(b, sweep_lib.DEFAULT_MAX_RUNS))[a:b]


def candidate_overrides(setup: TuneSetup, values: Sequence[float]) -> list[str]:
    """The ``--set`` overrides of a candidate's setting values (``repr``: exact floats)."""
    return [f"{p.key}={float(v)!r}" for p, v in zip(setup.params, values)]


def scenario_values(setup: TuneSetup) -> list[float]:
    """The searched settings' values in the scenario (with the controller switch), per param.

    Raises:
        TuneError: a key that the scenario's resolved settings do not hold as a number.
    """
    sc = load_scenario(find_scenario(setup.scenario), base_overrides(setup))
    out = []
    for p in setup.params:
        node: Any = sc.settings
        for part in p.key.split("."):
            if not isinstance(node, Mapping) or part not in node:
                raise TuneError(f"--param {p.key}: scenario {sc.name} has no setting {p.key}")
            node = node[part]
        if isinstance(node, bool) or not isinstance(node, (int, float)):
            raise TuneError(f"--param {p.key}: {node!r} is not a number")
        out.append(float(node))
    return out


# ------------------------------------------------------------------------------------------
# the search

#: evaluate(generation, candidates' setting values) -> (scores, verdict counts per candidate)
Evaluator = Callable[[int, list[list[float]]], tuple[list[float], list[dict[str, int]]]]


def fly(
    setup: TuneSetup,
    specs_of: Callable[[Sequence[float]], list[sweep_lib.RunSpec]],
    folder: pathlib.Path,
    candidates: list[list[float]],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    engine: str = "batch",
) -> tuple[list[float], list[dict[str, int]], list[list[dict[str, Any]]]]:
    """Flies every candidate's runs as one list on :func:`~auv_env.runs.batch.run_many`.

    Returns:
        (score per candidate, verdict counts per candidate, summaries per candidate).
    """
    per: list[list[sweep_lib.RunSpec]] = [specs_of(v) for v in candidates]
    unique: dict[str, sweep_lib.RunSpec] = {}
    for specs in per:
        for s in specs:
            unique.setdefault(s.run_id, s)
    todo = list(unique.values())
    report = batch.run_many(
        todo,
        folder,
        workers=workers,
        scheduler=scheduler,
        progress=False,
        engine=engine,
        batch_size=len(todo),
    )
    by_id = {s["run_id"]: s for s in report.summaries}
    scores, counts, sums = [], [], []
    for specs in per:
        ss = [by_id[s.run_id] for s in specs]
        sums.append(ss)
        scores.append(setup.objective.of(ss))
        c: dict[str, int] = {}
        for s in ss:
            c[str(s.get("verdict"))] = c.get(str(s.get("verdict")), 0) + 1
        counts.append(c)
    return scores, counts, sums


def _write_history(path: pathlib.Path, rows: list[dict[str, Any]]) -> None:
    import pyarrow as pa  # noqa: PLC0415 (kept with the other writers of Parquet: pyarrow is heavy)

    files.atomic_write_parquet(path, pa.Table.from_pylist(rows))


def _read_history(path: pathlib.Path) -> list[dict[str, Any]]:
    import pyarrow.parquet as pq  # noqa: PLC0415 (pyarrow is heavy)

    return pq.read_table(path).to_pylist() if path.is_file() else []


def _new_es(setup: TuneSetup, x0: Sequence[float]) -> Any:
    import cma  # noqa: PLC0415 (the optional dependency of the `tune` extra)

    rng = np.random.default_rng(setup.seed)

    def randn(*shape: int) -> np.ndarray:  # CMA-ES's samples from a generator of its own
        return rng.standard_normal(shape)

    opts = {
        "bounds": [0.0, 1.0],
        "popsize": setup.popsize,
        "randn": randn,
        "verbose": -9,
        "maxstd": math.inf,  # cma 4.x: its default cap (maxstd_boundrange) raises in one dimension
        "tolx": 0.0,
        "tolstagnation": 10**9,
    }
    return cma.CMAEvolutionStrategy(list(x0), setup.sigma0, opts)


@dataclasses.dataclass
class TuneResult:
    """What a tuning found.

    Attributes:
        best: the best candidate's setting per key.
        score: its score.
        generation: the generation it came from.
        history: one dict per candidate flown (``history.parquet``'s rows).
        folder: the output folder.
    """

    best: dict[str, float]
    score: float
    generation: int
    history: list[dict[str, Any]]
    folder: pathlib.Path


def tune(
    setup: TuneSetup,
    out: str | pathlib.Path,
    *,
    evaluate: Evaluator | None = None,
    progress: Callable[[str], None] | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    engine: str = "batch",
    stop_after: int | None = None,
) -> TuneResult:
    """Runs (or resumes) a tuning; writes its outputs into ``out``.

    Args:
        setup: what to tune.
        out: the output folder (a folder holding another setup's ``tune.json`` is refused).
        evaluate: scores the candidates of a generation (default: their runs flown on the batch
            engine, :func:`fly`); a test passes a closed-form objective through the same search.
        progress: called with one line per generation (generation, best, verdict counts, time).
        workers: local worker processes (default: one per core).
        scheduler: a Dask scheduler's address.
        engine: ``batch`` or ``pool`` (:func:`~auv_env.runs.batch.run_many`).
        stop_after: stop after this many generations in this call (an interruption, for tests).

    Raises:
        TuneError: a folder of another tuning, a key the scenario lacks, or a replay that does not
            match the stored history.
    """
    folder = pathlib.Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    meta = folder / "tune.json"
    if meta.is_file():
        old = TuneSetup.from_json(json.loads(meta.read_text())).key()
        new = setup.key()
        if old != new:
            differ = sorted(k for k in new if old.get(k) != new[k])
            raise TuneError(
                f"{folder}: holds a tuning of other settings ({', '.join(differ)} differ from its "
                "tune.json); use another --out"
            )
    files.atomic_write_json(meta, setup.to_json())  # more generations continue the same search
    if evaluate is None:
        base = base_overrides(setup)
        x0 = setup.x0 or tuple(p.unit(v) for p, v in zip(setup.params, scenario_values(setup)))

        def specs_of(values: Sequence[float]) -> list[sweep_lib.RunSpec]:
            return run_specs(setup.scenario, [*base, *candidate_overrides(setup, values)], setup.draws)

        def evaluate(g: int, cands: list[list[float]]) -> tuple[list[float], list[dict[str, int]]]:
            scores, counts, _ = fly(
                setup,
                specs_of,
                folder / "runs" / f"gen_{g:04d}",
                cands,
                workers=workers,
                scheduler=scheduler,
                engine=engine,
            )
            return scores, counts

    else:
        x0 = setup.x0 or (0.5,) * len(setup.params)
    hist_path = folder / "history.parquet"
    history = _read_history(hist_path)
    es = _new_es(setup, x0)
    flown = 0
    for g in range(setup.generations):
        if g == 0 and setup.include_start:
            es.inject([list(x0)], force=True)
        X = [np.asarray(x, float) for x in es.ask()]
        rows = [r for r in history if r["generation"] == g]
        if rows:  # a finished generation: replayed
            rows.sort(key=lambda r: r["candidate"])
            stored = np.array([[r[f"u:{p.key}"] for p in setup.params] for r in rows])
            if len(rows) != len(X) or not np.array_equal(stored, np.array(X)):
                raise TuneError(
                    f"{folder}: history.parquet does not replay (generation {g}); use another --out"
                )
            es.tell(X, [r["score"] for r in rows])
            continue
        if stop_after is not None and flown >= stop_after:
            break
        t0 = time.perf_counter()
        values = [[p.value(u) for p, u in zip(setup.params, x)] for x in X]
        scores, counts = evaluate(g, values)
        sigma = float(es.sigma)
        es.tell(X, scores)
        for i, (x, v, s, c) in enumerate(zip(X, values, scores, counts)):
            row: dict[str, Any] = {"generation": g, "candidate": i, "score": float(s)}
            row.update({p.key: float(val) for p, val in zip(setup.params, v)})
            row.update({f"u:{p.key}": float(u) for p, u in zip(setup.params, x)})
            row.update(verdicts=json.dumps(c, sort_keys=True), sigma=sigma, wall_s=time.perf_counter() - t0)
            history.append(row)
        _write_history(hist_path, history)
        flown += 1
        best = min(history, key=lambda r: r["score"])
        if all(p.key.startswith("controller.") for p in setup.params):  # scenario keys: a table
            write_best(folder / "best.toml", setup, best)
        convergence_figure(history, folder / "convergence.png", setup)
        if progress is not None:
            tot: dict[str, int] = {}
            for c in counts:
                for k, n in c.items():
                    tot[k] = tot.get(k, 0) + n
            verdicts = ", ".join(f"{k} {n}" for k, n in sorted(tot.items()))
            shown = ", ".join(f"{p.key}={best[p.key]:.4g}" for p in setup.params[:4])
            if len(setup.params) > 4:
                shown += f", ... ({len(setup.params)} settings)"
            progress(
                f"generation {g + 1}/{setup.generations}: best of generation {min(scores):.4g}, best "
                f"{best['score']:.4g} ({shown}); "
                f"runs: {verdicts}; {time.perf_counter() - t0:.1f} s"
            )
    if not history:
        raise TuneError(f"{folder}: no generation flown")
    best = min(history, key=lambda r: r["score"])
    return TuneResult(
        {p.key: float(best[p.key]) for p in setup.params},
        float(best["score"]),
        int(best["generation"]),
        history,
        folder,
    )


# ------------------------------------------------------------------------------------------
# outputs


def best_table(setup: TuneSetup, best: Mapping[str, Any]) -> str:
    """The best settings as TOML: one table per scenario table, the controller's name with its gains."""
    tables: dict[str, list[str]] = {}
    if setup.controller is not None:
        slot = setup.params[0].key.rsplit(".", 1)[0]
        tables.setdefault(slot, []).append(f'name = "{setup.controller}"')
    for p in setup.params:
        table, key = p.key.rsplit(".", 1)
        tables.setdefault(table, []).append(f"{key} = {float(best[p.key])!r}")
    a, b = setup.draws
    head = (
        f"# auv tune {setup.scenario}: score {float(best['score']):.6g} = {setup.objective.describe()}, "
        f"over draws {a}-{b - 1} (generation {int(best['generation']) + 1})"
    )
    body = "\n\n".join(f"[{t}]\n" + "\n".join(lines) for t, lines in tables.items())
    return f"{head}\n{body}\n"


def write_best(path: pathlib.Path, setup: TuneSetup, best: Mapping[str, Any]) -> pathlib.Path:
    """Writes :func:`best_table` to ``path`` (atomically)."""
    return files.atomic_write_bytes(path, best_table(setup, best).encode())


def convergence_figure(
    history: Sequence[Mapping[str, Any]], path: pathlib.Path, setup: TuneSetup
) -> pathlib.Path:
    """Every candidate's score, each generation's best and the best so far, per generation."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: PLC0415 (matplotlib is heavy)
    from matplotlib.figure import Figure  # noqa: PLC0415
    from matplotlib.ticker import MaxNLocator  # noqa: PLC0415

    g = np.array([r["generation"] for r in history]) + 1
    s = np.array([r["score"] for r in history])
    gens = np.unique(g)
    gen_best = np.array([s[g == k].min() for k in gens])
    fig = Figure(figsize=(6.4, 3.6))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    ax.scatter(g, s, s=10, color="0.6", label="candidates")
    ax.plot(gens, gen_best, "o-", color="tab:blue", label="best of generation")
    ax.plot(gens, np.minimum.accumulate(gen_best), "-", color="tab:red", lw=2, label="best so far")
    if np.all(s > 0) and s.max() / s.min() > 20:
        ax.set_yscale("log")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("generation")
    scaled = " / scale" if setup.objective.scales is not None else ""
    ax.set_ylabel(f"score: {setup.objective.metric}{scaled} + penalties")
    names = [p.key.rsplit(".", 1)[-1] for p in setup.params]
    what = ", ".join(names) if len(names) <= 4 else f"{len(names)} settings"
    runs = setup.scenario.split("+")
    where = setup.scenario if len(runs) <= 3 else f"{runs[0]} + {len(runs) - 1} more"
    ax.set_title(f"{where}: {what}", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return files.write_png(fig, path, dpi=110)


def evaluate_settings(
    setup: TuneSetup,
    values: Mapping[str, float] | None,
    draws: tuple[int, int],
    folder: pathlib.Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
) -> dict[str, Any]:
    """Flies settings (None: the scenario's own, with the controller switch) on ``draws``.

    Returns:
        ``score``, ``mean`` of the metric, per-run ``runs`` (metric, verdict), verdict ``counts``.

    Raises:
        TuneError: evaluation draws that overlap the tuning draws.
    """
    a, b = draws
    ta, tb = setup.draws
    if a < tb and ta < b and (a, b) != (0, 1):
        raise TuneError(f"--evaluate {a}:{b}: overlaps the tuning draws {ta}:{tb}; keep them apart")
    over = base_overrides(setup)
    if values is not None:
        over += [f"{k}={float(v)!r}" for k, v in values.items()]
    specs = run_specs(setup.scenario, over, draws)
    report = batch.run_many(
        specs, folder, workers=workers, scheduler=scheduler, progress=False, batch_size=len(specs)
    )
    by_id = {s["run_id"]: s for s in report.summaries}
    ss = [by_id[s.run_id] for s in specs]
    m = setup.objective.metric
    runs = [
        {"draw": a + i, m: s.get("metrics", {}).get(m), "verdict": s.get("verdict")} for i, s in enumerate(ss)
    ]
    counts: dict[str, int] = {}
    for r in runs:
        counts[str(r["verdict"])] = counts.get(str(r["verdict"]), 0) + 1
    finite = [r[m] for r in runs if isinstance(r[m], (int, float)) and math.isfinite(r[m])]
    return {
        "draws": [a, b],
        "score": setup.objective.of(ss),
        "mean": float(np.mean(finite)) if finite else math.nan,
        "counts": counts,
        "runs": runs,
    }
