"""The study's verdict is auv_env.task.verdict's rule (one rule), and gives the verdicts it gave.

``studies.study_runs.verdict`` used to repeat the rule (max |e| over t >= 10 s below 5 m and
max |theta| over t >= 10 s below 60 deg, else lost; a failed run diverged); it now calls
``auv_env.task.verdict.decide`` with the verdict's default thresholds. The two agree on every finite
fact away from the exact thresholds, and on the study's runs of the reduced plant.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_env.core.vehicle import load_vehicle_params
from auv_env.scenario import build, load_scenario
from auv_env.task import verdict
from studies import study_runs


def _former_rule(f):
    """The study's own rule before it used auv_env.task.verdict (copied from studies/study_runs.py)."""
    if f["status"] != "ok":
        return "diverged"
    if not (f.get("max_depth_error", math.inf) < 5.0) or not (f["max_abs_theta_deg"] < 60.0):
        return "lost"
    return "controlled"


def test_the_study_thresholds_are_the_verdicts_defaults():
    assert study_runs.LOST_DEPTH_ERROR == verdict.DEFAULTS["max_depth_error"] == 5.0
    assert study_runs.LOST_PITCH == verdict.DEFAULTS["max_pitch"] == math.radians(60.0)
    assert study_runs.T_TRANSIENT == verdict.DEFAULTS["t_start"] == 10.0


def test_the_study_verdict_is_the_former_rule_on_any_facts():
    rng = np.random.default_rng(14)
    n = 0
    for _ in range(5000):
        f = {
            "status": "ok" if rng.random() < 0.9 else "failed",
            "max_depth_error": float(rng.uniform(0.0, 10.0)),
            "max_abs_theta_deg": float(rng.uniform(0.0, 120.0)),
        }
        assert study_runs.verdict(f) == _former_rule(f), f
        n += study_runs.verdict(f) == "lost"
    assert 2000 < n < 4000  # both sides of both thresholds were drawn
    # just either side of each threshold
    for e, th in ((4.999, 59.99), (5.001, 59.99), (4.999, 60.01), (0.0, 0.0)):
        f = {"status": "ok", "max_depth_error": e, "max_abs_theta_deg": th}
        assert study_runs.verdict(f) == _former_rule(f)


@pytest.mark.parametrize(("limited", "expected"), [(False, "controlled"), (True, "lost")])
def test_the_study_verdict_of_a_run_is_the_verdict_of_its_columns(limited, expected):
    """The study's Case 1 of the reduced plant (its first 20 s), unlimited and with the REMUS fins."""
    vp = load_vehicle_params()
    ov = ["duration=20.0"] + ([f"actuators.fin_limit={vp.fin_limit!r}"] if limited else [])
    s = load_scenario("scenarios/paper_case1.toml", ov).settings
    r = build.run(s)
    f = study_runs.facts_of({"status": r.status, "metrics": r.metrics}, r.columns, vp.fin_limit)
    assert f["verdict"] == _former_rule(f) == verdict.judge(r.status, r.columns, s) == expected
