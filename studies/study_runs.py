"""The runs of the study (``docs/assumptions.md``): which scenario files, with which overrides.

Each entry of :data:`RUNS` is a shipped scenario file and ``--set`` style overrides. Values that are
the vehicle's (the fin limit) or the paper's (U_c) are written as ``{fin_limit}`` and ``{U_c}`` and
filled in from the model file and the study's scenario (:func:`values`), never spelled here.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import pathlib
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from auv_env.core import paths
from auv_env.core.jsonvalues import from_json_float
from auv_env.core.vehicle import load_vehicle_params
from auv_env.loop import diagnostics
from auv_env.runs import outputs
from auv_env.task import verdict as verdict_rule

_SAT = "controller.depth.name=atsmc_ndo_sat"
#: the study's definition of a run under control (see :func:`verdict`): the verdict's defaults
LOST_DEPTH_ERROR = verdict_rule.DEFAULTS["max_depth_error"]  # [m], max |z - z_d| over t >= 10 s
LOST_PITCH = verdict_rule.DEFAULTS["max_pitch"]  # [rad] (60 deg), max |theta| over t >= 10 s
#: start of the windows "t >= 10 s" (the verdict's t_start) and "steady state, t >= 60 s" [s]
T_TRANSIENT, T_STEADY = verdict_rule.DEFAULTS["t_start"], 60.0


@dataclasses.dataclass(frozen=True)
class StudyRun:
    """One run of the study.

    Attributes:
        key: identifier (tables, files).
        label: human-readable name (``{fins}``: the fin limit in degrees, as ``+-13.6 deg``).
        scenario: scenario file name in ``scenarios/``.
        overrides: ``--set`` style overrides; ``{fin_limit}`` and ``{U_c}`` are filled in (:func:`values`).
    """

    key: str
    label: str
    scenario: str
    overrides: tuple[str, ...] = ()

    def resolved_overrides(self) -> list[str]:
        """The overrides with the vehicle's and the paper's values filled in."""
        return [o.format(**values()) for o in self.overrides]

    def text(self) -> str:
        """The label with the fin limit filled in."""
        return self.label.format(fins=f"+-{math.degrees(values()['fin_limit']):.1f} deg")


@functools.cache
def values() -> dict[str, float]:
    """What the overrides refer to: ``fin_limit`` [rad] (the model file), ``U_c`` [m/s] (the scenario)."""
    from studies.trim import paper_conditions

    return {"fin_limit": load_vehicle_params().fin_limit, "U_c": paper_conditions()["U_c"]}


RUNS = (
    StudyRun("reduced_case1", "reduced3, paper's Case 1 (unlimited fins)", "paper_case1.toml"),
    StudyRun(
        "reduced_case1_limited",
        "reduced3, Case 1 with {fins} fins",
        "paper_case1.toml",
        ("actuators.fin_limit={fin_limit!r}",),
    ),
    StudyRun("case1", "case 1: 6-DOF, unlimited fins, constant thrust", "study_case1_unlimited.toml"),
    StudyRun("case2", "case 2: 6-DOF, {fins} fins, constant thrust", "study_case2_limited.toml"),
    StudyRun("case3", "case 3: 6-DOF, {fins} fins, speed loop", "study_case3_speed_loop.toml"),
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
        ("controller.depth.delta_max={fin_limit!r}",),
    ),
    StudyRun(
        "case3_told",
        "case 3, atsmc_ndo told the limit (delta_max)",
        "study_case3_speed_loop.toml",
        ("controller.depth.delta_max={fin_limit!r}",),
    ),
    StudyRun(
        "sat_reduced",
        "reduced3, atsmc_ndo_sat, {fins} fins",
        "study_case2_limited.toml",
        ("plant.kind=reduced3", "plant.surge_speed={U_c!r}", _SAT),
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
#: the scenario of case 4 (its grid: depth controller x speed controller)
CONTROLLERS_SCENARIO = "study_controllers.toml"
#: the scenario of case 5 (its grid: reference amplitude x period x depth controller)
SWEEP_SCENARIO = "study_reference_sweep.toml"
CONTROLLERS = ("atsmc_ndo", "atsmc_ndo_sat", "pid_depth")
CONTROLLER_LABELS = {
    "atsmc_ndo": "ATSMC+NDO (paper)",
    "atsmc_ndo_sat": "ATSMC+NDO, saturation-aware",
    "pid_depth": "cascaded PID",
}


def labels() -> dict[str, str]:
    """Run key -> label, for :data:`RUNS` and the runs of case 4 (``ctl_<controller>_<case>``)."""
    lab = {r.key: r.text() for r in RUNS}
    for name in CONTROLLERS:
        lab[f"ctl_{name}_case2"] = f"{CONTROLLER_LABELS[name]}, case 2"
        lab[f"ctl_{name}_case3"] = f"{CONTROLLER_LABELS[name]}, case 3"
    return lab


def spec(entry: StudyRun) -> Any:
    """The :class:`~auv_env.scenario.RunSpec` of one entry of :data:`RUNS`."""
    from auv_env.scenario import load_scenario, single_run

    return single_run(load_scenario(paths.scenarios_dir() / entry.scenario, entry.resolved_overrides()))


def controller_key(s: Any) -> str:
    """``ctl_<depth controller>_<case2|case3>`` of a run of case 4's grid."""
    d, sp = s.swept["controller.depth.name"], s.swept["controller.speed.name"]
    return f"ctl_{d}_{'case3' if sp == 'speed_pi' else 'case2'}"


def run_study(runs_dir: pathlib.Path, workers: int | None = None) -> dict[str, Any]:
    """Runs everything (runs already complete in ``runs_dir`` are kept); returns where each run is.

    Returns:
        ``folders`` (run key -> run folder), ``sweep_dir``, ``swept`` (the sweep's keys) and
        ``wall_time_s``.
    """
    from auv_env.runs import batch
    from auv_env.scenario import expand, load_scenario

    runs_dir.mkdir(parents=True, exist_ok=True)
    singles = [spec(e) for e in RUNS]
    ctl = expand(load_scenario(paths.scenarios_dir() / CONTROLLERS_SCENARIO))
    sweep_sc = load_scenario(paths.scenarios_dir() / SWEEP_SCENARIO)
    sweep = expand(sweep_sc)
    t0 = time.perf_counter()
    batch.run_many([*singles, *ctl], runs_dir / "cases", workers=workers, progress=False)
    rep = batch.run_many(sweep, runs_dir / "sweep", workers=workers, progress=False)
    swept = list(sweep_sc.sweep["grid"])
    outputs.write_sweep_summary(runs_dir / "sweep", rep.summaries, swept)
    folders = {e.key: runs_dir / "cases" / s.run_id for e, s in zip(RUNS, singles)}
    folders.update({controller_key(s): runs_dir / "cases" / s.run_id for s in ctl})
    return {
        "folders": folders,
        "sweep_dir": runs_dir / "sweep",
        "swept": swept,
        "wall_time_s": time.perf_counter() - t0,
    }


def _summary(folder: pathlib.Path) -> dict[str, Any]:
    s = outputs.read_summary(folder)
    if s is None:
        raise RuntimeError(f"no summary in {folder}")
    return s


def facts_of(summary: Mapping[str, Any], c: Mapping[str, np.ndarray], fin_limit: float) -> dict[str, Any]:
    """Metrics and the facts of a run that decide whether it stayed under control.

    Args:
        summary: the run's ``summary.json`` (status, metrics).
        c: its columns.
        fin_limit: the vehicle's stern-plane limit [rad] (``fin_beyond_limit_fraction``: the share
            of samples whose unsaturated command exceeds it).
    """
    m = {k: from_json_float(v) for k, v in summary.get("metrics", {}).items()}
    t = c["t"]
    late = t >= T_TRANSIENT
    steady = t >= T_STEADY
    cmd = diagnostics.controller_signal(c, "delta_s_unsat")
    cmd = cmd if cmd is not None else c["delta_s_cmd"]
    n = len(t)
    facts = {
        "status": summary["status"],
        "failed_at": summary.get("failed_at"),
        "error": summary.get("error"),
        "t_end": float(t[-1]) if n else math.nan,
        "max_abs_theta_deg": float(np.degrees(np.max(np.abs(c["theta"][late])))) if late.any() else math.nan,
        "max_abs_phi_deg": float(np.degrees(np.max(np.abs(c["phi"][late])))) if late.any() else math.nan,
        "min_u": float(np.min(c["u"])) if n else math.nan,
        "max_abs_delta_s_cmd": float(np.max(np.abs(cmd))) if n else math.nan,
        "fin_beyond_limit_fraction": float(np.mean(np.abs(cmd) > fin_limit * (1 + 1e-9))) if n else math.nan,
        "late_delta_s_min": float(np.min(c["delta_s"][steady])) if steady.any() else math.nan,
        "late_delta_s_max": float(np.max(c["delta_s"][steady])) if steady.any() else math.nan,
        "late_saturation_fraction": float(np.mean(c["diag.fin_saturated"][steady]))
        if "diag.fin_saturated" in c and steady.any()
        else math.nan,
        **m,
    }
    facts["verdict"] = verdict(facts)
    return facts


def run_facts(folder: pathlib.Path) -> dict[str, Any]:
    """:func:`facts_of` a run folder, with its vehicle's own fin limit (its model file's)."""
    from auv_env.core.vehicle import vehicle_of

    summary = _summary(folder)
    fin_limit = vehicle_of(summary.get("settings", {}), actuators=False).fin_limit
    return facts_of(summary, outputs.read_timeseries(folder), fin_limit)


def verdict(f: Mapping[str, Any]) -> str:
    """The verdict on a run's facts: ``auv_env.task.verdict``'s rule with its default thresholds.

    ``diverged``: the plant failed; ``lost``: max |e| over t >= 10 s above 5 m, or the pitch over
    t >= 10 s beyond 60 deg (loops); otherwise ``controlled`` (the study's scenarios have no free
    surface, so no run is ``surfaced``).
    """
    facts = {
        "max_depth_error": f.get("max_depth_error", math.nan),
        "max_abs_pitch": math.radians(f["max_abs_theta_deg"]),
    }
    return verdict_rule.decide(f["status"], facts)


def sweep_grid(sweep_dir: pathlib.Path, controllers: Sequence[str] = CONTROLLERS) -> dict[str, Any]:
    """The sweep summary as grids: controller -> (amplitudes, periods, RMS late, verdicts)."""
    cols = outputs.read_sweep_summary(sweep_dir)
    amps = sorted({float(a) for a in cols["reference.depth.amplitude"]})
    pers = sorted({float(p) for p in cols["reference.depth.period"]})
    out: dict[str, Any] = {"amplitudes": amps, "periods": pers, "controllers": {}}
    for name in controllers:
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
