"""The markdown tables of the paper reproduction and the study: each function one table or section.

Every function returns lines (or text) and reads nothing: the numbers come in as arguments.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from auv_env.views.plotting import format_number as fmt

#: the paper reproduction's table: metric, header, format
PAPER_TABLE = (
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


def paper_metrics_table(metrics: Mapping[str, Mapping[str, float]], labels: Mapping[str, str]) -> str:
    """Markdown: one row per run (run key -> its metrics), the columns of :data:`PAPER_TABLE`."""
    head = "| controller | " + " | ".join(h for _, h, _ in PAPER_TABLE) + " |"
    rule = "|---|" + "---|" * len(PAPER_TABLE)
    rows = []
    for key, m in metrics.items():
        vals = [("n/a" if math.isnan(m[k]) else f.format(m[k])) for k, _, f in PAPER_TABLE]
        rows.append(f"| {labels.get(key, key)} | " + " | ".join(vals) + " |")
    return "\n".join([head, rule, *rows]) + "\n"


def cases_table(
    facts: Mapping[str, Mapping[str, Any]], keys: Sequence[str], labels: Mapping[str, str], fin_limit: float
) -> list[str]:
    """Markdown: one row per run (verdict, depth errors, fin use, pitch, speed, chattering)."""
    head = (
        "| run | verdict | RMS e, t>=10 s [m] | max abs e, t>=10 s [m] | RMS e, 20<=t<40 s [m] | "
        f"RMS e, t>=60 s [m] | fin saturated [-] | commanded beyond {fin_limit:g} rad [-] | "
        "max abs commanded delta_s [rad] | max abs theta, t>=10 s [deg] | min u [m/s] | chattering [rad/s] |"
    )
    lines = [head, "|" + "---|" * 12]
    for k in keys:
        f = facts[k]
        v = f["verdict"] + (f" at t = {fmt(f['failed_at'])} s" if f["status"] != "ok" else "")
        lines.append(
            f"| {labels[k]} | {v} | {fmt(f.get('rms_depth_error'))} | {fmt(f.get('max_depth_error'))} | "
            f"{fmt(f.get('rms_depth_error_disturbance'))} | {fmt(f.get('rms_depth_error_late'))} | "
            f"{fmt(f.get('saturation_fraction'))} | {fmt(f['fin_beyond_limit_fraction'])} | "
            f"{fmt(f['max_abs_delta_s_cmd'])} | {fmt(f['max_abs_theta_deg'])} | {fmt(f['min_u'])} | "
            f"{fmt(f.get('chattering_index'))} |"
        )
    return lines


def assumption_matrix(checks: Mapping[str, Sequence[Any]], labels: Mapping[str, str]) -> list[str]:
    """Markdown: per assumption, max abs size (whole run) and verdict for each run, and the threshold.

    Args:
        checks: run key -> its :class:`auv_env.analysis.assumptions.Check` list (same order for every run).
        labels: run key -> column header.
    """
    keys = list(checks)
    first = checks[keys[0]]
    lines = [
        "| assumption | threshold | " + " | ".join(labels[k] for k in keys) + " |",
        "|---|---|" + "---|" * len(keys),
    ]
    for i, c0 in enumerate(first):
        cells = []
        for k in keys:
            c = checks[k][i]
            if c.key == "fins":
                size = f"{c.fraction_failing:.0%} beyond"
            elif c.key == "ndo":
                size = fmt(float(c.note.split("RMS over the window: ")[1].split(" N m")[0])) + " RMS"
            else:
                size = fmt(c.stats["all"][0])
            verdict = (
                "-" if c.holds is None else ("holds" if c.holds else f"**fails** at {fmt(c.first_failure)} s")
            )
            cells.append(f"{size}: {verdict}")
        th = c0.threshold_text or f"{fmt(c0.threshold)} {c0.unit}"
        lines.append(f"| {c0.assumption} [{c0.unit}] | {th} | " + " | ".join(cells) + " |")
    return lines


def steady_fin_table(
    facts: Mapping[str, Mapping[str, Any]], keys: Sequence[str], labels: Mapping[str, str]
) -> list[str]:
    """Markdown: fin use in steady state (t >= 60 s) of some runs."""
    lines = [
        "Fin use in steady state (t >= 60 s):",
        "",
        "| run | min delta_s [rad] | max delta_s [rad] | saturated [-] |",
        "|---|---|---|---|",
    ]
    for k in keys:
        f = facts[k]
        lines.append(
            f"| {labels[k]} | {fmt(f['late_delta_s_min'])} | {fmt(f['late_delta_s_max'])} | "
            f"{fmt(f['late_saturation_fraction'])} |"
        )
    return lines


def sweep_tables(grid: Mapping[str, Any], controller_labels: Mapping[str, str]) -> list[str]:
    """Markdown: one amplitude x period table of RMS(z - z_d) over t >= 60 s per controller."""
    lines: list[str] = []
    for name, label in controller_labels.items():
        g = grid["controllers"][name]
        lines += [
            f"{label}:",
            "",
            "| A [m] \\ T [s] | " + " | ".join(f"{p:g}" for p in grid["periods"]) + " |",
            "|---|" + "---|" * len(grid["periods"]),
        ]
        for i, a in enumerate(grid["amplitudes"]):
            lines.append(
                f"| {a:g} | "
                + " | ".join(
                    "div" if g["status"][i][k] == "failed" else fmt(g["rms_late"][i][k])
                    for k in range(len(grid["periods"]))
                )
                + " |"
            )
        lines.append("")
    return lines


def limits_lines(lim: Mapping[str, Any]) -> list[str]:
    """Markdown bullets: the physical limit (:func:`studies.trim.physical_limits`)."""
    lv, dv, cl = lim["trim_level"], lim["trim_dive_peak"], lim["trim_climb_peak"]
    fa, fin = lim["fin_moment_authority"], lim["fin_limit"]
    return [
        f"- fin pitch-moment authority |M_uu_ds| U_c^2 delta_max = {fa:.3f} N m "
        f"({lim['fin_pitch_acceleration']:.3f} rad/s^2 on I_yy - M_qdot = {lim['I_eff']:.3f} kg m^2)",
        f"- Munk moment M_uw U_c w = {lim['munk_per_w']:.2f} N m per m/s of w: equal to the whole fin "
        f"authority at w = {lim['w_munk_equals_fin']:.4f} m/s",
        f"- peak D_out {lim['d_out_peak']:.2f} N m = {lim['d_out_peak'] / fa:.2f} x the fin authority",
        f"- net buoyancy W - B = {lim['net_buoyancy']:.1f} N; level trim at {lim['U_c']} m/s: delta_s = "
        f"{lv['delta_s']:.4f} rad ({lv['delta_s'] / fin:.0%} of the limit), theta = "
        f"{math.degrees(lv['theta']):.2f} deg, w = {lv['w']:.4f} m/s, thrust {lv['thrust']:.3f} N",
        f"- reference peak depth rate {lim['reference_peak_rate']:.3f} m/s = flight path "
        f"{lim['reference_peak_flight_path_deg']:.1f} deg; peak depth acceleration "
        f"{lim['reference_peak_accel']:.3f} m/s^2",
        f"- steady dive at the peak rate: delta_s = {dv['delta_s']:.4f} rad, theta = "
        f"{math.degrees(dv['theta']):.1f} deg; steady climb: delta_s = {cl['delta_s']:.4f} rad "
        f"({abs(cl['delta_s']) / fin:.0%} of the limit), theta = {math.degrees(cl['theta']):.1f} deg",
        f"- steepest steady climb within the fin limit: {lim['steepest_climb_within_limit_deg']} deg "
        "(2 deg grid)",
        "- open-loop eigenvalues of the linearized vertical plane (w, q, theta, z; speed held): "
        + ", ".join(f"{re:.3f}{im:+.3f}j" for re, im in lim["open_loop_eigenvalues"]),
        f"- fin left beyond the level trim, nose up: {lim['nose_up_margin']:.4f} rad",
        f"- linearized fin amplitude to track A = {lim['reference_amplitude']:g} m: "
        + ", ".join(f"T = {p:g} s: {v:.3f} rad" for p, v in lim["fin_amplitude_for_reference"].items()),
        "- largest amplitude within that margin: "
        + ", ".join(f"T = {p:g} s: {v:.2f} m" for p, v in lim["max_amplitude_within_margin"].items()),
    ]
