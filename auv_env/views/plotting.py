"""The plotting layer shared by every figure: ``auv report``, ``auv assumptions`` and ``studies/``.

Figures are matplotlib :class:`~matplotlib.figure.Figure` objects on the Agg canvas (no pyplot,
no process-wide figure state). The rules every figure follows:

* **An axis shows the signal's physical range, not its worst sample.** :func:`clip_axis` sets the
  y-range from a physical band (a fin limit, the applied D_out) or, without one, from the 0.5 %
  and 99.5 % quantiles of the data; whatever lies outside is *named on the figure*
  (``peak delta_s_cmd = 2.5e+06 rad at t = 100 s (off scale)``), never silently cut.
* **Limits are drawn** (:func:`limit_lines`): fin and thrust limits, thresholds.
* **Depth points down** (NED, :func:`depth_axis`), with the water surface and the sea floor drawn
  where the scenario has them and the axis reaches them ("unbounded water" where it has neither).
* **Angles are unwrapped** (:func:`unwrap`) so a heading crossing +-pi is a continuous line.
* **Units are SI and radians**, as in the metrics tables; an angle axis carries degrees on its
  right-hand side (:func:`degrees_twin`) for the reader.
* Colour keys a third factor (:func:`colour_key`).
"""

from __future__ import annotations

import math
import pathlib
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from auv_env.core.files import write_png

#: the fraction of samples a quantile-scaled axis may leave off scale at each end
QUANTILE = 0.005
#: the margin around a band or quantile range, as a fraction of its span
MARGIN = 0.12
#: colour of limit lines
LIMIT_COLOUR = "C3"


def figure(
    rows: int, cols: int = 1, height: float = 2.1, width: float = 9.0, sharex: bool = True
) -> tuple[Any, Any]:
    """A figure with a rows x cols grid of axes (a 2-D array), constrained layout, Agg canvas."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, 0.7 + height * rows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, sharex=sharex, squeeze=False)
    return fig, axes


def save(fig: Any, path: pathlib.Path, dpi: int = 110) -> pathlib.Path:
    """Writes the figure as a PNG (atomically, see :func:`auv_env.runs.write_png`)."""
    return write_png(fig, path, dpi=dpi)


def unwrap(angle: np.ndarray) -> np.ndarray:
    """An angle [rad] without the 2 pi jumps of a wrapped heading (NaN samples kept as NaN)."""
    a = np.asarray(angle, dtype=float).copy()
    ok = np.isfinite(a)
    a[ok] = np.unwrap(a[ok])
    return a


def _finite(values: Sequence[np.ndarray]) -> np.ndarray:
    parts = [np.asarray(v, dtype=float).ravel() for v in values]
    allv = np.concatenate(parts) if parts else np.empty(0)
    return allv[np.isfinite(allv)]


def quantile_band(values: Sequence[np.ndarray], q: float = QUANTILE) -> tuple[float, float] | None:
    """(low, high) quantiles q and 1 - q of all finite samples; None if there are none."""
    v = _finite(values)
    if not v.size:
        return None
    return float(np.quantile(v, q)), float(np.quantile(v, 1.0 - q))


def _fmt(v: float) -> str:
    return f"{v:.3g}"


def format_number(v: Any, digits: int = 3) -> str:
    """A number as figures and tables print it: ``digits`` significant digits, e-notation if tiny or huge.

    None and NaN print as ``-``, infinity as ``inf``, booleans as ``yes`` / ``no``.
    """
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    v = float(v)
    if math.isnan(v):
        return "-"
    if math.isinf(v):
        return "inf"
    if v != 0 and (abs(v) >= 1e4 or abs(v) < 1e-3):
        return f"{v:.{digits - 1}e}"
    return f"{v:.{digits}g}"


def clip_axis(
    ax: Any,
    t: np.ndarray,
    series: Mapping[str, np.ndarray],
    unit: str,
    band: tuple[float, float] | None = None,
    include: Sequence[float] = (),
    invert: bool = False,
) -> list[str]:
    """Sets the y-range of ``ax`` to a physical band and names every series that leaves it.

    Args:
        ax: the axes (the series are already drawn, or drawn later; only the range is set here).
        t: sample times [s] of the series.
        series: label -> values, in ``unit``.
        unit: the unit written in the off-scale note.
        band: (low, high) the axis must show; None: the quantiles of the data (:func:`quantile_band`).
        include: values the range must also reach (e.g. 0, a reference).
        invert: draw the axis pointing down (depth).

    Returns:
        The off-scale notes written on the axes (one per series that leaves the range).
    """
    if band is None:
        band = quantile_band(list(series.values())) or (-1.0, 1.0)
    lo, hi = min([band[0], *include]), max([band[1], *include])
    span = hi - lo
    if not span > 0:
        span = max(abs(hi), 1.0) * 0.1
        lo, hi = lo - span / 2, hi + span / 2
    lo, hi = lo - MARGIN * span, hi + MARGIN * span
    ax.set_ylim((hi, lo) if invert else (lo, hi))
    notes = []
    t = np.asarray(t, dtype=float)
    for label, y in series.items():
        y = np.asarray(y, dtype=float)
        ok = np.isfinite(y)
        if not ok.any():
            continue
        out = ok & ((y > hi) | (y < lo))
        if not out.any():
            continue
        k = int(np.argmax(np.where(ok, np.abs(y), -np.inf)))
        notes.append(f"peak {label} = {_fmt(y[k])} {unit} at t = {_fmt(t[k])} s (off scale)")
    if notes:
        ax.text(
            0.005,
            0.97,
            "\n".join(notes),
            transform=ax.transAxes,
            ha="left",
            va="top",
            fontsize=7,
            color="0.15",
            bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "0.6", "alpha": 0.85},
        )
    return notes


def limit_lines(ax: Any, low: float | None, high: float | None, label: str) -> None:
    """Dashed lines at finite limits (the legend gets ``label`` once)."""
    first = True
    for y in (low, high):
        if y is not None and math.isfinite(y):
            ax.axhline(y, color=LIMIT_COLOUR, ls="--", lw=0.8, label=label if first else None)
            first = False


def shade(ax: Any, t0: float, t1: float, label: str) -> None:
    """A grey band over t0 <= t < t1 [s] (e.g. where D_out acts)."""
    ax.axvspan(t0, t1, color="0.9", zorder=0, label=label)


def degrees_twin(ax: Any) -> Any:
    """A right-hand axis in degrees for an axis in radians."""
    sec = ax.secondary_yaxis("right", functions=(np.degrees, np.radians))
    sec.set_ylabel("[deg]", fontsize=7)
    sec.tick_params(labelsize=7)
    return sec


def depth_axis(
    ax: Any,
    t: np.ndarray,
    series: Mapping[str, np.ndarray],
    floor_depth: float | None = None,
    surface_depth: float | None = 0.0,
) -> list[str]:
    """Depth [m] pointing down, from the water surface (where there is one) to the data or the floor.

    The range is the data's (the surface included where there is one), cut at the sea floor and at
    one floor depth above the surface; a vehicle that leaves that is named as off scale. The surface
    and the floor are drawn as lines only where the scenario has them (``surface_depth`` and
    ``floor_depth`` None: it has none); with neither, the axis says ``unbounded water``.
    """
    band = quantile_band(list(series.values()), q=0.0) or (0.0, 1.0)
    lo, hi = band
    if surface_depth is not None:
        lo, hi = min(lo, surface_depth), max(hi, surface_depth)
    has_floor = floor_depth is not None and math.isfinite(floor_depth)
    if has_floor:
        hi = min(hi, floor_depth)
        lo = max(lo, -0.1 * floor_depth)
    notes = clip_axis(ax, t, series, "m", band=(lo, hi), invert=True)
    top, bottom = ax.get_ylim()[1], ax.get_ylim()[0]
    if surface_depth is not None:
        ax.axhline(surface_depth, color="C9", lw=1.0, label="surface")
    if has_floor and top <= floor_depth <= bottom:
        ax.axhline(floor_depth, color="0.45", lw=1.5, label="sea floor")
    if surface_depth is None and not has_floor:
        ax.text(
            0.995,
            0.97,
            "unbounded water",
            transform=ax.transAxes,
            ha="right",
            va="top",
            fontsize=7,
            color="0.35",
        )
    return notes


def colour_key(values: Sequence[Any]) -> tuple[list[Any], dict[Any, Any]]:
    """Colours for a factor: one per sample, and the legend's value -> colour."""
    uniq: list[Any] = []
    for v in values:
        if v not in uniq:
            uniq.append(v)
    table = {v: f"C{i % 10}" for i, v in enumerate(uniq)}
    return [table[v] for v in values], table


__all__ = [
    "clip_axis",
    "colour_key",
    "degrees_twin",
    "depth_axis",
    "figure",
    "format_number",
    "limit_lines",
    "quantile_band",
    "save",
    "shade",
    "unwrap",
]
