"""The vertical-plane model (auv_env.plants.vplane) against the 6-DOF plugin and the reduced plant."""

import math

import mujoco
import numpy as np
import pytest

from auv_env.core import frames
from auv_env.plants.reduced3 import Reduced3
from auv_env.plants.vplane import PlaneModel, vehicle_for
from auv_env.sim import model as model_lib
from tests.mj_helpers import set_state, vehicle_model

N_STATES = 3000


def _random_inputs(rng, n):
    x = np.column_stack(
        [
            rng.uniform(0.2, 2.5, n),  # u
            rng.uniform(-0.5, 0.5, n),  # w
            rng.uniform(-0.6, 0.6, n),  # q
            rng.uniform(0.0, 30.0, n),  # z
            rng.uniform(-1.2, 1.2, n),  # theta
        ]
    )
    a = np.column_stack([rng.uniform(-0.4, 0.4, n), rng.uniform(0.0, 10.0, n)])
    d = np.column_stack([rng.uniform(-30, 30, n), rng.uniform(-0.5, 0.5, n), rng.uniform(-0.2, 0.2, n)])
    return x, a, d


def _mujoco_derivatives(x, a, d):
    """(u', w', q', z', theta') from mj_forward on the 6-DOF model (v = p = r = 0, phi = psi = 0)."""
    # the plane model is that of unbounded water: the plugin's free surface off (the states reach z = 0)
    m, dat = vehicle_model(overrides={"fin_limit": math.inf, "surface": "off"})
    out = np.empty_like(x)
    for i, (xi, ai, di) in enumerate(zip(x, a, d)):
        u, w, q, z, th = xi
        # nu is the velocity over ground; set_state resets userdata, so the inputs go in after it
        set_state(m, dat, pos_ned=(0, 0, z), euler=(0, th, 0), nu=(u, 0, w, 0, q, 0), ctrl=(ai[0], 0, ai[1]))
        dat.userdata[model_lib.USERDATA_CURRENT] = (di[1], 0.0, di[2])
        dat.userdata[7] = di[0]
        mujoco.mj_forward(m, dat)
        R = dat.xmat[1].reshape(3, 3)
        acc = frames.body_acceleration(R, dat.qvel[:6], dat.qacc[:6])
        zdot = -dat.qvel[2]  # MuJoCo world z is up
        out[i] = (acc[0], acc[2], acc[4], zdot, dat.qvel[4])
    return out


def test_vertical_plane_model_equals_the_plugin_at_random_states():
    rng = np.random.default_rng(13)
    x, a, d = _random_inputs(rng, N_STATES)
    ours = PlaneModel("mujoco6dof", vehicle_for()).derivatives(x, a, d)
    theirs = _mujoco_derivatives(x, a, d)
    scale = np.max(np.abs(theirs), axis=0)
    err = np.max(np.abs(ours - theirs), axis=0)
    # rounding: about 1e-13 of each derivative's range
    np.testing.assert_array_less(err, 1e-11 * scale + 1e-13)


def test_vertical_plane_model_follows_coefficient_overrides():
    rng = np.random.default_rng(5)
    x, a, d = _random_inputs(rng, 50)
    base = PlaneModel("mujoco6dof", vehicle_for()).derivatives(x, a, d)
    changed = PlaneModel("mujoco6dof", vehicle_for({"M_uuds": -12.3})).derivatives(x, a, d)
    assert np.max(np.abs(changed[:, 2] - base[:, 2])) > 1e-3
    np.testing.assert_array_equal(changed[:, 3:], base[:, 3:])


def test_reduced_model_equals_the_reduced_plant():
    rng = np.random.default_rng(3)
    x, a, d = _random_inputs(rng, 500)
    plant = Reduced3(U_c=1.54)
    ours = PlaneModel("reduced3", surge_speed=1.54).derivatives(x, a, d)
    for xi, ai, di, oi in zip(x, a, d, ours):
        y = np.array([0.0, xi[3], xi[4], xi[2]])
        r = plant.rhs(y, ai[0], di[0])
        assert oi[3] == pytest.approx(r[1], rel=1e-14, abs=1e-15)
        assert oi[4] == pytest.approx(r[2], rel=1e-14, abs=1e-15)
        assert oi[2] == pytest.approx(r[3], rel=1e-12, abs=1e-14)
        assert oi[0] == oi[1] == 0.0


def test_unknown_model_kind_is_refused():
    with pytest.raises(ValueError, match="unknown plane model kind 'x'"):
        PlaneModel("x")
