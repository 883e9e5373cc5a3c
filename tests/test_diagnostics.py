"""loop.diagnostics: hand-computed values on synthetic columns, exact on the reduced plant, 6-DOF hook."""

import math

import numpy as np
import pytest

from auv_env.core import paths
from auv_env.loop import diagnostics
from auv_env.scenario import build, load_scenario, single_run

# the model file's numbers, typed here on purpose (the test must not reuse the code under test)
I_EFF = 3.45 + 4.88  # I_yy - M_qdot [kg m^2] (the model file gives 8.3299999998: CG inertia + m z_G^2)
U_C = 1.54
M1 = -2.0 * U_C / I_EFF  # M_uq U_c / I'
M2 = -0.0196 * 299.0 / I_EFF  # -z_G W / I'
M3 = -6.15 * U_C**2 / I_EFF  # M_uu_ds U_c^2 / I'
M4 = -188.0 / I_EFF  # M_q|q| / I'


def synthetic():
    return {
        "t": np.array([0.0, 0.01, 0.02]),
        "theta": np.array([0.0, 0.1, -0.2]),
        "u": np.array([1.54, 1.6, 1.5]),
        "w": np.array([0.0, 0.05, -0.1]),
        "q": np.array([0.0, 0.2, -0.1]),
        "w_dot": np.array([0.0, 0.3, -0.4]),
        "q_dot": np.array([0.0, -0.5, 0.25]),
        "z_dot": np.array([0.0, -0.1, 0.4]),
        "phi": np.array([0.0, 0.01, -0.02]),
        "delta_s": np.array([0.1, 0.2, -0.1]),
        "delta_s_cmd": np.array([0.1, 0.3, -0.1]),
        "d_out": np.array([0.0, 5.0, 10.0]),
        "ctrl.depth.D_out_hat": np.array([0.0, 4.0, 9.5]),
    }


def test_hand_computed_values_on_synthetic_columns():
    cols = diagnostics.add_diagnostics(synthetic(), U_c=U_C)
    assert cols["diag.w"].tolist() == [0.0, 0.05, -0.1]
    assert cols["diag.w_dot"].tolist() == [0.0, 0.3, -0.4]
    np.testing.assert_allclose(cols["diag.u_error"], [0.0, 0.06, -0.04], atol=1e-15)
    np.testing.assert_allclose(
        cols["diag.D1"],
        [0.0, 1.54 * (0.1 - math.sin(0.1)), 1.54 * (-0.2 + math.sin(0.2))],
        rtol=1e-13,
        atol=0,
    )
    np.testing.assert_allclose(
        cols["diag.depth_rate_error"],
        [0.0, -0.1 + 1.54 * math.sin(0.1), 0.4 - 1.54 * math.sin(0.2)],
        rtol=1e-14,
    )
    # eq. 2's right-hand side with the fin and D_out in effect: those of the previous row (0 at row 0)
    q1 = M1 * 0.2 + M2 * math.sin(0.1) + M3 * 0.1 + M4 * 0.2 * 0.2 + 0.0 / I_EFF
    q2 = M1 * -0.1 + M2 * math.sin(-0.2) + M3 * 0.2 + M4 * 0.1 * -0.1 + 5.0 / I_EFF
    np.testing.assert_allclose(cols["diag.q_dot_model"], [0.0, q1, q2], rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(
        cols["diag.pitch_residual"], [0.0, -0.5 - q1, 0.25 - q2], rtol=1e-10, atol=1e-15
    )
    np.testing.assert_allclose(
        cols["diag.pitch_residual_moment"],
        I_EFF * np.array([0.0, -0.5 - q1, 0.25 - q2]),
        rtol=1e-10,
        atol=1e-14,
    )
    assert cols["diag.d_out_applied"].tolist() == [0.0, 0.0, 5.0]
    np.testing.assert_allclose(
        cols["diag.lumped_d_out"], [0.0, I_EFF * (-0.5 - q1), 5.0 + I_EFF * (0.25 - q2)], rtol=1e-10
    )
    assert cols["diag.ndo_error"].tolist() == [0.0, -1.0, -0.5]
    np.testing.assert_allclose(
        cols["diag.ndo_lumped_error"], cols["diag.D_out_hat"] - cols["diag.lumped_d_out"]
    )
    assert cols["diag.fin_saturated"].tolist() == [0.0, 1.0, 0.0]  # row 1: command 0.3, applied 0.2
    np.testing.assert_allclose(cols["diag.fin_excess"], [0.0, 0.1, 0.0], atol=1e-15)
    np.testing.assert_allclose(cols["diag.aoa"], np.arctan2([0.0, 0.05, -0.1], [1.54, 1.6, 1.5]))
    assert cols["diag.phi"].tolist() == [0.0, 0.01, -0.02]
    # a known fin limit marks the fin at its limit as saturated; the logged disturbance part replaces d_out
    cols = diagnostics.add_diagnostics(
        {**synthetic(), "hydro.disturbance.M": np.array([1.0, 2.0, 3.0])}, U_c=U_C, fin_limit=0.1
    )
    assert cols["diag.fin_saturated"].tolist() == [1.0, 1.0, 1.0]
    assert cols["diag.d_out_applied"].tolist() == [1.0, 2.0, 3.0]


def test_no_estimate_no_ndo_columns():
    c = synthetic()
    del c["ctrl.depth.D_out_hat"]
    cols = diagnostics.add_diagnostics(c, U_c=U_C)
    assert "diag.ndo_error" not in cols and "diag.fin_saturated" in cols


def _run(name, *overrides):
    settings = single_run(load_scenario(paths.scenarios_dir() / name, list(overrides))).settings
    return settings, build.run(settings)


@pytest.fixture(scope="module")
def reduced_runs():
    # the paper's Case 1 on the reduced plant, 30 s: with D_out (from t = 20 s) and without
    out = {}
    for key, ov in (("dist", ()), ("none", ("disturbance.d_out.kind=none",))):
        settings, r = _run("paper_case1.toml", "duration=30", *ov)
        out[key] = diagnostics.add_diagnostics(dict(r.columns), U_c=diagnostics.settings_u_c(settings))
    return out


def test_the_assumptions_hold_exactly_on_the_reduced_plant(reduced_runs):
    for cols in reduced_runs.values():
        assert np.max(np.abs(cols["diag.w"])) == 0.0
        assert np.max(np.abs(cols["diag.w_dot"])) == 0.0
        assert np.max(np.abs(cols["diag.u_error"])) == 0.0
        assert np.max(np.abs(cols["diag.depth_rate_error"])) <= 1e-12
    # eq. 2 is the plant: without D_out the residual is rounding (measured: exactly 0)
    assert np.max(np.abs(reduced_runs["none"]["diag.pitch_residual"])) <= 1e-9
    # with D_out the previous row's D_out stands in for the one sampled a physics step earlier:
    # bounded by max |D_out'| (T - dt) / I' = 9.31 N m/s * 5 ms / 8.33 = 5.6e-3 rad/s^2 (measured 3.8e-3)
    res = np.max(np.abs(reduced_runs["dist"]["diag.pitch_residual"]))
    assert 1e-4 < res <= 9.31 * 0.005 / I_EFF


def test_six_dof_runs_get_the_diagnostics_and_w_is_not_zero():
    _, r = _run("paper_case1_6dof_limited.toml", "duration=3")
    names = [k for k in r.columns if k.startswith("diag.")]
    assert set(diagnostics.NAMES) <= set(names)
    w = r.columns["diag.w"]
    assert np.max(np.abs(w)) > 0.1  # the initial fin kick alone gives |w| > 0.1 m/s within 3 s
    assert np.max(np.abs(r.columns["diag.pitch_residual_moment"])) > 1.0
    # the plant logs the disturbance part: the D_out in effect is exactly what the plugin applied
    np.testing.assert_array_equal(r.columns["diag.d_out_applied"], r.columns["hydro.disturbance.M"])
