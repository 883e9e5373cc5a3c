"""Report figures keep each signal at its physical range and name what they leave off scale."""

import math

import numpy as np
import pytest
from shipped_runs import shipped_run

from auv_env.analysis import report
from auv_env.runs import outputs
from auv_env.views import plotting


@pytest.fixture(scope="module")
def limited():
    folder = shipped_run("paper_case1_6dof_limited")
    s = outputs.read_summary(folder)
    cols = outputs.read_timeseries(folder)
    return cols, s["settings"], report.run_figure_set(cols, s["settings"], s["run_id"])


def _texts(ax):
    return [t.get_text() for t in ax.texts]


def _by_label(fig):
    return {
        ax.get_ylabel(): ax for ax in fig.axes if ax.get_ylabel() and not ax.get_ylabel().startswith("[deg")
    }


def test_fin_axes_stay_at_the_fin_limit_and_name_the_command_peak(limited):
    cols, settings, figs = limited
    lim = settings["actuators"]["fin_limit"]
    peak = float(np.max(np.abs(cols["delta_s_cmd"])))
    assert peak > 1e6  # the paper's controller asks for millions of rad
    for fig, label in ((figs["depth"], "stern plane [rad]"), (figs["actuators"], "delta_s [rad]")):
        ax = _by_label(fig)[label]
        lo, hi = ax.get_ylim()
        assert -2 * lim < lo < -lim and lim < hi < 2 * lim  # the limit band, within 2x
        note = " ".join(_texts(ax))
        assert (
            f"peak delta_s_cmd = {float(cols['delta_s_cmd'][np.argmax(np.abs(cols['delta_s_cmd']))]):.3g} rad"
            in note
        )
        assert "(off scale)" in note
        ys = sorted(line.get_ydata()[0] for line in ax.lines if line.get_linestyle() == "--")
        assert ys == pytest.approx([-lim, lim])  # the limits are drawn


def test_disturbance_axis_is_at_d_out_scale(limited):
    cols, _, figs = limited
    ax = figs["disturbance"].axes[0]
    lo, hi = ax.get_ylim()
    d = cols["d_out"]
    assert lo >= 1.5 * d.min() and hi <= 1.5 * d.max()  # -8.66 .. 16.4 N m, not the estimate's 3.5e7
    assert any("peak D_out_hat = 3.46e+07 N m" in t for t in _texts(ax))


def test_thrust_axis_shows_the_thrust_limits(limited):
    _, _, figs = limited
    ax = _by_label(figs["actuators"])["thrust [N]"]
    lo, hi = ax.get_ylim()
    assert -2.0 < lo < 0.0 and 10.0 < hi < 12.0  # thrust_min 0 N, thrust_max 10 N (remus100.xml)


def test_every_axis_is_within_a_few_times_its_signals_range(limited):
    cols, _, figs = limited
    for name, fig in figs.items():
        for ax in fig.axes:
            if not ax.lines:
                continue
            lo, hi = ax.get_ylim()
            lo, hi = min(lo, hi), max(lo, hi)
            assert math.isfinite(lo) and math.isfinite(hi)
            # no axis spans more than 200 units of its signal (the raw command spans 2.6e6 rad)
            assert hi - lo < 200.0, (name, ax.get_ylabel(), lo, hi)


def test_depth_points_down_with_the_surface_and_the_peak_named(limited):
    cols, _, figs = limited
    ax = _by_label(figs["depth"])["depth z [m] (down)"]
    top, bottom = ax.get_ylim()[1], ax.get_ylim()[0]
    assert bottom > top  # inverted: depth grows downwards
    assert top < 0.0 < bottom  # the surface (0 m) is shown
    # the paper's unbounded water (environment.surface = false, no floor): the whole path is shown,
    # up to where the vehicle flew 35.9 m above the (absent) surface, and nothing is off scale
    assert top <= cols["z"].min() == pytest.approx(-35.9, abs=0.05)
    assert not any("peak z" in t for t in _texts(ax))


def test_heading_is_unwrapped():
    psi = np.array([3.0, 3.1, -3.1, -3.0])
    assert np.max(np.abs(np.diff(plotting.unwrap(psi)))) < 0.3


def test_clip_axis_uses_quantiles_without_a_band():
    from auv_env.views.plotting import clip_axis, figure

    fig, ax = figure(1)
    t = np.arange(1000.0)
    y = np.sin(t / 50.0)
    y[500] = 1e6
    notes = clip_axis(ax[0, 0], t, {"y": y}, "m")
    lo, hi = ax[0, 0].get_ylim()
    assert -1.5 < lo < -0.9 and 0.9 < hi < 1.5
    assert notes == ["peak y = 1e+06 m at t = 500 s (off scale)"]
