"""Reports of results: PNG figures and a markdown metrics table, for one run or a sweep.

Figures are drawn with matplotlib's Agg canvas on :class:`matplotlib.figure.Figure` objects (no
pyplot, no process-wide figure state). Depth axes point down (NED: depth positive down); angles
are shown in degrees, as this is human-facing output; the files themselves keep SI units and rad.
"""

from __future__ import annotations

import math
import pathlib
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from auv_env.core import columns
from auv_env.core.files import atomic_write_bytes
from auv_env.core.jsonvalues import from_json_float
from auv_env.core.vehicle import vehicle_of
from auv_env.runs import outputs
from auv_env.scenario.resolve import lookup_field
from auv_env.task import verdict as verdict_lib
from auv_env.task.metrics import METRIC_UNITS
from auv_env.views import plotting
from auv_env.views.render import water_levels

#: metrics shown in a sweep's table
HEADLINE = (
    "rms_depth_error",
    "max_depth_error",
    "max_abs_delta_s",
    "saturation_fraction",
    "chattering_index",
)
#: at most this many runs are overlaid in a sweep's depth figure
MAX_OVERLAID = 40


class ReportError(ValueError):
    """The folder holds neither a run nor a sweep."""


def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, float | np.floating):
        v = float(value)
        if math.isnan(v):
            return "-"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return f"{v:.4g}"
    return str(value)


def _one_line(text: Any) -> str:
    return " ".join(str(text).split())


def _find(cols: Mapping[str, np.ndarray], suffix: str) -> str | None:
    for k in cols:
        if k.startswith("ctrl.") and k.split(".")[-1] == suffix:
            return k
    return None


# ------------------------------------------------------------------------------------------
# one run


def run_limits(settings: Mapping[str, Any] | None) -> dict[str, Any]:
    """What a run's figures draw besides its data, from its resolved scenario.

    Returns:
        ``fin_limit`` [rad] (inf: unlimited) and ``thrust`` (min, max) [N] of the scenario's
        vehicle (``plant.vehicle``) with its ``actuators`` and ``plant.overrides``,
        ``d_out_window`` (t_start, t_end) [s] or None, and the ``surface`` and ``floor`` depths [m]
        the scenario simulates (None where it has none: see
        :func:`auv_env.views.render.water_levels`).
    """
    settings = settings or {}
    vehicle = vehicle_of(settings)
    fin = float(vehicle.fin_limit)
    thrust = tuple(float(v) for v in vehicle.thrust_limits)
    d = settings.get("disturbance", {}).get("d_out", {}) or {}
    window = None
    if d.get("kind", "none") != "none" and "t_start" in d:
        window = (from_json_float(d["t_start"]), from_json_float(d.get("t_end", math.inf)))
    return {"fin_limit": fin, "thrust": thrust, "d_out_window": window, **water_levels(settings or None)}


def _fin_band(limit: float, applied: np.ndarray) -> tuple[float, float] | None:
    """The fin axis: the limit band (1.3x) when finite, else the applied angle's quantiles."""
    if math.isfinite(limit):
        return -1.3 * limit, 1.3 * limit
    return plotting.quantile_band([applied])


def _legend(ax: Any) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="lower right", fontsize=7, ncol=4)


def run_figure_set(
    cols: Mapping[str, np.ndarray], settings: Mapping[str, Any] | None, title: str
) -> dict[str, Any]:
    """The figures of one run (name -> matplotlib Figure), each axis at its signal's physical range.

    ``depth``: depth and reference (down, surface and sea floor), depth error, stern plane;
    ``pitch``: w, theta, q; ``disturbance``: D_out and the controller's estimate at D_out's scale;
    ``actuators``: delta_s, delta_r, thrust, applied and commanded, with their limits;
    ``heading_speed`` (when they vary): psi (unwrapped) and u with their references. Angles in rad
    (degrees on the right-hand axis). Samples off an axis's range are named on it (see
    :func:`auv_env.views.plotting.clip_axis`).
    """
    lim = run_limits(settings)
    t = np.asarray(cols["t"], dtype=float)
    figs: dict[str, Any] = {}
    window = lim["d_out_window"] if np.any(np.asarray(cols["d_out"]) != 0) else None

    def shade(ax: Any) -> None:
        if window is not None:
            plotting.shade(ax, window[0], min(window[1], float(t[-1])), "D_out acts")

    fig, ax = plotting.figure(3)
    ax = ax[:, 0]
    ax[0].plot(t, cols["z_ref"], "k--", lw=1, label="z_ref")
    ax[0].plot(t, cols["z"], "C0", lw=1.4, label="z")
    plotting.depth_axis(ax[0], t, {"z": cols["z"], "z_ref": cols["z_ref"]}, lim["floor"], lim["surface"])
    ax[0].set_ylabel("depth z [m] (down)")
    ax[0].set_title(title, fontsize=10)
    e = np.asarray(cols["z"], dtype=float) - np.asarray(cols["z_ref"], dtype=float)
    shade(ax[1])
    ax[1].plot(t, e, "C3", lw=1.0)
    ax[1].axhline(0.0, color="0.5", lw=0.6)
    plotting.clip_axis(ax[1], t, {"z - z_ref": e}, "m", include=(0.0,))
    ax[1].set_ylabel("z - z_ref [m]")
    ax[2].plot(t, cols["delta_s_cmd"], "C1", lw=0.8, alpha=0.8, label="commanded")
    ax[2].plot(t, cols["delta_s"], "C0", lw=1.2, label="applied")
    plotting.limit_lines(ax[2], -lim["fin_limit"], lim["fin_limit"], "fin limit")
    plotting.clip_axis(
        ax[2],
        t,
        {"delta_s_cmd": cols["delta_s_cmd"], "delta_s": cols["delta_s"]},
        "rad",
        band=_fin_band(lim["fin_limit"], cols["delta_s"]),
    )
    plotting.degrees_twin(ax[2])
    ax[2].set_ylabel("stern plane [rad]")
    ax[2].set_xlabel("t [s]")
    for a in ax:
        _legend(a)
        a.grid(alpha=0.3)
    figs["depth"] = fig

    fig, ax = plotting.figure(3)
    ax = ax[:, 0]
    for a, name in zip(ax, ("w", "theta", "q")):
        a.plot(t, cols[name], lw=1.2)
        plotting.clip_axis(a, t, {name: cols[name]}, columns.unit(name), include=(0.0,))
        a.set_ylabel(columns.lookup(name).plot_label)
        a.grid(alpha=0.3)
    plotting.degrees_twin(ax[1])
    plotting.degrees_twin(ax[2])
    ax[2].set_xlabel("t [s]")
    ax[0].set_title(f"{title}: heave, pitch and pitch rate", fontsize=10)
    figs["pitch"] = fig

    est = _find(cols, "D_out_hat")
    if np.any(np.asarray(cols["d_out"]) != 0) or est:
        fig, ax = plotting.figure(1, height=2.8)
        ax = ax[0, 0]
        shade(ax)
        ax.plot(t, cols["d_out"], "k", lw=1.2, label="D_out applied")
        series = {"D_out": cols["d_out"]}
        if est:
            ax.plot(t, cols[est], "C1", lw=1.0, label="D_out_hat (estimate)")
            series["D_out_hat"] = cols[est]
        applied = np.asarray(cols["d_out"], dtype=float)
        band = (float(np.nanmin(applied)), float(np.nanmax(applied))) if np.any(applied != 0) else None
        plotting.clip_axis(ax, t, series, "N m", band=band, include=(0.0,))
        ax.set_ylabel("pitch moment [N m]")
        ax.set_xlabel("t [s]")
        ax.set_title(f"{title}: D_out and its estimate, at D_out's scale", fontsize=10)
        _legend(ax)
        ax.grid(alpha=0.3)
        figs["disturbance"] = fig

    fig, ax = plotting.figure(3)
    ax = ax[:, 0]
    rows = (
        ("delta_s", (-lim["fin_limit"], lim["fin_limit"]), "fin limit"),
        ("delta_r", (-lim["fin_limit"], lim["fin_limit"]), "fin limit"),
        ("thrust", lim["thrust"], "thrust limits"),
    )
    for a, (name, (lo, hi), what) in zip(ax, rows):
        unit = columns.unit(name)
        a.plot(t, cols[f"{name}_cmd"], "C1", lw=0.8, alpha=0.8, label="commanded")
        a.plot(t, cols[name], "C0", lw=1.2, label="applied")
        plotting.limit_lines(a, lo, hi, what)
        if name == "thrust":
            band = (lo, hi) if math.isfinite(lo) and math.isfinite(hi) else None
        else:
            band = _fin_band(hi, cols[name])
        plotting.clip_axis(a, t, {f"{name}_cmd": cols[f"{name}_cmd"], name: cols[name]}, unit, band=band)
        a.set_ylabel(f"{name} [{unit}]")
        a.grid(alpha=0.3)
        _legend(a)
    plotting.degrees_twin(ax[0])
    plotting.degrees_twin(ax[1])
    ax[0].set_title(f"{title}: actuators, applied and commanded", fontsize=10)
    ax[2].set_xlabel("t [s]")
    figs["actuators"] = fig

    if np.ptp(cols["psi"]) > 1e-9 or np.ptp(cols["u"]) > 1e-9:
        fig, ax = plotting.figure(2)
        ax = ax[:, 0]
        psi, psi_ref = plotting.unwrap(cols["psi"]), plotting.unwrap(cols["psi_ref"])
        ax[0].plot(t, psi_ref, "k--", lw=1, label="psi_ref")
        ax[0].plot(t, psi, lw=1.2, label="psi (unwrapped)")
        plotting.clip_axis(ax[0], t, {"psi": psi, "psi_ref": psi_ref}, "rad")
        plotting.degrees_twin(ax[0])
        ax[0].set_ylabel("heading [rad]")
        ax[1].plot(t, cols["u_ref"], "k--", lw=1, label="u_ref")
        ax[1].plot(t, cols["u"], lw=1.2, label="u")
        plotting.clip_axis(ax[1], t, {"u": cols["u"], "u_ref": cols["u_ref"]}, "m/s", include=(0.0,))
        ax[1].set_ylabel("surge u [m/s]")
        ax[1].set_xlabel("t [s]")
        ax[0].set_title(f"{title}: heading and speed", fontsize=10)
        for a in ax:
            _legend(a)
            a.grid(alpha=0.3)
        figs["heading_speed"] = fig
    return figs


def run_figures(
    cols: Mapping[str, np.ndarray], out: pathlib.Path, title: str, settings: Mapping[str, Any] | None = None
) -> list[pathlib.Path]:
    """Draws the figures of one run (:func:`run_figure_set`) as ``out/<name>.png``."""
    figs = run_figure_set(cols, settings, title)
    return [plotting.save(fig, out / f"{name}.png") for name, fig in figs.items()]


def _metrics_table(metrics: Mapping[str, Any]) -> list[str]:
    lines = ["| metric | value | unit |", "|---|---:|---|"]
    for k, v in metrics.items():
        lines.append(
            f"| {k} | {_fmt(from_json_float(v) if not isinstance(v, str) else v)} | "
            f"{METRIC_UNITS.get(k, '')} |"
        )
    return lines


def _verdict_reason(run_folder: pathlib.Path, s: Mapping[str, Any], verdict: str) -> str:

    if verdict == "diverged" or not (run_folder / outputs.TIMESERIES).exists():
        return ""
    cols = outputs.read_timeseries(run_folder)
    return f" ({verdict_lib.reason(verdict, cols, s.get('settings'))})"


def run_report(run_folder: pathlib.Path, out: pathlib.Path) -> pathlib.Path:
    """Writes the report of one run folder into ``out``; returns the path of its report.md."""
    s = outputs.read_summary(run_folder)
    if s is None:
        raise ReportError(f"{run_folder}: no complete run (summary.json missing or without status)")
    lines = [f"# Run {s['run_id']}", ""]
    settings = s.get("settings", {})
    if settings.get("description"):
        lines += [settings["description"], ""]
    lines += _overrides_lines([s])
    status = s["status"]
    if status != "ok":
        at = s.get("failed_at")
        lines += [
            f"**Status: failed**{f' at t = {at:.6g} s' if isinstance(at, float) else ''}: "
            f"{_one_line(s.get('error'))}",
            "",
        ]
    else:
        lines += ["Status: ok (the run completed)", ""]
    verdict = s.get("verdict") or ("controlled" if status == "ok" else "diverged")
    lines += [f"**Verdict: {verdict}**{_verdict_reason(run_folder, s, verdict)}", ""]
    lines += [f"- flag: {f}" for f in s.get("flags", ())] + ([""] if s.get("flags") else [])
    plant = settings.get("plant", {})
    ctrl = settings.get("controller", {})
    names = ctrl.get("name")
    if names == "composite":
        names = ", ".join(f"{r}: {ctrl[r]['name']}" for r in ("depth", "heading", "speed") if r in ctrl)
    lines += [
        f"- scenario: `{s.get('source')}` ({s.get('scenario')})",
        f"- plant: {plant.get('kind')}, timestep {plant.get('timestep')} s; fin limit "
        f"{settings.get('actuators', {}).get('fin_limit')} rad",
        f"- controller: {names}",
        f"- duration {settings.get('duration')} s, seed {s.get('seed')}, wall time "
        f"{_fmt(s.get('wall_time_s'))} s, {_fmt(s.get('real_time_factor'))}x real time",
        "- versions: " + ", ".join(f"{k} {v}" for k, v in s.get("versions", {}).items()),
    ]
    if s.get("swept"):
        lines.append("- swept: " + ", ".join(f"`{k}` = {_fmt(v)}" for k, v in s["swept"].items()))
    lines += ["", "## Metrics", ""] + _metrics_table(s.get("metrics", {}))
    ts = run_folder / outputs.TIMESERIES
    if ts.exists():
        cols = outputs.read_timeseries(run_folder)
        if len(cols.get("t", [])):
            figs = run_figures(cols, out, s["run_id"], settings)
            lines += ["", "## Figures", ""]
            lines += [f"![{p.stem}]({p.relative_to(out).as_posix()})" for p in figs]
    path = out / "report.md"
    atomic_write_bytes(path, ("\n".join(lines) + "\n").encode())
    return path


# ------------------------------------------------------------------------------------------
# a sweep


def _sweep_columns(folder: pathlib.Path) -> tuple[dict[str, Any], list[str], list[dict[str, Any]]]:
    summaries = []
    for d in sorted(p for p in folder.iterdir() if p.is_dir()):
        s = outputs.read_summary(d)
        if s is not None:
            summaries.append(s)
    if (folder / outputs.SWEEP_SUMMARY).exists():
        # the sweep's own order (grid order, then draws); runs it does not list go last
        order = {rid: i for i, rid in enumerate(outputs.read_sweep_summary(folder)["run_id"])}
        summaries.sort(key=lambda s: order.get(s["run_id"], len(order)))
    swept: list[str] = []
    for s in summaries:
        for k in s.get("swept", {}):
            if k not in swept:
                swept.append(k)
    return outputs.sweep_rows(summaries, swept), swept, summaries


def swept_unit(key: str, settings: Mapping[str, Any] | None = None) -> str:
    """The unit of a swept key path (from the scenario schema); "" if it has none or is unknown."""
    try:
        return lookup_field(key, settings).unit
    except (KeyError, TypeError, ValueError):
        try:
            return lookup_field(key, None).unit
        except (KeyError, TypeError, ValueError):
            return ""


def _key_label(key: str, settings: Mapping[str, Any] | None) -> str:
    unit = swept_unit(key, settings)
    return f"{key} [{unit}]" if unit else key


#: marker per verdict in sweep figures
_MARKERS = {"controlled": "o", "lost": "^", "surfaced": "s", "diverged": "x"}
#: colour per verdict in sweep figures
VERDICT_COLOURS = {"controlled": "C0", "lost": "C1", "surfaced": "C4", "diverged": "C3"}
#: a sweep whose other swept values make more colour keys than this is drawn by verdict only
MAX_COLOUR_KEYS = 10
#: how many worst runs a sweep's report names
WORST_RUNS = 5
#: the metric that ranks the worst runs (diverged runs, which have none, rank first)
WORST_BY = "max_depth_error"


def _verdicts(cols: Mapping[str, Sequence[Any]]) -> list[str]:
    return list(cols.get("verdict", ["controlled" if st == "ok" else "diverged" for st in cols["status"]]))


def _marker_size(n: int) -> float:
    """Marker size [pt] for n points: readable at 8, not a blot at 1,000."""
    return 6.0 if n <= 64 else max(2.5, 6.0 * math.sqrt(64.0 / n))


def _verdict_handles(verdicts: Sequence[str], lines: bool = False) -> list[Any]:
    """Legend entries of the verdicts present, with their counts: ``lost (6)``."""
    from matplotlib.lines import Line2D

    return [
        Line2D(
            [],
            [],
            ls="-" if lines else "",
            marker=None if lines else _MARKERS[v],
            color=VERDICT_COLOURS[v],
            label=f"{v} ({sum(1 for x in verdicts if x == v)})",
        )
        for v in _MARKERS
        if v in verdicts
    ]


def _scatter_by_verdict(a: Any, x: np.ndarray, y: np.ndarray, verdicts: Sequence[str]) -> None:
    """Points coloured and shaped by verdict; runs without a value (diverged) at the axis bottom."""
    finite = y[np.isfinite(y)]
    bottom = float(finite.min()) if finite.size else 0.0
    yy = np.where(np.isfinite(y), y, bottom)
    v = np.asarray(verdicts)
    ms = _marker_size(len(x))
    for name in _MARKERS:
        k = v == name
        if k.any():
            a.scatter(
                x[k],
                yy[k],
                s=ms**2,
                marker=_MARKERS[name],
                c=VERDICT_COLOURS[name],
                alpha=0.85 if len(x) <= 64 else 0.6,
                linewidths=1.0 if _MARKERS[name] == "x" else 0.0,
                zorder=3 if name != "controlled" else 2,
            )


def sweep_figure_set(
    cols: Mapping[str, Sequence[Any]],
    swept: Sequence[str],
    summaries: Sequence[Mapping[str, Any]],
    folder: pathlib.Path,
) -> dict[str, Any]:
    """The figures of a sweep (file stem -> matplotlib Figure).

    * ``metrics_vs_<key>``: each headline metric against each numeric swept key (with its unit),
      shaped by the run's verdict. A grid of a few factors is coloured by the other swept keys'
      values (so its points do not merge); a sweep with more than :data:`MAX_COLOUR_KEYS` such
      values, or one per run (a Monte Carlo), is coloured by verdict, with one legend of the
      verdict counts. Diverged
      runs, which have no metrics, are drawn at the axis bottom.
    * ``metric_distributions``: each headline metric's histogram over the runs, stacked by verdict.
    * ``verdict_counts``: the runs per verdict.
    * ``depth_error_runs``: the depth error of up to :data:`MAX_OVERLAID` runs (the worst first),
      coloured by verdict.
    """
    figs: dict[str, Any] = {}
    settings = summaries[0].get("settings") if summaries else None
    title = _sweep_title(summaries, folder)
    verdicts = _verdicts(cols)
    n = len(verdicts)
    metrics = [m for m in HEADLINE if m in cols]
    numeric = [k for k in swept if all(isinstance(v, float | int) for v in cols[k]) and len(set(cols[k])) > 1]
    varying = [k for k in swept if len({str(v) for v in cols[k]}) > 1]
    for key in numeric:
        x = np.asarray(cols[key], dtype=float)
        others = [k for k in varying if k != key]
        combo = [", ".join(f"{k.rsplit('.', 1)[-1]}={_fmt(cols[k][i])}" for k in others) for i in range(n)]
        colours, legend = plotting.colour_key(combo)
        # one colour per run (every draw its own values) or too many keys: the colours would tell nothing
        by_verdict = not others or len(legend) > MAX_COLOUR_KEYS or len(legend) == n
        fig, ax = plotting.figure(len(metrics), height=1.8)
        ax = ax[:, 0]
        for a, m in zip(ax, metrics):
            y = np.asarray(cols[m], dtype=float)
            if by_verdict:
                _scatter_by_verdict(a, x, y, verdicts)
            else:
                finite = y[np.isfinite(y)]
                bottom = float(finite.min()) if finite.size else 0.0
                for i in range(n):
                    v = verdicts[i]
                    a.plot(
                        x[i],
                        y[i] if np.isfinite(y[i]) else bottom,
                        _MARKERS.get(v, "o"),
                        ms=5,
                        color=colours[i],
                        mfc="none" if v != "controlled" else colours[i],
                    )
            a.set_ylabel(f"{m}\n[{METRIC_UNITS.get(m, '')}]", fontsize=8)
            a.grid(alpha=0.3)
        from matplotlib.lines import Line2D

        if by_verdict:
            handles = _verdict_handles(verdicts)
        else:
            handles = [Line2D([], [], ls="", marker="o", color=c, label=lab) for lab, c in legend.items()]
            handles += [
                Line2D([], [], ls="", marker=_MARKERS[v], color="0.3", mfc="none", label=v)
                for v in _MARKERS
                if v in verdicts
            ]
        if by_verdict:  # below the axes, off the data
            fig.legend(handles=handles, loc="outside lower center", fontsize=7, ncol=4, frameon=False)
        else:
            ax[0].legend(
                handles=handles, loc="upper right", fontsize=7, ncol=min(4, len(handles)), framealpha=0.8
            )
        ax[-1].set_xlabel(_key_label(key, settings))
        ax[0].set_title(f"{title}: metrics against {key} ({n} runs)", fontsize=10)
        safe = key.replace(".", "_").replace("[", "_").replace("]", "")
        figs[f"metrics_vs_{safe}"] = fig
    if metrics and n:
        figs["metric_distributions"] = _distributions(cols, metrics, verdicts, title)
        figs["verdict_counts"] = _verdict_counts(verdicts, title)
    depth = _depth_error_figure(summaries, folder, title, verdicts, cols)
    if depth is not None:
        figs["depth_error_runs"] = depth
    return figs


def _distributions(
    cols: Mapping[str, Sequence[Any]], metrics: Sequence[str], verdicts: Sequence[str], title: str
) -> Any:
    """Each metric's histogram over the runs that have it, stacked by verdict."""
    from matplotlib.ticker import MaxNLocator  # matplotlib loads only to draw (as plotting.figure)

    n = len(verdicts)
    rows = len(metrics)
    fig, ax = plotting.figure(rows, height=1.6, sharex=False)
    ax = ax[:, 0]
    bins = int(min(40, max(6, round(math.sqrt(n) * 1.5))))
    for a, m in zip(ax, metrics):
        y = np.asarray(cols[m], dtype=float)
        ok = np.isfinite(y)
        names = [v for v in _MARKERS if any(ok[i] and verdicts[i] == v for i in range(n))]
        if not names:
            a.text(0.5, 0.5, "no run has this metric", transform=a.transAxes, ha="center", fontsize=8)
            a.set_yticks([])
        else:
            lo, hi = float(y[ok].min()), float(y[ok].max())
            if hi > lo:
                edges = np.linspace(lo, hi, bins + 1)
            else:  # every run the same value: one bar at it, and the value said
                half = 0.02 * max(abs(lo), 1e-9)
                edges = np.array([lo - half, lo + half])
                a.set_xlim(lo - 25 * half, lo + 25 * half)
                a.text(0.01, 0.9, f"every run: {_fmt(lo)}", transform=a.transAxes, fontsize=7, va="top")
            data = [y[ok & (np.asarray(verdicts) == v)] for v in names]
            a.hist(data, bins=edges, stacked=True, color=[VERDICT_COLOURS[v] for v in names], label=names)
            a.yaxis.set_major_locator(MaxNLocator(nbins=4, integer=True))
            a.set_ylabel("runs", fontsize=8)
        missing = int(np.sum(~ok))
        note = f" ({missing} runs without a value)" if missing else ""
        a.set_xlabel(f"{m} [{METRIC_UNITS.get(m, '')}]{note}", fontsize=8)
        a.grid(alpha=0.3)
    fig.legend(
        handles=_verdict_handles(verdicts), loc="outside lower center", fontsize=7, ncol=4, frameon=False
    )
    ax[0].set_title(f"{title}: distribution of each metric over {n} runs", fontsize=10)
    return fig


def _verdict_counts(verdicts: Sequence[str], title: str) -> Any:
    """Runs per verdict, as bars with their counts."""
    fig, ax = plotting.figure(1, height=2.0)
    a = ax[0, 0]
    counts = [sum(1 for v in verdicts if v == name) for name in _MARKERS]
    bars = a.barh(list(_MARKERS), counts, color=[VERDICT_COLOURS[v] for v in _MARKERS])
    a.bar_label(bars, labels=[str(c) for c in counts], padding=3, fontsize=8)
    a.invert_yaxis()
    a.set_xlim(0, max(counts + [1]) * 1.15)
    a.set_xlabel("runs")
    a.grid(alpha=0.3, axis="x")
    a.set_title(f"{title}: verdicts of {len(verdicts)} runs", fontsize=10)
    return fig


def worst_runs(cols: Mapping[str, Sequence[Any]], k: int = WORST_RUNS) -> list[int]:
    """Indices of the ``k`` worst runs: diverged first, then by :data:`WORST_BY`, largest first."""
    verdicts = _verdicts(cols)
    rank = {v: i for i, v in enumerate(reversed(verdict_lib.VERDICTS))}  # diverged 0, ..., controlled 3
    score = np.asarray(cols.get(WORST_BY, [math.nan] * len(verdicts)), dtype=float)

    def key(i: int) -> tuple[float, float]:
        s = score[i] if np.isfinite(score[i]) else math.inf
        return (rank.get(verdicts[i], 0), -s)

    order = sorted(range(len(verdicts)), key=key)
    return order[:k]


def _depth_error_figure(
    summaries: Sequence[Mapping[str, Any]],
    folder: pathlib.Path,
    title: str,
    verdicts: Sequence[str],
    cols: Mapping[str, Sequence[Any]],
) -> Any:
    """The depth error of up to :data:`MAX_OVERLAID` runs (the worst first), coloured by verdict."""
    from matplotlib.lines import Line2D  # matplotlib loads only to draw (as plotting.figure)

    worst = worst_runs(cols, min(10, MAX_OVERLAID))
    order = worst + [i for i in range(len(summaries)) if i not in worst]
    fig, ax = plotting.figure(1, height=3.0)
    ax = ax[0, 0]
    shown: list[int] = []
    t_all: list[np.ndarray] = []
    e_all: list[np.ndarray] = []
    for i in order:
        if len(shown) >= MAX_OVERLAID:
            break
        d = folder / summaries[i]["run_id"]
        if not (d / outputs.TIMESERIES).exists():
            continue
        c = outputs.read_timeseries(d)
        if not len(c.get("t", [])):
            continue
        e = c["z"] - c["z_ref"]
        v = verdicts[i]
        ax.plot(
            c["t"],
            e,
            lw=0.8,
            alpha=0.7,
            color=VERDICT_COLOURS.get(v, "C0"),
            zorder=3 if v != "controlled" else 2,
        )
        t_all.append(c["t"])
        e_all.append(e)
        shown.append(i)
    if not shown:
        return None
    plotting.clip_axis(ax, np.concatenate(t_all), {"z - z_ref": np.concatenate(e_all)}, "m", include=(0.0,))
    ax.set_ylabel("z - z_ref [m]")
    ax.set_xlabel("t [s]")
    of = (
        f"{len(shown)} of {len(summaries)} runs, the worst first"
        if len(shown) < len(summaries)
        else f"{len(shown)} runs"
    )
    ax.set_title(f"{title}: depth error of {of}", fontsize=10)
    th = verdict_lib.thresholds(summaries[shown[0]].get("settings"))
    limit = th["max_depth_error"]
    plotting.limit_lines(ax, -limit, limit, "")
    handles = _verdict_handles([verdicts[i] for i in shown], lines=True)
    label = f"+-{limit:g} m: lost beyond, t >= {th['t_start']:g} s"
    handles.append(Line2D([], [], color=plotting.LIMIT_COLOUR, ls="--", lw=0.8, label=label))
    ax.legend(handles=handles, loc="upper right", fontsize=7, ncol=5)
    ax.grid(alpha=0.3)
    return fig


def sweep_figures(
    cols: Mapping[str, Sequence[Any]],
    swept: Sequence[str],
    summaries: Sequence[Mapping[str, Any]],
    folder: pathlib.Path,
    out: pathlib.Path,
) -> list[pathlib.Path]:
    """Draws the figures of a sweep (:func:`sweep_figure_set`) as ``out/<name>.png``."""
    figs = sweep_figure_set(cols, swept, summaries, folder)
    return [plotting.save(fig, out / f"{name}.png") for name, fig in figs.items()]


def _overrides_lines(summaries: Sequence[Mapping[str, Any]]) -> list[str]:
    """What the command line changed (``--set``, ``--runs``), said under the file's description."""
    seen: dict[str, str] = {}
    for s in summaries:
        for k, v in (s.get("overrides") or {}).items():
            seen.setdefault(k, v)
    if not seen:
        return []
    text = "; ".join(f"`{v}`" for v in seen.values())
    return [f"Overridden on the command line (the description above is the file's): {text}.", ""]


def _worst_lines(
    cols: Mapping[str, Sequence[Any]], folder: pathlib.Path, metrics: Sequence[str]
) -> list[str]:
    """The worst runs (diverged first, then by :data:`WORST_BY`), each with the command that opens it."""
    n = len(cols["run_id"])
    if n < 2:
        return []
    worst = worst_runs(cols, min(WORST_RUNS, n))
    lines = [
        "",
        f"## Worst runs (diverged first, then by {WORST_BY})",
        "",
        f"| run_id | verdict | {WORST_BY} [{METRIC_UNITS.get(WORST_BY, '')}] | open it with |",
        "|---|---|---:|---|",
    ]
    for i in worst:
        rid = cols["run_id"][i]
        value = _fmt(cols[WORST_BY][i]) if WORST_BY in cols else "-"
        lines.append(f"| {rid} | {cols['verdict'][i]} | {value} | `auv report {folder / rid}` |")
    return lines


def _sweep_title(summaries: Sequence[Mapping[str, Any]], folder: pathlib.Path) -> str:
    """The scenario's name (what the sweep ran), or the folder's if the runs do not say."""
    names = sorted({str(s.get("scenario")) for s in summaries if s.get("scenario")})
    return ", ".join(names) if names else folder.name


def sweep_report(folder: pathlib.Path, out: pathlib.Path) -> pathlib.Path:
    """Writes the report of a sweep folder into ``out``; returns the path of its report.md."""
    cols, swept, summaries = _sweep_columns(folder)
    if not summaries:
        raise ReportError(f"{folder}: no run folders with a summary.json")
    n = len(summaries)
    failed = sum(1 for s in summaries if s["status"] != "ok")
    settings = summaries[0].get("settings", {})
    verdicts = cols["verdict"]
    lines = [f"# Sweep {_sweep_title(summaries, folder)}", ""]
    if settings.get("description"):
        lines += [settings["description"], ""]
    lines += _overrides_lines(summaries)
    lines += [
        f"Results in `{folder}`. {n} runs: {verdict_lib.counts_text(verdicts, failed)}.",
        "",
    ]
    metrics = [m for m in HEADLINE if m in cols]
    lines.append(
        "| run_id | status | verdict | "
        + " | ".join(f"`{k}` [{swept_unit(k, settings) or '-'}]" for k in swept)
        + " | "
        + " | ".join(f"{m} [{METRIC_UNITS.get(m, '')}]" for m in metrics)
        + " |"
    )
    lines.append("|---|---|---|" + "---:|" * (len(swept) + len(metrics)))
    for i in range(n):
        row = (
            [cols["run_id"][i], cols["status"][i], verdicts[i]]
            + [_fmt(cols[k][i]) for k in swept]
            + [_fmt(cols[m][i]) for m in metrics]
        )
        lines.append("| " + " | ".join(str(v) for v in row) + " |")
    lines += _worst_lines(cols, folder, metrics)
    flagged = [(s["run_id"], f) for s in summaries for f in s.get("flags", ()) if f.startswith("fin demand")]
    if flagged:
        lines += ["", "## Flags", ""] + [f"- `{rid}`: {f}" for rid, f in flagged[:WORST_RUNS]]
        if len(flagged) > WORST_RUNS:
            lines.append(f"- and {len(flagged) - WORST_RUNS} more runs with a fin demand above 90 deg")
    errors = [(s["run_id"], _one_line(s.get("error"))) for s in summaries if s["status"] != "ok"]
    if errors:
        lines += ["", "## Failed runs", ""] + [f"- `{rid}`: {err}" for rid, err in errors]
    ok_vals = {
        m: np.asarray([v for v, st in zip(cols[m], cols["status"]) if st == "ok"], dtype=float)
        for m in metrics
    }
    if any(len(v) for v in ok_vals.values()):
        lines += [
            "",
            "## Statistics over the runs that finished",
            "",
            "| metric | mean | std | min | max |",
            "|---|---:|---:|---:|---:|",
        ]
        for m, v in ok_vals.items():
            v = v[np.isfinite(v)]
            if len(v):
                lines.append(
                    f"| {m} [{METRIC_UNITS.get(m, '')}] | {_fmt(v.mean())} | {_fmt(v.std())} | "
                    f"{_fmt(v.min())} | {_fmt(v.max())} |"
                )
    figs = sweep_figures(cols, swept, summaries, folder, out)
    if figs:
        lines += ["", "## Figures", ""] + [f"![{p.stem}]({p.relative_to(out).as_posix()})" for p in figs]
    path = out / "report.md"
    atomic_write_bytes(path, ("\n".join(lines) + "\n").encode())
    return path


def write_report(folder: str | pathlib.Path, out: str | pathlib.Path | None = None) -> pathlib.Path:
    """The report of a run folder (holding summary.json) or a sweep folder (holding run folders).

    Args:
        folder: the results folder.
        out: where to write (default ``folder/report``).

    Returns:
        The path of report.md.

    Raises:
        ReportError: the folder holds neither.
    """
    folder = pathlib.Path(folder)
    dest = pathlib.Path(out) if out is not None else folder / "report"
    if (folder / outputs.SUMMARY).exists():
        return run_report(folder, dest)
    if any((p / outputs.SUMMARY).exists() for p in folder.iterdir() if p.is_dir()):
        return sweep_report(folder, dest)
    raise ReportError(f"{folder}: neither a run folder (summary.json) nor a sweep folder (run folders)")
