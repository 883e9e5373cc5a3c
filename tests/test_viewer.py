"""The real Rerun viewer opens a run's recording and a live stream (screenshots under Xvfb).

These start the `rerun` executable with Mesa's software Vulkan driver, which takes a minute or
more on 2 CPU cores, so they are marked ``viewer`` and left out of the default run (see
pyproject.toml); `.ci/run` runs them as a step of their own after installing xvfb and
mesa-vulkan-drivers.

They skip only where the viewer cannot run here: no `rerun` executable, no display and no Xvfb,
or a viewer log that names one of :data:`NO_VIEWER_HERE` (no X server, no display, no graphics
adapter or Vulkan driver). Any other non-zero exit fails with the viewer's log.

A viewer started with ``--screenshot-to`` takes its screenshot and quits when it has drawn a few
frames, whatever is still arriving, so the live stream does not go to it: the run streams live to
a ``rerun --serve-grpc`` proxy (as ``auv run --connect`` streams to any viewer or server); a
recorder connected to the proxy must receive the stream's last row, and then the viewer connects
to the same proxy, takes the stream and its screenshot. Every wait is on a condition (the display
named by Xvfb, the proxy's port accepting a connection, the last row on disk), with a deadline.
"""

from __future__ import annotations

import os
import pathlib
import re
import select
import shutil
import signal
import socket
import subprocess
import time
import warnings

import numpy as np
import pytest

pytestmark = pytest.mark.viewer

WINDOW = "900x560"
TIMEOUT = 400  # s, per viewer
#: viewer log lines that mean it cannot run on this machine (the only reasons to skip)
NO_VIEWER_HERE = (
    "Failed to open connection to X server",
    "neither WAYLAND_DISPLAY nor WAYLAND_SOCKET nor DISPLAY is set",
    "Failed to create surface for any enabled backend",
    "Failed to find a suitable adapter",
    "NoSuitableAdapterFound",
)


def _wait_for(condition, timeout: float, what: str, proc: subprocess.Popen | None = None, log=None):
    """Polls ``condition()`` until it returns a true value (returned) or fails after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if proc is not None and proc.poll() is not None:
            text = log.read_text(errors="replace") if log is not None else ""
            pytest.fail(f"{what}: the process exited ({proc.returncode}) first\n{text[-2000:]}")
        if time.monotonic() > deadline:
            text = log.read_text(errors="replace") if log is not None else ""
            pytest.fail(f"{what}: not within {timeout} s\n{text[-2000:]}")
        time.sleep(0.05)


@pytest.fixture(scope="module")
def display():
    """A display for the viewer: $DISPLAY if set, else an Xvfb started here (on a display it picks)."""
    if shutil.which("rerun") is None:
        pytest.skip("no `rerun` executable on PATH (pip install rerun-sdk)")
    if os.environ.get("DISPLAY"):
        yield os.environ["DISPLAY"]
        return
    if shutil.which("Xvfb") is None:
        pytest.skip("no display and no Xvfb (apt-get install xvfb)")
    read, write = os.pipe()
    proc = subprocess.Popen(
        ["Xvfb", "-displayfd", str(write), "-screen", "0", "1600x1000x24"],
        pass_fds=(write,),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    os.close(write)
    name = b""
    deadline = time.monotonic() + 60
    while not name.endswith(b"\n") and time.monotonic() < deadline:
        ready, _, _ = select.select([read], [], [], 1.0)
        if ready:
            chunk = os.read(read, 64)
            if not chunk:
                break
            name += chunk
    os.close(read)
    assert name.strip().isdigit(), f"Xvfb named no display (exit {proc.poll()})"
    yield f":{name.decode().strip()}"
    proc.terminate()
    proc.wait(timeout=10)


def _rerun(args: list[str], log: pathlib.Path, display: str | None = None) -> subprocess.Popen:
    env = dict(os.environ, WGPU_BACKEND=os.environ.get("WGPU_BACKEND", "vulkan"))
    if display is not None:
        env["DISPLAY"] = display
    # its own session: the `rerun` on PATH may be a shim whose child is the real executable, and
    # the whole group is stopped at the end
    return subprocess.Popen(
        ["rerun", *args], env=env, stdout=log.open("w"), stderr=subprocess.STDOUT, start_new_session=True
    )


def _viewer(display: str, args: list[str], log: pathlib.Path) -> subprocess.Popen:
    # --port 0: its own server on a free port, never a viewer already listening on 9876
    return _rerun(["--window-size", WINDOW, "--port", "0", *args], log, display)


def _check(proc: subprocess.Popen, shot: pathlib.Path, log: pathlib.Path) -> None:
    rc = proc.wait(timeout=TIMEOUT)
    text = log.read_text(errors="replace")
    if rc != 0:
        reason = next((r for r in NO_VIEWER_HERE if r in text), None)
        if reason is not None:
            pytest.skip(f"the viewer cannot run here (exit {rc}): {reason}")
    assert rc == 0, text[-2000:]
    assert " ERROR " not in text, text[-2000:]
    from PIL import Image

    img = np.asarray(Image.open(shot).convert("RGB"), dtype=float)
    assert img.shape[0] > 100 and img.shape[1] > 100
    assert img.std() > 5.0  # not a blank window


def _proxy_port(log: pathlib.Path) -> int | None:
    """The port a ``rerun --serve-grpc --port 0`` proxy listens on, once it accepts a connection."""
    found = re.search(r"Listening for gRPC connections on [^ ]*:(\d+)", log.read_text(errors="replace"))
    if found is None:
        return None
    port = int(found.group(1))
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=1.0):
            return port
    except OSError:
        return None


def _last_time(path: pathlib.Path) -> float | None:
    """The latest ``sim_time`` [s] in a ``.rrd`` file being written (None: nothing readable yet)."""
    import rerun as rr

    from auv_env.views.recording import TIMELINE

    if not path.exists():
        return None
    last = None
    try:
        with warnings.catch_warnings():  # a file still being written has no footer yet
            warnings.simplefilter("ignore")
            chunks = list(rr.chunk.RrdReader(path).stream())
        for chunk in chunks:
            batch = chunk.to_record_batch()
            if TIMELINE in batch.schema.names and batch.num_rows:
                t = float(np.max(batch.column(TIMELINE).cast("int64").to_numpy())) * 1e-9
                last = t if last is None else max(last, t)
    except Exception:  # a chunk still being written: not yet
        return last
    return last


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

    proxy_log, saver_log = tmp_path / "proxy.log", tmp_path / "recorder.log"
    proxy = _rerun(["--serve-grpc", "--port", "0"], proxy_log)
    saver = None
    try:
        port = _wait_for(lambda: _proxy_port(proxy_log), 60, "the proxy's port", proxy, proxy_log)
        url = f"rerun+http://127.0.0.1:{port}/proxy"
        live = recording.LiveStream(
            "live-test", application_id="viewer-test", fin_limit=0.2374, url=url, flush_interval=0.5
        )
        res = short_run(live)
        live.finish(res.columns)
        live.close()
        t = np.asarray(res.columns["t"])
        assert live.rows == len(t)
        # the proxy holds the whole stream: a recorder connected to it receives the last row
        got = tmp_path / "received.rrd"
        saver = _rerun(["--connect", url, "--save", str(got)], saver_log)
        last = _wait_for(
            lambda: (v := _last_time(got)) is not None and abs(v - t[-1]) < 1e-6 and v,
            120,
            f"the stream's last row (t = {t[-1]} s) at the recorder",
            saver,
            saver_log,
        )
        assert last == pytest.approx(t[-1], abs=1e-6)
        # the viewer takes the same stream from the proxy and draws it
        shot, log = tmp_path / "shot.png", tmp_path / "viewer.log"
        _check(_viewer(display, ["--connect", url, "--screenshot-to", str(shot)], log), shot, log)
    finally:
        for p in (saver, proxy):
            if p is not None:
                try:
                    os.killpg(p.pid, signal.SIGTERM)
                except ProcessLookupError:
                    pass
                p.wait(timeout=30)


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
