"""Physics of the hydrodynamics plugin against analytic answers and conservation laws."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from mj_helpers import added_mass_body, body_nu, full_M, rigid_mass_body, set_state, vehicle_model

import auv_env  # noqa: F401  (registers the plugin)
from auv_env.core import frames
from auv_env.core.plugin import HYDRO_PARTS
from auv_env.core.vehicle import load_vehicle_params

P = load_vehicle_params()
# no added-mass couplings, and the cross terms they imply (X_qq = Z_qdot, X_rr = -Y_rdot, ...) zeroed
UNCOUPLED = {
    "Z_qdot": 0.0,
    "M_wdot": 0.0,
    "Y_rdot": 0.0,
    "N_vdot": 0.0,
    "X_qq": 0.0,
    "X_rr": 0.0,
    "Y_pq": 0.0,
    "Z_rp": 0.0,
    "M_vp": 0.0,
    "N_wp": 0.0,
}
INTEGRATORS = ["Euler", "RK4", "implicitfast"]
TILT = (0.3, -0.4, 1.0)


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("axis", range(6))
def test_rigid_twin_constant_body_force(integrator, axis):
    """A constant body-axis force or moment on a tilted body: acceleration F / (m + m_A).

    CG at the origin and no added-mass couplings, so each axis is decoupled; only the added mass
    acts (terms = added_mass), and it must behave exactly as extra rigid inertia.
    """
    m, d = vehicle_model(
        integrator=integrator, timestep=0.01, cg=(0, 0, 0), overrides={**UNCOUPLED, "terms": "added_mass"}
    )
    set_state(m, d, euler=TILT)
    inertia = [P.mass] * 3 + list(P.inertia_cg)  # CG moved to the origin: diaginertia is about it
    added = [-P["X_udot"], -P["Y_vdot"], -P["Z_wdot"], -P["K_pdot"], -P["M_qdot"], -P["N_rdot"]]
    expected = 2.5 / (inertia[axis] + added[axis])
    R = d.xmat[1].reshape(3, 3)
    e = np.zeros(3)
    e[axis % 3] = 2.5
    n = 100
    for _ in range(n):
        # xfrc_applied is a world-frame force at the CG (= origin here) and a world torque
        R = d.xmat[1].reshape(3, 3)
        d.xfrc_applied[1] = 0
        d.xfrc_applied[1, 3 * (axis // 3) : 3 * (axis // 3) + 3] = R @ e
        mujoco.mj_step(m, d)
    d.xfrc_applied[1] = 0
    d.xfrc_applied[1, 3 * (axis // 3) : 3 * (axis // 3) + 3] = d.xmat[1].reshape(3, 3) @ e
    mujoco.mj_forward(m, d)
    nu = body_nu(d)
    nu_dot = frames.body_acceleration(d.xmat[1].reshape(3, 3), d.qvel, d.qacc)
    assert nu_dot[axis] == pytest.approx(expected, rel=1e-9)
    assert nu[axis] == pytest.approx(expected * n * m.opt.timestep, rel=1e-9)
    others = np.delete(nu_dot, axis)
    assert np.max(np.abs(others)) < 1e-9 * abs(expected)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_coupled_added_mass_matches_6x6_inertia(integrator):
    """With the CG offset and added-mass couplings: nu_dot = (M_RB + M_A)^-1 tau at rest."""
    m, d = vehicle_model(integrator=integrator, overrides={"terms": "added_mass"})
    set_state(m, d, euler=TILT)
    tau = np.array([1.0, -2.0, 3.0, 0.1, -0.5, 0.7])
    R = d.xmat[1].reshape(3, 3)
    # world force at the CG with the moment it makes about the origin removed: apply the body-frame
    # force at the CG and correct the moment so that tau is the force/moment about the origin
    r_cg_w = R @ P.r_G
    f_w = R @ tau[:3]
    torque_origin_w = R @ tau[3:]
    d.xfrc_applied[1, :3] = f_w
    d.xfrc_applied[1, 3:] = torque_origin_w - np.cross(r_cg_w, f_w)
    mujoco.mj_forward(m, d)
    nu_dot = frames.body_acceleration(R, d.qvel, d.qacc)
    expected = np.linalg.solve(rigid_mass_body(P) + added_mass_body(P), tau)
    np.testing.assert_allclose(nu_dot, expected, rtol=1e-9, atol=1e-12)


def test_mass_matrix_holds_rigid_plus_added_mass():
    """d.M is T' (M_RB + M_A) T with T = blockdiag(R', I) on a tilted body."""
    m, d = vehicle_model()
    set_state(m, d, euler=TILT, nu=(1.5, 0.1, -0.1, 0.2, 0.1, -0.3))
    R = d.xmat[1].reshape(3, 3)
    T = np.zeros((6, 6))
    T[:3, :3] = R.T
    T[3:, 3:] = np.eye(3)
    expected = T.T @ (rigid_mass_body(P) + added_mass_body(P)) @ T
    np.testing.assert_allclose(full_M(m, d), expected, rtol=0, atol=1e-12)


def test_added_mass_is_idempotent_under_pipeline_reruns():
    """Re-running stages (mj_forwardSkip, finite differences) leaves M and qacc unchanged."""
    m, d = vehicle_model()
    set_state(m, d, euler=TILT, nu=(1.5, 0.1, -0.1, 0.2, 0.1, -0.3), ctrl=(0.1, -0.05, 3.86))
    M0, qacc0, qLD0 = full_M(m, d), d.qacc.copy(), d.qLD.copy()
    for skip in (mujoco.mjtStage.mjSTAGE_POS, mujoco.mjtStage.mjSTAGE_VEL, mujoco.mjtStage.mjSTAGE_POS):
        mujoco.mj_forwardSkip(m, d, skip, 0)
        np.testing.assert_array_equal(full_M(m, d), M0)
        np.testing.assert_array_equal(d.qacc, qacc0)
        np.testing.assert_array_equal(d.qLD, qLD0)
    mujoco.mj_forward(m, d)
    np.testing.assert_array_equal(d.qacc, qacc0)
    # finite-difference linearisation re-runs the pipeline many times; the data must come back
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST  # transitionFD refuses RK4
    A = np.zeros((2 * m.nv, 2 * m.nv))
    mujoco.mjd_transitionFD(m, d, 1e-6, 1, A, None, None, None)
    mujoco.mj_forward(m, d)
    np.testing.assert_array_equal(d.qacc, qacc0)
    assert np.all(np.isfinite(A))


def test_parts_add_up_to_the_applied_generalized_force():
    m, d = vehicle_model()
    set_state(m, d, euler=TILT, nu=(1.4, 0.2, -0.15, 0.3, -0.2, 0.25), ctrl=(0.1, -0.07, 3.5))
    d.userdata[:3] = (0.2, -0.1, 0.05)
    d.userdata[3:9] = (0.5, -0.4, 0.3, 0.02, 3.0, -0.1)
    mujoco.mj_forward(m, d)
    adr = m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "hydro_parts")]
    parts = d.sensordata[adr : adr + 6 * len(HYDRO_PARTS)].reshape(-1, 6)
    tau = parts.sum(axis=0)
    R = d.xmat[1].reshape(3, 3)
    generalized = np.concatenate([R @ tau[:3], tau[3:]])
    np.testing.assert_allclose(d.qfrc_passive, generalized, rtol=0, atol=1e-12)
    assert np.count_nonzero(np.abs(parts).sum(axis=1) > 1e-6) == len(HYDRO_PARTS)
    np.testing.assert_allclose(d.sensordata[adr + 48 : adr + 51], (0.1, -0.07, 3.5))


def test_fin_and_thrust_limits_are_applied():
    m, d = vehicle_model(overrides={"fin_limit": 0.2, "thrust_max": 5.0})
    set_state(m, d, nu=(1.5, 0, 0, 0, 0, 0), ctrl=(0.5, -0.9, 12.0))
    adr = m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "hydro_parts")]
    np.testing.assert_allclose(d.sensordata[adr + 48 : adr + 51], (0.2, -0.2, 5.0))
    fins = d.sensordata[adr + 18 : adr + 24]
    u = 1.5
    assert fins[4] == pytest.approx(P["M_uuds"] * u * u * 0.2, rel=1e-12)
    assert fins[5] == pytest.approx(P["N_uudr"] * u * u * -0.2, rel=1e-12)


def test_fin_lag_and_rate_limit():
    """A 0.2 rad step: first-order lag tau = 0.1 s, then a 0.5 rad/s rate limit."""
    dt = 0.001
    m, d = vehicle_model(timestep=dt, overrides={"fin_tau": 0.1})
    set_state(m, d, ctrl=(0.2, 0, 0))
    for _ in range(100):
        mujoco.mj_step(m, d)
    st = d.plugin_state[m.plugin_stateadr[0]]
    assert st == pytest.approx(0.2 * (1 - math.exp(-1.0)), rel=1e-9)
    m, d = vehicle_model(timestep=dt, overrides={"fin_rate": 0.5})
    set_state(m, d, ctrl=(0.2, 0, 0))
    for _ in range(200):
        mujoco.mj_step(m, d)
    assert d.plugin_state[m.plugin_stateadr[0]] == pytest.approx(0.1, rel=1e-9)
    for _ in range(300):
        mujoco.mj_step(m, d)
    assert d.plugin_state[m.plugin_stateadr[0]] == pytest.approx(0.2, rel=1e-12)


def test_terminal_surge_speed():
    """Thrust against quadratic drag alone: u -> sqrt(X_prop / -X_u|u|) = 1.5436 m/s."""
    m, d = vehicle_model(timestep=0.02, cg=(0, 0, 0), overrides={"terms": "drag propulsion", "K_prop": 0.0})
    set_state(m, d, ctrl=(0, 0, P["X_prop"]))
    for _ in range(int(200 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    u = body_nu(d)[0]
    assert u == pytest.approx(math.sqrt(P["X_prop"] / -P["X_uabsu"]), rel=1e-9)
    assert u == pytest.approx(1.5436, abs=5e-5)


def test_neutral_vehicle_with_cg_below_cb_rests_level():
    m, d = vehicle_model(overrides={"B": P.W})
    set_state(m, d)
    for _ in range(int(60 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    assert np.max(np.abs(d.qvel)) < 1e-14
    np.testing.assert_allclose(frames.quat_mj_to_ned(d.qpos[3:7]), [1, 0, 0, 0], atol=1e-14)


def test_tilted_neutral_vehicle_returns_level():
    """Roll and pitch offsets decay to level under the CG-below-CB restoring moment and drag."""
    m, d = vehicle_model(overrides={"B": P.W})
    set_state(m, d, euler=(0.3, 0.2, 0.5))
    for _ in range(int(120 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    phi, theta, psi = frames.euler_from_quat(frames.quat_mj_to_ned(d.qpos[3:7]))
    assert abs(phi) < 0.02 and abs(theta) < 1e-3


def test_kinetic_energy_conserved_without_dissipation():
    """Only added-mass (Coriolis, Munk) terms: 1/2 qvel' M qvel, M = rigid + added, is conserved."""
    m, d = vehicle_model(timestep=0.002, overrides={"terms": "added_mass"})
    set_state(m, d, euler=TILT, nu=(1.5, 0.2, 0.3, 0.5, 0.2, 0.3))

    def energy():
        return 0.5 * d.qvel @ full_M(m, d) @ d.qvel

    e0 = energy()
    nu0 = body_nu(d)
    for _ in range(int(20 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    mujoco.mj_forward(m, d)
    assert energy() == pytest.approx(e0, rel=1e-8)
    assert np.max(np.abs(body_nu(d) - nu0)) > 0.05  # the motion did change


def test_rk4_error_falls_as_dt_to_the_fourth():
    """Open-loop 4 s from trim with stern plane +5 deg: the error ratio per halving is 16."""

    def final(dt):
        m, d = vehicle_model(timestep=dt, overrides={"fin_limit": "inf"})
        set_state(m, d, nu=(1.5436, 0, 0, 0, 0, 0), ctrl=(math.radians(5), 0, 3.86))
        for _ in range(round(4.0 / dt)):
            mujoco.mj_step(m, d)
        return np.concatenate([d.qpos, d.qvel])

    ref = final(0.0025)
    errs = [np.max(np.abs(final(dt) - ref)) for dt in (0.08, 0.04, 0.02)]
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    assert orders[0] == pytest.approx(4.0, abs=0.3)
    assert orders[1] == pytest.approx(4.0, abs=0.3)


def test_two_models_in_one_process_do_not_interfere():
    a, da = vehicle_model()
    b, db = vehicle_model(overrides={"M_qabsq": -9.4, "B": 310.0})
    alone = []
    for m, d in ((a, da), (b, db)):
        set_state(m, d, nu=(1.5, 0, 0.1, 0, 0.05, 0), ctrl=(0.05, 0.02, 3.86))
        for _ in range(400):
            mujoco.mj_step(m, d)
        alone.append(np.concatenate([d.qpos, d.qvel]))
    for m, d in ((a, da), (b, db)):
        set_state(m, d, nu=(1.5, 0, 0.1, 0, 0.05, 0), ctrl=(0.05, 0.02, 3.86))
    for _ in range(400):
        mujoco.mj_step(a, da)
        mujoco.mj_step(b, db)
    np.testing.assert_array_equal(np.concatenate([da.qpos, da.qvel]), alone[0])
    np.testing.assert_array_equal(np.concatenate([db.qpos, db.qvel]), alone[1])
    assert np.max(np.abs(alone[0] - alone[1])) > 1e-3


def test_multithreaded_rollout_matches_serial_steps():
    """The plugin runs per mjData: mujoco.rollout on 2 threads reproduces sequential mj_step."""
    from mujoco import rollout

    m, d = vehicle_model()
    set_state(m, d, nu=(1.5, 0, 0, 0, 0, 0), ctrl=(0.05, 0, 3.86))
    size = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    x0 = np.empty(size)
    mujoco.mj_getState(m, d, x0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    nstep = 200
    ctrl = np.tile([0.05, 0.0, 3.86], (4, nstep, 1))
    ctrl[1, :, 0] = -0.05
    ctrl[2, :, 1] = 0.1
    states, _ = rollout.rollout([m] * 4, [mujoco.MjData(m) for _ in range(2)], np.tile(x0, (4, 1)), ctrl)
    for k in range(4):
        mujoco.mj_setState(m, d, x0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        for i in range(nstep):
            d.ctrl[:3] = ctrl[k, i]
            mujoco.mj_step(m, d)
        s = np.empty(size)
        mujoco.mj_getState(m, d, s, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        np.testing.assert_array_equal(states[k, -1], s)
