"""analysis.assumptions and `auv assumptions`: verdicts on both plants, thresholds, the report's files."""

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from auv_env import cli
from auv_env.analysis import assumptions
from auv_env.core import paths
from auv_env.runs import batch
from auv_env.scenario import load_scenario, single_run


def _write_run(out, name, *overrides):
    spec = single_run(load_scenario(paths.scenarios_dir() / name, list(overrides)))
    batch.run_many([spec], out, workers=1, progress=False)
    return out / spec.run_id


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs")
    return {
        # the paper's Case 1 on the reduced plant, without D_out (30 s), and 5 s of the 6-DOF plant
        "reduced": _write_run(out, "paper_case1.toml", "duration=30", "disturbance.d_out.kind=none"),
        "sixdof": _write_run(out, "paper_case1_6dof_limited.toml", "duration=5"),
    }


def _by_key(checks):
    return {c.key: c for c in checks}


def test_on_the_reduced_plant_the_model_assumptions_hold(runs):
    r = assumptions.load_run(runs["reduced"])
    checks = _by_key(assumptions.check_run(r.columns, U_c=r.U_c)[0])
    for key in ("w", "w_dot", "u", "depth_rate", "pitch_residual", "roll"):
        assert checks[key].holds is True, key
        assert checks[key].first_failure is None and checks[key].fraction_failing == 0.0
    assert checks["w"].stats["all"] == (0.0, 0.0)
    assert checks["depth_rate"].stats["all"][0] <= 1e-12
    assert checks["pitch_residual"].stats["all"][0] <= 1e-8  # N m
    # what the paper itself violates on its own plant: the initial transient's pitch (D_1) and fin
    assert checks["D1"].holds is False and checks["D1"].first_failure < 1.0
    assert checks["fins"].holds is False and checks["fins"].first_failure == 0.0
    assert checks["ndo"].holds is None  # no D_out in this run: nothing to estimate


def test_on_the_6dof_plant_w_zero_fails(runs):
    r = assumptions.load_run(runs["sixdof"])
    checks, sc = assumptions.check_run(r.columns, U_c=r.U_c)
    c = _by_key(checks)
    assert sc["fin_moment"] == pytest.approx(6.15 * 1.54**2 * 0.2374, rel=1e-12)
    assert sc["depth_rate"] == pytest.approx(1.5 * math.pi / 10, rel=1e-3)
    assert c["w"].threshold == pytest.approx(0.1 * 1.5 * math.pi / 10, rel=1e-3)
    assert c["w"].holds is False
    # the first sample beyond 0.047 m/s: the fin at +0.237 rad lifts the buoyant vehicle within 0.3 s
    assert 0.0 < c["w"].first_failure < 0.5
    t = r.columns["t"]
    w = r.columns["w"]
    assert c["w"].first_failure == t[np.argmax(np.abs(w) > c["w"].threshold)]
    assert c["w"].stats["all"][0] == pytest.approx(np.max(np.abs(w)))
    assert c["pitch_residual"].holds is False and c["u"].holds is False and c["fins"].holds is False
    # a threshold set by name changes the verdict
    loose = _by_key(assumptions.check_run(r.columns, U_c=r.U_c, thresholds={"w": 10.0})[0])
    assert loose["w"].holds is True and loose["w"].threshold == 10.0
    with pytest.raises(KeyError, match="unknown threshold 'v'"):
        assumptions.check_run(r.columns, U_c=r.U_c, thresholds={"v": 1.0})


def test_cli_report_with_comparison(runs, tmp_path):
    out = tmp_path / "rep"
    res = CliRunner().invoke(
        cli.main,
        ["assumptions", str(runs["sixdof"]), "--compare", str(runs["reduced"]), "--out", str(out)],
        catch_exceptions=False,
    )
    assert res.exit_code == 0, res.output
    assert res.output.strip() == f"report: {out / 'assumptions.md'}"
    md = (out / "assumptions.md").read_text()
    w_rows = [ln for ln in md.splitlines() if ln.startswith("| w = 0 (heave velocity)")]
    assert len(w_rows) == 2  # one per run
    assert "**fails**" in w_rows[0] and "**holds**" in w_rows[1]
    assert "## Side by side" in md and "![compare](compare.png)" in md
    for png in ("run0_assumptions.png", "run0_ndo.png", "run1_assumptions.png", "compare.png"):
        assert (out / png).stat().st_size > 10_000, png
    data = json.loads((out / "assumptions.json").read_text())
    keys = [c["key"] for c in data["runs"][0]["checks"]]
    assert keys == ["w", "w_dot", "u", "D1", "depth_rate", "pitch_residual", "roll", "fins", "ndo"]


def test_cli_errors(runs, tmp_path):
    res = CliRunner().invoke(
        cli.main, ["assumptions", str(runs["sixdof"]), "--threshold", "v=1", "--out", str(tmp_path / "x")]
    )
    assert res.exit_code == 2 and "unknown threshold 'v'" in res.output
    res = CliRunner().invoke(cli.main, ["assumptions", str(runs["sixdof"]), "--threshold", "w"])
    assert res.exit_code == 2 and "is not NAME=NUMBER" in res.output
    res = CliRunner().invoke(cli.main, ["assumptions", str(tmp_path)])
    assert res.exit_code == 2 and "has no timeseries.parquet" in res.output
    assert CliRunner().invoke(cli.main, ["assumptions", "--help"]).exit_code == 0
