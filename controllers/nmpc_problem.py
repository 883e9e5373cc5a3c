"""The optimisation problem of ``nmpc_depth`` in CasADi: the prediction step and the NLP or SQP.

:func:`build` turns an ``nmpc_depth`` controller's settings into what its :meth:`step` solves
(the equations are in :mod:`controllers.nmpc_depth`'s docstring). CasADi is heavy, so this module is
imported only when an ``nmpc_depth`` controller is built, never by the registry or the schema.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import casadi as ca
import numpy as np

from auv_env.plants import vplane
from controllers.nmpc_sqp import CondensedSqp, Problem


@dataclasses.dataclass(frozen=True)
class Nlp:
    """What one ``nmpc_depth`` controller solves at every sample.

    Attributes:
        step: ``(x, a, d0, dm, d1) -> (x_next, dq/dD_out, du/dthrust)``, one prediction step.
        nx: states of the vertical-plane model (u, w, q, z, theta).
        nb: fin moves (after move blocking).
        nw: decision variables (node states, fin moves, pitch slacks).
        ng_dyn: the dynamics constraints among the NLP's constraints.
        block_first: the first step of each fin move.
        lbg, ubg, lbx, ubx: the NLP's bounds (IPOPT).
        sqp: the condensed SQP (``solver = "sqp"``), else None.
        solver: IPOPT's ``nlpsol`` (``solver = "ipopt"``), else None.
    """

    step: Any
    nx: int
    nb: int
    nw: int
    ng_dyn: int
    block_first: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    sqp: CondensedSqp | None
    solver: Any


def build(s: Any, params: Any, blk: np.ndarray) -> Nlp:
    """The prediction step and the solver of an ``nmpc_depth`` controller.

    Args:
        s: the controller's ``NmpcDepthSettings``.
        params: the vehicle's parameters (the scenario's vehicle, its ``plant.overrides`` included).
        blk: the fin move of each horizon step (move blocking).
    """
    n, h = s.horizon, s.sample_time
    model = vplane.PlaneModel("mujoco6dof", params)
    step = model.rk4(h, s.substeps)
    x = ca.SX.sym("x", vplane.NX)
    a = ca.SX.sym("a", vplane.NA)
    d0, dm, d1 = (ca.SX.sym(f"d{i}", vplane.ND) for i in range(3))
    shift = ca.SX.sym("shift")
    e0 = ca.vertcat(shift, 0.0, 0.0)
    xn = step(x, a, a, d0 + e0, dm + e0, d1 + e0)
    #: one prediction step (D_out through its start, middle and end values), the sensitivity
    #: of the pitch rate to a constant shift of D_out over the step (for the NDO) and that of
    #: the surge speed to the thrust (for the thrust observer)
    predict = ca.Function(
        "nmpc_step",
        [x, a, d0, dm, d1],
        [
            ca.substitute(xn, shift, 0.0),
            ca.substitute(ca.jacobian(xn[2], shift), shift, 0.0),
            ca.substitute(ca.jacobian(xn[0], a[1]), shift, 0.0),
        ],
    )
    # move blocking: steps 0 .. fine_steps - 1 each have a move, then blocks of move_block steps
    nb = int(blk[-1]) + 1
    block_first = np.array([int(np.argmax(blk == b)) for b in range(nb)])
    expand = np.zeros((nb, n))
    expand[blk, np.arange(n)] = 1.0
    # the NLP in SX (every function inlined): states at the nodes, fin moves, pitch slacks
    X = ca.SX.sym("X", vplane.NX, n + 1)
    DB = ca.SX.sym("DB", 1, nb)
    DS = ca.mtimes(DB, ca.DM(expand))
    # x0, delta_prev, z_d and D_out over the horizon, the thrust
    P = ca.SX.sym("P", vplane.NX + 1 + (n + 1) + (n + 1) + 1)
    x0, dprev = P[: vplane.NX], P[vplane.NX]
    zd = P[vplane.NX + 1 : vplane.NX + 2 + n]
    dh = P[vplane.NX + 2 + n : vplane.NX + 3 + 2 * n]
    thrust = P[-1]
    g = [X[:, 0] - x0]
    for k in range(n):
        ak = ca.vertcat(DS[k], thrust)
        d0, d1 = ca.vertcat(dh[k], 0.0, 0.0), ca.vertcat(dh[k + 1], 0.0, 0.0)
        g.append(X[:, k + 1] - step(X[:, k], ak, ak, d0, 0.5 * (d0 + d1), d1))
    e = X[3, :].T - zd
    moves = ca.horzcat(DB[0] - dprev, DB[:, 1:] - DB[:, :-1])
    j = h * ca.sumsqr(e[1:]) + s.w_end * e[-1] ** 2 + s.w_rate * ca.sumsqr(moves) / h
    ng_dyn = vplane.NX * (n + 1)
    lbg, ubg = [0.0] * ng_dyn, [0.0] * ng_dyn
    if math.isfinite(s.fin_rate):
        g.append(moves.T)
        lbg += [-s.fin_rate * h] * nb
        ubg += [s.fin_rate * h] * nb
    # soft pitch bound: |theta_k| <= theta_max + s_k, s_k >= 0, penalty w_pitch s_k^2 h
    S = ca.SX.sym("S", 1, n)
    g += [(X[4, 1:] - S).T, (X[4, 1:] + S).T]
    lbg += [-np.inf] * n + [-s.theta_max] * n
    ubg += [s.theta_max] * n + [np.inf] * n
    j += s.w_pitch * h * ca.sumsqr(S)
    w = ca.vertcat(ca.reshape(X, -1, 1), DB.T, S.T)
    gg = ca.vertcat(*g)
    nw = vplane.NX * (n + 1) + nb + n
    lbg, ubg = np.array(lbg), np.array(ubg)
    lim = s.delta_max if math.isfinite(s.delta_max) else 1e20
    lbx = np.concatenate([np.full(vplane.NX * (n + 1), -np.inf), np.full(nb, -lim), np.zeros(n)])
    ubx = np.concatenate([np.full(vplane.NX * (n + 1), np.inf), np.full(nb, lim), np.full(n, np.inf)])
    if s.solver == "sqp":
        xs_, us_, da_, db_ = ca.SX.sym("x", vplane.NX), ca.SX.sym("u"), ca.SX.sym("d0"), ca.SX.sym("d1")
        th_ = ca.SX.sym("thrust")
        a_ = ca.vertcat(us_, th_)
        da3, db3 = ca.vertcat(da_, 0.0, 0.0), ca.vertcat(db_, 0.0, 0.0)
        fstep = ca.Function(
            "nmpc_fin_step", [xs_, us_, da_, db_, th_], [step(xs_, a_, a_, da3, 0.5 * (da3 + db3), db3)]
        )
        problem = Problem(
            n=n,
            h=h,
            blocks=blk,
            w_end=s.w_end,
            w_rate=s.w_rate,
            w_pitch=s.w_pitch,
            theta_max=s.theta_max,
            delta_max=s.delta_max,
            fin_rate=s.fin_rate,
        )
        sqp = CondensedSqp(fstep, problem, s.qp_solver)
        solver = None
    else:
        sqp = None
        solver = ca.nlpsol(
            "nmpc_depth",
            "ipopt",
            {"x": w, "f": j, "g": gg, "p": P},
            {
                "ipopt.print_level": 0,
                "ipopt.sb": "yes",
                "print_time": False,
                "ipopt.max_iter": s.max_iter,
                "ipopt.tol": s.tol,
                "ipopt.acceptable_tol": 1e-4,
                "ipopt.warm_start_init_point": "yes",
                "ipopt.mu_init": 1e-3,
            },
        )
    return Nlp(
        step=predict,
        nx=vplane.NX,
        nb=nb,
        nw=nw,
        ng_dyn=ng_dyn,
        block_first=block_first,
        lbg=lbg,
        ubg=ubg,
        lbx=lbx,
        ubx=ubx,
        sqp=sqp,
        solver=solver,
    )
