"""The paper's simplifying assumptions, each measured on a run: size, threshold, verdict, first failure.

Chen et al. (2016) reduce the vertical-plane equations (1) to their eq. (2) by assuming w = 0,
w' = 0, u = U_c and x_B = z_B = 0, by treating D_1 = U_c (theta - sin theta) as a small internal
disturbance and by leaving the fins unbounded; their NDO then estimates the external pitch moment
D_out. This module measures each on a run's time series (the ``diag.*`` columns of
:mod:`auv_env.loop.diagnostics`, computed here when a run lacks them) and writes a markdown report with
PNG figures (``auv assumptions RUN_DIR``), optionally beside a second run of the same scenario
(typically the other plant: ``--compare OTHER_RUN_DIR``).

Thresholds. An assumption "holds" when the term it neglects stays below a fixed fraction
(``fraction``, default 10 %) of the scale it competes with, over the whole run:

* depth-rate terms (w in z' = w cos(theta) - u sin(theta), D_1, the depth-rate model error) against
  the reference's peak depth rate max |z_d'| (0.471 m/s for the paper's z_d = 5 + 1.5 sin(pi t/10));
* pitch-moment terms (M_wdot w', the pitch residual of eq. 2) against the stern plane's pitch-moment
  authority |M_uu_ds| U_c^2 delta_max (3.46 N m at 1.54 m/s and 0.2374 rad);
* u = U_c against the fin effectiveness, proportional to u^2: |u^2 / U_c^2 - 1| <= fraction;
* no roll (the vertical-plane model) against the stern plane's vertical share cos(phi):
  1 - cos(phi) <= fraction;
* unbounded fins: the (unsaturated) command exceeds the real fin limit delta_max in at most
  ``fraction`` / 10 (1 %) of the samples;
* the NDO's estimate against D_out: RMS(D_out_hat - D_out) over 25 <= t < 40 s at most 0.35 RMS(D_out)
  there (the bound the paper reproduction uses; the first 5 s of the window are the estimate's lag);
* x_B = z_B = 0 is a property of the model file (the body origin is the centre of buoyancy), checked
  from the parameters, not over time.

Every threshold can be set by name (``thresholds={"w": 0.02}``, ``--threshold w=0.02``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import pathlib
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from auv_env.core.files import atomic_write_bytes
from auv_env.core.jsonvalues import from_json_float, to_json
from auv_env.core.vehicle import Vehicle, VehicleParams, load_vehicle_params, vehicle_of
from auv_env.loop import diagnostics
from auv_env.runs import outputs
from auv_env.task import metrics
from auv_env.views import plotting
from auv_env.views.plotting import format_number

#: evaluation windows [s]: (label, t_min, t_max)
WINDOWS = (
    ("all", 0.0, math.inf),
    ("t >= 10 s", 10.0, math.inf),
    ("20 <= t < 40 s", 20.0, 40.0),
    ("t >= 60 s", 60.0, math.inf),
)
#: default fraction of the competing scale below which a neglected term counts as small
DEFAULT_FRACTION = 0.1
#: the window and bound of the NDO check (see the module docstring)
NDO_WINDOW = (25.0, 40.0)
NDO_RELATIVE = 0.35


class AssumptionsError(ValueError):
    """The folder is not a run folder with a time series."""


@dataclasses.dataclass(frozen=True)
class Check:
    """One assumption measured on a run.

    Attributes:
        key: short name (threshold key).
        assumption: what the paper assumes.
        signal: what is measured, with its unit.
        unit: unit of the measured size and of the threshold.
        threshold: the largest size for which the assumption counts as holding.
        justification: why that threshold.
        stats: window label -> (max abs, RMS) of the measured signal.
        holds: the verdict (None: not measurable on this run).
        first_failure: first time [s] the size exceeded the threshold (None: never).
        fraction_failing: fraction of the samples above the threshold.
        note: anything else worth saying (e.g. how the verdict is formed).
        threshold_text: the threshold as shown in the report (default: the number).
    """

    key: str
    assumption: str
    signal: str
    unit: str
    threshold: float
    justification: str
    stats: dict[str, tuple[float, float]]
    holds: bool | None
    first_failure: float | None
    fraction_failing: float
    note: str = ""
    threshold_text: str = ""


def _stats(t: np.ndarray, x: np.ndarray) -> dict[str, tuple[float, float]]:
    out = {}
    for label, lo, hi in WINDOWS:
        m = (t >= lo) & (t < hi) & np.isfinite(x)
        out[label] = (
            (float(np.max(np.abs(x[m]))), float(np.sqrt(np.mean(x[m] ** 2))))
            if m.any()
            else (math.nan, math.nan)
        )
    return out


def _signal_check(
    key: str,
    assumption: str,
    signal: str,
    unit: str,
    threshold: float,
    justification: str,
    t: np.ndarray,
    size: np.ndarray,
    shown: np.ndarray | None = None,
    note: str = "",
) -> Check:
    """A check whose verdict is max |size| <= threshold over the whole run."""
    size = np.asarray(size, dtype=float)
    over = np.abs(size) > threshold
    first = float(t[np.argmax(over)]) if over.any() else None
    return Check(
        key,
        assumption,
        signal,
        unit,
        threshold,
        justification,
        _stats(t, size if shown is None else shown),
        bool(not over.any()),
        first,
        float(np.mean(over)) if len(over) else math.nan,
        note,
    )


def scales(
    columns: Mapping[str, np.ndarray],
    U_c: float,
    params: VehicleParams | None = None,  # noqa: N803
) -> dict[str, float]:
    """The scales the thresholds are fractions of.

    Args:
        columns: the run's columns (``t``, ``z_ref``).
        U_c: the reduced model's surge speed [m/s].
        params: the run's vehicle parameters (default: the default vehicle's model file's).

    Returns:
        ``depth_rate``: the reference's peak depth rate max |z_d'| [m/s] (by differencing z_ref; at least
        0.05 m/s so that a constant reference has a scale); ``fin_moment``: |M_uu_ds| U_c^2 delta_max
        [N m] with the vehicle's own (model file's) fin limit; ``fin_limit`` [rad]; ``U_c`` [m/s];
        ``I_eff`` [kg m^2].
    """
    p = params if params is not None else load_vehicle_params()
    t, zr = np.asarray(columns["t"]), np.asarray(columns["z_ref"])
    rate = float(np.max(np.abs(np.gradient(zr, t)))) if len(t) > 2 else 0.0
    return {
        "depth_rate": max(rate, 0.05),
        "fin_moment": abs(p.coef["M_uuds"]) * U_c**2 * p.fin_limit,
        "fin_limit": p.fin_limit,
        "U_c": U_c,
        "I_eff": float(p.inertia_origin[1] - p.coef["M_qdot"]),
        "M_wdot": abs(p.coef["M_wdot"]),
    }


def default_thresholds(sc: Mapping[str, float], fraction: float = DEFAULT_FRACTION) -> dict[str, float]:
    """Threshold per check key, from the scales and the fraction (see the module docstring)."""
    return {
        "w": fraction * sc["depth_rate"],
        "w_dot": fraction * sc["fin_moment"] / sc["M_wdot"],
        "u": sc["U_c"] * (math.sqrt(1.0 + fraction) - 1.0),
        "D1": fraction * sc["depth_rate"],
        "depth_rate": fraction * sc["depth_rate"],
        "pitch_residual": fraction * sc["fin_moment"],
        "roll": math.acos(1.0 - fraction),
        "fins": fraction / 10.0,
        "ndo": NDO_RELATIVE,
    }


def check_run(
    columns: Mapping[str, np.ndarray],
    *,
    U_c: float,  # noqa: N803
    fraction: float = DEFAULT_FRACTION,
    thresholds: Mapping[str, float] | None = None,
    fin_limit: float | None = None,
    vehicle: Vehicle | None = None,
) -> tuple[list[Check], dict[str, float]]:
    """Every assumption measured on a run's columns.

    Args:
        columns: the run's columns (``diag.*`` are computed if absent).
        U_c: the reduced model's surge speed [m/s].
        fraction: the fraction of the competing scale (see the module docstring).
        thresholds: overrides by check key (``w``, ``w_dot``, ``u``, ``D1``, ``depth_rate``,
            ``pitch_residual``, ``roll``, ``fins``, ``ndo``, in the units of the report).
        fin_limit: the plant's fin limit [rad] (for the saturation column when computed here).
        vehicle: the run's vehicle with its ``plant.overrides`` and its own fin limit (a run's:
            :attr:`Run.vehicle`); None: the default vehicle.

    Returns:
        The checks, and the scales used.

    Raises:
        KeyError: an unknown threshold key.
    """
    cols = dict(columns)
    if "diag.pitch_residual" not in cols:
        diagnostics.add_diagnostics(cols, U_c=U_c, fin_limit=fin_limit, vehicle=vehicle)
    sc = scales(cols, U_c, vehicle.params if vehicle is not None else None)
    th = default_thresholds(sc, fraction)
    for k, v in (thresholds or {}).items():
        if k not in th:
            raise KeyError(f"unknown threshold {k!r}; known: {', '.join(th)}")
        th[k] = float(v)
    t = np.asarray(cols["t"], dtype=float)
    pct = f"{fraction:.0%}"
    dr = f"{pct} of the reference's peak depth rate max |z_d'| = {sc['depth_rate']:.3g} m/s"
    fm = f"{pct} of the fin's pitch authority |M_uu_ds| U_c^2 delta_max = {sc['fin_moment']:.3g} N m"
    checks = [
        _signal_check(
            "w",
            "w = 0 (heave velocity)",
            "w",
            "m/s",
            th["w"],
            f"w enters the depth rate as w cos(theta): {dr}",
            t,
            cols["diag.w"],
        ),
        _signal_check(
            "w_dot",
            "w' = 0 (heave acceleration)",
            "w'",
            "m/s^2",
            th["w_dot"],
            f"w' enters the pitch equation as M_wdot w' (|M_wdot| = {sc['M_wdot']:.3g} kg m): "
            f"|M_wdot w'| at most {fm}",
            t,
            cols["diag.w_dot"],
        ),
        _signal_check(
            "u",
            "u = U_c (surge speed held)",
            "u - U_c",
            "m/s",
            th["u"],
            f"the fin's effectiveness goes with u^2: |u^2/U_c^2 - 1| <= {pct}",
            t,
            cols["diag.u_error"],
        ),
        _signal_check(
            "D1",
            "D_1 = U_c (theta - sin theta) small (small pitch angles)",
            "D_1",
            "m/s",
            th["D1"],
            f"D_1 is a depth-rate term: {dr}",
            t,
            cols["diag.D1"],
            note="the paper estimates D_1 (D1_hat) rather than neglecting it",
        ),
        _signal_check(
            "depth_rate",
            "z' = -U_c sin(theta) (eq. 2's depth kinematics)",
            "z' + U_c sin(theta)",
            "m/s",
            th["depth_rate"],
            dr,
            t,
            cols["diag.depth_rate_error"],
        ),
        _signal_check(
            "pitch_residual",
            "eq. 2's pitch dynamics (w = 0, u = U_c: no Munk moment, no heave coupling)",
            "(I_yy - M_qdot) (q' - eq. 2)",
            "N m",
            th["pitch_residual"],
            fm,
            t,
            cols["diag.pitch_residual_moment"],
        ),
        _signal_check(
            "roll",
            "motion in the vertical plane (no roll)",
            "phi",
            "rad",
            th["roll"],
            f"the stern plane's vertical share is cos(phi): 1 - cos(phi) <= {pct}",
            t,
            cols["diag.phi"],
        ),
    ]
    # unbounded fins: the command the controller wants vs the real fin limit
    unsat = diagnostics.controller_signal(cols, "delta_s_unsat")
    wanted = unsat if unsat is not None else np.asarray(cols["delta_s_cmd"], dtype=float)
    beyond = np.abs(wanted) > sc["fin_limit"] * (1 + 1e-9)
    frac = float(np.mean(beyond)) if len(beyond) else math.nan
    checks.append(
        Check(
            "fins",
            "unbounded fins",
            "commanded (unsaturated) delta_s",
            "rad",
            th["fins"],
            f"the controller's command exceeds the REMUS 100 limit of {sc['fin_limit']:.4g} rad in at most "
            f"{th['fins']:.0%} of the samples (the threshold is on that fraction)",
            _stats(t, wanted),
            bool(frac <= th["fins"]) if len(beyond) else None,
            float(t[np.argmax(beyond)]) if beyond.any() else None,
            frac,
            note=f"applied fin saturated in {np.mean(cols['diag.fin_saturated']):.1%} of the samples",
            threshold_text=f"beyond {sc['fin_limit']:.4g} rad in <= {th['fins']:.0%} of samples",
        )
    )
    # the NDO's estimate
    if "diag.D_out_hat" in cols:
        lo, hi = NDO_WINDOW
        m = (t >= lo) & (t < hi)
        d = np.asarray(cols["d_out"], dtype=float)
        err = np.asarray(cols["diag.ndo_error"], dtype=float)
        lump = np.asarray(cols["diag.ndo_lumped_error"], dtype=float)
        rms_d = float(np.sqrt(np.mean(d[m] ** 2))) if m.any() else math.nan
        rms_e = float(np.sqrt(np.mean(err[m] ** 2))) if m.any() else math.nan
        rms_l = float(np.sqrt(np.mean(lump[m] ** 2))) if m.any() else math.nan
        holds = None
        if m.any() and rms_d > 0:
            holds = bool(rms_e <= th["ndo"] * rms_d)
        bound = th["ndo"] * rms_d if math.isfinite(rms_d) and rms_d > 0 else math.nan
        over = np.abs(err) > (bound if math.isfinite(bound) else np.inf)
        checks.append(
            Check(
                "ndo",
                "the NDO's D_out_hat estimates the applied D_out",
                "D_out_hat - D_out",
                "N m",
                bound,
                f"RMS over {lo:g} <= t < {hi:g} s at most {th['ndo']:.0%} of RMS(D_out) there "
                f"({rms_d:.3g} N m); the threshold is {th['ndo']:.2f} x that",
                _stats(t, err),
                holds,
                float(t[np.argmax(over)]) if over.any() else None,
                float(np.mean(over)) if len(over) else math.nan,
                note=f"RMS over the window: {rms_e:.3g} N m against D_out, {rms_l:.3g} N m against the "
                "lumped D_out + pitch residual (what an NDO on eq. 2 actually estimates); the first failure "
                "and the time failing count the samples beyond the threshold",
                threshold_text=f"RMS over {lo:g}-{hi:g} s <= {format_number(bound)} N m",
            )
        )
    return checks, sc


def parameter_checks(params: VehicleParams | None = None) -> list[tuple[str, str, bool]]:
    """Assumptions that are properties of the model file: (assumption, measured, holds).

    Args:
        params: the run's vehicle parameters (default: the default vehicle's model file's).
    """
    p = params if params is not None else load_vehicle_params()
    r_b = np.asarray(p.r_B, dtype=float)
    return [
        (
            "x_B = z_B = 0 (body origin at the centre of buoyancy)",
            f"r_B = ({r_b[0]:g}, {r_b[1]:g}, {r_b[2]:g}) m",
            bool(r_b[0] == 0 and r_b[2] == 0),
        ),
        ("x_G = 0 (M_5 = 0)", f"x_G = {float(p.r_G[0]):g} m", bool(p.r_G[0] == 0)),
    ]


# ------------------------------------------------------------------------------------------
# figures


#: resolution of the report's PNGs [dots per inch]
DPI = 100

_PLOTTED = (
    ("w", "diag.w", "w [m/s]"),
    ("w_dot", "diag.w_dot", "w' [m/s^2]"),
    ("u", "diag.u_error", "u - U_c [m/s]"),
    ("D1", "diag.D1", "D_1 [m/s]"),
    ("depth_rate", "diag.depth_rate_error", "z' + U_c sin(theta) [m/s]"),
    ("pitch_residual", "diag.pitch_residual_moment", "pitch residual [N m]"),
    ("roll", "diag.phi", "phi [rad]"),
)


def assumption_figure(
    cols: Mapping[str, np.ndarray],
    checks: Sequence[Check],
    path: pathlib.Path,
    title: str,
    fin_limit: float | None = None,
) -> pathlib.Path:
    """One panel per time-series assumption: the neglected term and its threshold (dashed).

    ``fin_limit`` [rad]: the vehicle's own fin limit drawn on the fin panel (default: the default
    vehicle's model file's).
    """
    by_key = {c.key: c for c in checks}
    fig, axes = plotting.figure(4, 2, height=1.7)
    t = cols["t"]
    for ax, (key, col, label) in zip(axes.flat, _PLOTTED):
        ax.plot(t, cols[col], lw=0.9, color="C0")
        th = by_key[key].threshold
        plotting.limit_lines(ax, -th, th, None)
        ff = by_key[key].first_failure
        if ff is not None:
            ax.axvline(ff, color="C3", lw=0.6, alpha=0.6)
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=7)
    ax = axes.flat[7]
    ax.plot(
        t,
        cols["delta_s_cmd"]
        if "ctrl.depth.delta_s_unsat" not in cols and "ctrl.delta_s_unsat" not in cols
        else diagnostics.controller_signal(cols, "delta_s_unsat"),
        lw=0.8,
        color="C1",
        label="wanted",
    )
    ax.plot(t, cols["delta_s"], lw=0.9, color="C0", label="applied")
    lim = fin_limit if fin_limit is not None else load_vehicle_params().fin_limit
    plotting.limit_lines(ax, -lim, lim, None)
    wanted = ax.lines[0].get_ydata()
    plotting.clip_axis(
        ax, t, {"wanted": wanted, "applied": cols["delta_s"]}, "rad", band=(-3.5 * lim, 3.5 * lim)
    )
    ax.set_ylabel("delta_s [rad]", fontsize=8)
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(alpha=0.3)
    ax.tick_params(labelsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]", fontsize=8)
    fig.suptitle(title, fontsize=9)
    return plotting.save(fig, path, dpi=DPI)


def ndo_figure(cols: Mapping[str, np.ndarray], path: pathlib.Path, title: str) -> pathlib.Path | None:
    """D_out applied, the lumped D_out (D_out + pitch residual) and the NDO's D_out_hat."""
    if "diag.D_out_hat" not in cols:
        return None
    fig, axes = plotting.figure(2, height=2.0)
    t = cols["t"]
    ax = axes[0, 0]
    ax.plot(t, cols["d_out"], lw=1.0, label="D_out applied")
    ax.plot(t, cols["diag.lumped_d_out"], lw=0.8, label="D_out + pitch residual (lumped)")
    ax.plot(t, cols["diag.D_out_hat"], lw=0.8, ls="--", label="D_out_hat (NDO)")
    hi = np.nanmax(np.abs(np.concatenate([cols["d_out"], cols["diag.lumped_d_out"]])))
    ax.set_ylim(-1.3 * max(hi, 1.0), 1.3 * max(hi, 1.0))
    ax.set_ylabel("pitch moment [N m]", fontsize=8)
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(alpha=0.3)
    ax = axes[1, 0]
    ax.semilogy(t, np.abs(cols["diag.ndo_error"]) + 1e-12, lw=0.8, label="|D_out_hat - D_out|")
    ax.semilogy(t, np.abs(cols["diag.ndo_lumped_error"]) + 1e-12, lw=0.8, label="|D_out_hat - lumped|")
    ax.set_ylabel("error [N m]", fontsize=8)
    ax.set_xlabel("t [s]", fontsize=8)
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(alpha=0.3)
    fig.suptitle(title, fontsize=9)
    return plotting.save(fig, path, dpi=DPI)


# ------------------------------------------------------------------------------------------
# loading runs


@dataclasses.dataclass
class Run:
    """A run folder's contents.

    Attributes:
        folder: the run folder.
        summary: its summary.json (None if missing).
        columns: its time series, with the ``diag.*`` columns.
        U_c: the reduced model's surge speed for this run [m/s].
        label: a short name (scenario name and plant kind).
        vehicle: the vehicle the run flew, with its ``plant.overrides`` and its own (model file's)
            fin limit (:func:`auv_env.core.vehicle.vehicle_of` with ``actuators=False``).
    """

    folder: pathlib.Path
    summary: dict[str, Any] | None
    columns: dict[str, np.ndarray]
    U_c: float
    label: str
    vehicle: Vehicle | None = None

    @property
    def plant(self) -> str:
        """The plant kind (``mujoco6dof``, ``reduced3``, or ``?``)."""
        return str(((self.summary or {}).get("settings") or {}).get("plant", {}).get("kind", "?"))


def load_run(folder: str | pathlib.Path) -> Run:
    """Reads a run folder (``timeseries.parquet``, ``summary.json``) and adds the diagnostics if missing.

    Raises:
        AssumptionsError: no time series in the folder.
    """
    folder = pathlib.Path(folder)
    if not (folder / outputs.TIMESERIES).exists():
        raise AssumptionsError(f"{folder} has no {outputs.TIMESERIES} (is it a run folder?)")
    summary = outputs.read_summary(folder)
    settings = (summary or {}).get("settings") or {}
    cols = outputs.read_timeseries(folder)
    u_c = diagnostics.settings_u_c(settings)

    vehicle = vehicle_of(settings, actuators=False)
    if "diag.pitch_residual" not in cols:
        fin = diagnostics.settings_fin_limit(settings)
        diagnostics.add_diagnostics(cols, U_c=u_c, fin_limit=fin, vehicle=vehicle)
    name = (summary or {}).get("scenario") or folder.name
    kind = settings.get("plant", {}).get("kind", "?")
    return Run(folder, summary, cols, u_c, f"{name} ({kind})", vehicle)


# ------------------------------------------------------------------------------------------
# markdown


def checks_table(checks: Sequence[Check]) -> list[str]:
    """The checks as a markdown table (max abs and RMS per window, threshold, verdict, first failure)."""
    wl = [w[0] for w in WINDOWS]
    head = (
        "| assumption | measured [unit] | "
        + " | ".join(f"max, RMS ({w})" for w in wl)
        + " | threshold | holds | first failure [s] | time failing |"
    )
    lines = [head, "|" + "---|" * (6 + len(wl))]
    for c in checks:
        cells = [f"{format_number(c.stats[w][0])}, {format_number(c.stats[w][1])}" for w in wl]
        verdict = "-" if c.holds is None else ("**holds**" if c.holds else "**fails**")
        lines.append(
            f"| {c.assumption} | {c.signal} [{c.unit}] | "
            + " | ".join(cells)
            + f" | {c.threshold_text or format_number(c.threshold)} | {verdict} | "
            + f"{format_number(c.first_failure)}"
            + f" | {c.fraction_failing:.1%} |"
        )
    return lines


def _verdict_sentence(checks: Sequence[Check]) -> str:
    failing = [c for c in checks if c.holds is False]
    if not failing:
        return "Every measured assumption holds on this run."
    parts = [
        f"{c.key} (from t = {format_number(c.first_failure)} s, {c.fraction_failing:.0%} of the time)"
        for c in failing
    ]
    return "Failing: " + "; ".join(parts) + "."


def run_section(
    run: Run,
    checks: Sequence[Check],
    sc: Mapping[str, float],
    figures: Sequence[pathlib.Path],
    out: pathlib.Path,
) -> list[str]:
    """The markdown of one run's assumptions."""
    s = run.summary or {}
    t_end = float(run.columns["t"][-1]) if len(run.columns["t"]) else math.nan
    lines = [
        f"## {run.label}",
        "",
        f"Run folder: `{run.folder}`; status: {s.get('status', '?')}"
        + (
            f" (failed at t = {format_number(s.get('failed_at'))} s: {str(s.get('error'))[:160]})"
            if s.get("status") == "failed"
            else ""
        )
        + f"; {len(run.columns['t'])} samples to t = {format_number(t_end)} s.",
        "",
        f"Scales: U_c = {sc['U_c']:.3g} m/s; peak reference depth rate {sc['depth_rate']:.3g} m/s; fin "
        f"pitch authority {sc['fin_moment']:.3g} N m (fin limit {sc['fin_limit']:.4g} rad).",
        "",
        _verdict_sentence(checks),
        "",
    ]
    lines += checks_table(checks)
    lines += ["", "Thresholds and why:", ""]
    for c in checks:
        lines.append(
            f"- {c.key}: {c.threshold_text or (format_number(c.threshold) + ' ' + c.unit)}: "
            + f"{c.justification}."
            + (f" Note: {c.note}." if c.note else "")
        )
    lines += ["", "From the model file:", ""]
    for a, meas, ok in parameter_checks(run.vehicle.params if run.vehicle is not None else None):
        lines.append(f"- {a}: {meas}: {'holds' if ok else 'fails'}.")
    lines.append("")
    for f in figures:
        lines += [f"![{f.stem}]({f.relative_to(out).as_posix()})", ""]
    return lines


# ------------------------------------------------------------------------------------------
# comparison of two runs


def _metrics(run: Run) -> dict[str, Any]:

    if run.summary and run.summary.get("metrics"):
        return {k: from_json_float(v) for k, v in run.summary["metrics"].items()}
    return metrics.compute_metrics(run.columns)


COMPARED_METRICS = (
    ("rms_depth_error", "RMS e, t >= 10 s [m]"),
    ("max_depth_error", "max abs e, t >= 10 s [m]"),
    ("rms_depth_error_disturbance", "RMS e, 20 <= t < 40 s [m]"),
    ("rms_depth_error_late", "RMS e, t >= 60 s [m]"),
    ("max_abs_delta_s", "max abs delta_s [rad]"),
    ("saturation_fraction", "saturated [-]"),
    ("chattering_index", "chattering [rad/s]"),
    ("disturbance_estimate_rms_error", "RMS(D_out_hat - D_out) [N m]"),
)


def comparison_figure(runs: Sequence[Run], path: pathlib.Path, title: str = "") -> pathlib.Path:
    """Overlays of depth (and reference), pitch, fin and the estimates D_out_hat and D1_hat."""
    fig, axes = plotting.figure(5, height=1.8)
    ax = axes[:, 0]
    for i, r in enumerate(runs):
        c, t = r.columns, r.columns["t"]
        ax[0].plot(t, c["z"], lw=1.0, color=f"C{i}", label=r.label)
        ax[1].plot(t, c["theta"], lw=0.9, color=f"C{i}")
        ax[2].plot(t, c["delta_s"], lw=0.9, color=f"C{i}")
        est = diagnostics.controller_signal(c, "D_out_hat")
        if est is not None:
            ax[3].plot(t, est, lw=0.9, color=f"C{i}")
        d1 = diagnostics.controller_signal(c, "D1_hat")
        if d1 is not None:
            ax[4].plot(t, d1, lw=0.9, color=f"C{i}", label=f"D1_hat {r.plant}")
        ax[4].plot(t, c["diag.D1"], lw=0.7, ls=":", color=f"C{i}", label=f"D_1 {r.plant}")
    r0 = runs[0]
    ax[0].plot(r0.columns["t"], r0.columns["z_ref"], "k--", lw=0.8, label="z_d")
    ax[3].plot(r0.columns["t"], r0.columns["d_out"], "k--", lw=0.8, label="D_out")
    lim = r0.vehicle.fin_limit if r0.vehicle is not None else load_vehicle_params().fin_limit
    plotting.limit_lines(ax[2], -lim, lim, None)
    zs = np.concatenate([r.columns["z"] for r in runs] + [r0.columns["z_ref"]])
    lo, hi = np.nanmin(zs), np.nanmax(zs)
    ax[0].set_ylim(hi + 0.05 * (hi - lo + 1), lo - 0.05 * (hi - lo + 1))  # depth axis points down
    ax[0].legend(fontsize=7, loc="lower right")
    ax[3].legend(fontsize=7, loc="upper right")
    ax[4].legend(fontsize=6, loc="upper right", ncol=2)
    d1 = np.concatenate([r.columns["diag.D1"] for r in runs])
    d1_all = {
        f"D1_hat (run {i})": diagnostics.controller_signal(r.columns, "D1_hat") for i, r in enumerate(runs)
    }
    d1_scale = max(float(np.nanmax(np.abs(d1))) if d1.size else 0.0, 0.05)
    plotting.clip_axis(
        ax[4],
        r0.columns["t"],
        {k: v for k, v in d1_all.items() if v is not None and len(v) == len(r0.columns["t"])},
        "m/s",
        band=(-3.0 * d1_scale, 3.0 * d1_scale),
    )
    plotting.degrees_twin(ax[1])
    plotting.degrees_twin(ax[2])
    for a, lab in zip(ax, ("depth z [m]", "pitch [rad]", "delta_s [rad]", "D_out_hat [N m]", "D_1 [m/s]")):
        a.set_ylabel(lab, fontsize=8)
        a.grid(alpha=0.3)
        a.tick_params(labelsize=7)
    ds = np.concatenate([r.columns["delta_s"] for r in runs])
    m = float(np.nanmax(np.abs(ds))) if len(ds) else 1.0
    band = min(m, 10 * lim / 1.2) + 1e-3
    plotting.clip_axis(
        ax[2], np.concatenate([r.columns["t"] for r in runs]), {"delta_s": ds}, "rad", band=(-band, band)
    )
    est_all = [diagnostics.controller_signal(r.columns, "D_out_hat") for r in runs]
    scale = max([float(np.nanmax(np.abs(r0.columns["d_out"]))) if len(r0.columns["d_out"]) else 1.0, 1.0])
    if any(e is not None for e in est_all):
        t_all = np.concatenate([r.columns["t"] for r, e in zip(runs, est_all) if e is not None])
        e_all = np.concatenate([e for e in est_all if e is not None])
        plotting.clip_axis(ax[3], t_all, {"D_out_hat": e_all}, "N m", band=(-3.2 * scale, 3.2 * scale))
    ax[-1].set_xlabel("t [s]", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    return plotting.save(fig, path, dpi=DPI)


def comparison_table(runs: Sequence[Run]) -> list[str]:
    """Metrics of several runs side by side (markdown)."""
    lines = ["| metric | " + " | ".join(r.label for r in runs) + " |", "|---|" + "---|" * len(runs)]
    mets = [_metrics(r) for r in runs]
    for key, label in COMPARED_METRICS:
        lines.append(f"| {label} | " + " | ".join(format_number(m.get(key)) for m in mets) + " |")
    lines.append("| status | " + " | ".join(str((r.summary or {}).get("status", "?")) for r in runs) + " |")
    return lines


def comparison_section(runs: Sequence[Run], out: pathlib.Path, name: str = "compare") -> list[str]:
    """Figure and table comparing runs (e.g. the same scenario on both plants)."""
    fig = comparison_figure(runs, out / f"{name}.png", " vs ".join(r.label for r in runs))
    return (
        ["## Side by side", ""]
        + comparison_table(runs)
        + ["", f"![{name}]({fig.relative_to(out).as_posix()})", ""]
    )


# ------------------------------------------------------------------------------------------
# the report


def write_report(
    run_folder: str | pathlib.Path,
    out: str | pathlib.Path | None = None,
    *,
    compare: str | pathlib.Path | None = None,
    fraction: float = DEFAULT_FRACTION,
    thresholds: Mapping[str, float] | None = None,
) -> pathlib.Path:
    """Writes ``OUT/assumptions.md`` with its figures and ``OUT/assumptions.json`` (the numbers).

    Args:
        run_folder: a run folder.
        out: where to write (default ``RUN_FOLDER/assumptions/``).
        compare: a second run folder (same scenario, e.g. on the other plant) to show side by side;
            its assumptions are reported too.
        fraction: the fraction of the competing scales (see the module docstring).
        thresholds: threshold overrides by check key.

    Returns:
        The path of ``assumptions.md``.
    """
    run = load_run(run_folder)
    others = [load_run(compare)] if compare is not None else []
    out = pathlib.Path(out) if out is not None else run.folder / "assumptions"
    out.mkdir(parents=True, exist_ok=True)
    lines = [
        "# The paper's assumptions, measured",
        "",
        "Chen et al. (2016) design ATSMC + NDO on their eq. (2): w = 0, w' = 0, u = U_c, x_B = z_B = 0, "
        "D_1 = U_c (theta - sin theta) small, unbounded fins. Each row measures one of them on this run "
        "(module `auv_env.analysis.assumptions`; a term counts as small when it stays below "
        f"{fraction:.0%} of the scale it competes with, over the whole run).",
        "",
    ]
    record: dict[str, Any] = {"fraction": fraction, "runs": []}
    for i, r in enumerate([run, *others]):
        checks, sc = check_run(
            r.columns, U_c=r.U_c, fraction=fraction, thresholds=thresholds, vehicle=r.vehicle
        )
        tag = f"run{i}"
        fin = r.vehicle.fin_limit if r.vehicle is not None else None
        figs = [assumption_figure(r.columns, checks, out / f"{tag}_assumptions.png", r.label, fin)]
        nd = ndo_figure(r.columns, out / f"{tag}_ndo.png", r.label)
        if nd is not None:
            figs.append(nd)
        lines += run_section(r, checks, sc, figs, out)
        record["runs"].append(
            {
                "folder": str(r.folder),
                "label": r.label,
                "scales": sc,
                "checks": [dataclasses.asdict(c) for c in checks],
            }
        )
    if others:
        lines += comparison_section([run, *others], out)
    atomic_write_bytes(out / "assumptions.json", (json.dumps(to_json(record), indent=2) + "\n").encode())
    path = out / "assumptions.md"
    atomic_write_bytes(path, ("\n".join(lines) + "\n").encode())
    return path
