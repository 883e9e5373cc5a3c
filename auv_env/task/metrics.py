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
    return float(np.mean(saturated(cmd, applied, limit, unsat)))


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
    """The metrics of :func:`compute_metrics` from the columns of one run or of a batch, fed chunk by chunk.

    Each chunk is a mapping of columns holding consecutive rows (the rows of chunk c are
    c CHUNK .. (c + 1) CHUNK - 1 of the run: :data:`CHUNK`): 1-D arrays for a stream of one run,
    or (run, row) arrays, one row of the array per run of the batch (those of ``at``, see
    :meth:`feed`). The state kept between chunks is a few numbers per run (sums, counts, maxima,
    the last row), whatever the duration. Sums are sums of the chunks' numpy sums, in chunk order
    (a run's row of a (run, row) array sums as its own 1-D array: the same bits); maxima, counts
    and the settling time are exact.

    Args:
        fin_limit: the plant's stern-plane limit [rad] if known: one for every run, or one per run.
        n: the runs of the stream.
    """

    def __init__(self, fin_limit: Any = None, n: int = 1):
        self.size = n
        limit = (
            np.full(n, math.nan) if fin_limit is None else np.broadcast_to(np.asarray(fin_limit, float), (n,))
        )
        self.fin_limit = fin_limit
        self._limit = np.array(limit)  # one per run (NaN, inf: none)
        nan, zero = np.full(n, math.nan), np.zeros(n)
        self.rows = np.zeros(n, np.int64)
        self.t0, self.t1, self.t_last = nan.copy(), nan.copy(), nan.copy()
        #: per window metric: [sum of squares, count, max abs (NaN until seen), seen]
        self.win: dict[str, list[np.ndarray]] = {
            name: [zero.copy(), np.zeros(n, np.int64), nan.copy(), np.zeros(n, bool)]
            for name in METRIC_WINDOWS
        }
        self.abs_e, self.sq_e, self.sq_ds, self.tv = zero.copy(), zero.copy(), zero.copy(), zero.copy()
        self.max_ds, self.ds_seen = nan.copy(), np.zeros(n, bool)
        self.sat = np.zeros(n, np.int64)
        self.est_sq = zero.copy()
        self.est_key: list[str | None] = [None] * n
        self.unsat_key: list[str | None] = [None] * n
        self.outside_t = nan.copy()  # t of the row after the last one outside the band
        self.outside_seen = np.zeros(n, bool)  # a row outside the band followed by one
        self.ends_outside = np.zeros(n, bool)
        self.last_ds = nan.copy()

    @property
    def n(self) -> int:
        """The rows fed so far (of the first run: every run of a batch is fed the same rows)."""
        return int(self.rows[0])

    def feed(self, columns: Mapping[str, np.ndarray], at: np.ndarray | None = None) -> None:
        """Adds the next chunk of rows (at least t, z, z_ref, delta_s, delta_s_cmd, d_out).

        ``at``: the runs whose rows the (run, row) arrays hold, in order (None: every run); the
        runs fed together must have been fed the same rows before.
        """
        t = as_rows(columns["t"])
        m = t.shape[1]
        if not m or not t.shape[0]:
            return
        runs, sel = fed_runs(at, self.size)
        first = int(runs[0])
        fed = int(self.rows[first])
        if fed == 0:
            self.t0[sel] = t[:, 0]
            unsat_key, est_key = _key(columns, "delta_s_unsat"), _key(columns, "D_out_hat")
            for i in runs.tolist():
                self.unsat_key[i], self.est_key[i] = unsat_key, est_key
        if fed == 1 or (fed == 0 and m > 1):
            self.t1[sel] = t[:, 1 - fed]
        e = as_rows(columns["z"]) - as_rows(columns["z_ref"])
        ds = as_rows(columns["delta_s"])
        same_times = t.shape[0] == 1 or bool((t == t[0]).all())
        for name, (lo, hi) in METRIC_WINDOWS.items():
            if same_times:
                inside = _window_of(t[0], lo, hi)
                if inside is not None:
                    self._add_window(name, sel, e[:, inside])
                continue
            for r, i in enumerate(runs.tolist()):  # the runs' times differ: each run's own window
                x = e[r][window(t[r], lo, hi)]
                if len(x):
                    self._add_window(name, [i], x[None])
        abs_e = np.abs(e)
        self.abs_e[sel] += abs_e.sum(axis=1)
        self.sq_e[sel] += (e * e).sum(axis=1)
        self.sq_ds[sel] += (ds * ds).sum(axis=1)
        self.max_ds[sel], self.ds_seen[sel] = running_max(
            self.max_ds[sel], self.ds_seen[sel], np.abs(ds).max(axis=1)
        )
        unsat_key = self.unsat_key[first]
        unsat = as_rows(columns[unsat_key]) if unsat_key else None
        cmd = as_rows(columns["delta_s_cmd"])
        self.sat[sel] += np.count_nonzero(saturated(cmd, ds, self._limit[sel][:, None], unsat), axis=1)
        if fed == 0:
            steps = np.abs(np.diff(ds, axis=1))
        else:
            steps = np.abs(np.diff(ds, axis=1, prepend=self.last_ds[sel][:, None]))
        self.tv[sel] += steps.sum(axis=1)
        # the settling time: the previous chunk ended outside the band: settled, if at all, here
        outside = abs_e >= SETTLING_BAND
        settled, ends, seen = (
            self.outside_t[sel],
            self.ends_outside[sel],
            self.outside_seen[sel] | self.ends_outside[sel],
        )
        settled = np.where(ends, t[:, 0], settled)
        last = m - 1 - np.argmax(outside[:, ::-1], axis=1)  # the last row outside, where one is
        out_any = outside.any(axis=1)
        before_end = out_any & (last + 1 < m)
        at_end = np.flatnonzero(before_end)
        settled[at_end] = t[at_end, last[at_end] + 1]
        self.outside_t[sel], self.ends_outside[sel] = settled, out_any & ~before_end
        self.outside_seen[sel] = seen | before_end
        est_key = self.est_key[first]
        if est_key is not None:
            d = as_rows(columns[est_key]) - as_rows(columns["d_out"])
            self.est_sq[sel] += np.sum(d * d, axis=1)
        self.rows[sel] += m
        self.t_last[sel] = t[:, -1]
        self.last_ds[sel] = ds[:, -1]

    def _add_window(self, name: str, sel: Any, x: np.ndarray) -> None:
        acc = self.win[name]
        acc[0][sel] += (x * x).sum(axis=1)  # the arrays' own reductions: np.sum's, without its wrapper
        acc[1][sel] += x.shape[1]
        acc[2][sel], acc[3][sel] = running_max(acc[2][sel], acc[3][sel], np.abs(x).max(axis=1))

    def result(self, i: int = 0) -> dict[str, float]:
        """The metrics of run ``i``'s rows fed so far (see :func:`compute_metrics`)."""
        n, nan = int(self.rows[i]), math.nan
        t0 = float(self.t0[i])
        dt = float(self.t1[i]) - t0 if n > 1 else nan

        def rms(name: str) -> float:
            s, c = float(self.win[name][0][i]), int(self.win[name][1][i])
            return float(np.sqrt(s / c)) if c else nan

        if self.ends_outside[i] or not n:
            settle = nan
        else:
            settle = float(self.outside_t[i]) if self.outside_seen[i] else t0
        mde = self.win["max_depth_error"]
        return {
            "rms_depth_error": rms("rms_depth_error"),
            "max_depth_error": float(mde[2][i]) if mde[1][i] else nan,
            "rms_depth_error_disturbance": rms("rms_depth_error_disturbance"),
            "rms_depth_error_late": rms("rms_depth_error_late"),
            "iae": float(self.abs_e[i]) * dt if n else nan,
            "ise": float(self.sq_e[i]) * dt if n else nan,
            "settling_time": settle,
            "max_abs_delta_s": float(self.max_ds[i]) if self.ds_seen[i] else nan,
            "saturation_fraction": int(self.sat[i]) / n if n else nan,
            "control_effort": float(self.sq_ds[i]) * dt if n else nan,
            "chattering_index": float(self.tv[i]) / (float(self.t_last[i]) - t0) if n > 1 else nan,
            "disturbance_estimate_rms_error": (
                float(np.sqrt(float(self.est_sq[i]) / n)) if self.est_key[i] is not None and n else nan
            ),
        }


def as_rows(x: Any) -> np.ndarray:
    """A column of a chunk as (run, row): a 1-D column (one run's) as one row."""
    a = np.asarray(x)
    return a[None] if a.ndim == 1 else a


def fed_runs(at: Any, n: int) -> tuple[np.ndarray, slice | np.ndarray]:
    """(the runs of a feed, in order; what picks them from per-run arrays) of a stream of ``n`` runs.

    ``at``: the runs whose rows a feed's (run, row) arrays hold (None: every run, picked by a slice).
    """
    if at is None:
        return np.arange(n), slice(None)
    runs = np.asarray(at)
    return runs, runs


def first_times(
    first: np.ndarray, happened: np.ndarray, runs: np.ndarray, t: np.ndarray, on: np.ndarray
) -> None:
    """Records for each of ``runs`` whose event has not happened yet the time of its first row ``on``.

    ``t`` and ``on``: the feed's (run, row) times and where the event is on; ``first`` and
    ``happened``: the per-run times and flags, updated in place.
    """
    new = np.flatnonzero(~happened[runs] & on.any(axis=1))
    if len(new):
        first[runs[new]] = t[new, np.argmax(on[new], axis=1)]
        happened[runs[new]] = True


def _window_of(t: np.ndarray, lo: float, hi: float) -> slice | np.ndarray | None:
    """Where ``lo <= t < hi`` in the times ``t`` (None: nowhere): a slice where it is one stretch."""
    inside = np.flatnonzero(window(t, lo, hi))
    if not len(inside):
        return None
    if inside[-1] - inside[0] + 1 == len(inside):
        return slice(int(inside[0]), int(inside[-1]) + 1)
    return inside


def running_max(a: np.ndarray, seen: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The running maxima of runs: (numpy's maximum of ``a`` and ``b``, a NaN winning, all seen).

    ``seen`` False: nothing seen yet for that run, so ``b``.
    """
    return np.where(seen, np.maximum(a, b), b), np.ones_like(seen)


def _key(columns: Mapping[str, np.ndarray], signal: str) -> str | None:
    for key in (f"ctrl.{signal}", f"ctrl.depth.{signal}"):
        if key in columns:
            return key
    return None


def saturated(
    cmd: np.ndarray, applied: np.ndarray, limit: Any = None, unsat: np.ndarray | None = None
) -> np.ndarray:
    """Where the applied fin sits at its limit or differs from the command (or the unsaturated one).

    The one rule of :func:`saturation_fraction`, :class:`MetricsStream` and ``diag.fin_saturated``.

    Args:
        cmd: commanded stern plane [rad], 1-D or (run, row).
        applied: applied stern plane [rad], the same shape.
        limit: the fin limit [rad]: a number, or one per run as a (run, 1) array for (run, row)
            columns; None, inf or NaN: none (only a command that differs from the applied fin counts).
        unsat: the controller's command before its own limit [rad], if it logs one.
    """
    sat = np.abs(cmd - applied) > 1e-9
    if unsat is not None:
        sat |= np.abs(unsat - applied) > 1e-9
    if np.ndim(limit):  # one per run: a run without a finite limit compares with nothing
        bound = np.asarray(limit, dtype=float) * (1 - 1e-9)
        finite = np.isfinite(bound)
        if finite.any():
            if applied.dtype.kind == "f":  # compared in the columns' type, as with one number (float32 too)
                bound = bound.astype(applied.dtype, copy=False)
            with np.errstate(invalid="ignore"):
                sat |= (np.abs(applied) >= bound) & finite
    elif limit is not None and math.isfinite(limit):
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
