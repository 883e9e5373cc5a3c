"""The paper's simulations (Chen et al. 2016, Section 4) reproduced on the reduced plant.

Case 1: ``atsmc_ndo`` with the paper's parameters. Case 2: the traditional ``smc`` and
``atsmc_ndo`` with K_Omega1 = 0. All on :class:`~auv_env.plants.reduced3.Reduced3` with z(0) = 4 m,
theta(0) = q(0) = 0, z_d = 5 + 1.5 sin(pi t / 10) m, U_c = 1.54 m/s, the paper's D_out in
20 <= t < 40 s, unlimited fins, 100 s. A cascaded PID (``pid_depth``, unlimited fins too, not in
the paper) is run alongside as a reference point.

Writes PNGs equivalent to the paper's Figs. 3-11 and a markdown metrics table::

    python -m auv_env.paper OUT_DIR
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import pathlib
from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 (after the backend choice)
import numpy as np  # noqa: E402

from auv_env.contracts import InitialState  # noqa: E402
from auv_env.disturbances import paper_disturbance  # noqa: E402
from auv_env.plants.reduced3 import Reduced3  # noqa: E402
from auv_env.references import paper_depth_reference  # noqa: E402
from auv_env.runner import RunResult, run_closed_loop  # noqa: E402
from auv_env.vehicle import load_vehicle_params  # noqa: E402
from controllers.registry import make_controller  # noqa: E402

#: the paper's constant surge speed [m/s]
U_C = 1.54
#: the paper's run length [s]
DURATION = 100.0
#: plant step [s] (the paper does not give one)
PLANT_STEP = 0.005
#: the paper's initial state: z(0) = 4 m, theta(0) = q(0) = 0 (u = U_c, w = 0 in the reduced model)
PAPER_INITIAL = InitialState(
    position_ned=(0.0, 0.0, 4.0), euler=(0.0, 0.0, 0.0), nu=(U_C, 0.0, 0.0, 0.0, 0.0, 0.0)
)


@dataclasses.dataclass(frozen=True)
class Case:
    """One run of the reproduction.

    Attributes:
        key: short identifier (file names, table rows).
        label: human-readable name.
        controller: registry name.
        params: controller settings (keyword values for :func:`controllers.registry.make_controller`).
        fin_limit: the plant's stern-plane limit [rad] (None: unlimited, as in the paper).

    """

    key: str
    label: str
    controller: str
    params: dict
    fin_limit: float | None = None

    def run(self, duration: float = DURATION, disturbance: bool = True) -> RunResult:
        """Runs the case on the reduced plant (``disturbance=False`` leaves D_out out)."""
        ctrl = make_controller(self.controller, **self.params)
        return run_closed_loop(
            Reduced3(timestep=PLANT_STEP, U_c=U_C, fin_limit=self.fin_limit),
            ctrl,
            duration=duration,
            depth_ref=paper_depth_reference(),
            disturbance=paper_disturbance() if disturbance else None,
            initial=PAPER_INITIAL,
        )


CASES = (
    Case("atsmc_ndo", "ATSMC+NDO (Case 1)", "atsmc_ndo", {"U_c": U_C}),
    Case("smc", "Traditional SMC (Case 2)", "smc", {"U_c": U_C}),
    Case(
        "atsmc_ndo_no_omega", "ATSMC+NDO, K_Omega1 = 0 (Case 2)", "atsmc_ndo", {"U_c": U_C, "K_Omega1": 0.0}
    ),
)
#: a baseline outside the paper, for scale
#: (gains retuned for unlimited fins: the defaults suit the 6-DOF vehicle's +-13.6 deg fins)
PID_GAINS = {
    "kp_z": 0.8,
    "ki_z": 0.1,
    "kp_theta": 8.0,
    "kd_theta": 1.5,
    "ki_theta": 2.0,
    "delta_max": math.inf,
}
PID_CASE = Case("pid_depth", "Cascaded PID, retuned (not in the paper)", "pid_depth", PID_GAINS)


#: the same task with the REMUS 100's real fin limit (+-13.6 deg), which the paper leaves out
_FIN = load_vehicle_params().fin_limit
LIMITED_CASES = (
    Case(
        "atsmc_ndo_limited",
        "ATSMC+NDO, fins +-13.6 deg (NDO told the limit)",
        "atsmc_ndo",
        {"U_c": U_C, "delta_max": _FIN},
        _FIN,
    ),
    Case("smc_limited", "Traditional SMC, fins +-13.6 deg", "smc", {"U_c": U_C, "delta_max": _FIN}, _FIN),
    Case("pid_depth_limited", "Cascaded PID (default gains), fins +-13.6 deg", "pid_depth", {}, _FIN),
)


def run_all() -> dict[str, RunResult]:
    """Runs the paper's three cases and the PID baseline, keyed by :attr:`Case.key`."""
    return {c.key: c.run() for c in (*CASES, PID_CASE)}


def run_limited() -> dict[str, RunResult]:
    """Runs :data:`LIMITED_CASES` (the paper's task with the real fin limit)."""
    return {c.key: c.run() for c in LIMITED_CASES}


# ------------------------------------------------------------------------------------------------
# figures


def _shade_disturbance(ax: plt.Axes) -> None:
    ax.axvspan(20.0, 40.0, color="0.85", zorder=0, label="D_out acts")


def _depth_and_fin(r: RunResult, title: str, path: pathlib.Path) -> None:
    c = r.columns
    t = c["t"]
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    ax = axes[0]
    ax.plot(t, c["z_ref"], "k--", lw=1.2, label="z_d")
    ax.plot(t, c["z"], "C0", lw=1.2, label="z")
    ax.invert_yaxis()
    ax.set_ylabel("depth z [m] (down)")
    ax.legend(loc="upper right")
    ax.set_title(title)
    ax = axes[1]
    _shade_disturbance(ax)
    ax.plot(t, c["z"] - c["z_ref"], "C3", lw=1.0)
    ax.set_ylabel("z - z_d [m]")
    ax.set_ylim(-0.06, 0.06)
    ax.grid(alpha=0.3)
    ax = axes[2]
    ds = c["delta_s"]
    ax.plot(t, ds, "C2", lw=0.8)
    peak = float(np.max(np.abs(ds)))
    ax.set_ylim(-1.0, 1.0)
    ax.set_ylabel("delta_s [rad]")
    ax.set_xlabel("t [s]")
    if peak > 1.0:
        t_peak = float(t[int(np.argmax(np.abs(ds)))])
        ax.text(
            0.99,
            0.95,
            f"peak |delta_s| = {peak:.3g} rad at t = {t_peak:.2f} s (off scale)",
            ha="right",
            va="top",
            transform=ax.transAxes,
            fontsize=8,
        )
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _simple(
    t: np.ndarray,
    series: Sequence[tuple[np.ndarray, str, str]],
    ylabel: str,
    title: str,
    path: pathlib.Path,
    ylim: tuple[float, float] | None = None,
) -> None:
    fig, ax = plt.subplots(figsize=(8, 3.6))
    _shade_disturbance(ax)
    for y, style, label in series:
        ax.plot(t, y, style, lw=1.1, label=label)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    if ylim is not None:
        ax.set_ylim(*ylim)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _figures(runs: dict[str, RunResult], out: pathlib.Path) -> list[str]:
    r = runs["atsmc_ndo"]
    c, t = r.columns, r.columns["t"]
    names = []

    def name(n: str) -> pathlib.Path:
        names.append(n)
        return out / n

    _depth_and_fin(r, "Fig. 3: depth tracking and stern plane, ATSMC+NDO", name("fig03_depth_delta_s.png"))
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for ax, key, lab in zip(axes, ("w", "theta", "q"), ("w [m/s]", "theta [rad]", "q [rad/s]")):
        _shade_disturbance(ax)
        ax.plot(t, c[key], lw=1.1)
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axes[0].set_title("Fig. 4: heave velocity, pitch and pitch rate (w = 0 in the reduced model)")
    axes[1].set_ylim(-1.2, 0.6)
    axes[2].set_ylim(-1.0, 1.0)
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(name("fig04_states.png"), dpi=110)
    plt.close(fig)
    _simple(
        t,
        [(c["d_out"], "k--", "D_out"), (c["ctrl.D_out_hat"], "C0", "D_out_hat")],
        "pitch moment [N m]",
        "Fig. 5: external disturbance D_out and its NDO estimate",
        name("fig05_d_out.png"),
    )
    d1 = U_C * (c["theta"] - np.sin(c["theta"]))
    _simple(
        t,
        [(d1, "k--", "D_1 = U_c (theta - sin theta)"), (c["ctrl.D1_hat"], "C0", "D1_hat")],
        "D_1 [m/s]",
        "Fig. 6: internal disturbance D_1 and its estimate",
        name("fig06_d1.png"),
        ylim=(-0.05, 0.15),
    )
    _simple(
        t,
        [(c["ctrl.S1"], "C0", "S1"), (c["ctrl.S2"], "C1", "S2"), (c["ctrl.S3"], "C2", "S3")],
        "sliding surfaces",
        "Fig. 7: sliding surfaces S1, S2, S3",
        name("fig07_surfaces.png"),
        ylim=(-1.2, 1.2),
    )
    _simple(
        t,
        [(c["ctrl.sigma"], "C0", "sigma")],
        "sigma",
        "Fig. 8: terminal sliding surface sigma",
        name("fig08_sigma.png"),
        ylim=(-0.5, 0.5),
    )
    _simple(
        t,
        [(c["ctrl.W_sigma"], "C0", "W_sigma")],
        "W_sigma",
        "Fig. 9: weighted integral W_sigma",
        name("fig09_w_sigma.png"),
        ylim=(-0.5, 0.5),
    )
    _depth_and_fin(runs["smc"], "Fig. 10: traditional SMC", name("fig10_smc.png"))
    _depth_and_fin(
        runs["atsmc_ndo_no_omega"],
        "Fig. 11: ATSMC+NDO without the integral part (K_Omega1 = 0)",
        name("fig11_no_omega.png"),
    )
    # a comparison the paper only describes in words
    fig, ax = plt.subplots(figsize=(8, 3.6))
    _shade_disturbance(ax)
    for key, style in (("atsmc_ndo", "C0"), ("smc", "C3"), ("atsmc_ndo_no_omega", "C1"), ("pid_depth", "C7")):
        cc = runs[key].columns
        ax.semilogy(cc["t"], np.abs(cc["z"] - cc["z_ref"]) + 1e-6, style, lw=0.9, label=key)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|z - z_d| [m]")
    ax.set_title("Depth error of the compared controllers")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(name("fig_compare_error.png"), dpi=110)
    plt.close(fig)
    return names


def _limited_figure(runs: dict[str, RunResult], path: pathlib.Path) -> None:
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    ref = next(iter(runs.values())).columns
    axes[0].plot(ref["t"], ref["z_ref"], "k--", lw=1.2, label="z_d")
    for (key, r), style in zip(runs.items(), ("C0", "C3", "C7")):
        c = r.columns
        axes[0].plot(c["t"], c["z"], style, lw=1.0, label=key)
        axes[1].plot(c["t"], c["delta_s"], style, lw=0.8, label=key)
    axes[0].invert_yaxis()
    axes[0].set_ylabel("depth z [m] (down)")
    axes[0].set_title("The paper's task with the REMUS 100 fin limit (+-0.2374 rad): not in the paper")
    axes[0].legend(loc="lower left", fontsize=8)
    axes[1].set_ylabel("delta_s [rad]")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ------------------------------------------------------------------------------------------------
# table

_TABLE = (
    ("rms_depth_error", "RMS e, t>=10 s [m]", "{:.4f}"),
    ("max_depth_error", "max abs e, t>=10 s [m]", "{:.4f}"),
    ("rms_depth_error_disturbance", "RMS e, 20<=t<40 s [m]", "{:.4f}"),
    ("rms_depth_error_late", "RMS e, t>=60 s [m]", "{:.5f}"),
    ("iae", "IAE [m s]", "{:.3f}"),
    ("ise", "ISE [m^2 s]", "{:.3f}"),
    ("settling_time", "settling (0.05 m) [s]", "{:.2f}"),
    ("max_abs_delta_s", "max abs delta_s [rad]", "{:.3g}"),
    ("saturation_fraction", "saturated [-]", "{:.3f}"),
    ("control_effort", "effort int delta_s^2 [rad^2 s]", "{:.4g}"),
    ("chattering_index", "chattering [rad/s]", "{:.3f}"),
    ("disturbance_estimate_rms_error", "RMS(D_out_hat - D_out) [N m]", "{:.3f}"),
)


def metrics_table(runs: dict[str, RunResult]) -> str:
    """The metrics of every run as a markdown table (one row per controller)."""
    labels = {c.key: c.label for c in (*CASES, PID_CASE, *LIMITED_CASES)}
    head = "| controller | " + " | ".join(h for _, h, _ in _TABLE) + " |"
    rule = "|---|" + "---|" * len(_TABLE)
    rows = []
    for key, r in runs.items():
        vals = [("n/a" if math.isnan(r.metrics[m]) else f.format(r.metrics[m])) for m, _, f in _TABLE]
        rows.append(f"| {labels.get(key, key)} | " + " | ".join(vals) + " |")
    return "\n".join([head, rule, *rows]) + "\n"


def reproduce(out_dir: str | pathlib.Path) -> dict[str, RunResult]:
    """Runs the paper's cases; writes figures, ``metrics.md``, ``metrics_fin_limited.md``, ``metrics.json``.

    Args:
        out_dir: output folder (created if missing).

    Returns:
        The runs by case key (the paper's cases, the PID baseline and the fin-limited runs).

    """
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = run_all()
    for key, r in runs.items():
        if r.status != "ok":
            raise RuntimeError(f"paper case {key!r} failed: {r.error}")
    _figures(runs, out)
    limited = run_limited()
    _limited_figure(limited, out / "fig_fin_limited.png")
    (out / "metrics.md").write_text(metrics_table(runs))
    (out / "metrics_fin_limited.md").write_text(metrics_table(limited))
    everything = {**runs, **limited}
    (out / "metrics.json").write_text(
        json.dumps({k: r.metrics for k, r in everything.items()}, indent=2, allow_nan=True) + "\n"
    )
    return everything


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``python -m auv_env.paper [OUT_DIR]``."""
    parser = argparse.ArgumentParser(prog="python -m auv_env.paper", description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "out_dir",
        nargs="?",
        default="docs/paper",
        help="folder for the figures and the metrics table (default: docs/paper)",
    )
    args = parser.parse_args(argv)
    runs = reproduce(args.out_dir)
    print(metrics_table(runs), end="")
    print(f"figures and tables written to {args.out_dir}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
