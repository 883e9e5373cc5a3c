"""A Gauss-Newton SQP for ``nmpc_depth``'s problem, condensed to a small dense QP per iteration.

The problem (multiple shooting over ``n`` steps of h, the fin held over each step, ``nb`` fin
moves v expanded to the steps by move blocking ``u = E v``, pitch slacks S >= 0)::

    min  h sum_k (z_k - z_d,k)^2 + w_end (z_n - z_d,n)^2 + w_rate/h sum_j (v_j - v_j-1)^2
         + w_pitch h sum_k S_k^2
    s.t. x_0 = x_meas,  x_k+1 = F(x_k, u_k, D_k),  |v_j| <= delta_max,  |v_j - v_j-1| <= fin_rate h,
         -theta_max - S_k <= theta_k <= theta_max + S_k

The cost is quadratic; only the RK4 steps F are nonlinear. One SQP iteration linearizes every step
at the current iterate (x_k+1 ~ F_k + A_k (x_k - xbar_k) + B_k (u_k - ubar_k)), eliminates the node
states by forward substitution (x_k = M_k v + m_k: condensing) and solves the dense QP in (v, S),
strictly convex because the cost weighs every move and every slack. Its fin plan is the next
iterate, and the node states are the model flown from the measured state under that plan (a
rollout: every iterate is a trajectory of the model, so an iterate cannot drift into states the
model was not linearized near; at convergence this is the multiple-shooting optimum, whose
defects are then zero). The Gauss-Newton Hessian leaves out the constraints' curvature.
Warm-started from the previous sample's solution shifted by one step, one or two iterations per
sample suffice (the real-time iteration of Diehl et al., 2002, run here to
``max_iter`` or until the largest change of the iterate is below ``step_tol``).

The QP goes to a solver shipped in the CasADi wheel (``casadi.conic``; ``daqp``, a dual active-set
solver for dense QPs, by default; ``qpoases`` is faster but prints its licence banner once per
controller; ``osqp``, ADMM, is slower), warm-started with the last multipliers. The CasADi
functions are evaluated on numpy buffers in place (``Function.buffer``): converting their outputs
was most of an iteration's time.
"""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np

from controllers.qp_solvers import QP_OPTIONS


@dataclasses.dataclass
class SqpResult:
    """One solve's outcome.

    Attributes:
        w: the last iterate.
        lam_x: the last QP's multipliers of its variables' bounds (None if no QP was solved).
        lam_g: the last QP's multipliers of its constraints (None if no QP was solved).
        iterations: SQP iterations (QPs) done.
        solved: whether every QP was solved (a real-time iteration need not converge).
        converged: whether, besides, the last step was below the step tolerance.
    """

    w: np.ndarray
    lam_x: np.ndarray | None
    lam_g: np.ndarray | None
    iterations: int
    solved: bool
    converged: bool


class Buffered:
    """A CasADi Function evaluated in place on numpy arrays (its zero-copy ``buffer``).

    Args:
        f: the function (every input and output a dense vector or matrix).

    Attributes:
        out: the outputs' arrays (column-major nonzeros), overwritten by each call.
    """

    def __init__(self, f: ca.Function):
        self._f = f
        self._buf, self._eval = f.buffer()
        self._ins = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
        self.out = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
        for i, a in enumerate(self._ins):
            self._buf.set_arg(i, memoryview(a))
        for i, o in enumerate(self.out):
            self._buf.set_res(i, memoryview(o))

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        """Evaluates at ``args`` (flat, column-major); returns :attr:`out`."""
        for dst, a in zip(self._ins, args):
            dst[:] = a
        self._eval()
        return self.out

    def stats(self) -> dict:
        """The wrapped function's statistics of the last call."""
        return self._buf.stats() if hasattr(self._buf, "stats") else self._f.stats()


@dataclasses.dataclass(frozen=True)
class Problem:
    """The numbers of the NMPC problem (see the module docstring).

    Attributes:
        n: steps of the horizon.
        h: step [s].
        blocks: the fin move of each step (``n`` indices into the ``nb`` moves).
        w_end: weight of the last depth error [s].
        w_rate: weight of the squared fin moves [m^2 s^2/rad^2].
        w_pitch: weight of the squared pitch slacks [m^2/rad^2].
        theta_max: soft pitch bound [rad].
        delta_max: fin limit [rad] (inf: none).
        fin_rate: fin rate limit [rad/s] (inf: none).
    """

    n: int
    h: float
    blocks: np.ndarray
    w_end: float
    w_rate: float
    w_pitch: float
    theta_max: float
    delta_max: float
    fin_rate: float


class CondensedSqp:
    """The Gauss-Newton SQP of the module docstring on a step function ``F(x, u, d0, d1)``.

    Args:
        step: CasADi Function ``(x [nx], u [1], d0 [1], d1 [1], *stage) -> x_next``: one step of
            the model from ``x`` with the fin ``u`` held, D_out linear from ``d0`` to ``d1`` [N m]
            and further scalar parameters of the step (``stage``, e.g. the thrust).
        problem: the horizon, weights and limits.
        qp_solver: one of :data:`~controllers.qp_solvers.QP_OPTIONS`.

    The iterate is ``w = (x_0 .. x_n node by node, v, S)`` (the layout of ``nmpc_depth``'s NLP).
    """

    #: index of the depth and the pitch in the state
    Z, THETA = 3, 4

    def __init__(self, step: ca.Function, problem: Problem, qp_solver: str = "daqp"):
        pr = problem
        n = pr.n
        nx = step.size1_in(0)
        x, u, d0, d1 = ca.SX.sym("x", nx), ca.SX.sym("u"), ca.SX.sym("d0"), ca.SX.sym("d1")
        extra = [ca.SX.sym(f"stage{i}") for i in range(step.n_in() - 4)]
        xn = step(x, u, d0, d1, *extra)
        jac = ca.Function(
            "nmpc_step_jac",
            [x, u, d0, d1, *extra],
            [xn, ca.densify(ca.jacobian(xn, x)), ca.densify(ca.jacobian(xn, u))],
        )
        #: the n steps at once: (X[:, :n], U, D0, D1, *stage) -> (F, A_0 .. A_n-1, B_0 .. B_n-1)
        self._jac = Buffered(jac.map(n))
        # the rollout: (x_0, U, D0, D1, *stage) -> x_0 .. x_n
        x0 = ca.SX.sym("x0", nx)
        us, ds0, ds1 = ca.SX.sym("U", n), ca.SX.sym("D0", n), ca.SX.sym("D1", n)
        st = [ca.SX.sym(f"S{i}", n) for i in range(len(extra))]
        nodes = [x0]
        for k in range(n):
            nodes.append(step(nodes[-1], us[k], ds0[k], ds1[k], *(v[k] for v in st)))
        self._rollout = Buffered(ca.Function("nmpc_rollout", [x0, us, ds0, ds1, *st], [ca.vertcat(*nodes)]))
        self.problem, self.nx = pr, nx
        nb = int(np.max(pr.blocks)) + 1
        self.nb = nb
        self._e = np.zeros((n, nb))
        self._e[np.arange(n), pr.blocks] = 1.0
        dm = np.eye(nb) - np.eye(nb, k=-1)  # the moves: v_0 - delta_prev, v_j - v_j-1
        self._dm = dm
        self._rate = math.isfinite(pr.fin_rate)
        # the constant parts of the QP: the fin-move and slack Hessians, the bounds
        nq = nb + n
        self.nq = nq
        self._h_const = np.zeros((nq, nq))
        self._h_const[:nb, :nb] = 2 * pr.w_rate / pr.h * dm.T @ dm
        self._h_const[nb:, nb:] = 2 * pr.w_pitch * pr.h * np.eye(n)
        self._wz = np.full(n, pr.h)
        self._wz[-1] += pr.w_end
        lim = pr.delta_max if math.isfinite(pr.delta_max) else 1e20
        self._lbq = np.concatenate([np.full(nb, -lim), np.zeros(n)])
        self._ubq = np.concatenate([np.full(nb, lim), np.full(n, np.inf)])
        self.na = 2 * n + (nb if self._rate else 0)
        self._qp = Buffered(
            ca.conic(
                "nmpc_qp",
                qp_solver,
                {"h": ca.Sparsity.dense(nq, nq), "a": ca.Sparsity.dense(self.na, nq)},
                dict(QP_OPTIONS[qp_solver]),
            )
        )

    def _roll(
        self, x0: np.ndarray, us: np.ndarray, dh: np.ndarray, stage: tuple[np.ndarray, ...]
    ) -> np.ndarray | None:
        """The model's states at the n + 1 nodes under the step fins ``us`` (None: not finite)."""
        xs = self._rollout(x0, us, dh[:-1], dh[1:], *stage)[0].reshape(self.problem.n + 1, self.nx).copy()
        return xs if np.all(np.isfinite(xs)) else None

    def _qp_data(
        self,
        xs: np.ndarray,
        us: np.ndarray,
        x0: np.ndarray,
        dprev: float,
        zd: np.ndarray,
        dh: np.ndarray,
        stage: tuple[np.ndarray, ...],
    ):  # noqa: ANN202
        """The condensed QP at the iterate: node states ``xs`` (n+1, nx), step fins ``us`` (n,).

        None if the linearization is not finite.
        """
        pr, n, nx, nb = self.problem, self.problem.n, self.nx, self.nb
        f, a, b = self._jac(xs[:-1].ravel(), us, dh[:-1], dh[1:], *stage)
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            return None
        f = f.reshape(n, nx)  # column k of (nx, n), column-major = row k here
        a = a.reshape(n, nx, nx).transpose(0, 2, 1)  # A_k[i, j] = d x_next,i / d x_j
        b = b.reshape(n, nx)
        # x_k = M_k v + m_k
        mm = np.zeros((n + 1, nx, nb))
        mv = np.zeros((n + 1, nx))
        mv[0] = x0
        e = self._e
        for k in range(n):
            ck = f[k] - a[k] @ xs[k] - b[k] * us[k]
            mm[k + 1] = a[k] @ mm[k] + np.outer(b[k], e[k])
            mv[k + 1] = a[k] @ mv[k] + ck
        zm, zc = mm[1:, self.Z], mv[1:, self.Z] - zd[1:]
        tm, tc = mm[1:, self.THETA], mv[1:, self.THETA]
        hq = self._h_const.copy()
        wz = self._wz
        hq[:nb, :nb] += 2 * (zm.T * wz) @ zm
        gq = np.zeros(self.nq)
        gq[:nb] = 2 * (zm.T @ (wz * zc))
        gq[0] -= 2 * pr.w_rate / pr.h * dprev  # the first move is v_0 - delta_prev
        aq = np.zeros((self.na, self.nq))
        aq[:n, :nb], aq[:n, nb:] = tm, -np.eye(n)
        aq[n : 2 * n, :nb], aq[n : 2 * n, nb:] = tm, np.eye(n)
        lba = np.concatenate([np.full(n, -np.inf), -pr.theta_max - tc])
        uba = np.concatenate([pr.theta_max - tc, np.full(n, np.inf)])
        if self._rate:
            aq[2 * n :, :nb] = self._dm
            r = pr.fin_rate * pr.h
            lba = np.concatenate([lba, np.full(nb, -r)])
            uba = np.concatenate([uba, np.full(nb, r)])
            lba[2 * n] += dprev
            uba[2 * n] += dprev
        data = [hq.ravel(order="F"), gq, aq.ravel(order="F"), lba, uba, self._lbq, self._ubq]
        if (
            not all(np.all(np.isfinite(v)) for v in data[:3])
            or np.any(np.isnan(lba))
            or np.any(np.isnan(uba))
        ):
            return None
        return data, mm, mv

    def solve(
        self,
        w0: np.ndarray,
        x0: np.ndarray,
        dprev: float,
        zd: np.ndarray,
        dh: np.ndarray,
        lam: tuple[np.ndarray, np.ndarray] | None,
        max_iter: int,
        step_tol: float,
        stage: tuple[np.ndarray, ...] = (),
    ) -> SqpResult:
        """Iterates from ``w0``.

        Args:
            w0: the first iterate (the layout of the class docstring).
            x0: the measured state.
            dprev: the fin of the last sample [rad].
            zd: the reference at the n + 1 nodes [m].
            dh: D_out at the n + 1 nodes [N m].
            lam: the last QP's multipliers (of the bounds, of the constraints), or None.
            max_iter: most iterations.
            step_tol: stop when the largest change of the iterate is below this.
            stage: the step function's further parameters, each at the n steps.
        """
        n, nx, nb = self.problem.n, self.nx, self.nb
        q = np.asarray(w0, dtype=float)[nx * (n + 1) :].copy()
        lx, lg = (np.zeros(self.nq), np.zeros(self.na)) if lam is None else lam
        ok, k, got, step = True, 0, False, np.inf
        xs = None
        for k in range(1, max_iter + 1):  # noqa: B007 (k is the count)
            us = self._e @ q[:nb]
            xs = self._roll(x0, us, dh, stage)
            got_data = None if xs is None else self._qp_data(xs, us, x0, dprev, zd, dh, stage)
            if got_data is None:
                ok = False
                break
            data = got_data[0]
            xq, _, lam_a, lam_x = self._qp(*data, q, lx, lg)
            ok = ok and bool(self._qp.stats()["success"])
            if not np.all(np.isfinite(xq)):
                ok = False
                break
            step = float(np.max(np.abs(xq - q)))
            q = xq.copy()
            lx, lg, got = lam_x.copy(), lam_a.copy(), True
            if step < step_tol:
                break
        xs = self._roll(x0, self._e @ q[:nb], dh, stage) if got else xs
        if xs is None:
            xs = np.full((n + 1, nx), np.nan)
            ok = False
        w = np.concatenate([xs.ravel(), q])
        return SqpResult(
            w=w,
            lam_x=lx if got else None,
            lam_g=lg if got else None,
            iterations=k,
            solved=ok and got,
            converged=ok and got and step < step_tol,
        )
