"""The figures of the paper reproduction (``docs/paper/``), drawn with :mod:`auv_env.views.plotting`.

Each function draws one figure from runs' columns and writes it as a PNG. The window where D_out
acts (shaded grey) and U_c are read from the scenario the runs come from.
"""

from __future__ import annotations

import pathlib
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from auv_env.loop.runner import RunResult
from auv_env.views import plotting

#: resolution of the PNGs [dots per inch]
DPI = 110
#: figure width [in]
WIDTH = 8.0

Window = tuple[float, float] | None


def d_out_window(settings: Mapping[str, Any]) -> Window:
    """(t_start, t_end) [s] of the scenario's D_out, None when it has none."""
    from auv_env.analysis.report import run_limits

    return run_limits(settings)["d_out_window"]


def _signal(c: Mapping[str, np.ndarray], name: str) -> np.ndarray:
    from auv_env.loop.diagnostics import controller_signal

    x = controller_signal(c, name)
    if x is None:
        raise KeyError(f"the run has no controller signal {name!r}")
    return x


def _shade(ax: Any, window: Window) -> None:
    if window is not None:
        plotting.shade(ax, window[0], window[1], "D_out acts")


def depth_and_fin(r: RunResult, title: str, window: Window, path: pathlib.Path) -> pathlib.Path:
    """Depth and reference, depth error, stern plane (the paper's Figs. 3, 10, 11), at the paper's scales."""
    c = r.columns
    t = c["t"]
    fig, axes = plotting.figure(3, 1, height=2.43, width=WIDTH)
    ax = axes[0, 0]
    ax.plot(t, c["z_ref"], "k--", lw=1.2, label="z_d")
    ax.plot(t, c["z"], "C0", lw=1.2, label="z")
    ax.invert_yaxis()
    ax.set_ylabel("depth z [m] (down)")
    ax.legend(loc="upper right")
    ax.set_title(title)
    ax = axes[1, 0]
    _shade(ax, window)
    e = c["z"] - c["z_ref"]
    ax.plot(t, e, "C3", lw=1.0)
    ax.set_ylabel("z - z_d [m]")
    plotting.clip_axis(ax, t, {"z - z_d": e}, "m", band=(-0.05, 0.05))
    ax.grid(alpha=0.3)
    ax = axes[2, 0]
    ds = c["delta_s"]
    ax.plot(t, ds, "C2", lw=0.8)
    plotting.clip_axis(ax, t, {"delta_s": ds}, "rad", band=(-0.8, 0.8))
    ax.set_ylabel("delta_s [rad]")
    ax.set_xlabel("t [s]")
    ax.grid(alpha=0.3)
    return plotting.save(fig, path, dpi=DPI)


def states(r: RunResult, title: str, window: Window, path: pathlib.Path) -> pathlib.Path:
    """Heave velocity, pitch and pitch rate (the paper's Fig. 4)."""
    c, t = r.columns, r.columns["t"]
    fig, axes = plotting.figure(3, 1, height=2.1, width=WIDTH)
    limits = {"w": None, "theta": (-1.2, 0.6), "q": (-1.0, 1.0)}
    for ax, key, lab in zip(axes[:, 0], ("w", "theta", "q"), ("w [m/s]", "theta [rad]", "q [rad/s]")):
        _shade(ax, window)
        ax.plot(t, c[key], lw=1.1)
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
        if limits[key] is not None:
            ax.set_ylim(*limits[key])
    axes[0, 0].set_title(title)
    axes[-1, 0].set_xlabel("t [s]")
    return plotting.save(fig, path, dpi=DPI)


def series(
    t: np.ndarray,
    lines: Sequence[tuple[np.ndarray, str, str]],
    ylabel: str,
    title: str,
    window: Window,
    path: pathlib.Path,
    ylim: tuple[float, float] | None = None,
) -> pathlib.Path:
    """A few series (values, matplotlib style, label) on one axis against time."""
    fig, axes = plotting.figure(1, 1, height=2.9, width=WIDTH)
    ax = axes[0, 0]
    _shade(ax, window)
    for y, style, label in lines:
        ax.plot(t, y, style, lw=1.1, label=label)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    if ylim is not None:
        ax.set_ylim(*ylim)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right")
    return plotting.save(fig, path, dpi=DPI)


def compare_error(
    runs: Mapping[str, RunResult], keys: Sequence[str], window: Window, path: pathlib.Path
) -> pathlib.Path:
    """|z - z_d| of several runs on a log axis (a comparison the paper only describes in words)."""
    fig, axes = plotting.figure(1, 1, height=2.9, width=WIDTH)
    ax = axes[0, 0]
    _shade(ax, window)
    for i, key in enumerate(keys):
        cc = runs[key].columns
        style = ("C0", "C3", "C1", "C7")[i % 4]
        ax.semilogy(cc["t"], np.abs(cc["z"] - cc["z_ref"]) + 1e-6, style, lw=0.9, label=key)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|z - z_d| [m]")
    ax.set_title("Depth error of the compared controllers")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="upper right", fontsize=8)
    return plotting.save(fig, path, dpi=DPI)


def paper_figures(runs: Mapping[str, RunResult], settings: Mapping[str, Any], out: pathlib.Path) -> list[str]:
    """The paper's Figs. 3-11 and the error comparison, from the runs of :mod:`studies.paper`.

    Args:
        runs: by case key: ``atsmc_ndo``, ``smc``, ``atsmc_ndo_no_omega``, ``pid_depth``.
        settings: the resolved scenario of Case 1 (the D_out window, U_c).
        out: folder for the PNGs.

    Returns:
        The file names written.
    """
    window = d_out_window(settings)
    u_c = float(settings["plant"]["surge_speed"])
    r = runs["atsmc_ndo"]
    c, t = r.columns, r.columns["t"]
    written = [
        depth_and_fin(
            r, "Fig. 3: depth tracking and stern plane, ATSMC+NDO", window, out / "fig03_depth_delta_s.png"
        ),
        states(
            r,
            "Fig. 4: heave velocity, pitch and pitch rate (w = 0 in the reduced model)",
            window,
            out / "fig04_states.png",
        ),
        series(
            t,
            [(c["d_out"], "k--", "D_out"), (_signal(c, "D_out_hat"), "C0", "D_out_hat")],
            "pitch moment [N m]",
            "Fig. 5: external disturbance D_out and its NDO estimate",
            window,
            out / "fig05_d_out.png",
        ),
        series(
            t,
            [
                (u_c * (c["theta"] - np.sin(c["theta"])), "k--", "D_1 = U_c (theta - sin theta)"),
                (_signal(c, "D1_hat"), "C0", "D1_hat"),
            ],
            "D_1 [m/s]",
            "Fig. 6: internal disturbance D_1 and its estimate",
            window,
            out / "fig06_d1.png",
            ylim=(-0.05, 0.15),
        ),
        series(
            t,
            [(_signal(c, "S1"), "C0", "S1"), (_signal(c, "S2"), "C1", "S2"), (_signal(c, "S3"), "C2", "S3")],
            "sliding surfaces",
            "Fig. 7: sliding surfaces S1, S2, S3",
            window,
            out / "fig07_surfaces.png",
            ylim=(-1.2, 1.2),
        ),
        series(
            t,
            [(_signal(c, "sigma"), "C0", "sigma")],
            "sigma",
            "Fig. 8: terminal sliding surface sigma",
            window,
            out / "fig08_sigma.png",
            ylim=(-0.5, 0.5),
        ),
        series(
            t,
            [(_signal(c, "W_sigma"), "C0", "W_sigma")],
            "W_sigma",
            "Fig. 9: weighted integral W_sigma",
            window,
            out / "fig09_w_sigma.png",
            ylim=(-0.5, 0.5),
        ),
        depth_and_fin(runs["smc"], "Fig. 10: traditional SMC", window, out / "fig10_smc.png"),
        depth_and_fin(
            runs["atsmc_ndo_no_omega"],
            "Fig. 11: ATSMC+NDO without the integral part (K_Omega1 = 0)",
            window,
            out / "fig11_no_omega.png",
        ),
        compare_error(
            runs,
            ("atsmc_ndo", "smc", "atsmc_ndo_no_omega", "pid_depth"),
            window,
            out / "fig_compare_error.png",
        ),
    ]
    return [p.name for p in written]


def fin_limited_figure(runs: Mapping[str, RunResult], fin_limit: float, path: pathlib.Path) -> pathlib.Path:
    """Depth and stern plane of the runs with the real fin limit [rad] (drawn as limit lines)."""
    fig, axes = plotting.figure(2, 1, height=2.65, width=WIDTH)
    ax = axes[:, 0]
    ref = next(iter(runs.values())).columns
    ax[0].plot(ref["t"], ref["z_ref"], "k--", lw=1.2, label="z_d")
    for (key, r), style in zip(runs.items(), ("C0", "C3", "C7")):
        c = r.columns
        ax[0].plot(c["t"], c["z"], style, lw=1.0, label=key)
        ax[1].plot(c["t"], c["delta_s"], style, lw=0.8, label=key)
    ax[0].invert_yaxis()
    ax[0].set_ylabel("depth z [m] (down)")
    ax[0].set_title(
        f"The paper's task with the REMUS 100 fin limit (+-{fin_limit:.4g} rad): not in the paper"
    )
    ax[0].legend(loc="lower left", fontsize=8)
    plotting.limit_lines(ax[1], -fin_limit, fin_limit, "fin limit")
    ax[1].set_ylabel("delta_s [rad]")
    ax[1].set_xlabel("t [s]")
    for a in ax:
        a.grid(alpha=0.3)
    return plotting.save(fig, path, dpi=DPI)
