"""A run's results from its columns fed chunk by chunk: metrics, verdict facts, events, diagnostics.

The batch engine never holds a run's whole time series: every :data:`auv_env.task.metrics.CHUNK`
control samples it hands each run's new rows (all columns, full rate) to that run's
:class:`RunStream`, which adds the ``diag.*`` columns to them
(:class:`~auv_env.loop.diagnostics.DiagnosticsStream`) and updates the metrics
(:class:`~auv_env.task.metrics.MetricsStream`), the verdict's facts
(:class:`~auv_env.task.verdict.FactsStream`), the sea events of
:func:`auv_env.sim.environment.event_metrics` and the first non-finite value of the state and the
applied command. What a stream keeps between chunks is a few numbers per run. The one-run path
computes the same quantities from its whole columns with the same chunks, so both give the same
numbers bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, MutableMapping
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
    """:func:`auv_env.sim.environment.event_metrics` over consecutive chunks (exact: counts, maxima)."""

    def __init__(self) -> None:
        self.on = {name: 0 for name in environment.EVENTS}
        self.first: dict[str, float] = {}
        self.max_eta: float | None = None
        self.t0 = self.t1 = math.nan
        self.n = 0
        self.logged = False

    def feed(self, columns: Mapping[str, np.ndarray]) -> None:
        """Adds the next rows (``t`` and the ``env.*`` columns, where the plant logs them)."""
        t = np.asarray(columns["t"])
        if not len(t):
            return
        if self.n == 0:
            self.logged = "env.broached" in columns
            self.t0 = float(t[0])
        if self.n <= 1 and self.n + len(t) > 1:
            self.t1 = float(t[1 - self.n])
        self.n += len(t)
        if not self.logged:
            return
        for name in environment.EVENTS:
            on = np.asarray(columns[f"env.{name}"]) > 0.5
            self.on[name] += int(np.count_nonzero(on))
            if name not in self.first and on.any():
                self.first[name] = float(t[np.argmax(on)])
        self.max_eta = metrics_lib.max_so_far(self.max_eta, float(np.max(np.abs(columns["env.eta"]))))

    def result(self) -> dict[str, float]:
        """The event metrics of the rows fed so far (empty without ``env.*`` columns)."""
        if not self.logged:
            return {}
        dt = self.t1 - self.t0 if self.n > 1 else 0.0
        out: dict[str, float] = {}
        for name in environment.EVENTS:
            out[f"env.{name}_time"] = float(self.on[name] * dt)
            out[f"env.{name}_first_t"] = self.first.get(name, math.nan)
        out["env.max_abs_eta"] = self.max_eta if self.max_eta is not None else math.nan
        return out


class NonfiniteStream:
    """The (column, time) of the first non-finite value of the state and the applied command.

    The first column of :data:`CHECKED` with a non-finite value, at its first such row (as a check
    of the whole columns reports it).
    """

    def __init__(self) -> None:
        self.first: dict[str, float | None] = {}

    def feed(self, columns: Mapping[str, np.ndarray]) -> None:
        """Adds the next rows."""
        t = columns.get("t")
        looked = [c for n in CHECKED if n not in self.first and (c := columns.get(n)) is not None]
        if looked and np.isfinite(np.concatenate(looked)).all():  # the usual case: one check
            return
        for name in CHECKED:
            col = columns.get(name)
            if name in self.first or col is None or not len(col):
                continue
            bad = ~np.isfinite(col)
            if bad.any():
                i = int(np.argmax(bad))
                self.first[name] = float(t[i]) if t is not None else None

    def result(self) -> tuple[str, float | None] | None:
        """(column, time [s]) of the first non-finite value, or None."""
        for name in CHECKED:
            if name in self.first:
                return name, self.first[name]
        return None


class RunStream:
    """Everything a run's summary needs from its columns, fed chunk by chunk.

    Args:
        settings: the run's resolved scenario (verdict thresholds; the vehicle for the diagnostics).
        fin_limit: the plant's stern-plane limit [rad] (for the saturation fraction).
        diagnose: add the ``diag.*`` columns to each chunk (the 6-DOF plant's runs).
    """

    def __init__(self, settings: Mapping[str, Any], fin_limit: float | None, diagnose: bool):
        self.metrics = metrics_lib.MetricsStream(fin_limit)
        self.facts = verdict.FactsStream(settings)
        self.events = EventsStream()
        self.nonfinite = NonfiniteStream()
        self.diagnostics = diagnostics.DiagnosticsStream(settings) if diagnose else None

    @property
    def rows(self) -> int:
        """The rows fed so far."""
        return self.metrics.n

    def feed(self, columns: MutableMapping[str, np.ndarray]) -> MutableMapping[str, np.ndarray]:
        """Adds the next chunk of rows: the ``diag.*`` columns added to it in place; returns it."""
        if self.diagnostics is not None:
            self.diagnostics.add(columns)
        self.metrics.feed(columns)
        self.facts.feed(columns)
        self.events.feed(columns)
        self.nonfinite.feed(columns)
        return columns

    def result(self) -> dict[str, float]:
        """The run's metrics (:func:`~auv_env.task.metrics.compute_metrics`'s and the sea events')."""
        return {**self.metrics.result(), **self.events.result()}


__all__ = ["CHECKED", "EventsStream", "NonfiniteStream", "RunStream"]
