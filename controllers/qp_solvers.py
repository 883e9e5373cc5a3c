"""The QP solvers of the CasADi wheel that ``nmpc_depth``'s SQP can use, with their options.

A module of its own, without CasADi, so that validating a controller's ``qp_solver`` setting does
not load CasADi (:mod:`controllers.nmpc_sqp` uses these options to build the solver).
"""

#: the QP solvers of the CasADi wheel that ``nmpc_depth`` accepts, and their quiet options
QP_OPTIONS: dict[str, dict[str, object]] = {
    "daqp": {"error_on_fail": False},
    "qpoases": {"printLevel": "none", "error_on_fail": False},
    "osqp": {
        "osqp": {"verbose": False, "eps_abs": 1e-8, "eps_rel": 1e-8, "max_iter": 20000},
        "error_on_fail": False,
    },
}
