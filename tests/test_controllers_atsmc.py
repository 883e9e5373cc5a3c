"""The paper's controller (atsmc_ndo) and its SMC configuration, equation by equation."""

import math

import numpy as np
import pytest

from auv_env.core.contracts import InitialState, Measurement, Reference
from auv_env.loop.runner import run_closed_loop
from auv_env.plants.reduced3 import Reduced3
from auv_env.sim.disturbances import ConstantMoment
from auv_env.sim.references import Constant, paper_depth_reference
from controllers import SettingsError, make_controller
from controllers.atsmc_ndo import AtsmcNdo, AtsmcNdoSettings
from controllers.base import sig, sign

START = InitialState(position_ned=(0.0, 0.0, 4.0), nu=(1.54, 0.0, 0.0, 0.0, 0.0, 0.0))


def run(name="atsmc_ndo", duration=30.0, start=START, ref=None, disturbance=None, **params):
    return run_closed_loop(
        Reduced3(),
        make_controller(name, **params),
        duration=duration,
        depth_ref=ref or paper_depth_reference(),
        disturbance=disturbance,
        initial=start,
    )


@pytest.mark.parametrize(
    "params, name",
    [
        ({"k1": -1.0}, "k1"),
        ({"h3": 0.0}, "h3"),
        ({"r2": 1.0}, "r2"),
        ({"r1": 0.5}, "r1"),
        ({"L_W": 0.5}, "L_W"),
        ({"K_Omega1": -0.1}, "K_Omega1"),
        ({"eps2": math.nan}, "eps2"),
        ({"sample_time": 0.0}, "sample_time"),
        ({"alpha_derivatives": "magic"}, "alpha_derivatives"),
        ({"k3": 1.1}, "k3"),
        ({"delta_max": -1.0}, "delta_max"),
    ],
)
def test_bad_settings_raise_errors_naming_the_gain(params, name):
    with pytest.raises(SettingsError, match=rf"\b{name}\b"):
        make_controller("atsmc_ndo", **params)


def test_smc_has_no_terminal_gains():
    with pytest.raises(SettingsError, match=r"\bm1\b"):
        make_controller("smc", m1=1.1)


def test_defaults_are_the_papers_case_1_and_the_model_comes_from_the_vehicle_file():
    s = AtsmcNdoSettings()
    assert (s.h1, s.h2, s.h3, s.k1, s.k2, s.eps1, s.eps2) == (1, 1, 1, 1.2, 1.8, 0.1, 0.01)
    assert (s.m1, s.m2, s.r1, s.r2, s.L_W, s.K_sigma, s.L_weight, s.K_Omega1) == (
        1.1,
        1.1,
        1.2,
        0.5,
        -1,
        1,
        1,
        0.5,
    )
    assert s.U_c == 1.54 and s.delta_max == math.inf
    assert AtsmcNdo().model == Reduced3(U_c=1.54).model
    assert make_controller("atsmc_ndo", U_c=1.2).model == Reduced3(U_c=1.2).model


def test_sign_and_sig_follow_the_paper():
    assert sign(0.0) == 0.0 and sign(-2.0) == -1.0 and sign(3.0) == 1.0
    assert sig(-4.0, 0.5) == -2.0 and sig(0.0, 0.5) == 0.0


def test_control_law_is_eq_19():
    """delta_s recomputed from the logged signals with eq. (19) written out here."""
    r = run(duration=20.0)
    c = r.columns
    m = Reduced3().model
    s3, th, q = c["ctrl.S3"], c["theta"], c["q"]

    def sg(x, p):
        return np.abs(x) ** p * np.sign(x)

    u = (
        -(
            m.M1 * q
            + m.M2 * np.sin(th)
            + m.M4 * np.abs(q) * q
            + m.M5 * np.cos(th)
            + c["ctrl.Psi_hat"]
            + c["ctrl.D2_hat"]
            - c["ctrl.alpha_2_dot"]
            + 1.1 * sg(s3, 1.2)
            + 1.1 * sg(s3, 0.5)
            + 1.0 * np.abs(c["ctrl.W_sigma"]) * np.sign(c["ctrl.sigma"])
        )
        / m.M3
    )
    np.testing.assert_allclose(c["delta_s_cmd"], u, rtol=1e-12, atol=1e-12)
    # the surfaces, eqs. (9), (13), (14), (16)
    np.testing.assert_allclose(c["ctrl.S1"], c["z"] - c["z_ref"], atol=1e-15)
    a1 = (
        1.2 * c["ctrl.S1"]
        + c["ctrl.D1_hat"]
        + 0.5 * c["ctrl.Omega_1"]
        - 1.5 * np.pi / 10 * np.cos(np.pi * c["t"] / 10)
    ) / 1.54
    np.testing.assert_allclose(c["ctrl.alpha_1"], a1, atol=1e-12)
    np.testing.assert_allclose(c["ctrl.S2"], th - a1, atol=1e-12)
    np.testing.assert_allclose(c["ctrl.S3"], q - c["ctrl.alpha_2"], atol=1e-12)
    np.testing.assert_allclose(c["ctrl.D_out_hat"], 8.33 * c["ctrl.D2_hat"], rtol=1e-9)


def test_adaptive_laws_integrate_at_the_sample_time():
    c = run(duration=10.0).columns
    ts = 0.01
    for state, rate in (
        ("D1_hat", 0.1 * c["ctrl.S1"]),
        ("Omega_1", c["ctrl.S1"]),
        ("Psi_hat", 0.01 * c["ctrl.sigma"]),
        ("W_sigma", -1.0 * c["ctrl.W_sigma"] + 1.0 * c["ctrl.sigma"]),
    ):
        np.testing.assert_allclose(np.diff(c[f"ctrl.{state}"]), ts * rate[:-1], rtol=1e-9, atol=1e-13)
    assert c["ctrl.D1_hat"][0] == c["ctrl.Omega_1"][0] == c["ctrl.W_sigma"][0] == c["ctrl.D2_hat"][0] == 0.0


def test_analytic_alpha_derivatives_match_finite_differences():
    c = run(duration=60.0).columns
    t = c["t"]
    w = (t > 45) & (t < 59)
    for name in ("alpha_1", "alpha_2"):
        num = np.gradient(c[f"ctrl.{name}"], t)
        ana = c[f"ctrl.{name}_dot"]
        scale = np.max(np.abs(ana[w]))
        assert np.max(np.abs(num[w] - ana[w])) < 0.01 * scale, name


def test_ndo_converges_at_rate_h3_to_a_constant_moment():
    """Eq. (7): the error of D2_hat decays as exp(-h3 t); here D_out = 5 N m from t = 0."""
    for h3 in (1.0, 2.0):
        c = run(
            duration=8.0,
            start=InitialState(position_ned=(0, 0, 5.0)),
            ref=Constant(5.0),
            disturbance=ConstantMoment(5.0),
            h3=h3,
        ).columns
        t = c["t"]
        expect = 5.0 * (1.0 - (1.0 - 0.01 * h3) ** np.round(t / 0.01))  # forward Euler of eq. (7)
        assert np.max(np.abs(c["ctrl.D_out_hat"] - expect)) < 0.05
        assert abs(c["ctrl.D_out_hat"][-1] - 5.0) < 0.01


def test_smc_is_eq_19_with_m_zero_and_unit_w_sigma():
    c = run("smc", duration=20.0).columns
    assert np.array_equal(c["ctrl.sigma"], c["ctrl.S3"])
    assert np.all(c["ctrl.W_sigma"] == 1.0)
    # the switching term L_weight sign(sigma) / |M_3| makes delta_s jump by about 2/1.75 = 1.14 rad
    late = np.abs(np.diff(c["delta_s"][c["t"] > 10]))
    assert np.median(late) == pytest.approx(2.0 / abs(Reduced3().model.M3), rel=0.05)


def test_command_filter_option_tracks_like_the_analytic_derivatives():
    a = run(duration=60.0)
    f = run(duration=60.0, alpha_derivatives="filter", filter_omega=30.0)
    assert f.status == "ok"
    # measured RMS depth error over 10 <= t < 60 s: analytic 4.52e-3 m, filter 4.67e-3 m
    assert f.metrics["rms_depth_error"] < 2.0 * a.metrics["rms_depth_error"]
    t = f.columns["t"]
    w = t > 20
    err = f.columns["ctrl.alpha_1_dot"][w] - a.columns["ctrl.alpha_1_dot"][w]
    assert np.max(np.abs(err)) < 0.05 * np.max(np.abs(a.columns["ctrl.alpha_1_dot"][w]))


def test_measured_depth_rate_equals_the_model_on_the_reduced_plant():
    a = run(duration=5.0)
    b = run(duration=5.0, depth_rate="measured")
    assert np.array_equal(a.columns["delta_s"], b.columns["delta_s"])


def test_delta_max_limits_the_command_and_feeds_the_ndo_the_limited_value():
    r = run(duration=5.0, delta_max=0.2374)
    c = r.columns
    assert np.max(np.abs(c["delta_s_cmd"])) == pytest.approx(0.2374)
    assert np.max(np.abs(c["ctrl.delta_s_unsat"])) > 1.0
    assert r.metrics["saturation_fraction"] > 0.0


def test_reset_restores_the_initial_state():
    ctrl = make_controller("atsmc_ndo")
    meas = Measurement(0.0, 4.0, 0.0, 0.0, 0.0, 0.0, 1.54, 0.0, 0.0, 0.0, 0.0, 0.0)
    ref = Reference(depth=5.0, depth_dot=0.47)
    first = ctrl.step(meas, ref)
    for _ in range(10):
        ctrl.step(meas, ref)
    ctrl.reset()
    assert ctrl.signals() == {}
    assert ctrl.step(meas, ref) == first
