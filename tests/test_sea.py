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


# ------------------------------------------------------------------------------------------------
# waves over a floor: finite-depth Airy theory


KH = (0.1, 0.6, 1.0, 3.0, 10.0, 40.0)


@pytest.mark.parametrize("kh", KH)
def test_the_wavenumber_satisfies_the_finite_depth_dispersion_relation(kh):
    h = 8.0
    k_true = kh / h
    omega = math.sqrt(G * k_true * math.tanh(kh))
    k = float(waves_lib.wavenumber(omega, G, h))
    assert k == pytest.approx(k_true, rel=1e-14)
    assert omega**2 == pytest.approx(G * k * math.tanh(k * h), rel=1e-14)
    # above both the deep-water k = omega^2 / g and the shallow-water k = omega / sqrt(g h)
    assert k >= omega**2 / G * (1 - 1e-15) and k >= omega / math.sqrt(G * h) * (1 - 1e-15)


def test_the_wavenumber_limits():
    omega = 2 * math.pi / 10.0
    deep = omega**2 / G
    assert float(waves_lib.wavenumber(omega, G)) == deep  # no floor: deep water exactly
    assert float(waves_lib.wavenumber(omega, G, 5000.0)) == pytest.approx(deep, rel=1e-15)  # k h -> inf
    h = 0.05  # k h = 0.03: shallow water, k -> omega / sqrt(g h) (1 + (k h)^2 / 6)
    k = float(waves_lib.wavenumber(omega, G, h))
    assert k == pytest.approx(omega / math.sqrt(G * h) * (1 + (k * h) ** 2 / 6), rel=1e-6)
    with pytest.raises(ValueError, match="water depth must be a positive number of metres, got -3.0"):
        waves_lib.wavenumber(omega, G, -3.0)


@pytest.mark.parametrize("kh", KH)
def test_finite_depth_kinematics_and_pressure_are_the_closed_forms(kh):
    h, a, beta, eps, t, x, y = 8.0, 0.6, 0.4, 0.3, 2.7, 3.1, -1.2
    k = kh / h
    omega = math.sqrt(G * k * math.tanh(kh))
    wave = waves_lib.WaveField(np.array([[a, omega, k, beta, eps]]), depth=h)
    th = k * (x * math.cos(beta) + y * math.sin(beta)) - omega * t + eps
    for z in (0.0, 0.3 * h, 0.7 * h, h):
        vel, acc = wave.kinematics(t, (x, y, z))
        ch, sh = math.cosh(k * (h - z)) / math.sinh(kh), math.sinh(k * (h - z)) / math.sinh(kh)
        u = a * omega * ch * math.cos(th)  # horizontal, along beta
        w_up = a * omega * sh * math.sin(th)
        du = a * omega**2 * ch * math.sin(th)
        dw_up = -a * omega**2 * sh * math.cos(th)
        want_v = [u * math.cos(beta), u * math.sin(beta), -w_up]
        want_a = [du * math.cos(beta), du * math.sin(beta), -dw_up]
        np.testing.assert_allclose(vel, want_v, rtol=1e-12, atol=1e-15 * a * omega)
        np.testing.assert_allclose(acc, want_a, rtol=1e-12, atol=1e-15 * a * omega**2)
        p = wave.pressure(t, (x, y, z), rho=1000.0, g=G)
        assert p == pytest.approx(
            1000.0 * G * a * math.cosh(k * (h - z)) / math.cosh(kh) * math.cos(th), rel=1e-12
        )
    # no flow through the floor: the vertical velocity and acceleration vanish at z = h
    vel, acc = wave.kinematics(t, (x, y, h))
    assert vel[2] == 0.0 and acc[2] == 0.0
    # the pressure gradient is -rho times the local acceleration (the linearised Euler equation)
    z, dx = 0.4 * h, 1e-4 / k
    grad = [
        (wave.pressure(t, (x + dx, y, z), 1.0, G) - wave.pressure(t, (x - dx, y, z), 1.0, G)) / (2 * dx),
        (wave.pressure(t, (x, y + dx, z), 1.0, G) - wave.pressure(t, (x, y - dx, z), 1.0, G)) / (2 * dx),
        (wave.pressure(t, (x, y, z + dx), 1.0, G) - wave.pressure(t, (x, y, z - dx), 1.0, G)) / (2 * dx),
    ]
    _, acc = wave.kinematics(t, (x, y, z))
    np.testing.assert_allclose(grad, -acc + [0, 0, 0], rtol=1e-6, atol=1e-9 * a * omega**2)


def test_deep_water_is_the_limit_of_a_deep_floor():
    deep = waves_lib.regular(2.0, 10.0, 0.3, 0.7, g=G)
    far = deep.at_depth(4000.0)  # k h = 160
    assert far.depth == 4000.0 and deep.at_depth(None) is deep
    for z in (0.0, 5.0, 40.0):
        for got, want in zip(
            far.kinematics(1.3, (2.0, 1.0, z)), deep.kinematics(1.3, (2.0, 1.0, z)), strict=True
        ):
            np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-17)


@pytest.mark.parametrize("floor", [8.0, 12.0, 30.0])
def test_the_plugin_applies_finite_depth_waves_over_the_floor(floor):
    # the case: T = 10 s over 8 m (k h = 0.6): k 46 % above omega^2 / g, the orbital
    # velocity at 5 m twice the deep-water value
    deep = waves_lib.regular(2.0, 10.0, 0.3, 0.7, g=G)
    p = Mujoco6DOF(waves=deep, floor_depth=floor, scene=False)
    field = p.waves
    assert field.depth == floor
    k = field.components[0, 2]
    assert field.components[0, 1] ** 2 == pytest.approx(G * k * math.tanh(k * floor), rel=1e-14)
    for z in (1.0, 5.0, floor - 0.2, floor):
        p.reset(InitialState(position_ned=(3.0, -2.0, z), nu=(0.0,) * 6))
        raw = p.environment_raw()
        vel, acc = field.kinematics(0.0, (3.0, -2.0, z))
        np.testing.assert_allclose([raw["vw_n"], raw["vw_e"], raw["vw_d"]], vel, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose([raw["aw_n"], raw["aw_e"], raw["aw_d"]], acc, rtol=1e-12, atol=1e-15)
        if z == floor:  # no vertical flow at the floor
            assert raw["vw_d"] == 0.0 and raw["aw_d"] == 0.0
    if floor == 8.0:  # the horizontal orbital velocity's amplitude at 5 m: 1.0125 m/s, deep 0.5138
        a, omega = field.components[0, :2]
        assert a * omega * math.cosh(k * 3.0) / math.sinh(k * 8.0) == pytest.approx(1.0125, abs=5e-5)
        assert a * omega * math.exp(-deep.components[0, 2] * 5.0) == pytest.approx(0.5138, abs=5e-5)
        assert k / deep.components[0, 2] == pytest.approx(1.863, abs=1e-3)  # deep water: 46 % low
    # the wave force: Froude-Krylov + added mass of the finite-depth acceleration (level body at rest)
    p.reset(InitialState(position_ned=(0.0, 0.0, 4.0), nu=(0.0,) * 6))
    _, acc = field.kinematics(0.0, (0.0, 0.0, 4.0))
    assert p.wave_force()[2] == pytest.approx((VP.B / G - VP.coef["Z_wdot"]) * acc[2], rel=1e-12)


def test_the_plugin_refuses_waves_whose_k_is_not_of_its_water_depth():
    deep = waves_lib.regular(2.0, 10.0, g=G)
    with pytest.raises(Exception, match="water_depth"):
        Mujoco6DOF(waves=deep, overrides={"water_depth": 8.0}, scene=False)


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


@pytest.mark.parametrize("spectrum, ratio", [("jonswap", 0.99617), ("pierson_moskowitz", 0.99231)])
def test_every_seed_has_the_requested_significant_height(spectrum, ratio):
    """Each component carries its whole bin's energy: H_s is the same for every seed.

    It is 4 sqrt(m0) of the spectrum over the band 0.5-3 wp, below the requested H_s by the band's
    truncation only: JONSWAP (gamma 3.3) 0.38 %, Pierson-Moskowitz 0.77 % (its tail above 3 wp).
    """
    from scipy.integrate import quad

    hs, tp = 1.0, 6.0
    wp = 2 * math.pi / tp

    def dens(w):
        return waves_lib.spectral_density(w, hs, tp, spectrum)

    band_m0 = (
        quad(dens, 0.5 * wp, wp, epsabs=0, epsrel=1e-13)[0]
        + quad(dens, wp, 3 * wp, epsabs=0, epsrel=1e-13)[0]
    )
    assert waves_lib.band_height(hs, tp, spectrum) == pytest.approx(4 * math.sqrt(band_m0), rel=1e-11)
    assert waves_lib.band_height(hs, tp, spectrum) == pytest.approx(ratio * hs, abs=1e-5)
    heights = []
    for seed in range(200):
        sea = waves_lib.irregular(hs, tp, spectrum=spectrum, seed=seed, g=G)  # the default 32 components
        heights.append(sea.significant_height)
        if seed < 3:  # each amplitude from its bin's energy (scipy's quadrature, independently)
            edges = np.linspace(0.5 * wp, 3 * wp, 33)
            want = [
                quad(dens, lo, hi, points=[wp] if lo < wp < hi else None, epsrel=1e-13)[0]
                for lo, hi in zip(edges[:-1], edges[1:], strict=True)
            ]
            np.testing.assert_allclose(sea.components[:, 0] ** 2 / 2, want, rtol=1e-10)
            assert np.all((sea.components[:, 1] >= edges[:-1]) & (sea.components[:, 1] <= edges[1:]))
    heights = np.array(heights)
    np.testing.assert_allclose(heights, 4 * math.sqrt(band_m0), rtol=1e-11)  # every seed the same
    if spectrum == "jonswap":  # the default sea: within 0.5 % of the requested H_s, truncation included
        assert np.all(np.abs(heights / hs - 1) < 0.005)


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


# ------------------------------------------------------------------------------------------------
# conservative partial buoyancy


def _hydrostatic_q(plant, z, theta):
    """Generalised hydrostatic forces (world-down force [N], pitch moment [N m]) at (z, theta), phi = 0."""
    plant.reset(InitialState(position_ned=(0.0, 0.0, z), euler=(0.0, theta, 0.0), nu=(0.0,) * 6))
    f = plant.hydro_parts()["hydrostatics"]
    return np.array([-math.sin(theta) * f[0] + math.cos(theta) * f[2], f[4]])


def test_the_hydrostatic_stiffness_at_the_floating_equilibrium_is_symmetric():
    """The hydrostatics are the gradient of a potential: K_z,theta = K_theta,z (to 1e-6 relative).

    A fixed offset of the wet part's centroid (the former r_B + (wet centroid - hull centroid))
    gave K_z,theta = -18.0 against K_theta,z = -13.5 here; the buoyancy weight along the hull
    gives one number.
    """
    from scipy.optimize import fsolve

    p = Mujoco6DOF(scene=False, overrides={"terms": "hydrostatics"})
    eq = fsolve(lambda v: _hydrostatic_q(p, *v), [0.08, 0.0], xtol=1e-14)
    assert np.max(np.abs(_hydrostatic_q(p, *eq))) < 1e-9
    assert 0.07 < eq[0] < 0.09 and abs(eq[1]) < 0.01  # afloat, ~8 cm draft, nearly level
    K = np.zeros((2, 2))
    for j, h in enumerate((1e-5, 1e-5)):
        e = np.zeros(2)
        e[j] = h
        K[:, j] = -(_hydrostatic_q(p, *(eq + e)) - _hydrostatic_q(p, *(eq - e))) / (2 * h)
    assert K[0, 0] > 0 and K[1, 1] > 0 and np.linalg.det(K) > 0  # a stable equilibrium
    assert abs(K[0, 1] - K[1, 0]) <= 1e-6 * np.max(np.abs(K))
    assert K[0, 1] == pytest.approx(-14.06, abs=0.01)


def _plugin_stations():
    """The plugin's hull quadrature: x [m], weight [m], radius [m] of its Gauss-Legendre stations.

    3 x hull_panels panels (nose, mid-body, tail) of 4 points each, as ``parse_sea`` builds them.
    """
    sea = reference_sea()
    h = sea.hull
    l_nose = h["a"] - h["a_offset"]
    seg = [0.0, l_nose, l_nose + h["b"], sea.length()]
    gx, gw = np.polynomial.legendre.leggauss(4)
    panels = int(VP.coef["hull_panels"])
    xi, wq = [], []
    for a, b in zip(seg[:-1], seg[1:], strict=True):
        ln = (b - a) / panels
        for k in range(panels):
            mid = a + (k + 0.5) * ln
            xi.extend(mid + 0.5 * ln * gx)
            wq.extend(0.5 * ln * gw)
    xi, wq = np.array(xi), np.array(wq)
    return h["x_nose"] - xi, wq, np.array([sea.radius(v) for v in xi])


def _hydrostatic_potential(x_state):
    """Weight and buoyancy potential [J] in calm water: -W depth(CG) + (B/V0) sum_wet w depth dV."""
    xs, wq, rs = _plugin_stations()
    full = math.pi * rs**2
    v0 = float(np.sum(full * wq))
    xc0 = float(np.sum(full * wq * xs)) / v0
    alpha = v0 * (VP.r_B[0] - xc0) / float(np.sum(full * wq * (xs - xc0) ** 2))
    bw = wq * (1 + alpha * (xs - xc0))
    rot = ref.rotation(*x_state[3:6])
    depth = x_state[2] + xs * rot[2, 0]  # station centres below the still surface
    up_b = rot.T @ np.array([0.0, 0.0, -1.0])
    s = math.hypot(up_b[1], up_b[2])
    wet, off = ref.wet_slices(rs, depth, s)
    u_b = VP.B / v0 * float(np.sum(bw * wet * (depth - s * off)))
    u_w = -VP.W * float(x_state[2] + (rot @ VP.r_G)[2])
    return u_b + u_w


def _energy_drift(dt):
    p = Mujoco6DOF(scene=False, timestep=dt, overrides={"terms": "hydrostatics"})
    x0 = np.r_[0.0, 0.0, 0.3, 0.02, 0.06, np.zeros(7)]  # under its float, pitched, rolled
    p.reset(InitialState(position_ned=tuple(x0[:3]), euler=tuple(x0[3:6]), nu=tuple(x0[6:])))
    m, d = p.model, p.data
    full_m = np.zeros((m.nv, m.nv))

    def energy():
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, full_m)
        return 0.5 * d.qvel @ full_m @ d.qvel + _hydrostatic_potential(_state(p))

    e0, worst, swing = energy(), 0.0, 0.0
    for _ in range(round(6.0 / 0.5)):
        p.advance(0.5, Command(0.0, 0.0, 0.0))
        e = energy()
        worst = max(worst, abs(e - e0))
        swing = max(swing, abs(_hydrostatic_potential(_state(p)) - _hydrostatic_potential(x0)))
    return worst, swing


def test_a_floating_vehicle_without_damping_conserves_its_energy_to_the_integrators_order():
    """Rigid-body kinetic plus hydrostatic potential energy, with every hydrodynamic term off.

    Released 30 cm deep, pitched and rolled, the buoyant vehicle rises through the surface and
    heaves, pitches and rolls about its float (its potential energy swings by joules). The energy
    error vanishes with the step: a section's wet area has a square-root edge where its rim crosses
    the waterline, so the force's second derivative is unbounded there and RK4 runs at about second
    order (5.4x, 6.3x, 4.6x per halving of 10 ms): a conservative force, whose work around a cycle is
    zero. (The added mass is left out: at the surface it is f M_A, a mass matrix that changes with
    the pose, whose rate the model does not carry.)
    """
    errs = {}
    for dt in (0.01, 0.00125):
        errs[dt], swing = _energy_drift(dt)
    assert swing > 1.0  # the potential energy exchanged [J]
    assert errs[0.01] < 1e-5 * swing
    assert errs[0.01] / errs[0.00125] > 30.0  # order > 1.6 over three halvings
