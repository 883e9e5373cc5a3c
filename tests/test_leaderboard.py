"""The leaderboard: verdicts, one controller's rows equal its run, a controller added by one command."""

import json
import math

import pytest

from auv_env import leaderboard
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


def test_verdicts():
    assert leaderboard.verdict("ok", 0.5, 0.3) == "controlled"
    assert leaderboard.verdict("ok", 5.1, 0.3) == "lost"
    assert leaderboard.verdict("ok", 0.5, math.radians(61)) == "lost"
    assert leaderboard.verdict("ok", math.nan, 0.3) == "lost"
    assert leaderboard.verdict("failed", 0.5, 0.3) == "diverged"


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


def test_each_controller_runs_on_its_own_defaults():
    # paper_case1.toml sets the paper's gains (k1 = 1.2, h3 = 1, ...): atsmc_ndo_sat must not inherit them
    bench = leaderboard.BENCHMARKS[0]
    over = leaderboard._controller_overrides(bench, "atsmc_ndo_sat", ["k2=0.4"])
    ctrl = leaderboard.benchmark_settings(bench, over)[0]["controller"]
    assert ctrl["name"] == "atsmc_ndo_sat"
    assert (ctrl["k1"], ctrl["h3"], ctrl["k2"]) == (0.85, 7.0, 0.4)
