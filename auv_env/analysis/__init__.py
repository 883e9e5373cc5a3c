"""Results read and judged: reports, the assumption study, the bound and the leaderboard.

* :mod:`~auv_env.analysis.report`: figures and a metrics table for a run or a sweep (``auv report``).
* :mod:`~auv_env.analysis.assumptions`: the paper's simplifying assumptions measured on a run.
* :mod:`~auv_env.analysis.wave_moment`: the wave pitch moment against the paper's D_out.
* :mod:`~auv_env.analysis.bound`: the clairvoyant optimum of a scenario (``auv bound``, CasADi).
* :mod:`~auv_env.analysis.leaderboard`: every depth controller against the bound.
* :mod:`~auv_env.analysis.tune`: CMA-ES over a controller's settings on the batch engine (``auv tune``).
* :mod:`~auv_env.analysis.train_policy`: the same search over ``nn_depth``'s weights (its training).

Nothing is re-exported: the bound loads CasADi and the reports matplotlib.
"""
