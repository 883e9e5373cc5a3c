"""The leaderboard: verdicts, one controller's rows equal its run, a controller added by one command."""

import copy
import json
import math

import numpy as np
import pytest

from auv_env.analysis import leaderboard
from auv_env.scenario import build

# the paper's task on the reduced plant, 12 s (the metrics start at 10 s): short enough for the suite
TINY = [
    leaderboard.Benchmark(
        "tiny",
        "12 s of the paper's task, reduced plant",
        "paper_case1.toml",
        slot="controller",
        overrides=("duration=12",),
    )
]


def _columns(err: float, pitch: float, broached: float = 0.0) -> dict[str, np.ndarray]:
    t = np.arange(0.0, 20.0, 0.5)
    late = t >= 10.0
    return {
        "t": t,
        "z": 5.0 + np.where(late, err, 9.0),  # a 9 m error before t = 10 s does not count
        "z_ref": np.full_like(t, 5.0),
        "theta": np.where(late, pitch, 1.5),
        "env.broached": np.where(t == 15.0, broached, 0.0),
    }


def test_rows_take_the_verdict_of_auv_env_verdict():
    def row(status, cols, settings=None):
        return leaderboard._row(settings or {}, status, cols, {"rms_depth_error": 0.1}, 1.0, 2.0)

    assert row("ok", _columns(0.5, 0.3))["verdict"] == "controlled"
    assert row("ok", _columns(5.1, 0.3))["verdict"] == "lost"
    assert row("ok", _columns(0.5, math.radians(61)))["verdict"] == "lost"
    assert row("ok", _columns(0.5, 0.3, broached=1.0))["verdict"] == "surfaced"
    allowed = {"environment": {"allow_surfacing": True}}
    assert row("ok", _columns(0.5, 0.3, broached=1.0), allowed)["verdict"] == "controlled"
    # the scenario's own thresholds ([verdict]) are used
    assert row("ok", _columns(5.1, 0.3), {"verdict": {"max_depth_error": 6.0}})["verdict"] == "controlled"
    assert row("failed", None)["verdict"] == "diverged"
    r = row("ok", _columns(0.5, 0.3))
    assert r["max_abs_theta"] == pytest.approx(0.3) and r["max_depth_error"] != r["max_depth_error"]  # NaN
    assert leaderboard.verdict_counts(["controlled", "surfaced", "controlled", "lost"]) == (
        "2/4 controlled, 1 lost, 1 surfaced"
    )


def test_the_wave_benchmarks_have_a_bound_for_the_runs_that_stay_submerged():
    keys = {b.key: b for b in leaderboard.BENCHMARKS}
    for key in ("waves_depth_hold", "near_surface_transit", "monte_carlo_waves"):
        assert keys[key].bound and keys[key].sea
    assert keys["monte_carlo_waves"].runs == keys["monte_carlo"].runs == 16
    b = {"rms_depth_error": 0.05, "per_run_rms": [0.05], "status": ["Solve_Succeeded"], "runs": 1}
    rows = {
        "pid_depth": _ROW,  # stored before the sea facts: its verdict says it stayed under water
        "smc": {**_ROW, "verdict": "surfaced", "rms_depth_error": 2.0},
        "new": {**_ROW, "rms_depth_error": 0.2, "per_run_submerged": [True]},
    }
    text = leaderboard.render({"bounds": {"waves_depth_hold": b}, "runs": {"waves_depth_hold": rows}})
    assert leaderboard.SEA_NOTE in text
    assert "| `pid_depth` | controlled | 0.1 | 2.00x |" in text
    assert "| `new` | controlled | 0.2 | 4.00x |" in text
    assert "| `smc` | surfaced | 2 | (surfaced) |" in text
    # a Monte Carlo: over the first k draws of the row and the bound, all of them submerged
    mc = {"rms_depth_error": 0.1, "per_run_rms": [0.1, 0.1], "status": ["Solve_Succeeded"], "runs": 2}
    row = {**_ROW, "runs": 3, "per_run_rms": [0.2, 0.4, 9.0], "rms_depth_error": 3.2}
    one_broke = {**row, "per_run_submerged": [True, False, True]}
    third_broke = {**row, "per_run_submerged": [True, True, False]}
    runs = {"monte_carlo_waves": {"a": one_broke, "b": third_broke}}
    text = leaderboard.render({"bounds": {"monte_carlo_waves": mc}, "runs": runs})
    assert "| `a` | controlled | 3.2 | (surfaced) |" in text
    assert "| `b` | controlled | 3.2 | 3.00x |" in text  # the third draw is not among the bound's two


def test_a_rows_sea_facts_are_the_least_submerged_fraction_and_the_highest_hull_top():
    cols = {**_columns(0.5, 0.3), "env.submerged_fraction": np.linspace(1.0, 0.9, 40)}
    cols["env.hull_top"] = np.linspace(-2.0, 0.1, 40)
    r = leaderboard._row({}, "ok", cols, {"rms_depth_error": 0.1}, 1.0, 2.0)
    assert r["min_submerged_fraction"] == pytest.approx(0.9) and r["max_hull_top"] == pytest.approx(0.1)
    r = leaderboard._row({}, "ok", _columns(0.5, 0.3), {"rms_depth_error": 0.1}, 1.0, 2.0)
    assert math.isnan(r["min_submerged_fraction"]) and math.isnan(r["max_hull_top"])


_ROW = {
    "runs": 1,
    "verdict": "controlled",
    "rms_depth_error": 0.1,
    "max_depth_error": 0.2,
    "control_effort": 1.0,
    "saturation_fraction": 0.0,
    "real_time_factor": 3.0,
}


def test_rows_are_the_runs_and_a_controller_is_added_by_one_command(tmp_path, monkeypatch):
    monkeypatch.setattr(leaderboard, "BENCHMARKS", TINY)
    monkeypatch.setattr(leaderboard, "CONTROLLERS", ("pid_depth",))
    monkeypatch.setattr(leaderboard, "FIGURE_BENCHMARK", "none")
    res, md = tmp_path / "lb" / "results.json", tmp_path / "leaderboard.md"
    md.write_text("# Leaderboard\n\nintro\n\n<!-- leaderboard:begin -->\n<!-- leaderboard:end -->\n\nafter\n")
    args = ["--results", str(res), "--markdown", str(md), "--no-bound"]
    assert leaderboard.main(args) == 0
    stored = json.loads(res.read_text())
    # the row holds the run's own metrics
    settings = leaderboard.benchmark_settings(
        TINY[0], ["controller.name=pid_depth", "controller.sample_time=0.01"]
    )
    direct = build.run(settings[0]).metrics
    row = stored["runs"]["tiny"]["pid_depth"]
    assert row["rms_depth_error"] == pytest.approx(direct["rms_depth_error"], rel=1e-12)
    assert row["max_depth_error"] == pytest.approx(direct["max_depth_error"], rel=1e-12)
    # one command adds a controller (by registry name, with its settings) to the same table
    assert leaderboard.main([*args, "--add", "smc", "--set", "k1=1.5"]) == 0
    stored = json.loads(res.read_text())
    assert set(stored["runs"]["tiny"]) == {"pid_depth", "smc"}
    text = md.read_text()
    assert text.startswith("# Leaderboard\n\nintro\n") and text.rstrip().endswith("after")
    assert "| `pid_depth` |" in text and "| `smc` |" in text
    # --as stores the added controller's rows under a label, beside the row of its defaults
    assert (
        leaderboard.main([*args, "--add", "pid_depth", "--set", "kp_z=0.2", "--as", "pid_depth, tuned"]) == 0
    )
    stored = json.loads(res.read_text())
    assert set(stored["runs"]["tiny"]) == {"pid_depth", "smc", "pid_depth, tuned"}
    assert stored["runs"]["tiny"]["pid_depth"]["rms_depth_error"] == row["rms_depth_error"]
    assert stored["runs"]["tiny"]["pid_depth, tuned"]["rms_depth_error"] != row["rms_depth_error"]
    assert "| `pid_depth, tuned` |" in md.read_text()


def test_as_without_add_is_one_line_and_exit_2(tmp_path, capsys):
    res = tmp_path / "results.json"
    assert leaderboard.main(["--results", str(res), "--as", "x, tuned"]) == 2
    assert capsys.readouterr().err == "error: --as 'x, tuned': names the rows of --add NAME; give --add\n"
    assert not res.exists()


def test_each_controller_runs_on_its_own_defaults():
    # paper_case1.toml sets the paper's gains (k1 = 1.2, h3 = 1, ...): atsmc_ndo_sat must not inherit them
    bench = leaderboard.BENCHMARKS[0]
    over = leaderboard._controller_overrides(bench, "atsmc_ndo_sat", ["k2=0.4"])
    ctrl = leaderboard.benchmark_settings(bench, over)[0]["controller"]
    assert ctrl["name"] == "atsmc_ndo_sat"
    assert (ctrl["k1"], ctrl["h3"], ctrl["k2"]) == (0.85, 7.0, 0.4)


def test_a_sweep_benchmark_runs_on_the_sweep_engine_and_its_rows_are_the_runs():
    # two draws of the Monte Carlo over D_out, 10.5 s each (the metrics start at 10 s)
    bench = leaderboard.Benchmark(
        "mc", "two draws", "monte_carlo_disturbance.toml", runs=2, overrides=("duration=10.5",)
    )
    row = leaderboard.run_benchmark(bench, "pid_depth", workers=2)
    specs = leaderboard.benchmark_specs(bench, leaderboard._controller_overrides(bench, "pid_depth", []))
    direct = [build.run(s.settings).metrics["rms_depth_error"] for s in specs]
    assert row["runs"] == 2 and len(set(direct)) == 2  # two different draws
    np.testing.assert_allclose(row["per_run_rms"], direct, rtol=1e-12)
    assert row["rms_depth_error"] == pytest.approx(np.mean(direct), rel=1e-12)
    assert row["rms_depth_error_worst"] == pytest.approx(max(direct), rel=1e-12)
    assert row["verdict"] == "2/2 controlled"


def test_the_ratio_compares_the_same_runs():
    bound = {"rms_depth_error": 0.15, "per_run_rms": [0.1, 0.2]}
    row = {"rms_depth_error": 2.0, "per_run_rms": [1.0, 3.0, 2.0, 2.0]}
    assert leaderboard.matched(row, bound) == (2.0, pytest.approx(0.15))  # the first two of each
    assert leaderboard.matched({**row, "per_run_rms": [1.0, 3.0]}, bound) == (2.0, 0.15)
    assert leaderboard.matched(row, None) == (2.0, None)


def test_merge_a_later_files_rows_and_bounds_replace_the_earlier_ones():
    old_bound = {"rms_depth_error": 0.15, "per_run_rms": [0.1, 0.2], "runs": 2}
    results = {
        "bounds": {"mc": old_bound, "one": {"rms_depth_error": 0.3, "per_run_rms": [0.3], "runs": 1}},
        "runs": {"mc": {"nmpc_depth": {**_ROW, "rms_depth_error": 3.0}, "pid_depth": _ROW}},
    }
    new_bound = {"rms_depth_error": 0.2, "per_run_rms": [0.1, 0.2, 0.3], "runs": 3}
    other = {
        "bounds": {"mc": new_bound, "one": {"rms_depth_error": 0.25, "per_run_rms": [0.25], "runs": 1}},
        "runs": {"mc": {"nmpc_depth": {**_ROW, "rms_depth_error": 2.0}}, "new": {"smc": _ROW}},
    }
    out = leaderboard.merge(results, other)
    # the later row replaces the row of the same (benchmark, controller); the others stay
    assert out["runs"]["mc"]["nmpc_depth"]["rms_depth_error"] == 2.0
    assert out["runs"]["mc"]["pid_depth"] is _ROW and out["runs"]["new"] == {"smc": _ROW}
    # the later bound replaces the earlier one, over more draws or recomputed with other values
    assert out["bounds"]["mc"] == new_bound and out["bounds"]["one"]["rms_depth_error"] == 0.25
    # but a stale copy (the same bound over fewer of its draws) loses nothing ...
    stale = {"rms_depth_error": 0.1, "per_run_rms": [0.1 * (1 + 1e-9)], "runs": 1}
    assert leaderboard.merge(out, {"bounds": {"mc": stale}})["bounds"]["mc"] == new_bound
    # ... and adds what it has more (here its fin-only bound)
    stale_nom = {**stale, "rms_depth_error_nominal_thrust": 0.5, "per_run_rms_nominal_thrust": [0.5]}
    both = leaderboard.merge(out, {"bounds": {"mc": stale_nom}})["bounds"]["mc"]
    assert both["per_run_rms"] == [0.1, 0.2, 0.3] and both["runs"] == 3
    assert both["per_run_rms_nominal_thrust"] == [0.5] and both["rms_depth_error_nominal_thrust"] == 0.5
    # while a bound over fewer draws with other values (recomputed by other code) replaces it
    other_code = {"rms_depth_error": 0.09, "per_run_rms": [0.09], "runs": 1}
    assert leaderboard.merge(out, {"bounds": {"mc": other_code}})["bounds"]["mc"] == other_code


def test_merge_from_the_command_line_lets_a_later_files_row_replace(tmp_path, monkeypatch):
    monkeypatch.setattr(leaderboard, "BENCHMARKS", TINY)
    monkeypatch.setattr(leaderboard, "FIGURE_BENCHMARK", "none")
    first, second = tmp_path / "a" / "results.json", tmp_path / "b.json"
    first.parent.mkdir()
    bound = {"rms_depth_error": 0.1, "per_run_rms": [0.1], "status": ["Solve_Succeeded"], "runs": 1}
    first.write_text(json.dumps({"bounds": {"tiny": bound}, "runs": {"tiny": {"pid_depth": _ROW}}}))
    later = {**_ROW, "rms_depth_error": 0.3}
    second.write_text(json.dumps({"bounds": {}, "runs": {"tiny": {"pid_depth": later}}}))
    md = tmp_path / "lb.md"
    assert leaderboard.main(["--results", str(first), "--markdown", str(md), "--merge", str(second)]) == 0
    stored = json.loads(first.read_text())
    assert stored["runs"]["tiny"]["pid_depth"]["rms_depth_error"] == 0.3
    assert "| `pid_depth` | controlled | 0.3 | 3.00x |" in md.read_text()


def test_the_fin_only_ratio_compares_the_same_draws():
    b = {
        "rms_depth_error": 0.15,
        "per_run_rms": [0.1, 0.2],
        "rms_depth_error_nominal_thrust": 0.5,
        "per_run_rms_nominal_thrust": [0.4, 0.6],
    }
    row = {"rms_depth_error": 2.0, "per_run_rms": [1.0, 3.0, 2.0, 2.0]}
    assert leaderboard.matched(row, b, "rms_depth_error_nominal_thrust") == (2.0, pytest.approx(0.5))
    assert leaderboard.matched({**row, "per_run_rms": [1.0]}, b, "rms_depth_error_nominal_thrust") == (
        1.0,
        pytest.approx(0.4),
    )
    assert leaderboard.matched(row, {"rms_depth_error": 0.1}, "rms_depth_error_nominal_thrust") == (2.0, None)
    bounds = {"monte_carlo": {**b, "status": ["Solve_Succeeded"], "runs": 2}}
    text = leaderboard.render({"bounds": bounds, "runs": {"monte_carlo": {"x": {**_ROW, "runs": 4, **row}}}})
    assert "| `x` | controlled | 2 | 13.33x | 4.00x |" in text


def test_a_draw_without_a_fin_only_bound_is_left_out_of_its_ratio():
    nan, ok = float("nan"), "Solve_Succeeded"
    b = {
        "rms_depth_error": 0.2,
        "per_run_rms": [0.1, 0.2, 0.3],
        "status": ["Solve_Succeeded"],
        "runs": 3,
        "rms_depth_error_nominal_thrust": nan,
        "per_run_rms_nominal_thrust": [0.5, nan, 1.5],
        "per_run_status_nominal_thrust": [ok, "Infeasible_Problem_Detected", ok],
    }
    row = {**_ROW, "runs": 3, "per_run_rms": [1.0, 9.0, 3.0], "rms_depth_error": 13 / 3}
    assert leaderboard.matched(row, b, "rms_depth_error_nominal_thrust") == (2.0, 1.0)  # draws 0 and 2
    assert leaderboard.matched(row, b) == (13 / 3, 0.2)
    text = leaderboard.render({"bounds": {"monte_carlo": b}, "runs": {"monte_carlo": {"x": row}}})
    assert "(the fin alone) 1 m over 2 draws, none for draw 1 (IPOPT: Infeasible_Problem_Detected" in text
    assert "| `x` | controlled | 4.33 | 21.67x | 2.00x |" in text


def test_a_fin_only_bound_over_fewer_draws_says_so_and_compares_those():
    b = {"rms_depth_error": 0.2, "per_run_rms": [0.1, 0.3], "status": ["Solve_Succeeded"], "runs": 2}
    b.update(rms_depth_error_nominal_thrust=0.5, per_run_rms_nominal_thrust=[0.5])
    row = {**_ROW, "runs": 2, "per_run_rms": [1.0, 3.0], "rms_depth_error": 2.0}
    text = leaderboard.render({"bounds": {"monte_carlo": b}, "runs": {"monte_carlo": {"x": row}}})
    assert "(the fin alone) 0.5 m over the first 1 draw." in text
    assert "| `x` | controlled | 2 | 10.00x | 2.00x |" in text  # fin-only: the first draw of each


# ------------------------------------------------------------------------------------------
# a bound that is always a bound


def test_no_stored_row_beats_its_bound_on_any_draw_it_shares():
    results = leaderboard.load_results()
    assert leaderboard.violations(results) == []
    # and the check is live: every stored benchmark with a bound has rows and per-draw values
    for key, b in results["bounds"].items():
        assert results["runs"].get(key), key
        per = b.get("per_run_rms")
        assert per and all(math.isfinite(v) for v in per), key


def test_the_page_refuses_a_ratio_below_one_naming_the_row_and_the_bound():
    results = copy.deepcopy(leaderboard.load_results())
    b = results["bounds"]["paper_6dof_speed"]
    b["per_run_rms"], b["rms_depth_error"] = [0.85], 0.85  # a bound IPOPT left at a local optimum
    rows = results["runs"]["paper_6dof_speed"]
    row, nn = rows["atsmc_ndo_sat"]["rms_depth_error"], rows["nn_depth"]["rms_depth_error"]
    assert [k for k, r in rows.items() if r["rms_depth_error"] < 0.85] == ["atsmc_ndo_sat", "nn_depth"]
    with pytest.raises(leaderboard.BoundViolation) as err:
        leaderboard.render(results)
    assert str(err.value).endswith(
        f"paper_6dof_speed: row atsmc_ndo_sat beats the bound on draw 0 (RMS {row:.6g} m < bound 0.85 m, "
        f"ratio {row / 0.85:.3f}x); paper_6dof_speed: row nn_depth beats the bound on draw 0 "
        f"(RMS {nn:.6g} m < bound 0.85 m, ratio {nn / 0.85:.3f}x)"
    )
    assert str(err.value).startswith("the leaderboard does not publish a ratio below 1")


def test_a_beaten_bound_is_re_solved_from_the_rows_flown_trajectory():
    results = copy.deepcopy(leaderboard.load_results())
    results["runs"] = {"paper_reduced": {"atsmc_ndo": results["runs"]["paper_reduced"]["atsmc_ndo"]}}
    stored = results["bounds"]["paper_reduced"]["rms_depth_error"]
    results["bounds"] = {"paper_reduced": {"rms_depth_error": 0.02, "per_run_rms": [0.02], "runs": 1}}
    assert [v["controller"] for v in leaderboard.violations(results)] == ["atsmc_ndo"]
    assert leaderboard.resolve_violations(results) == []
    b = results["bounds"]["paper_reduced"]
    assert b["per_run_start"] == ["atsmc_ndo's flown trajectory"]
    # from the flown trajectory IPOPT finds the stored optimum again (the reduced plant's NLP)
    assert b["rms_depth_error"] == pytest.approx(stored, rel=0.02)
    assert b["rms_depth_error"] < results["runs"]["paper_reduced"]["atsmc_ndo"]["rms_depth_error"]


def test_the_bound_is_also_solved_from_the_best_rows_flown_trajectory():
    results = leaderboard.load_results()
    rows = results["runs"]["paper_reduced"]
    assert leaderboard.best_row(rows, 0) == "atsmc_ndo"  # the least RMS on the one draw
    bench = next(b for b in leaderboard.BENCHMARKS if b.key == "paper_reduced")
    out = leaderboard.bound_benchmark(bench, rows=rows)
    assert out["per_run_start"][0] in ("saturated cascaded PD", "atsmc_ndo's flown trajectory")
    stored = results["bounds"]["paper_reduced"]["rms_depth_error"]
    assert out["rms_depth_error"] <= stored * (1 + 1e-3)  # the least of the two solves
    assert out["rms_depth_error"] < rows["atsmc_ndo"]["rms_depth_error"]
