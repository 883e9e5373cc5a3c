"""What `auv` shows: the verdict line with units, shipped scenarios by name, dropped keys, video types."""

import pytest
from click.testing import CliRunner

from auv_env import cli
from auv_env.core import paths
from auv_env.scenario.errors import ScenarioError
from auv_env.views import render


def invoke(*args: str):
    return CliRunner().invoke(cli.main, list(args), catch_exceptions=False)


def test_shipped_scenario_by_name():
    assert cli.resolve_scenario("paper_case1") == paths.scenarios_dir() / "paper_case1.toml"
    assert cli.resolve_scenario("paper_case1.toml") == paths.scenarios_dir() / "paper_case1.toml"
    with pytest.raises(ScenarioError, match=r"paper_cas1: no such scenario file.*did you mean paper_case1"):
        cli.resolve_scenario("paper_cas1")
    res = CliRunner().invoke(cli.main, ["run", "paper_cas1"])
    assert res.exit_code == 2
    assert res.stderr.startswith("error: paper_cas1: no such scenario file, nor a shipped scenario")


def test_run_prints_status_verdict_units_and_where_to_look(tmp_path):
    res = invoke("run", "paper_case1", "--out", str(tmp_path), "--set", "duration=12", "--quiet")
    folder = res.stdout.strip()
    res = invoke("run", "paper_case1", "--out", str(tmp_path), "--set", "duration=12")
    # stdout only: stderr may carry log lines of other tests' background threads (Dask) under xdist
    line, results, look = res.stdout.splitlines()[-3:]
    # the paper's unlimited fins: a fin angle no fin can turn, flagged beside the verdict
    assert line.startswith("ok  paper_case1-") and (
        "  verdict=controlled (fin demand 36.2 rad = 2075 deg: unlimited fins, not realisable)  " in line
    )
    assert " m  max_depth_error=" in line and "max_abs_delta_s=36.21 rad" in line
    assert "chattering_index=" in line and " rad/s" in line
    assert results == f"results: {folder}"
    assert look.startswith(f"look: auv report {folder}")


def test_a_set_that_drops_keys_says_so_on_stderr(tmp_path):
    res = CliRunner().invoke(
        cli.main,
        [
            "run",
            "paper_case1",
            "--out",
            str(tmp_path),
            "--set",
            "duration=1",
            "-q",
            "--set",
            "reference.depth.kind=constant",
        ],
    )
    assert res.exit_code == 0
    assert (
        "note: --set reference.depth.kind=constant dropped reference.depth.offset, "
        "reference.depth.amplitude, reference.depth.period (not keys of 'constant')"
    ) in res.stderr
    assert "note:" not in res.stdout


def test_render_refuses_what_the_writer_cannot_make(tmp_path):
    res = CliRunner().invoke(cli.main, ["render", "paper_case1", "--out", str(tmp_path / "v.avi")])
    assert res.exit_code == 2
    assert "cannot write a .avi file; the video writer makes H.264 in .mp4 only" in res.output
    with pytest.raises(ValueError, match=r"v.gif: cannot write a .gif file"):
        render.check_video_path(tmp_path / "v.gif")


def test_default_video_speed_and_status_line():
    import numpy as np

    assert render.default_speed(np.arange(0.0, 20.01, 0.01)) == 1.0
    assert render.default_speed(np.arange(0.0, 100.001, 0.01)) == pytest.approx(100.0 / 30.0)
    assert render.status_line(12.0, 5.021, 5.0, 0.2374) == (
        "t   12.0 s   depth   5.02 m   ref   5.00 m   delta_s +0.237 rad (+13.6 deg)"
    )


def test_sweep_connect_sends_each_finished_run(tmp_path):
    import rerun as rr

    server = rr.RecordingStream("test-server")
    url = server.serve_grpc(grpc_port=_free_port())
    p = tmp_path / "s.toml"
    p.write_text(
        'duration = 0.5\n[plant]\nkind = "reduced3"\n[controller.depth]\nname = "atsmc_ndo"\n'
        '[sweep.grid]\n"controller.depth.k1" = [1.0, 1.4]\n'
    )
    res = CliRunner().invoke(
        cli.main,
        ["sweep", str(p), "--out", str(tmp_path / "o"), "--workers", "1", "--no-progress", "--connect", url],
    )
    assert res.exit_code == 0, res.output
    assert "; 0 failed (" in res.stdout
    assert "could not send" not in res.stderr


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
