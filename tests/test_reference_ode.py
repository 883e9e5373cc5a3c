"""Physics checks of the independent reference model ``tests/reference/prestero_ode.py``.

These test the reference itself (against analytic answers and against the equations printed in
``shared/reference/remus100.md``), so that it can in turn be trusted to check the MuJoCo plant.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.reference import prestero_ode as ref

CANON = ref.canonical_params()
RNG_SEED = 20240601


def _zero_coefs(params: dict, keep: tuple[str, ...] = ()) -> dict:
    """All hydrodynamic coefficients zero except those in ``keep`` (mass, inertia, r_G kept)."""
    changes = {k: 0.0 for k in ref.PARAM_KEYS if k not in ("m", "r_G", "r_B", "I0") and k not in keep}
    return ref.with_changes(params, **changes)


def _upward_crossings(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    i = np.nonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))[0]
    return t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])


# ---------------------------------------------------------------------------------------------
# parameters


def test_canonical_params_match_the_model_file():
    """The MJCF's numbers equal the reference document's canonical column (to 1e-6)."""
    from auv_env.core.vehicle import load_vehicle_params

    from_file = ref.params_from_vehicle(load_vehicle_params())
    assert set(CANON) == set(ref.PARAM_KEYS) == set(from_file)
    for key in ref.PARAM_KEYS:
        np.testing.assert_allclose(from_file[key], CANON[key], rtol=0, atol=1e-6, err_msg=key)


def test_mass_matrix_entries():
    mm = ref.mass_matrix(CANON)
    np.testing.assert_allclose(mm, mm.T, atol=0)
    assert np.all(np.linalg.eigvalsh(mm) > 0)
    m = CANON["m"]
    assert mm[0, 0] == pytest.approx(m + 0.93)
    assert mm[2, 2] == pytest.approx(m + 35.5)
    assert mm[4, 4] == pytest.approx(8.33)  # I_yy - M_qdot, paper-notes.md
    assert mm[3, 3] == pytest.approx(0.177 + 0.0704)
    assert mm[0, 4] == pytest.approx(m * 0.0196)  # surge-pitch coupling through z_G
    assert mm[1, 3] == pytest.approx(-m * 0.0196)
    assert mm[2, 4] == pytest.approx(1.93) and mm[1, 5] == pytest.approx(-1.93)


# ---------------------------------------------------------------------------------------------
# kinematics and rigid body


def test_rotation_and_euler_rates_are_consistent():
    """R is a rotation, and d/dt R(Theta) with Theta_dot = T omega equals R S(omega)."""
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(5):
        ang = rng.uniform([-1, -1.2, -3], [1, 1.2, 3])
        omega = rng.normal(size=3)
        rot = ref.rotation(*ang)
        np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-14)
        assert np.linalg.det(rot) == pytest.approx(1.0)
        dang = ref.euler_rate_matrix(ang[0], ang[1]) @ omega
        h = 1e-6
        rdot = (ref.rotation(*(ang + h * dang)) - ref.rotation(*(ang - h * dang))) / (2 * h)
        np.testing.assert_allclose(rdot, rot @ ref.skew(omega), atol=1e-8)
    # pitch positive nose up: body x points upward (negative NED z)
    assert (ref.rotation(0.0, 0.2, 0.0) @ [1.0, 0.0, 0.0])[2] < 0


def test_position_rate_is_body_velocity_in_ned():
    x = ref.trim_state(3.0, 1.2)
    x[3:6] = [0.1, -0.2, 0.7]
    x[7:9] = [0.05, -0.03]
    dx = ref.rhs(0.0, x, CANON, {"thrust": 3.86})
    np.testing.assert_allclose(dx[:3], ref.rotation(*x[3:6]) @ x[6:9], atol=1e-15)


def test_rigid_body_terms_match_prestero_equations():
    """M_RB nu_dot + C_RB(nu) nu equals Prestero's six rigid-body equations (CG offset, diagonal I0)."""
    rng = np.random.default_rng(RNG_SEED + 1)
    p = ref.with_changes(CANON, r_G=rng.normal(scale=0.05, size=3), I0=[0.2, 3.1, 3.7])
    xg, yg, zg = p["r_G"]
    ixx, iyy, izz = p["I0"]
    m = p["m"]
    for _ in range(5):
        u, v, w, pp, q, r = rng.normal(size=6)
        du, dv, dw, dp, dq, dr = nd = rng.normal(size=6)
        ax = du - v * r + w * q
        ay = dv - w * pp + u * r
        az = dw - u * q + v * pp
        prestero = np.array(
            [
                m * (ax - xg * (q**2 + r**2) + yg * (pp * q - dr) + zg * (pp * r + dq)),
                m * (ay - yg * (r**2 + pp**2) + zg * (q * r - dp) + xg * (q * pp + dr)),
                m * (az - zg * (pp**2 + q**2) + xg * (r * pp - dq) + yg * (r * q + dp)),
                ixx * dp + (izz - iyy) * q * r + m * (yg * az - zg * ay),
                iyy * dq + (ixx - izz) * r * pp + m * (zg * ax - xg * az),
                izz * dr + (iyy - ixx) * pp * q + m * (xg * ay - yg * ax),
            ]
        )
        nu = np.array([u, v, w, pp, q, r])
        ours = ref.rigid_body_mass_matrix(p) @ nd + ref.rigid_body_coriolis_force(nu, p)
        np.testing.assert_allclose(ours, prestero, rtol=1e-12, atol=1e-12)


# ---------------------------------------------------------------------------------------------
# forces


def test_hydrostatics_match_prestero_scalar_form():
    rng = np.random.default_rng(RNG_SEED + 2)
    p = ref.with_changes(CANON, r_G=[0.01, -0.004, 0.0196], r_B=[-0.003, 0.002, 0.001])
    xg, yg, zg = p["r_G"]
    xb, yb, zb = p["r_B"]
    w_, b_ = p["W"], p["B"]
    for _ in range(5):
        x = np.zeros(12)
        x[3:6] = phi, th, _ = rng.uniform([-1, -1, -3], [1, 1, 3])
        f = ref.force_parts(x, p)["hydrostatics"]
        cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(th), math.sin(th)
        np.testing.assert_allclose(f[:3], (w_ - b_) * np.array([-st, ct * sf, ct * cf]), atol=1e-12)
        m_pitch = -(zg * w_ - zb * b_) * st - (xg * w_ - xb * b_) * ct * cf
        k_roll = (yg * w_ - yb * b_) * ct * cf - (zg * w_ - zb * b_) * ct * sf
        assert f[4] == pytest.approx(m_pitch, abs=1e-12)
        assert f[3] == pytest.approx(k_roll, abs=1e-12)


def test_sign_conventions_and_prop_roll_torque():
    x = ref.trim_state(5.0, 1.5)
    fins = ref.force_parts(x, CANON, {"delta_s": 0.1, "delta_r": 0.1})["fins"]
    assert fins[4] < 0  # positive stern plane: nose-down moment
    assert fins[4] == pytest.approx(-6.15 * 1.5**2 * 0.1)
    assert fins[2] == pytest.approx(-9.64 * 1.5**2 * 0.1)
    prop = ref.force_parts(x, CANON, {"thrust": 2 * 3.86})["prop"]
    np.testing.assert_allclose(prop, [2 * 3.86, 0, 0, 2 * -0.543, 0, 0], atol=1e-15)
    dist = ref.force_parts(x, CANON, {"d_out": 1.5})["disturbance"]
    np.testing.assert_allclose(dist, [0, 0, 0, 0, 1.5, 0])


def test_parts_add_up_and_options_are_checked():
    x = ref.trim_state(5.0, 1.4)
    x[3:12] = [0.05, 0.1, 0.3, 1.4, 0.1, -0.05, 0.02, 0.03, -0.04]
    ctl = {"delta_s": 0.05, "delta_r": -0.03, "thrust": 3.0, "d_out": 0.4, "current_ned": (0.2, 0.1, 0)}
    parts = ref.force_parts(x, CANON, ctl)
    total = sum(parts[k] for k in (*ref.TERMS, "coriolis_rb", "current_inertia"))
    np.testing.assert_allclose(parts["total"], total, atol=1e-13)
    np.testing.assert_allclose(ref.mass_matrix(CANON) @ ref.nu_dot(x, CANON, ctl), total, atol=1e-12)
    only = ref.force_parts(x, CANON, ctl, terms={"drag"})
    assert all(not only[k].any() for k in ref.TERMS if k != "drag") and only["drag"].any()
    with pytest.raises(ValueError):
        ref.rhs(0.0, x, CANON, ctl, terms={"friction"})
    with pytest.raises(ValueError):
        ref.rhs(0.0, x, CANON, ctl, cross_terms="approximate")
    with pytest.raises(KeyError):
        ref.rhs(0.0, x, CANON, {"delta": 0.1})


def test_disturbance_enters_the_pitch_row():
    x = ref.trim_state(5.0, 1.5)
    d = ref.nu_dot(x, CANON, {"thrust": 3.86, "d_out": 2.0}) - ref.nu_dot(x, CANON, {"thrust": 3.86})
    np.testing.assert_allclose(d, np.linalg.inv(ref.mass_matrix(CANON))[:, 4] * 2.0, atol=1e-14)


# ---------------------------------------------------------------------------------------------
# added-mass cross terms: tabled against exact


def test_tabled_cross_terms_match_those_implied_by_added_mass():
    """Prestero's table equals -C_A(nu) nu from M_A term by term, except M_rp / N_pq."""
    implied = ref.added_mass_cross_coefficients(CANON)
    for key in ("X_wq", "X_qq", "X_vr", "X_rr", "Y_wp", "Y_pq", "Z_vp", "Z_rp", "M_vp", "N_wp"):
        assert CANON[key] == pytest.approx(implied[key], abs=1e-12), key
    # the known difference: the table prints +-4.86, M_A gives K_pdot - N_rdot = 4.8096
    assert implied["M_rp"] == pytest.approx(4.8096) and CANON["M_rp"] == 4.86
    assert implied["N_pq"] == pytest.approx(-4.8096) and CANON["N_pq"] == -4.86
    # no K cross terms in the table: M_A implies none either, for this axisymmetric hull
    for key in ("K_vw", "K_rw", "K_qv", "K_qr"):
        assert implied[key] == pytest.approx(0.0, abs=1e-12), key


def test_tabled_plus_munk_parts_reproduce_exact_added_mass_force():
    rng = np.random.default_rng(RNG_SEED + 3)
    am = ref.added_mass_parts_of_combined(CANON)
    assert am["M_uw"] == pytest.approx(-0.93 + 35.5) and am["N_uv"] == pytest.approx(-35.5 + 0.93)
    implied = ref.added_mass_cross_coefficients(CANON)
    d_rp, d_pq = implied["M_rp"] - CANON["M_rp"], implied["N_pq"] - CANON["N_pq"]
    for _ in range(5):
        nu = rng.normal(size=6)
        pp, q, r = nu[3:]
        tabled = ref.tabled_cross_force(nu, CANON) + ref.combined_lift_force(nu, am)
        exact = ref.added_mass_coriolis_force(nu, CANON)
        np.testing.assert_allclose(exact - tabled, [0, 0, 0, 0, d_rp * r * pp, d_pq * pp * q], atol=1e-12)
    # the two model variants differ by exactly this, everything else being equal
    x = ref.trim_state(5.0, 1.5)
    x[3:12] = [0.1, 0.05, -0.2, 1.5, 0.1, 0.05, 0.3, -0.2, 0.4]
    ctl = {"delta_s": 0.1, "delta_r": 0.05, "thrust": 3.86, "current_ned": (0.1, -0.2, 0.0)}
    ft = ref.force_parts(x, CANON, ctl)["total"]
    fe = ref.force_parts(x, CANON, ctl, cross_terms="exact")["total"]
    pp, q, r = x[9:12]
    np.testing.assert_allclose(fe - ft, [0, 0, 0, 0, d_rp * r * pp, d_pq * pp * q], atol=1e-12)


def test_coriolis_terms_do_no_work():
    """The Coriolis terms do no work: nu . C_RB(nu) nu = 0 and nu . C_A(nu) nu = 0.

    Also for a generic (non-axisymmetric) M_A.
    """
    rng = np.random.default_rng(RNG_SEED + 4)
    p = ref.with_changes(
        CANON,
        **{
            k: CANON[k] * rng.uniform(0.5, 1.5)
            for k in ("X_udot", "Y_vdot", "Z_wdot", "K_pdot", "M_qdot", "N_rdot", "Y_rdot", "Z_qdot")
        },
    )
    p["N_vdot"], p["M_wdot"] = p["Y_rdot"], p["Z_qdot"]
    for _ in range(5):
        nu = rng.normal(size=6)
        assert nu @ ref.rigid_body_coriolis_force(nu, p) == pytest.approx(0.0, abs=1e-12)
        assert nu @ ref.added_mass_coriolis_force(nu, p) == pytest.approx(0.0, abs=1e-12)


def test_exact_cross_terms_conserve_kinetic_energy():
    """No drag, lift, fins, prop, W = B = 0: 0.5 nu^T M nu is constant over 20 s (relative 1e-8)."""
    p = ref.with_changes(CANON, W=0.0, B=0.0)
    x0 = ref.trim_state(5.0, 1.0)
    x0[6:12] = [1.0, 0.2, -0.15, 0.5, 0.3, -0.2]
    t, xs = ref.simulate(
        x0, 20.0, p, {}, t_eval=np.linspace(0, 20, 201), cross_terms="exact", terms={"cross"}
    )
    ke = np.array([ref.kinetic_energy(s[6:], p) for s in xs])
    assert np.max(np.abs(ke / ke[0] - 1.0)) < 1e-8
    assert np.ptp(xs[:, 9]) > 0.1  # the motion is not trivial
    # the tabled cross terms, completed with the Munk parts of the combined coefficients, conserve
    # it as well: their M_rp / N_pq deviation (d r p, -d p q) does no work (q d r p - r d p q = 0)
    p_munk = ref.with_changes(p, **ref.added_mass_parts_of_combined(p))
    _, xs = ref.simulate(x0, 20.0, p_munk, {}, t_eval=np.linspace(0, 20, 201), terms={"cross", "lift"})
    ke = np.array([ref.kinetic_energy(s[6:], p) for s in xs])
    assert np.max(np.abs(ke / ke[0] - 1.0)) < 1e-8


def test_exact_cross_terms_conserve_energy_with_hydrostatics():
    """Same, with W = B and the CG below the CB: kinetic + hydrostatic potential energy is constant."""
    p = ref.with_changes(CANON, B=CANON["W"])
    x0 = ref.trim_state(5.0, 1.0)
    x0[3:12] = [0.3, -0.2, 0.0, 1.0, 0.2, -0.15, 0.5, 0.3, -0.2]
    _, xs = ref.simulate(
        x0, 20.0, p, {}, t_eval=np.linspace(0, 20, 201), cross_terms="exact", terms={"cross", "hydrostatics"}
    )
    e = np.array([ref.kinetic_energy(s[6:], p) + ref.potential_energy(s, p) for s in xs])
    ke0 = ref.kinetic_energy(x0[6:], p)
    assert np.max(np.abs(e - e[0])) / ke0 < 1e-8
    pe = np.array([ref.potential_energy(s, p) for s in xs])
    assert np.ptp(pe) > 1e-3 * ke0  # energy does move between the two


# ---------------------------------------------------------------------------------------------
# analytic answers


def test_constant_thrust_from_rest_accelerates_at_f_over_m_plus_added_mass():
    p = ref.with_changes(CANON, B=CANON["W"], r_G=[0.0, 0.0, 0.0])
    nd = ref.nu_dot(ref.trim_state(5.0, 0.0), p, {"thrust": 3.86})
    np.testing.assert_allclose(nd, [3.86 / (30.48 + 0.93), 0, 0, -0.543 / (0.177 + 0.0704), 0, 0], atol=1e-14)


def test_terminal_surge_speed():
    """Surge terms only: u(t) = U tanh(t / tau), U = sqrt(X_prop / -X_u|u|) = 1.5436 m/s."""
    p = _zero_coefs(ref.with_changes(CANON, r_G=[0.0, 0.0, 0.0]), keep=("X_udot", "X_uabsu", "X_prop"))
    u_term = math.sqrt(3.86 / 1.62)
    assert u_term == pytest.approx(1.5436, abs=1e-4)
    tau = (30.48 + 0.93) / math.sqrt(3.86 * 1.62)
    t_eval = np.linspace(0.0, 200.0, 401)
    t, xs = ref.simulate(ref.trim_state(5.0, 0.0), 200.0, p, {"thrust": 3.86}, t_eval=t_eval)
    np.testing.assert_allclose(xs[:, 6], u_term * np.tanh(t / tau), rtol=0, atol=1e-8)
    assert xs[-1, 6] == pytest.approx(u_term, abs=1e-6)
    np.testing.assert_allclose(xs[:, 0], u_term * tau * np.log(np.cosh(t / tau)), rtol=1e-8)
    others = [1, 2, 3, 4, 5, 7, 8, 9, 10, 11]
    assert np.max(np.abs(xs[:, others] - xs[0, others])) == 0


def test_neutral_vehicle_at_rest_stays_level_and_still():
    p = ref.with_changes(CANON, B=CANON["W"])
    x0 = ref.trim_state(5.0, 0.0)
    np.testing.assert_allclose(ref.nu_dot(x0, p, {}), 0.0, atol=1e-15)
    _, xs = ref.simulate(x0, 20.0, p, {}, t_eval=[0.0, 10.0, 20.0])
    np.testing.assert_allclose(xs, np.tile(x0, (3, 1)), atol=1e-12)


def test_roll_period_with_cg_below_cb():
    """W = B, drag off, released at rest from roll 0.3 rad: period 2 pi sqrt((Ixx - K_pdot)/(z_G W))."""
    p = ref.with_changes(CANON, B=CANON["W"])
    terms = set(ref.TERMS) - {"drag"}
    t0 = 2 * math.pi * math.sqrt((0.177 + 0.0704) / (0.0196 * 299.0))
    x0 = ref.trim_state(5.0, 0.0)
    x0[3] = 0.3
    t_eval = np.linspace(0.0, 15.0, 15001)
    t, xs = ref.simulate(x0, 15.0, p, {}, t_eval=t_eval, rtol=1e-10, atol=1e-11, terms=terms)
    periods = np.diff(_upward_crossings(t, xs[:, 3]))
    assert len(periods) >= 8
    assert np.mean(periods) == pytest.approx(t0, rel=0.02)
    assert np.max(np.abs(xs[:, 3])) == pytest.approx(0.3, rel=1e-6)  # undamped
    # small amplitude, sharper: roll couples to sway through m z_G (free body) and sway to yaw
    # through Y_rdot, which lowers the effective inertia to about
    # Ixx - K_pdot - (m z_G)^2 / (m - Y_vdot) (0.24199), exactly 1 / (M^-1)_pp (0.24195)
    x0[3] = 0.005
    t, xs = ref.simulate(x0, 15.0, p, {}, t_eval=t_eval, rtol=1e-10, atol=1e-11, terms=terms)
    i_eff = 1.0 / np.linalg.inv(ref.mass_matrix(p))[3, 3]
    assert i_eff == pytest.approx(0.177 + 0.0704 - (30.48 * 0.0196) ** 2 / (30.48 + 35.5), rel=2e-4)
    t_small = 2 * math.pi * math.sqrt(i_eff / (0.0196 * 299.0))
    assert np.mean(np.diff(_upward_crossings(t, xs[:, 3]))) == pytest.approx(t_small, rel=1e-5)


# ---------------------------------------------------------------------------------------------
# current


@pytest.mark.parametrize("cross_terms", ref.CROSS_TERM_VARIANTS)
def test_uniform_current_is_galilean(cross_terms):
    """In a constant NED current c, motion relative to the water is that in still water.

    The NED position is shifted by c t (the rigid-body and added-mass terms are parametrized
    so that this holds exactly).
    """
    c = np.array([0.3, -0.2, 0.05])
    ctl = {"delta_s": 0.05, "delta_r": -0.04, "thrust": 3.86}
    x_still = ref.trim_state(5.0, 1.5)
    x_still[3:12] = [0.1, -0.05, 0.4, 1.5, 0.05, 0.02, 0.05, -0.03, 0.04]
    x_cur = x_still.copy()
    x_cur[6:9] += ref.rotation(*x_still[3:6]).T @ c
    t_eval = np.linspace(0.0, 5.0, 11)
    t, xs = ref.simulate(x_still, 5.0, CANON, ctl, t_eval=t_eval, cross_terms=cross_terms)
    _, xc = ref.simulate(x_cur, 5.0, CANON, {**ctl, "current_ned": c}, t_eval=t_eval, cross_terms=cross_terms)
    np.testing.assert_allclose(xc[:, :3], xs[:, :3] + np.outer(t, c), atol=1e-8)
    np.testing.assert_allclose(xc[:, 3:6], xs[:, 3:6], atol=1e-8)
    nu_r = np.array([xc[k, 6:9] - ref.rotation(*xc[k, 3:6]).T @ c for k in range(len(t))])
    np.testing.assert_allclose(nu_r, xs[:, 6:9], atol=1e-8)
    np.testing.assert_allclose(xc[:, 9:], xs[:, 9:], atol=1e-8)
    assert np.ptp(xs[:, 4]) > 0.01  # the run is not trivial


def test_simulate_agrees_with_rhs():
    x0 = ref.trim_state(5.0, 1.5)
    x0[3:12] = [0.1, 0.05, -0.2, 1.5, 0.1, 0.05, 0.3, -0.2, 0.4]
    ctl = {"delta_s": 0.1, "delta_r": 0.05, "thrust": 3.86, "d_out": 0.5, "current_ned": (0.1, 0.2, 0)}
    h = 1e-5
    _, xs = ref.simulate(x0, h, CANON, ctl, t_eval=[0.0, h])
    np.testing.assert_allclose((xs[1] - xs[0]) / h, ref.rhs(0.0, x0, CANON, ctl), rtol=1e-3, atol=1e-6)
