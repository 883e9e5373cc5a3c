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

from auv_env import outputs

#: units of the runner's metrics (see auv_env.metrics.compute_metrics)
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


def _figure(rows: int, height: float = 2.2) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 0.6 + height * rows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    return fig, axes


def _save(fig: Any, path: pathlib.Path) -> pathlib.Path:
    return outputs.write_png(fig, path, dpi=110)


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


def _deg(x: np.ndarray) -> np.ndarray:
    return np.degrees(np.asarray(x, dtype=float))


def _find(cols: Mapping[str, np.ndarray], suffix: str) -> str | None:
    for k in cols:
        if k.startswith("ctrl.") and k.split(".")[-1] == suffix:
            return k
    return None


# ------------------------------------------------------------------------------------------
# one run


def run_figures(cols: Mapping[str, np.ndarray], out: pathlib.Path, title: str) -> list[pathlib.Path]:
    """Draws the figures of one run.

    Depth and stern plane; w, theta, q; D_out and its estimate; actuators (applied and commanded);
    heading and speed (when they vary).
    """
    t = cols["t"]
    paths = []
    fig, ax = _figure(2)
    ax[0].plot(t, cols["z_ref"], "k--", lw=1, label="z_ref")
    ax[0].plot(t, cols["z"], lw=1.4, label="z")
    ax[0].invert_yaxis()
    ax[0].set_ylabel("depth [m]")
    ax[0].legend(loc="best", fontsize=8)
    ax[0].set_title(title, fontsize=10)
    ax[1].plot(t, _deg(cols["delta_s_cmd"]), lw=0.8, alpha=0.7, label="commanded")
    ax[1].plot(t, _deg(cols["delta_s"]), lw=1.2, label="applied")
    ax[1].set_ylabel("stern plane [deg]")
    ax[1].set_xlabel("t [s]")
    ax[1].legend(loc="best", fontsize=8)
    paths.append(_save(fig, out / "depth.png"))

    fig, ax = _figure(3)
    ax[0].plot(t, cols["w"], lw=1.2)
    ax[0].set_ylabel("w [m/s]")
    ax[1].plot(t, _deg(cols["theta"]), lw=1.2)
    ax[1].set_ylabel("theta [deg]")
    ax[2].plot(t, _deg(cols["q"]), lw=1.2)
    ax[2].set_ylabel("q [deg/s]")
    ax[2].set_xlabel("t [s]")
    ax[0].set_title("heave, pitch and pitch rate", fontsize=10)
    paths.append(_save(fig, out / "pitch.png"))

    est = _find(cols, "D_out_hat")
    if np.any(np.asarray(cols["d_out"]) != 0) or est:
        fig, ax = _figure(1, 2.6)
        ax[0].plot(t, cols["d_out"], "k", lw=1.2, label="D_out applied")
        if est:
            ax[0].plot(t, cols[est], lw=1.0, label="D_out estimate")
        ax[0].set_ylabel("pitch moment [N m]")
        ax[0].set_xlabel("t [s]")
        ax[0].legend(loc="best", fontsize=8)
        paths.append(_save(fig, out / "disturbance.png"))

    fig, ax = _figure(3)
    for i, (name, unit, conv) in enumerate(
        (("delta_s", "deg", _deg), ("delta_r", "deg", _deg), ("thrust", "N", np.asarray))
    ):
        ax[i].plot(t, conv(cols[f"{name}_cmd"]), lw=0.8, alpha=0.7, label="commanded")
        ax[i].plot(t, conv(cols[name]), lw=1.2, label="applied")
        ax[i].set_ylabel(f"{name} [{unit}]")
    ax[0].legend(loc="best", fontsize=8)
    ax[2].set_xlabel("t [s]")
    paths.append(_save(fig, out / "actuators.png"))

    if np.ptp(cols["psi"]) > 1e-9 or np.ptp(cols["u"]) > 1e-9:
        fig, ax = _figure(2)
        ax[0].plot(t, _deg(cols["psi_ref"]), "k--", lw=1, label="psi_ref")
        ax[0].plot(t, _deg(cols["psi"]), lw=1.2, label="psi")
        ax[0].set_ylabel("heading [deg]")
        ax[0].legend(loc="best", fontsize=8)
        ax[1].plot(t, cols["u_ref"], "k--", lw=1, label="u_ref")
        ax[1].plot(t, cols["u"], lw=1.2, label="u")
        ax[1].set_ylabel("surge [m/s]")
        ax[1].set_xlabel("t [s]")
        ax[1].legend(loc="best", fontsize=8)
        paths.append(_save(fig, out / "heading_speed.png"))
    return paths


def _metrics_table(metrics: Mapping[str, Any]) -> list[str]:
    lines = ["| metric | value | unit |", "|---|---:|---|"]
    for k, v in metrics.items():
        lines.append(
            f"| {k} | {_fmt(outputs.from_json_float(v) if not isinstance(v, str) else v)} | "
            f"{METRIC_UNITS.get(k, '')} |"
        )
    return lines


def run_report(run_folder: pathlib.Path, out: pathlib.Path) -> pathlib.Path:
    """Writes the report of one run folder into ``out``; returns the path of its report.md."""
    s = outputs.read_summary(run_folder)
    if s is None:
        raise ReportError(f"{run_folder}: no complete run (summary.json missing or without status)")
    lines = [f"# Run {s['run_id']}", ""]
    settings = s.get("settings", {})
    if settings.get("description"):
        lines += [settings["description"], ""]
    status = s["status"]
    if status != "ok":
        at = s.get("failed_at")
        lines += [
            f"**Status: failed**{f' at t = {at:.6g} s' if isinstance(at, float) else ''}: "
            f"{_one_line(s.get('error'))}",
            "",
        ]
    else:
        lines += ["Status: ok", ""]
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
            figs = run_figures(cols, out, s["run_id"])
            lines += ["", "## Figures", ""]
            lines += [f"![{p.stem}]({p.relative_to(out).as_posix()})" for p in figs]
    path = out / "report.md"
    outputs.atomic_write_bytes(path, ("\n".join(lines) + "\n").encode())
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


def sweep_figures(
    cols: Mapping[str, Sequence[Any]],
    swept: Sequence[str],
    summaries: Sequence[Mapping[str, Any]],
    folder: pathlib.Path,
    out: pathlib.Path,
) -> list[pathlib.Path]:
    """Draws the figures of a sweep.

    Each headline metric against each numeric swept key, and the depth error of (up to
    :data:`MAX_OVERLAID`) runs overlaid.
    """
    paths = []
    ok = np.array([s == "ok" for s in cols["status"]])
    numeric = [k for k in swept if all(isinstance(v, float | int) for v in cols[k]) and len(set(cols[k])) > 1]
    for key in numeric:
        x = np.asarray(cols[key], dtype=float)
        metrics = [m for m in HEADLINE if m in cols]
        fig, ax = _figure(len(metrics), 1.8)
        for a, m in zip(ax, metrics):
            y = np.asarray(cols[m], dtype=float)
            a.plot(x[ok], y[ok], "o", ms=4, label="ok")
            if (~ok).any():
                a.plot(x[~ok], np.zeros((~ok).sum()), "rx", ms=6, label="failed (at 0)")
            a.set_ylabel(f"{m}\n[{METRIC_UNITS.get(m, '')}]", fontsize=8)
        ax[0].legend(loc="best", fontsize=8)
        ax[-1].set_xlabel(key)
        safe = key.replace(".", "_").replace("[", "_").replace("]", "")
        paths.append(_save(fig, out / f"metrics_vs_{safe}.png"))
    fig, ax = _figure(1, 3.0)
    shown = 0
    for s in summaries:
        if shown >= MAX_OVERLAID:
            break
        d = folder / s["run_id"]
        if not (d / outputs.TIMESERIES).exists():
            continue
        c = outputs.read_timeseries(d)
        if not len(c.get("t", [])):
            continue
        ax[0].plot(
            c["t"], c["z"] - c["z_ref"], lw=0.8, alpha=0.7, color="C0" if s["status"] == "ok" else "C3"
        )
        shown += 1
    if shown:
        ax[0].set_ylabel("z - z_ref [m]")
        ax[0].set_xlabel("t [s]")
        ax[0].set_title(f"depth error of {shown} runs (red: failed)", fontsize=10)
        paths.append(_save(fig, out / "depth_error_runs.png"))
    return paths


def sweep_report(folder: pathlib.Path, out: pathlib.Path) -> pathlib.Path:
    """Writes the report of a sweep folder into ``out``; returns the path of its report.md."""
    cols, swept, summaries = _sweep_columns(folder)
    if not summaries:
        raise ReportError(f"{folder}: no run folders with a summary.json")
    n = len(summaries)
    failed = sum(1 for s in summaries if s["status"] != "ok")
    lines = [f"# Sweep {folder.name}", "", f"{n} runs, {n - failed} ok, {failed} failed.", ""]
    metrics = [m for m in HEADLINE if m in cols]
    lines.append(
        "| run_id | status | "
        + " | ".join(f"`{k}`" for k in swept)
        + " | "
        + " | ".join(f"{m} [{METRIC_UNITS.get(m, '')}]" for m in metrics)
        + " |"
    )
    lines.append("|---|---|" + "---:|" * (len(swept) + len(metrics)))
    for i in range(n):
        row = (
            [cols["run_id"][i], cols["status"][i]]
            + [_fmt(cols[k][i]) for k in swept]
            + [_fmt(cols[m][i]) for m in metrics]
        )
        lines.append("| " + " | ".join(str(v) for v in row) + " |")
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
    outputs.atomic_write_bytes(path, ("\n".join(lines) + "\n").encode())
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
