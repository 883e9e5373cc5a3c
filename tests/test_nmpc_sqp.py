"""nmpc_depth's Gauss-Newton SQP against IPOPT on the same problem, and its thrust observer."""

import numpy as np
import pytest

from auv_env.core.contracts import Measurement, Reference
from controllers.registry import make_controller

N = 30
X0 = np.array([1.54, 0.05, 0.01, 5.3, 0.05])  # u, w, q, z, theta: off the reference, pitched
ZD = 5.0 + np.sin(0.25 * np.arange(N + 1) * 0.2 * 5)


def _both(**settings):
    sqp = make_controller("nmpc_depth", horizon=N, **settings)
    ipopt = make_controller("nmpc_depth", horizon=N, solver="ipopt", tol=1e-10, max_iter=500, **settings)
    sqp.reset()
    ipopt.reset()
    return sqp, ipopt


@pytest.mark.parametrize(
    ("d_out", "settings"),
    [
        (60.0, {}),  # 60 N m: the fin is at its limit over most of the horizon
        (20.0, {"fin_rate": 0.3}),  # the rate limit active over the first moves
        (20.0, {"fine_steps": 4, "move_block": 5}),  # move blocking
    ],
)
def test_the_sqp_converges_to_ipopts_optimum(d_out, settings):
    sqp, ipopt = _both(**settings)
    nb = sqp._nb
    w0 = np.concatenate([np.tile(X0, N + 1), np.zeros(nb), np.zeros(N)])
    dh = np.full(N + 1, d_out)
    thrust = sqp.settings.thrust
    res = sqp._sqp.solve(w0, X0, 0.0, ZD, dh, None, 60, 1e-9, (np.full(N, thrust),))
    assert res.solved
    p = np.concatenate([X0, [0.0], ZD, dh, [thrust]])
    sol = ipopt._solver(x0=w0, p=p, lbx=ipopt._lbx, ubx=ipopt._ubx, lbg=ipopt._lbg, ubg=ipopt._ubg)
    assert ipopt._solver.stats()["return_status"] == "Solve_Succeeded"
    wi = np.asarray(sol["x"]).ravel()
    nx = 5 * (N + 1)
    # the same cost, the NLP's objective at both
    cost = ipopt._solver.get_function("nlp_f")
    assert float(cost(res.w, p)) == pytest.approx(float(sol["f"]), rel=1e-7)
    # the same fin plan (IPOPT's interior point sits ~1e-8 inside the active bounds) and states
    assert res.converged
    np.testing.assert_allclose(res.w[nx : nx + nb], wi[nx : nx + nb], atol=1e-6)
    np.testing.assert_allclose(res.w[:nx], wi[:nx], atol=1e-5)
    # the fin limit holds exactly
    assert np.max(np.abs(res.w[nx : nx + nb])) <= sqp.settings.delta_max + 1e-9


def _meas(t, x):
    u, w, q, z, th = (float(v) for v in x)
    return Measurement(
        t=t, depth=z, depth_rate=0.0, phi=0.0, theta=th, psi=0.0, u=u, v=0.0, w=w, p=0.0, q=q, r=0.0
    )


def test_the_thrust_observer_finds_the_thrust_the_speed_loop_applies():
    # the "plant" is the controller's own model flown at 6.5 N while the prediction starts at X_prop
    ctl = make_controller("nmpc_depth", horizon=5, thrust_observer_gain=1.0)
    ctl.reset()
    x, t, applied = X0.copy(), 0.0, 6.5
    ref = Reference(depth=5.0)
    for _ in range(6):
        cmd = ctl.step(_meas(t, x), ref)
        x = np.asarray(ctl._step(x, [cmd.delta_s, applied], *([0.0, 0.0, 0.0],) * 3)[0]).ravel()
        t += ctl.sample_time
    ctl.step(_meas(t, x), ref)
    assert ctl.signals()["thrust_hat"] == pytest.approx(applied, abs=1e-5)
    # the command's thrust stays the setting's (the speed loop sets the thrust)
    assert cmd.thrust == ctl.settings.thrust


def test_the_batch_engine_flies_it_bit_identically_to_the_one_run_path():
    import pathlib

    from auv_env.runs import engine
    from auv_env.scenario import expand, load_scenario

    path = pathlib.Path(__file__).resolve().parents[1] / "scenarios" / "paper_case1_6dof_limited.toml"
    over = [
        "duration=2.0",
        "disturbance.d_out.t_start=0.5",
        "controller.depth.name=constant",
        "controller.depth.name=nmpc_depth",
        "controller.depth.sample_time=0.2",
        "controller.depth.horizon=10",
    ]
    specs = expand(load_scenario(path, over))
    got = {}
    engine.simulate_batch(
        specs, lambda spec, summary, columns: got.update({spec.run_id: columns}), min_batch=1
    )
    for spec in specs:
        summary, columns = engine.simulate_one(spec)
        assert summary["status"] == "ok"
        b_columns = got[spec.run_id]
        assert list(columns) == list(b_columns)
        assert "ctrl.depth.D_out_hat" in columns
        for name, col in columns.items():
            assert np.array_equal(col, b_columns[name], equal_nan=True), name
