"""The headline numbers of the study (``docs/assumptions.md``, ``docs/results/index.md``), checked.

Each number is recomputed here the way ``python -m studies.study`` computes it, and held to a
tolerance argued from the physics or the numerics, not from the last measurement:

* run outcomes (the paper's controller diverges on case 1 at t = 20.6 s; 25.2 m RMS on case 3;
  ``atsmc_ndo_sat`` 0.735 m RMS; the 22 N m pitch residual): the runs are deterministic and RK4 at
  5 ms follows the reference ODE to < 1e-8 m over 30 s (``docs/benchmarks.md``, ``timestep_study.py``), so
  the integrator moves no printed digit: each number is held to half a unit of its last printed
  digit, and its physical claim (diverges after D_out sets in, before the pitch can swing once; lost;
  controlled; beyond the fin's authority) is checked on its own;
* the fin authority 3.46 N m = |M_uu_ds| U_c^2 delta_max is exact from the model file's coefficients;
* the level trim (64 % of the fin) is checked against the independent reference ODE: its
  accelerations vanish there;
* the open-loop eigenvalues: the plant's linearization equals one of the reference ODE to 1e-6.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest
from reference import prestero_ode as ref
from shipped_runs import shipped_run

from auv_env.core import paths
from auv_env.core.vehicle import load_vehicle_params
from auv_env.runs import outputs
from auv_env.scenario import build, expand, load_scenario, single_run
from studies import study_runs, trim


def _half_unit(printed: str) -> float:
    """Half a unit of the last printed digit of a number as the docs print it ("20.6" -> 0.05)."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return 0.5 * 10.0**-decimals


def assert_printed(value: float, printed: str) -> None:
    """``value`` rounds to ``printed`` (the docs' number)."""
    assert abs(value - float(printed)) <= _half_unit(printed) * (1 + 1e-12), (value, printed)


@pytest.fixture(scope="module")
def vp():
    return load_vehicle_params()


@pytest.fixture(scope="module")
def cond():
    return trim.paper_conditions()


@pytest.fixture(scope="module")
def probe():
    return trim.Probe()


@pytest.fixture(scope="module")
def level(probe, cond):
    return trim.vertical_trim(probe, 0.0, cond["U_c"])


# ------------------------------------------------------------------------------------------
# the physical limit, from the model


def test_fin_authority_is_the_coefficients_product(vp, cond):
    u, fin = cond["U_c"], vp.fin_limit
    a = trim.fin_authority(u, fin)
    assert a["fin_moment_authority"] == pytest.approx(abs(vp.coef["M_uuds"]) * u**2 * fin, rel=1e-15)
    assert_printed(a["fin_moment_authority"], "3.46")
    # the Munk moment M_uw U_c w matches the fin's whole authority at w = 0.094 m/s (docs/results/index.md)
    assert a["w_munk_equals_fin"] * a["munk_per_w"] == pytest.approx(a["fin_moment_authority"], rel=1e-15)
    assert_printed(a["w_munk_equals_fin"], "0.094")
    # the paper's D_out peaks at 16.4 N m = 4.75 x the fin authority
    d = trim.paper_d_out_peak()
    assert_printed(d, "16.4")
    assert_printed(d / a["fin_moment_authority"], "4.75")


def test_level_trim_is_an_equilibrium_of_the_reference_ode(vp, cond, level):
    assert level["converged"] and level["residual"] < 1e-10
    # independent check: the reference ODE's accelerations vanish at the plant's trim. The plant
    # and the reference agree to rounding (tests/test_nu_dot.py), and the trim was solved to 1e-12,
    # so what is left is the probe's 1 us step (nu_dot changes by < 1e-6 of itself over it).
    params = ref.params_from_vehicle(vp)
    x = np.zeros(12)
    x[2], x[4], x[6], x[8] = 50.0, level["theta"], cond["U_c"], level["w"]
    nd = ref.nu_dot(x, params, dict(delta_s=level["delta_s"], thrust=level["thrust"]))
    assert np.max(np.abs(nd[[0, 2, 4]])) < 1e-9, nd
    # the trim holds the 7 N of net buoyancy with the fin: 64 % of the limit, nose down (negative)
    assert vp.W - vp.B == pytest.approx(-7.0, abs=0.05)
    assert level["delta_s"] < 0
    assert_printed(abs(level["delta_s"]) / vp.fin_limit * 100, "64")


def _reference_linearization(vp, u: float, tr: dict, h: float = 1e-5) -> np.ndarray:
    """A of (w, q, theta, z) about a trim, by central differences of the reference ODE."""
    params = ref.params_from_vehicle(vp)
    controls = dict(delta_s=tr["delta_s"], thrust=tr["thrust"])

    def f(dx: np.ndarray) -> np.ndarray:
        w, q, th, _ = dx
        x = np.zeros(12)
        x[2], x[4], x[6], x[8], x[10] = 50.0, tr["theta"] + th, u, tr["w"] + w, q
        d = ref.rhs(0.0, x, params, controls)
        return np.array([d[8], d[10], d[4], d[2]])

    a = np.zeros((4, 4))
    for i in range(4):
        e = np.zeros(4)
        e[i] = h
        a[:, i] = (f(e) - f(-e)) / (2 * h)
    return a


def test_open_loop_eigenvalues_match_the_reference_linearization(vp, cond, probe, level):
    a, b = trim.linearize(probe, level, cond["U_c"])
    a_ref = _reference_linearization(vp, cond["U_c"], level)
    ev = np.sort_complex(np.linalg.eigvals(a))
    ev_ref = np.sort_complex(np.linalg.eigvals(a_ref))
    # The probe reports the accelerations one Euler step dt = 1 us after the state it is given,
    # f(x + dt F(x)), so its Jacobian is J + dt J^2 plus dt times the couplings through the states
    # the 4-state model holds (u, the kinematics): each eigenvalue moves by dt lambda^2 (6e-6 for
    # the fast mode) and by less than dt |J|^2 ~ 1e-6 more. The two linearizations agree to that:
    # to 1e-6 once the known shift dt lambda^2 is taken off, to 2 dt max |lambda|^2 without.
    dt = trim.Probe.STEP
    np.testing.assert_allclose(ev, ev_ref + dt * ev_ref**2, rtol=0, atol=1e-6)
    np.testing.assert_allclose(ev, ev_ref, rtol=0, atol=2 * dt * np.max(np.abs(ev_ref)) ** 2)
    # depth does not act on the dynamics in unbounded water: one eigenvalue is exactly the integrator
    assert np.min(np.abs(ev)) < 1e-9
    # the docs' values: a fast stable heave-pitch mode and an unstable oscillation (period 17 s)
    real = sorted(ev.real)
    assert_printed(real[0], "-2.379")
    assert_printed(max(real), "0.396")
    assert_printed(max(ev.imag), "0.368")
    # the stern plane's sign: positive delta_s pitches nose down (q' < 0) and lifts (w' < 0)
    assert b[1] < 0 and b[0] < 0


# ------------------------------------------------------------------------------------------
# run outcomes


def _pitch_period(vp) -> float:
    """The hydrostatic pitch oscillation's period 2 pi sqrt((I_yy - M_qdot) / (z_G W)) [s]."""
    i_eff = float(vp.inertia_origin[1] - vp.coef["M_qdot"])
    return 2 * math.pi * math.sqrt(i_eff / (float(vp.r_G[2]) * vp.W))


def _settings(scenario: str, overrides=()) -> dict:
    return single_run(load_scenario(paths.scenarios_dir() / scenario, list(overrides))).settings


def test_case1_diverges_once_d_out_sets_in(vp):
    s = _settings("study_case1_unlimited.toml", ["duration=30"])
    r = build.run(s)
    assert r.status == "failed"
    # the paper's controller with unlimited fins holds the 6-DOF vehicle until D_out sets in at
    # t = 20 s, then diverges before the pitch can swing once (hydrostatic period 7.5 s)
    t_on = float(s["disturbance"]["d_out"]["t_start"])
    assert t_on < r.failed_at < t_on + _pitch_period(vp)
    assert_printed(r.failed_at, "20.6")
    # the command runs away (8.6e3 rad) and the surge speed collapses below zero
    assert_printed(np.max(np.abs(r.columns["ctrl.depth.delta_s_unsat"])) / 1e3, "8.6")
    assert np.min(r.columns["u"]) < 0


@pytest.fixture(scope="module")
def case3():
    """Case 3 of the study is the shipped ``paper_case1_6dof_limited`` (one run for both tests)."""
    a = _settings("paper_case1_6dof_limited.toml")
    b = _settings("study_case3_speed_loop.toml")
    assert {k: v for k, v in a.items() if k not in ("name", "description")} == {
        k: v for k, v in b.items() if k not in ("name", "description")
    }
    folder = shipped_run("paper_case1_6dof_limited")
    return outputs.read_summary(folder), outputs.read_timeseries(folder)


def test_case3_is_lost_with_the_printed_error_and_pitch_residual(vp, case3):
    summary, cols = case3
    f = study_runs.facts_of(summary, cols, vp.fin_limit)
    assert f["verdict"] == "lost" and f["max_depth_error"] > study_runs.LOST_DEPTH_ERROR
    assert_printed(f["rms_depth_error"], "25.2")
    # eq. (2)'s pitch dynamics miss 22 N m (mostly the Munk moment): 6x the fin's whole authority
    residual = float(np.max(np.abs(cols["diag.pitch_residual_moment"])))
    assert_printed(residual, "22")
    authority = trim.fin_authority(trim.paper_conditions()["U_c"], vp.fin_limit)["fin_moment_authority"]
    assert residual > 6 * authority


def test_saturation_aware_variant_is_controlled_on_case3(vp):
    spec = next(
        s
        for s in expand(load_scenario(paths.scenarios_dir() / study_runs.CONTROLLERS_SCENARIO))
        if (s.swept["controller.depth.name"], s.swept["controller.speed.name"])
        == ("atsmc_ndo_sat", "speed_pi")
    )
    r = build.run(spec.settings)
    assert r.status == "ok"
    f = study_runs.facts_of({"status": r.status, "metrics": r.metrics}, r.columns, vp.fin_limit)
    assert f["verdict"] == "controlled"
    assert_printed(r.metrics["rms_depth_error"], "0.735")
    assert_printed(r.metrics["rms_depth_error_late"], "0.29")


def test_the_published_physical_limits_are_what_the_code_gives():
    """docs/assumptions/results.md's "The physical limit" section is up to date (no runs needed)."""
    from studies import markdown

    page = (pathlib.Path(__file__).resolve().parents[1] / "docs" / "assumptions" / "results.md").read_text()
    for line in markdown.limits_lines(trim.physical_limits()):
        assert line in page, line
