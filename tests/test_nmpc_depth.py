"""nmpc_depth: its settings, its disturbance observer and its closed loop on the 6-DOF plant."""

import math

import numpy as np
import pytest

from auv_env.contracts import InitialState
from auv_env.disturbances import ConstantMoment
from auv_env.plants.mujoco6dof import Mujoco6DOF
from auv_env.references import Constant
from auv_env.runner import run_closed_loop
from controllers import SettingsError
from controllers.nmpc_depth import SIGNALS, NmpcDepth, solve_time_summary
from controllers.registry import make_controller

U0 = 1.54
INITIAL = InitialState(position_ned=(0.0, 0.0, 5.0), nu=(U0, 0.0, 0.0, 0.0, 0.0, 0.0))


def test_registered_with_its_settings_checked():
    ctl = make_controller("nmpc_depth", horizon=10)
    assert isinstance(ctl, NmpcDepth) and ctl.channels == {"delta_s"}
    with pytest.raises(
        SettingsError, match=r"NmpcDepthSettings\.horizon = 1 is out of range: must be an integer >= 2"
    ):
        make_controller("nmpc_depth", horizon=1)
    with pytest.raises(
        SettingsError, match=r"NmpcDepthSettings\.ndo_gain = 1.5 is out of range: must be in \[0, 1\]"
    ):
        make_controller("nmpc_depth", ndo_gain=1.5)


@pytest.fixture(scope="module")
def held_against_a_constant_moment():
    # hold 5 m against D_out = 2 N m (within the fins' authority) from t = 2 s; the propeller's roll
    # torque is off so that the vehicle stays in the vertical plane of the controller's model
    plant = Mujoco6DOF(overrides={"K_prop": 0.0}, scene=False)
    ctl = make_controller("nmpc_depth", horizon=15, log_solve_time=True)
    return run_closed_loop(
        plant,
        ctl,
        duration=24.0,
        depth_ref=Constant(5.0),
        disturbance=ConstantMoment(2.0, t_start=2.0),
        initial=INITIAL,
        log_hydro=False,
    )


def test_the_observer_finds_the_moment_and_the_depth_is_held(held_against_a_constant_moment):
    r = held_against_a_constant_moment
    assert r.status == "ok"
    c = r.columns
    late = c["t"] >= 16.0
    # the NDO's estimate converges to the applied moment (the model is the plant's: 1 %)
    np.testing.assert_allclose(c["ctrl.D_out_hat"][late], 2.0, rtol=0.01)
    # offset-free: the depth is held to a centimetre
    assert np.max(np.abs(c["z"][late] - 5.0)) < 0.01
    # the fin stays within the vehicle's limit, and is not saturated once settled
    assert np.max(np.abs(c["delta_s"])) <= 0.2374 + 1e-12
    assert np.max(np.abs(c["delta_s"][late])) < 0.2374


def test_solve_time_is_logged_and_summarized(held_against_a_constant_moment):
    c = held_against_a_constant_moment.columns
    assert all(f"ctrl.{s}" in c for s in SIGNALS)
    assert np.all(c["ctrl.solved"] == 1.0)
    summary = solve_time_summary(c)
    assert 0 < summary["solve_time_mean"] <= summary["solve_time_p95"] <= summary["solve_time_max"]
    assert math.isnan(solve_time_summary({"t": np.zeros(3)})["solve_time_mean"])
