"""The closed loop: a controller flying a plant with references, disturbances and noise.

* :mod:`~auv_env.loop.runner`: one closed-loop run (:func:`run_closed_loop`, :class:`RunResult`).
* :mod:`~auv_env.loop.tabulate`: the inputs that do not depend on the state, on a time grid.
* :mod:`~auv_env.loop.diagnostics`: the ``diag.*`` columns: what the paper's assumptions leave out.
* :mod:`~auv_env.loop.streaming`: a run's metrics, verdict facts and diagnostics from its columns
  fed chunk by chunk (what the batch engine keeps instead of the whole series).
"""

from auv_env.loop.runner import RunResult, run_closed_loop

__all__ = ["RunResult", "run_closed_loop"]
