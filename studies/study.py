"""The study of ``docs/assumptions.md``: the paper's assumptions and controller on the full 6-DOF plant.

Regenerates every number and figure of that page (131 runs: 37 min on a shared 2-core machine; about
208 s when the runs in ``--runs`` are complete and reused)::

    python -m studies.study docs/assumptions --runs runs/study

Cases (scenario files ``scenarios/study_*.toml``, all on ``mujoco6dof`` with the paper's reference,
D_out and z(0) = 4 m unless noted; the list of runs is :data:`studies.study_runs.RUNS`):

1. ``study_case1_unlimited``: the paper's ATSMC+NDO (Case 1 parameters), unlimited fins, the nominal
   thrust (no speed loop: u = U_c is assumed, not enforced).
2. ``study_case2_limited``: the same with the REMUS 100's real fins.
3. ``study_case3_speed_loop``: the same with ``speed_pi`` holding U_c.
4. ``study_controllers``: ``atsmc_ndo``, ``atsmc_ndo_sat`` and ``pid_depth`` on cases 2 and 3.
5. ``study_reference_sweep``: reference amplitude x period for the three controllers (case 3's
   conditions, no D_out, started on the reference).
6. Waves (no runs): the pitch moment that real seas exert on the vehicle on the paper's path
   (sea states 3-5, head and following, 5 m and 2 m), against the paper's D_out
   (:func:`auv_env.analysis.wave_moment.wave_case`).

Alongside: the same scenario on the reduced plant (``paper_case1``), the paper's controller told
the fin limit, an ablation of the saturation-aware variant, and the physical limits (steady trim of
the stern plane against the flight-path angle, and the linearized fin demand of a sinusoidal depth
reference), computed on the 6-DOF model itself (:mod:`studies.trim`). Outputs in OUT_DIR:
``results.md`` (every table), ``results.json`` (every number), ``fig_*.png``
(:mod:`studies.figures`), and ``reports/<case>/assumptions.md`` (the ``auv assumptions`` report of
the main runs, each beside its reduced-plant counterpart).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import time
from collections.abc import Mapping, Sequence
from typing import Any

from auv_env.analysis import assumptions
from auv_env.core.jsonvalues import to_json
from auv_env.core.vehicle import load_vehicle_params
from studies import figures, markdown, trim
from studies.study_runs import CONTROLLER_LABELS, CONTROLLERS, labels, run_facts, run_study, sweep_grid

#: the ``auv assumptions`` reports written: name -> (run, the run it is compared with)
REPORTS = {
    "case1": ("case1", "reduced_case1"),
    "case2": ("case2", "reduced_case1_limited"),
    "case3": ("case3", "reduced_case1_limited"),
    "sat_case3": ("ctl_atsmc_ndo_sat_case3", "sat_reduced"),
}
#: the runs of the assumption matrix
CHECKED = ("reduced_case1", "case1", "case2", "case3", "case3_unlimited", "ctl_atsmc_ndo_sat_case3")
#: the rows of the first table
MAIN = (
    "reduced_case1",
    "reduced_case1_limited",
    "case1",
    "case2",
    "case3",
    "case3_unlimited",
    "case2_told",
    "case3_told",
)
#: the rows of case 4's table
COMPARED = (*(f"ctl_{n}_{c}" for c in ("case2", "case3") for n in CONTROLLERS), "sat_reduced")
#: the rows of the ablation's table
ABLATION = (
    "ctl_atsmc_ndo_sat_case3",
    "abl_no_antiwindup",
    "abl_unbounded",
    "abl_cross_term",
    "abl_paper_model",
    "abl_slow_ndo",
    "abl_slow_ndo_paper_model",
    "abl_paper_gains",
    "case3_told",
)
#: the runs of the ablation figure
ABLATION_FIGURE = (
    "ctl_atsmc_ndo_sat_case3",
    "abl_no_antiwindup",
    "abl_unbounded",
    "abl_cross_term",
    "abl_paper_gains",
)


def write_reports(folders: Mapping[str, pathlib.Path], out: pathlib.Path) -> None:
    """The ``auv assumptions`` report of each of :data:`REPORTS`, into ``out/reports/<name>/``."""
    for name, (a, b) in REPORTS.items():
        assumptions.write_report(folders[a], out / "reports" / name, compare=folders[b])


def assumption_checks(folders: Mapping[str, pathlib.Path]) -> dict[str, list[assumptions.Check]]:
    """The assumption checks of each of :data:`CHECKED`."""
    checks = {}
    for k in CHECKED:
        r = assumptions.load_run(folders[k])
        checks[k] = assumptions.check_run(r.columns, U_c=r.U_c)[0]
    return checks


def draw_figures(
    folders: Mapping[str, pathlib.Path], lim: Mapping[str, Any], grid: Mapping[str, Any], out: pathlib.Path
) -> dict[str, pathlib.Path]:
    """Every figure of the study (name -> PNG)."""
    lab = labels()
    return {
        "cases": figures.fig_cases(
            folders,
            ["reduced_case1", "case1", "case2", "case3"],
            lab,
            out / "fig_cases.png",
            "the paper's ATSMC+NDO: reduced plant against the 6-DOF cases 1-3",
        ),
        "controllers": figures.fig_controllers(folders, out / "fig_controllers.png"),
        "limits": figures.fig_limits(lim, out / "fig_limits.png"),
        "sweep": figures.fig_sweep(grid, lim, out / "fig_sweep.png"),
        "ablation": figures.fig_cases(
            folders,
            list(ABLATION_FIGURE),
            {**lab, "ctl_atsmc_ndo_sat_case3": "atsmc_ndo_sat (all ingredients)"},
            out / "fig_ablation.png",
            "atsmc_ndo_sat on case 3, one ingredient removed at a time",
        ),
    }


def results_page(
    facts: Mapping[str, Mapping[str, Any]],
    checks: Mapping[str, Sequence[assumptions.Check]],
    grid: Mapping[str, Any],
    waves: Any,
    lim: Mapping[str, Any],
) -> list[str]:
    """The lines of ``results.md`` (every table of the study), without the wall-time line."""
    from auv_env.analysis import wave_moment

    lab = labels()
    fin = load_vehicle_params().fin_limit
    lab_abl = {
        **lab,
        "ctl_atsmc_ndo_sat_case3": "atsmc_ndo_sat, all ingredients (defaults)",
        "case3_told": "atsmc_ndo (paper) told the fin limit: only ingredient 1",
    }
    lines = [
        "# Study results (generated by `python -m studies.study`; do not edit)",
        "",
        "## The paper's controller on the 6-DOF plant (cases 1-3) and on the reduced plant",
        "",
    ]
    lines += markdown.cases_table(facts, MAIN, lab, fin)
    lines += ["", "## The assumptions, measured (max abs size over the whole run: verdict)", ""]
    lines += markdown.assumption_matrix(checks, {**lab, "ctl_atsmc_ndo_sat_case3": "atsmc_ndo_sat, case 3"})
    lines += ["", "## Case 4: the saturation-aware variant against the paper's version and the PID", ""]
    lines += markdown.cases_table(facts, COMPARED, lab, fin)
    lines += [""]
    lines += markdown.steady_fin_table(
        facts, ["sat_unlimited_no_dout", "ctl_atsmc_ndo_sat_case3", "ctl_pid_depth_case3"], lab
    )
    lines += ["", "## Ablation of atsmc_ndo_sat on case 3", ""]
    lines += markdown.cases_table(facts, ABLATION, lab_abl, fin)
    lines += ["", "## Case 5: reference sweep, RMS(z - z_d) over t >= 60 s [m] (div: diverged)", ""]
    lines += markdown.sweep_tables(grid, {n: CONTROLLER_LABELS[n] for n in CONTROLLERS})
    lines += ["## Case 6: the wave pitch moment on the paper's path against D_out", ""]
    lines += wave_moment.table(waves)
    lines += ["", "## The physical limit", ""]
    lines += markdown.limits_lines(lim)
    return lines


def write_study(out: pathlib.Path, runs_dir: pathlib.Path, workers: int | None = None) -> pathlib.Path:
    """Runs the study and writes its tables, numbers, figures and reports into ``out``."""
    from auv_env.analysis import wave_moment

    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    ran = run_study(runs_dir, workers)
    folders = ran["folders"]
    lim = trim.physical_limits()
    facts = {k: run_facts(f) for k, f in folders.items()}
    write_reports(folders, out)
    checks = assumption_checks(folders)
    grid = sweep_grid(ran["sweep_dir"])
    waves = wave_moment.wave_case()
    figs = draw_figures(folders, lim, grid, out)
    lines = results_page(facts, checks, grid, waves, lim)
    lines += ["", f"Wall time: runs {ran['wall_time_s']:.0f} s, all {time.perf_counter() - t0:.0f} s."]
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
    (out / "results.json").write_text(json.dumps(to_json(record), indent=1) + "\n", encoding="utf-8")
    return out / "results.md"


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``python -m studies.study OUT_DIR [--runs DIR] [--workers N]``."""
    parser = argparse.ArgumentParser(prog="python -m studies.study", description=__doc__.split("\n\n")[0])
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
