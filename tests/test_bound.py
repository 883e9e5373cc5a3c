"""The tracking bound (analysis.bound): IPOPT converges, and the optimum is achieved on the 6-DOF plant."""

import dataclasses

import numpy as np
import pytest

from auv_env.analysis import bound
from auv_env.scenario.load import load_scenario
from tests.bound_helpers import fly_optimum

# 20 s of the paper's task on the 6-DOF plant with real fins, D_out (at 0.4 of the paper's
# amplitudes) from t = 8 s, the cost window from t = 5 s: short enough for the suite
SHORT = [
    "duration=20",
    "disturbance.d_out.t_start=8",
    "disturbance.d_out.t_end=20",
    "disturbance.d_out.scale=0.4",
]
OPTIONS = bound.BoundOptions(window_start=5.0)


def _settings(extra=()):
    return load_scenario("scenarios/paper_case1_6dof_limited.toml", SHORT + list(extra)).settings


@pytest.fixture(scope="module")
def solved():
    s = _settings()
    return s, bound.compute_bound(s, OPTIONS)


def test_ipopt_converges_and_the_cost_is_the_samples_cost(solved):
    _, r = solved
    assert r.solver["status"] == "Solve_Succeeded" and r.solver["success"]
    assert r.solver["tol"] == 1e-8
    # each interval re-integrated from its node on the plant step lands on the next node
    assert r.node_vs_resim < 1e-5
    # the trapezoidal cost on the nodes equals the rectangle sum of the samples over t >= 5 s
    c = r.columns
    w = c["t"] >= 5.0
    e = c["z"][w] - c["z_ref"][w]
    assert float(np.sum(e * e) * 0.01) == pytest.approx(r.cost_tracking, rel=0.02, abs=1e-6)
    assert r.cost == pytest.approx(r.cost_tracking + r.cost_fin, rel=1e-6, abs=1e-9)
    # within the limits
    assert np.max(np.abs(r.nodes["delta_s"])) <= 0.2374 + 1e-8
    assert np.max(np.abs(r.nodes["theta"])) <= bound.MAX_PITCH + 1e-8
    assert np.all((r.nodes["thrust"] >= -1e-8) & (r.nodes["thrust"] <= 10 + 1e-8))


def _fly(settings, r):
    return fly_optimum(settings, r, OPTIONS.interval)


def test_the_optimum_is_achieved_on_the_6dof_plant_without_the_propeller_roll_torque():
    # K_prop = 0: the plant stays in the vertical plane and follows the optimum to millimetres
    s = _settings(["plant.overrides.K_prop=0.0"])
    r = bound.compute_bound(s, OPTIONS)
    assert r.solver["success"]
    assert _fly(s, r) < 0.01


def test_the_optimum_is_achieved_on_the_6dof_plant_to_within_the_roll_coupling(solved):
    # the propeller's roll torque rolls the real vehicle (outside the vertical-plane model): the
    # optimum is followed to within 0.15 m (measured 0.12 m)
    s, r = solved
    assert _fly(s, r) < 0.15


def test_bad_interval_is_refused():
    with pytest.raises(
        ValueError, match=r"bound interval 0.0075 s must be an even multiple of plant.timestep"
    ):
        bound.compute_bound(_settings(), bound.BoundOptions(interval=0.0075))
    with pytest.raises(ValueError, match=r"BoundOptions.substeps = 0 is out of range"):
        bound.BoundOptions(substeps=0)


def test_one_nlp_serves_every_draw_and_both_thrust_modes():
    # 8 s (80 intervals, D_out from 2 s): two draws of the disturbance (another D_out scale, a
    # current) and the fin-only bound solved on one cached NLP give the numbers of an NLP built
    # for each
    opts = bound.BoundOptions(window_start=3.0)
    short = ["duration=8", "disturbance.d_out.t_start=2", "disturbance.d_out.t_end=8"]
    current = ["disturbance.current.kind=constant", "disturbance.current.ned=[0.2, 0.0, 0.05]"]
    a = load_scenario("scenarios/paper_case1_6dof_limited.toml", short).settings
    b = load_scenario(
        "scenarios/paper_case1_6dof_limited.toml", [*short, "disturbance.d_out.scale=0.5", *current]
    ).settings
    cache = bound.SolverCache()
    ra = bound.compute_bound(a, opts, cache=cache)
    rb = bound.compute_bound(b, opts, cache=cache)
    rn = bound.compute_bound(b, dataclasses.replace(opts, thrust="nominal"), cache=cache)
    assert cache.built == 1 and rn.solver["nlps_built"] == 1
    assert ra.solver["success"] and rb.solver["success"] and rn.solver["success"]
    assert abs(ra.cost - rb.cost) > 1e-3 * ra.cost  # two different problems
    fresh = bound.compute_bound(b, opts)
    assert fresh.solver["nlps_built"] == 1
    assert rb.cost == pytest.approx(fresh.cost, rel=1e-9)
    np.testing.assert_allclose(rb.nodes["z"], fresh.nodes["z"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(rb.nodes["delta_s"], fresh.nodes["delta_s"], rtol=0, atol=1e-9)
    assert np.all(rn.nodes["thrust"] == pytest.approx(rn.nodes["thrust"][0]))  # held at X_prop
    assert rn.cost >= rb.cost * (1 - 1e-6)  # the fin alone can do no better
