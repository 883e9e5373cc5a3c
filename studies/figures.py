"""The figures of the study (``docs/assumptions/fig_*.png``), drawn with :mod:`auv_env.views.plotting`.

Each function draws one figure and writes it as a PNG. The fin limit drawn is the vehicle's (the
model file); the window where D_out acts comes from each run's resolved scenario.
"""

from __future__ import annotations

import math
import pathlib
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from auv_env.core.vehicle import load_vehicle_params
from auv_env.runs import outputs
from auv_env.views import plotting
from auv_env.views.plotting import format_number
from studies.study_runs import CONTROLLER_LABELS, CONTROLLERS

#: resolution of the PNGs [dots per inch]
DPI = 100


def _window(folder: pathlib.Path) -> tuple[float, float] | None:
    from auv_env.analysis.report import run_limits

    return run_limits((outputs.read_summary(folder) or {}).get("settings"))["d_out_window"]


def _shade(ax: Any, window: tuple[float, float] | None) -> None:
    if window is not None:
        ax.axvspan(window[0], window[1], color="0.9", zorder=0)


def fig_cases(
    folders: Mapping[str, pathlib.Path],
    keys: Sequence[str],
    labels: Mapping[str, str],
    path: pathlib.Path,
    title: str,
) -> pathlib.Path:
    """Depth, pitch, applied fin and surge speed of several runs."""
    fin = load_vehicle_params().fin_limit
    fig, axes = plotting.figure(4, 1, height=1.9, width=10.0)
    ax = axes[:, 0]
    for i, k in enumerate(keys):
        c = outputs.read_timeseries(folders[k])
        t = c["t"]
        ax[0].plot(t, c["z"], lw=1.0, color=f"C{i}", label=labels[k])
        ax[1].plot(t, np.degrees(c["theta"]), lw=0.9, color=f"C{i}")
        ax[2].plot(t, c["delta_s"], lw=0.9, color=f"C{i}")
        ax[3].plot(t, c["u"], lw=0.9, color=f"C{i}")
    c = outputs.read_timeseries(folders[keys[0]])
    ax[0].plot(c["t"], c["z_ref"], "k--", lw=0.8, label="z_d")
    ax[0].invert_yaxis()
    plotting.limit_lines(ax[2], -fin, fin, None)
    ax[2].set_ylim(-3 * fin, 3 * fin)
    ax[0].legend(fontsize=7, loc="lower left")
    window = _window(folders[keys[0]])
    for a, lab in zip(ax, ("depth z [m]", "pitch [deg]", "applied delta_s [rad]", "u [m/s]")):
        a.set_ylabel(lab, fontsize=8)
        a.grid(alpha=0.3)
        _shade(a, window)
    ax[-1].set_xlabel("t [s] (grey: D_out acts)", fontsize=8)
    fig.suptitle(title, fontsize=9)
    return plotting.save(fig, path, dpi=DPI)


def fig_controllers(folders: Mapping[str, pathlib.Path], path: pathlib.Path) -> pathlib.Path:
    """The three controllers on cases 2 and 3: depth, depth error, fin."""
    fin = load_vehicle_params().fin_limit
    fig, axes = plotting.figure(3, 2, height=2.0, width=12.0)
    for j, case in enumerate(("case2", "case3")):
        for i, name in enumerate(CONTROLLERS):
            c = outputs.read_timeseries(folders[f"ctl_{name}_{case}"])
            t = c["t"]
            axes[0, j].plot(t, c["z"], lw=1.0, color=f"C{i}", label=CONTROLLER_LABELS[name])
            axes[1, j].plot(t, c["z"] - c["z_ref"], lw=0.9, color=f"C{i}")
            axes[2, j].plot(t, c["delta_s"], lw=0.8, color=f"C{i}")
        axes[0, j].plot(t, c["z_ref"], "k--", lw=0.8, label="z_d")
        axes[0, j].set_ylim(15, -5)
        axes[1, j].set_ylim(-6, 6)
        axes[2, j].set_ylim(-1.2 * fin, 1.2 * fin)
        axes[0, j].set_title(
            "case 2: constant thrust" if case == "case2" else "case 3: speed loop holds U_c", fontsize=9
        )
        window = _window(folders[f"ctl_{CONTROLLERS[0]}_{case}"])
        for a, lab in zip(axes[:, j], ("depth z [m]", "z - z_d [m]", "applied delta_s [rad]")):
            a.set_ylabel(lab, fontsize=8)
            a.grid(alpha=0.3)
            _shade(a, window)
        axes[-1, j].set_xlabel("t [s] (grey: D_out acts)", fontsize=8)
    axes[0, 0].legend(fontsize=7, loc="lower left")
    return plotting.save(fig, path, dpi=DPI)


def fig_limits(lim: Mapping[str, Any], path: pathlib.Path) -> pathlib.Path:
    """Steady trim fin against the flight-path angle; fin demand of the sinusoid against its period.

    Args:
        lim: :func:`studies.trim.physical_limits`.
        path: the PNG.
    """
    fin, u_c = lim["fin_limit"], lim["U_c"]
    fig, axes = plotting.figure(1, 2, height=3.6, width=12.0, sharex=False)
    ax = axes[0, 0]
    g = [t["gamma_deg"] for t in lim["trim_map"]]
    ax.plot(g, [t["delta_s"] for t in lim["trim_map"]], "C0", lw=1.4, label="steady trim delta_s")
    ax.plot(
        g,
        [math.degrees(t["theta"]) / 100 for t in lim["trim_map"]],
        "C2",
        lw=1.0,
        ls="--",
        label="trim pitch / 100 [deg]",
    )
    plotting.limit_lines(ax, -fin, fin, None)
    gp = lim["reference_peak_flight_path_deg"]
    ax.axvspan(-gp, gp, color="0.9", zorder=0, label="flight-path angles of z_d")
    ax.set_xlabel("flight-path angle [deg] (positive: climbing)", fontsize=8)
    ax.set_ylabel("delta_s [rad]", fontsize=8)
    ax.set_title(f"steady straight flight at {u_c:g} m/s on the 6-DOF model", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    ax = axes[0, 1]
    pers = sorted(float(k) for k in lim["depth_gain"])
    amp = lim.get("reference_amplitude")
    ax.loglog(
        pers,
        [lim["fin_amplitude_for_reference"][p] for p in pers],
        "C0o-",
        label=f"fin amplitude for A = {amp:g} m",
    )
    ax.axhline(lim["nose_up_margin"], color="C3", ls=":", label="fin left beyond the level trim (nose up)")
    per = lim["reference_period"]
    ax.axvline(per, color="k", ls="--", lw=0.8, label=f"the paper's period ({per:g} s)")
    ax.set_xlabel("reference period T [s]", fontsize=8)
    ax.set_ylabel("delta_s amplitude [rad]", fontsize=8)
    ax.set_title("linearized about level trim, speed held", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, which="both")
    return plotting.save(fig, path, dpi=DPI)


def fig_sweep(grid: Mapping[str, Any], lim: Mapping[str, Any], path: pathlib.Path) -> pathlib.Path:
    """RMS depth error over t >= 60 s relative to the amplitude, per controller, over amplitude x period."""
    from matplotlib.colors import LogNorm

    amps, pers = grid["amplitudes"], grid["periods"]
    fig, axes = plotting.figure(1, 3, height=3.6, width=14.0, sharex=False)
    norm = LogNorm(vmin=0.01, vmax=10.0)
    im = None
    for j, name in enumerate(CONTROLLERS):
        ax = axes[0, j]
        g = grid["controllers"][name]
        rel = np.array(g["rms_late"], dtype=float) / np.array(amps)[:, None]
        im = ax.imshow(np.clip(rel, 0.01, 10.0), origin="lower", cmap="viridis_r", norm=norm, aspect="auto")
        for i in range(len(amps)):
            for k in range(len(pers)):
                st = g["status"][i][k]
                txt = (
                    "div"
                    if st == "failed"
                    else (format_number(rel[i, k], 2) if np.isfinite(rel[i, k]) else "-")
                )
                ax.text(
                    k,
                    i,
                    txt,
                    ha="center",
                    va="center",
                    fontsize=6.5,
                    color="w" if np.isfinite(rel[i, k]) and rel[i, k] > 0.3 or st == "failed" else "k",
                )
        # the linearized boundary: the amplitude whose fin demand uses the nose-up margin left by the trim
        mx = [
            lim["max_amplitude_within_margin"].get(p, lim["max_amplitude_within_margin"].get(str(p), np.nan))
            for p in pers
        ]
        yi = np.interp(
            np.log(np.clip(mx, 1e-3, None)),
            np.log(amps),
            np.arange(len(amps)),
            left=-0.5,
            right=len(amps) - 0.5,
        )
        ax.plot(np.arange(len(pers)), yi, "r--", lw=1.2, label="linear limit (trim + sinusoid = fin limit)")
        ax.set_xticks(range(len(pers)), [f"{p:g}" for p in pers], fontsize=7)
        ax.set_yticks(range(len(amps)), [f"{a:g}" for a in amps], fontsize=7)
        ax.set_xlabel("period T [s]", fontsize=8)
        ax.set_ylabel("amplitude A [m]", fontsize=8)
        ax.set_title(CONTROLLER_LABELS[name], fontsize=9)
        ax.set_ylim(-0.5, len(amps) - 0.5)
    axes[0, 0].legend(fontsize=6.5, loc="upper right")
    fig.colorbar(im, ax=axes[0, :].tolist(), label="RMS(z - z_d), t >= 60 s, / A [-]", shrink=0.9)
    fig.suptitle(
        f"z_d = 5 + A sin(2 pi t / T) on the 6-DOF plant, fins +-{math.degrees(lim['fin_limit']):.1f} deg, "
        "speed loop, no D_out",
        fontsize=9,
    )
    return plotting.save(fig, path, dpi=DPI)
