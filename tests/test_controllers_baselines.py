"""The baseline controllers (pid_depth, heading_pd, speed_pi, constant) and the composite."""

import math

import numpy as np
import pytest

from auv_env.core.contracts import Command, InitialState, Measurement, Reference
from auv_env.core.vehicle import load_vehicle_params
from auv_env.loop.runner import run_closed_loop
from auv_env.plants.reduced3 import Reduced3
from auv_env.sim.references import Constant, Step
from controllers import Composite, SettingsError, make_composite, make_controller

P = load_vehicle_params()


def meas(**kw):
    base = dict(
        t=0.0,
        depth=5.0,
        depth_rate=0.0,
        phi=0.0,
        theta=0.0,
        psi=0.0,
        u=1.5436,
        v=0.0,
        w=0.0,
        p=0.0,
        q=0.0,
        r=0.0,
    )
    base.update(kw)
    return Measurement(**base)


def test_pid_depth_signs_too_deep_pitches_nose_up():
    c = make_controller("pid_depth", feedforward=False)
    cmd = c.step(meas(depth=6.0), Reference(depth=5.0))
    assert c.signals()["theta_c"] == pytest.approx(0.3)  # kp_z * 1 m
    assert cmd.delta_s == pytest.approx(-P.fin_limit)  # negative stern plane: nose-up moment (M_uu_ds < 0)
    c.reset()
    cmd = c.step(meas(depth=5.0, theta=0.0, q=0.1), Reference(depth=5.0))
    assert cmd.delta_s == pytest.approx(1.5 * 0.1)  # pitch-rate damping pushes the nose down


def test_pid_depth_step_on_the_reduced_plant_with_real_fin_limits():
    r = run_closed_loop(
        Reduced3(fin_limit=P.fin_limit),
        make_controller("pid_depth"),
        duration=60.0,
        depth_ref=Step(5.0, 8.0, 0.0),
        initial=InitialState(position_ned=(0, 0, 5.0)),
    )
    # measured: settles into +-5 cm after 30.8 s, 3 m below, with the fins saturated 5.2 % of the time
    assert r.metrics["settling_time"] < 35.0
    assert abs(r.columns["z"][-1] - 8.0) < 0.02
    assert 0.0 < r.metrics["saturation_fraction"] < 0.3
    assert np.max(np.abs(r.columns["delta_s"])) <= P.fin_limit


def test_pid_anti_windup_holds_the_integrators_while_saturated():
    c = make_controller("pid_depth")
    r = run_closed_loop(
        Reduced3(fin_limit=P.fin_limit),
        c,
        duration=20.0,
        depth_ref=Step(5.0, 15.0, 0.0),
        initial=InitialState(position_ned=(0, 0, 5.0)),
    )
    col = r.columns
    sat = np.abs(col["ctrl.delta_s_unsat"]) > P.fin_limit
    pushing = sat & (col["ctrl.e_theta"] * col["ctrl.delta_s_unsat"] > 0)
    assert pushing.sum() > 10
    d_int = np.diff(col["ctrl.int_theta"])
    assert np.all(d_int[pushing[:-1]] == 0.0)
    theta_sat = np.abs(col["ctrl.theta_c"]) >= 0.5
    assert theta_sat.sum() > 10
    assert np.all(
        np.diff(col["ctrl.int_z"])[theta_sat[:-1] & (col["ctrl.e_z"][:-1] * col["ctrl.theta_c"][:-1] > 0)]
        == 0.0
    )


def test_heading_pd_turns_the_right_way_and_wraps():
    c = make_controller("heading_pd")
    assert c.step(meas(psi=0.0), Reference(depth=5.0, heading=0.2)).delta_r == pytest.approx(-0.2)
    # N_uu_dr < 0: a negative rudder gives a positive (starboard) yaw moment
    assert P.coef["N_uudr"] < 0
    c.step(meas(psi=-3.1), Reference(depth=5.0, heading=3.1))
    assert c.signals()["e_psi"] == pytest.approx(6.2 - 2 * math.pi)  # the short way, through +-pi
    assert c.step(meas(r=0.1), Reference(depth=5.0)).delta_r == pytest.approx(0.1)


def test_speed_pi_feedforward_balances_drag_and_the_integrator_trims():
    c = make_controller("speed_pi", kp=0.0, ki=0.0)
    u = P.nominal_speed
    assert c.step(meas(u=u), Reference(depth=5.0, speed=u)).thrust == pytest.approx(
        P.coef["X_prop"], rel=1e-9
    )
    c = make_controller("speed_pi")
    assert c.step(meas(u=1.0), Reference(depth=5.0)).thrust == pytest.approx(
        -P.coef["X_uabsu"] * 1.54**2 + 10.0 * 0.54
    )  # no reference speed: holds U_c
    c = make_controller("speed_pi", kp=100.0)
    assert c.step(meas(u=0.0), Reference(depth=5.0)).thrust == P.coef["thrust_max"]
    with pytest.raises(SettingsError, match="thrust_max"):
        make_controller("speed_pi", thrust_min=5.0, thrust_max=4.0)


def test_constant_holds_its_settings_with_the_nominal_thrust():
    c = make_controller("constant", delta_s=0.1)
    assert c.step(meas(), Reference(depth=5.0)) == Command(delta_s=0.1, delta_r=0.0, thrust=P.coef["X_prop"])
    with pytest.raises(SettingsError, match="delta_r"):
        make_controller("constant", delta_r=math.inf)


@pytest.mark.parametrize(
    "name, params, field",
    [
        ("pid_depth", {"kp_z": -1.0}, "kp_z"),
        ("pid_depth", {"theta_max": 2.0}, "theta_max"),
        ("heading_pd", {"kd": -0.1}, "kd"),
        ("speed_pi", {"U_c": 0.0}, "U_c"),
        ("pid_depth", {"gain": 1.0}, "gain"),
    ],
)
def test_bad_baseline_settings_name_the_setting(name, params, field):
    with pytest.raises(SettingsError, match=rf"\b{field}\b"):
        make_controller(name, **params)


def test_composite_takes_each_channel_from_its_role():
    comp = make_composite("pid_depth", "heading_pd", "speed_pi")
    cmd = comp.step(meas(depth=6.0, psi=0.0, u=1.0), Reference(depth=5.0, heading=0.2, speed=1.5))
    assert cmd.delta_s == pytest.approx(-P.fin_limit)
    assert cmd.delta_r == pytest.approx(-0.2)
    assert cmd.thrust == pytest.approx(-P.coef["X_uabsu"] * 1.5**2 + 10.0 * 0.5)
    assert set(comp.signals()) >= {"depth.theta_c", "heading.e_psi", "speed.e_u"}
    assert comp.channels == {"delta_s", "delta_r", "thrust"}
    only_depth = Composite(depth=make_controller("pid_depth"))
    assert only_depth.step(meas(), Reference(depth=5.0)).thrust == P.coef["X_prop"]
    with pytest.raises(ValueError, match="does not set delta_r"):
        Composite(heading=make_controller("pid_depth"))
    with pytest.raises(ValueError, match="at least one"):
        Composite()


def test_composite_runs_slower_children_at_their_own_rate():
    comp = Composite(
        depth=make_controller("pid_depth", sample_time=0.01),
        heading=make_controller("heading_pd", sample_time=0.05),
    )
    assert comp.sample_time == 0.01
    outs = [comp.step(meas(psi=-0.01 * k), Reference(depth=5.0)).delta_r for k in range(10)]
    assert outs[0] == outs[4] != outs[5] == outs[9]
    with pytest.raises(ValueError, match="whole multiple"):
        Composite(
            depth=make_controller("pid_depth", sample_time=0.02),
            heading=make_controller("heading_pd", sample_time=0.03),
        )


def test_composite_holds_depth_on_the_reduced_plant():
    r = run_closed_loop(
        Reduced3(),
        make_composite("atsmc_ndo", "heading_pd", "speed_pi"),
        duration=20.0,
        depth_ref=Constant(6.0),
        initial=InitialState(position_ned=(0, 0, 5.0)),
    )
    assert abs(r.columns["z"][-1] - 6.0) < 5e-3  # measured 1.3e-3 m
    assert "ctrl.depth.D_out_hat" in r.columns and np.isfinite(r.metrics["disturbance_estimate_rms_error"])


def test_a_composite_is_built_from_children_not_from_settings():
    with pytest.raises(TypeError, match="make_composite"):
        Composite.from_params(sample_time=0.01)
