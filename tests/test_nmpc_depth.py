"""nmpc_depth: its settings, its disturbance observer and its closed loop on the 6-DOF plant."""

import dataclasses
import math

import numpy as np
import pytest

from auv_env.core.contracts import InitialState
from auv_env.loop.runner import run_closed_loop
from auv_env.plants.mujoco6dof import Mujoco6DOF
from auv_env.sim.disturbances import ConstantMoment
from auv_env.sim.references import Constant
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


def test_move_blocks():
    from controllers.nmpc_depth import _blocks

    np.testing.assert_array_equal(_blocks(10, 3, 3), [0, 1, 2, 3, 3, 3, 4, 4, 4, 5])
    np.testing.assert_array_equal(_blocks(6, 0, 2), [0, 0, 1, 1, 2, 2])
    np.testing.assert_array_equal(_blocks(5, 2, 1), np.arange(5))  # no blocking
    ctl = make_controller("nmpc_depth", horizon=10, fine_steps=3, move_block=3)
    assert ctl._nb == 6 and list(ctl._block_first) == [0, 1, 2, 3, 6, 9]
    with pytest.raises(SettingsError, match=r"NmpcDepthSettings\.move_block = 0 is out of range"):
        make_controller("nmpc_depth", move_block=0)
    with pytest.raises(
        SettingsError,
        match=r"NmpcDepthSettings\.disturbance_periods = '20, -1' is out of range: "
        r"must be comma-separated periods > 0 \[s\], e.g. '20, 30, 40'",
    ):
        make_controller("nmpc_depth", disturbance_periods="20, -1")


def test_the_harmonic_observer_learns_a_moment_of_its_periods_and_predicts_it():
    # D = 3 + 8 sin(2 pi t / 20 + 0.4) + 5 cos(2 pi t / 30), measured as the mean over each step
    # (taken at the step's middle), low process noise: after two of the longest periods the
    # observer's forecast over 12 s equals the moment to 0.01 N m (holding the estimate is 5 N m off)
    h = 0.2
    ctl = make_controller(
        "nmpc_depth",
        horizon=5,
        sample_time=h,
        disturbance_model="harmonic",
        disturbance_periods="20, 30",
        kf_bias_noise=0.1,
        kf_harmonic_noise=0.1,
    )
    ctl.reset()

    def d(t):
        return 3.0 + 8.0 * np.sin(2 * np.pi * t / 20 + 0.4) + 5.0 * np.cos(2 * np.pi * t / 30)

    t = 0.0
    for _ in range(300):  # 60 s
        t += h
        ctl._kalman(float(d(t - h / 2)))
    tau = np.linspace(0.0, 12.0, 61)
    np.testing.assert_allclose(ctl._forecast(t, tau), d(t + tau), atol=0.01)
    assert ctl._d_hat == pytest.approx(d(t), abs=0.01)
    assert np.max(np.abs(d(t) - d(t + tau))) > 5.0


def test_constant_and_ramp_forecasts():
    ctl = make_controller("nmpc_depth", horizon=5)
    ctl.reset()
    ctl._d_hat, ctl._d_rate = 2.0, 0.5
    np.testing.assert_allclose(ctl._forecast(7.0, np.array([0.0, 1.0, 2.0])), [2.0, 2.5, 3.0])


def test_a_non_finite_solve_keeps_the_last_command_and_restarts_cold():
    """A solve that returns NaN: the last command is kept, and the next sample restarts cold.

    The warm start is dropped: the next solve starts from the cold guess (every node at the
    measured state) and steers again.
    """
    ctl = make_controller("nmpc_depth", horizon=10)
    ctl.reset()
    real = ctl._sqp.solve
    calls = []  # (w0, result) of every solve, in order
    fail_at = 30  # the 31st sample's solve returns NaN

    def solve(w0, x0, *args, **kwargs):
        res = real(w0, x0, *args, **kwargs)
        if len(calls) == fail_at:
            res = dataclasses.replace(res, w=np.full_like(res.w, math.nan), solved=True)
        calls.append((np.array(w0), np.array(x0), res))
        return res

    ctl._sqp.solve = solve
    r = run_closed_loop(
        Mujoco6DOF(overrides={"K_prop": 0.0}, scene=False),
        ctl,
        duration=12.0,
        depth_ref=Constant(5.5),
        initial=INITIAL,
        log_hydro=False,
    )
    assert r.status == "ok", r.error
    c = r.columns
    k = fail_at  # one logged row per sample (0.2 s): row k is the k-th solve
    assert np.all(c["ctrl.solved"][:k] == 1.0) and c["ctrl.solved"][k] == 0.0
    assert np.all(c["ctrl.solved"][k + 1 :] == 1.0)
    assert c["delta_s"][k] == c["delta_s"][k - 1]  # the last command kept
    assert math.isnan(c["ctrl.z_pred_end"][k]) and np.all(np.isfinite(c["ctrl.z_pred_end"][k + 1 :]))
    nx, n = ctl._nx, ctl.settings.horizon
    w0, x0, _ = calls[k + 1]
    np.testing.assert_array_equal(w0[: nx * (n + 1)], np.tile(x0, n + 1))  # cold: the state everywhere
    warm, x_warm, _ = calls[k]
    assert not np.array_equal(warm[: nx * (n + 1)], np.tile(x_warm, n + 1))  # before, a warm start
    assert c["delta_s"][k + 1] != c["delta_s"][k]  # and it steers again
