"""Which MuJoCo integrator and step for the 6-DOF plant: accuracy against cost, measured.

Usage::

    python benchmarks/integrator_study.py                      # the full table (about 10 min on one core)
    python benchmarks/integrator_study.py --ode-duration 30 --sweep-runs 4 --rounds 3
    python benchmarks/integrator_study.py --settings RK4:0.01,Euler:0.005

Settings (``INTEGRATOR:STEP``, step in s; default :data:`SETTINGS`): RK4 at 5, 10 and 20 ms and
MuJoCo's (semi-implicit) Euler and implicitfast at 2, 5 and 10 ms. For each, three measurements:

(a) **Against the reference ODE** (``tests/reference/prestero_ode.py``, scipy DOP853, written apart
    from the C plugin): the largest position [m] and Euler-angle [rad] difference, open loop (fins
    held at +5 deg / 0) and closed loop (``pid_depth`` + ``heading_pd`` + ``speed_pi`` at 20 ms on
    the paper's depth sine), over ``--ode-duration`` s, with the functions of
    ``benchmarks/timestep_study.py``.
(b) **On the shipped 6-DOF scenarios** (every ``scenarios/*.toml`` whose plant kind is
    ``mujoco6dof``, at their own durations; a sweep: ``--sweep-runs`` of its runs, evenly spaced
    over its expansion, on the batch engine as ``auv sweep`` runs them; a single run on the one-run
    path as ``auv run`` does), each with ``--set plant.integrator=... --set plant.timestep=...``:
    every metric ``auv run`` prints and the settling time (``rms_depth_error``,
    ``max_depth_error``, ``settling_time``, ``max_abs_delta_s`` (the fin demand),
    ``saturation_fraction``, ``chattering_index``), the verdict and status, and a failed run's
    failure time, compared with the scenario's own setting (RK4 at 5 ms, every shipped scenario's
    stated step). A change is relative; for a length (m) it is the smaller of its relative change
    and its absolute change against 1 mm (1 mm counts as 1 %); a changed verdict or status, or a
    metric present in one run and NaN in the other, is an infinite change. Reported: the worst
    change over every scenario, run and metric, and where. A setting whose step does not divide the
    scenarios' control period (10 ms) is refused by the scenario check and reported so.
(c) **Cost**, on one core (the process pins itself to CPU 0, as ``taskset -c 0``): wall time per
    simulated second of the loop (the one-run path's ``RunResult.wall_time_s``, the batch
    engine's ``loop_s``: a plant's compile, once per plant, left out; ``--clock cpu``: the
    process's CPU time over the whole call instead), as a ratio to RK4 at 10 ms measured in the
    same process, the settings interleaved, ``--rounds`` rounds, the median ratio: the one-run
    path (``study_case2_limited``, ``--cost-duration`` s), the batch engine (the 16 runs of
    ``monte_carlo_disturbance`` in one batch, ``--cost-duration`` s each) and the plant alone
    (``Mujoco6DOF.advance`` over 20 ms periods, fins held, open loop: the only cost RK4 at 20 ms
    has where the scenarios control at 10 ms).

Model evaluations per simulated second: RK4 four per step (400 at 10 ms), Euler and implicitfast
one (500 at 2 ms, 100 at 10 ms).
"""

from __future__ import annotations

import argparse
import math
import os
import pathlib
import statistics
import sys
import time
from typing import Any

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import timestep_study  # noqa: E402

from auv_env.core.contracts import Command  # noqa: E402
from auv_env.plants.mujoco6dof import Mujoco6DOF  # noqa: E402
from auv_env.runs.engine import simulate_batch, simulate_one  # noqa: E402
from auv_env.scenario import ScenarioError, expand, load_scenario  # noqa: E402

#: (integrator, step [s]) studied; the first is the shipped scenarios' own setting
SETTINGS = (
    ("RK4", 0.005),
    ("RK4", 0.01),
    ("RK4", 0.02),
    ("Euler", 0.002),
    ("Euler", 0.005),
    ("Euler", 0.01),
    ("implicitfast", 0.002),
    ("implicitfast", 0.005),
    ("implicitfast", 0.01),
)
#: the cost baseline: the 6-DOF plant's default
BASELINE = ("RK4", 0.01)
#: the metrics compared (what ``auv run`` prints, and the settling time); lengths get the 1 mm rule
METRICS = (
    "rms_depth_error",
    "max_depth_error",
    "settling_time",
    "max_abs_delta_s",
    "saturation_fraction",
    "chattering_index",
)
LENGTHS = ("rms_depth_error", "max_depth_error")
LENGTH_TOLERANCE = 1e-3  # [m]
TOLERANCE = 0.01  # relative
#: the clock of part (c): wall time (``--clock wall``) or the process's CPU time (``--clock cpu``)
CLOCK = [time.perf_counter]
COST_SINGLE = "scenarios/study_case2_limited.toml"
COST_BATCH = "scenarios/monte_carlo_disturbance.toml"


def overrides(integrator: str, dt: float) -> list[str]:
    """The ``--set`` values of a setting."""
    return [f"plant.integrator={integrator}", f"plant.timestep={dt!r}"]


def evaluations(integrator: str, dt: float) -> int:
    """Model evaluations per simulated second."""
    return round((4 if integrator == "RK4" else 1) / dt)


# ---- (b) the shipped scenarios


def shipped_6dof() -> list[pathlib.Path]:
    """The shipped scenario files whose plant kind is mujoco6dof."""
    return [p for p in sorted((ROOT / "scenarios").glob("*.toml")) if _kind(p) == "mujoco6dof"]


def _kind(path: pathlib.Path) -> str:
    return load_scenario(path).settings["plant"]["kind"]


def _pick(n: int, k: int) -> list[int]:
    """``k`` indices evenly spaced over ``range(n)`` (all where ``k`` is 0 or at least ``n``)."""
    if k <= 0 or k >= n:
        return list(range(n))
    return sorted({round(i * (n - 1) / (k - 1)) for i in range(k)}) if k > 1 else [0]


def scenario_runs(integrator: str, dt: float, sweep_runs: int) -> dict[tuple[str, int], Any]:
    """(scenario, run index) -> its printed numbers, or the refusal's first line (str) per scenario."""
    out: dict[tuple[str, int], Any] = {}
    for path in shipped_6dof():
        name = path.stem
        try:
            sc = load_scenario(path, overrides(integrator, dt))
            specs = expand(sc)
        except ScenarioError as exc:
            out[(name, -1)] = str(exc).splitlines()[0].replace(f"{ROOT}/", "")
            continue
        specs = [specs[i] for i in _pick(len(specs), sweep_runs)]
        got: dict[int, dict] = {}
        if len(specs) == 1:
            got[specs[0].index] = simulate_one(specs[0])[0]
        else:
            simulate_batch(specs, lambda spec, summary, columns: got.__setitem__(spec.index, summary))
        for i, s in got.items():
            m = s.get("metrics") or {}
            row = {k: _num(m.get(k)) for k in METRICS}
            row["failed_at"] = _num(s.get("failed_at"))
            row["verdict"], row["status"] = s.get("verdict"), s.get("status")
            out[(name, i)] = row
    return out


def _num(v: Any) -> float:
    return float(v) if isinstance(v, int | float) else math.nan


def change(name: str, a: Any, b: Any) -> float:
    """The change of one printed number from ``a`` (the reference) to ``b`` (1.0: 100 %)."""
    if isinstance(a, str) or isinstance(b, str) or a is None or b is None:
        return 0.0 if a == b else math.inf
    if a == b or (math.isnan(a) and math.isnan(b)):
        return 0.0
    if math.isnan(a) or math.isnan(b):
        return math.inf
    rel = abs(b - a) / abs(a) if a else math.inf
    if name in LENGTHS:
        rel = min(rel, abs(b - a) / LENGTH_TOLERANCE * TOLERANCE)
    return rel


#: parts of the (b) comparison: runs the reference flies under control, all their metrics; the same
#: without the ill-conditioned ones (see :func:`sensitive`); runs it loses or that diverge
PARTS = ("controlled", "conditioned", "other")


def sensitive(ref: dict, perturbed: dict) -> set[tuple[str, int, str]]:
    """(scenario, run, metric) that RK4 at 10 ms moves by more than 1 % from RK4 at 5 ms.

    Both are within 1e-7 m and rad of the reference ODE (part (a)): a number that a change of the
    state at that level moves by more than 1 % is ill-conditioned (a chattering index, a run that
    loses control), and no integrator can be judged on it.
    """
    out = set()
    for key, r in ref.items():
        g = perturbed.get(key)
        for name in (*METRICS, "failed_at", "verdict", "status"):
            if g is None or change(name, r[name], g[name]) > TOLERANCE:
                out.add((*key, name))
    return out


def worst_change(ref: dict, got: dict, skip: set = frozenset()) -> dict[str, tuple[float, str]]:
    """Worst change of ``got`` against ``ref`` and where (``scenario[run] metric a -> b``), per part.

    Keyed by :data:`PARTS`: ``controlled`` (the runs the reference flies under control),
    ``conditioned`` (the same but the (scenario, run, metric) in ``skip``) and ``other`` (the
    runs it loses or that diverge); (inf, why) where the setting is refused.
    """
    refused = [v for k, v in got.items() if k[1] == -1]
    if refused:
        n = len({k[0] for k in ref})
        return dict.fromkeys(PARTS, (math.inf, f"refused by {len(refused)} of {n} scenarios: {refused[0]}"))
    out = dict.fromkeys(PARTS, (0.0, "-"))
    for key, r in ref.items():
        ok = r["status"] == "ok" and r["verdict"] == "controlled"
        g = got.get(key)
        label = f"{key[0]}[{key[1]}]" if _is_sweep(ref, key[0]) else key[0]
        for name in (*METRICS, "failed_at", "verdict", "status"):
            c = math.inf if g is None else change(name, r[name], g[name])
            where = f"{label} {name} {_fmt(r[name])} -> {_fmt(g[name]) if g else 'missing'}"
            parts = ("controlled", "conditioned") if ok else ("other",)
            for part in parts:
                if part == "conditioned" and (*key, name) in skip:
                    continue
                if c > out[part][0]:
                    out[part] = (c, where)
    return out


def _key(setting: tuple[str, float]) -> str:
    return f"{setting[0]}:{setting[1]!r}"


def cached_runs(setting: tuple[str, float], sweep_runs: int, cache: pathlib.Path | None) -> dict:
    """:func:`scenario_runs` of a setting, read from / written to the JSON file ``cache`` (None: none)."""
    import json

    held = json.loads(cache.read_text()) if cache is not None and cache.exists() else {}
    key = f"{_key(setting)} sweep_runs={sweep_runs}"
    if key not in held:
        runs = scenario_runs(*setting, sweep_runs)
        held[key] = [[k[0], k[1], v] for k, v in runs.items()]
        if cache is not None:
            cache.write_text(json.dumps(held))
    return {(n, i): v for n, i, v in held[key]}


def _is_sweep(ref: dict, name: str) -> bool:
    return sum(k[0] == name for k in ref) > 1


def _pct(w: tuple[float, str]) -> str:
    if math.isinf(w[0]):
        return "refused" if w[1].startswith("refused") else "changed"
    return f"{w[0] * 100:.3g} %"


def _fmt(v: Any) -> str:
    return f"{v:.5g}" if isinstance(v, float) else str(v)


# ---- (c) cost


def _single_cost(integrator: str, dt: float, duration: float) -> float | None:
    try:
        sc = load_scenario(ROOT / COST_SINGLE, [*overrides(integrator, dt), f"duration={duration!r}"])
    except ScenarioError:
        return None
    spec = expand(sc)[0]
    if CLOCK[0] is time.perf_counter:  # the run's loop (RunResult.wall_time_s): its compile left out
        return simulate_one(spec)[0]["wall_time_s"] / duration
    t0 = CLOCK[0]()
    simulate_one(spec)
    return (CLOCK[0]() - t0) / duration


def _batch_cost(integrator: str, dt: float, duration: float) -> float | None:
    try:
        sc = load_scenario(ROOT / COST_BATCH, [*overrides(integrator, dt), f"duration={duration!r}"])
    except ScenarioError:
        return None
    specs = expand(sc)
    stats: dict[str, float] = {}
    t0 = CLOCK[0]()
    simulate_batch(specs, lambda *a: None, stats=stats)
    spent = stats["loop_s"] if CLOCK[0] is time.perf_counter else CLOCK[0]() - t0  # wall: the loop
    return spent / (duration * len(specs))


def _plant_cost(integrator: str, dt: float, duration: float) -> float:
    plant = Mujoco6DOF(timestep=dt, integrator=integrator, fin_limit=None, surface=False)
    plant.reset(timestep_study.START)
    cmd = Command(math.radians(5), 0.0, 3.86)
    plant.advance(0.02, cmd)  # the stepping model compiled before the clock starts
    t0 = CLOCK[0]()
    for _ in range(round(duration / 0.02)):
        plant.advance(0.02, cmd)
    return (CLOCK[0]() - t0) / duration


def costs(settings, duration: float, rounds: int) -> dict[tuple[str, float], dict[str, float | None]]:
    """Per setting: the median ratio of its wall time per simulated second to :data:`BASELINE`'s."""
    paths = {"single": _single_cost, "batch": _batch_cost, "plant": _plant_cost}
    every = [BASELINE, *(s for s in settings if s != BASELINE)]
    ratios: dict[tuple, dict[str, list[float]]] = {s: {p: [] for p in paths} for s in every}
    for p, f in paths.items():  # warm-up: imports, first compilations
        f(*BASELINE, min(duration, 2.0))
    for _ in range(rounds):
        for p, f in paths.items():
            base = f(*BASELINE, duration)
            for s in every:
                t = base if s == BASELINE else f(*s, duration)
                if t is not None:
                    ratios[s][p].append(t / base)
    return {s: {p: (statistics.median(v) if v else None) for p, v in r.items()} for s, r in ratios.items()}


# ---- the table


def main(argv: list[str] | None = None) -> int:
    """Prints the study's table."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--settings", default=None, help="INTEGRATOR:STEP,... (default: the nine studied)")
    ap.add_argument(
        "--ode-duration", type=float, default=60.0, help="(a): run length [s] (default: %(default)s)"
    )
    ap.add_argument(
        "--sweep-runs", type=int, default=4, help="(b): runs per sweep, 0 for all (default: %(default)s)"
    )
    ap.add_argument(
        "--cost-duration", type=float, default=20.0, help="(c): run length [s] (default: %(default)s)"
    )
    ap.add_argument(
        "--clock", choices=("wall", "cpu"), default="wall", help="(c): what is timed (default: %(default)s)"
    )
    ap.add_argument("--rounds", type=int, default=3, help="(c): interleaved rounds (default: %(default)s)")
    ap.add_argument("--cache", default=None, help="(b): a JSON file keeping each setting's runs (reused)")
    ap.add_argument("--skip", default="", help="parts to skip: any of a,b,c (comma-separated)")
    args = ap.parse_args(argv)
    skip = set(filter(None, args.skip.split(",")))
    settings = (
        [(i, float(d)) for i, d in (s.split(":") for s in args.settings.split(","))]
        if args.settings
        else list(SETTINGS)
    )
    ode: dict[tuple, tuple] = {}
    if "a" not in skip:
        for s in settings:
            integ, dt = s
            ode[s] = (
                *timestep_study.open_loop(dt, args.ode_duration, integrator=integ),
                *timestep_study.closed_loop(dt, args.ode_duration, integrator=integ),
            )
            print(f"(a) {integ} {dt * 1e3:g} ms: {' '.join(f'{v:.2e}' for v in ode[s])}", file=sys.stderr)
    worst: dict[tuple, dict] = {}
    skip_b: set = set()
    if "b" not in skip:
        cache = pathlib.Path(args.cache) if args.cache else None
        ref = cached_runs(SETTINGS[0], args.sweep_runs, cache)
        if BASELINE in settings:
            skip_b = sensitive(ref, cached_runs(BASELINE, args.sweep_runs, cache))
        for s in settings:
            if s == SETTINGS[0]:
                worst[s] = dict.fromkeys(PARTS, (0.0, "the reference"))
            else:
                worst[s] = worst_change(ref, cached_runs(s, args.sweep_runs, cache), skip_b)
            print(f"(b) {s[0]} {s[1] * 1e3:g} ms: {worst[s]}", file=sys.stderr)
        n_ok = sum(r["verdict"] == "controlled" and r["status"] == "ok" for r in ref.values())
        print(f"(b) {len(ref)} runs, {n_ok} controlled at RK4 5 ms", file=sys.stderr)
    cost: dict[tuple, dict] = {}
    if "c" not in skip:
        os.sched_setaffinity(0, {0})
        CLOCK[0] = time.perf_counter if args.clock == "wall" else time.process_time
        cost = costs(settings, args.cost_duration, args.rounds)

    print(
        f"integrators: (a) against the reference ODE over {args.ode_duration:g} s, max position [m] / "
        f"Euler angle [rad]; (b) worst change of a printed metric over the shipped 6-DOF scenarios "
        f"against RK4 5 ms (lengths: 1 mm = 1 %; sweeps: {args.sweep_runs or 'all'} runs each); "
        f"(c) {args.clock} time per simulated second on CPU 0 / RK4 10 ms's, median of {args.rounds}"
    )
    head = ("setting", "evals/s", "open pos", "open ang", "closed pos", "closed ang")
    head += ("controlled runs", "well-conditioned", "lost or diverged runs", "one-run", "batch", "plant")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for s in settings:
        integ, dt = s
        a = ode.get(s)
        cells = [f"{integ} {dt * 1e3:g} ms", str(evaluations(*s))]
        cells += [f"{v:.1e}" for v in a] if a else ["-"] * 4
        w = worst.get(s)
        cells += [_pct(w[k]) if w else "-" for k in PARTS]
        c = cost.get(s, {})
        cells += [f"{c[p]:.2f}" if c.get(p) is not None else "-" for p in ("single", "batch", "plant")]
        print("| " + " | ".join(cells) + " |")
    if worst:
        print("\nwhere the worst change is (controlled runs; well-conditioned; lost or diverged runs):")
        for s, w in worst.items():
            where = [w[k][1] for k in PARTS]
            print(f"- {s[0]} {s[1] * 1e3:g} ms: " + (where[0] if len(set(where)) == 1 else "; ".join(where)))
        print(
            f"\nill-conditioned (moved over 1 % by RK4 10 ms), left out of 'well-conditioned': {len(skip_b)}"
        )
        for item in sorted(skip_b):
            print(f"- {item[0]}[{item[1]}] {item[2]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
