"""The closed-loop runner, its metrics, and the reference and disturbance pieces it composes."""

import math

import numpy as np
import pytest

from auv_env.core.contracts import Command, InitialState
from auv_env.loop.runner import BASE_COLUMNS, run_closed_loop
from auv_env.plants.base import Plant, PlantDivergedError
from auv_env.plants.reduced3 import Reduced3
from auv_env.sim.disturbances import (
    ConstantCurrent,
    ConstantMoment,
    GaussMarkovCurrent,
    Harmonic,
    MeasurementNoise,
    PitchMoment,
    paper_disturbance,
)
from auv_env.sim.references import Constant, Ramp, Sine, Step, Waypoints, paper_depth_reference
from auv_env.task import metrics
from controllers import make_controller
from controllers.base import Controller, ControllerSettings

PAPER_START = InitialState(position_ned=(0.0, 0.0, 4.0), nu=(1.54, 0.0, 0.0, 0.0, 0.0, 0.0))


# ------------------------------------------------------------------------------------------------
# references


@pytest.mark.parametrize(
    "sig",
    [
        paper_depth_reference(),
        Sine(2.0, 0.5, 7.0, 0.3),
        Ramp(1.0, 0.2, 1.0, 5.0),
        Waypoints((0.0, 4.0, 9.0), (5.0, 8.0, 6.0), shape="smooth"),
        Waypoints((0.0, 4.0), (5.0, 8.0)),
    ],
)
def test_reference_derivatives_match_finite_differences(sig):
    h = 1e-4
    for t in (0.7, 2.3, 3.1, 6.4):  # away from the kinks of ramp and linear waypoints
        r = sig.at(t)
        assert r.d1 == pytest.approx((sig.at(t + h).value - sig.at(t - h).value) / (2 * h), abs=1e-6)
        assert r.d2 == pytest.approx((sig.at(t + h).d1 - sig.at(t - h).d1) / (2 * h), abs=1e-5)
        assert r.d3 == pytest.approx((sig.at(t + h).d2 - sig.at(t - h).d2) / (2 * h), abs=1e-4)


def test_paper_reference_and_simple_signals():
    z = paper_depth_reference()
    assert z(0.0) == 5.0 and z(5.0) == pytest.approx(6.5) and z(15.0) == pytest.approx(3.5)
    assert z.at(0.0).d1 == pytest.approx(1.5 * math.pi / 10)
    assert Step(1.0, 2.0, 3.0)(2.99) == 1.0 and Step(1.0, 2.0, 3.0)(3.0) == 2.0
    assert Ramp(0.0, 0.5, 2.0, 4.0)(10.0) == 1.0
    assert Constant(3.0).at(1.0).d1 == 0.0
    smooth = Waypoints((0.0, 10.0), (0.0, 1.0), shape="smooth")
    assert smooth.at(0.0).d1 == 0.0 and smooth(5.0) == pytest.approx(0.5) and smooth.at(10.0).d2 == 0.0
    with pytest.raises(ValueError, match="increase"):
        Waypoints((0.0, 0.0), (1.0, 2.0))


# ------------------------------------------------------------------------------------------------
# disturbances


def test_paper_disturbance_values_and_window():
    d = paper_disturbance()
    assert d.at(19.999).d_out == 0.0 and d.at(40.0).d_out == 0.0
    for t in (20.0, 27.3, 39.9):
        expect = (
            20 * math.sin(math.pi * t / 10)
            + 10 * math.sin(math.pi * t / 15)
            + 6 * math.cos(math.pi * t / 20 + math.pi / 2)
        )
        assert d.at(t).d_out == pytest.approx(expect, abs=1e-12)
    assert d.at(20.0).d_out == pytest.approx(-5 * math.sqrt(3), abs=1e-12)  # the jump at the window start
    half = PitchMoment(scale=0.5, t_start=0.0, t_end=100.0)
    assert half.at(27.3).d_out == pytest.approx(0.5 * d.at(27.3).d_out)
    assert PitchMoment(terms=(Harmonic(2.0, 4.0, 0.0, "cos"),), t_start=0.0).at(1.0).d_out == pytest.approx(
        0.0, abs=1e-12
    )


def test_disturbances_compose_by_addition():
    both = (
        ConstantMoment(2.0, 0.0, 10.0) + ConstantCurrent((0.1, -0.2, 0.0)) + ConstantCurrent((0.05, 0.0, 0.0))
    )
    d = both.at(1.0)
    assert d.d_out == 2.0 and d.current_ned == pytest.approx((0.15, -0.2, 0.0))
    assert both.at(10.0).d_out == 0.0


def test_gauss_markov_current_is_seeded_and_has_its_statistics():
    a, b = (
        GaussMarkovCurrent(sigma=(0.1, 0.1, 0.0), tau=5.0, seed=3),
        GaussMarkovCurrent(sigma=(0.1, 0.1, 0.0), tau=5.0, seed=3),
    )
    ts = np.arange(0.0, 5000.0, 0.5)
    xa = np.array([a.at(t).current_ned for t in ts])
    xb = np.array([b.at(t).current_ned for t in ts])
    assert np.array_equal(xa, xb)
    assert np.std(xa[:, 0]) == pytest.approx(0.1, rel=0.1)
    assert np.all(xa[:, 2] == 0.0)
    # lag-tau autocorrelation of a first-order Gauss-Markov process is exp(-1)
    lag = int(5.0 / 0.5)
    x = xa[:, 0] - xa[:, 0].mean()
    assert np.dot(x[:-lag], x[lag:]) / np.dot(x, x) == pytest.approx(math.exp(-1), abs=0.06)
    a.reset()
    assert np.array_equal(np.array([a.at(t).current_ned for t in ts[:10]]), xa[:10])
    with pytest.raises(ValueError, match="backwards"):
        a.at(0.0)


# ------------------------------------------------------------------------------------------------
# metrics


def test_metrics_on_synthetic_columns():
    t = np.arange(0.0, 100.0, 0.01)
    e = np.where(t < 10, 1.0, 0.02 * np.sin(t))
    ds = np.where(np.arange(len(t)) % 2 == 0, 0.1, -0.1)  # flips 0.2 rad every 10 ms
    cols = {
        "t": t,
        "z": 5.0 + e,
        "z_ref": np.full_like(t, 5.0),
        "delta_s": ds,
        "delta_s_cmd": ds.copy(),
        "d_out": np.zeros_like(t),
        "ctrl.D_out_hat": np.full_like(t, 0.5),
    }
    m = metrics.compute_metrics(cols, fin_limit=0.1)
    assert m["rms_depth_error"] == pytest.approx(0.02 / math.sqrt(2), rel=0.01)
    assert m["max_depth_error"] == pytest.approx(0.02, rel=1e-3)
    assert m["settling_time"] == pytest.approx(10.0)
    assert m["chattering_index"] == pytest.approx(0.2 * (len(t) - 1) / t[-1])
    assert m["saturation_fraction"] == 1.0
    assert m["control_effort"] == pytest.approx(0.01 * 100.0, rel=1e-3)
    assert m["iae"] == pytest.approx(10.0 + 0.02 * 90 * 2 / math.pi, rel=0.01)
    assert m["disturbance_estimate_rms_error"] == pytest.approx(0.5)
    short = {k: v[t < 5] for k, v in cols.items()}
    ms = metrics.compute_metrics(short)
    assert math.isnan(ms["rms_depth_error"]) and math.isnan(ms["rms_depth_error_late"])
    assert math.isnan(ms["settling_time"])  # never inside the band
    del cols["ctrl.D_out_hat"]
    assert math.isnan(metrics.compute_metrics(cols)["disturbance_estimate_rms_error"])


# ------------------------------------------------------------------------------------------------
# runner


def test_columns_are_exactly_the_documented_ones():
    ctrl = make_controller("atsmc_ndo")
    r = run_closed_loop(
        Reduced3(),
        ctrl,
        duration=1.0,
        control_period=0.01,
        depth_ref=paper_depth_reference(),
        initial=PAPER_START,
    )
    sig = {f"ctrl.{s}" for s in ctrl.signals()}
    hydro = {f"hydro.{p}.{a}" for p in ("damping", "restoring", "fins") for a in "XYZKMN"}
    assert set(r.columns) == set(BASE_COLUMNS) | sig | hydro
    assert {"ctrl.S1", "ctrl.sigma", "ctrl.D_out_hat", "ctrl.delta_s_unsat"} <= sig
    assert all(len(v) == 100 for v in r.columns.values())
    assert r.status == "ok" and r.error is None and r.failed_at is None
    np.testing.assert_allclose(r.t, np.arange(100) * 0.01, atol=1e-12)
    assert r.real_time_factor > 0 and r.wall_time_s > 0
    # applied equals commanded on the unlimited plant; the reference is logged as given
    assert np.array_equal(r.columns["delta_s"], r.columns["delta_s_cmd"])
    assert r.columns["z_ref"][50] == paper_depth_reference()(0.5)
    assert r.columns["u_ref"][0] == 1.54  # speed_ref None: hold the initial surge speed


def test_control_period_must_be_a_whole_multiple_of_the_plant_step():
    with pytest.raises(ValueError, match=r"0\.0125.*0\.005"):
        run_closed_loop(
            Reduced3(timestep=0.005),
            make_controller("pid_depth", sample_time=0.0125),
            duration=1.0,
            control_period=0.0125,
            depth_ref=Constant(5.0),
        )
    with pytest.raises(ValueError, match="sample time"):
        run_closed_loop(
            Reduced3(),
            make_controller("pid_depth"),
            duration=1.0,
            control_period=0.02,
            depth_ref=Constant(5.0),
        )


def test_runs_are_deterministic_with_noise_and_random_current():
    def once(seed):
        return run_closed_loop(
            Reduced3(),
            make_controller("atsmc_ndo"),
            duration=5.0,
            depth_ref=paper_depth_reference(),
            disturbance=paper_disturbance() + GaussMarkovCurrent(),
            noise=MeasurementNoise(depth=0.01, q=0.001),
            seed=seed,
            initial=PAPER_START,
        )

    a, b, c = once(1), once(1), once(2)
    assert all(np.array_equal(a.columns[k], b.columns[k]) for k in a.columns)
    assert not np.array_equal(a.columns["delta_s"], c.columns["delta_s"])
    assert not np.array_equal(a.columns["current_n"], c.columns["current_n"])


class _Explodes(Plant):
    """A plant that diverges at t = 0.5 s (for the failure path)."""

    kind = "explodes"

    def __init__(self):
        self.inner = Reduced3()

    @property
    def timestep(self):
        return self.inner.timestep

    def reset(self, initial=InitialState()):
        return self.inner.reset(initial)

    def advance(self, duration, command, disturbance=None):
        if self.inner.state.t >= 0.5 - 1e-9:
            raise PlantDivergedError("boom", self.inner.state.t, self.inner.state.vector())
        return self.inner.advance(duration, command)

    @property
    def state(self):
        return self.inner.state

    @property
    def applied_command(self):
        return self.inner.applied_command


def test_a_diverging_plant_ends_the_run_keeping_the_completed_samples():
    r = run_closed_loop(_Explodes(), make_controller("pid_depth"), duration=2.0, depth_ref=Constant(5.0))
    assert r.status == "failed" and "boom" in r.error and r.failed_at == pytest.approx(0.5)
    assert len(r.t) == 50 and r.t[-1] == pytest.approx(0.49)
    assert all(len(v) == 50 and np.all(np.isfinite(v)) for v in r.columns.values())
    assert np.isfinite(r.metrics["iae"])


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_a_non_finite_command_ends_the_run(bad):
    class Bad(Controller):
        name = "bad"

        def reset(self):
            self.k = 0

        def step(self, meas, ref):
            self.k += 1
            return Command(delta_s=bad if self.k > 30 else 0.0)

    r = run_closed_loop(Reduced3(), Bad(ControllerSettings()), duration=1.0, depth_ref=Constant(5.0))
    assert r.status == "failed" and "non-finite" in r.error and r.failed_at == pytest.approx(0.30)
    assert len(r.t) == 30


def test_noise_reaches_the_controller_not_the_log():
    r = run_closed_loop(
        Reduced3(),
        make_controller("pid_depth"),
        duration=2.0,
        depth_ref=Constant(5.0),
        noise=MeasurementNoise(depth=0.05),
        initial=InitialState(position_ned=(0, 0, 5.0)),
    )
    clean = run_closed_loop(
        Reduced3(),
        make_controller("pid_depth"),
        duration=2.0,
        depth_ref=Constant(5.0),
        initial=InitialState(position_ned=(0, 0, 5.0)),
    )
    assert r.columns["z"][0] == 5.0  # the log holds the true state
    e_noisy = r.columns["ctrl.e_z"] - (r.columns["z"] - r.columns["z_ref"])
    assert np.std(e_noisy) == pytest.approx(0.05, rel=0.25)
    assert np.all(clean.columns["ctrl.e_z"] == clean.columns["z"] - clean.columns["z_ref"])
