"""The sea around the vehicle: free surface, floating draft, waves, sea floor (issue 11).

Physics checked against hand computations, linear wave theory and the independent reference ODE
(``tests/reference/prestero_ode.py`` with its :class:`Sea`).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from scipy.optimize import brentq

from auv_env.core.contracts import Command, InitialState
from auv_env.core.vehicle import load_vehicle_params
from auv_env.plants.mujoco6dof import Mujoco6DOF
from auv_env.sim import environment
from auv_env.sim import waves as waves_lib
from tests.reference import prestero_ode as ref
from tests.sea_helpers import reference_sea

VP = load_vehicle_params()
G = VP.coef["g"]


def _state(plant) -> np.ndarray:
    s = plant.state
    return np.r_[s.position_ned, s.euler, s.nu]


def _run(plant, x0, seconds, command, step=1.0):
    plant.reset(InitialState(position_ned=tuple(x0[:3]), euler=tuple(x0[3:6]), nu=tuple(x0[6:])))
    out = []
    for _ in range(round(seconds / step)):
        plant.advance(step, Command(*command))
        out.append(_state(plant))
    return np.array(out)


# ------------------------------------------------------------------------------------------------
# exactness where nothing changed


@pytest.mark.parametrize("depth", [5.0, 0.75])
def test_deep_vehicle_gives_the_same_numbers_with_the_surface_on_or_off(depth):
    # 0.75 m: the hull's top (radius 0.0955 m, pitched 20 deg: nose 0.611 m ahead) is still under water
    x0 = InitialState(
        position_ned=(1.0, -2.0, depth), euler=(0.1, 0.35, 0.4), nu=(1.5, 0.1, -0.05, 0.1, 0.05, -0.1)
    )
    runs = []
    for surface in (True, False):
        p = Mujoco6DOF(surface=surface)
        p.reset(x0)
        p.advance(0.5, Command(0.05, -0.03, 3.86))
        runs.append((p.data.qpos.copy(), p.data.qvel.copy(), p.hydro_parts_vector()))
    for a, b in zip(*runs):
        np.testing.assert_array_equal(a, b)


def test_surface_off_lets_the_vehicle_rise_out_of_the_water_as_before():
    p = Mujoco6DOF(surface=False)
    p.reset(InitialState(position_ned=(0.0, 0.0, 0.2), nu=(0.0,) * 6))
    p.advance(5.0, Command(0.0, 0.0, 0.0))
    assert p.state.position_ned[2] < -0.3  # above the (absent) surface, full buoyancy
    assert p.environment()["env.broached"] == 0.0 and p.environment()["env.submerged_fraction"] == 1.0


# ------------------------------------------------------------------------------------------------
# floating


def _level_draft() -> float:
    """Hand computation: CB depth [m] where the level hull's submerged volume is W/B of the hull's."""
    sea = reference_sea(slices=20000)

    def excess(z):
        return ref.submersion(np.r_[0, 0, z, 0, 0, 0, 0, 0, 0, 0, 0, 0], 0.0, sea)["fraction"] - VP.W / VP.B

    return brentq(excess, -0.09, 0.095, xtol=1e-10)


def test_positively_buoyant_vehicle_rises_and_floats_at_the_hand_computed_draft():
    draft = _level_draft()
    # W/B = 299/306: 2.3 % of the hull out of the water; the level hull's axis lies ~8 cm down
    assert 0.07 < draft < 0.09
    p = Mujoco6DOF()
    X = _run(p, np.r_[0, 0, 2.0, np.zeros(9)], 160.0, (0.0, 0.0, 0.0), step=1.0)
    assert X[:, 2].min() > -0.2  # it never leaves the water
    final = X[-1]
    # the heave-pitch motion at the surface is lightly damped: +-1.5 mm about the draft after 100 s
    assert X[100:, 2].mean() == pytest.approx(draft, abs=5e-4)
    assert np.abs(X[100:, 2] - draft).max() < 3e-3
    assert abs(final[4]) < math.radians(0.5) and abs(final[3]) < 1e-6  # nearly level, no roll
    assert np.abs(final[6:]).max() < 1e-2  # settling (the surge mode at the surface is lightly damped)
    env = p.environment()
    assert env["env.submerged_fraction"] == pytest.approx(VP.W / VP.B, abs=5e-3)  # still heaving by ~1 mm
    assert env["env.broached"] == 1.0 and env["env.floating"] == 1.0
    # CG under CB: the submerged part's centroid (independent geometry) lies above the CG
    sub = ref.submersion(final, 0.0, reference_sea(slices=20000))
    rot = ref.rotation(*final[3:6])
    cb = rot @ (VP.r_B + sub["shift"])
    cg = rot @ VP.r_G
    assert abs(cb[0] - cg[0]) < 5e-4 and abs(cb[1] - cg[1]) < 1e-6


def test_submerged_fraction_and_hull_top_against_the_reference_geometry():
    p = Mujoco6DOF()
    sea = reference_sea(slices=20000)
    for x in (
        np.r_[0, 0, 0.05, 0.3, 0.2, 1.0, np.zeros(6)],
        np.r_[0, 0, 0.3, 0.0, 0.5, 0.0, np.zeros(6)],
        np.r_[0, 0, -0.05, -0.2, -0.1, 0.0, np.zeros(6)],
    ):
        p.reset(InitialState(position_ned=tuple(x[:3]), euler=tuple(x[3:6])))
        sub = ref.submersion(x, 0.0, sea)
        env = p.environment()
        assert env["env.submerged_fraction"] == pytest.approx(sub["fraction"], abs=2e-4)
        assert env["env.hull_top"] == pytest.approx(sub["top"], abs=2e-3)
        assert 0 < sub["fraction"] < 1 and env["env.broached"] == 1.0


# ------------------------------------------------------------------------------------------------
# the reference ODE with the surface and waves


@pytest.mark.parametrize(
    "x0, command, waves",
    [
        # rising from rest through the surface, pitched and rolled (inclined waterline)
        (np.r_[0, 0, 0.6, 0.3, 0.15, 0, np.zeros(6)], (0.0, 0.0, 0.0), None),
        # deep under a regular sea at 30 deg
        (ref.trim_state(5.0), (0.02, 0.0, 3.86), waves_lib.regular(1.0, 6.0, math.radians(30), g=G)),
        # at the surface in an irregular sea
        (
            np.r_[0, 0, 0.12, 0, 0, 0, 1.5, 0, 0, 0, 0, 0],
            (0.0, 0.01, 3.86),
            waves_lib.irregular(0.4, 4.0, components=8, direction=0.5, seed=3, g=G),
        ),
    ],
    ids=["rise_through_surface", "deep_regular_waves", "surface_irregular_waves"],
)
def test_plant_matches_the_reference_ode_with_surface_and_waves(x0, command, waves):
    p = Mujoco6DOF(fin_limit=None, waves=waves)
    X = _run(p, x0, 4.0, command)
    params = ref.params_from_vehicle(VP)
    controls = {"delta_s": command[0], "delta_r": command[1], "thrust": command[2]}
    _, Y = ref.simulate(
        x0,
        4.0,
        params,
        controls,
        t_eval=np.arange(1.0, 5.0),
        sea=reference_sea(waves, 1000),
        rtol=1e-8,
        atol=1e-9,
    )
    np.testing.assert_allclose(X[:, :6], Y[:, :6], atol=2e-4)
    np.testing.assert_allclose(X[:, 6:], Y[:, 6:], atol=5e-4)
    sea = reference_sea(waves, 1000)
    least = min(ref.submersion(y, t, sea)["fraction"] for t, y in zip(np.arange(1.0, 5.0), Y))
    assert (least < 0.99) == (waves is None or waves.n > 1)  # the surface cases do break the surface


# ------------------------------------------------------------------------------------------------
# linear wave theory


def _neutral_undamped(waves):
    """Neutrally buoyant (B = W, CG at CB, g = W/m), no drag, lift, fins or thrust."""

    def edit(root):
        root.find("body", "remus100").inertial.pos = [0.0, 0.0, 0.0]

    return Mujoco6DOF(
        waves=waves,
        overrides={"B": VP.W, "g": VP.W / VP.mass, "terms": "added_mass hydrostatics"},
        edit=edit,
    )


def _orbit_error(height: float, z0: float = 10.0) -> float:
    """Largest deviation from the linear-theory orbit over one period, relative to its radius."""
    wave = waves_lib.regular(height, 8.0, 0.0, g=G)
    a, omega, k = wave.components[0, :3]
    p = _neutral_undamped(wave)
    v0, _ = wave.kinematics(0.0, (0.0, 0.0, z0))
    p.reset(InitialState(position_ned=(0.0, 0.0, z0), nu=tuple(v0) + (0.0, 0.0, 0.0)))
    radius = a * math.exp(-k * z0)
    worst = 0.0
    for _ in range(16):
        p.advance(0.5, Command(0.0, 0.0, 0.0))
        t = p.state.t
        # linear theory: the particle starting at the origin moves on a circle of radius a e^{-k z}
        x_lin = np.array([radius * math.sin(omega * t), 0.0, z0 - radius * (math.cos(omega * t) - 1.0)])
        v_lin = radius * omega * np.array([math.cos(omega * t), 0.0, math.sin(omega * t)])
        worst = max(
            worst,
            float(np.max(np.abs(p.state.position_ned - x_lin))) / radius,
            float(np.max(np.abs(p.state.position_dot - v_lin))) / (radius * omega),
        )
        assert np.max(np.abs(p.state.euler)) < 1e-5  # it hardly rotates (second-order Munk moment)
    return worst


def test_neutral_undamped_body_in_deep_water_follows_the_orbital_motion():
    # the body feels the local acceleration at its own position: it follows the linear orbit up
    # to second-order terms (the missing convective acceleration, drift), relative size ~ k a
    small = _orbit_error(0.1)  # k a = 0.003
    large = _orbit_error(0.4)  # k a = 0.013
    assert small < 0.04
    assert large / small == pytest.approx(4.0, rel=0.1)  # the deviation is of second order


def test_wave_velocity_and_forces_decay_as_exp_minus_k_z():
    wave = waves_lib.regular(1.0, 5.0, 0.0, phase=0.7, g=G)
    k = wave.components[0, 2]
    p = Mujoco6DOF(waves=wave)
    rows = []
    for z in (3.0, 6.0, 12.0):
        p.reset(InitialState(position_ned=(0.0, 0.0, z), nu=(0.0,) * 6))
        raw = p.environment_raw()
        rows.append((np.array([raw["vw_n"], raw["vw_e"], raw["vw_d"]]), p.wave_force()))
    for (v1, f1), (v2, f2), dz in ((rows[0], rows[1], 3.0), (rows[0], rows[2], 9.0)):
        np.testing.assert_allclose(v2, v1 * math.exp(-k * dz), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(f2, f1 * math.exp(-k * dz), rtol=1e-12, atol=1e-12)
    # Froude-Krylov + added mass: heave force (B/g - Z_wdot) a_down on the level body at rest
    _, acc = wave.kinematics(0.0, (0.0, 0.0, 3.0))
    assert rows[0][1][2] == pytest.approx((VP.B / G - VP.coef["Z_wdot"]) * acc[2], rel=1e-12)


def _dnv_pm(omega, hs, tp):
    """Pierson-Moskowitz, DNV-RP-C205 eq. 3.5.5: 5/16 Hs^2 wp^4 w^-5 exp(-5/4 (w/wp)^-4)."""
    wp = 2 * math.pi / tp
    return 5.0 / 16.0 * hs**2 * wp**4 * omega**-5 * np.exp(-5.0 / 4.0 * (omega / wp) ** -4)


def _dnv_jonswap(omega, hs, tp, gamma):
    """JONSWAP, DNV-RP-C205 eq. 3.5.5: A_g S_PM gamma^exp(-0.5 ((w - wp) / (sigma wp))^2).

    A_g = 1 - 0.287 ln(gamma); sigma = 0.07 for w <= wp and 0.09 above.
    """
    wp = 2 * math.pi / tp
    sigma = np.where(omega <= wp, 0.07, 0.09)
    a_gamma = 1.0 - 0.287 * math.log(gamma)
    return a_gamma * _dnv_pm(omega, hs, tp) * gamma ** np.exp(-0.5 * ((omega - wp) / (sigma * wp)) ** 2)


@pytest.mark.parametrize(
    "hs, tp, gamma", [(1.0, 6.0, 3.3), (2.5, 9.0, 1.0), (0.7, 4.5, 5.0), (3.0, 11.0, 2.0)]
)
def test_spectral_density_is_the_dnv_formula(hs, tp, gamma):
    wp = 2 * math.pi / tp
    omega = wp * np.concatenate([np.linspace(0.3, 4.0, 371), [1.0, 0.93, 1.07]])
    pm = waves_lib.spectral_density(omega, hs, tp, "pierson_moskowitz")
    js = waves_lib.spectral_density(omega, hs, tp, "jonswap", gamma)
    np.testing.assert_allclose(pm, _dnv_pm(omega, hs, tp), rtol=1e-13, atol=0)
    np.testing.assert_allclose(js, _dnv_jonswap(omega, hs, tp, gamma), rtol=1e-13, atol=0)
    # the peak of both at wp: S(wp) by hand, and a maximum there
    s_pm_peak = 5.0 / 16.0 * hs**2 / wp * math.exp(-1.25)
    assert pm[-3] == pytest.approx(s_pm_peak, rel=1e-13)
    assert js[-3] == pytest.approx((1 - 0.287 * math.log(gamma)) * gamma * s_pm_peak, rel=1e-13)
    fine = wp * np.linspace(0.6, 1.6, 20001)
    for name in SPECTRA_ARGS:
        assert fine[np.argmax(waves_lib.spectral_density(fine, hs, tp, name, gamma))] == pytest.approx(
            wp, rel=1e-3
        )
    # m0: exactly Hs^2 / 16 for PM (its closed-form integral); for JONSWAP within the accuracy
    # of DNV's normalising factor A_g (a fit: within 1 % for 1 <= gamma <= 7)
    from scipy.integrate import quad

    m0_pm = quad(lambda w: waves_lib.spectral_density(w, hs, tp, "pierson_moskowitz"), 0.0, np.inf)[0]
    assert m0_pm == pytest.approx(hs**2 / 16.0, rel=1e-9)
    m0_js = sum(
        quad(lambda w: waves_lib.spectral_density(w, hs, tp, "jonswap", gamma), lo, hi, limit=200)[0]
        for lo, hi in ((1e-6, wp), (wp, 3 * wp), (3 * wp, np.inf))
    )
    assert m0_js == pytest.approx(hs**2 / 16.0, rel=0.01)
    if gamma == 1.0:  # JONSWAP with gamma = 1 is Pierson-Moskowitz
        np.testing.assert_allclose(js, pm, rtol=1e-15)
    with pytest.raises(
        ValueError, match="unknown spectrum 'bretschneider'; choose one of jonswap, pierson_moskowitz"
    ):
        waves_lib.spectral_density(omega, hs, tp, "bretschneider")


SPECTRA_ARGS = ("pierson_moskowitz", "jonswap")


def test_irregular_sea_has_the_spectrum_significant_height_and_is_seeded():
    sea = waves_lib.irregular(1.5, 7.0, components=200, seed=4, g=G)
    assert sea.significant_height == pytest.approx(1.5, rel=0.03)  # 4 sqrt(m0) of the discretized spectrum
    again = waves_lib.irregular(1.5, 7.0, components=200, seed=4, g=G)
    np.testing.assert_array_equal(sea.components, again.components)
    assert not np.array_equal(
        sea.components, waves_lib.irregular(1.5, 7.0, components=200, seed=5, g=G).components
    )
    np.testing.assert_allclose(sea.components[:, 2], sea.components[:, 1] ** 2 / G)  # deep-water dispersion
    # the plugin's elevation is the same sum
    p = Mujoco6DOF(waves=sea)
    p.reset(InitialState(position_ned=(3.0, -4.0, 5.0)))
    assert p.environment()["env.eta"] == pytest.approx(sea.elevation(0.0, 3.0, -4.0), abs=1e-12)


# ------------------------------------------------------------------------------------------------
# sea floor


def test_sinking_vehicle_lands_on_the_floor_and_the_contact_is_recorded():
    floor = 8.0
    p = Mujoco6DOF(floor_depth=floor, overrides={"B": 280.0})  # 19 N negatively buoyant
    assert environment.floor_depth(p.model) == floor
    assert not p.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    X = _run(p, np.r_[0, 0, 7.0, np.zeros(9)], 30.0, (0.0, 0.0, 0.0), step=5.0)
    radius = 0.0955  # the collision capsule (models/remus100/remus100.xml)
    assert X[-1, 2] == pytest.approx(floor - radius, abs=5e-3)
    assert np.abs(X[-1, 6:]).max() < 1e-2
    assert p.environment()["env.floor_contact"] == 1.0
    assert X[:, 2].max() < floor


def test_no_floor_keeps_contacts_off():
    p = Mujoco6DOF()
    assert environment.floor_depth(p.model) is None
    assert p.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
