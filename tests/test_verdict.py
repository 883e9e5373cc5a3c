"""Run verdicts (auv_env.task.verdict): synthetic runs with known answers, and the shipped scenarios."""

import json
import math

import numpy as np
import pytest
from shipped_runs import shipped_run

from auv_env.runs import outputs
from auv_env.task import verdict


def _cols(n=2001, dt=0.05, e=0.1, theta=0.1, **extra):
    t = np.arange(n) * dt
    cols = {"t": t, "z_ref": np.full(n, 5.0), "z": 5.0 + e * np.sin(t), "theta": theta * np.cos(t)}
    cols.update(extra)
    return cols


def test_synthetic_verdicts_follow_the_thresholds():
    assert verdict.judge("ok", _cols()) == "controlled"
    assert verdict.judge("failed", _cols()) == "diverged"
    # 6 m error after t = 10 s: lost; the same error before t = 10 s is the transient, not judged
    big = _cols(e=6.0)
    assert verdict.judge("ok", big) == "lost"
    t = big["t"]
    early = _cols()
    early["z"] = np.where(t < 10.0, 11.5, 5.0)
    assert verdict.judge("ok", early) == "controlled"
    assert verdict.facts(early)["max_depth_error"] == 0.0
    # pitch 61 deg after t_start: lost; 59 deg: controlled
    assert verdict.judge("ok", _cols(theta=math.radians(61.0))) == "lost"
    assert verdict.judge("ok", _cols(theta=math.radians(59.0))) == "controlled"
    # thresholds are settings
    loose = {"verdict": {"max_depth_error": 7.0, "t_start": 10.0, "max_pitch": 1.2}}
    assert verdict.judge("ok", big, loose) == "controlled"
    assert verdict.judge("ok", _cols(theta=math.radians(61.0)), loose) == "controlled"
    assert verdict.judge("ok", _cols(e=0.5), {"verdict": {"max_depth_error": 0.4}}) == "lost"


def test_surfaced_needs_the_broach_column_and_surfacing_not_allowed():
    n = 2001
    broached = np.zeros(n)
    broached[1234:1300] = 1.0
    c = _cols(**{"env.broached": broached})
    assert verdict.judge("ok", c) == "surfaced"
    f = verdict.facts(c)
    assert f["broached"] and f["first_broach"] == pytest.approx(1234 * 0.05)
    assert verdict.judge("ok", c, {"environment": {"allow_surfacing": True}}) == "controlled"
    # surfaced takes precedence over lost; diverged over everything
    assert verdict.judge("ok", _cols(e=6.0, **{"env.broached": broached})) == "surfaced"
    assert verdict.judge("failed", c) == "diverged"
    # no column (today's plants) or never 1: not surfaced
    assert verdict.judge("ok", _cols(**{"env.broached": np.zeros(n)})) == "controlled"


def test_reason_names_the_numbers():
    r = verdict.reason("lost", _cols(e=6.0))
    assert "max |z - z_ref| over t >= 10 s = 6 m (limit 5 m)" in r and "limit 60 deg" in r


def test_summary_and_sweep_table_carry_the_verdict(tmp_path):
    base = {
        "run_id": "a",
        "settings": {"name": "x"},
        "swept": {},
        "source": "f",
        "error": None,
        "failed_at": None,
        "metrics": {},
        "wall_time_s": 1.0,
        "real_time_factor": 2.0,
        "timeseries": False,
    }
    s_ok = outputs.make_summary(**base, status="ok", verdict="lost")
    s_bad = outputs.make_summary(**{**base, "run_id": "b"}, status="failed")
    assert s_ok["verdict"] == "lost" and s_bad["verdict"] == "diverged"
    outputs.write_sweep_summary(tmp_path, [s_ok, s_bad], [])
    table = outputs.read_sweep_summary(tmp_path)
    assert list(table["verdict"]) == ["lost", "diverged"]


@pytest.mark.parametrize(
    "name, expected",
    [("paper_case1", "controlled"), ("paper_case1_6dof_limited", "lost"), ("paper_case1_6dof", "diverged")],
)
def test_shipped_scenarios_verdicts(name, expected):
    folder = shipped_run(name)
    s = json.loads((folder / outputs.SUMMARY).read_text())
    assert s["verdict"] == expected
    if expected == "lost":
        # the study's numbers: 41.6 m from the reference, the vehicle pitched beyond 60 deg
        f = verdict.facts(outputs.read_timeseries(folder), s["settings"])
        assert f["max_depth_error"] == pytest.approx(41.58, abs=0.05)
        assert math.degrees(f["max_abs_pitch"]) > 80.0
