"""atsmc_ndo_sat: within its limit, no wind-up while saturated, better than the paper's version on 6-DOF."""

import numpy as np
import pytest

from auv_env.core import paths
from auv_env.core.contracts import InitialState
from auv_env.loop.runner import run_closed_loop
from auv_env.plants.mujoco6dof import Mujoco6DOF
from auv_env.plants.reduced3 import Reduced3
from auv_env.scenario import build, load_scenario, single_run
from auv_env.sim.references import Constant, paper_depth_reference
from controllers import SettingsError, make_controller
from controllers.atsmc_ndo_sat import SIGNALS

START = InitialState(position_ned=(0.0, 0.0, 4.0), nu=(1.54, 0.0, 0.0, 0.0, 0.0, 0.0))


def test_settings():
    c = make_controller("atsmc_ndo_sat")
    s = c.settings
    assert s.delta_max == 0.2374 and s.theta_max == 0.5 and s.anti_windup == "conditional"
    with pytest.raises(SettingsError, match=r"theta_max = 2.0 is out of range"):
        make_controller("atsmc_ndo_sat", theta_max=2.0)
    with pytest.raises(SettingsError, match=r"anti_windup = 'freeze' is out of range"):
        make_controller("atsmc_ndo_sat", anti_windup="freeze")
    with pytest.raises(SettingsError, match="unknown setting 'alpha_derivatives'"):
        make_controller("atsmc_ndo_sat", alpha_derivatives="filter")


def test_never_commands_beyond_its_limit():
    # 6-DOF plant with unlimited fins, the paper's start (1 m above a moving reference), a 0.1 rad limit
    r = run_closed_loop(
        Mujoco6DOF(fin_limit=None, scene=False),
        make_controller("atsmc_ndo_sat", delta_max=0.1),
        duration=10.0,
        depth_ref=paper_depth_reference(),
        initial=START,
    )
    assert r.status == "ok"
    assert set(SIGNALS) == {k[len("ctrl.") :] for k in r.columns if k.startswith("ctrl.")}
    cmd, unsat = r.columns["delta_s_cmd"], r.columns["ctrl.delta_s_unsat"]
    assert np.max(np.abs(cmd)) == pytest.approx(0.1, abs=0) and np.max(np.abs(r.columns["delta_s"])) <= 0.1
    assert np.max(np.abs(unsat)) > 0.1  # it did want more (measured 0.53 rad)
    assert np.array_equal(r.columns["ctrl.saturated"] > 0, np.abs(unsat) > 0.1)
    # alpha_1 and alpha_2 stay within their bounds
    assert np.max(np.abs(r.columns["ctrl.alpha_1"])) < 0.5 and np.max(np.abs(r.columns["ctrl.alpha_2"])) < 0.3


def _saturated_run(anti_windup):
    # a 10 m step with a 0.02 rad fin: saturated at every sample of the 30 s
    return run_closed_loop(
        Reduced3(fin_limit=None),
        make_controller("atsmc_ndo_sat", delta_max=0.02, anti_windup=anti_windup),
        duration=30.0,
        depth_ref=Constant(15.0),
        initial=InitialState(position_ned=(0, 0, 5.0)),
    )


def test_integrators_do_not_wind_up_while_saturated():
    held, free = _saturated_run("conditional"), _saturated_run("none")
    for r in (held, free):
        assert r.status == "ok" and np.all(r.columns["ctrl.saturated"] == 1.0)
    c, f = held.columns, free.columns
    # with the anti-windup every integrator stays at 0 (each increment would deepen the saturation)
    for k in ("Omega_1", "D1_hat", "Psi_hat", "W_sigma"):
        assert np.max(np.abs(c[f"ctrl.{k}"])) == 0.0, k
    assert np.max(np.abs(c["ctrl.sigma"] - c["ctrl.S3"])) == 0.0  # the integral in sigma
    # without it they run away: measured Omega_1 268 m s, D1_hat 40 m/s, Psi_hat 1.1, W_sigma 7.0,
    # sigma integral 7.1
    assert np.max(np.abs(f["ctrl.Omega_1"])) > 200 and np.max(np.abs(f["ctrl.D1_hat"])) > 30
    assert np.max(np.abs(f["ctrl.Psi_hat"])) > 1.0 and np.max(np.abs(f["ctrl.W_sigma"])) > 5.0
    assert np.max(np.abs(f["ctrl.sigma"] - f["ctrl.S3"])) > 5.0
    # the plant sees the same fin in both (saturated throughout), so the same depth
    np.testing.assert_array_equal(c["z"], f["z"])


def test_no_increment_deepens_a_saturation():
    # the paper's case on the 6-DOF plant with real fins: at every saturated sample, no held integrator
    # moved in the direction that pushes delta_unsat further beyond the limit
    r = _six_dof("atsmc_ndo_sat", 20.0)
    c = r.columns
    sat = c["ctrl.depth.saturated"][:-1] > 0
    s = np.sign(c["ctrl.depth.delta_s_unsat"][:-1])
    assert sat.mean() > 0.1  # measured 0.20
    d_psi = np.diff(c["ctrl.depth.Psi_hat"])
    d_omega = np.diff(c["ctrl.depth.Omega_1"])
    d_sig = np.diff(c["ctrl.depth.sigma"] - c["ctrl.depth.S3"])
    assert np.all(s[sat] * d_psi[sat] <= 0)  # d delta / d Psi_hat > 0
    assert np.all(s[sat] * d_omega[sat] >= 0)  # d delta / d Omega_1 < 0
    assert np.max(np.abs(d_sig[sat])) < 1e-12


def _six_dof(depth, duration):
    sc = load_scenario(
        paths.scenarios_dir() / "study_case3_speed_loop.toml",
        [f"controller.depth.name={depth}", f"duration={duration}"],
    )
    return build.run(single_run(sc).settings)


def test_beats_the_paper_on_the_6dof_plant_with_real_fins():
    # study case 3 (6-DOF, +-13.6 deg fins, speed loop, the paper's reference and D_out), first 20 s:
    # RMS depth error over 10 <= t < 20 s: atsmc_ndo 11.2 m (fin saturated 99.95 % of the time),
    # atsmc_ndo_sat 0.67 m (20 %)
    paper, sat = _six_dof("atsmc_ndo", 20.0), _six_dof("atsmc_ndo_sat", 20.0)
    assert paper.status == sat.status == "ok"
    assert paper.metrics["rms_depth_error"] > 10.0 and paper.metrics["saturation_fraction"] > 0.99
    assert sat.metrics["rms_depth_error"] < 0.8 and sat.metrics["saturation_fraction"] < 0.3
    assert sat.metrics["max_depth_error"] < 1.2
