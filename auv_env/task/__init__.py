"""The depth-tracking task: how a run is scored and judged, as functions of its logged columns.

* :mod:`~auv_env.task.depth_task`: observations, actions, reward and loss (the learning API's).
* :mod:`~auv_env.task.metrics`: RMS depth error, settling time, saturation and the other metrics.
* :mod:`~auv_env.task.verdict`: controlled, lost, surfaced or diverged.
"""

from auv_env.task.metrics import METRIC_UNITS, compute_metrics

__all__ = ["METRIC_UNITS", "compute_metrics"]
