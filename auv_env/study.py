"""The study of ``docs/assumptions.md``: the paper's assumptions and controller on the full 6-DOF plant.

Regenerates every number and figure of that page (about 2 minutes on 2 cores)::

    python -m auv_env.study docs/assumptions --runs runs/study

Cases (scenario files ``scenarios/study_*.toml``, all on ``mujoco6dof`` with the paper's reference,
D_out and z(0) = 4 m unless noted):

1. ``study_case1_unlimited``: the paper's ATSMC+NDO (Case 1 parameters), unlimited fins, the nominal
   thrust of 3.86 N (no speed loop: u = U_c is assumed, not enforced).
2. ``study_case2_limited``: the same with the REMUS 100's +-13.6 deg fins.
3. ``study_case3_speed_loop``: the same with ``speed_pi`` holding U_c = 1.54 m/s.
4. ``study_controllers``: ``atsmc_ndo``, ``atsmc_ndo_sat`` and ``pid_depth`` on cases 2 and 3.
5. ``study_reference_sweep``: reference amplitude x period for the three controllers (case 3's
   conditions, no D_out, started on the reference).
6. Waves (no runs): the pitch moment that real seas exert on the vehicle on the paper's path
   (sea states 3-5, head and following, 5 m and 2 m), against the paper's D_out
   (:func:`auv_env.wave_moment.wave_case`).

Alongside: the same scenario on the reduced plant (``paper_case1``), the paper's controller told
the fin limit, an ablation of the saturation-aware variant, and the physical limits (steady trim of
the stern plane against the flight-path angle, and the linearized fin demand of a sinusoidal depth
reference), computed on the 6-DOF model itself. Outputs in OUT_DIR: ``results.md`` (every table),
``results.json`` (every number), ``fig_*.png``, and ``reports/<case>/assumptions.md`` (the
``auv assumptions`` report of the main runs, each beside its reduced-plant counterpart).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import pathlib
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from auv_env import assumptions, outputs, paths
from auv_env.vehicle import load_vehicle_params

#: the REMUS 100's stern-plane limit [rad]
FIN = 0.2374
#: the paper's surge speed [m/s] and reference (z_d = 5 + 1.5 sin(pi t / 10))
U_C = 1.54
REF_AMPLITUDE, REF_PERIOD = 1.5, 20.0

_SAT = "controller.depth.name=atsmc_ndo_sat"


@dataclasses.dataclass(frozen=True)
class StudyRun:
    """One run of the study.

    Attributes:
        key: identifier (tables, files).
        label: human-readable name.
        scenario: scenario file name in ``scenarios/``.
        overrides: ``--set`` style overrides.
    """

    key: str
    label: str
    scenario: str
    overrides: tuple[str, ...] = ()


RUNS = (
    StudyRun("reduced_case1", "reduced3, paper's Case 1 (unlimited fins)", "paper_case1.toml"),
    StudyRun(
        "reduced_case1_limited",
        "reduced3, Case 1 with +-13.6 deg fins",
        "paper_case1.toml",
        ("actuators.fin_limit=0.2374",),
    ),
    StudyRun("case1", "case 1: 6-DOF, unlimited fins, constant thrust", "study_case1_unlimited.toml"),
    StudyRun("case2", "case 2: 6-DOF, +-13.6 deg fins, constant thrust", "study_case2_limited.toml"),
    StudyRun("case3", "case 3: 6-DOF, +-13.6 deg fins, speed loop", "study_case3_speed_loop.toml"),
    StudyRun(
        "case3_unlimited",
        "case 3 with unlimited fins (= paper_case1_6dof)",
        "study_case3_speed_loop.toml",
        ("actuators.fin_limit=inf",),
    ),
    StudyRun(
        "case2_told",
        "case 2, atsmc_ndo told the limit (delta_max)",
        "study_case2_limited.toml",
        ("controller.depth.delta_max=0.2374",),
    ),
    StudyRun(
        "case3_told",
        "case 3, atsmc_ndo told the limit (delta_max)",
        "study_case3_speed_loop.toml",
        ("controller.depth.delta_max=0.2374",),
    ),
    StudyRun(
        "sat_reduced",
        "reduced3, atsmc_ndo_sat, +-13.6 deg fins",
        "study_case2_limited.toml",
        ("plant.kind=reduced3", "plant.surge_speed=1.54", _SAT),
    ),
    StudyRun(
        "sat_unlimited_no_dout",
        "case 3 without D_out, unlimited fins, atsmc_ndo_sat told none: the fin the reference needs",
        "study_case3_speed_loop.toml",
        (_SAT, "actuators.fin_limit=inf", "controller.depth.delta_max=inf", "disturbance.d_out.kind=none"),
    ),
    # ablation of the saturation-aware variant on case 3: one ingredient removed at a time
    StudyRun(
        "abl_no_antiwindup",
        "without anti-windup",
        "study_case3_speed_loop.toml",
        (_SAT, "controller.depth.anti_windup=none"),
    ),
    StudyRun(
        "abl_unbounded",
        "without the bounds on alpha_1, alpha_2 (theta_max 1.5 rad, q_max 100 rad/s)",
        "study_case3_speed_loop.toml",
        (_SAT, "controller.depth.theta_max=1.5", "controller.depth.q_max=100"),
    ),
    StudyRun(
        "abl_cross_term",
        "with eq. 15's cross term U_c S1",
        "study_case3_speed_loop.toml",
        (_SAT, "controller.depth.cross_term=paper"),
    ),
    StudyRun(
        "abl_paper_model",
        "with eq. 2's pitch model (w = 0, u = U_c)",
        "study_case3_speed_loop.toml",
        (_SAT, "controller.depth.pitch_model=paper"),
    ),
    StudyRun(
        "abl_slow_ndo",
        "with the paper's NDO gain h3 = 1",
        "study_case3_speed_loop.toml",
        (_SAT, "controller.depth.h3=1.0"),
    ),
    StudyRun(
        "abl_slow_ndo_paper_model",
        "with h3 = 1 and eq. 2's pitch model",
        "study_case3_speed_loop.toml",
        (_SAT, "controller.depth.h3=1.0", "controller.depth.pitch_model=paper"),
    ),
    StudyRun(
        "abl_paper_gains",
        "with the paper's Case 1 gains",
        "study_case3_speed_loop.toml",
        (
            _SAT,
            "controller.depth.k1=1.2",
            "controller.depth.k2=1.8",
            "controller.depth.m1=1.1",
            "controller.depth.m2=1.1",
            "controller.depth.h3=1.0",
            "controller.depth.eps1=0.1",
            "controller.depth.K_Omega1=0.5",
        ),
    ),
)
CONTROLLERS = ("atsmc_ndo", "atsmc_ndo_sat", "pid_depth")
CONTROLLER_LABELS = {
    "atsmc_ndo": "ATSMC+NDO (paper)",
    "atsmc_ndo_sat": "ATSMC+NDO, saturation-aware",
    "pid_depth": "cascaded PID",
}


# ------------------------------------------------------------------------------------------
# the physical limits, on the 6-DOF model itself


class _Probe:
    """Body accelerations of the 6-DOF model at a vertical-plane state, through the plant's public API.

    A plant with a 1 microsecond Euler step is reset to the state and advanced one step under the
    command: the accelerations it reports belong to that state to within 1e-6 relative.
    """

    def __init__(self) -> None:
        from auv_env.plants.mujoco6dof import Mujoco6DOF

        self.plant = Mujoco6DOF(timestep=1e-6, integrator="Euler", fin_limit=None, scene=False)

    def __call__(
        self, theta: float, u: float, w: float, q: float, delta_s: float, thrust: float
    ) -> tuple[np.ndarray, float]:
        from auv_env.contracts import Command, InitialState

        self.plant.reset(
            InitialState(position_ned=(0.0, 0.0, 50.0), euler=(0.0, theta, 0.0), nu=(u, 0.0, w, 0.0, q, 0.0))
        )
        s = self.plant.advance(1e-6, Command(delta_s=delta_s, delta_r=0.0, thrust=thrust))
        return np.asarray(s.nu_dot), float(s.position_dot[2])


def vertical_trim(
    probe: _Probe, depth_rate: float, u: float = U_C, guess: Sequence[float] | None = None
) -> dict[str, float]:
    """Steady straight flight at surge speed u [m/s] and depth rate z' [m/s] (positive diving).

    Returns:
        theta [rad], w [m/s], delta_s [rad] and thrust [N] with u' = w' = q' = 0 and the given z'.
    """
    import scipy.optimize

    def res(x: np.ndarray) -> list[float]:
        th, w, ds, thrust = x
        nd, zd = probe(th, u, w, 0.0, ds, thrust)
        return [nd[0], nd[2], nd[4], zd - depth_rate]

    x0 = list(guess) if guess is not None else [0.0, 0.0, 0.0, 3.86]
    x, info, ier, msg = scipy.optimize.fsolve(res, x0, full_output=True, xtol=1e-12)
    th, w, ds, thrust = (float(v) for v in x)
    return {
        "theta": th,
        "w": w,
        "delta_s": ds,
        "thrust": thrust,
        "depth_rate": depth_rate,
        "flight_path": -math.asin(max(-1.0, min(1.0, depth_rate / math.hypot(u, w)))),
        "residual": float(np.max(np.abs(info["fvec"]))),
        "converged": ier == 1,
    }


def linearize(
    probe: _Probe, trim: Mapping[str, float], u: float = U_C, h: float = 1e-5
) -> tuple[np.ndarray, np.ndarray]:
    """A, B of the vertical plane about a trim, states (w, q, theta, z), input delta_s; u held.

    Central differences of the 6-DOF model's accelerations (the speed held as a speed loop would).
    """
    th0, w0, ds0, t0 = trim["theta"], trim["w"], trim["delta_s"], trim["thrust"]

    def f(x: np.ndarray, dds: float) -> np.ndarray:
        w, q, th, _ = x
        nd, zd = probe(th0 + th, u, w0 + w, q, ds0 + dds, t0)
        return np.array([nd[2], nd[4], q, zd])

    a = np.zeros((4, 4))
    for i in range(4):
        e = np.zeros(4)
        e[i] = h
        a[:, i] = (f(e, 0.0) - f(-e, 0.0)) / (2 * h)
    b = (f(np.zeros(4), h) - f(np.zeros(4), -h)) / (2 * h)
    return a, b


def depth_gain(a: np.ndarray, b: np.ndarray, period: float) -> float:
    """|G(j 2 pi / period)| from delta_s to z [m/rad] of the linearized vertical plane."""
    om = 2 * math.pi / period
    return float(abs(np.linalg.solve(1j * om * np.eye(4) - a, b)[3]))


def physical_limits() -> dict[str, Any]:
    """The numbers behind the physical limit (see ``docs/assumptions.md``, "The physical limit")."""
    p = load_vehicle_params()
    probe = _Probe()
    i_eff = float(p.inertia_origin[1] - p.coef["M_qdot"])
    fin_moment = abs(p.coef["M_uuds"]) * U_C**2 * FIN
    peak_rate = REF_AMPLITUDE * 2 * math.pi / REF_PERIOD
    trims, guess = [], None
    for gamma_deg in range(-36, 37, 2):  # flight-path angle, positive climbing
        zd = -U_C * math.sin(math.radians(gamma_deg))
        tr = vertical_trim(probe, zd, guess=guess)
        guess = (tr["theta"], tr["w"], tr["delta_s"], tr["thrust"])
        tr["gamma_deg"] = gamma_deg
        trims.append(tr)
    level = vertical_trim(probe, 0.0)
    dive = vertical_trim(probe, peak_rate)
    climb = vertical_trim(probe, -peak_rate)
    a, b = linearize(probe, level)
    periods = [10.0, 15.0, 20.0, 30.0, 45.0, 60.0, 100.0]
    gains = {per: depth_gain(a, b, per) for per in periods}
    margin = FIN - abs(level["delta_s"])  # fin left beyond the level trim in the nose-up direction
    climbable = [t for t in trims if abs(t["delta_s"]) <= FIN]
    return {
        "U_c": U_C,
        "fin_limit": FIN,
        "I_eff": i_eff,
        "fin_moment_authority": fin_moment,
        "fin_pitch_acceleration": fin_moment / i_eff,
        "munk_per_w": p.coef["M_uw"] * U_C,  # N m per m/s of heave velocity
        "w_munk_equals_fin": fin_moment / (p.coef["M_uw"] * U_C),
        "hydrostatic_moment_per_sin_theta": p.r_G[2] * p.W,
        "net_buoyancy": p.W - p.B,
        "reference_peak_rate": peak_rate,
        "reference_peak_flight_path_deg": math.degrees(math.asin(peak_rate / U_C)),
        "reference_peak_accel": REF_AMPLITUDE * (2 * math.pi / REF_PERIOD) ** 2,
        "d_out_peak": _paper_d_out_peak(),
        "trim_level": level,
        "trim_dive_peak": dive,
        "trim_climb_peak": climb,
        "trim_map": trims,
        "steepest_climb_within_limit_deg": max(t["gamma_deg"] for t in climbable),
        "A": a.tolist(),
        "B": b.tolist(),
        "open_loop_eigenvalues": [[float(v.real), float(v.imag)] for v in np.linalg.eigvals(a)],
        "nose_up_margin": margin,
        "depth_gain": gains,
        "fin_amplitude_for_reference": {per: REF_AMPLITUDE / g for per, g in gains.items()},
        "max_amplitude_within_margin": {per: margin * g for per, g in gains.items()},
    }


def _paper_d_out_peak() -> float:
    from auv_env.disturbances import paper_disturbance

    d = paper_disturbance()
    return float(max(abs(d.at(t).d_out) for t in np.arange(20.0, 40.0, 0.01)))


# ------------------------------------------------------------------------------------------
# running


def _specs(entries: Sequence[StudyRun]) -> list[Any]:
    from auv_env.scenario import load_scenario, single_run

    return [single_run(load_scenario(paths.scenarios_dir() / e.scenario, list(e.overrides))) for e in entries]


def run_study(runs_dir: pathlib.Path, workers: int | None = None) -> dict[str, Any]:
    """Runs everything (runs already complete in ``runs_dir`` are kept); returns where each run is."""
    from auv_env import batch
    from auv_env.scenario import expand, load_scenario

    runs_dir.mkdir(parents=True, exist_ok=True)
    singles = _specs(RUNS)
    ctl = expand(load_scenario(paths.scenarios_dir() / "study_controllers.toml"))
    sweep_sc = load_scenario(paths.scenarios_dir() / "study_reference_sweep.toml")
    sweep = expand(sweep_sc)
    t0 = time.perf_counter()
    batch.run_many([*singles, *ctl], runs_dir / "cases", workers=workers, progress=False)
    rep = batch.run_many(sweep, runs_dir / "sweep", workers=workers, progress=False)
    swept = list(sweep_sc.sweep["grid"])
    outputs.write_sweep_summary(runs_dir / "sweep", rep.summaries, swept)
    folders = {e.key: runs_dir / "cases" / s.run_id for e, s in zip(RUNS, singles)}
    for s in ctl:
        d, sp = s.swept["controller.depth.name"], s.swept["controller.speed.name"]
        folders[f"ctl_{d}_{'case3' if sp == 'speed_pi' else 'case2'}"] = runs_dir / "cases" / s.run_id
    return {
        "folders": folders,
        "sweep_dir": runs_dir / "sweep",
        "swept": swept,
        "wall_time_s": time.perf_counter() - t0,
    }


# ------------------------------------------------------------------------------------------
# numbers


def _summary(folder: pathlib.Path) -> dict[str, Any]:
    s = outputs.read_summary(folder)
    if s is None:
        raise RuntimeError(f"no summary in {folder}")
    return s


def run_facts(folder: pathlib.Path) -> dict[str, Any]:
    """Metrics and the facts of a run that decide whether it stayed under control."""
    s = _summary(folder)
    c = outputs.read_timeseries(folder)
    m = {k: outputs.from_json_float(v) for k, v in s.get("metrics", {}).items()}
    t = c["t"]
    late = t >= 10.0
    cmd = assumptions.diagnostics.controller_signal(c, "delta_s_unsat")
    cmd = cmd if cmd is not None else c["delta_s_cmd"]
    facts = {
        "status": s["status"],
        "failed_at": s.get("failed_at"),
        "error": s.get("error"),
        "t_end": float(t[-1]) if len(t) else math.nan,
        "max_abs_theta_deg": float(np.degrees(np.max(np.abs(c["theta"][late])))) if late.any() else math.nan,
        "max_abs_phi_deg": float(np.degrees(np.max(np.abs(c["phi"][late])))) if late.any() else math.nan,
        "min_u": float(np.min(c["u"])) if len(t) else math.nan,
        "max_abs_delta_s_cmd": float(np.max(np.abs(cmd))) if len(t) else math.nan,
        "fin_beyond_limit_fraction": float(np.mean(np.abs(cmd) > FIN * (1 + 1e-9))) if len(t) else math.nan,
        "late_delta_s_min": float(np.min(c["delta_s"][t >= 60.0])) if (t >= 60.0).any() else math.nan,
        "late_delta_s_max": float(np.max(c["delta_s"][t >= 60.0])) if (t >= 60.0).any() else math.nan,
        "late_saturation_fraction": float(np.mean(c["diag.fin_saturated"][t >= 60.0]))
        if "diag.fin_saturated" in c and (t >= 60.0).any()
        else math.nan,
        **m,
    }
    facts["verdict"] = verdict(facts)
    return facts


def verdict(f: Mapping[str, Any]) -> str:
    """The verdict on a run's facts.

    ``diverged``: the plant failed; ``lost``: max |e| over t >= 10 s above 5 m, or the pitch beyond
    60 deg (loops); otherwise ``controlled``.
    """
    if f["status"] != "ok":
        return "diverged"
    if not (f.get("max_depth_error", math.inf) < 5.0) or not (f["max_abs_theta_deg"] < 60.0):
        return "lost"
    return "controlled"


def _fmt(v: Any, digits: int = 3) -> str:
    return assumptions._f(v, digits)


def cases_table(
    facts: Mapping[str, Mapping[str, Any]], keys: Sequence[str], labels: Mapping[str, str]
) -> list[str]:
    """Markdown: one row per run."""
    head = (
        "| run | verdict | RMS e, t>=10 s [m] | max abs e, t>=10 s [m] | RMS e, 20<=t<40 s [m] | "
        "RMS e, t>=60 s [m] | fin saturated [-] | commanded beyond 0.2374 rad [-] | max abs commanded "
        "delta_s [rad] | max abs theta, t>=10 s [deg] | min u [m/s] | chattering [rad/s] |"
    )
    lines = [head, "|" + "---|" * 12]
    for k in keys:
        f = facts[k]
        v = f["verdict"] + (f" at t = {_fmt(f['failed_at'])} s" if f["status"] != "ok" else "")
        lines.append(
            f"| {labels[k]} | {v} | {_fmt(f.get('rms_depth_error'))} | {_fmt(f.get('max_depth_error'))} | "
            f"{_fmt(f.get('rms_depth_error_disturbance'))} | {_fmt(f.get('rms_depth_error_late'))} | "
            f"{_fmt(f.get('saturation_fraction'))} | {_fmt(f['fin_beyond_limit_fraction'])} | "
            f"{_fmt(f['max_abs_delta_s_cmd'])} | {_fmt(f['max_abs_theta_deg'])} | {_fmt(f['min_u'])} | "
            f"{_fmt(f.get('chattering_index'))} |"
        )
    return lines


def assumption_matrix(
    checks: Mapping[str, Sequence[assumptions.Check]], labels: Mapping[str, str]
) -> list[str]:
    """Markdown: per assumption, max abs size (whole run) and verdict for each run, and the threshold."""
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
            mx = c.stats["all"][0]
            if c.key == "fins":
                size = f"{c.fraction_failing:.0%} beyond"
            elif c.key == "ndo":
                size = _fmt(float(c.note.split("RMS over the window: ")[1].split(" N m")[0])) + " RMS"
            else:
                size = _fmt(mx)
            verdict_ = (
                "-"
                if c.holds is None
                else ("holds" if c.holds else f"**fails** at {_fmt(c.first_failure)} s")
            )
            cells.append(f"{size}: {verdict_}")
        th = c0.threshold_text or f"{_fmt(c0.threshold)} {c0.unit}"
        lines.append(f"| {c0.assumption} [{c0.unit}] | {th} | " + " | ".join(cells) + " |")
    return lines


# ------------------------------------------------------------------------------------------
# figures


def _fig(rows: int, cols: int = 1, height: float = 2.0, width: float = 10.0) -> Any:
    return assumptions._figure(rows, cols, height=height, width=width)


def _free_fig(rows: int, cols: int, height: float, width: float) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, 0.7 + height * rows), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.subplots(rows, cols, squeeze=False)


def _cols(folder: pathlib.Path) -> dict[str, np.ndarray]:
    return outputs.read_timeseries(folder)


def fig_cases(
    folders: Mapping[str, pathlib.Path],
    keys: Sequence[str],
    labels: Mapping[str, str],
    path: pathlib.Path,
    title: str,
) -> pathlib.Path:
    """Depth, pitch, applied fin and surge speed of several runs."""
    fig, axes = _fig(4, 1, height=1.9)
    ax = axes[:, 0]
    for i, k in enumerate(keys):
        c = _cols(folders[k])
        t = c["t"]
        ax[0].plot(t, c["z"], lw=1.0, color=f"C{i}", label=labels[k])
        ax[1].plot(t, np.degrees(c["theta"]), lw=0.9, color=f"C{i}")
        ax[2].plot(t, c["delta_s"], lw=0.9, color=f"C{i}")
        ax[3].plot(t, c["u"], lw=0.9, color=f"C{i}")
    c = _cols(folders[keys[0]])
    ax[0].plot(c["t"], c["z_ref"], "k--", lw=0.8, label="z_d")
    ax[0].invert_yaxis()
    for y in (FIN, -FIN):
        ax[2].axhline(y, color="C3", ls=":", lw=0.8)
    ax[2].set_ylim(-3 * FIN, 3 * FIN)
    ax[0].legend(fontsize=7, loc="lower left")
    for a, lab in zip(ax, ("depth z [m]", "pitch [deg]", "applied delta_s [rad]", "u [m/s]")):
        a.set_ylabel(lab, fontsize=8)
        a.grid(alpha=0.3)
        a.axvspan(20.0, 40.0, color="0.9", zorder=0)
    ax[-1].set_xlabel("t [s] (grey: D_out acts)", fontsize=8)
    fig.suptitle(title, fontsize=9)
    return assumptions._save(fig, path)


def fig_controllers(folders: Mapping[str, pathlib.Path], path: pathlib.Path) -> pathlib.Path:
    """The three controllers on cases 2 and 3: depth, depth error, fin."""
    fig, axes = _fig(3, 2, height=2.0, width=12.0)
    for j, case in enumerate(("case2", "case3")):
        for i, name in enumerate(CONTROLLERS):
            c = _cols(folders[f"ctl_{name}_{case}"])
            t = c["t"]
            axes[0, j].plot(t, c["z"], lw=1.0, color=f"C{i}", label=CONTROLLER_LABELS[name])
            axes[1, j].plot(t, c["z"] - c["z_ref"], lw=0.9, color=f"C{i}")
            axes[2, j].plot(t, c["delta_s"], lw=0.8, color=f"C{i}")
        axes[0, j].plot(t, c["z_ref"], "k--", lw=0.8, label="z_d")
        axes[0, j].set_ylim(15, -5)
        axes[1, j].set_ylim(-6, 6)
        axes[2, j].set_ylim(-1.2 * FIN, 1.2 * FIN)
        axes[0, j].set_title(
            "case 2: constant thrust" if case == "case2" else "case 3: speed loop holds U_c", fontsize=9
        )
        for a, lab in zip(axes[:, j], ("depth z [m]", "z - z_d [m]", "applied delta_s [rad]")):
            a.set_ylabel(lab, fontsize=8)
            a.grid(alpha=0.3)
            a.axvspan(20.0, 40.0, color="0.9", zorder=0)
        axes[-1, j].set_xlabel("t [s] (grey: D_out acts)", fontsize=8)
    axes[0, 0].legend(fontsize=7, loc="lower left")
    return assumptions._save(fig, path)


def fig_limits(lim: Mapping[str, Any], path: pathlib.Path) -> pathlib.Path:
    """Steady trim fin against the flight-path angle; fin demand of the sinusoid against its period."""
    fig, axes = _free_fig(1, 2, height=3.6, width=12.0)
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
    for y in (FIN, -FIN):
        ax.axhline(y, color="C3", ls=":", lw=1.0)
    gp = lim["reference_peak_flight_path_deg"]
    ax.axvspan(-gp, gp, color="0.9", zorder=0, label="flight-path angles of z_d")
    ax.set_xlabel("flight-path angle [deg] (positive: climbing)", fontsize=8)
    ax.set_ylabel("delta_s [rad]", fontsize=8)
    ax.set_title(f"steady straight flight at {U_C} m/s on the 6-DOF model", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    ax = axes[0, 1]
    pers = sorted(float(k) for k in lim["depth_gain"])
    ax.loglog(
        pers,
        [lim["fin_amplitude_for_reference"][p] for p in pers],
        "C0o-",
        label="fin amplitude for A = 1.5 m",
    )
    ax.axhline(lim["nose_up_margin"], color="C3", ls=":", label="fin left beyond the level trim (nose up)")
    ax.axvline(REF_PERIOD, color="k", ls="--", lw=0.8, label="the paper's period (20 s)")
    ax.set_xlabel("reference period T [s]", fontsize=8)
    ax.set_ylabel("delta_s amplitude [rad]", fontsize=8)
    ax.set_title("linearized about level trim, speed held", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, which="both")
    return assumptions._save(fig, path)


def sweep_grid(sweep_dir: pathlib.Path) -> dict[str, Any]:
    """The sweep summary as grids: controller -> (amplitudes, periods, RMS late, verdicts)."""
    cols = outputs.read_sweep_summary(sweep_dir)
    amps = sorted({float(a) for a in cols["reference.depth.amplitude"]})
    pers = sorted({float(p) for p in cols["reference.depth.period"]})
    out: dict[str, Any] = {"amplitudes": amps, "periods": pers, "controllers": {}}
    for name in CONTROLLERS:
        rms = np.full((len(amps), len(pers)), np.nan)
        rms10 = np.full((len(amps), len(pers)), np.nan)
        sat = np.full((len(amps), len(pers)), np.nan)
        status = [["" for _ in pers] for _ in amps]
        for k in range(len(cols["run_id"])):
            if cols["controller.depth.name"][k] != name:
                continue
            i = amps.index(float(cols["reference.depth.amplitude"][k]))
            j = pers.index(float(cols["reference.depth.period"][k]))
            rms[i, j] = cols["rms_depth_error_late"][k]
            rms10[i, j] = cols["rms_depth_error"][k]
            sat[i, j] = cols["saturation_fraction"][k]
            status[i][j] = str(cols["status"][k])
        out["controllers"][name] = {
            "rms_late": rms.tolist(),
            "rms": rms10.tolist(),
            "saturation": sat.tolist(),
            "status": status,
        }
    return out


def fig_sweep(grid: Mapping[str, Any], lim: Mapping[str, Any], path: pathlib.Path) -> pathlib.Path:
    """RMS depth error over t >= 60 s relative to the amplitude, per controller, over amplitude x period."""
    from matplotlib.colors import LogNorm

    amps, pers = grid["amplitudes"], grid["periods"]
    fig, axes = _free_fig(1, 3, height=3.6, width=14.0)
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
                txt = "div" if st == "failed" else (_fmt(rel[i, k], 2) if np.isfinite(rel[i, k]) else "-")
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
        "z_d = 5 + A sin(2 pi t / T) on the 6-DOF plant, fins +-13.6 deg, speed loop, no D_out", fontsize=9
    )
    return assumptions._save(fig, path)


# ------------------------------------------------------------------------------------------
# everything


def _labels() -> dict[str, str]:
    lab = {r.key: r.label for r in RUNS}
    for name in CONTROLLERS:
        lab[f"ctl_{name}_case2"] = f"{CONTROLLER_LABELS[name]}, case 2"
        lab[f"ctl_{name}_case3"] = f"{CONTROLLER_LABELS[name]}, case 3"
    return lab


def write_study(out: pathlib.Path, runs_dir: pathlib.Path, workers: int | None = None) -> pathlib.Path:
    """Runs the study and writes its tables, numbers, figures and reports into ``out``."""
    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    ran = run_study(runs_dir, workers)
    folders = ran["folders"]
    labels = _labels()
    lim = physical_limits()
    facts = {k: run_facts(f) for k, f in folders.items()}
    # assumption reports: each main 6-DOF run beside its reduced-plant counterpart
    reports = {
        "case1": ("case1", "reduced_case1"),
        "case2": ("case2", "reduced_case1_limited"),
        "case3": ("case3", "reduced_case1_limited"),
        "sat_case3": ("ctl_atsmc_ndo_sat_case3", "sat_reduced"),
    }
    checks: dict[str, list[assumptions.Check]] = {}
    for name, (a, b) in reports.items():
        assumptions.write_report(folders[a], out / "reports" / name, compare=folders[b])
    for k in ("reduced_case1", "case1", "case2", "case3", "case3_unlimited", "ctl_atsmc_ndo_sat_case3"):
        r = assumptions.load_run(folders[k])
        checks[k] = assumptions.check_run(r.columns, U_c=r.U_c)[0]
    grid = sweep_grid(ran["sweep_dir"])
    from auv_env import wave_moment

    waves = wave_moment.wave_case()
    figs = {
        "cases": fig_cases(
            folders,
            ["reduced_case1", "case1", "case2", "case3"],
            labels,
            out / "fig_cases.png",
            "the paper's ATSMC+NDO: reduced plant against the 6-DOF cases 1-3",
        ),
        "controllers": fig_controllers(folders, out / "fig_controllers.png"),
        "limits": fig_limits(lim, out / "fig_limits.png"),
        "sweep": fig_sweep(grid, lim, out / "fig_sweep.png"),
        "ablation": fig_cases(
            folders,
            [
                "ctl_atsmc_ndo_sat_case3",
                "abl_no_antiwindup",
                "abl_unbounded",
                "abl_cross_term",
                "abl_paper_gains",
            ],
            {**labels, "ctl_atsmc_ndo_sat_case3": "atsmc_ndo_sat (all ingredients)"},
            out / "fig_ablation.png",
            "atsmc_ndo_sat on case 3, one ingredient removed at a time",
        ),
    }
    main = [
        "reduced_case1",
        "reduced_case1_limited",
        "case1",
        "case2",
        "case3",
        "case3_unlimited",
        "case2_told",
        "case3_told",
    ]
    ctl = [f"ctl_{n}_{c}" for c in ("case2", "case3") for n in CONTROLLERS] + ["sat_reduced"]
    abl = [
        "ctl_atsmc_ndo_sat_case3",
        "abl_no_antiwindup",
        "abl_unbounded",
        "abl_cross_term",
        "abl_paper_model",
        "abl_slow_ndo",
        "abl_slow_ndo_paper_model",
        "abl_paper_gains",
        "case3_told",
    ]
    lab_abl = {
        **labels,
        "ctl_atsmc_ndo_sat_case3": "atsmc_ndo_sat, all ingredients (defaults)",
        "case3_told": "atsmc_ndo (paper) told the fin limit: only ingredient 1",
    }
    lines = [
        "# Study results (generated by `python -m auv_env.study`; do not edit)",
        "",
        "## The paper's controller on the 6-DOF plant (cases 1-3) and on the reduced plant",
        "",
    ]
    lines += cases_table(facts, main, labels)
    lines += ["", "## The assumptions, measured (max abs size over the whole run: verdict)", ""]
    lines += assumption_matrix(checks, {**labels, "ctl_atsmc_ndo_sat_case3": "atsmc_ndo_sat, case 3"})
    lines += ["", "## Case 4: the saturation-aware variant against the paper's version and the PID", ""]
    lines += cases_table(facts, ctl, labels)
    lines += [
        "",
        "Fin use in steady state (t >= 60 s):",
        "",
        "| run | min delta_s [rad] | max delta_s [rad] | saturated [-] |",
        "|---|---|---|---|",
    ]
    for k in ["sat_unlimited_no_dout", "ctl_atsmc_ndo_sat_case3", "ctl_pid_depth_case3"]:
        f = facts[k]
        lines.append(
            f"| {labels[k]} | {_fmt(f['late_delta_s_min'])} | {_fmt(f['late_delta_s_max'])} | "
            f"{_fmt(f['late_saturation_fraction'])} |"
        )
    lines += ["", "## Ablation of atsmc_ndo_sat on case 3", ""]
    lines += cases_table(facts, abl, lab_abl)
    lines += ["", "## Case 5: reference sweep, RMS(z - z_d) over t >= 60 s [m] (div: diverged)", ""]
    for name in CONTROLLERS:
        g = grid["controllers"][name]
        lines += [
            f"{CONTROLLER_LABELS[name]}:",
            "",
            "| A [m] \\ T [s] | " + " | ".join(f"{p:g}" for p in grid["periods"]) + " |",
            "|---|" + "---|" * len(grid["periods"]),
        ]
        for i, a in enumerate(grid["amplitudes"]):
            lines.append(
                f"| {a:g} | "
                + " | ".join(
                    "div" if g["status"][i][k] == "failed" else _fmt(g["rms_late"][i][k])
                    for k in range(len(grid["periods"]))
                )
                + " |"
            )
        lines.append("")
    lines += ["## Case 6: the wave pitch moment on the paper's path against D_out", ""]
    lines += wave_moment.table(waves)
    lines += ["", "## The physical limit", ""]
    lv, dv, cl = lim["trim_level"], lim["trim_dive_peak"], lim["trim_climb_peak"]
    fa = lim["fin_moment_authority"]
    lines += [
        f"- fin pitch-moment authority |M_uu_ds| U_c^2 delta_max = {lim['fin_moment_authority']:.3f} N m "
        f"({lim['fin_pitch_acceleration']:.3f} rad/s^2 on I_yy - M_qdot = {lim['I_eff']:.3f} kg m^2)",
        f"- Munk moment M_uw U_c w = {lim['munk_per_w']:.2f} N m per m/s of w: equal to the whole fin "
        f"authority at w = {lim['w_munk_equals_fin']:.4f} m/s",
        f"- peak D_out {lim['d_out_peak']:.2f} N m = {lim['d_out_peak'] / fa:.2f} x the fin authority",
        f"- net buoyancy W - B = {lim['net_buoyancy']:.1f} N; level trim at {U_C} m/s: delta_s = "
        f"{lv['delta_s']:.4f} rad ({lv['delta_s'] / FIN:.0%} of the limit), theta = "
        f"{math.degrees(lv['theta']):.2f} deg, w = {lv['w']:.4f} m/s, thrust {lv['thrust']:.3f} N",
        f"- reference peak depth rate {lim['reference_peak_rate']:.3f} m/s = flight path "
        f"{lim['reference_peak_flight_path_deg']:.1f} deg; peak depth acceleration "
        f"{lim['reference_peak_accel']:.3f} m/s^2",
        f"- steady dive at the peak rate: delta_s = {dv['delta_s']:.4f} rad, theta = "
        f"{math.degrees(dv['theta']):.1f} deg; steady climb: delta_s = {cl['delta_s']:.4f} rad "
        f"({abs(cl['delta_s']) / FIN:.0%} of the limit), theta = {math.degrees(cl['theta']):.1f} deg",
        f"- steepest steady climb within the fin limit: {lim['steepest_climb_within_limit_deg']} deg "
        "(2 deg grid)",
        "- open-loop eigenvalues of the linearized vertical plane (w, q, theta, z; speed held): "
        + ", ".join(f"{re:.3f}{im:+.3f}j" for re, im in lim["open_loop_eigenvalues"]),
        f"- fin left beyond the level trim, nose up: {lim['nose_up_margin']:.4f} rad",
        "- linearized fin amplitude to track A = 1.5 m: "
        + ", ".join(f"T = {p:g} s: {v:.3f} rad" for p, v in lim["fin_amplitude_for_reference"].items()),
        "- largest amplitude within that margin: "
        + ", ".join(f"T = {p:g} s: {v:.2f} m" for p, v in lim["max_amplitude_within_margin"].items()),
        "",
        f"Wall time: runs {ran['wall_time_s']:.0f} s, all {time.perf_counter() - t0:.0f} s.",
    ]
    (out / "results.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    record = {
        "facts": facts,
        "limits": lim,
        "sweep": grid,
        "waves": waves,
        "checks": {k: [dataclasses.asdict(c) for c in v] for k, v in checks.items()},
        "figures": {k: str(p.name) for k, p in figs.items()},
        "run_folders": {k: str(v) for k, v in folders.items()},
    }
    (out / "results.json").write_text(json.dumps(outputs.to_json(record), indent=1) + "\n", encoding="utf-8")
    return out / "results.md"


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``python -m auv_env.study OUT_DIR [--runs DIR] [--workers N]``."""
    parser = argparse.ArgumentParser(prog="python -m auv_env.study", description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "out_dir", type=pathlib.Path, help="folder for results.md, results.json, figures, reports"
    )
    parser.add_argument(
        "--runs",
        type=pathlib.Path,
        default=None,
        help="folder for the runs' files (default: OUT_DIR/runs); complete runs are reused",
    )
    parser.add_argument("--workers", type=int, default=None, help="worker processes (default: one per core)")
    args = parser.parse_args(argv)
    path = write_study(
        args.out_dir, args.runs if args.runs is not None else args.out_dir / "runs", args.workers
    )
    print(f"results: {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
