"""Inputs that do not depend on the state, tabulated for a whole run: references and disturbances.

The runner and the batch engine sample references and disturbances before the loop, with the
arithmetic and, for sources they do not know, the call sequence of the one-run runner, so the
numbers are the same bit for bit: at t_k = k T (T the control period) for the log, then at
t_k + j dt for each physics step j of the period.
"""

from __future__ import annotations

import math

import numpy as np

from auv_env.sim import references as ref_lib
from auv_env.sim.disturbances import (
    ConstantCurrent,
    ConstantMoment,
    DisturbanceSource,
    DisturbanceSum,
    PitchMoment,
)
from controllers import batched


def tabulate_known(src: DisturbanceSource, t: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """(D_out, current (..., 3)) of a deterministic source at the times ``t``, as its ``at`` computes them."""
    if isinstance(src, PitchMoment):
        d = np.zeros(t.shape)
        inside = (src.t_start <= t) & (t < src.t_end)
        tt = t[inside]
        if not tt.size:  # no time inside the window (a run that ends before it)
            return d, np.zeros((*t.shape, 3))
        # each kind's terms in one C loop (the same element-wise libm calls), summed in term order
        values: dict[int, np.ndarray] = {}
        for kind, fn in (("sin", math.sin), ("cos", math.cos)):
            at = [i for i, h in enumerate(src.terms) if h.kind == kind]
            if at:
                x = [2.0 * math.pi * tt / src.terms[i].period + src.terms[i].phase for i in at]
                f = batched.libm(fn, np.concatenate(x)).reshape(len(at), tt.size)
                values.update(zip(at, f, strict=True))
        total = np.zeros(tt.shape)
        for i, h in enumerate(src.terms):
            total = total + h.amplitude * values[i]
        d[inside] = src.scale * total
        return d, np.zeros((*t.shape, 3))
    if isinstance(src, ConstantMoment):
        inside = (src.t_start <= t) & (t < src.t_end)
        return np.where(inside, float(src.d_out), 0.0), np.zeros((*t.shape, 3))
    if isinstance(src, ConstantCurrent):
        cur = np.empty((*t.shape, 3))
        cur[...] = [float(v) for v in src.ned]
        return np.zeros(t.shape), cur
    if isinstance(src, DisturbanceSum):
        d, cur = np.zeros(t.shape), np.zeros((*t.shape, 3))
        for part in src.parts:
            sub = tabulate_known(part, t)
            if sub is None:
                return None
            d, cur = d + sub[0], cur + sub[1]
        return d, cur
    return None


def tabulate_disturbance(
    src: DisturbanceSource | None,
    rng: np.random.Generator | None,
    n: int,
    period: float,
    dt: float,
    steps: int,
    start: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """A run's disturbance: (logged (n, 4), per physics step (n, steps, 4)); columns D_out, current NED.

    The source is reset with ``rng`` and sampled as the one-run runner samples it: at t_k = k period
    for the log, then at t_k + j dt for each physics step. Deterministic sources are evaluated as
    arrays (same arithmetic); any other is called in that same order. ``start``: the first sample
    k of these n (a run tabulated in consecutive pieces, the first with ``start = 0``; the source is
    reset only there, ``rng`` may be None for the others): the same numbers as in one piece.
    """
    logged, per_step = np.zeros((n, 4)), np.zeros((n, steps, 4))
    if src is None:
        return logged, per_step
    if start == 0:
        src.reset(rng)
    tk = np.arange(start, start + n) * period
    times = tk[:, None] + np.arange(steps)[None, :] * dt
    known = tabulate_known(src, np.concatenate([tk[:, None], times], axis=1))
    if known is not None:
        d, cur = known
        logged[:, 0], logged[:, 1:] = d[:, 0], cur[:, 0]
        per_step[:, :, 0], per_step[:, :, 1:] = d[:, 1:], cur[:, 1:]
        return logged, per_step
    for k in range(n):
        t = (start + k) * period
        x = src.at(t)
        logged[k] = (x.d_out, *x.current_ned)
        for j in range(steps):
            x = src.at(t + j * dt)
            per_step[k, j] = (x.d_out, *x.current_ned)
    return logged, per_step


def tabulate_signal(sig: ref_lib.Signal, n: int, period: float, start: int = 0) -> np.ndarray:
    """(n, 4): value and three derivatives of a reference at t_k = k period, k = start .. start + n - 1."""
    out = np.empty((n, 4))
    for k in range(n):
        r = sig.at((start + k) * period)
        out[k] = (r.value, r.d1, r.d2, r.d3)
    return out
