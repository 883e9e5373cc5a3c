"""Headless rendering of the REMUS 100: single frames, recorded trajectories and mp4 videos.

Rendering uses ``mujoco.Renderer`` on an offscreen OpenGL context. ``auv_env`` sets ``MUJOCO_GL=egl``
unless the caller chose otherwise; on a machine without a GPU, Mesa's llvmpipe provides EGL on the
CPU (``MUJOCO_GL=osmesa`` also works where libOSMesa is installed).

Poses come in the paper's frames (NED position of the body origin [m], ZYX Euler angles [rad]) and
are converted to MuJoCo's z-up world by :mod:`auv_env.core.frames`. The fins are welded, massless bodies;
they are turned to the applied deflections (:func:`fin_quaternions`) before each frame.

The renderer owns its own compiled model (visual settings are tuned on that copy only), so it never
changes a plant's model.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
from collections.abc import Callable, Iterator, Mapping, Sequence

import mujoco
import numpy as np

from auv_env.core import frames
from auv_env.core.vehicle import Vehicle, load_vehicle
from auv_env.plants import kinds as plant_kinds
from auv_env.sim import environment as environment_lib
from auv_env.sim import model as model_lib
from auv_env.sim import physics as physics_lib

#: cameras defined in scene.xml
CAMERAS = ("chase", "side")
#: colours (RGBA in [0, 1]) and width [m] of the markers drawn in videos
TRAIL_RGBA = (1.0, 0.35, 0.1, 1.0)
TRAIL_WIDTH = 0.015
REFERENCE_RGBA = (0.3, 0.9, 0.45, 0.9)
#: half length [m] of the reference-depth line drawn through the vehicle
REFERENCE_HALF_LENGTH = 4.0
#: the file types write_video can produce (imageio-ffmpeg's H.264 in an MP4 container)
VIDEO_SUFFIXES = (".mp4",)
#: a video of a run longer than this [s] is sped up to last this long by default (see default_speed)
DEFAULT_VIDEO_LENGTH = 30.0
#: the trail shows this many seconds of simulated time behind the vehicle
TRAIL_SECONDS = 30.0
#: columns a trajectory needs: NED position [m] and ZYX Euler angles [rad]; fins are optional
POSE_COLUMNS = ("t", "x", "y", "z", "phi", "theta", "psi")


@dataclasses.dataclass(frozen=True)
class WaterLook:
    """How the water looks in rendered frames (visual settings only).

    Attributes:
        fog_start: distance from the camera where fog begins [m].
        fog_end: distance where fog is complete [m] (visibility under water).
        fog_rgba: fog colour (red, green, blue, alpha), each in [0, 1].
        plane_grid: grid spacing used to draw the water surface and seabed planes [m]. MuJoCo
            draws a plane as a grid of quads; a coarse grid keeps software rendering fast.
        multisamples: anti-aliasing samples of the offscreen buffer (0: none, fastest).

    """

    fog_start: float = 2.0
    fog_end: float = 50.0
    fog_rgba: tuple[float, float, float, float] = (0.02, 0.22, 0.32, 1.0)
    plane_grid: float = 10.0
    multisamples: int = 4

    def __post_init__(self):
        if not (0.0 <= self.fog_start < self.fog_end):
            raise ValueError(f"need 0 <= fog_start < fog_end [m], got {self.fog_start!r}, {self.fog_end!r}")
        if not self.plane_grid > 0:
            raise ValueError(f"plane_grid must be a positive length [m], got {self.plane_grid!r}")
        if self.multisamples < 0:
            raise ValueError(f"multisamples must be >= 0, got {self.multisamples!r}")


# ------------------------------------------------------------------------------------------------
# Shared helpers (pure functions of the model; a plant may call them too)


def fin_table(
    model: mujoco.MjModel, vehicle: Vehicle | None = None
) -> list[tuple[int, int, int, np.ndarray]]:
    """The fin bodies of a compiled model: (body id, command index, turning axis, rest quaternion).

    The command index is 0 for the stern planes (delta_s) and 1 for the rudders (delta_r); the axis
    is the SNAME body axis the fin turns about (1: y, 2: z), as the vehicle's descriptor lists them
    (:func:`auv_env.sim.physics.fin_rows`; ``vehicle`` None: the default vehicle).
    """
    return physics_lib.fin_rows(model, vehicle)


def fin_quaternions(
    table: Sequence[tuple[int, int, int, np.ndarray]], delta_s: float, delta_r: float
) -> list[tuple[int, np.ndarray]]:
    """Body quaternions (w, x, y, z, relative to the hull) that show the given fin deflections.

    Each fin turns by its deflection about its body axis, the same convention as the plant
    (:func:`auv_env.sim.physics.fin_turn`): a positive stern-plane angle turns the fin about +y (leading
    edge up), which gives the nose-down pitch moment of a positive delta_s.

    Args:
        table: from :func:`fin_table`.
        delta_s: stern-plane deflection [rad].
        delta_r: rudder deflection [rad].

    Returns:
        (body id, quaternion) per fin.

    """
    angles = (float(delta_s), float(delta_r))
    return [(body, physics_lib.fin_turn(q0, axis, angles[act])) for body, act, axis, q0 in table]


def free_qpos(position_ned: Sequence[float], euler: Sequence[float]) -> np.ndarray:
    """Free-joint qpos (MuJoCo world position, quaternion) of a pose given in the paper's frames.

    Args:
        position_ned: body-origin position (x north, y east, z depth) [m].
        euler: (phi, theta, psi) ZYX Euler angles [rad], pitch positive nose up.

    """
    q_mj = frames.quat_ned_to_mj(frames.quat_from_euler(*euler))
    return np.concatenate([frames.ned_to_mj_vec(position_ned), q_mj])


def parse_size(text: str) -> tuple[int, int]:
    """``"WxH"`` -> (width, height) in pixels.

    Raises:
        ValueError: not two positive integers separated by ``x``.

    """
    parts = text.lower().split("x")
    try:
        w, h = (int(p) for p in parts)
    except ValueError:
        raise ValueError(f"size must look like 320x240 (WIDTHxHEIGHT in pixels), got {text!r}") from None
    if w < 1 or h < 1:
        raise ValueError(f"size must be positive, got {text!r}")
    return w, h


# ------------------------------------------------------------------------------------------------
# The scene's water surface and sea floor

#: geom names of the planes in scene.xml
SURFACE_GEOM, FLOOR_GEOM = "water_surface", "seabed"


def scene_levels(
    model: mujoco.MjModel | None = None, settings: Mapping | None = None
) -> dict[str, float | None]:
    """Depths [m] (NED, positive down) of the water surface and the sea floor of the scene.

    ``environment.floor_depth`` of a resolved scenario (``settings``), where it has the key, takes
    precedence over the scene's seabed plane.

    Args:
        model: a compiled scene model (None: scene.xml, compiled once per process).
        settings: a resolved scenario, or None.

    Returns:
        ``surface`` and ``floor`` depths [m]; None for a plane the scene does not have.
    """
    m = model if model is not None else _scene_model()
    out: dict[str, float | None] = {}
    for key, name in (("surface", SURFACE_GEOM), ("floor", FLOOR_GEOM)):
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)
        out[key] = None if g < 0 else float(frames.mj_to_ned_vec(m.geom_pos[g])[2])
    env = (settings or {}).get("environment", {}) or {}
    if env.get("floor_depth") is not None:
        out["floor"] = float(env["floor_depth"])
    return out


#: what a view says where the scenario has neither a water surface nor a sea floor
UNBOUNDED_WATER = "unbounded water"


def water_levels(settings: Mapping | None) -> dict[str, float | None]:
    """Depths [m] (NED, positive down) of the water surface and sea floor a scenario simulates.

    A view draws a surface and a floor only where the run had them: the surface where the plant
    models the sea (``mujoco6dof``) and ``environment.surface`` is true, the floor where
    ``environment.floor_depth`` is finite. A plant without a sea (``reduced3``) flies in unbounded
    water. Without settings: the scene's planes (:func:`scene_levels`).

    Returns:
        ``surface`` and ``floor`` depths [m], None where the scenario has none.
    """
    if settings is None:
        return scene_levels()
    try:
        sea = plant_kinds.kind_of(settings).sea
    except (KeyError, LookupError, TypeError, ValueError):  # an unknown or missing plant kind
        sea = True
    if not sea:
        return {"surface": None, "floor": None}
    levels = environment_lib.scene_levels(settings)
    return {"surface": levels["surface_depth"], "floor": levels["floor_depth"]}


def water_text(levels: Mapping[str, float | None]) -> str:
    """The water of a view in words: ``surface 0 m, sea floor 30 m``, ``surface 0 m, no floor``, ...

    ``unbounded water`` (:data:`UNBOUNDED_WATER`) where there is neither.
    """
    surface, floor = levels.get("surface"), levels.get("floor")
    if surface is None and floor is None:
        return UNBOUNDED_WATER
    parts = [f"surface {surface:g} m" if surface is not None else "no surface"]
    parts.append(f"sea floor {floor:g} m" if floor is not None else "no floor")
    return ", ".join(parts)


#: the geom group of a plane a scenario does not have (MuJoCo draws groups 0-2 by default)
HIDDEN_GROUP = 5


def water_model(levels: Mapping[str, float | None], vehicle: Vehicle | str | None = None) -> mujoco.MjModel:
    """The scene (scene.xml) with only the water a scenario has: for videos and camera frames.

    Args:
        levels: ``surface`` and ``floor`` depths [m] (:func:`water_levels`), None for a plane the
            scenario does not have (that plane is hidden); the seabed is moved to ``floor``.
        vehicle: the vehicle drawn (None: the default vehicle).
    """
    m = model_lib.build_model(scene=True, vehicle=vehicle)
    for key, name in (("surface", SURFACE_GEOM), ("floor", FLOOR_GEOM)):
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)
        if g < 0:
            continue
        if levels.get(key) is None:
            m.geom_group[g] = HIDDEN_GROUP
        else:
            pos = frames.mj_to_ned_vec(m.geom_pos[g]).astype(float)
            pos[2] = float(levels[key])
            m.geom_pos[g] = frames.ned_to_mj_vec(pos)
    return m


_SCENE: list[mujoco.MjModel] = []


def _scene_model() -> mujoco.MjModel:
    if not _SCENE:
        _SCENE.append(model_lib.build_model(scene=True))
    return _SCENE[0]


# ------------------------------------------------------------------------------------------------


def render_model(
    width: int, height: int, look: WaterLook = WaterLook(), model: mujoco.MjModel | None = None
) -> mujoco.MjModel:
    """A compiled scene model with the water look applied and an offscreen buffer of at least the size.

    Args:
        width: frame width [px].
        height: frame height [px].
        look: visual settings.
        model: a compiled scene model to start from (it is copied); None compiles scene.xml.

    """
    m = model_lib.build_model(scene=True) if model is None else _copy_model(model)
    extent = float(m.stat.extent)
    # fog distances are relative to the model extent in MuJoCo
    m.vis.map.fogstart = look.fog_start / extent
    m.vis.map.fogend = look.fog_end / extent
    m.vis.rgba.fog[:] = look.fog_rgba
    m.vis.quality.offsamples = int(look.multisamples)
    m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), int(width))
    m.vis.global_.offheight = max(int(m.vis.global_.offheight), int(height))
    planes = m.geom_type == mujoco.mjtGeom.mjGEOM_PLANE
    m.geom_size[planes, 2] = look.plane_grid
    return m


def _copy_model(model: mujoco.MjModel) -> mujoco.MjModel:
    import copy

    return copy.copy(model)


class VehicleRenderer:
    """Renders the vehicle at given poses and fin angles, offscreen.

    Args:
        width: frame width [px].
        height: frame height [px].
        camera: default camera name (``chase`` or ``side``, from scene.xml).
        look: water look.
        model: a compiled scene model to copy (None: the vehicle's scene.xml).
        vehicle: the vehicle drawn (its fin bodies; a :class:`~auv_env.core.vehicle.Vehicle`, a name or a
            folder); None: the default vehicle.

    Example:
        >>> with VehicleRenderer(320, 240) as r:
        ...     img = r.render((0, 0, 5), (0, 0.1, 0), delta_s=0.1)

    """

    def __init__(
        self,
        width: int = 320,
        height: int = 240,
        *,
        camera: str = "chase",
        look: WaterLook = WaterLook(),
        model: mujoco.MjModel | None = None,
        vehicle: Vehicle | str | None = None,
    ):
        if width < 1 or height < 1:
            raise ValueError(f"frame size must be positive, got {width}x{height}")
        self.vehicle = vehicle if isinstance(vehicle, Vehicle) else load_vehicle(vehicle)
        if model is None:
            model = model_lib.build_model(scene=True, vehicle=self.vehicle)
        self.model = render_model(width, height, look, model)
        self.data = mujoco.MjData(self.model)
        self.physics = physics_lib.VehiclePhysics(self.model, self.data, self.vehicle)
        self._cameras = {
            mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_CAMERA, i): i for i in range(self.model.ncam)
        }
        self.camera = self._camera_id(camera)
        self._renderer = mujoco.Renderer(self.model, height, width)
        self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_FOG] = True
        self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = True
        self.option = mujoco.MjvOption()
        self.width, self.height = width, height

    def _camera_id(self, name: str) -> int:
        if name not in self._cameras:
            raise ValueError(f"unknown camera {name!r}; the scene has {', '.join(sorted(self._cameras))}")
        return self._cameras[name]

    def set_pose(
        self,
        position_ned: Sequence[float],
        euler: Sequence[float],
        delta_s: float = 0.0,
        delta_r: float = 0.0,
    ) -> None:
        """Places the vehicle and turns its fins (positions the cameras too).

        Args:
            position_ned: body-origin position, NED [m] (z is depth, positive down).
            euler: (phi, theta, psi) [rad], pitch positive nose up.
            delta_s: stern-plane deflection [rad].
            delta_r: rudder deflection [rad].

        """
        m, d = self.model, self.data
        d.qpos[0:7] = free_qpos(position_ned, euler)
        for body, quat in self.physics.fin_quaternions(delta_s, delta_r):
            m.body_quat[body] = quat
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)  # the cameras track the centre of mass
        mujoco.mj_camlight(m, d)

    def render(
        self,
        position_ned: Sequence[float] | None = None,
        euler: Sequence[float] | None = None,
        delta_s: float = 0.0,
        delta_r: float = 0.0,
        *,
        camera: str | None = None,
        show_vehicle: bool = True,
        out: np.ndarray | None = None,
        trail: np.ndarray | None = None,
        depth_ref: float | None = None,
    ) -> np.ndarray:
        """One RGB frame, shape (height, width, 3), uint8.

        Args:
            position_ned: body-origin position, NED [m]; None keeps the last pose.
            euler: (phi, theta, psi) [rad]; None keeps the last pose.
            delta_s: stern-plane deflection [rad] (used with a pose).
            delta_r: rudder deflection [rad] (used with a pose).
            camera: camera name; None uses the default.
            show_vehicle: False hides the vehicle (the empty scene from the same camera).
            out: optional preallocated output array.
            trail: the path so far, (k, 3) NED points [m], drawn as a yellow line; None: none.
            depth_ref: the reference depth [m], drawn as a green line through the vehicle's position.

        """
        if position_ned is not None or euler is not None:
            if position_ned is None or euler is None:
                raise ValueError("give both position_ned and euler, or neither")
            self.set_pose(position_ned, euler, delta_s, delta_r)
        cam = self.camera if camera is None else self._camera_id(camera)
        self.option.geomgroup[2] = 1 if show_vehicle else 0
        self._renderer.update_scene(self.data, camera=cam, scene_option=self.option)
        if trail is not None or depth_ref is not None:
            self._add_markers(trail, depth_ref)
        return self._renderer.render(out=out)

    def _add_markers(self, trail: np.ndarray | None, depth_ref: float | None) -> None:
        """Adds the trail (NED points [m]) and a line at the reference depth [m] to the scene."""
        scn = self._renderer.scene
        if depth_ref is not None and math.isfinite(depth_ref) and scn.ngeom < scn.maxgeom:
            # a line at the reference depth through the vehicle's north-east position, along its heading
            here = frames.mj_to_ned_vec(self.data.qpos[0:3]).astype(float)
            psi = float(frames.euler_from_quat(frames.quat_mj_to_ned(self.data.qpos[3:7]))[2])
            along = np.array([math.cos(psi), math.sin(psi), 0.0]) * REFERENCE_HALF_LENGTH
            here[2] = depth_ref
            g = scn.geoms[scn.ngeom]
            mujoco.mjv_initGeom(
                g,
                mujoco.mjtGeom.mjGEOM_CAPSULE,
                np.zeros(3),
                np.zeros(3),
                np.eye(3).ravel(),
                np.array(REFERENCE_RGBA, dtype=np.float32),
            )
            mujoco.mjv_connector(
                g,
                mujoco.mjtGeom.mjGEOM_CAPSULE,
                TRAIL_WIDTH,
                frames.ned_to_mj_vec(here - along),
                frames.ned_to_mj_vec(here + along),
            )
            scn.ngeom += 1
        if trail is None or len(trail) < 2:
            return
        pts = np.array([frames.ned_to_mj_vec(p) for p in np.asarray(trail, dtype=float)])
        for a, b in zip(pts[:-1], pts[1:]):
            if scn.ngeom >= scn.maxgeom:
                break
            if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))) or np.allclose(a, b):
                continue
            g = scn.geoms[scn.ngeom]
            mujoco.mjv_initGeom(
                g,
                mujoco.mjtGeom.mjGEOM_CAPSULE,
                np.zeros(3),
                np.zeros(3),
                np.eye(3).ravel(),
                np.array(TRAIL_RGBA, dtype=np.float32),
            )
            mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_CAPSULE, TRAIL_WIDTH, a, b)
            scn.ngeom += 1

    def project(self, point_ned: Sequence[float], camera: str | None = None) -> tuple[float, float]:
        """Pixel coordinates (column, row) of a NED point [m] in the current frame of a camera."""
        cam = self.camera if camera is None else self._camera_id(camera)
        d = self.data
        p = frames.ned_to_mj_vec(point_ned) - d.cam_xpos[cam]
        R = d.cam_xmat[cam].reshape(3, 3)  # columns: camera x (right), y (up), -z (forward) in world
        c = R.T @ p
        f = 0.5 * self.height / math.tan(0.5 * math.radians(self.model.cam_fovy[cam]))
        col = 0.5 * self.width + f * c[0] / -c[2]
        row = 0.5 * self.height - f * c[1] / -c[2]
        return float(col), float(row)

    def close(self) -> None:
        """Frees the OpenGL context."""
        self._renderer.close()

    def __enter__(self) -> VehicleRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# ------------------------------------------------------------------------------------------------
# Trajectories


def frame_times(t: np.ndarray, fps: float, speed: float = 1.0) -> np.ndarray:
    """Simulation times [s] of the frames of a video of a run logged at times ``t`` [s].

    Args:
        t: logged sample times [s], increasing.
        fps: video frames per second.
        speed: simulated seconds per second of video (1: real time).

    """
    if not (fps > 0 and speed > 0):
        raise ValueError(f"fps and speed must be positive, got {fps!r}, {speed!r}")
    t = np.asarray(t, dtype=float)
    if t.size == 0:
        return t
    step = speed / fps
    n = int(math.floor((t[-1] - t[0]) / step + 1e-9)) + 1
    return t[0] + step * np.arange(n)


def sample_trajectory(columns: Mapping[str, np.ndarray], times: np.ndarray) -> dict[str, np.ndarray]:
    """Poses and fin angles at ``times`` [s], linearly interpolated from logged columns.

    Angles are unwrapped before interpolation, so a heading crossing +-pi does not spin the vehicle.

    Args:
        columns: at least ``t, x, y, z, phi, theta, psi`` (NED [m], rad); ``delta_s`` and ``delta_r``
            [rad] if present (otherwise the fins are drawn at 0).
        times: sample times [s].

    Returns:
        ``position`` (n, 3) NED [m], ``euler`` (n, 3) [rad], ``delta_s`` and ``delta_r`` (n,) [rad].

    """
    missing = [c for c in POSE_COLUMNS if c not in columns]
    if missing:
        raise KeyError(f"trajectory lacks the columns {missing}")
    t = np.asarray(columns["t"], dtype=float)
    ok = np.isfinite(t) & np.isfinite(np.asarray(columns["z"], dtype=float))
    t = t[ok]

    def interp(name: str, angle: bool = False) -> np.ndarray:
        if name not in columns:
            return np.zeros(len(times))
        y = np.asarray(columns[name], dtype=float)[ok]
        if angle:
            y = np.unwrap(y)
        return np.interp(times, t, y)

    return {
        "position": np.stack([interp("x"), interp("y"), interp("z")], axis=1),
        "euler": np.stack([interp("phi", True), interp("theta", True), interp("psi", True)], axis=1),
        "delta_s": interp("delta_s"),
        "delta_r": interp("delta_r"),
    }


def render_trajectory(
    columns: Mapping[str, np.ndarray],
    times: np.ndarray,
    *,
    camera: str = "chase",
    size: tuple[int, int] = (320, 240),
    look: WaterLook = WaterLook(),
    model: mujoco.MjModel | None = None,
    annotate: bool = False,
    vehicle: Vehicle | str | None = None,
    note: str = "",
) -> Iterator[np.ndarray]:
    """Yields one RGB frame (height, width, 3) uint8 per time in ``times`` [s] of a logged run.

    Args:
        columns: the run's columns (see :func:`sample_trajectory`).
        times: frame times [s], e.g. from :func:`frame_times`.
        camera: camera name.
        size: (width, height) [px].
        look: water look.
        model: a compiled scene model to copy (None: the vehicle's scene.xml).
        vehicle: the vehicle drawn (its fin bodies; a :class:`~auv_env.core.vehicle.Vehicle`, a name or a
            folder); None: the default vehicle.
        annotate: draw the trail (the last :data:`TRAIL_SECONDS` s), a line at the reference depth
            and the status line (:func:`status_line`) on each frame.
        note: words appended to the status line (e.g. "unbounded water").

    """
    times = np.asarray(times, dtype=float)
    traj = sample_trajectory(columns, times)
    ref = _interp_column(columns, "z_ref", times) if annotate else None
    with VehicleRenderer(size[0], size[1], camera=camera, look=look, model=model, vehicle=vehicle) as r:
        for k in range(len(times)):
            if not annotate:
                yield r.render(traj["position"][k], traj["euler"][k], traj["delta_s"][k], traj["delta_r"][k])
                continue
            lo = int(np.searchsorted(times, times[k] - TRAIL_SECONDS))
            trail = traj["position"][lo : k + 1][:: max(1, (k + 1 - lo) // 150)]
            if len(trail) and not np.array_equal(trail[-1], traj["position"][k]):
                trail = np.vstack([trail, traj["position"][k]])
            frame = r.render(
                traj["position"][k],
                traj["euler"][k],
                traj["delta_s"][k],
                traj["delta_r"][k],
                trail=trail,
                depth_ref=None if ref is None else float(ref[k]),
            )
            yield overlay_text(
                frame,
                status_line(
                    times[k],
                    traj["position"][k][2],
                    None if ref is None else float(ref[k]),
                    traj["delta_s"][k],
                )
                + (f"   {note}" if note else ""),
            )


def _interp_column(columns: Mapping[str, np.ndarray], name: str, times: np.ndarray) -> np.ndarray | None:
    if name not in columns:
        return None
    t = np.asarray(columns["t"], dtype=float)
    y = np.asarray(columns[name], dtype=float)
    ok = np.isfinite(t) & np.isfinite(y)
    return np.interp(times, t[ok], y[ok]) if ok.any() else None


def status_line(t: float, depth: float, depth_ref: float | None, delta_s: float) -> str:
    """The line written on each video frame: time, depth, reference depth and stern-plane angle."""
    ref = f"   ref {depth_ref:6.2f} m" if depth_ref is not None else ""
    return (
        f"t {t:6.1f} s   depth {depth:6.2f} m{ref}   delta_s {delta_s:+.3f} rad "
        f"({math.degrees(delta_s):+5.1f} deg)"
    )


def overlay_text(frame: np.ndarray, text: str) -> np.ndarray:
    """``frame`` with ``text`` written on a dark band along its top edge (PIL's default font)."""
    from PIL import Image, ImageDraw, ImageFont

    img = Image.fromarray(frame)
    draw = ImageDraw.Draw(img)
    size = max(10, frame.shape[0] // 28)
    try:
        font = ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: a fixed bitmap font
        font = ImageFont.load_default()
    box = draw.textbbox((6, 4), text, font=font)
    draw.rectangle((0, 0, frame.shape[1], box[3] + 4), fill=(0, 0, 0))
    draw.text((6, 4), text, fill=(235, 235, 235), font=font)
    return np.asarray(img)


def default_speed(t: np.ndarray, length: float = DEFAULT_VIDEO_LENGTH) -> float:
    """Simulated seconds per video second so that a run lasts at most ``length`` seconds of video.

    1 (real time) for runs up to ``length`` s; a 100 s run with the default 30 s plays at 3.33x.
    """
    t = np.asarray(t, dtype=float)
    t = t[np.isfinite(t)]
    duration = float(t[-1] - t[0]) if t.size else 0.0
    return max(1.0, duration / length)


def check_video_path(path: str | pathlib.Path) -> pathlib.Path:
    """The path, if :func:`write_video` can produce its file type.

    Raises:
        ValueError: another extension (e.g. ``.avi``): the writer makes H.264 in MP4 only.
    """
    p = pathlib.Path(path)
    if p.suffix.lower() not in VIDEO_SUFFIXES:
        raise ValueError(
            f"{p}: cannot write a {p.suffix or 'extensionless'} file; the video writer makes "
            f"H.264 in {', '.join(VIDEO_SUFFIXES)} only (name the file e.g. {p.stem}.mp4)"
        )
    return p


def write_video(
    path: str | pathlib.Path,
    columns: Mapping[str, np.ndarray],
    *,
    camera: str = "chase",
    fps: float = 30.0,
    size: tuple[int, int] = (640, 480),
    speed: float | None = 1.0,
    look: WaterLook = WaterLook(),
    progress: Callable[[int, int], None] | None = None,
    annotate: bool = True,
    vehicle: Vehicle | str | None = None,
    water: Mapping[str, float | None] | None = None,
) -> int:
    """Renders a logged run to an mp4 (H.264, via imageio-ffmpeg's bundled encoder).

    Args:
        path: output file (``.mp4``; any other extension is refused, see :func:`check_video_path`).
        columns: the run's columns (see :func:`sample_trajectory`).
        camera: camera name.
        fps: video frames per second.
        size: (width, height) [px]; even numbers suit H.264 best.
        speed: simulated seconds per second of video; None: :func:`default_speed`.
        look: water look.
        progress: called as ``progress(done, total)`` after each frame.
        annotate: the trail, the reference depth and the status line on each frame.
        vehicle: the vehicle drawn (None: the default vehicle).
        water: the run's ``surface`` and ``floor`` depths [m] (:func:`water_levels`; None where it
            has none: that plane is not drawn, and with neither the status line says "unbounded
            water"); None: the scene's planes.

    Returns:
        The number of frames written.

    Raises:
        ValueError: an extension the writer cannot produce.

    """
    import imageio.v2 as imageio

    path = check_video_path(path)
    t = np.asarray(columns["t"], dtype=float)
    times = frame_times(t, fps, default_speed(t) if speed is None else speed)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part.mp4")
    n = 0
    # macro_block_size=1: any frame size; yuv420p plays everywhere
    with imageio.get_writer(
        tmp,
        fps=fps,
        codec="libx264",
        quality=8,
        macro_block_size=1,
        ffmpeg_log_level="error",
        pixelformat="yuv420p",
    ) as w:
        frames_ = render_trajectory(
            columns,
            times,
            camera=camera,
            size=size,
            look=look,
            annotate=annotate,
            vehicle=vehicle,
            model=None if water is None else water_model(water, vehicle),
            note=UNBOUNDED_WATER if water is not None and water_text(water) == UNBOUNDED_WATER else "",
        )
        for frame in frames_:
            w.append_data(frame)
            n += 1
            if progress is not None:
                progress(n, len(times))
    tmp.replace(path)
    return n
