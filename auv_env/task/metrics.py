"""Metrics of a closed-loop run, computed from its logged columns.

The columns are those of :class:`auv_env.loop.runner.RunResult` (one row per control sample, sample
k holding the state at t_k and the command held over [t_k, t_k+1)). Integrals are rectangle sums
with the sample spacing. A metric whose time window holds no sample is NaN.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

#: band for :func:`settling_time` [m]
SETTLING_BAND = 0.05

#: units of the metrics :func:`compute_metrics` gives
METRIC_UNITS = {
    "rms_depth_error": "m",
    "max_depth_error": "m",
    "rms_depth_error_disturbance": "m",
    "rms_depth_error_late": "m",
    "iae": "m s",
    "ise": "m^2 s",
    "settling_time": "s",
    "max_abs_delta_s": "rad",
    "saturation_fraction": "-",
    "control_effort": "rad^2 s",
    "chattering_index": "rad/s",
    "disturbance_estimate_rms_error": "N m",
}


def _dt(t: np.ndarray) -> float:
    return float(t[1] - t[0]) if len(t) > 1 else math.nan


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x))) if len(x) else math.nan


def _max_abs(x: np.ndarray) -> float:
    return float(np.max(np.abs(x))) if len(x) else math.nan


def _first(columns: Mapping[str, np.ndarray], signal: str) -> np.ndarray | None:
    """The controller signal ``ctrl.<signal>`` or, from a composite, ``ctrl.depth.<signal>``."""
    for key in (f"ctrl.{signal}", f"ctrl.depth.{signal}"):
        if key in columns:
            return np.asarray(columns[key])
    return None


def depth_error(columns: Mapping[str, np.ndarray]) -> np.ndarray:
    """Z - z_ref [m] per sample."""
    return np.asarray(columns["z"]) - np.asarray(columns["z_ref"])


def window(t: np.ndarray, t_min: float = -math.inf, t_max: float = math.inf) -> np.ndarray:
    """Boolean mask of t_min <= t < t_max."""
    return (t >= t_min) & (t < t_max)


def settling_time(t: np.ndarray, err: np.ndarray, band: float = SETTLING_BAND) -> float:
    """The time [s] after which |err| stays below ``band`` to the end of the run (NaN if it ends outside)."""
    if not len(t):
        return math.nan
    outside = np.nonzero(np.abs(err) >= band)[0]
    if not len(outside):
        return float(t[0])
    last = outside[-1]
    return float(t[last + 1]) if last + 1 < len(t) else math.nan


def saturation_fraction(
    cmd: np.ndarray, applied: np.ndarray, limit: float | None = None, unsat: np.ndarray | None = None
) -> float:
    """Fraction of samples where the applied fin sits at ``limit`` or differs from the command.

    Args:
        cmd: commanded stern plane [rad].
        applied: applied stern plane [rad].
        limit: fin limit [rad] if known (None or inf: only command != applied counts).
        unsat: the controller's command before its own limit [rad], if it logs one
            (a controller that clips its output itself also counts as saturated).

    """
    if not len(cmd):
        return math.nan
    sat = np.abs(cmd - applied) > 1e-9
    if unsat is not None:
        sat |= np.abs(unsat - applied) > 1e-9
    if limit is not None and math.isfinite(limit):
        sat |= np.abs(applied) >= limit * (1 - 1e-9)
    return float(np.mean(sat))


def chattering_index(t: np.ndarray, delta: np.ndarray) -> float:
    """Total variation of delta [rad] per second of run: sum |delta_k+1 - delta_k| / (t_end - t_0) [rad/s]."""
    if len(t) < 2:
        return math.nan
    return float(np.sum(np.abs(np.diff(delta))) / (t[-1] - t[0]))


#: the time window [s] (t_min, t_max) of each metric that does not cover the whole run
METRIC_WINDOWS = {
    "rms_depth_error": (10.0, math.inf),
    "max_depth_error": (10.0, math.inf),
    "rms_depth_error_disturbance": (20.0, 40.0),
    "rms_depth_error_late": (60.0, math.inf),
}


def window_text(name: str) -> str:
    """A metric's time window in words (``t >= 10 s``, ``20 <= t < 40 s``); "" for the whole run."""
    lo, hi = METRIC_WINDOWS.get(name, (-math.inf, math.inf))
    if math.isinf(lo) and math.isinf(hi):
        return ""
    return f"t >= {lo:g} s" if math.isinf(hi) else f"{lo:g} <= t < {hi:g} s"


def left_out(name: str, duration: float) -> str | None:
    """Why a metric has no value, when the run ends before its window starts; else None.

    Args:
        name: the metric.
        duration: the run's duration [s].
    """
    lo, _ = METRIC_WINDOWS.get(name, (-math.inf, math.inf))
    if math.isfinite(lo) and not duration > lo:
        return f"needs {window_text(name)}; the run lasts {duration:g} s"
    return None


def compute_metrics(columns: Mapping[str, np.ndarray], *, fin_limit: float | None = None) -> dict[str, float]:
    """All metrics of a run.

    Args:
        columns: the run's columns (at least t, z, z_ref, delta_s, delta_s_cmd, d_out).
        fin_limit: the plant's stern-plane limit [rad] if known.

    Returns:
        ``rms_depth_error`` and ``max_depth_error`` over t >= 10 s [m]; ``rms_depth_error_disturbance``
        over 20 <= t < 40 s [m]; ``rms_depth_error_late`` over t >= 60 s [m]; ``iae`` [m s] and
        ``ise`` [m^2 s] over the whole run; ``settling_time`` [s] (band 0.05 m); ``max_abs_delta_s``
        [rad]; ``saturation_fraction`` [-] (see :func:`saturation_fraction`; uses the controller's
        ``delta_s_unsat`` signal where it has one); ``control_effort`` = integral of delta_s^2 [rad^2 s];
        ``chattering_index`` [rad/s]; ``disturbance_estimate_rms_error`` = RMS of D_out_hat - D_out
        [N m] over the whole run (NaN if the controller has no D_out_hat signal).

    """
    t = np.asarray(columns["t"])
    e = depth_error(columns)
    ds = np.asarray(columns["delta_s"])
    dt = _dt(t)
    unsat = _first(columns, "delta_s_unsat")
    after10 = window(t, 10.0)
    out = {
        "rms_depth_error": _rms(e[after10]),
        "max_depth_error": _max_abs(e[after10]),
        "rms_depth_error_disturbance": _rms(e[window(t, 20.0, 40.0)]),
        "rms_depth_error_late": _rms(e[window(t, 60.0)]),
        "iae": float(np.sum(np.abs(e)) * dt) if len(t) else math.nan,
        "ise": float(np.sum(e * e) * dt) if len(t) else math.nan,
        "settling_time": settling_time(t, e),
        "max_abs_delta_s": _max_abs(ds),
        "saturation_fraction": saturation_fraction(np.asarray(columns["delta_s_cmd"]), ds, fin_limit, unsat),
        "control_effort": float(np.sum(ds * ds) * dt) if len(t) else math.nan,
        "chattering_index": chattering_index(t, ds),
    }
    est = _first(columns, "D_out_hat")
    out["disturbance_estimate_rms_error"] = (
        _rms(np.asarray(est) - np.asarray(columns["d_out"])) if est is not None else math.nan
    )
    return out
