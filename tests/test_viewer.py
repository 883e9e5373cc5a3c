"""The real Rerun viewer opens a run's recording and a live stream (screenshots under Xvfb).

These start the `rerun` executable with Mesa's software Vulkan driver, which takes a minute or
more on 2 CPU cores, so they are marked ``viewer`` and left out of the default run (see
pyproject.toml); `.ci/run` runs them as a step of their own after installing xvfb and
mesa-vulkan-drivers. They skip when the executable or a display cannot start.
"""

from __future__ import annotations

import os
import pathlib
import shutil
import socket
import subprocess
import time

import numpy as np
import pytest

pytestmark = pytest.mark.viewer

WINDOW = "900x560"
TIMEOUT = 400  # s, per viewer


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def display():
    """A display for the viewer: $DISPLAY if set, else an Xvfb started here."""
    if shutil.which("rerun") is None:
        pytest.skip("no `rerun` executable on PATH (pip install rerun-sdk)")
    if os.environ.get("DISPLAY"):
        yield os.environ["DISPLAY"]
        return
    if shutil.which("Xvfb") is None:
        pytest.skip("no display and no Xvfb (apt-get install xvfb)")
    num = 90 + os.getpid() % 900
    proc = subprocess.Popen(
        ["Xvfb", f":{num}", "-screen", "0", "1600x1000x24"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    time.sleep(1.5)
    if proc.poll() is not None:
        pytest.skip(f"Xvfb :{num} did not start")
    yield f":{num}"
    proc.terminate()
    proc.wait(timeout=10)


def _viewer(display: str, args: list[str], log: pathlib.Path) -> subprocess.Popen:
    env = dict(os.environ, DISPLAY=display, WGPU_BACKEND=os.environ.get("WGPU_BACKEND", "vulkan"))
    return subprocess.Popen(
        ["rerun", "--window-size", WINDOW, *args], env=env, stdout=log.open("w"), stderr=subprocess.STDOUT
    )


def _check(proc: subprocess.Popen, shot: pathlib.Path, log: pathlib.Path) -> None:
    rc = proc.wait(timeout=TIMEOUT)
    text = log.read_text(errors="replace")
    if rc != 0 and "wgpu adapter backend" not in text:
        pytest.skip(f"the viewer could not start here (exit {rc}): {text.strip().splitlines()[-1:]}")
    assert rc == 0, text[-2000:]
    assert " ERROR " not in text, text[-2000:]
    from PIL import Image

    img = np.asarray(Image.open(shot).convert("RGB"), dtype=float)
    assert img.shape[0] > 100 and img.shape[1] > 100
    assert img.std() > 5.0  # not a blank window


@pytest.fixture(scope="module")
def short_run():
    from auv_env.loop.runner import run_closed_loop
    from auv_env.plants.mujoco6dof import Mujoco6DOF
    from auv_env.sim.references import Step
    from controllers.registry import make_composite

    return lambda observer=None: run_closed_loop(
        Mujoco6DOF(fin_limit=0.2374),
        make_composite(),
        duration=2.0,
        depth_ref=Step(5.0, 6.0, 0.5),
        observer=observer,
    )


def test_viewer_opens_a_recording(display, short_run, tmp_path):
    from auv_env.views import recording

    res = short_run()
    rrd = recording.write_recording(
        tmp_path / "run.rrd", res.columns, run_name="viewer-test", fin_limit=0.2374
    )
    shot, log = tmp_path / "shot.png", tmp_path / "viewer.log"
    _check(_viewer(display, ["--screenshot-to", str(shot), str(rrd)], log), shot, log)


def test_viewer_takes_a_live_stream(display, short_run, tmp_path):
    from auv_env.views import recording

    port = _free_port()
    shot, log = tmp_path / "shot.png", tmp_path / "viewer.log"
    proc = _viewer(display, ["--port", str(port), "--screenshot-to", str(shot)], log)
    time.sleep(3.0)
    if proc.poll() is not None:
        _check(proc, shot, log)  # it exited at once: skip or fail with its log
    live = recording.LiveStream(
        "live-test",
        application_id="viewer-test",
        fin_limit=0.2374,
        url=f"rerun+http://127.0.0.1:{port}/proxy",
        flush_interval=0.5,
    )
    res = short_run(live)
    live.finish(res.columns)
    live.close()
    assert live.rows == len(res.columns["t"])
    _check(proc, shot, log)


def _hull_width_share(shot: pathlib.Path) -> float:
    """The share of the 3D view's width (the window's left 40 %) where the yellow hull shows.

    A column counts where the yellow pixels run at least 1.2 % of the window height down it: the
    hull (about 2.5 %), not the trail (a 5-point line, about 0.5 %).
    """
    from PIL import Image

    img = np.asarray(Image.open(shot).convert("RGB"), dtype=int)
    h, w, _ = img.shape
    view = img[int(0.05 * h) : int(0.84 * h), : int(0.40 * w)]
    r, g, b = view[..., 0], view[..., 1], view[..., 2]
    yellow = (r > 150) & (g > 100) & (b < 90) & (r > b + 80)
    need = max(3, int(0.012 * h))
    wide = 0
    for x in range(view.shape[1]):
        d = np.diff(np.concatenate([[0], yellow[:, x].astype(int), [0]]))
        starts, ends = np.where(d == 1)[0], np.where(d == -1)[0]
        if starts.size and (ends - starts).max() >= need:
            wide += 1
    return wide / view.shape[1]


def test_viewer_opens_a_scenario_recording_at_the_end_with_the_vehicle_framed(display, tmp_path):
    """The blueprint frames the vehicle: its hull fills at least a tenth of the 3D view's width."""
    from auv_env.core import paths
    from auv_env.scenario import build, load_scenario, single_run
    from auv_env.views import recording

    sc = load_scenario(paths.scenarios_dir() / "paper_case1_6dof_limited.toml", ["duration=4"])
    spec = single_run(sc)
    cols = build.run(spec.settings).columns
    rrd = recording.write_run_recording(tmp_path, spec.run_id, spec.settings, cols)
    shot, log = tmp_path / "shot.png", tmp_path / "viewer.log"
    _check(_viewer(display, ["--screenshot-to", str(shot), str(rrd)], log), shot, log)
    assert _hull_width_share(shot) >= 0.1
