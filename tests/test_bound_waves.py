"""The bound under waves (auv_env.analysis.bound with the vplane wave model).

The optimum is achieved on the 6-DOF plant with the same sea, and the hull-top constraint keeps
the optimum under the wave surface where tracking the reference would break it.
"""

import dataclasses

import numpy as np
import pytest

from auv_env.analysis import bound
from auv_env.plants import vplane
from auv_env.scenario.load import load_scenario
from tests.bound_helpers import fly_optimum

# 8 s of the regular-wave depth hold (H = 2 m, T = 6 s at 5 m), the cost window from t = 3 s
OPTIONS = bound.BoundOptions(window_start=3.0)


def _settings(extra=(), duration=8):
    return load_scenario("scenarios/waves_depth_hold.toml", [f"duration={duration}", *extra]).settings


def _fly(settings, r):
    return fly_optimum(settings, r, OPTIONS.interval)


def test_the_wave_optimum_is_achieved_on_the_6dof_plant_with_the_same_sea():
    # K_prop = 0: the plant stays in the vertical plane; the waves act on it as on the model.
    # 16 s (nearly three wave periods; the fin at its limit at 62 % of the nodes)
    s = _settings(["plant.overrides.K_prop=0.0"], duration=16)
    r = bound.compute_bound(s, OPTIONS)
    assert r.solver["success"] and r.solver["waves"]
    assert r.solver["hull_constraint"].startswith("inactive")
    assert r.node_vs_resim < 1e-5
    assert r.metrics["max_hull_top"] < -2.0  # 5 m down, 1 m waves
    # the plant, in the same sea, follows the optimum to millimetres (measured 1.9 mm); in calm
    # water the same fin and thrust history, with the same feedback, ends metres off (measured
    # 2.1 m): the model's waves are the plant's
    assert _fly(s, r) < 0.01
    calm = _settings(["plant.overrides.K_prop=0.0", "disturbance.waves.kind=none"], duration=16)
    assert _fly(calm, r) > 0.5


def test_the_hull_stays_under_the_wave_surface():
    # a reference at 0.2 m under 1 m waves; the optimum without the constraint keeps its top
    # 0.48 m under the surface (it meets crests there), so ask for 0.6 m of clearance: the
    # constraint must be imposed, hold at every node and station, and be active
    s = _settings(["initial.position=[0.0, 0.0, 0.8]", "reference.depth.value=0.2"])
    clearance = 0.6
    r = bound.compute_bound(s, dataclasses.replace(OPTIONS, hull_clearance=clearance))
    assert r.solver["success"]
    assert r.solver["hull_constraint"].startswith("imposed")
    model = vplane.model_for(s)
    x = np.column_stack([r.nodes[n] for n in model.states])
    tops = np.asarray(model.hull_top.map(len(x))(x.T, r.nodes["t"]))
    assert np.max(tops) < -clearance + 1e-6  # at the nodes, within IPOPT's tolerance
    assert np.max(tops) > -clearance - 1e-3  # and active
    assert r.metrics["max_hull_top"] < -clearance + 0.05  # between the nodes (re-simulation)


def test_bad_hull_options_are_refused():
    with pytest.raises(ValueError, match=r"BoundOptions.hull_clearance = -1.0 is out of range"):
        bound.BoundOptions(hull_clearance=-1.0)
    with pytest.raises(ValueError, match=r"BoundOptions.hull_constraint = 'x' is out of range"):
        bound.BoundOptions(hull_constraint="x")
