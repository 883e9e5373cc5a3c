"""Steering and reading runs and sweeps: --runs, verdict counts, flags, overrides, water, --viewer."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner
from scenario_texts import REDUCED3_SINE_TRACKING

from auv_env import cli
from auv_env.analysis import report
from auv_env.core import paths
from auv_env.runs import batch, outputs
from auv_env.scenario import load_scenario, loads_scenario
from auv_env.scenario import sweep as sweep_lib
from auv_env.task import verdict as verdict_lib
from auv_env.views import recording, render

MC = f"""\
name = "mc"
duration = 1.0

{REDUCED3_SINE_TRACKING}
[controller.depth]
name = "atsmc_ndo"

[sweep]
runs = 5
seed = 3

[sweep.grid]
"controller.depth.k1" = [1.0, 1.4]

[sweep.random]
"controller.depth.K_Omega1" = {{ dist = "uniform", low = 0.0, high = 0.5 }}
"""


def invoke(*args: str):
    return CliRunner().invoke(cli.main, list(args))


def test_runs_gives_the_first_draws_with_the_full_sweeps_run_ids():
    sc = loads_scenario(MC, "mc.toml")
    full = sweep_lib.expand(sc)
    assert len(full) == 10  # 2 grid points x 5 draws
    for n in (1, 2, 5):
        part = sweep_lib.expand(sweep_lib.first_draws(sc, n))
        # every grid point's first n draws: same values, seeds and ids as in the full sweep
        want = [s for s in full if s.index % 5 < n]
        assert [s.run_id for s in part] == [s.run_id for s in want]
        assert [s.seed for s in part] == [s.seed for s in want]
    more = sweep_lib.expand(sweep_lib.first_draws(sc, 7))  # beyond the file's count: more draws
    assert [s.run_id for s in more if s.index % 7 < 5] == [s.run_id for s in full]
    assert more[0].overrides == {"sweep.runs": "--runs 7 (the file has 5)"}


def test_runs_without_random_draws_is_a_one_line_error(tmp_path):
    res = invoke("sweep", "paper_case1", "--runs", "3", "--out", str(tmp_path))
    assert res.exit_code == 2
    src = paths.scenarios_dir() / "paper_case1.toml"
    assert res.stderr == (
        f"error: {src}: --runs 3: it has no [sweep] table, so there are no random draws to count "
        "(--runs sets how many Monte Carlo draws run)\n"
    )
    grid = tmp_path / "g.toml"
    grid.write_text(MC.split("[sweep.random]")[0])
    res = invoke("sweep", str(grid), "--runs", "2", "--out", str(tmp_path / "o"))
    assert res.exit_code == 2
    assert res.stderr == (
        f"error: {grid}: --runs 2: its [sweep] has no [sweep.random] table, so there are no random "
        "draws to count (--runs sets how many Monte Carlo draws run)\n"
    )
    # --set sweep.runs stays refused, and names the option that does it
    res = invoke("sweep", str(grid), "--set", "sweep.runs=2", "--out", str(tmp_path / "o"))
    assert res.exit_code == 2
    assert res.stderr == (
        "error: --set sweep.runs=2: 'sweep.runs' cannot be set; auv sweep --runs N runs the first N draws\n"
    )


def test_the_command_line_overrides_are_printed_recorded_and_reported(tmp_path):
    p = tmp_path / "mc.toml"
    p.write_text(MC.replace('name = "mc"', 'name = "mc"\ndescription = "10 runs of a demo"'))
    out = tmp_path / "o"
    args = ["sweep", str(p), "--runs", "2", "--set", "duration=0.5", "--out", str(out), "-j", "1"]
    res = invoke(*args, "--no-progress")
    assert res.exit_code == 0, res.output
    assert "overridden on the command line: --set duration=0.5; --runs 2 (the file has 5)\n" in res.stderr
    assert res.stdout.startswith("4 runs: 4 controlled, 0 lost, 0 surfaced, 0 diverged; 0 failed (0 already")
    rid = outputs.read_sweep_summary(out)["run_id"][0]
    s = outputs.read_summary(out / rid)
    assert s["overrides"] == {"duration": "--set duration=0.5", "sweep.runs": "--runs 2 (the file has 5)"}
    md = report.write_report(out).read_text()
    assert md.startswith(
        "# Sweep mc\n\n10 runs of a demo\n\nOverridden on the command line (the description above is "
        "the file's): `--set duration=0.5`; `--runs 2 (the file has 5)`.\n"
    )


def test_closing_line_counts_verdicts_and_the_exit_status_stays_about_failures(tmp_path):
    # every run lost: the verdict threshold is 1 mm from t = 0
    p = tmp_path / "mc.toml"
    p.write_text(MC.replace("[sweep]", "[verdict]\nt_start = 0.0\nmax_depth_error = 0.001\n\n[sweep]"))
    res = invoke("sweep", str(p), "--runs", "1", "--out", str(tmp_path / "o"), "-j", "1", "--no-progress")
    assert res.exit_code == 0, res.output
    assert "2 runs: 0 controlled, 2 lost, 0 surfaced, 0 diverged; 0 failed (0 already complete" in res.stdout


def test_counts_text_and_the_progress_bar_text():
    assert verdict_lib.counts_text(["lost", "controlled", "lost"], 0) == (
        "1 controlled, 2 lost, 0 surfaced, 0 diverged; 0 failed"
    )
    assert verdict_lib.counts_text([]) == "0 controlled, 0 lost, 0 surfaced, 0 diverged"
    bar = batch._Progress(4, 1, 0, enabled=False, verdicts=["controlled"])
    bar.update({"status": "ok", "verdict": "lost"})
    bar.update({"status": "failed"})
    assert bar.text() == "1 controlled, 1 lost, 0 surfaced, 1 diverged; 1 failed"


def test_flags_beside_the_verdict():
    assert verdict_lib.flags({"max_abs_delta_s": 36.21}, {"duration": 100.0}) == [
        "fin demand 36.2 rad = 2075 deg: unlimited fins, not realisable"
    ]
    assert verdict_lib.flags({"max_abs_delta_s": math.radians(89.0)}, {"duration": 100.0}) == []
    assert verdict_lib.flags({"rms_depth_error": math.nan, "iae": 0.1}, {"duration": 5.0}) == [
        "rms_depth_error left out: needs t >= 10 s; the run lasts 5 s"
    ]


def test_a_short_run_says_why_a_metric_is_missing(tmp_path):
    res = CliRunner().invoke(cli.main, ["run", "paper_case1", "--out", str(tmp_path), "--set", "duration=5"])
    assert res.exit_code == 0, res.output
    line = res.stdout.splitlines()[0]
    assert "  rms_depth_error=- (needs t >= 10 s; the run lasts 5 s)  " in line
    folder = next(d for d in tmp_path.iterdir() if d.is_dir())
    flags = json.loads((folder / "summary.json").read_text())["flags"]
    assert flags[0] == "fin demand 36.2 rad = 2075 deg: unlimited fins, not realisable"
    assert "rms_depth_error left out: needs t >= 10 s; the run lasts 5 s" in flags


# ------------------------------------------------------------------------------------------------
# no phantom water


@pytest.mark.parametrize(
    ("name", "overrides", "want"),
    [
        ("paper_case1", (), {"surface": None, "floor": None}),  # reduced3: no sea
        ("paper_case1_6dof_limited", (), {"surface": None, "floor": None}),  # environment.surface = false
        ("surface_float", (), {"surface": 0.0, "floor": None}),
        ("surface_float", ("environment.floor_depth=20",), {"surface": 0.0, "floor": 20.0}),
    ],
)
def test_water_levels_are_the_scenarios(name, overrides, want):
    sc = load_scenario(paths.scenarios_dir() / f"{name}.toml", overrides)
    assert render.water_levels(sc.settings) == want


def _unbounded_run():
    sc = load_scenario(paths.scenarios_dir() / "paper_case1_6dof_limited.toml", ["duration=2"])
    spec = sweep_lib.single_run(sc)
    from auv_env.scenario import build

    return spec, build.run(spec.settings).columns


def test_report_draws_no_surface_where_there_is_none():
    spec, cols = _unbounded_run()
    fig = report.run_figure_set(cols, spec.settings, "t")["depth"]
    ax = fig.axes[0]
    assert "surface" not in [line.get_label() for line in ax.lines]
    assert "unbounded water" in [t.get_text() for t in ax.texts]
    with_sea = dict(spec.settings, environment={**spec.settings["environment"], "surface": True})
    ax = report.run_figure_set(cols, with_sea, "t")["depth"].axes[0]
    assert "surface" in [line.get_label() for line in ax.lines]


def test_recording_draws_no_surface_or_floor_where_there_is_none(tmp_path):
    spec, cols = _unbounded_run()
    path = recording.write_run_recording(tmp_path, spec.run_id, spec.settings, cols)
    ents = recording.entity_paths(path)
    assert not {"/world/scene/surface", "/world/scene/floor", "/plots/depth/down/surface"} & ents
    assert "/plots/depth/down/z" in ents
    floored = dict(spec.settings, environment={**spec.settings["environment"], "floor_depth": 40.0})
    path = recording.write_run_recording(tmp_path / "f", spec.run_id, floored, cols)
    ents = recording.entity_paths(path)
    assert {"/world/scene/floor", "/plots/depth/down/floor"} <= ents and "/world/scene/surface" not in ents
    _, level = recording.read_scalars(path, "/plots/depth/down/floor")
    np.testing.assert_array_equal(level, [-40.0, -40.0])


def test_video_scene_hides_the_planes_the_scenario_lacks():
    import mujoco

    m = render.water_model({"surface": None, "floor": 20.0})
    surface = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, render.SURFACE_GEOM)
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, render.FLOOR_GEOM)
    assert m.geom_group[surface] == render.HIDDEN_GROUP and m.geom_group[floor] != render.HIDDEN_GROUP
    assert render.scene_levels(m)["floor"] == pytest.approx(20.0)
    assert render.water_text({"surface": None, "floor": None}) == "unbounded water"
    assert render.water_text({"surface": 0.0, "floor": None}) == "surface 0 m, no floor"


# ------------------------------------------------------------------------------------------------
# --viewer without a display


def test_viewer_problem_names_what_is_missing(tmp_path):
    exe = tmp_path / "rerun"
    exe.write_text("#!/bin/sh\n")
    exe.chmod(0o755)
    assert recording.viewer_problem({"PATH": str(tmp_path)}) == (
        "no display (DISPLAY and WAYLAND_DISPLAY are unset)"
    )
    assert recording.viewer_problem({"PATH": str(tmp_path), "DISPLAY": ":0"}) is None
    assert recording.viewer_problem({"PATH": str(tmp_path / "none"), "DISPLAY": ":0"}) == (
        "no `rerun` executable on PATH (pip install rerun-sdk)"
    )


def test_viewer_without_a_display_records_the_run_and_says_how_to_open_it(tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    problem = recording.viewer_problem()
    if problem is None or "display" not in problem:
        pytest.skip(f"needs the rerun executable and no display ({problem})")
    res = CliRunner().invoke(
        cli.main, ["run", "paper_case1", "--out", str(tmp_path), "--set", "duration=2", "--viewer"]
    )
    assert res.exit_code == 0, res.output
    folder = next(d for d in tmp_path.iterdir() if d.is_dir())
    rrd = folder / recording.RUN_FILE
    assert rrd.stat().st_size > 1000
    warning = [line for line in res.stderr.splitlines() if line.startswith("warning:")]
    assert warning == [
        f"warning: --viewer: no display (DISPLAY and WAYLAND_DISPLAY are unset); recording the run to "
        f"{rrd} instead (open it with `rerun {rrd}` where there is a display)"
    ]
    look = res.stdout.splitlines()[-1]
    assert look == (
        f"look: auv report {folder}   (Rerun recording {rrd}: open it with `rerun {rrd}` where there is "
        "a display)"
    )
    assert "ERROR" not in res.stderr and "winit" not in res.stderr


def test_run_report_says_the_controller_set_on_the_command_line(tmp_path):
    res = CliRunner().invoke(
        cli.main,
        [
            "run",
            "paper_case1_6dof_limited",
            "--out",
            str(tmp_path),
            "--set",
            "duration=2",
            "--set",
            "controller.depth.name=pid_depth",
            "-q",
        ],
    )
    assert res.exit_code == 0, res.output
    folder = next(d for d in tmp_path.iterdir() if d.is_dir())
    md = report.write_report(folder).read_text()
    # the file's description still names atsmc_ndo: the line under it says what the command line changed
    assert (
        "+ speed_pi\n\nOverridden on the command line (the description above is the file's): "
        "`--set duration=2`; `--set controller.depth.name=pid_depth`.\n"
    ) in md
    assert "- controller: depth: pid_depth, heading: heading_pd, speed: speed_pi\n" in md
