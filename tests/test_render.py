"""Headless rendering: the vehicle is in the frame, fins show their deflection, poses are NED."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

import auv_env  # noqa: F401  (registers the plugin, sets MUJOCO_GL)
from auv_env.core import frames
from auv_env.views import render

W, H = 160, 120
POS = (0.0, 0.0, 5.0)  # NED [m]: 5 m deep
LEVEL = (0.0, 0.0, 0.0)


@pytest.fixture(scope="module")
def renderer():
    with render.VehicleRenderer(W, H, camera="chase") as r:
        yield r


def _diff_mask(a: np.ndarray, b: np.ndarray, threshold: int = 8) -> np.ndarray:
    return np.abs(a.astype(int) - b.astype(int)).max(axis=2) > threshold


@pytest.mark.parametrize("camera", render.CAMERAS)
def test_frame_shows_the_vehicle(renderer, camera):
    """With the vehicle the frame differs from the empty scene exactly around the vehicle."""
    img = renderer.render(POS, LEVEL, camera=camera)
    empty = renderer.render(POS, LEVEL, camera=camera, show_vehicle=False)
    assert img.shape == (H, W, 3) and img.dtype == np.uint8
    mask = _diff_mask(img, empty)
    frac = mask.mean()
    assert 0.01 < frac < 0.5, frac  # a vehicle-sized blob, not the whole frame
    col, row = renderer.project(POS, camera=camera)  # the body origin (centre of buoyancy)
    assert 0 <= col < W and 0 <= row < H
    r0, c0 = int(round(row)), int(round(col))
    assert mask[max(r0 - 2, 0) : r0 + 3, max(c0 - 2, 0) : c0 + 3].any()
    # the hull is yellow (MJCF material 0.95 0.75 0.1): red and green well above blue
    rgb = img[mask].astype(float).mean(axis=0)
    assert rgb[0] > rgb[2] + 40 and rgb[1] > rgb[2] + 20, rgb
    # the empty scene is water: blue-green, no yellow anywhere
    assert empty[..., 2].astype(float).mean() > empty[..., 0].astype(float).mean()


def test_vehicle_moves_in_the_frame_with_its_pose(renderer):
    """The cameras track the vehicle's position but keep their orientation: a yaw turns the image."""

    def vehicle_mask(pos, euler):
        return _diff_mask(
            renderer.render(pos, euler, camera="side"),
            renderer.render(pos, euler, camera="side", show_vehicle=False),
        )

    base = vehicle_mask(POS, LEVEL)
    far = vehicle_mask((100.0, -40.0, 12.0), LEVEL)
    assert (base != far).mean() < 0.01  # drawn in the same place: the camera tracks it
    yawed = vehicle_mask(POS, (0.0, 0.0, math.pi / 2))  # nose away from the side camera
    assert yawed.sum() < 0.5 * base.sum()


@pytest.mark.parametrize(
    "fin,kwargs", [("stern_plane_starboard", {"delta_s": 0.3}), ("rudder_top", {"delta_r": 0.3})]
)
def test_fin_deflection_changes_the_frame_at_the_fins(renderer, fin, kwargs):
    rest = renderer.render(POS, LEVEL, camera="chase")
    turned = renderer.render(POS, LEVEL, camera="chase", **kwargs)
    mask = _diff_mask(rest, turned)
    assert mask.sum() >= 10, mask.sum()
    # the changed pixels lie around the stern (fins at x = -0.638 m), not at the nose
    rows, cols = np.nonzero(mask)
    stern = renderer.project((-0.638, 0.0, 5.0))
    nose = renderer.project((0.8, 0.0, 5.0))
    d_stern = np.hypot(cols - stern[0], rows - stern[1]).mean()
    d_nose = np.hypot(cols - nose[0], rows - nose[1]).mean()
    assert d_stern < d_nose


def test_fin_bodies_turn_about_their_axes(renderer):
    """The fin body frames are the hull's turned by the deflection: +y for stern planes, +z for rudders."""
    renderer.set_pose(POS, (0.1, -0.2, 0.7), delta_s=0.2, delta_r=-0.15)
    m, d = renderer.model, renderer.data
    hull = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "remus100")
    R_hull = d.xmat[hull].reshape(3, 3)
    for name, axis, angle in (("stern_plane_port", 1, 0.2), ("rudder_bottom", 2, -0.15)):
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
        rel = R_hull.T @ d.xmat[b].reshape(3, 3)
        c, s = math.cos(angle), math.sin(angle)
        expected = {
            1: np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            2: np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]),
        }[axis]
        np.testing.assert_allclose(rel, expected, atol=1e-12)


def test_pose_is_converted_from_ned(renderer):
    euler = (0.1, -0.2, 0.7)
    renderer.set_pose((3.0, -2.0, 7.5), euler)
    m, d = renderer.model, renderer.data
    hull = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "remus100")
    np.testing.assert_allclose(d.xpos[hull], [3.0, 2.0, -7.5], atol=1e-12)  # MuJoCo world: y west, z up
    R_ned = frames.R_NED_MJ @ d.xmat[hull].reshape(3, 3)
    np.testing.assert_allclose(R_ned, frames.rotation_from_euler(*euler), atol=1e-12)


def test_water_look(renderer):
    m = renderer.model
    look = render.WaterLook()
    assert renderer._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_FOG]
    assert m.vis.map.fogend * m.stat.extent == pytest.approx(look.fog_end, rel=1e-6)
    assert m.vis.map.fogstart * m.stat.extent == pytest.approx(look.fog_start, rel=1e-6)
    np.testing.assert_allclose(m.vis.rgba.fog, look.fog_rgba, atol=1e-6)
    assert m.ntex > 0 and (m.tex_type == mujoco.mjtTexture.mjTEXTURE_SKYBOX).any()


def test_unknown_camera_refused(renderer):
    with pytest.raises(ValueError, match="unknown camera 'top'.*chase"):
        renderer.render(POS, LEVEL, camera="top")


def test_sample_trajectory_interpolates_and_unwraps():
    cols = {
        "t": np.array([0.0, 1.0]),
        "x": np.array([0.0, 2.0]),
        "y": np.zeros(2),
        "z": np.array([5.0, 7.0]),
        "phi": np.zeros(2),
        "theta": np.zeros(2),
        "psi": np.array([3.1, -3.1]),
        "delta_s": np.array([0.0, 0.2]),
    }
    s = render.sample_trajectory(cols, np.array([0.5]))
    np.testing.assert_allclose(s["position"][0], [1.0, 0.0, 6.0])
    assert abs(s["euler"][0, 2]) == pytest.approx(3.1 + (2 * math.pi - 6.2) / 2)  # through +-pi, not 0
    assert s["delta_s"][0] == pytest.approx(0.1) and s["delta_r"][0] == 0.0


def test_frame_times():
    np.testing.assert_allclose(render.frame_times(np.array([0.0, 0.01, 1.0]), fps=10), np.arange(11) / 10)
    np.testing.assert_allclose(
        render.frame_times(np.arange(0, 2.01, 0.01), fps=5, speed=2.0), np.arange(6) * 0.4
    )


def test_parse_size():
    assert render.parse_size("320x240") == (320, 240)
    for bad in ("320", "0x10", "axb", "1x2x3"):
        with pytest.raises(ValueError):
            render.parse_size(bad)


def _columns(n: int = 21, dt: float = 0.05) -> dict[str, np.ndarray]:
    t = np.arange(n) * dt
    return {
        "t": t,
        "x": 1.5 * t,
        "y": np.zeros(n),
        "z": 5.0 + 0.2 * t,
        "phi": np.zeros(n),
        "theta": 0.1 * np.sin(t),
        "psi": 0.2 * t,
        "delta_s": 0.2 * np.sin(5 * t),
        "delta_r": np.zeros(n),
    }


def test_write_video(tmp_path):
    import imageio.v3 as iio

    seen = []
    n = render.write_video(
        tmp_path / "v.mp4",
        _columns(),
        fps=10,
        size=(64, 48),
        progress=lambda done, total: seen.append((done, total)),
    )
    assert n == 11 and seen[-1] == (11, 11)
    video = tmp_path / "v.mp4"
    frames_ = iio.imread(video, plugin="pyav") if _has_pyav() else _read_ffmpeg(video)
    assert len(frames_) == 11 and frames_[0].shape == (48, 64, 3)
    assert not list(tmp_path.glob("*.part*"))


def _has_pyav() -> bool:
    try:
        import av  # noqa: F401
    except ImportError:
        return False
    return True


def _read_ffmpeg(path) -> list[np.ndarray]:
    import imageio.v2 as imageio

    with imageio.get_reader(path, format="ffmpeg") as r:
        return [f for f in r]


def test_render_cli_on_a_run_folder(tmp_path):
    from click.testing import CliRunner

    from auv_env import cli
    from auv_env.cli.render import render_command
    from auv_env.runs import outputs

    run = tmp_path / "run1"
    outputs.write_run(tmp_path, "run1", {"status": "ok"}, _columns(11))
    out = tmp_path / "clip.mp4"
    res = CliRunner().invoke(
        render_command,
        [str(run), "--out", str(out), "--fps", "10", "--size", "48x32", "--camera", "side", "--no-progress"],
    )
    assert res.exit_code == 0, res.output
    assert out.stat().st_size > 0 and "6 frames, 48x32" in res.output
    bad = CliRunner().invoke(render_command, [str(run), "--out", str(out), "--size", "big"])
    assert bad.exit_code == 2 and "WIDTHxHEIGHT" in bad.output
    assert cli.COMMANDS.get("render") == "auv_env.cli.render:render_command"


def test_auv_render_runs_a_scenario_first(tmp_path):
    from click.testing import CliRunner

    from auv_env import cli
    from auv_env.core import paths
    from auv_env.runs import outputs

    out = tmp_path / "trim.mp4"
    res = CliRunner().invoke(
        cli.main,
        [
            "render",
            str(paths.scenarios_dir() / "open_loop_trim.toml"),
            "--out",
            str(out),
            "--set",
            "duration=1",
            "--fps",
            "4",
            "--size",
            "32x24",
            "--runs-dir",
            str(tmp_path / "runs"),
            "--no-progress",
        ],
    )
    assert res.exit_code == 0, res.output
    (run,) = (p for p in (tmp_path / "runs").iterdir() if p.is_dir())  # (beside the folder's .lock)
    t = outputs.read_timeseries(run)["t"]
    n = math.floor((t[-1] - t[0]) * 4 + 1e-9) + 1  # frames at 4 fps over the logged time
    assert (run / outputs.SUMMARY).exists() and f"{n} frames, 32x24" in res.output
    assert out.stat().st_size > 0
