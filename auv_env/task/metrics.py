"""Metrics of a closed-loop run, computed from its logged columns.

The columns are those of :class:`auv_env.loop.runner.RunResult` (one row per control sample, sample
k holding the state at t_k and the command held over [t_k, t_k+1)). Integrals are rectangle sums
with the sample spacing. A metric whose time window holds no sample is NaN.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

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
    return float(np.mean(_saturated(cmd, applied, limit, unsat)))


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


#: the samples of one chunk: every engine feeds a run's signals to :class:`MetricsStream` in chunks of
#: this many control samples (rows 0..CHUNK-1, CHUNK..2 CHUNK-1, ...), so the sums, and so every
#: metric, are the same bit for bit whichever engine ran the run
CHUNK = 1000


def chunks(n: int, size: int = CHUNK) -> range:
    """The first rows of the chunks of ``n`` samples (0, CHUNK, 2 CHUNK, ...)."""
    return range(0, n, size)


#: the columns :class:`MetricsStream` reads (besides the controller's ``delta_s_unsat`` and ``D_out_hat``)
FED = ("t", "z", "z_ref", "delta_s", "delta_s_cmd", "d_out")


class MetricsStream:
    """The metrics of :func:`compute_metrics` from a run's columns fed chunk by chunk.

    Each chunk is a mapping of columns holding consecutive rows (the rows of chunk c are
    c CHUNK .. (c + 1) CHUNK - 1 of the run: :data:`CHUNK`); the state kept between chunks is a few
    numbers (sums, counts, maxima, the last row), whatever the duration. Sums are sums of the
    chunks' numpy sums, in chunk order; maxima, counts and the settling time are exact.

    Args:
        fin_limit: the plant's stern-plane limit [rad] if known.
    """

    def __init__(self, fin_limit: float | None = None):
        self.fin_limit = fin_limit
        self.n = 0
        self.t0 = self.t1 = self.t_last = math.nan
        #: per window metric: [sum of squares, count, max abs]
        self.win: dict[str, list[Any]] = {name: [0.0, 0, None] for name in METRIC_WINDOWS}
        self.abs_e = self.sq_e = self.sq_ds = self.tv = 0.0
        self.max_ds: float | None = None
        self.sat = 0
        self.est_sq = 0.0
        self.est_key: str | None = None
        self.unsat_key: str | None = None
        self.outside_t: float | None = None  # t of the row after the last one outside the band
        self.ends_outside = False
        self.last_ds = math.nan

    def feed(self, columns: Mapping[str, np.ndarray]) -> None:
        """Adds the next chunk of rows (at least t, z, z_ref, delta_s, delta_s_cmd, d_out)."""
        t = np.asarray(columns["t"])
        m = len(t)
        if not m:
            return
        if self.n == 0:
            self.t0 = float(t[0])
            self.unsat_key = _key(columns, "delta_s_unsat")
            self.est_key = _key(columns, "D_out_hat")
        if self.n == 1 or (self.n == 0 and m > 1):
            self.t1 = float(t[1 - self.n])
        e = depth_error(columns)
        ds = np.asarray(columns["delta_s"])
        for name, (lo, hi) in METRIC_WINDOWS.items():
            x = e[window(t, lo, hi)]
            if len(x):
                acc = self.win[name]
                acc[0] += float((x * x).sum())  # the arrays' own reductions: np.sum's, without its wrapper
                acc[1] += len(x)
                acc[2] = max_so_far(acc[2], float(np.abs(x).max()))
        abs_e = np.abs(e)
        self.abs_e += float(abs_e.sum())
        self.sq_e += float((e * e).sum())
        self.sq_ds += float((ds * ds).sum())
        self.max_ds = max_so_far(self.max_ds, float(np.abs(ds).max()))
        unsat = np.asarray(columns[self.unsat_key]) if self.unsat_key else None
        self.sat += int(
            np.count_nonzero(_saturated(np.asarray(columns["delta_s_cmd"]), ds, self.fin_limit, unsat))
        )
        steps = np.abs(np.diff(ds)) if self.n == 0 else np.abs(np.diff(ds, prepend=self.last_ds))
        self.tv += float(steps.sum())
        outside = np.nonzero(abs_e >= SETTLING_BAND)[0]
        if self.ends_outside:  # the previous chunk ended outside the band: settled, if at all, here
            self.outside_t, self.ends_outside = float(t[0]), False
        if len(outside):
            last = int(outside[-1])
            if last + 1 < m:
                self.outside_t = float(t[last + 1])
            else:
                self.ends_outside = True
        if self.est_key is not None:
            d = np.asarray(columns[self.est_key]) - np.asarray(columns["d_out"])
            self.est_sq += float(np.sum(d * d))
        self.n += m
        self.t_last = float(t[-1])
        self.last_ds = float(ds[-1])

    def result(self) -> dict[str, float]:
        """The metrics of the rows fed so far (see :func:`compute_metrics`)."""
        n, nan = self.n, math.nan
        dt = self.t1 - self.t0 if n > 1 else nan

        def rms(name: str) -> float:
            s, c, _ = self.win[name]
            return float(np.sqrt(s / c)) if c else nan

        if self.ends_outside or not n:
            settle = nan
        else:
            settle = self.outside_t if self.outside_t is not None else self.t0
        return {
            "rms_depth_error": rms("rms_depth_error"),
            "max_depth_error": self.win["max_depth_error"][2] if self.win["max_depth_error"][1] else nan,
            "rms_depth_error_disturbance": rms("rms_depth_error_disturbance"),
            "rms_depth_error_late": rms("rms_depth_error_late"),
            "iae": float(self.abs_e * dt) if n else nan,
            "ise": float(self.sq_e * dt) if n else nan,
            "settling_time": settle,
            "max_abs_delta_s": self.max_ds if self.max_ds is not None else nan,
            "saturation_fraction": self.sat / n if n else nan,
            "control_effort": float(self.sq_ds * dt) if n else nan,
            "chattering_index": float(self.tv / (self.t_last - self.t0)) if n > 1 else nan,
            "disturbance_estimate_rms_error": (
                float(np.sqrt(self.est_sq / n)) if self.est_key is not None and n else nan
            ),
        }


def _key(columns: Mapping[str, np.ndarray], signal: str) -> str | None:
    for key in (f"ctrl.{signal}", f"ctrl.depth.{signal}"):
        if key in columns:
            return key
    return None


def max_so_far(a: float | None, b: float) -> float:
    """max(a, b) with numpy's rule (a NaN wins); ``a`` None: nothing seen yet, so ``b``."""
    return b if a is None else float(np.maximum(a, b))


def _saturated(
    cmd: np.ndarray, applied: np.ndarray, limit: float | None = None, unsat: np.ndarray | None = None
) -> np.ndarray:
    sat = np.abs(cmd - applied) > 1e-9
    if unsat is not None:
        sat |= np.abs(unsat - applied) > 1e-9
    if limit is not None and math.isfinite(limit):
        sat |= np.abs(applied) >= limit * (1 - 1e-9)
    return sat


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

        Computed by :class:`MetricsStream` over chunks of :data:`CHUNK` rows, as every engine
        computes them (the sums are sums of chunk sums).
    """
    stream = MetricsStream(fin_limit)
    keys = [k for k in (*FED, *(_key(columns, s) for s in ("delta_s_unsat", "D_out_hat"))) if k is not None]
    cols = {k: np.asarray(columns[k]) for k in keys}
    for lo in chunks(len(cols["t"])):
        stream.feed({k: v[lo : lo + CHUNK] for k, v in cols.items()})
    return stream.result()
