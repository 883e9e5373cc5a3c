"""Hostile input to every verb, as a fresh user types it: one line, exit 2, nothing run or written.

NaN and infinite numbers for the render and bound options, a frame larger than any framebuffer,
an output path below a file (unwritable even for root) for render, bound and report, a
``--connect`` that is no Rerun address on run and sweep, and ``leaderboard --render`` of a results
file that does not exist.
"""

from __future__ import annotations

import pathlib

import pytest
from click.testing import CliRunner

from auv_env import cli

SCENARIO = 'name = "tiny"\nduration = 0.2\n[plant]\nkind = "reduced3"\n[controller]\nname = "constant"\n'


def invoke(*args):
    return CliRunner().invoke(cli.main, [str(a) for a in args])


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, pathlib.Path]:
    root = tmp_path_factory.mktemp("hostile")
    scenario = root / "s.toml"
    scenario.write_text(SCENARIO)
    res = invoke("run", scenario, "--out", root / "runs")
    assert res.exit_code == 0, res.output
    [run] = [d for d in (root / "runs").iterdir() if d.is_dir()]
    blocker = root / "a-file"
    blocker.write_text("not a folder")
    return {"scenario": scenario, "run": run, "below_file": blocker / "x", "root": root}


def assert_refused(res, message: str) -> None:
    assert res.exit_code == 2, res.output
    assert res.output == f"error: {message}\n"


@pytest.mark.parametrize(
    ("option", "value", "why"),
    [
        ("--fps", "nan", "'nan' is not a finite number"),
        ("--speed", "nan", "'nan' is not a finite number"),
        ("--size", "100000x100000", "size must be at most 8192x8192 pixels, got '100000x100000'"),
    ],
)
def test_render_refuses_nan_and_oversized_frames(files, tmp_path, option, value, why):
    res = invoke("render", files["run"], "--out", tmp_path / "v.mp4", option, value)
    assert_refused(res, f"Invalid value for '{option}': {why} (see 'auv render --help')")
    assert not (tmp_path / "v.mp4").exists()


def test_render_into_an_unwritable_place_is_refused_before_drawing(files):
    out = files["below_file"] / "v.mp4"
    res = invoke("render", files["run"], "--out", out)
    assert_refused(res, f"--out {out}: cannot create the folder (Not a directory)")


@pytest.mark.parametrize(
    ("option", "value"), [("--interval", "nan"), ("--tol", "inf"), ("--fin-rate-weight", "nan")]
)
def test_bound_refuses_non_finite_options(files, tmp_path, option, value):
    res = invoke("bound", files["scenario"], "--out", tmp_path / "b", option, value)
    assert_refused(
        res, f"Invalid value for '{option}': '{value}' is not a finite number (see 'auv bound --help')"
    )
    assert not (tmp_path / "b").exists()


def test_bound_into_an_unwritable_folder_is_refused_before_the_solve(files):
    out = files["below_file"]
    res = invoke("bound", files["scenario"], "--out", out)
    assert_refused(res, f"--out {out}: cannot create the folder (Not a directory)")


def test_report_into_an_unwritable_folder_names_the_option_not_the_results(files):
    out = files["below_file"]
    res = invoke("report", files["run"], "--out", out)
    assert_refused(res, f"--out {out}: cannot create the folder (Not a directory)")


@pytest.mark.parametrize("verb", ["run", "sweep"])
def test_connect_to_something_that_is_no_rerun_address_is_refused_before_running(files, tmp_path, verb):
    res = invoke(verb, files["scenario"], "--out", tmp_path / "o", "--connect", "notaurl")
    assert_refused(
        res,
        "Invalid value for '--connect': 'notaurl' is not a Rerun address; expected e.g. "
        "rerun+http://127.0.0.1:9876/proxy (schemes rerun://, rerun+http://, rerun+https://) "
        f"(see 'auv {verb} --help')",
    )
    assert not (tmp_path / "o").exists()


def test_leaderboard_render_of_a_missing_results_file_writes_nothing(tmp_path):
    res, md = tmp_path / "nosuch.json", tmp_path / "lb.md"
    out = invoke("leaderboard", "--render", "--results", res, "--markdown", md)
    assert_refused(out, f"{res}: no such results file")
    assert not res.exists() and not md.exists()


def test_render_of_a_scenario_that_logs_no_time_series_is_one_line(files, tmp_path):
    res = invoke(
        "render", files["scenario"], "--out", tmp_path / "v.mp4", "--runs-dir", tmp_path / "runs",
        "--set", "logging.columns=[]", "--no-progress",
    )  # fmt: skip
    [where] = [d for d in (tmp_path / "runs").iterdir() if d.is_dir()]
    assert res.exit_code == 2, res.output
    assert res.output.splitlines()[-1] == (
        f"error: {where}: the run wrote no timeseries.parquet (logging.timeseries = false, or "
        "logging.columns = []?): nothing to render"
    )
    assert not (tmp_path / "v.mp4").exists()


def test_tune_refuses_a_param_the_sweep_draws_before_anything_runs(tmp_path):
    p = tmp_path / "mc.toml"
    p.write_text(
        SCENARIO.replace('"tiny"', '"tinymc"')
        + "[sweep]\nruns = 3\nseed = 1\n[sweep.random]\n"
        + '"controller.delta_s" = { dist = "uniform", low = 0.0, high = 0.01 }\n'
    )
    res = invoke("tune", p, "--param", "delta_s=0:0.1", "--out", tmp_path / "t")
    assert_refused(
        res,
        "--param controller.delta_s: swept by sweep.random of tinymc; tune a setting the sweep does not "
        "set (or remove it from the sweep table)",
    )
    assert not (tmp_path / "t").exists()


@pytest.mark.parametrize("engine", ["batch", "pool"])
def test_a_limit_that_fires_at_once_is_the_runs_timeout_not_a_worker_death(tmp_path, engine):
    """--run-timeout 1e-9: the alarm rings before the run's own try; the run is a timeout, nothing else."""
    import subprocess
    import sys

    scenario = tmp_path / "one.toml"
    scenario.write_text(SCENARIO + '[sweep.grid]\n"controller.delta_s" = [0.0]\n')
    cmd = [sys.executable, "-m", "auv_env.cli", "sweep", str(scenario), "--workers", "1", "--engine", engine]
    cmd += ["--run-timeout", "1e-9", "--out", str(tmp_path / "out"), "--no-progress"]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert res.returncode == 1, res.stderr
    said = res.stdout + res.stderr
    failed = [line for line in said.splitlines() if line.startswith("failed")]
    assert len(failed) == 1 and failed[0].endswith(
        ": timeout: the run exceeded its wall-clock limit of 1e-09 s (limits.run_timeout)"
    ), said
    assert "engine error" not in said and "worker died" not in said
