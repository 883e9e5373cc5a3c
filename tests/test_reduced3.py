"""The reduced plant against an independent evaluation of the paper's eq. (2)."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from auv_env.core.contracts import Command, Disturbance, InitialState
from auv_env.plants.base import PlantDivergedError
from auv_env.plants.reduced3 import Reduced3

# The paper's Tables 1 and 2, typed here on purpose: an independent check of the model file.
I_YY, M_QDOT, M_UQ, M_UU, M_QQ, Z_W, X_W, W_EIG = 3.45, -4.88, -2.0, -6.15, -188.0, 0.0196, 0.0, 299.0
U_C = 1.54


def paper_rhs(t, x, delta_s, d_out):
    """Eq. (2) written out again from the paper: x = (z, theta, q)."""
    i_eff = I_YY - M_QDOT
    m1, m2 = M_UQ * U_C / i_eff, -Z_W * W_EIG / i_eff
    m3, m4, m5 = M_UU * U_C**2 / i_eff, M_QQ / i_eff, -X_W * W_EIG / i_eff
    x1, x2, x3 = x
    d1 = U_C * (x2 - math.sin(x2))
    return [
        -U_C * x2 + d1,
        x3,
        m1 * x3 + m2 * math.sin(x2) + m3 * delta_s + m4 * abs(x3) * x3 + m5 * math.cos(x2) + d_out / i_eff,
    ]


def zq(plant):
    s = plant.state
    return np.array([s.position_ned[2], s.euler[1], s.nu[4]])


def start(plant, z=4.0, theta=0.1, q=-0.2):
    return plant.reset(
        InitialState(position_ned=(0.0, 0.0, z), euler=(0.0, theta, 0.0), nu=(U_C, 0.0, 0.0, 0.0, q, 0.0))
    )


def test_constants_match_the_paper():
    m = Reduced3().model
    assert m.I_eff == pytest.approx(8.33, abs=1e-9)
    assert m.M1 == pytest.approx(-2.0 * 1.54 / 8.33, rel=1e-9)
    assert m.M2 == pytest.approx(-0.0196 * 299.0 / 8.33, rel=1e-9)
    assert m.M3 == pytest.approx(-6.15 * 1.54**2 / 8.33, rel=1e-9)
    assert m.M4 == pytest.approx(-188.0 / 8.33, rel=1e-9)
    assert m.M5 == 0.0


def test_one_rk4_step_matches_an_independent_rk4_of_eq2():
    p = Reduced3(timestep=0.01)
    x0 = np.array([4.0, 0.1, -0.2])
    start(p, *x0)
    p.advance(0.01, Command(delta_s=0.07), Disturbance(d_out=3.0))
    h = 0.01

    def f(x):
        return np.array(paper_rhs(0.0, x, 0.07, 3.0))

    k1 = f(x0)
    k2 = f(x0 + h / 2 * k1)
    k3 = f(x0 + h / 2 * k2)
    k4 = f(x0 + h * k3)
    expect = x0 + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    # the model file's I_yy - M_qdot is 8.33 to 2e-11 (CG inertia + parallel-axis shift)
    np.testing.assert_allclose(zq(p), expect, rtol=1e-10, atol=1e-13)


def test_ten_second_trajectory_matches_solve_ivp():
    p = Reduced3(timestep=0.005)
    x0 = [4.0, 0.1, -0.2]
    start(p, *x0)
    ref = solve_ivp(
        paper_rhs,
        (0.0, 10.0),
        x0,
        args=(0.07, 3.0),
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
        dense_output=True,
    )
    for k in range(1, 11):
        p.advance(1.0, Command(delta_s=0.07), Disturbance(d_out=3.0))
        # RK4 at 5 ms: global error of order 1e-10 on this smooth trajectory
        np.testing.assert_allclose(zq(p), ref.sol(float(k)), rtol=0, atol=1e-8)


def test_rk4_error_falls_with_the_fourth_power_of_the_step():
    # q stays positive on this trajectory: |q| q is only C^1 at q = 0, where RK4 would lose order
    x0 = [4.0, 0.0, 0.01]
    sol = solve_ivp(
        paper_rhs,
        (0.0, 2.0),
        x0,
        args=(-0.2, 5.0),
        method="DOP853",
        rtol=1e-13,
        atol=1e-13,
        dense_output=True,
    )
    assert np.all(sol.sol(np.linspace(0.0, 2.0, 401))[2] > 0)
    errs = []
    for dt in (0.04, 0.02, 0.01, 0.005):
        p = Reduced3(timestep=dt)
        start(p, *x0)
        p.advance(2.0, Command(delta_s=-0.2), Disturbance(d_out=5.0))
        errs.append(np.max(np.abs(zq(p) - sol.y[:, -1])))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    # measured: 3.99, 4.00, 4.00
    assert np.all(np.abs(orders - 4.0) < 0.1), (errs, orders)


def test_reported_state_follows_the_reduced_model():
    p = Reduced3()
    start(p, theta=0.2, q=0.05)
    s = p.advance(0.5, Command(delta_s=0.1, delta_r=0.05, thrust=2.0))
    th, q = s.euler[1], s.nu[4]
    assert s.nu[0] == U_C and s.nu[2] == 0.0 and s.nu[1] == s.nu[3] == s.nu[5] == 0.0
    assert s.position_dot[2] == pytest.approx(-U_C * math.sin(th), rel=1e-12)
    assert s.nu_dot[4] == pytest.approx(paper_rhs(0, [0, th, q], 0.1, 0.0)[2], rel=1e-9)
    assert s.t == pytest.approx(0.5, abs=1e-12)
    # rudder and thrust pass through unchanged (no effect on this model)
    assert p.applied_command == Command(delta_s=0.1, delta_r=0.05, thrust=2.0)


def test_fin_limit_clips_the_stern_plane():
    free, limited = Reduced3(), Reduced3(fin_limit=0.2374)
    for p in (free, limited):
        start(p)
        p.advance(0.1, Command(delta_s=0.5))
    assert free.applied_command.delta_s == 0.5
    assert limited.applied_command.delta_s == 0.2374
    assert Reduced3(fin_limit=math.inf).fin_limit == math.inf


def test_hydro_parts_add_up_to_the_pitch_equation():
    p = Reduced3()
    start(p, theta=-0.3, q=0.2)
    s = p.advance(0.2, Command(delta_s=0.15), Disturbance(d_out=4.0))
    total = sum(v for v in p.hydro_parts().values())
    assert np.all(total[[0, 1, 2, 3, 5]] == 0.0)
    assert total[4] + 4.0 == pytest.approx(p.model.I_eff * s.nu_dot[4], rel=1e-12)


def test_disturbance_sampled_each_step_equals_piecewise_advances():
    a, b = Reduced3(), Reduced3()
    start(a)
    start(b)

    def dist(t):
        return Disturbance(d_out=10.0 * math.sin(t))

    a.advance_sampled(0.05, Command(delta_s=0.1), dist, t0=0.0)
    for j in range(10):
        b.advance(0.005, Command(delta_s=0.1), dist(j * 0.005))
    assert np.array_equal(a.state.vector(), b.state.vector())


def test_non_multiple_duration_and_non_finite_state_are_refused():
    p = Reduced3(timestep=0.005)
    with pytest.raises(ValueError, match="whole multiple"):
        p.advance(0.0123, Command())
    with pytest.raises(PlantDivergedError):
        p.advance(0.01, Command(delta_s=math.nan))
    p.reset()
    with pytest.raises(PlantDivergedError, match="diverged"):
        p.advance(10.0, Command(delta_s=1e9))
