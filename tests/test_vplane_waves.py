"""The vertical-plane model with waves (auv_env.plants.vplane, ``waves=``) against the 6-DOF plugin's sea.

The plane model's wave terms (orbital velocity at the centre of buoyancy joining the current; the
wave acceleration as Froude-Krylov plus added-mass force) must be the plugin's for a fully
submerged hull: at random states, commands, currents, D_out, north positions and times, its
derivatives equal MuJoCo's ``qacc`` to rounding, for a regular and an irregular sea. Its hull-top
stations must be a necessary condition of the plugin's "under water".
"""

import math

import mujoco
import numpy as np
import pytest

from auv_env.core import frames
from auv_env.plants.vplane import PlaneModel, hull_length, vehicle_for, wave_kinematics
from auv_env.sim import environment, waves
from auv_env.sim import model as model_lib
from tests.mj_helpers import set_state, vehicle_model

N_STATES = 2000
G = vehicle_for().coef["g"]
SEAS = {
    # waves_depth_hold's sea (H = 2 m, T = 6 s), travelling north-east so both direction cosines act
    "regular": waves.regular(2.0, 6.0, direction=0.3, phase=0.7, g=G),
    # near_surface_transit's sea: JONSWAP H_s = 1 m, T_p = 6 s, 32 components, head seas
    "jonswap": waves.irregular(1.0, 6.0, components=32, direction=math.pi, seed=3, g=G),
    # over a 40 m floor (finite-depth dispersion and profiles): a 10 s swell (k h = 1.7) and a
    # JONSWAP sea of T_p = 9 s
    "regular_40m": waves.regular(2.0, 10.0, direction=0.3, phase=0.7, g=G, depth=40.0),
    "jonswap_40m": waves.irregular(1.0, 9.0, components=32, direction=math.pi, seed=3, g=G, depth=40.0),
}
FRACTION = environment.ENV_OFFSET + environment.ENV_FIELDS.index("fraction")
TOP = environment.ENV_OFFSET + environment.ENV_FIELDS.index("top")


def _random_inputs(rng, n, z_lo):
    x = np.column_stack(
        [
            rng.uniform(0.2, 2.5, n),  # u
            rng.uniform(-0.5, 0.5, n),  # w
            rng.uniform(-0.6, 0.6, n),  # q
            rng.uniform(z_lo, z_lo + 25.0, n),  # z: the whole hull under the lowest trough
            rng.uniform(-1.0, 1.0, n),  # theta
            rng.uniform(-200.0, 200.0, n),  # x_n
        ]
    )
    a = np.column_stack([rng.uniform(-0.4, 0.4, n), rng.uniform(0.0, 10.0, n)])
    d = np.column_stack(
        [
            rng.uniform(-30, 30, n),  # D_out
            rng.uniform(-0.5, 0.5, n),  # current north
            rng.uniform(-0.2, 0.2, n),  # current down
            rng.uniform(0.0, 200.0, n),  # t
        ]
    )
    return x, a, d


def _sea_model(field):
    cfg = {"fin_limit": math.inf, "surface": "on", "waves": field.config(), "water_depth": field.depth}
    return vehicle_model(overrides=cfg)


def _env(m, dat, offset):
    """The plugin sensor's value at ``offset`` in its block."""
    sensor = int(np.flatnonzero(m.sensor_type == mujoco.mjtSensor.mjSENS_PLUGIN)[0])
    return float(dat.sensordata[m.sensor_adr[sensor] + offset])


def _mujoco_derivatives(field, x, a, d):
    """(u', w', q', z', theta', x_n') and the submerged fraction from mj_forward with the sea on."""
    m, dat = _sea_model(field)
    out, frac = np.empty_like(x), np.empty(len(x))
    for i, (xi, ai, di) in enumerate(zip(x, a, d)):
        u, w, q, z, th, xn = xi
        set_state(m, dat, pos_ned=(xn, 0, z), euler=(0, th, 0), nu=(u, 0, w, 0, q, 0), ctrl=(ai[0], 0, ai[1]))
        dat.userdata[model_lib.USERDATA_CURRENT] = (di[1], 0.0, di[2])
        dat.userdata[7] = di[0]
        dat.time = di[3]
        mujoco.mj_forward(m, dat)
        R = dat.xmat[1].reshape(3, 3)
        acc = frames.body_acceleration(R, dat.qvel[:6], dat.qacc[:6])
        out[i] = (acc[0], acc[2], acc[4], -dat.qvel[2], dat.qvel[4], dat.qvel[0])  # world z is up
        frac[i] = _env(m, dat, FRACTION)
    return out, frac


@pytest.mark.parametrize("sea", sorted(SEAS))
def test_wave_plane_model_equals_the_plugin_at_random_states(sea):
    field = SEAS[sea]
    rng = np.random.default_rng(17)
    # deeper than the highest possible crest plus the hull's reach
    x, a, d = _random_inputs(rng, N_STATES, z_lo=float(np.sum(field.components[:, 0])) + 1.0)
    model = PlaneModel("mujoco6dof", vehicle_for(), waves=field)
    assert model.states[-1] == "x_n" and model.disturbances[-1] == "t"
    ours = model.derivatives(x, a, d)
    theirs, frac = _mujoco_derivatives(field, x, a, d)
    np.testing.assert_array_equal(frac, 1.0)  # the hull is fully submerged at every state
    scale = np.max(np.abs(theirs), axis=0)
    err = np.max(np.abs(ours - theirs), axis=0)
    np.testing.assert_array_less(err, 1e-11 * scale + 1e-13)
    # the waves matter here: without them the derivatives differ by far more than rounding
    calm = PlaneModel("mujoco6dof", vehicle_for()).derivatives(x[:, :5], a, d[:, :3])
    assert np.max(np.abs(calm[:, 2] - theirs[:, 2])) > 1e-3


@pytest.mark.parametrize("sea", ["jonswap", "jonswap_40m"])
def test_wave_kinematics_equal_the_python_wave_field(sea):
    field = SEAS[sea]
    for xn, z, t in ((3.0, 2.5, 11.0), (-40.0, 7.0, 93.2), (5.0, 39.0, 4.0)):
        vel, acc = field.kinematics(t, (xn, 0.0, z))
        eta, vn, vd, an, ad = (float(v) for v in wave_kinematics(field, xn, z, t))
        assert eta == pytest.approx(field.elevation(t, xn, 0.0), abs=1e-13)
        np.testing.assert_allclose([vn, vd, an, ad], [vel[0], vel[2], acc[0], acc[2]], rtol=0, atol=1e-13)


def test_hull_top_stations_are_a_necessary_condition_of_the_plugins_under_water():
    """The max over the stations is <= the plugin's hull top (to its interpolation), and within 2 cm of it."""
    field = SEAS["jonswap"]
    model = PlaneModel("mujoco6dof", vehicle_for(), waves=field)
    m, dat = _sea_model(field)
    c = vehicle_for().coef
    reach = max(abs(c["hull_x_nose"]), abs(c["hull_x_nose"] - hull_length(c)))
    eta_max = float(np.sum(field.components[:, 0]))
    rng = np.random.default_rng(4)
    exact = 0
    for _ in range(300):
        z, th = rng.uniform(0.0, 2.0), rng.uniform(-0.5, 0.5)
        xn, t = rng.uniform(-50, 50), rng.uniform(0, 100)
        set_state(m, dat, pos_ned=(xn, 0, z), euler=(0, th, 0), nu=(1.5, 0, 0, 0, 0, 0))
        dat.time = t
        mujoco.mj_forward(m, dat)
        plugin_top = _env(m, dat, TOP)
        ours = float(np.max(np.asarray(model.hull_top([0, 0, 0, z, th, xn], t))))
        # the plugin interpolates the elevation along the hull (12 Chebyshev nodes): 1e-4 m
        assert ours <= plugin_top + 1e-4
        # where the plugin evaluates its stations (not its deep-water shortcut, an upper bound)
        if -z + reach * abs(math.sin(th)) + 0.5 * c["hull_d"] * math.cos(th) >= -eta_max:
            exact += 1
            assert ours > plugin_top - 0.02
    assert exact > 100


def test_waves_need_the_6dof_kind():
    with pytest.raises(ValueError, match="plane model kind 'reduced3' has no waves"):
        PlaneModel("reduced3", waves=SEAS["regular"])
