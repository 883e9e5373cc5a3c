"""The paper's claims (Section 4), checked with numbers on the reduced plant.

Runs: Case 1 (``atsmc_ndo``, the paper's parameters), Case 2 (``smc``; ``atsmc_ndo`` with
K_Omega1 = 0), z(0) = 4 m, z_d = 5 + 1.5 sin(pi t/10), D_out in 20 <= t < 40 s, unlimited fins,
100 s (see :mod:`studies.paper`). The figures measured when the tests were written are given
beside each bound.
"""

import numpy as np
import pytest

from auv_env.loop.diagnostics import controller_signal
from studies import paper


@pytest.fixture(scope="module")
def runs():
    out = {c.key: c.run() for c in paper.CASES}
    assert all(r.status == "ok" for r in out.values())
    return out


@pytest.fixture(scope="module")
def calm():
    """Case 1 without D_out."""
    return paper.CASES[0].run(disturbance=False)


def test_smc_chatters_more_than_ten_times_as_much(runs):
    # measured: smc 94.0 rad/s, atsmc_ndo 2.55 rad/s, ratio 36.9
    ratio = runs["smc"].metrics["chattering_index"] / runs["atsmc_ndo"].metrics["chattering_index"]
    assert ratio > 10.0


def test_without_the_integral_part_a_tracking_error_remains(runs):
    # measured RMS of z - z_d over t >= 60 s: K_Omega1 = 0.5: 1.457e-3 m; K_Omega1 = 0: 2.414e-3 m
    with_omega = runs["atsmc_ndo"].metrics["rms_depth_error_late"]
    without = runs["atsmc_ndo_no_omega"].metrics["rms_depth_error_late"]
    assert without > 1.5 * with_omega
    assert with_omega < 2e-3


def test_atsmc_ndo_tracks_through_the_disturbance(runs):
    # measured: RMS depth error 0.0138 m over 20 <= t < 40 s, while D_out reaches 16 N m
    assert runs["atsmc_ndo"].metrics["rms_depth_error_disturbance"] < 0.02


def test_ndo_estimate_converges_to_d_out(runs):
    c = runs["atsmc_ndo"].columns
    t, est, d = c["t"], controller_signal(c, "D_out_hat"), c["d_out"]
    # eq. (7): D2_hat' = h3 (D2 - D2_hat), so the estimate is D_out through a first-order lag of
    # time constant 1/h3 = 1 s. Measured: within 0.015 N m of that lag for 15 <= t < 50 s.
    lag = np.zeros_like(d)
    ts = t[1] - t[0]
    for k in range(1, len(t)):
        lag[k] = lag[k - 1] + ts * (d[k - 1] - lag[k - 1])
    w = (t >= 15) & (t < 50)
    assert np.max(np.abs(est[w] - lag[w])) < 0.05
    # inside the window, past the jump at t = 20 s: RMS error 2.71 N m against an RMS D_out of 8.88 N m
    w = (t >= 25) & (t < 40)
    assert np.sqrt(np.mean((est[w] - d[w]) ** 2)) < 0.35 * np.sqrt(np.mean(d[w] ** 2))
    # after D_out stops, the estimate returns to zero: measured max |D_out_hat| = 0.009 N m for t >= 50 s
    assert np.max(np.abs(est[t >= 50])) < 0.05


def test_sliding_variables_converge_towards_zero_without_disturbance(calm):
    c = calm.columns
    t = c["t"]
    first, late = t < 1.0, t >= 60.0
    # measured max |.| on t < 1 s / t >= 60 s: S1 1.09 / 2.5e-3, S2 1.12 / 2.0e-3,
    # S3 4.25 / 3.7e-5, sigma 4.33 / 3.1e-2
    bounds = {"S1": 5e-3, "S2": 5e-3, "S3": 1e-4, "sigma": 0.05}
    for name, bound in bounds.items():
        x = np.abs(controller_signal(c, name))
        assert np.max(x[first]) > 1.0
        assert np.max(x[late]) < bound, name
    # sigma keeps decreasing (its slow mode is set by eps2 = 0.01): max 0.038 on [40, 60), 0.026 on [80, 100)
    sigma = np.abs(controller_signal(c, "sigma"))
    assert np.max(sigma[t >= 80]) < 0.8 * np.max(sigma[(t >= 40) & (t < 60)])


def test_the_published_table_is_what_the_code_gives(runs):
    """docs/paper/metrics.md (embedded in docs/paper_results.md) is up to date."""
    import pathlib

    docs = pathlib.Path(__file__).resolve().parents[1] / "docs"
    table = paper.metrics_table({**runs, paper.PID_CASE.key: paper.PID_CASE.run()})
    assert (docs / "paper" / "metrics.md").read_text() == table
    assert table.strip() in (docs / "paper_results.md").read_text()
