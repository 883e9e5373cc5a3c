"""The leaderboard: every depth controller on a fixed benchmark set, each RMS against the scenario's bound.

``auv leaderboard`` (or ``python -m auv_env.analysis.leaderboard``) runs every shipped depth controller on
:data:`BENCHMARKS`, computes each benchmark's tracking bound (:mod:`auv_env.analysis.bound`), keeps the
numbers in ``docs/leaderboard/results.json`` and writes ``docs/leaderboard.md`` and its figures.
``auv leaderboard --add NAME [--set KEY=VALUE ...]`` runs one more controller (a third-party one
registered under the ``auv_testbed.controllers`` entry point, see :mod:`controllers.registry`) on
the same set and adds its rows to the same table.

The benchmark set is a list: a new scenario (e.g. the wave scenarios of the issue "The sea around
the vehicle", once they exist) is added with one :class:`Benchmark` line.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import math
import pathlib
import sys
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from auv_env.core import paths
from auv_env.core.files import atomic_write_json, atomic_write_parquet, write_png
from auv_env.runs import batch, outputs
from auv_env.scenario import build
from auv_env.scenario import sweep as sweep_lib
from auv_env.scenario.errors import ScenarioError
from auv_env.scenario.load import load_scenario
from auv_env.task import verdict
from auv_env.task.verdict import VERDICTS
from controllers.nmpc_depth import solve_time_summary
from controllers.registry import default_registry

#: the shipped depth controllers, in table order
CONTROLLERS = ("atsmc_ndo", "smc", "pid_depth", "atsmc_ndo_sat", "nmpc_depth")


@dataclasses.dataclass(frozen=True)
class Benchmark:
    """One scenario of the benchmark set.

    Attributes:
        key: identifier (results, file names).
        label: what it is, for the table.
        scenario: file name in ``scenarios/``.
        slot: the scenario key of the depth controller (``controller`` or ``controller.depth``).
        runs: for a scenario with a sweep, how many of its runs (None: one run, the file as it is).
        overrides: ``--set`` style overrides applied first.
        bound: whether ``auv bound`` applies (False: the vertical-plane model lacks the scenario's
            physics, so the rows have no bound).
        sea: the scenario has a free surface and waves: the bound (the vertical-plane model with
            the waves, valid while the hull is under water) bounds only the runs that stay
            submerged, so RMS / bound is shown only for those.
    """

    key: str
    label: str
    scenario: str
    slot: str = "controller.depth"
    runs: int | None = None
    overrides: tuple[str, ...] = ()
    bound: bool = True
    sea: bool = False


#: the fixed benchmark set
BENCHMARKS: list[Benchmark] = [
    Benchmark(
        "paper_reduced",
        "the paper's task on the reduced plant (eq. 2), unlimited fins",
        "paper_case1.toml",
        slot="controller",
    ),
    Benchmark(
        "paper_6dof_speed",
        "the paper's task on the 6-DOF plant, +-13.6 deg fins, speed loop",
        "paper_case1_6dof_limited.toml",
    ),
    Benchmark(
        "paper_6dof_thrust",
        "the paper's task on the 6-DOF plant, +-13.6 deg fins, constant thrust",
        "study_case2_limited.toml",
    ),
    Benchmark(
        "monte_carlo",
        "Monte Carlo over D_out amplitudes/phases and currents (6-DOF, real fins)",
        "monte_carlo_disturbance.toml",
        runs=16,
    ),
    Benchmark(
        "waves_depth_hold",
        "depth hold at 5 m under regular following-sea waves (H = 2 m, T = 6 s; 6-DOF, real fins)",
        "waves_depth_hold.toml",
        sea=True,
    ),
    Benchmark(
        "near_surface_transit",
        "transit at 2 m under an irregular sea (JONSWAP H_s = 1 m, T_p = 6 s; 6-DOF, real fins)",
        "near_surface_transit.toml",
        sea=True,
    ),
    Benchmark(
        "monte_carlo_waves",
        "Monte Carlo over wave seeds of the near-surface transit (6-DOF, real fins)",
        "monte_carlo_waves.toml",
        runs=16,
        sea=True,
    ),
]

#: why a benchmark has no bound (shown on the page)
NO_BOUND_REASON = "No bound: the vertical-plane model of `auv bound` lacks this scenario's physics."
#: what the bound of a wave benchmark bounds (shown on the page)
SEA_NOTE = (
    "The bound's model (the vertical-plane model with the waves, [bound.md](bound.md#waves)) holds "
    "while the whole hull is under water, and the optimum keeps the hull's top below the wave "
    "surface: it bounds the runs that stay fully submerged. RMS / bound is shown only for rows "
    "whose runs did (no `surfaced` verdict: the hull top below the surface at every logged sample); "
    "`(surfaced)` otherwise."
)


# ------------------------------------------------------------------------------------------


def _controller_overrides(bench: Benchmark, name: str, extra: Sequence[str]) -> list[str]:

    cls = default_registry().get(name)
    st = cls.settings_class().sample_time
    # naming another controller drops the keys it does not have; passing through "constant" first
    # drops the scenario's gains that the new controller shares (k1, k2, ...): it runs on its defaults
    out = [f"{bench.slot}.name=constant", f"{bench.slot}.name={name}", f"{bench.slot}.sample_time={st!r}"]
    if any(f.name == "log_solve_time" for f in dataclasses.fields(cls.settings_class)):
        out.append(f"{bench.slot}.log_solve_time=true")
    return out + [f"{bench.slot}.{e}" for e in extra]


def benchmark_specs(bench: Benchmark, overrides: Sequence[str] = ()) -> list[Any]:
    """The runs of ``bench`` with a sweep (its first ``runs``), with ``overrides``, as sweep specs."""
    sc = load_scenario(paths.scenarios_dir() / bench.scenario, [*bench.overrides, *overrides])
    return sweep_lib.expand(sc)[: bench.runs]


def benchmark_settings(bench: Benchmark, overrides: Sequence[str] = ()) -> list[dict[str, Any]]:
    """The resolved settings of each run of ``bench`` (its sweep's first ``runs``), with ``overrides``."""
    if bench.runs is None:
        sc = load_scenario(paths.scenarios_dir() / bench.scenario, [*bench.overrides, *overrides])
        return [copy.deepcopy(sc.settings)]
    return [spec.settings for spec in benchmark_specs(bench, overrides)]


#: the run metrics a row keeps
METRIC_KEYS = (
    "rms_depth_error",
    "max_depth_error",
    "control_effort",
    "saturation_fraction",
    "chattering_index",
    "max_abs_delta_s",
)

#: the benchmark whose time series are kept for the figures
FIGURE_BENCHMARK = "paper_6dof_speed"
#: the wave benchmark whose time series are kept for its figure (the bounds against the controllers)
WAVE_FIGURE_BENCHMARK = "waves_depth_hold"
_SERIES = ("t", "z", "z_ref", "delta_s", "theta")


def series_dir(results_file: pathlib.Path) -> pathlib.Path:
    """Where the figures' time series live (next to the results file)."""
    return results_file.parent / "series"


def _save_series(columns: Mapping[str, np.ndarray], path: pathlib.Path) -> None:
    import pyarrow as pa

    path.parent.mkdir(parents=True, exist_ok=True)
    cols = {k: np.asarray(columns[k], dtype=np.float32) for k in _SERIES if k in columns}
    atomic_write_parquet(path, pa.table(cols))


def run_one(settings: Mapping[str, Any], keep: pathlib.Path | None = None) -> dict[str, Any]:
    """One run: its metrics, verdict, wall time and real-time factor (and NMPC solve times).

    Args:
        settings: the resolved scenario.
        keep: write the run's depth, reference, fin and pitch series here (Parquet) if given.
    """
    result = build.run(settings)
    if keep is not None:
        _save_series(result.columns, keep)
    return _row(
        settings, result.status, result.columns, result.metrics, result.wall_time_s, result.real_time_factor
    )


def _row(
    settings: Mapping[str, Any],
    status: str,
    c: Mapping[str, np.ndarray] | None,
    m: Mapping[str, Any],
    wall: float | None,
    rtf: float | None,
) -> dict[str, Any]:
    """A run's row: the verdict of :mod:`auv_env.task.verdict`, its metrics, wall time and solve times."""
    ok = status == "ok" and c is not None
    facts = verdict.facts(c, settings) if ok else {"max_abs_pitch": math.nan}
    return {
        "status": status,
        "verdict": verdict.judge(status, c if ok else None, settings),
        "max_abs_theta": facts["max_abs_pitch"],  # over t >= the verdict's t_start (10 s)
        "wall_time_s": math.nan if wall is None else wall,
        "real_time_factor": math.nan if rtf is None else rtf,
        **{k: m.get(k, math.nan) for k in METRIC_KEYS},
        **solve_time_summary(c if c is not None else {}),
        **sea_facts(c if ok else None),
    }


def sea_facts(c: Mapping[str, np.ndarray] | None) -> dict[str, float]:
    """Did the run stay fully submerged: the least ``env.submerged_fraction``, the largest ``env.hull_top``.

    Both over every logged sample (NaN where the run logs no sea columns, e.g. a plant without a
    free surface). A run stayed submerged when the first is 1 and the second is below 0 [m].
    """
    out = {"min_submerged_fraction": math.nan, "max_hull_top": math.nan}
    if c is not None and "env.submerged_fraction" in c and len(c["env.submerged_fraction"]):
        out["min_submerged_fraction"] = float(np.min(c["env.submerged_fraction"]))
    if c is not None and "env.hull_top" in c and len(c["env.hull_top"]):
        out["max_hull_top"] = float(np.max(c["env.hull_top"]))
    return out


def run_sweep(
    specs: Sequence[Any], workers: int | None = None, run_timeout: float | None = None
) -> list[dict[str, Any]]:
    """The rows of the runs of a sweep, run by the sweep engine (:func:`auv_env.runs.batch.run_many`).

    The runs go to a temporary folder on the engine's workers (one per core by default), as
    ``auv sweep`` runs them; each row is read back from the run's ``summary.json`` and time series.
    ``run_timeout``: every run's wall-clock limit [s] (default: the engine's, from its predicted
    cost); a run past it fails (``diverged``, its error kept in the row).
    """
    import tempfile

    with tempfile.TemporaryDirectory(prefix="leaderboard-") as tmp:
        batch.run_many(list(specs), tmp, workers=workers, progress=False, run_timeout=run_timeout)
        rows = []
        for spec in specs:
            d = outputs.run_dir(tmp, spec.run_id)
            summ = json.loads((d / outputs.SUMMARY).read_text())
            cols = outputs.read_timeseries(d) if (d / outputs.TIMESERIES).exists() else None
            m = {k: _from_json(v) for k, v in (summ.get("metrics") or {}).items()}
            m = {k: m.get(k, math.nan) for k in METRIC_KEYS}
            row = _row(
                spec.settings,
                summ["status"],
                cols,
                m,
                _from_json(summ.get("wall_time_s")),
                _from_json(summ.get("real_time_factor")),
            )
            if summ["status"] != "ok":
                row["error"] = str(summ.get("error"))
            rows.append(row)
    return rows


def run_benchmark(
    bench: Benchmark,
    name: str,
    extra: Sequence[str] = (),
    keep: pathlib.Path | None = None,
    workers: int | None = None,
    run_timeout: float | None = None,
) -> dict[str, Any]:
    """Every run of ``bench`` with depth controller ``name``; the mean of each number over the runs.

    ``keep``: a folder for the time series of a one-run benchmark (``<name>.parquet``);
    ``workers``: the sweep engine's worker processes for a benchmark of several runs.
    """
    over = _controller_overrides(bench, name, extra)
    if bench.runs is None:
        runs = [run_one(benchmark_settings(bench, over)[0], keep / f"{name}.parquet" if keep else None)]
    else:  # a sweep: on the sweep engine's workers
        runs = run_sweep(benchmark_specs(bench, over), workers, run_timeout)
    out: dict[str, Any] = {"runs": len(runs)}
    for k in runs[0]:
        if k in ("status", "verdict", "error"):
            continue
        vals = np.array([r[k] for r in runs], dtype=float)
        out[k] = float(np.mean(vals))
        if len(runs) > 1 and k in ("rms_depth_error", "max_depth_error"):
            out[k + "_worst"] = float(np.max(vals))
    verdicts = [r["verdict"] for r in runs]
    out["verdict"] = verdicts[0] if len(runs) == 1 else verdict_counts(verdicts)
    out["per_run_rms"] = [r["rms_depth_error"] for r in runs]
    # the sea: the worst over the runs, and each run's "stayed fully submerged" (None: not logged)
    fr = np.array([r["min_submerged_fraction"] for r in runs], dtype=float)
    top = np.array([r["max_hull_top"] for r in runs], dtype=float)
    out["min_submerged_fraction"] = float(np.min(fr))
    out["max_hull_top"] = float(np.max(top))
    out["per_run_submerged"] = [
        None if not (math.isfinite(f) and math.isfinite(h)) else bool(f == 1.0 and h < 0.0)
        for f, h in zip(fr, top)
    ]
    errors = sorted({r["error"] for r in runs if "error" in r})
    if errors:
        out["errors"] = errors
    return out


def verdict_counts(verdicts: Sequence[str]) -> str:
    """``"12/16 controlled"``, then the other verdicts that occur, e.g. ``", 4 surfaced"``."""
    n = len(verdicts)
    text = f"{verdicts.count('controlled')}/{n} controlled"
    return text + "".join(f", {verdicts.count(v)} {v}" for v in VERDICTS[1:] if v in verdicts)


def flown_trajectory(bench: Benchmark, name: str, draw: int) -> dict[str, np.ndarray]:
    """The trajectory controller ``name`` flies on draw ``draw`` of ``bench``: a start for the bound's NLP.

    The columns :func:`auv_env.analysis.bound.warm_start` takes (``t``, the plane states, ``x_n``,
    the applied fin and thrust), from the same run the row holds (same settings, same seed).
    """
    settings = benchmark_settings(bench, _controller_overrides(bench, name, ()))[draw]
    c = build.run(settings).columns
    out = {k: np.asarray(c[k], dtype=float) for k in ("t", "u", "w", "q", "z", "theta", "delta_s")}
    out["x_n"] = np.asarray(c["x"], dtype=float)
    out["thrust"] = np.asarray(c["thrust"], dtype=float) if "thrust" in c else np.zeros_like(out["t"])
    return out


def best_row(rows: Mapping[str, Mapping[str, Any]] | None, draw: int, sea: bool = False) -> str | None:
    """The controller whose row has the least RMS depth error on draw ``draw`` (a sea: of those submerged)."""
    best, best_rms = None, math.inf
    for name, row in (rows or {}).items():
        per = row.get("per_run_rms") or [row.get("rms_depth_error", math.nan)]
        if draw < len(per) and math.isfinite(per[draw]) and per[draw] < best_rms:
            if sea and not _draw_submerged(row, draw):
                continue
            best, best_rms = name, per[draw]
    return best


def _least_of(first: Any, other: Any) -> Any:
    """The better of two bound solves: a successful one, then the lower optimal cost."""
    if other is None or not other.solver["success"]:
        return first
    if not first.solver["success"] or other.cost < first.cost:
        return other
    return first


def bound_benchmark(
    bench: Benchmark,
    keep: pathlib.Path | None = None,
    progress: Callable[[dict[str, Any]], None] | None = None,
    rows: Mapping[str, Mapping[str, Any]] | None = None,
) -> dict[str, Any]:
    """The bound of each run of ``bench`` and its fin-only bound: the mean RMS, and the per-run values.

    Every draw is solved with the thrust free and with the thrust held at X_prop (the fin alone,
    on the 6-DOF plant), on one NLP (:class:`auv_env.analysis.bound.SolverCache`: the draws differ in
    parameters and bounds only), compiled (``BoundOptions.jit``) for a calm benchmark of several
    runs (each wave seed is another model: another NLP).

    The NLP is not convex and IPOPT can stop at a local optimum: with ``rows`` (the stored rows of
    the benchmark), each draw is also solved from the flown trajectory of the row best on that draw
    (:func:`best_row`, :func:`flown_trajectory`), and the solve of least cost is kept (its start is
    recorded in ``per_run_start``).

    ``keep``: a folder for the first run's optimal series (``bound.parquet``, and
    ``bound_fin.parquet`` for a sea benchmark); ``progress``: called with the bound over the runs
    solved so far after each run (a long Monte Carlo keeps its first draws if stopped).
    """
    # CasADi: the bound's NLP loads only when a bound is solved
    from auv_env.analysis import bound

    cache = bound.SolverCache()
    # compile a calm Monte Carlo's NLP (once, 1-2 min: then 5-9x faster iterations); a sea is a
    # constant of the wave model, so each seed would compile its own (12 MB of C): not worth it
    free = bound.BoundOptions(jit=bench.runs is not None and bench.runs > 1 and not bench.sea)
    nominal = dataclasses.replace(free, thrust="nominal")
    rows = []
    for i, s in enumerate(benchmark_settings(bench)):
        r = bound.compute_bound(s, free, cache=cache)
        start = r.solver["warm_start"]
        name = best_row(rows, i, bench.sea)
        if name is not None:
            other = bound.compute_bound(s, free, warm=flown_trajectory(bench, name, i), cache=cache)
            if _least_of(r, other) is other:
                r, start = other, f"{name}'s flown trajectory"
        if keep is not None and i == 0:
            _save_series(r.columns, keep / "bound.parquet")
        row = {
            "rms_depth_error": r.metrics["rms_depth_error"],
            "status": r.solver["status"],
            "max_depth_error": r.metrics["max_depth_error"],
            "cost": r.cost,
            "max_hull_top": r.metrics.get("max_hull_top", math.nan),
            "hull_constraint": r.solver.get("hull_constraint", ""),
            "wall_time_s": r.solver["wall_time_s"],
            "start": start,
        }
        if s["plant"]["kind"] == "mujoco6dof":  # the fin alone: the fair bound for a fin-only design
            nom = bound.compute_bound(s, nominal, cache=cache)
            # no bound where IPOPT found no history within the limits (e.g. every fin history with
            # the thrust held pitches beyond 60 deg: every fin-only run of the draw is lost)
            ok = bool(nom.solver["success"])
            row["rms_depth_error_nominal_thrust"] = nom.metrics["rms_depth_error"] if ok else math.nan
            row["status_nominal_thrust"] = nom.solver["status"]
            if keep is not None and bench.sea and i == 0:
                _save_series(nom.columns, keep / "bound_fin.parquet")
        rows.append(row)
        nom_txt = (
            f", fin only {row['rms_depth_error_nominal_thrust']:.4g} m"
            if "rms_depth_error_nominal_thrust" in row
            else ""
        )
        print(
            f"bound {bench.key} run {i}: {row['rms_depth_error']:.4g} m{nom_txt}, {row['status']}",
            flush=True,
        )
        if progress is not None:
            progress(_bound_summary(bench, rows))
    return _bound_summary(bench, rows)


def _bound_summary(bench: Benchmark, rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The bound over the solved runs ``rows``: mean RMS, per-run values, statuses (and the fin-only ones)."""
    out: dict[str, Any] = {
        "rms_depth_error": float(np.mean([r["rms_depth_error"] for r in rows])),
        "per_run_rms": [r["rms_depth_error"] for r in rows],
        "status": sorted({r["status"] for r in rows}),
        "runs": len(rows),
        "wall_time_s": [r["wall_time_s"] for r in rows],
    }
    if all("start" in r for r in rows):
        out["per_run_start"] = [r["start"] for r in rows]
    if bench.sea:
        out["max_hull_top"] = float(np.max([r["max_hull_top"] for r in rows]))
        out["hull_constraint"] = sorted({r["hull_constraint"] for r in rows})
    if all("rms_depth_error_nominal_thrust" in r for r in rows):
        per = [r["rms_depth_error_nominal_thrust"] for r in rows]
        out["rms_depth_error_nominal_thrust"] = float(np.mean(per))
        out["per_run_rms_nominal_thrust"] = per
        out["status_nominal_thrust"] = sorted({r["status_nominal_thrust"] for r in rows})
        out["per_run_status_nominal_thrust"] = [r["status_nominal_thrust"] for r in rows]
    return out


# ------------------------------------------------------------------------------------------
# results file and the markdown table


def results_path() -> pathlib.Path:
    """``docs/leaderboard/results.json`` of this checkout."""
    return paths.models_dir().parent / "docs" / "leaderboard" / "results.json"


class LeaderboardInputError(ValueError):
    """A bad option or file given to ``auv leaderboard`` (one line; exit status 2, nothing run or written)."""


def load_results(path: pathlib.Path | None = None, must_exist: bool = False) -> dict[str, Any]:
    """The stored results (empty tables if there are none and ``must_exist`` is false).

    Raises:
        LeaderboardInputError: the file is not a results file (not JSON, not ``{"bounds": {...},
            "runs": {...}}``), cannot be read, or is missing while ``must_exist``.
    """
    path = path or results_path()
    if not path.exists():
        if must_exist:
            raise LeaderboardInputError(f"{path}: no such results file")
        return {"bounds": {}, "runs": {}}
    try:
        data = json.loads(path.read_bytes())
    except OSError as e:
        raise LeaderboardInputError(f"{path}: cannot be read ({e.strerror or e})") from None
    except (ValueError, RecursionError) as e:
        raise LeaderboardInputError(f"{path}: not a results file (not JSON: {e})") from None
    if not (
        isinstance(data, dict)
        and isinstance(data.get("bounds", {}), dict)
        and isinstance(data.get("runs", {}), dict)
        and all(isinstance(rows, dict) for rows in data.get("runs", {}).values())
        and all(isinstance(b, dict) for b in data.get("bounds", {}).values())
    ):
        raise LeaderboardInputError(
            f'{path}: not a results file (expected {{"bounds": {{...}}, "runs": {{...}}}}, a table '
            "per benchmark)"
        )
    data.setdefault("bounds", {})
    data.setdefault("runs", {})
    return _from_json(data)


def _from_json(value: Any) -> Any:
    """Undoes :func:`auv_env.runs.to_json` for numbers: None -> NaN, "inf"/"-inf" -> +-inf."""
    if value is None:
        return math.nan
    if value in ("inf", "-inf"):
        return float(value)
    if isinstance(value, dict):
        return {k: _from_json(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_from_json(v) for v in value]
    return value


def _f(v: Any, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{digits}g}"


#: a bound below this [m] counts as about zero and gets no ratio (the reduced plant with unlimited
#: fins: 1e-3 m, any error can be removed); the waves_depth_hold bound, 6.8 mm, is above it
ABOUT_ZERO = 2e-3


def _ratio(rms: float, bound_rms: float | None) -> str:
    if bound_rms is None or not math.isfinite(rms) or not math.isfinite(bound_rms):
        return "-"
    if bound_rms < ABOUT_ZERO:
        return "(bound ~0)"
    return f"{rms / bound_rms:.2f}x"


def merge(results: dict[str, Any], other: Mapping[str, Any]) -> dict[str, Any]:
    """Adds ``other``'s bounds and rows to ``results``, benchmark by benchmark; ``other``'s win.

    A row of ``other`` replaces the row of the same (benchmark, controller). A bound of ``other``
    replaces the benchmark's bound, unless the two are the same bound over different numbers of
    draws (their per-run values agree, to 1e-6 relative, on the draws both have): then the merged
    bound takes the free-thrust part of the one over more draws and the fin-only part of the one
    with more fin-only draws (``other``'s on a tie), so a stale copy over fewer draws loses nothing
    and adds what it has more.
    """
    for key, b in other.get("bounds", {}).items():
        results["bounds"][key] = _merged_bound(results["bounds"].get(key), b)
    for key, rows in other.get("runs", {}).items():
        results["runs"].setdefault(key, {}).update(rows)
    return results


#: the fin-only part of a bound's summary (:func:`_bound_summary`); the rest is the free-thrust part
_NOMINAL_KEYS = (
    "rms_depth_error_nominal_thrust",
    "per_run_rms_nominal_thrust",
    "status_nominal_thrust",
    "per_run_status_nominal_thrust",
)


def _merged_bound(old: Mapping[str, Any] | None, new: Mapping[str, Any]) -> dict[str, Any]:
    """Bound ``new`` merged onto ``old`` (see :func:`merge`)."""

    def agree(per: str) -> bool:
        a, b = new.get(per) or [], (old or {}).get(per) or []
        k = min(len(a), len(b))
        return bool(np.allclose(a[:k], b[:k], rtol=1e-6, atol=0.0, equal_nan=True))

    if not old or not new.get("per_run_rms") or not old.get("per_run_rms"):
        return dict(new)
    if not (agree("per_run_rms") and agree("per_run_rms_nominal_thrust")):
        return dict(new)  # another computation (other code, other options): the later one
    longer = old if len(old["per_run_rms"]) > len(new["per_run_rms"]) else new
    out = {k: v for k, v in longer.items() if k not in _NOMINAL_KEYS}

    def n_nominal(b: Mapping[str, Any]) -> int:
        per = b.get("per_run_rms_nominal_thrust")
        return len(per) if per else (len(b["per_run_rms"]) if "rms_depth_error_nominal_thrust" in b else 0)

    nom = old if n_nominal(old) > n_nominal(new) else new
    out.update({k: nom[k] for k in _NOMINAL_KEYS if k in nom})
    return out


def matched(
    row: Mapping[str, Any], b: Mapping[str, Any] | None, which: str = "rms_depth_error"
) -> tuple[float, float | None]:
    """(row RMS, bound RMS) over the same runs: the first k of both, k the fewer of the two counts.

    A benchmark of several runs may hold rows and a bound over different numbers of its runs (a
    row added later, a bound computed on fewer draws): the ratio compares like with like. A draw
    whose bound is NaN (IPOPT found no solution, e.g. a fin-only bound) is left out of both.
    ``which``: the bound's ``"rms_depth_error"`` or its fin-only ``"rms_depth_error_nominal_thrust"``
    (per-run values under ``per_run_rms`` and ``per_run_rms_nominal_thrust``).
    """
    if not b or b.get(which) is None:
        return row["rms_depth_error"], None
    per = "per_run_rms" + which.removeprefix("rms_depth_error")
    r_runs, b_runs = row.get("per_run_rms"), b.get(per)
    if not r_runs or not b_runs:
        return row["rms_depth_error"], b[which]
    k = min(len(r_runs), len(b_runs))
    keep = [i for i in range(k) if math.isfinite(b_runs[i])]  # a draw without a bound is left out
    if len(r_runs) == len(b_runs) and len(keep) == k:
        return row["rms_depth_error"], b[which]
    if not keep:
        return row["rms_depth_error"], None
    return float(np.mean([r_runs[i] for i in keep])), float(np.mean([b_runs[i] for i in keep]))


def stayed_submerged(row: Mapping[str, Any], k: int | None = None) -> bool:
    """Whether the row's runs (its first ``k``) kept the whole hull under water.

    From each run's sea facts (``per_run_submerged``: least submerged fraction 1, largest hull top
    below 0) where the row has them; otherwise from its verdict (``surfaced`` when
    ``env.broached``, the hull top above the local surface, is 1 at some logged sample).
    """
    per = row.get("per_run_submerged")
    if per and all(v is not None for v in per[:k]):
        return all(per[:k])
    return "surfaced" not in str(row.get("verdict", ""))


def _draw_submerged(row: Mapping[str, Any], draw: int) -> bool:
    """Whether the row's run on draw ``draw`` kept the hull under water (as :func:`stayed_submerged`)."""
    per = row.get("per_run_submerged")
    if per and draw < len(per) and per[draw] is not None:
        return bool(per[draw])
    return "surfaced" not in str(row.get("verdict", ""))


class BoundViolation(ValueError):
    """A row beats its bound on a draw they share: the bound is not a bound (a local optimum)."""


def violations(results: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Every (benchmark, row, draw) whose RMS depth error is below the bound's on that draw.

    Over the draws a row and its bound share (the first k of both); on a sea benchmark only the
    draws the row flew fully submerged (the bound's model holds only there). Each entry:
    ``benchmark``, ``controller``, ``draw``, ``row_rms``, ``bound_rms`` [m].
    """
    out = []
    for bench in BENCHMARKS:
        b = results["bounds"].get(bench.key)
        if not b or not bench.bound:
            continue
        b_runs = b.get("per_run_rms") or [b.get("rms_depth_error", math.nan)]
        for name, row in results["runs"].get(bench.key, {}).items():
            r_runs = row.get("per_run_rms") or [row.get("rms_depth_error", math.nan)]
            for i in range(min(len(r_runs), len(b_runs))):
                r, bb = r_runs[i], b_runs[i]
                if not (math.isfinite(r) and math.isfinite(bb)) or r >= bb:
                    continue
                if bench.sea and not _draw_submerged(row, i):
                    continue
                out.append(
                    {"benchmark": bench.key, "controller": name, "draw": i, "row_rms": r, "bound_rms": bb}
                )
    return out


def violation_text(v: Mapping[str, Any]) -> str:
    """One line naming the row and the bound it beats."""
    ratio = v["row_rms"] / v["bound_rms"]
    return (
        f"{v['benchmark']}: row {v['controller']} beats the bound on draw {v['draw']} "
        f"(RMS {v['row_rms']:.6g} m < bound {v['bound_rms']:.6g} m, ratio {ratio:.3f}x)"
    )


def resolve_violations(results: dict[str, Any]) -> list[dict[str, Any]]:
    """Re-solves each beaten bound from the beating row's flown trajectory; the violations left.

    The re-solve replaces the draw's bound when it is lower (the least of the solves), and the
    bound's mean is recomputed; its start is recorded in ``per_run_start``.
    """
    # CasADi: the bound's NLP loads only when a bound is solved
    from auv_env.analysis import bound

    by_key = {b.key: b for b in BENCHMARKS}
    for v in violations(results):
        bench, i, name = by_key[v["benchmark"]], v["draw"], v["controller"]
        b = results["bounds"][bench.key]
        per = b.get("per_run_rms") or [b["rms_depth_error"]]
        if per[i] <= v["row_rms"]:  # an earlier re-solve of this draw already holds
            continue
        print(f"re-solving: {violation_text(v)}", flush=True)
        s = benchmark_settings(bench)[i]
        r = bound.compute_bound(s, bound.BoundOptions(), warm=flown_trajectory(bench, name, i))
        rms = r.metrics["rms_depth_error"]
        if r.solver["success"] and rms < per[i]:
            per = list(per)
            per[i] = rms
            b["per_run_rms"] = per
            b["rms_depth_error"] = float(np.mean(per))
            starts = list(b.get("per_run_start") or ["saturated cascaded PD"] * len(per))
            starts[i] = f"{name}'s flown trajectory"
            b["per_run_start"] = starts
    return violations(results)


def render(results: Mapping[str, Any]) -> str:
    """The leaderboard's markdown tables, one per benchmark.

    Raises:
        BoundViolation: a row beats its bound on a draw they share (:func:`violations`): the page
            would print a ratio below 1, so it is not written; the message names the rows and bounds.
    """
    beaten = violations(results)
    if beaten:
        raise BoundViolation(
            "the leaderboard does not publish a ratio below 1 (the bound's NLP stopped at a local "
            "optimum; `auv leaderboard --render` re-solves it from the row's flown trajectory): "
            + "; ".join(violation_text(v) for v in beaten)
        )
    lines: list[str] = []
    for bench in BENCHMARKS:
        rows = results["runs"].get(bench.key, {})
        b = results["bounds"].get(bench.key)
        n_runs = b.get("runs") if b else next(iter(rows.values()), {}).get("runs")
        lines += [f"### {bench.label}", ""]
        src = f"`scenarios/{bench.scenario}`"
        if bench.runs:
            counts = sorted({r.get("runs") for r in rows.values()} - {None})
            if b and bench.bound and counts != [b.get("runs")]:
                src += (
                    f": each row over the draws its verdict column counts ({' or '.join(map(str, counts))}), "
                    f"means; the bound over the first {b.get('runs')} draws, and RMS / bound over those "
                    "same draws"
                )
            else:
                src += f", its first {counts[-1] if counts else n_runs} draws (means)"
        if not rows and not b:
            lines += [
                "Not on this page yet: "
                f"`python3 -m auv_env.analysis.leaderboard --only {bench.key}` fills it.",
                "",
            ]
            continue
        if not bench.bound:
            b = None
        b_rms = b["rms_depth_error"] if b else None
        b_nom = b.get("rms_depth_error_nominal_thrust") if b else None
        nom_txt = (
            f"; with the thrust held at X_prop (the fin alone) {_f(b_nom)} m" if b_nom is not None else ""
        )
        per_nom = (b or {}).get("per_run_rms_nominal_thrust") or []
        no_nom = [i for i, v in enumerate(per_nom) if not math.isfinite(v)]
        if per_nom and b and len(per_nom) < (b.get("runs") or 0):
            nom_txt += f" over the first {len(per_nom)} draw{'s' if len(per_nom) > 1 else ''}"
        if no_nom:
            st = sorted({(b.get("per_run_status_nominal_thrust") or ["?"] * len(per_nom))[i] for i in no_nom})
            nom_txt = (
                f"; with the thrust held at X_prop (the fin alone) {_f(float(np.nanmean(per_nom)))} m "
                f"over {len(per_nom) - len(no_nom)} draws, none for draw {', '.join(map(str, no_nom))} "
                f"(IPOPT: {', '.join(st)}: no fin history with the thrust held stays within the limits "
                "and |pitch| <= 60 deg from t = 10 s, so every fin-only run of it is lost; RMS / fin-only "
                "bound compares the other draws)"
            )
        if bench.bound and not b:
            lines += [
                f"Scenario: {src}. Bound: not computed for this page "
                f"(`python3 -m auv_env.analysis.leaderboard --only {bench.key} --bounds-only` computes it).",
                "",
            ]
        elif bench.bound:
            lines += [
                f"Scenario: {src}. Bound (clairvoyant optimum, `auv bound`): "
                f"**{_f(b_rms)} m** RMS over t >= 10 s"
                + (f" ({', '.join(b['status'])})" if b else "")
                + nom_txt
                + ".",
                "",
            ]
        else:
            lines += [f"Scenario: {src}. {NO_BOUND_REASON}", ""]
        if bench.sea and b:
            lines += [SEA_NOTE, ""]
        lines += [
            "| controller | verdict | RMS e [m] | RMS / bound | RMS / fin-only bound | max e [m] "
            "| fin use int(delta_s^2) [rad^2 s] "
            "| saturated [%] | real-time factor | solve time mean/max [ms] |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        order = sorted(
            rows,
            key=lambda n: (
                rows[n]["rms_depth_error"] if math.isfinite(rows[n]["rms_depth_error"]) else math.inf
            ),
        )
        for name in order:
            r = rows[name]
            st = (
                f"{1e3 * r['solve_time_mean']:.0f} / {1e3 * r['solve_time_max']:.0f}"
                if math.isfinite(r.get("solve_time_mean", math.nan))
                else "-"
            )
            worst = f" (worst {_f(r['rms_depth_error_worst'])})" if "rms_depth_error_worst" in r else ""
            ratio = _ratio(*matched(r, b))
            ratio_nom = _ratio(*matched(r, b, "rms_depth_error_nominal_thrust"))
            if bench.sea and b:
                k = min(len(r.get("per_run_rms") or [1]), len(b.get("per_run_rms") or [1]))
                if not stayed_submerged(r, k):
                    ratio = "(surfaced)"
                k_nom = min(len(r.get("per_run_rms") or [1]), len(b.get("per_run_rms_nominal_thrust") or [1]))
                if not stayed_submerged(r, k_nom if b.get("per_run_rms_nominal_thrust") else None):
                    ratio_nom = "(surfaced)" if b_nom is not None else ratio_nom
            lines.append(
                f"| `{name}` | {r['verdict']} | {_f(r['rms_depth_error'])}{worst} | "
                f"{ratio} | {ratio_nom} | "
                f"{_f(r['max_depth_error'])} | "
                f"{_f(r['control_effort'])} | "
                f"{_f(100 * r['saturation_fraction'], 3)} | {_f(r['real_time_factor'])} | {st} |"
            )
        lines.append("")
    return "\n".join(lines)


def write_markdown(results: Mapping[str, Any], path: pathlib.Path) -> pathlib.Path:
    """Replaces the generated part of ``docs/leaderboard.md`` (between its markers) with :func:`render`."""
    begin, end = "<!-- leaderboard:begin -->", "<!-- leaderboard:end -->"
    text = path.read_text() if path.exists() else f"# Leaderboard\n\n{begin}\n{end}\n"
    head, _, rest = text.partition(begin)
    _, _, tail = rest.partition(end)
    path.write_text(f"{head}{begin}\n{render(results)}\n{end}{tail}")
    return path


def save(results: Mapping[str, Any], path: pathlib.Path | None = None) -> pathlib.Path:
    """Writes the results file (atomically)."""
    return atomic_write_json(path or results_path(), results)


def figures(folder: pathlib.Path, out: pathlib.Path) -> list[pathlib.Path]:
    """``bound_vs_controllers.png`` (depth error over time) and ``fin_bound_vs_atsmc_ndo_sat.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pyarrow.parquet as pq

    if not (folder / "bound.parquet").exists():
        return []
    series = {
        p.stem: {k: np.asarray(v) for k, v in pq.read_table(p).to_pydict().items()}
        for p in sorted(folder.glob("*.parquet"))
    }
    written = []
    fig, ax = plt.subplots(figsize=(10, 4.2), constrained_layout=True)
    for name, c in sorted(series.items(), key=lambda kv: kv[0] != "bound"):
        e = c["z"] - c["z_ref"]
        if name == "bound":
            ax.plot(c["t"], e, "k", lw=2.0, label="bound (clairvoyant optimum)", zorder=5)
        else:
            ax.plot(c["t"], e, lw=1.0, label=name)
    ax.axvspan(20, 40, color="0.9", zorder=0, label="D_out acts")
    ax.set_ylim(-4, 4)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("depth error z - z_d [m]")
    ax.set_title("The paper's task on the 6-DOF plant with +-13.6 deg fins and the speed loop")
    ax.legend(loc="lower right", ncol=3, fontsize=8)
    ax.grid(alpha=0.3)
    written.append(write_png(fig, out / "bound_vs_controllers.png", dpi=110))
    plt.close(fig)
    if "atsmc_ndo_sat" in series:
        fig, ax = plt.subplots(figsize=(10, 3.6), constrained_layout=True)
        for name, style in (
            ("bound", dict(color="k", lw=1.6)),
            ("atsmc_ndo_sat", dict(color="tab:orange", lw=1.0)),
        ):
            c = series[name]
            ax.plot(
                c["t"], np.degrees(c["delta_s"]), label="optimal fin" if name == "bound" else name, **style
            )
        ax.axvspan(20, 40, color="0.9", zorder=0)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("stern plane [deg]")
        ax.set_title("Stern plane: the optimum against atsmc_ndo_sat (same task)")
        ax.legend(loc="lower right")
        ax.grid(alpha=0.3)
        written.append(write_png(fig, out / "fin_bound_vs_atsmc_ndo_sat.png", dpi=110))
        plt.close(fig)
    return written


def wave_figure(folder: pathlib.Path, out: pathlib.Path) -> pathlib.Path | None:
    """``bound_vs_controllers_waves.png``: depth error over time, the two bounds and the controllers.

    From the series in ``folder`` (``bound.parquet``, ``bound_fin.parquet`` and one per controller);
    None if the bound's series is not there.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pyarrow.parquet as pq

    if not (folder / "bound.parquet").exists():
        return None
    series = {
        p.stem: {k: np.asarray(v) for k, v in pq.read_table(p).to_pydict().items()}
        for p in sorted(folder.glob("*.parquet"))
    }
    fig, ax = plt.subplots(figsize=(10, 4.2), constrained_layout=True)
    styles = {
        "bound": dict(color="k", lw=2.0, label="bound (thrust free)", zorder=5),
        "bound_fin": dict(color="0.45", lw=2.0, ls="--", label="bound, thrust at X_prop", zorder=4),
    }
    for name, c in sorted(series.items(), key=lambda kv: (kv[0] not in styles, kv[0])):
        ax.plot(c["t"], c["z"] - c["z_ref"], **styles.get(name, dict(lw=1.0, label=name)))
    ax.axvline(10.0, color="0.6", lw=0.8, ls=":")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("depth error z - z_d [m]")
    ax.set_title("waves_depth_hold (5 m, regular waves H = 2 m, T = 6 s): the bounds against the controllers")
    ax.legend(loc="lower right", ncol=2, fontsize=8)
    ax.grid(alpha=0.3)
    path = write_png(fig, out / "bound_vs_controllers_waves.png", dpi=110)
    plt.close(fig)
    return path


class _Parser(argparse.ArgumentParser):
    """argparse whose errors are one line (:class:`LeaderboardInputError`), not usage and exit."""

    def error(self, message: str) -> Any:  # noqa: D102 (argparse's hook)
        raise LeaderboardInputError(f"{message} (see 'auv leaderboard --help')")


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m auv_env.analysis.leaderboard [--add NAME] [--set K=V] [--only KEY] [--no-bound | --bounds-only] [--runs N]``.

    Every option and file is checked before anything runs: a bad one prints one line and returns
    2, with nothing run and nothing written. The results file is replaced (atomically) only by
    results at least as complete as the stored ones.
    """  # noqa: E501
    try:
        return _main(argv)
    except (LeaderboardInputError, ScenarioError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


def _check(args: argparse.Namespace, benches: Sequence[Benchmark], names: Sequence[str]) -> None:
    """Refuses bad options before anything runs (one line each).

    Raises:
        LeaderboardInputError: a count or limit out of range, an unknown benchmark or controller.
        ScenarioError: a ``--set`` the benchmarks' scenarios refuse.
    """
    if args.runs is not None and args.runs < 1:
        raise LeaderboardInputError(f"--runs {args.runs}: Monte Carlo runs must be at least 1")
    if args.workers is not None and args.workers < 1:
        raise LeaderboardInputError(f"--workers {args.workers}: must be at least 1")
    if args.run_timeout is not None and not args.run_timeout > 0:
        raise LeaderboardInputError(f"--run-timeout {args.run_timeout}: must be a number of seconds > 0")
    known = [b.key for b in BENCHMARKS]
    for key in args.only or ():
        if key not in known:
            raise LeaderboardInputError(f"--only {key}: no such benchmark; known: {', '.join(known)}")
    if args.add:
        try:
            default_registry().get(args.add)
        except LookupError as e:
            raise LeaderboardInputError(f"--add {args.add}: {e}") from None
    for bench in benches if args.settings else ():
        for name in names:
            benchmark_settings(bench, _controller_overrides(bench, name, args.settings))


def _main(argv: Sequence[str] | None) -> int:
    ap = _Parser(prog="auv leaderboard", description=__doc__.splitlines()[0])
    ap.add_argument("--add", metavar="NAME", help="run only this controller (registry name) and add its rows")
    ap.add_argument(
        "--set",
        dest="settings",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a setting of the added controller, e.g. --set k1=1.5 (repeatable)",
    )
    ap.add_argument(
        "--as",
        dest="label",
        default=None,
        metavar="LABEL",
        help="with --add: store its rows under LABEL, e.g. --as 'pid_depth, tuned' [NAME]",
    )
    ap.add_argument("--only", action="append", metavar="KEY", help="only these benchmarks (repeatable)")
    ap.add_argument("--no-bound", action="store_true", help="keep the stored bounds")
    ap.add_argument(
        "--bounds-only", action="store_true", help="compute the bounds only (keep the stored rows)"
    )
    ap.add_argument(
        "--merge",
        action="append",
        default=[],
        type=pathlib.Path,
        metavar="FILE",
        help="add the rows and bounds of another results file (repeatable), then write the page",
    )
    ap.add_argument(
        "--render",
        action="store_true",
        help="run nothing: write the page and figures from the stored results",
    )
    ap.add_argument("--runs", type=int, default=None, help="Monte Carlo runs (default: the benchmark's)")
    ap.add_argument(
        "--workers", type=int, default=None, help="sweep-engine workers for Monte Carlo runs [one per core]"
    )
    ap.add_argument(
        "--run-timeout", type=float, default=None, help="wall-clock limit of each Monte Carlo run [s]"
    )
    ap.add_argument(
        "--results", type=pathlib.Path, default=None, help="results file [docs/leaderboard/results.json]"
    )
    ap.add_argument("--markdown", type=pathlib.Path, default=None, help="markdown file [docs/leaderboard.md]")
    args = ap.parse_args(argv)
    res_path = args.results or results_path()
    md_path = args.markdown or res_path.parent.parent / "leaderboard.md"
    # --render draws the stored results: a missing file is an error, not an empty page
    results = load_results(res_path, must_exist=args.render)
    for other in args.merge:
        try:
            merge(results, load_results(other, must_exist=True))
        except LeaderboardInputError as e:
            raise LeaderboardInputError(f"--merge {e}") from None
    if args.label is not None and not args.add:
        raise LeaderboardInputError(f"--as {args.label!r}: names the rows of --add NAME; give --add")
    names = [args.add] if args.add else list(CONTROLLERS)
    if args.bounds_only:
        if args.add or args.no_bound:
            ap.error("--bounds-only runs no controller: not with --add or --no-bound")
        names = []
    benches = [b for b in BENCHMARKS if not args.only or b.key in args.only]
    if args.render or args.merge:
        benches = []
    _check(args, benches, names)
    if args.runs is not None:
        benches = [dataclasses.replace(b, runs=args.runs) if b.runs else b for b in benches]
    for bench in benches:
        keep = (
            series_dir(res_path) / bench.key
            if bench.key in (FIGURE_BENCHMARK, WAVE_FIGURE_BENCHMARK)
            else None
        )
        if not args.no_bound and not args.add and bench.bound:

            def partial(b: dict[str, Any], key: str = bench.key) -> None:
                # the first draws of a long bound, kept if it is stopped; never over a bound of more
                stored = results["bounds"].get(key)
                if stored is None or b["runs"] >= (stored.get("runs") or 0):
                    results["bounds"][key] = b
                    save(results, res_path)

            stored = results["runs"].get(bench.key)
            results["bounds"][bench.key] = bound_benchmark(bench, keep, partial, stored)
            print(f"bound {bench.key}: {results['bounds'][bench.key]['rms_depth_error']:.4g} m", flush=True)
            save(results, res_path)
        for name in names:
            # a relabelled row keeps no time series: the figures' series are the named controllers'
            row = run_benchmark(
                bench, name, args.settings, None if args.label else keep, args.workers, args.run_timeout
            )
            results["runs"].setdefault(bench.key, {})[args.label or name] = row
            print(
                f"{bench.key} {args.label or name}: rms {row['rms_depth_error']:.4g} m, {row['verdict']}",
                flush=True,
            )
            save(results, res_path)
    left = resolve_violations(results) if violations(results) else []
    save(results, res_path)
    if left:
        for v in left:
            print(
                f"error: {violation_text(v)}, also after re-solving from its flown trajectory",
                file=sys.stderr,
            )
        return 2
    figures(series_dir(res_path) / FIGURE_BENCHMARK, res_path.parent)
    wave_figure(series_dir(res_path) / WAVE_FIGURE_BENCHMARK, res_path.parent)
    write_markdown(results, md_path)
    print(f"leaderboard: {md_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
