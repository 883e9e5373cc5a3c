"""Run verdicts: did the controller keep the vehicle under control?

A run's ``status`` says whether it *completed* (``ok``) or the plant failed (``failed``). The
verdict says what a person wants to know beside it:

* ``diverged``: the run failed (the state became non-finite, the plant raised, ...);
* ``surfaced``: the hull broke the water surface (the column ``env.broached`` is 1 at some sample)
  and the scenario does not allow it (``environment.allow_surfacing`` false or absent);
* ``lost``: over t >= ``verdict.t_start`` (the initial transient excluded), max |z - z_ref| above
  ``verdict.max_depth_error``, or max |pitch| beyond ``verdict.max_pitch`` (the vehicle loops);
* ``controlled``: none of these.

The order above is the precedence (a run that surfaced and was lost is ``surfaced``). The
thresholds are scenario settings (table ``[verdict]``); their defaults are the study's definition
(5 m over t >= 10 s, 60 deg = 1.0472 rad).
"""

from __future__ import annotations

import collections
import functools
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from auv_env.task.metrics import CHUNK, as_rows, fed_runs, first_times, left_out, running_max

#: the largest angle a stern plane can physically turn [rad] (90 deg); a larger |delta_s| is only
#: possible with unlimited fins (``actuators.fin_limit = inf``, the paper's setting)
FIN_REALISABLE = math.pi / 2

#: every verdict, best first
VERDICTS = ("controlled", "lost", "surfaced", "diverged")
#: default thresholds (the [verdict] table's defaults): t_start [s], max_depth_error [m], max_pitch [rad]
DEFAULTS = {"t_start": 10.0, "max_depth_error": 5.0, "max_pitch": math.radians(60.0)}
#: the column set to 1.0 while any part of the hull is above the water surface (from the sea model)
BROACHED = "env.broached"


def thresholds(settings: Mapping[str, Any] | None) -> dict[str, float]:
    """The verdict thresholds of a resolved scenario (the defaults for what it does not set)."""
    given = dict((settings or {}).get("verdict", {}) or {})
    return {k: float(given.get(k, v)) for k, v in DEFAULTS.items()}


def _surfacing_allowed(settings: Mapping[str, Any] | None) -> bool:
    env = (settings or {}).get("environment", {}) or {}
    return bool(env.get("allow_surfacing", False))


def facts(columns: Mapping[str, np.ndarray], settings: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The measured quantities a verdict rests on.

    Args:
        columns: the run's time series (at least ``t``, ``z``, ``z_ref``, ``theta``; ``env.broached``
            where the sea model logs it).
        settings: the resolved scenario (reads ``verdict.*`` and ``environment.allow_surfacing``).

    Returns:
        ``max_depth_error`` [m] and ``max_abs_pitch`` [rad] over t >= t_start (NaN if no sample),
        ``broached`` (bool: ``env.broached`` is 1 at some sample; False without the column) and
        ``first_broach`` (t [s] of the first such sample, or None).
    """
    stream = FactsStream(settings)
    t = np.asarray(columns["t"])
    keys = [k for k in ("t", "z", "z_ref", "theta", BROACHED) if k in columns]
    for lo in range(0, len(t), CHUNK):
        stream.feed({k: np.asarray(columns[k])[lo : lo + CHUNK] for k in keys})
    return stream.result()


class FactsStream:
    """The :func:`facts` of one run or of a batch from its columns fed chunk by chunk (consecutive rows).

    Maxima and the first broach are exact, so the facts equal those of the whole columns. The
    columns are 1-D (one run's) or (run, row) arrays, as :class:`~auv_env.task.metrics.MetricsStream`
    takes them.

    Args:
        settings: the resolved scenario (reads ``verdict.t_start``), or one per run of the batch.
        n: the runs of the stream (one settings mapping: the same for each).
    """

    def __init__(self, settings: Mapping[str, Any] | Sequence[Mapping[str, Any]] | None = None, n: int = 1):
        if settings is None or isinstance(settings, Mapping):
            settings = [settings] * n
        self.size = len(settings)
        self.t_start = np.array([thresholds(s)["t_start"] for s in settings])
        self.max_e = np.full(self.size, math.nan)
        self.max_pitch = np.full(self.size, math.nan)
        self.late_seen = np.zeros(self.size, bool)
        self.first_broach = np.full(self.size, math.nan)
        self.broached = np.zeros(self.size, bool)

    def feed(self, columns: Mapping[str, np.ndarray], at: np.ndarray | None = None) -> None:
        """Adds the next rows (at least ``t``, ``z``, ``z_ref``, ``theta``; ``env.broached`` if logged).

        ``at``: the runs whose rows the (run, row) arrays hold, in order (None: every run).
        """
        t = as_rows(columns["t"]).astype(float, copy=False)
        if not t.size:
            return
        fed, sel = fed_runs(at, self.size)
        late = t >= self.t_start[sel][:, None]
        has = late.any(axis=1)
        if has.any():
            e = as_rows(columns["z"]).astype(float, copy=False) - as_rows(columns["z_ref"]).astype(
                float, copy=False
            )
            theta = as_rows(columns["theta"]).astype(float, copy=False)
            rows = np.flatnonzero(has)
            runs = fed[rows]
            seen = self.late_seen[runs]
            for acc, x in ((self.max_e, e), (self.max_pitch, theta)):
                # the maximum over the late rows (NaN wins, as numpy's max), -inf elsewhere
                top = np.where(late[rows], np.abs(x[rows]), -math.inf).max(axis=1)
                acc[runs], _ = running_max(acc[runs], seen, top)
            self.late_seen[runs] = True
        if BROACHED in columns:
            b = as_rows(columns[BROACHED]).astype(float, copy=False) >= 0.5
            first_times(self.first_broach, self.broached, fed, t, b)

    def result(self, i: int = 0) -> dict[str, Any]:
        """The facts of run ``i``'s rows fed so far (see :func:`facts`)."""
        seen, broached, first = bool(self.late_seen[i]), bool(self.broached[i]), float(self.first_broach[i])
        return {
            "max_depth_error": float(self.max_e[i]) if seen else math.nan,
            "max_abs_pitch": float(self.max_pitch[i]) if seen else math.nan,
            "broached": broached,
            "first_broach": first if broached else None,
        }


def judge(
    status: str, columns: Mapping[str, np.ndarray] | None, settings: Mapping[str, Any] | None = None
) -> str:
    """The verdict of a run (one of :data:`VERDICTS`).

    Args:
        status: the run's status (``ok`` or ``failed``).
        columns: its time series (None: only the status is known, so ``controlled`` for ``ok``).
        settings: the resolved scenario (thresholds, ``environment.allow_surfacing``).
    """
    if status != "ok":
        return "diverged"
    if columns is None or not len(columns.get("t", ())):
        return "controlled"
    return decide(status, facts(columns, settings), settings)


def decide(status: str, f: Mapping[str, Any], settings: Mapping[str, Any] | None = None) -> str:
    """The verdict rule on a run's facts (the one rule :func:`judge` and the study apply).

    Args:
        status: the run's status (``ok`` or ``failed``).
        f: its :func:`facts`: ``max_depth_error`` [m] and ``max_abs_pitch`` [rad] over
            t >= t_start, ``broached`` (absent: False).
        settings: the resolved scenario (thresholds, ``environment.allow_surfacing``).
    """
    if status != "ok":
        return "diverged"
    th = thresholds(settings)
    if f.get("broached", False) and not _surfacing_allowed(settings):
        return "surfaced"
    # a NaN error (no sample after t_start) does not make a run lost; comparisons are written so
    if f["max_depth_error"] > th["max_depth_error"] or f["max_abs_pitch"] > th["max_pitch"]:
        return "lost"
    return "controlled"


def reason(
    verdict: str, columns: Mapping[str, np.ndarray] | None, settings: Mapping[str, Any] | None = None
) -> str:
    """One line explaining a verdict with its numbers and units, e.g. for a report."""
    if verdict == "diverged":
        return "the run failed (see the status and error)"
    if columns is None or not len(columns.get("t", ())):
        return "no time series to judge; the run completed"
    f, th = facts(columns, settings), thresholds(settings)
    parts = [
        f"max |z - z_ref| over t >= {th['t_start']:g} s = {f['max_depth_error']:.3g} m "
        f"(limit {th['max_depth_error']:g} m)",
        f"max |pitch| over t >= {th['t_start']:g} s = {math.degrees(f['max_abs_pitch']):.3g} deg "
        f"(limit {math.degrees(th['max_pitch']):.3g} deg)",
    ]
    if f["broached"]:
        allowed = "allowed" if _surfacing_allowed(settings) else "not allowed"
        parts.append(f"the hull broke the surface at t = {f['first_broach']:.3g} s ({allowed})")
    return "; ".join(parts)


def of_summary(summary: Mapping[str, Any]) -> str:
    """A run summary's verdict (the one its status implies where it records none)."""
    return summary.get("verdict") or ("controlled" if summary.get("status") == "ok" else "diverged")


def counts_text(verdicts: Any, failed: int | None = None) -> str:
    """Verdict counts in words: ``5 controlled, 11 lost, 0 surfaced, 0 diverged; 0 failed``.

    Args:
        verdicts: the runs' verdicts (an iterable of :data:`VERDICTS` names), or their counts (a
            mapping from name to count, as a ``collections.Counter`` of them holds).
        failed: how many runs failed (status, not verdict); None leaves the part out.
    """
    counts = verdicts if isinstance(verdicts, Mapping) else collections.Counter(verdicts)
    text = ", ".join(f"{counts.get(v, 0)} {v}" for v in VERDICTS)
    return text if failed is None else f"{text}; {failed} failed"


def flags(metrics: Mapping[str, Any], settings: Mapping[str, Any] | None = None) -> list[str]:
    """Warnings to print beside a completed run's verdict (one line each; empty when none).

    * ``fin demand 36.2 rad = 2075 deg: unlimited fins, not realisable``: max |delta_s| above 90 deg
      (:data:`FIN_REALISABLE`), which only a plant with unlimited fins can apply;
    * ``rms_depth_error left out: needs t >= 10 s; the run lasts 5 s``: a metric whose window
      starts after the run ends (its value is NaN / ``-``).

    Args:
        metrics: the run's metrics (``max_abs_delta_s`` [rad], ...; NaN or None where missing).
        settings: the resolved scenario (reads ``duration`` [s]).
    """
    out = []
    d = metrics.get("max_abs_delta_s")
    if isinstance(d, int | float) and math.isfinite(d) and abs(d) > FIN_REALISABLE:
        deg = math.degrees(abs(d))
        out.append(f"fin demand {abs(d):.1f} rad = {deg:.0f} deg: unlimited fins, not realisable")
    duration = (settings or {}).get("duration")
    if isinstance(duration, int | float):
        out += _left_out_lines(tuple(metrics), float(duration))
    return out


@functools.lru_cache(maxsize=256)
def _left_out_lines(names: tuple[str, ...], duration: float) -> tuple[str, ...]:
    """The ``left out`` lines of these metrics for a run of ``duration`` (the same for a sweep's runs)."""
    return tuple(f"{name} left out: {why}" for name in names if (why := left_out(name, duration)) is not None)


__all__ = [
    "BROACHED",
    "DEFAULTS",
    "FIN_REALISABLE",
    "FactsStream",
    "VERDICTS",
    "counts_text",
    "decide",
    "facts",
    "flags",
    "judge",
    "of_summary",
    "reason",
    "thresholds",
]
