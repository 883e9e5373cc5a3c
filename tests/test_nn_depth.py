"""nn_depth, the learned depth policy: registered, shipped, vectorized bit for bit, trained reproducibly."""

import json

import numpy as np
import pytest

from auv_env.analysis.tune import Objective
from auv_env.core.jsonvalues import to_json
from auv_env.runs import engine
from auv_env.scenario.load import load_scenario
from auv_env.scenario.sweep import single_run
from controllers import SettingsError, nn_depth
from controllers.registry import default_registry

LIMITED = "scenarios/paper_case1_6dof_limited.toml"
NN = ["controller.depth.name=constant", "controller.depth.name=nn_depth"]
#: a training of one generation of 3 candidates over 11 s runs, on one worker (seconds)
ONE_SHORT_GENERATION = dict(popsize=3, generations=1, overrides=["duration=11.0"], workers=1)


def _weights(tmp_path, k, scale=0.3):
    w = np.array(nn_depth.linear_start()) + scale * np.random.default_rng(k).standard_normal(
        nn_depth.N_WEIGHTS
    )
    return nn_depth.save_net(tmp_path / f"w{k}.json", w.tolist())


def test_registered_and_the_shipped_weights_load():
    cls = default_registry().get("nn_depth")
    assert cls is nn_depth.NnDepth and cls.channels == {"delta_s"}
    net = nn_depth.load_net("")
    assert len(net.vector()) == nn_depth.N_WEIGHTS == 55
    doc = json.loads(nn_depth.SHIPPED.read_text())
    assert doc["features"] == list(nn_depth.FEATURES) and doc["hidden"] == nn_depth.HIDDEN
    # shipped inside the controllers package (wheel.packages copies the package folder)
    assert nn_depth.SHIPPED.parent.parent.name == "controllers"


def test_a_bad_weights_file_is_named(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"weights": [1, 2, 3]}')
    with pytest.raises(
        SettingsError, match=r"weights = '.*bad.json': not an nn_depth weights file \(3 weights"
    ):
        nn_depth.NnDepthSettings(weights=str(bad))


def test_the_network_is_the_documented_formula(tmp_path):
    net = nn_depth.load_net(_weights(tmp_path, 1, scale=1.0))
    x = [0.3, -0.2, 0.1, 0.05, -1.0, 0.4]
    a, c, W, b, v = (np.array(t, dtype=float) for t in (net.a, net.c, net.W, net.b, net.v))
    expect = a @ x + c + v @ np.tanh(W @ x + b)
    assert nn_depth._forward(x, net, np.tanh) == pytest.approx(expect, rel=1e-13)


def test_batch_engine_equals_one_run_at_a_time_bit_for_bit(tmp_path):
    """Three runs, each with its own weights, stepped together: every column as its own run gives."""
    specs = []
    for k in range(3):
        over = ["duration=4.0", *NN, f"controller.depth.weights={json.dumps(str(_weights(tmp_path, k)))}"]
        specs.append(single_run(load_scenario(LIMITED, over)))
    together = {}
    engine.simulate_batch(specs, lambda s, summ, cols: together.setdefault(s.run_id, (summ, cols)))
    for spec in specs:
        alone, cols = engine.simulate_one(spec)
        summ, batch_cols = together[spec.run_id]
        assert to_json(summ)["metrics"] == to_json(alone)["metrics"]
        assert set(batch_cols) == set(cols)
        for name in ("z", "delta_s", "theta", "ctrl.depth.nn_out", "ctrl.depth.int_e_z"):
            np.testing.assert_array_equal(batch_cols[name], cols[name], err_msg=name)
    assert len({float(together[s.run_id][1]["delta_s"][-1]) for s in specs}) == 3


def test_a_short_training_run_is_reproducible(tmp_path):
    """The whole training path (weights files, runs on the batch engine, CMA-ES) in seconds, twice."""
    pytest.importorskip("cma")
    from auv_env.analysis import train_policy

    kw = dict(
        popsize=3,
        generations=2,
        overrides=["duration=11.0"],
        training=(("paper_case1_6dof_limited", (0, 1)),),
        workers=1,
    )
    best1, r1 = train_policy.train(tmp_path / "a", **kw)
    best2, r2 = train_policy.train(tmp_path / "b", **kw)
    assert best1 == best2 and [r["score"] for r in r1.history] == [r["score"] for r in r2.history]
    assert len(set(r["score"] for r in r1.history)) > 1  # the candidates' weights differ and matter
    assert len(list((tmp_path / "a" / "weights").glob("*.json"))) == 6
    # the best weights, flown alone by the scalar controller, give the training's best score
    path = nn_depth.save_net(tmp_path / "best.json", best1)
    over = ["duration=11.0", *NN, f"controller.depth.weights={json.dumps(str(path))}"]
    summary, _ = engine.simulate_one(single_run(load_scenario(LIMITED, over)))
    assert Objective().of([to_json(summary)]) == r1.score


def test_a_stage_over_some_weights_holds_the_others_and_flies_each_runs_own_overrides(tmp_path):
    """The sea stage's path: part of the weights searched, a run with its own override, scaled scores."""
    pytest.importorskip("cma")
    from auv_env.analysis import train_policy

    start = json.loads(nn_depth.SHIPPED.read_text())["weights"]
    runs = (
        ("paper_case1_6dof_limited", (0, 1), ()),
        ("near_surface_transit", (0, 1), ("disturbance.waves.seed=100",)),
    )
    scales = (0.7, 0.25)
    best, res = train_policy.train(
        tmp_path / "s",
        **ONE_SHORT_GENERATION,
        training=runs,
        start=start,
        searched=train_policy.SEA_SEARCHED,
        objective=Objective(scales=scales),
    )
    held = [i for i in range(nn_depth.N_WEIGHTS) if i not in train_policy.SEA_SEARCHED]
    assert len(held) == 42 and len(train_policy.SEA_SEARCHED) == 13  # W and b held; a, c, v searched
    files = sorted((tmp_path / "s" / "weights").glob("*.json"))
    assert len(files) == 3
    for f in files:
        w = json.loads(f.read_text())["weights"]
        assert [w[i] for i in held] == [start[i] for i in held]
    assert [best[i] for i in held] == [start[i] for i in held]
    # the first candidate is the start: its score is each run flown alone, over its scale
    alone = []
    for (scen, _, own), scale in zip(runs, scales):
        over = ["duration=11.0", "controller.depth.name=nn_depth", *own]
        summary, _ = engine.simulate_one(single_run(load_scenario(f"scenarios/{scen}.toml", over)))
        alone.append(to_json(summary))
    assert alone[1]["settings"]["disturbance"]["waves"]["seed"] == 100
    first = min(res.history, key=lambda r: r["candidate"])
    assert first["score"] == pytest.approx(Objective(scales=scales).of(alone), rel=1e-9)
    assert res.score <= first["score"]
    assert train_policy.runs_label(runs) == (
        "paper_case1_6dof_limited[0:1]+near_surface_transit{disturbance.waves.seed=100}[0:1]"
    )


def test_the_shipped_policy_reproduces_its_leaderboard_figure():
    """The 6-DOF paper task: the shipped weights fly the leaderboard row's RMS and verdict."""
    from auv_env.analysis import leaderboard

    row = leaderboard.load_results()["runs"]["paper_6dof_speed"]["nn_depth"]
    bench = next(b for b in leaderboard.BENCHMARKS if b.key == "paper_6dof_speed")
    over = [f"{bench.slot}.name=constant", f"{bench.slot}.name=nn_depth", f"{bench.slot}.sample_time=0.01"]
    (settings,) = leaderboard.benchmark_settings(bench, over)
    summary, _ = engine.simulate_one(single_run(load_scenario(LIMITED, over)))
    assert settings["controller"]["depth"]["name"] == "nn_depth"
    assert summary["verdict"] == row["verdict"] == "controlled"
    assert summary["metrics"]["rms_depth_error"] == pytest.approx(row["rms_depth_error"], rel=1e-12)
    # the figure the docs state (docs/guide/learning.md): 0.7720 m, 1.05x atsmc_ndo_sat's 0.735 m
    assert row["rms_depth_error"] == pytest.approx(0.7720, abs=5e-5)


def test_the_fit_recovers_a_network_that_made_the_data():
    """Cloning's least squares: fins made by a known network are fitted to within 1e-3 rad."""
    from auv_env.analysis import train_policy

    rng = np.random.default_rng(3)
    x = rng.uniform(-1.5, 1.5, (4000, len(nn_depth.FEATURES)))
    true = np.array(nn_depth.linear_start()) + 0.2 * rng.standard_normal(nn_depth.N_WEIGHTS)
    dmax = nn_depth.NnDepthSettings().delta_max
    y = np.array(
        [dmax * np.tanh(nn_depth._forward(list(r), nn_depth.Net.from_vector(true), np.tanh)) for r in x]
    )
    start = np.array(nn_depth.linear_start())
    start[len(nn_depth.FEATURES) + 1 :] = 0.1 * rng.standard_normal(
        nn_depth.N_WEIGHTS - len(nn_depth.FEATURES) - 1
    )
    assert train_policy.fit_loss(x, y, dmax, start) > 0.02
    w = train_policy.fit(x, y, dmax, start.tolist(), iterations=3000, l2=0.0)
    assert train_policy.fit_loss(x, y, dmax, w) < 1e-3


def test_cloning_flies_the_expert_first_and_is_reproducible(tmp_path):
    """DAgger's iteration 0 (beta = 1) is the expert's own run bit for bit; the cloning repeats exactly."""
    from auv_env.analysis import train_policy

    runs = (("paper_case1_6dof_limited", (0, 1)),)
    kw = dict(iterations=2, runs=runs, fit_iterations=200, overrides=["duration=11.0"])
    w1, rec1 = train_policy.clone(tmp_path / "a", **kw)
    w2, rec2 = train_policy.clone(tmp_path / "b", **kw)
    assert w1 == w2 and rec1 == rec2
    assert [r["beta"] for r in rec1] == [1.0, 0.5] and rec1[1]["samples"] == 2 * rec1[0]["samples"] == 2200
    over = ["duration=11.0", *NN[:1], f"controller.depth.name={train_policy.EXPERT}"]
    summary, cols = engine.simulate_one(single_run(load_scenario(LIMITED, over)))
    assert rec1[0]["flown_rms"] == [summary["metrics"]["rms_depth_error"]]
    # the recorded expert fins are the expert's commands of its own run
    x, y, _ = train_policy.collect(w1, 1.0, tmp_path / "c", runs, overrides=["duration=11.0"])
    np.testing.assert_array_equal(y, cols["delta_s_cmd"][: len(y)])
    assert x.shape == (1100, len(nn_depth.FEATURES))
    # the CMA-ES fine-tuning starts from the cloned weights: its first candidate is the clone itself
    pytest.importorskip("cma")
    best, res = train_policy.train(tmp_path / "t", **ONE_SHORT_GENERATION, training=runs, start=w1)
    path = nn_depth.save_net(tmp_path / "clone.json", w1)
    over = ["duration=11.0", *NN, f"controller.depth.weights={json.dumps(str(path))}"]
    alone, _ = engine.simulate_one(single_run(load_scenario(LIMITED, over)))
    first = min(res.history, key=lambda r: r["candidate"])
    # (equal up to the unit-cube round trip of the weights, ~1e-15 a weight)
    assert first["score"] == pytest.approx(Objective().of([to_json(alone)]), rel=1e-9)
    assert res.score <= first["score"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["--set", "duraton=11"],
            "error: --set duraton=11: unknown key 'duraton' (= 11); did you mean 'duration'?",
        ),
        (["--popsize", "1"], "error: --popsize 1: must be >= 2"),
    ],
)
def test_the_training_command_names_a_bad_setting_in_one_line(tmp_path, capsys, args, message):
    pytest.importorskip("cma")
    from auv_env.analysis import train_policy

    out = tmp_path / "t"
    assert train_policy.main(["--out", str(out), "--clone-iterations", "0", "--generations", "1", *args]) == 2
    assert capsys.readouterr().err.strip() == message
    assert not (out / "nn_depth.json").exists()  # nothing trained, no weights written
