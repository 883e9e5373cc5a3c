"""A run's results from its columns fed chunk by chunk: metrics, verdict facts, events, diagnostics.

The batch engine never holds a run's whole time series: every :data:`auv_env.task.metrics.CHUNK`
control samples it hands the new rows (all columns, full rate) of its running runs to one
:class:`BatchStreams`, as (run, row) arrays, which makes their ``diag.*`` columns
(:class:`~auv_env.loop.diagnostics.DiagnosticsStream`) and updates each run's metrics
(:class:`~auv_env.task.metrics.MetricsStream`), verdict facts
(:class:`~auv_env.task.verdict.FactsStream`), sea events (those of
:func:`auv_env.sim.environment.event_metrics`) and first non-finite value of the state and the
applied command; a run's :class:`RunStream` is what its summary reads. What a stream keeps
between chunks is a few numbers per run. The one-run path computes the same quantities from its
whole columns with the same chunks and the same classes, so both give the same numbers bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from auv_env.core.contracts import CHANNELS
from auv_env.loop import diagnostics
from auv_env.plants.base import STATE_NAMES
from auv_env.sim import environment
from auv_env.task import metrics as metrics_lib
from auv_env.task import verdict

#: the columns of the state (x ... r) and of the applied command, checked for non-finite values
CHECKED = (*STATE_NAMES, *CHANNELS)


class EventsStream:
    """:func:`auv_env.sim.environment.event_metrics` over consecutive chunks (exact: counts, maxima).

    Of one run (1-D columns) or of the ``n`` runs of a batch ((run, row) columns, see
    :class:`~auv_env.task.metrics.MetricsStream`).
    """

    def __init__(self, n: int = 1) -> None:
        self.size = n
        self.on = {name: np.zeros(n, np.int64) for name in environment.EVENTS}
        self.first = {name: np.full(n, math.nan) for name in environment.EVENTS}  # NaN: never
        self.happened = {name: np.zeros(n, bool) for name in environment.EVENTS}
        self.max_eta = np.full(n, math.nan)
        self.eta_seen = np.zeros(n, bool)
        self.t0, self.t1 = np.full(n, math.nan), np.full(n, math.nan)
        self.rows = np.zeros(n, np.int64)
        self.logged = np.zeros(n, bool)

    def feed(self, columns: Mapping[str, np.ndarray], at: np.ndarray | None = None) -> None:
        """Adds the runs ``at``'s next rows (``t``, and the ``env.*`` columns where the plant logs them)."""
        t = metrics_lib.as_rows(columns["t"])
        m = t.shape[1]
        if not m or not t.shape[0]:
            return
        runs, sel = metrics_lib.fed_runs(at, self.size)
        fed = int(self.rows[runs[0]])
        if fed == 0:
            self.logged[sel] = "env.broached" in columns
            self.t0[sel] = t[:, 0]
        if fed <= 1 and fed + m > 1:
            self.t1[sel] = t[:, 1 - fed]
        self.rows[sel] += m
        if not self.logged[runs[0]]:
            return
        for name in environment.EVENTS:
            on = metrics_lib.as_rows(columns[f"env.{name}"]) > 0.5
            self.on[name][sel] += np.count_nonzero(on, axis=1)
            metrics_lib.first_times(self.first[name], self.happened[name], runs, t, on)
        eta = np.abs(metrics_lib.as_rows(columns["env.eta"])).max(axis=1)
        self.max_eta[sel], self.eta_seen[sel] = metrics_lib.running_max(
            self.max_eta[sel], self.eta_seen[sel], eta
        )

    def result(self, i: int = 0) -> dict[str, float]:
        """The event metrics of run ``i``'s rows fed so far (empty without ``env.*`` columns)."""
        if not self.logged[i]:
            return {}
        dt = float(self.t1[i]) - float(self.t0[i]) if self.rows[i] > 1 else 0.0
        out: dict[str, float] = {}
        for name in environment.EVENTS:
            out[f"env.{name}_time"] = float(int(self.on[name][i]) * dt)
            out[f"env.{name}_first_t"] = float(self.first[name][i])
        out["env.max_abs_eta"] = float(self.max_eta[i]) if self.eta_seen[i] else math.nan
        return out


class NonfiniteStream:
    """The (column, time) of the first non-finite value of the state and the applied command.

    The first column of :data:`CHECKED` with a non-finite value, at its first such row (as a check
    of the whole columns reports it); of one run (1-D columns) or of each of the ``n`` runs of a
    batch ((run, row) columns).
    """

    def __init__(self, n: int = 1) -> None:
        self.size = n
        self.first: list[dict[str, float | None]] = [{} for _ in range(n)]

    def feed(self, columns: Mapping[str, np.ndarray], at: np.ndarray | None = None) -> None:
        """Adds the next rows of the runs ``at`` (None: every run)."""
        looked = [metrics_lib.as_rows(c) for n in CHECKED if (c := columns.get(n)) is not None]
        if looked and np.isfinite(np.concatenate(looked, axis=1)).all():  # the usual case: one check
            return
        t = columns.get("t")
        t_rows = None if t is None else metrics_lib.as_rows(t)
        for r, i in enumerate(metrics_lib.fed_runs(at, self.size)[0].tolist()):
            first = self.first[i]
            for name in CHECKED:
                col = columns.get(name)
                if name in first or col is None:
                    continue
                row = metrics_lib.as_rows(col)[r]
                if not len(row):
                    continue
                bad = ~np.isfinite(row)
                if bad.any():
                    k = int(np.argmax(bad))
                    first[name] = float(t_rows[r][k]) if t_rows is not None else None

    def result(self, i: int = 0) -> tuple[str, float | None] | None:
        """(column, time [s]) of run ``i``'s first non-finite value, or None."""
        for name in CHECKED:
            if name in self.first[i]:
                return name, self.first[i][name]
        return None


class BatchStreams:
    """Everything the summaries of a batch's runs need from their columns, fed chunk by chunk.

    The runs' rows come as (run, row) arrays (see :meth:`feed`); every quantity of a run is the
    one its own columns give (:func:`~auv_env.task.metrics.compute_metrics`,
    :func:`~auv_env.task.verdict.facts`, :func:`~auv_env.loop.diagnostics.add_diagnostics`), bit
    for bit: each is computed element by element or reduced along a run's own row.

    Args:
        settings: the runs' resolved scenarios (verdict thresholds; the vehicles for the diagnostics).
        fin_limits: the plants' stern-plane limits [rad] (for the saturation fraction), one per run.
        diagnose: add the ``diag.*`` columns to each chunk (the 6-DOF plant's runs).
    """

    def __init__(self, settings: Sequence[Mapping[str, Any]], fin_limits: Any, diagnose: bool):
        n = len(settings)
        self.metrics = metrics_lib.MetricsStream(np.asarray(fin_limits, dtype=float), n)
        self.facts = verdict.FactsStream(settings)
        self.events = EventsStream(n)
        self.nonfinite = NonfiniteStream(n)
        self.diagnostics = diagnostics.DiagnosticsStream(settings) if diagnose and n else None

    def feed(self, columns: Mapping[str, np.ndarray], at: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Adds the next chunk of the runs ``at`` (None: every run); returns its ``diag.*`` columns.

        ``columns``: (run, row) arrays, row r of each holding the rows of run ``at[r]``; the runs fed
        together have been fed the same rows before. The ``diag.*`` columns are (run, row) arrays
        too (none without ``diagnose``).
        """
        diag = {}
        if self.diagnostics is not None and np.shape(columns["t"])[-1]:
            diag = self.diagnostics.rows(columns, at)
        self.metrics.feed(columns, at)
        self.facts.feed(columns, at)
        self.events.feed(columns, at)
        self.nonfinite.feed(columns, at)
        return diag

    def run(self, i: int) -> RunStream:
        """Run ``i``'s results."""
        return RunStream(self, i)


class RunStream:
    """One run's results in its batch's :class:`BatchStreams`."""

    def __init__(self, streams: BatchStreams, i: int):
        self._streams, self._i = streams, i

    @property
    def rows(self) -> int:
        """The rows fed so far."""
        return int(self._streams.metrics.rows[self._i])

    def result(self) -> dict[str, float]:
        """The run's metrics (:func:`~auv_env.task.metrics.compute_metrics`'s and the sea events')."""
        s, i = self._streams, self._i
        return {**s.metrics.result(i), **s.events.result(i)}

    def facts(self) -> dict[str, Any]:
        """The run's verdict facts (:func:`~auv_env.task.verdict.facts`)."""
        return self._streams.facts.result(self._i)

    def first_nonfinite(self) -> tuple[str, float | None] | None:
        """(column, time [s]) of the run's first non-finite value of the state or the command, or None."""
        return self._streams.nonfinite.result(self._i)


__all__ = ["CHECKED", "BatchStreams", "EventsStream", "NonfiniteStream", "RunStream"]
