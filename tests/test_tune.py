"""``auv tune``: CMA-ES finds known optima, flies on the batch engine as one run at a time does, resumes."""

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest

pytest.importorskip("cma")

from auv_env.analysis import tune as T  # noqa: E402
from auv_env.core.jsonvalues import to_json  # noqa: E402
from auv_env.runs import engine  # noqa: E402
from auv_env.scenario import sweep as sweep_lib  # noqa: E402
from auv_env.scenario.load import load_scenario  # noqa: E402

#: a constant stern-plane angle on the reduced plant for 1 s: max |delta_s| is |delta_s|, least at 0
CONSTANT = dict(
    scenario="paper_case1",
    params=(T.Param("controller.depth.delta_s", -0.1, 0.3),),
    controller="constant",
    overrides=("duration=1.0",),
    draws=(0, 1),
    popsize=4,
    seed=3,
    x0=(0.9,),
    objective=T.Objective(metric="max_abs_delta_s", penalty=0.0),
)


def _quadratic(optimum):
    calls = []

    def evaluate(g, cands):
        calls.append(g)
        scores = [float(sum((v - o) ** 2 for v, o in zip(c, optimum))) for c in cands]
        return scores, [{"controlled": 1}] * len(cands)

    return evaluate, calls


def test_cma_finds_the_optimum_of_a_quadratic_through_the_search(tmp_path):
    """A closed-form objective through tune(): the minimum (0.7, 2.5) within 1e-3, log range included."""
    setup = T.TuneSetup(
        scenario="paper_case1",
        params=(
            T.Param("controller.depth.k1", 0.0, 2.0),
            T.Param("controller.depth.k2", 0.1, 10.0, log=True),
        ),
        popsize=8,
        generations=40,
        seed=5,
    )
    evaluate, _ = _quadratic((0.7, 2.5))
    r = T.tune(setup, tmp_path, evaluate=evaluate)
    assert r.best["controller.depth.k1"] == pytest.approx(0.7, abs=1e-3)
    assert r.best["controller.depth.k2"] == pytest.approx(2.5, abs=1e-3)
    assert len(r.history) == 8 * 40
    hist = pq.read_table(tmp_path / "history.parquet").to_pylist()
    assert hist == r.history
    # the TOML table parses and holds the best values exactly
    import tomllib

    table = tomllib.loads((tmp_path / "best.toml").read_text())
    assert table["controller"]["depth"]["k1"] == r.best["controller.depth.k1"]


def test_cma_finds_a_controller_settings_known_optimum_by_flying_it(tmp_path):
    """The whole path (runs on the batch engine, verdicts, summaries): min |delta_s| is at delta_s = 0."""
    setup = T.TuneSetup(**CONSTANT, generations=6)
    r = T.tune(setup, tmp_path, workers=1)
    assert abs(r.best["controller.depth.delta_s"]) < 0.01
    assert r.score == pytest.approx(abs(r.best["controller.depth.delta_s"]), rel=1e-12)
    assert (tmp_path / "convergence.png").stat().st_size > 10_000
    assert len(list((tmp_path / "runs" / "gen_0005").glob("*/summary.json"))) == 4


def test_interrupted_tuning_resumes_to_the_same_result(tmp_path):
    whole = T.tune(T.TuneSetup(**CONSTANT, generations=3), tmp_path / "whole", workers=1)
    part = T.tune(T.TuneSetup(**CONSTANT, generations=3), tmp_path / "part", workers=1, stop_after=1)
    assert len(part.history) == 4
    # the stopped tuning started again (the generations that finished are replayed, not flown)
    again = T.tune(T.TuneSetup(**CONSTANT, generations=3), tmp_path / "part", workers=1)

    def strip(h):
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in h]

    assert strip(again.history) == strip(whole.history)
    assert again.best == whole.best and again.score == whole.score
    # another setup in the same folder is refused, naming what differs
    with pytest.raises(T.TuneError, match=r"holds a tuning of other settings \(seed differ"):
        T.tune(T.TuneSetup(**{**CONSTANT, "seed": 4}, generations=3), tmp_path / "part", workers=1)


def test_include_start_flies_the_start_first(tmp_path):
    setup = T.TuneSetup(
        scenario="paper_case1",
        params=(T.Param("controller.depth.k1", 0.0, 2.0), T.Param("controller.depth.k2", 0.0, 2.0)),
        popsize=4,
        generations=2,
        x0=(0.3, 0.7),
        include_start=True,
    )
    evaluate, _ = _quadratic((0.5, 0.5))
    r = T.tune(setup, tmp_path, evaluate=evaluate)
    first = r.history[0]
    assert (first["u:controller.depth.k1"], first["u:controller.depth.k2"]) == (0.3, 0.7)
    assert r.score <= first["score"]


def test_a_closed_form_tuning_resumes_bit_for_bit(tmp_path):
    setup = T.TuneSetup(
        scenario="paper_case1",
        params=(T.Param("controller.depth.k1", 0.0, 2.0), T.Param("controller.depth.k2", 0.0, 2.0)),
        popsize=6,
        generations=12,
    )
    evaluate, _ = _quadratic((0.3, 1.1))
    whole = T.tune(setup, tmp_path / "a", evaluate=evaluate)
    T.tune(setup, tmp_path / "b", evaluate=evaluate, stop_after=5)
    evaluate, calls = _quadratic((0.3, 1.1))
    again = T.tune(setup, tmp_path / "b", evaluate=evaluate)
    assert calls == list(range(5, 12))  # only the missing generations were evaluated
    assert [r["score"] for r in again.history] == [r["score"] for r in whole.history]


def test_batch_evaluation_equals_one_run_at_a_time_bit_for_bit(tmp_path):
    """A generation's candidates x draws on the batch engine: each run's metrics as its own run gives."""
    setup = T.TuneSetup(
        scenario="monte_carlo_disturbance",
        params=(T.Param("controller.depth.kp_z", 0.1, 1.0), T.Param("controller.depth.kp_theta", 1.0, 4.0)),
        overrides=("duration=12.0",),
        draws=(16, 18),
    )
    base = T.base_overrides(setup)

    def specs_of(values):
        return T.run_specs(setup.scenario, [*base, *T.candidate_overrides(setup, values)], setup.draws)

    cands = [[0.3, 2.0], [0.6, 3.1], [0.15, 1.5]]
    scores, counts, sums = T.fly(setup, specs_of, tmp_path / "batch", cands, workers=1, engine="batch")
    assert sum(sum(c.values()) for c in counts) == 6
    for cand, ss in zip(cands, sums):
        for spec, s in zip(specs_of(cand), ss):
            alone, _ = engine.simulate_one(spec)
            assert s["metrics"] == to_json(alone)["metrics"]
            assert s["verdict"] == alone["verdict"]
            assert math.isfinite(s["metrics"]["rms_depth_error"])
    assert scores[0] == float(np.mean([s["metrics"]["rms_depth_error"] for s in sums[0]]))


def test_tuning_draws_are_the_monte_carlos_own_draws_and_kept_apart():
    sc = load_scenario("scenarios/monte_carlo_disturbance.toml")
    sixteen = sweep_lib.expand(sc)
    assert [s.run_id for s in T.run_specs("monte_carlo_disturbance", [], (0, 16))] == [
        s.run_id for s in sixteen
    ]
    later = T.run_specs("monte_carlo_disturbance", [], (16, 20))
    assert len(later) == 4 and not {s.run_id for s in later} & {s.run_id for s in sixteen}
    setup = T.TuneSetup(
        scenario="monte_carlo_disturbance", params=(T.Param("controller.depth.kp_z", 0.1, 1.0),)
    )
    with pytest.raises(
        T.TuneError, match=r"--evaluate 10:20: overlaps the tuning draws 16:32; keep them apart"
    ):
        T.evaluate_settings(setup, None, (10, 20), None)


def test_objective_is_the_mean_metric_plus_a_penalty_per_run_not_controlled():
    obj = T.Objective(penalty=2.0)
    runs = [
        {"metrics": {"rms_depth_error": 0.5}, "verdict": "controlled"},
        {"metrics": {"rms_depth_error": 1.5}, "verdict": "lost"},
        {"metrics": {}, "verdict": "diverged"},
    ]
    assert obj.of(runs) == pytest.approx((0.5 + 3.5 + 7.0) / 3)
    p = T.Param.parse("kp_z=0.05:2:log")
    assert (p.key, p.low, p.high, p.log) == ("controller.depth.kp_z", 0.05, 2.0, True)
    assert p.value(0.0) == pytest.approx(0.05) and p.value(1.0) == pytest.approx(2.0)
    assert p.unit(p.value(0.37)) == pytest.approx(0.37)
    assert math.isclose(T.Param.parse("controller.k1=0:1").value(0.25), 0.25)


def test_a_scaled_objective_divides_each_runs_metric_by_its_scale():
    runs = [
        {"metrics": {"rms_depth_error": 0.5}, "verdict": "controlled"},
        {"metrics": {"rms_depth_error": 1.5}, "verdict": "lost"},
        {"metrics": {}, "verdict": "diverged"},
    ]
    obj = T.Objective(penalty=1.0, scales=[0.25, 3.0, 2.0])
    assert obj.scales == (0.25, 3.0, 2.0)
    assert obj.of(runs) == pytest.approx((0.5 / 0.25 + (1.5 / 3.0 + 1.0) + (5.0 / 2.0 + 1.0)) / 3)
    assert "rms_depth_error / scale (scales 0.25, 3, 2)" in obj.describe()
    # kept in tune.json and read back equal (the key a resume compares)
    setup = T.TuneSetup(scenario="x", params=(T.Param.parse("kp_z=0.05:2"),), objective=obj)
    assert T.TuneSetup.from_json(setup.to_json()).key() == setup.key()
    with pytest.raises(T.TuneError, match=r"objective: 3 scales for 2 runs"):
        obj.of(runs[:2])
    # weights: a weighted mean of the same parts
    w = T.Objective(penalty=1.0, scales=[0.25, 3.0, 2.0], weights=[2, 1, 1])
    assert w.of(runs) == pytest.approx((2 * 2.0 + 1.5 + 3.5) / 4)
    assert T.Objective(weights=[1, 3]).of(runs[:2]) == pytest.approx((0.5 + 3 * 2.5) / 4)
    assert w.describe().startswith("weighted mean (weights 2, 1, 1) rms_depth_error / scale")
    assert T.TuneSetup.from_json(dataclasses.replace(setup, objective=w).to_json()).objective == w
    with pytest.raises(T.TuneError, match=r"objective: 3 scales but 2 weights"):
        T.Objective(scales=[1, 2, 3], weights=[1, 1])
    with pytest.raises(T.TuneError, match=r"objective: 2 weights for 3 runs"):
        T.Objective(weights=[1, 1]).of(runs)
    with pytest.raises(T.TuneError, match=r"objective weights \[1, -1\]: need finite numbers > 0"):
        T.Objective(weights=[1, -1])
    with pytest.raises(T.TuneError, match=r"objective scales \[1.0, 0.0\]: need finite numbers > 0"):
        T.Objective(scales=[1.0, 0.0])
    with pytest.raises(T.TuneError, match=r"objective scales \[\]: need finite numbers > 0"):
        T.Objective(scales=[])


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--param", "kp_z=1"], "error: --param 'kp_z=1': expected KEY=LOW:HIGH or KEY=LOW:HIGH:log"),
        (["--param", "kp_z=2:1"], "error: --param controller.depth.kp_z=2.0:1.0: need finite LOW < HIGH"),
        (
            ["--param", "kq=0:1"],
            "error: --param controller.depth.kq: scenario monte_carlo_disturbance has no setting",
        ),
        (
            ["--controller", "pid_dept", "--param", "kp_z=0:1"],
            "error: --controller 'pid_dept': no such registered",
        ),
        (
            ["--param", "kp_z=0:1", "--draws", "0:8"],
            "error: --evaluate 0:16: overlaps the tuning draws 0:8; keep them apart",
        ),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, message, tmp_path):
    cmd = [
        sys.executable,
        "-m",
        "auv_env.cli",
        "tune",
        "monte_carlo_disturbance",
        "--out",
        str(tmp_path / "o"),
        *args,
    ]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert p.returncode == 2, p.stderr
    assert p.stderr.strip().splitlines()[-1].startswith(message)
    assert len(p.stderr.strip().splitlines()) == 1
