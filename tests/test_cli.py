"""The `auv` command line: verbs, exit codes, messages; every shipped scenario runs (briefly)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from click.testing import CliRunner
from scenario_texts import REDUCED3_SINE_TRACKING

from auv_env import cli
from auv_env.core import paths
from auv_env.runs import outputs
from auv_env.scenario import docs
from controllers import available_controllers

SCENARIO = f"""\
name = "c"
duration = 1.0

{REDUCED3_SINE_TRACKING}
[disturbance.d_out]
kind = "paper"
t_start = 0.5

[controller.depth]
name = "atsmc_ndo"
"""


def invoke(*args: str):
    return CliRunner().invoke(cli.main, list(args), catch_exceptions=False)


@pytest.fixture()
def scenario(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text(SCENARIO)
    return p


def test_help_on_every_verb():
    res = invoke("--help")
    assert res.exit_code == 0
    for verb in ("run", "sweep", "list", "report"):
        assert verb in res.output
        sub = invoke(verb, "--help")
        assert sub.exit_code == 0 and sub.output.startswith(f"Usage: main {verb} ")


def test_verbs_come_from_the_registration_table():
    group = cli.main
    assert {"run", "sweep", "list", "report"} <= set(group.list_commands(None))
    for verb in ("run", "sweep", "list", "report"):
        assert group.get_command(None, verb).name == verb


def test_run_prints_where_the_results_are(scenario, tmp_path):
    out = tmp_path / "out"
    res = invoke("run", str(scenario), "--out", str(out))
    assert res.exit_code == 0, res.output
    lines = res.output.strip().splitlines()
    assert lines[0].startswith("ok  c-") and "rms_depth_error=" in lines[0]
    assert lines[1].startswith("results: ")
    folder = lines[1].removeprefix("results: ")
    summary = json.loads((tmp_path / "out" / folder.rsplit("/", 1)[-1] / "summary.json").read_text())
    assert summary["status"] == "ok" and folder.endswith(summary["run_id"])
    assert (out / summary["run_id"] / "timeseries.parquet").exists()


def test_run_default_out_is_runs_under_the_current_directory(scenario, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = invoke("run", str(scenario), "--quiet")
    assert res.exit_code == 0
    folder = res.output.strip()
    assert folder.startswith(str(tmp_path / "runs" / "c-"))
    assert outputs.read_summary(folder)["status"] == "ok"


def test_set_overrides_reach_the_run(scenario, tmp_path):
    res = invoke(
        "run",
        str(scenario),
        "--out",
        str(tmp_path),
        "--quiet",
        "--set",
        "duration=0.5",
        "--set",
        "controller.depth.k1=1.5",
    )
    assert res.exit_code == 0
    s = outputs.read_summary(res.output.strip())
    assert s["settings"]["duration"] == 0.5 and s["settings"]["controller"]["depth"]["k1"] == 1.5


def test_invalid_scenario_exits_2_with_the_message_and_no_traceback(scenario, tmp_path):
    scenario.write_text(SCENARIO.replace('name = "atsmc_ndo"', 'name = "atsmc_ndo"\nkk1 = 1.0'))
    res = CliRunner().invoke(cli.main, ["run", str(scenario), "--out", str(tmp_path)])
    assert res.exit_code == 2
    assert res.output == (
        f"error: {scenario}: unknown key 'controller.depth.kk1' (= 1.0) for name \"atsmc_ndo\"; "
        "did you mean 'controller.depth.k1'?\n"
    )
    assert "Traceback" not in res.output
    assert not any(tmp_path.glob("c-*"))


def test_bad_set_exits_2(scenario, tmp_path):
    res = CliRunner().invoke(cli.main, ["run", str(scenario), "--out", str(tmp_path), "--set", "duration=-3"])
    assert res.exit_code == 2
    assert res.output == "error: --set duration=-3: duration = -3: out of range: must be in (0, 1e+06] s\n"
    res = CliRunner().invoke(cli.main, ["run", str(tmp_path / "missing.toml")])
    assert res.exit_code == 2 and res.output == f"error: {tmp_path / 'missing.toml'}: no such scenario file\n"


def test_a_failed_run_exits_1_and_says_why(scenario, tmp_path):
    res = CliRunner().invoke(
        cli.main,
        [
            "run",
            str(scenario),
            "--out",
            str(tmp_path),
            "--set",
            "controller.name=constant",
            "--set",
            "plant.overrides.M_qabsq=188",
            "--set",
            "initial.nu=[1.54,0,0,0,0.2,0]",
        ],
    )
    assert res.exit_code == 1
    first = res.output.splitlines()[0]
    assert (
        first.startswith("failed  c-") and ": reduced3: non-finite or diverged state at t = 0.235 s" in first
    )


def test_the_module_runs_as_a_script(scenario, tmp_path):
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "auv_env.cli",
            "run",
            str(scenario),
            "--out",
            str(tmp_path),
            "--set",
            "duration=0.2",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    assert f"results: {tmp_path}/c-" in res.stdout
    bad = subprocess.run(
        [sys.executable, "-m", "auv_env.cli", "run", str(scenario), "--set", "durat=1"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == 2
    assert bad.stderr == "error: --set durat=1: unknown key 'durat' (= 1); did you mean 'duration'?\n"


SWEEP = (
    SCENARIO
    + """
[sweep.grid]
"controller.depth.k1" = [1.0, 1.4]
"controller.depth.K_Omega1" = [0.0, 0.5]
"""
)


def test_sweep_then_report(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(SWEEP.replace('name = "c"', 'name = "s"'))
    out = tmp_path / "sweep"
    res = invoke("sweep", str(p), "--out", str(out), "--workers", "1", "--no-progress")
    assert res.exit_code == 0, res.output
    assert "4 runs: 4 controlled, 0 lost, 0 surfaced, 0 diverged; 0 failed (0 already complete" in res.output
    assert f"summary: {out / 'summary.parquet'}" in res.output
    cols = outputs.read_sweep_summary(out)
    assert list(cols["controller.depth.k1"]) == [1.0, 1.0, 1.4, 1.4]
    assert list(cols["controller.depth.K_Omega1"]) == [0.0, 0.5, 0.0, 0.5]
    for m in (
        "rms_depth_error",
        "max_depth_error",
        "max_abs_delta_s",
        "saturation_fraction",
        "chattering_index",
    ):
        assert m in cols
    again = invoke("sweep", str(p), "--out", str(out), "--workers", "2", "--no-progress")
    assert (
        "4 runs: 4 controlled, 0 lost, 0 surfaced, 0 diverged; 0 failed (4 already complete" in again.output
    )
    rep = invoke("report", str(out))
    assert rep.exit_code == 0 and rep.output == f"report: {out / 'report' / 'report.md'}\n"
    md = (out / "report" / "report.md").read_text()
    # titled by the scenario that was swept (its name is "s"), not by the results folder ("sweep")
    assert md.startswith(
        f"# Sweep s\n\nResults in `{out}`. 4 runs: 4 controlled, 0 lost, 0 surfaced, 0 diverged; 0 failed."
    )
    assert (
        "| run_id | status | verdict | `controller.depth.k1` [1/s] | `controller.depth.K_Omega1` [1/s^2] | "
        "rms_depth_error [m] |" in md
    )
    for fig in (
        "metrics_vs_controller_depth_k1.png",
        "metrics_vs_controller_depth_K_Omega1.png",
        "depth_error_runs.png",
    ):
        assert (out / "report" / fig).stat().st_size > 1000
        assert f"]({fig})" in md
    run = out / cols["run_id"][0]
    rep = invoke("report", str(run))
    assert rep.exit_code == 0
    md = (run / "report" / "report.md").read_text()
    assert md.startswith(f"# Run {cols['run_id'][0]}\n") and "| rms_depth_error |" in md
    for fig in ("depth.png", "pitch.png", "disturbance.png", "actuators.png"):
        assert (run / "report" / fig).stat().st_size > 1000


def test_sweep_with_a_failing_run_exits_1(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(
        SWEEP.replace(
            '"controller.depth.K_Omega1" = [0.0, 0.5]', '"plant.overrides.M_qabsq" = [-188.0, 188.0]'
        )
        .replace('[controller.depth]\nname = "atsmc_ndo"', '[controller]\nname = "constant"')
        .replace('"controller.depth.k1" = [1.0, 1.4]\n', "")
        .replace("[initial]\n", "[initial]\nnu = [1.54, 0.0, 0.0, 0.0, 0.2, 0.0]\n")
    )
    res = CliRunner().invoke(
        cli.main, ["sweep", str(p), "--out", str(tmp_path / "o"), "--workers", "1", "--no-progress"]
    )
    assert res.exit_code == 1
    assert "2 runs: 1 controlled, 0 lost, 0 surfaced, 1 diverged; 1 failed (0 already complete" in res.output
    cols = outputs.read_sweep_summary(tmp_path / "o")
    assert list(cols["status"]) == ["ok", "failed"]
    assert cols["error"][1].startswith("reduced3: non-finite or diverged state at t = 0.235 s")


def test_report_of_a_folder_without_results_exits_2(tmp_path):
    res = CliRunner().invoke(cli.main, ["report", str(tmp_path)])
    assert res.exit_code == 2
    assert (
        res.output
        == f"error: {tmp_path}: neither a run folder (summary.json) nor a sweep folder (run folders)\n"
    )


def test_list_controllers_and_scenarios():
    res = invoke("list", "controllers")
    names = [ln.split()[0] for ln in res.output.splitlines()]
    assert names == available_controllers()
    assert {"atsmc_ndo", "constant", "heading_pd", "pid_depth", "smc", "speed_pi"} <= set(names)
    res = invoke("list", "scenarios")
    rows = {ln.split()[0]: ln for ln in res.output.splitlines()}
    assert set(rows) == {p.stem for p in paths.scenarios_dir().glob("*.toml")}
    assert "  18 runs  " in rows["gain_sweep_atsmc"] and "  16 runs  " in rows["monte_carlo_disturbance"]
    assert "   1 run   " in rows["paper_case1"]
    res = CliRunner().invoke(cli.main, ["list", "plants"])
    assert res.exit_code == 2


def test_scenarios_readme_and_its_site_copy_are_up_to_date():
    assert docs.readme_path().read_text(encoding="utf-8") == docs.render(), (
        "scenarios/README.md is out of date: run python -m auv_env.scenario.docs --write"
    )
    site = docs.site_path().read_text(encoding="utf-8")
    assert site == docs.render_site(), "docs/reference/scenarios.md is out of date: run the same"
    assert "](" not in site.split("## Keys")[0] and "`scenarios/paper_case1.toml`" in site


SHIPPED = sorted(paths.scenarios_dir().glob("*.toml"))


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_shipped_scenario_runs_briefly(path, tmp_path):
    from auv_env.scenario import expand, load_scenario

    sc = load_scenario(path, ("duration=2",))
    if sc.sweep is None:
        res = invoke("run", str(path), "--out", str(tmp_path), "--set", "duration=2")
        assert res.exit_code in (0, 1), res.output
    else:
        res = invoke(
            "sweep",
            str(path),
            "--out",
            str(tmp_path),
            "--set",
            "duration=2",
            "--workers",
            "1",
            "--no-progress",
        )
        assert res.exit_code in (0, 1), res.output
        assert len(outputs.read_sweep_summary(tmp_path)["run_id"]) == len(expand(sc))
    summaries = [outputs.read_summary(d) for d in tmp_path.iterdir() if d.is_dir()]
    assert summaries and all(s["status"] == "ok" for s in summaries), [s.get("error") for s in summaries]
    for s in summaries:
        cols = outputs.read_timeseries(tmp_path / s["run_id"])
        assert len(cols["t"]) == 200 and cols["t"][-1] == pytest.approx(1.99)


def test_sweep_on_a_dask_scheduler(tmp_path, local_dask_cluster):
    address = local_dask_cluster.scheduler_address
    p = tmp_path / "s.toml"
    p.write_text(
        SWEEP.replace('name = "c"', 'name = "s"').replace('"controller.depth.K_Omega1" = [0.0, 0.5]\n', "")
    )
    res = invoke("sweep", str(p), "--out", str(tmp_path / "o"), "--scheduler", address, "--no-progress")
    assert res.exit_code == 0, res.output
    assert res.output.startswith(f"s: 2 runs on Dask scheduler {address} -> {tmp_path / 'o'}\n")
    assert "2 runs: 2 controlled, 0 lost, 0 surfaced, 0 diverged; 0 failed (0 already complete" in res.output
    assert list(outputs.read_sweep_summary(tmp_path / "o")["status"]) == ["ok", "ok"]
