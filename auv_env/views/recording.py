"""Rerun recordings of runs: a ``.rrd`` file per run, written without a viewer.

Everything is logged in bulk with ``send_columns`` on the ``sim_time`` timeline (a duration, from
the run's ``t`` column), in the paper's frames: the world is NED (``rr.ViewCoordinates.FRD`` at
``/world``: x north, y east, z down, so the viewer shows "up" as -z) and the vehicle's body frame is
SNAME (x forward, y starboard, z down), the same axes as the MJCF body frame. The entities are listed
in ``docs/rerun.md``; :data:`ENTITY_DOCS` holds the same list for code.

A default blueprint (3D view, camera view and grouped time-series panels) is stored in the file, so
the viewer shows it with no clicks. Runs of one sweep share one application id and get one
recording id each, so the viewer opens them side by side.
"""

from __future__ import annotations

import io
import math
import os
import pathlib
from collections.abc import Iterable, Mapping, Sequence

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from auv_env.core import columns as columns_lib
from auv_env.core import frames
from auv_env.core.vehicle import Vehicle, load_vehicle, vehicle_of
from auv_env.sim import model as model_lib
from auv_env.sim import physics as physics_lib
from auv_env.views import render
from auv_env.views.render import parse_size

#: the timeline every entity is logged on (a duration, seconds of simulated time)
TIMELINE = "sim_time"
#: default application id; a sweep passes its scenario name so its runs open side by side
DEFAULT_APPLICATION_ID = "auv-testbed"

#: time-series groups: entity folder -> (column, series label) pairs, in plotting order (from the
#: column table, :func:`auv_env.core.columns.plot_groups`)
PLOT_GROUPS: dict[str, tuple[tuple[str, str], ...]] = columns_lib.plot_groups()
#: the controller signal whose last name part is this is logged as the D_out estimate
D_OUT_ESTIMATE = "D_out_hat"

#: documented entities (path -> what it holds); ``<...>`` parts depend on the run
ENTITY_DOCS: dict[str, str] = {
    "/world": "ViewCoordinates FRD (NED: x north, y east, z down), static",
    "/world/auv": "Transform3D per logged step: NED position of the body origin, body-to-NED rotation",
    "/world/auv/hull": "Mesh3D of the hull (MJCF mesh geom), body frame, static",
    "/world/auv/propeller": "Transform3D + Cylinders3D (MJCF geoms), static",
    "/world/auv/fins/<fin body>": "Transform3D per step (turned by the applied deflection) + Boxes3D",
    "/world/scene/surface": "Boxes3D, static: the water surface plane, only where the run has a surface",
    "/world/scene/floor": "Boxes3D, static: the sea floor, only where environment.floor_depth is finite",
    "/world/trail": "LineStrips3D, one segment per step: the path so far (3D view shows -inf..cursor)",
    "/world/reference": "LineStrips3D, one segment per step at the desired depth z_ref under the path",
    "/plots/depth/z, z_ref": "Scalars [m]",
    "/plots/depth/down/z, z_ref, surface, floor": "Scalars [m]: -z, -z_ref and the levels (deeper is lower)",
    "/plots/attitude/phi, theta, psi, psi_ref": "Scalars [rad]; psi and psi_ref unwrapped",
    "/plots/velocity/u, v, w, u_ref, z_dot": "Scalars [m/s]",
    "/plots/rates/p, q, r": "Scalars [rad/s]",
    "/plots/fins/delta_s, delta_s_cmd, delta_r, delta_r_cmd": "Scalars [rad]",
    "/plots/fins/limit_upper, limit_lower": "Scalars [rad], the fin limit (finite limits only)",
    "/plots/thrust/thrust, thrust_cmd": "Scalars [N]",
    "/plots/disturbance/d_out, d_out_hat": "Scalars [N m]: applied D_out and the controller's estimate",
    "/plots/current/current_n, current_e, current_d": "Scalars [m/s], water current in NED",
    "/plots/acceleration/u_dot, v_dot, w_dot, p_dot, q_dot, r_dot": "Scalars [m/s^2, rad/s^2]",
    "/plots/controller/<signal>": "Scalars, one per ctrl.<signal> column (dots become path parts)",
    "/plots/hydro/<part>": "Scalars, six series X, Y, Z [N], K, M, N [N m], body frame",
    "/plots/<prefix>/<name>": "Scalars, any other column <prefix>.<name> (e.g. diag.w); undotted: other",
    "/camera/<name>": "EncodedImage (JPEG) from headless rendering at the camera rate",
}

# ------------------------------------------------------------------------------------------------
# Vehicle geometry from the compiled MJCF


def _water(settings: Mapping[str, object]) -> dict[str, object]:
    """``surface`` (bool) and ``floor_depth`` [m] (inf: none) of the water a scenario simulates.

    See :func:`auv_env.views.render.water_levels`: a surface only where the plant models the sea and
    ``environment.surface`` is true, a floor only where ``environment.floor_depth`` is finite.
    """
    levels = render.water_levels(settings)
    floor = levels["floor"]
    return {"surface": levels["surface"] is not None, "floor_depth": math.inf if floor is None else floor}


def _rgba8(rgba: np.ndarray) -> list[int]:
    return [int(round(255 * float(c))) for c in rgba]


def _geom_rgba(m: mujoco.MjModel, g: int) -> np.ndarray:
    mat = m.geom_matid[g]
    return m.mat_rgba[mat] if mat >= 0 else m.geom_rgba[g]


def _quat_xyzw(q_wxyz: np.ndarray) -> np.ndarray:
    q = np.asarray(q_wxyz, dtype=float)
    return np.concatenate([q[..., 1:4], q[..., 0:1]], axis=-1)


def _mesh_arrays(m: mujoco.MjModel, g: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices (in the geom's body frame), triangle indices and vertex normals of a mesh geom."""
    mesh = m.geom_dataid[g]
    va, vn = m.mesh_vertadr[mesh], m.mesh_vertnum[mesh]
    fa, fn = m.mesh_faceadr[mesh], m.mesh_facenum[mesh]
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, m.geom_quat[g])
    verts = m.mesh_vert[va : va + vn] @ R.reshape(3, 3).T + m.geom_pos[g]
    faces = m.mesh_face[fa : fa + fn].astype(np.uint32)
    tri = verts[faces]
    # Rerun's front faces wind counter-clockwise seen from outside: flip a mesh of negative volume
    if np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() < 0:
        faces = faces[:, [0, 2, 1]]
        tri = verts[faces]
    fnorm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals = np.zeros_like(verts)
    for k in range(3):
        np.add.at(normals, faces[:, k], fnorm)
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    return verts, faces, normals


def _log_geoms(rec: rr.RecordingStream, path: str, m: mujoco.MjModel, body: int) -> None:
    """Logs a body's visual geoms (MJCF group 2) as static primitives at ``path`` (body frame)."""
    boxes, cyls = [], []
    for g in np.flatnonzero((m.geom_bodyid == body) & (m.geom_group == 2)):
        kind, rgba = m.geom_type[g], _rgba8(_geom_rgba(m, g))
        if kind == mujoco.mjtGeom.mjGEOM_MESH:
            verts, faces, normals = _mesh_arrays(m, g)
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}"
            rec.log(
                f"{path}/{name}",
                rr.Mesh3D(
                    vertex_positions=verts, triangle_indices=faces, vertex_normals=normals, albedo_factor=rgba
                ),
                static=True,
            )
        elif kind == mujoco.mjtGeom.mjGEOM_BOX:
            boxes.append((m.geom_pos[g], m.geom_size[g], _quat_xyzw(m.geom_quat[g]), rgba))
        elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
            cyls.append((m.geom_pos[g], m.geom_size[g], _quat_xyzw(m.geom_quat[g]), rgba))
    if boxes:
        c, s, q, col = zip(*boxes)
        rec.log(
            path,
            rr.Boxes3D(centers=c, half_sizes=s, quaternions=q, colors=col, fill_mode="solid"),
            static=True,
        )
    if cyls:
        c, s, q, col = zip(*cyls)
        rec.log(
            path,
            rr.Cylinders3D(
                centers=c,
                radii=[x[0] for x in s],
                lengths=[2 * x[1] for x in s],
                quaternions=q,
                colors=col,
                fill_mode="solid",
            ),
            static=True,
        )


def _log_vehicle(
    rec: rr.RecordingStream,
    m: mujoco.MjModel,
    time: rr.TimeColumn,
    columns: Mapping[str, np.ndarray],
    n: int,
    static: bool = True,
    vehicle_desc: Vehicle | None = None,
) -> None:
    desc = vehicle_desc if vehicle_desc is not None else load_vehicle()
    vehicle = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, desc.body)
    pos = np.stack([columns["x"], columns["y"], columns["z"]], axis=1)
    q_ned = frames.quat_from_euler(columns["phi"], columns["theta"], columns["psi"])  # (4, n) w x y z
    rec.send_columns(
        "/world/auv",
        indexes=[time],
        columns=rr.Transform3D.columns(translation=pos, quaternion=_quat_xyzw(q_ned.T)),
    )
    if static:
        _log_geoms(rec, "/world/auv", m, vehicle)
    fins = {body: (act, axis) for body, act, axis, _ in physics_lib.fin_rows(m, desc)}
    angles = [np.asarray(columns.get(c, np.zeros(n)), dtype=float) for c in ("delta_s", "delta_r")]
    for child in np.flatnonzero(m.body_parentid == vehicle):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, child)
        if child in fins:
            act, axis = fins[child]
            path = f"/world/auv/fins/{name}"
            q = physics_lib.fin_turn(m.body_quat[child], axis, np.nan_to_num(angles[act]))  # rest, then turn
            rec.send_columns(
                path,
                indexes=[time],
                columns=rr.Transform3D.columns(
                    translation=np.repeat(m.body_pos[child][None], n, axis=0), quaternion=_quat_xyzw(q.T)
                ),
            )
        elif static:
            path = f"/world/auv/{name}"
            rec.log(
                path,
                rr.Transform3D(translation=m.body_pos[child], quaternion=_quat_xyzw(m.body_quat[child])),
                static=True,
            )
        else:
            continue
        if static:
            _log_geoms(rec, path, m, child)


def _segments(points: np.ndarray, before: np.ndarray | None = None) -> np.ndarray:
    """(n, 3) points -> (n, 2, 3) segments from the previous point (``before`` for the first) to each."""
    prev = np.concatenate([points[:1] if before is None else before[None], points[:-1]], axis=0)
    return np.stack([prev, points], axis=1)


# ------------------------------------------------------------------------------------------------
# Time series


def _scalar_series(
    rec: rr.RecordingStream,
    path: str,
    time: rr.TimeColumn,
    values: np.ndarray,
    label: str | Sequence[str],
    color: Sequence[int] | None = None,
    style: bool = True,
) -> None:
    values = np.asarray(values, dtype=np.float64)
    labels = [label] if isinstance(label, str) else list(label)
    if style:
        lines = {"names": labels}
        if color is not None:
            lines["colors"] = [color]
        rec.log(path, rr.SeriesLines(**lines), static=True)
    cols = rr.Scalars.columns(scalars=values.reshape(len(values), -1).ravel())
    if values.ndim == 2:
        cols = cols.partition([values.shape[1]] * len(values))
    rec.send_columns(path, indexes=[time], columns=cols)


def _entity_part(name: str) -> str:
    return "/".join(p for p in name.split(".") if p)


def _log_depth_down(
    rec: rr.RecordingStream,
    time: rr.TimeColumn,
    columns: Mapping[str, np.ndarray],
    floor_depth: float | None,
    style: bool,
    surface: bool = True,
) -> None:
    """``/plots/depth/down/*``: -z and -z_ref, the surface and the floor, for a panel where deeper is lower.

    A Rerun time-series axis always grows upwards, so depth is drawn as its negative there (the
    values under ``/plots/depth/z`` and ``z_ref`` stay the parquet columns).
    """
    for col, label, colour in (
        ("z", "-z [m]", [90, 170, 255]),
        ("z_ref", "-z_ref [m]", [240, 240, 240]),
    ):
        if col in columns:
            down = -np.asarray(columns[col], dtype=float)
            _scalar_series(rec, f"/plots/depth/down/{col}", time, down, label, colour, style=style)
    t = np.asarray(columns["t"], dtype=float)
    if not t.size:
        return
    ends = rr.TimeColumn(TIMELINE, duration=[t[0], t[-1]])
    levels = [("surface", 0.0, [70, 160, 210])] if surface else []
    if floor_depth is not None and math.isfinite(floor_depth):
        levels.append(("floor", floor_depth, [150, 130, 95]))
    for name, depth, colour in levels:
        path = f"/plots/depth/down/{name}"
        if style:
            rec.log(path, rr.SeriesLines(names=[f"{name} ({depth:g} m)"], colors=[colour]), static=True)
        rec.send_columns(path, indexes=[ends], columns=rr.Scalars.columns(scalars=[-depth] * 2))


def _log_plots(
    rec: rr.RecordingStream,
    time: rr.TimeColumn,
    columns: Mapping[str, np.ndarray],
    fin_limit: float | None,
    style: bool = True,
    floor_depth: float | None = None,
    surface: bool = True,
) -> dict[str, list[str]]:
    """Logs the time series; returns the entity folders per panel group (for the blueprint)."""
    groups: dict[str, list[str]] = {}
    for group, entries in PLOT_GROUPS.items():
        for col, label in entries:
            if col in columns:
                _scalar_series(rec, f"/plots/{group}/{col}", time, columns[col], label, style=style)
                if f"/plots/{group}" not in groups.setdefault("motion", []):
                    groups["motion"].append(f"/plots/{group}")
    _log_depth_down(rec, time, columns, floor_depth, style, surface)
    t = np.asarray(columns["t"], dtype=float)
    if fin_limit is not None and math.isfinite(fin_limit) and t.size:
        ends = rr.TimeColumn(TIMELINE, duration=[t[0], t[-1]])
        for name, sign in (("limit_upper", 1.0), ("limit_lower", -1.0)):
            path = f"/plots/fins/{name}"
            if style:
                rec.log(path, rr.SeriesLines(names=[f"{name} [rad]"], colors=[[200, 60, 60]]), static=True)
            rec.send_columns(path, indexes=[ends], columns=rr.Scalars.columns(scalars=[sign * fin_limit] * 2))
    ctrl = sorted(c for c in columns if c.startswith("ctrl."))
    for c in ctrl:
        sub = _entity_part(c[len("ctrl.") :])
        _scalar_series(rec, f"/plots/controller/{sub}", time, columns[c], c[len("ctrl.") :], style=style)
        folder = "/plots/controller/" + sub.rsplit("/", 1)[0] if "/" in sub else "/plots/controller"
        if folder not in groups.setdefault("controller", []):
            groups["controller"].append(folder)
    for c in ctrl:
        if c.rsplit(".", 1)[-1] == D_OUT_ESTIMATE:
            _scalar_series(
                rec,
                "/plots/disturbance/d_out_hat",
                time,
                columns[c],
                f"{c[5:]} [{columns_lib.unit('d_out')}]",
                style=style,
            )
            break
    parts = []
    for c in columns:
        if c.startswith("hydro.") and c.count(".") == 2:
            part = c.split(".")[1]
            if part not in parts:
                parts.append(part)
    for part in parts:
        keys = [c.name for c in columns_lib.hydro_columns([part])]
        if all(k in columns for k in keys):
            vals = np.stack([np.asarray(columns[k], dtype=float) for k in keys], axis=1)
            _scalar_series(
                rec,
                f"/plots/hydro/{part}",
                time,
                vals,
                [f"{ax} [{u}]" for ax, u in columns_lib.AXIS_UNITS.items()],
                style=style,
            )
            groups.setdefault("hydro", []).append(f"/plots/hydro/{part}")
    # any other column (e.g. diag.* diagnostics): /plots/<prefix>/<name>, one panel per prefix
    known = {"t"} | {col for entries in PLOT_GROUPS.values() for col, _ in entries}
    for c in columns:
        if c in known or c.startswith(("ctrl.", "hydro.")):
            continue
        head, _, tail = c.partition(".") if "." in c else ("other", "", c)
        if head in PLOT_GROUPS or head in ("controller", "hydro"):
            head = f"{head}_"
        _scalar_series(rec, f"/plots/{head}/{_entity_part(tail)}", time, columns[c], c, style=style)
        if f"/plots/{head}" not in groups.setdefault("more", []):
            groups["more"].append(f"/plots/{head}")
    return groups


# ------------------------------------------------------------------------------------------------
# Camera frames


def _jpeg(frame: np.ndarray, quality: int) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(frame).save(buf, format="JPEG", quality=quality)
    return buf.getvalue()


def _log_camera(
    rec: rr.RecordingStream, name: str, times: np.ndarray, images: Iterable[np.ndarray], quality: int
) -> None:
    blobs = [_jpeg(f, quality) for f in images]
    if not blobs:
        return
    rec.send_columns(
        f"/camera/{name}",
        indexes=[rr.TimeColumn(TIMELINE, duration=times[: len(blobs)])],
        columns=rr.EncodedImage.columns(blob=blobs, media_type=["image/jpeg"] * len(blobs)),
    )


# ------------------------------------------------------------------------------------------------
# Blueprint: panel ranges and the 3D view's framing

#: a panel whose full data range is this many times its 0.5-99.5 % quantile range gets an explicit range
MISLEADING_RATIO = 3.0


def _band(values: Sequence[np.ndarray], q: float = 0.005) -> tuple[float, float] | None:
    v = np.concatenate([np.asarray(x, dtype=float).ravel() for x in values]) if values else np.empty(0)
    v = v[np.isfinite(v)]
    if not v.size:
        return None
    return float(np.quantile(v, q)), float(np.quantile(v, 1.0 - q))


def _padded(lo: float, hi: float, margin: float = 0.12) -> tuple[float, float]:
    span = hi - lo if hi > lo else max(abs(hi), 1.0) * 0.1
    return lo - margin * span, hi + margin * span


def panel_ranges(
    columns: Mapping[str, np.ndarray],
    *,
    fin_limit: float | None = None,
    thrust_limits: tuple[float, float] | None = None,
    floor_depth: float | None = None,
    surface: bool = True,
) -> dict[str, tuple[float, float]]:
    """Explicit y-ranges of the time-series panels, where the data's own range would mislead.

    * ``/plots/fins``: 1.3x the fin limit (when finite), so the applied deflection and the limit
      lines stay readable whatever the controller commands;
    * ``/plots/thrust``: the thrust limits;
    * ``/plots/disturbance``: the applied D_out (when nonzero), not its estimate;
    * ``/plots/depth``: from the surface (0, where there is one) to the data, at most to the sea
      floor, in -z (the panel draws -z so that deeper is lower);
    * any other panel (controller, hydrodynamics, ...) whose full range is more than
      :data:`MISLEADING_RATIO` times its 0.5-99.5 % quantile range: that quantile range.

    Args:
        columns: the run's columns.
        fin_limit: fin limit [rad] (None or inf: none).
        thrust_limits: (min, max) thrust [N].
        floor_depth: the sea floor's depth [m], or None.
        surface: the scenario has a water surface (at depth 0).

    Returns:
        Panel entity folder -> (first, second) value of the y-axis range (bottom to top).
    """
    out: dict[str, tuple[float, float]] = {}
    if fin_limit is not None and math.isfinite(fin_limit):
        out["/plots/fins"] = (-1.3 * fin_limit, 1.3 * fin_limit)
    if thrust_limits is not None and all(math.isfinite(x) for x in thrust_limits):
        out["/plots/thrust"] = _padded(*thrust_limits)
    d = np.asarray(columns.get("d_out", []), dtype=float)
    if d.size and np.any(d != 0):
        out["/plots/disturbance"] = _padded(float(np.nanmin(d)), float(np.nanmax(d)))
    depth = [np.asarray(columns[c], dtype=float) for c in ("z", "z_ref") if c in columns]
    band = _band(depth, q=0.0)
    if band is not None:
        lo, hi = (min(band[0], 0.0), max(band[1], 0.0)) if surface else band
        if floor_depth is not None and math.isfinite(floor_depth):
            lo, hi = max(lo, -0.1 * floor_depth), min(hi, floor_depth)
        lo, hi = _padded(lo, hi, 0.05)
        out["/plots/depth"] = (-hi, -lo)  # the panel draws -z (deeper is lower)
    folders: dict[str, list[np.ndarray]] = {}
    for c, v in columns.items():
        if c.startswith("ctrl."):
            sub = _entity_part(c[len("ctrl.") :])
            folders.setdefault(
                "/plots/controller/" + sub.rsplit("/", 1)[0] if "/" in sub else "/plots/controller", []
            ).append(v)
        elif c.startswith("hydro.") and c.count(".") == 2:
            folders.setdefault(f"/plots/hydro/{c.split('.')[1]}", []).append(v)
    for group, entries in PLOT_GROUPS.items():
        folders.setdefault(f"/plots/{group}", []).extend(columns[col] for col, _ in entries if col in columns)
    folders["/plots/disturbance"].extend(
        v for c, v in columns.items() if c.startswith("ctrl.") and c.rsplit(".", 1)[-1] == D_OUT_ESTIMATE
    )
    for folder, values in folders.items():
        if folder in out or not values:
            continue
        full, core = _band(values, q=0.0), _band(values)
        if full is None or core is None:
            continue
        core_span = max(core[1] - core[0], 1e-12)
        if (full[1] - full[0]) > MISLEADING_RATIO * core_span:
            out[folder] = _padded(*core)
    return out


#: the 3D view's eye relative to the vehicle (NED [m]): 3 m aft, 2.5 m to starboard, 0.8 m above, so
#: the 1.6 m hull spans about a fifth of the view's width and the last seconds of its trail show
EYE_OFFSET = (-3.0, 2.5, -0.8)


def framing(
    columns: Mapping[str, np.ndarray], floor_depth: float | None = None, surface: bool = True
) -> dict[str, list[float]]:
    """Where the 3D view's eye starts (NED [m]); the view then follows the vehicle at that offset.

    The eye sits :data:`EYE_OFFSET` from the vehicle's last position (aft, to starboard and a little
    above: the recording opens at the end of the run), close enough for the hull to fill a fifth of
    the view's width with its trail behind it; under water where the run has a surface, above the floor.

    Returns:
        ``look_target`` (the vehicle's last position) and ``position``.
    """
    pts = np.stack([np.asarray(columns[c], dtype=float) for c in ("x", "y", "z")], axis=1)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    target = pts[-1].copy() if len(pts) else np.zeros(3)
    bottom = floor_depth if floor_depth is not None and math.isfinite(floor_depth) else math.inf
    top = 0.0 if surface else -math.inf
    target[2] = min(max(target[2], top), bottom)
    eye = target + np.asarray(EYE_OFFSET)
    eye[2] = min(max(eye[2], top + 0.3), bottom - 0.3)
    return {"look_target": target.tolist(), "position": eye.tolist()}


def blueprint(
    groups: Mapping[str, Sequence[str]],
    cameras: Sequence[str] = (),
    ranges: Mapping[str, tuple[float, float]] | None = None,
    eye: Mapping[str, Sequence[float]] | None = None,
    water: str = "surface, sea floor",
    t_range: tuple[float, float] | None = None,
) -> rrb.Blueprint:
    """The default layout: 3D view and camera on the left, tabs of time-series grids on the right.

    Every time-series panel shows the whole run (not up to the time cursor) with its legend small in
    its top-right corner, and the time panel follows the data, so a file opens at the end of the run
    with every panel full; the 3D view shows the trail from the start up to the cursor.

    Args:
        groups: panel group ("motion", "controller", "hydro", "more") -> entity folders, one time-series
            view per folder.
        cameras: camera names logged under ``/camera``.
        ranges: panel folder -> explicit y-range (see :func:`panel_ranges`); other panels fit their data.
        eye: the 3D view's starting ``position`` and ``look_target`` (see :func:`framing`); the view
            follows the vehicle either way.
        water: the water the run has, in words (:func:`auv_env.views.render.water_text`), named in
            the 3D view's and the depth panel's titles (``unbounded water`` where it has neither).
        t_range: (first, last) sample time [s]: every time-series panel's x-axis spans exactly it.

    """
    if eye is not None:
        controls = rrb.EyeControls3D(
            position=eye["position"],
            look_target=eye["look_target"],
            eye_up=[0.0, 0.0, -1.0],
            tracking_entity="/world/auv",
        )
    else:
        controls = rrb.EyeControls3D(tracking_entity="/world/auv", eye_up=[0.0, 0.0, -1.0])
    view3d = rrb.Spatial3DView(
        origin="/world",
        name=f"3D, NED: {water}",
        time_ranges=rrb.VisibleTimeRange(
            TIMELINE, start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.cursor_relative()
        ),
        eye_controls=controls,
        # the viewer's grid lies at z = 0, the surface: drawn only as the run's own surface box
        line_grid=rrb.LineGrid3D(visible=False),
    )
    left = [view3d] + [rrb.Spatial2DView(origin=f"/camera/{c}", name=f"camera {c}") for c in cameras]
    ranges = ranges or {}
    whole_run = rrb.VisibleTimeRange(
        TIMELINE, start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite()
    )
    legend = rrb.PlotLegend(corner="RightTop")
    x_axis = None
    if t_range is not None and t_range[1] > t_range[0]:
        x_axis = rrb.TimeAxis(
            view_range=rr.encodings.TimeRange(
                start=rrb.TimeRangeBoundary.absolute(seconds=float(t_range[0])),
                end=rrb.TimeRangeBoundary.absolute(seconds=float(t_range[1])),
            )
        )
    depth_title = "depth, -z [m]"
    tabs = []
    for key, title in (
        ("motion", "motion"),
        ("controller", "controller"),
        ("hydro", "hydrodynamics"),
        ("more", "more"),
    ):
        folders = groups.get(key, [])
        if folders:
            views = []
            for f in folders:
                axis = rrb.ScalarAxis(range=ranges[f]) if f in ranges else None
                if f == "/plots/depth":  # deeper is lower: the -z series (see _log_depth_down)
                    views.append(
                        rrb.TimeSeriesView(
                            origin=f,
                            contents=f"{f}/down/**",
                            axis_y=axis,
                            name=depth_title,
                            plot_legend=legend,
                            time_ranges=whole_run,
                            axis_x=x_axis,
                        )
                    )
                else:
                    views.append(
                        rrb.TimeSeriesView(
                            origin=f,
                            name=f.removeprefix("/plots/"),
                            axis_y=axis,
                            plot_legend=legend,
                            time_ranges=whole_run,
                            axis_x=x_axis,
                        )
                    )
            tabs.append(rrb.Grid(*views, name=title))
    right = rrb.Tabs(*tabs, active_tab=0) if tabs else rrb.TextDocumentView(origin="/", name="no plots")
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(*left, row_shares=[2] + [1] * len(cameras)), right, column_shares=[2, 3]),
        rrb.TimePanel(timeline=TIMELINE, play_state="following"),
        collapse_panels=True,
    )


# ------------------------------------------------------------------------------------------------
# The scene around the vehicle: water surface and sea floor (from scene.xml)


def _log_scene(
    rec: rr.RecordingStream, m: mujoco.MjModel, floor_depth: float | None, surface: bool = True
) -> None:
    """The water surface and sea floor planes as static boxes in NED (``/world/scene``).

    Each only where the run has it: no surface with ``surface`` false, no floor with an infinite
    ``floor_depth`` (None: the scene's seabed plane).
    """
    for name, entity, rgba, thick in (
        (render.SURFACE_GEOM, "surface", [70, 160, 210, 70], 0.02),
        (render.FLOOR_GEOM, "floor", [150, 130, 95, 255], 0.3),
    ):
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)
        if g < 0 or (entity == "surface" and not surface):
            continue
        if entity == "floor" and floor_depth is not None and not math.isfinite(floor_depth):
            continue
        centre = frames.mj_to_ned_vec(m.geom_pos[g]).astype(float)
        if entity == "floor" and floor_depth is not None:
            centre[2] = floor_depth
        half = [float(m.geom_size[g][0]), float(m.geom_size[g][1]), thick]
        if entity == "floor":
            centre[2] += thick  # the top face at the floor depth
        rec.log(
            f"/world/scene/{entity}",
            rr.Boxes3D(centers=[centre], half_sizes=[half], colors=[rgba], fill_mode="solid"),
            static=True,
        )


def _unwrapped(columns: Mapping[str, np.ndarray], before: Mapping[str, float] | None = None) -> dict:
    """The columns with psi and psi_ref unwrapped (continuing from ``before``'s raw and unwrapped values)."""
    out = dict(columns)
    for c in ("psi", "psi_ref"):
        if c not in columns:
            continue
        v = np.asarray(columns[c], dtype=float)
        if before is not None and f"{c}:raw" in before:
            w = np.unwrap(np.concatenate([[before[f"{c}:raw"]], v]))[1:]
            w += before[f"{c}:unwrapped"] - before[f"{c}:raw"]
        else:
            w = np.unwrap(v) if np.all(np.isfinite(v)) else v
        out[c] = w
    return out


def _log_block(
    rec: rr.RecordingStream,
    m: mujoco.MjModel,
    columns: Mapping[str, np.ndarray],
    fin_limit: float | None,
    first: bool,
    before: np.ndarray | None = None,
    floor_depth: float | None = None,
    vehicle: Vehicle | None = None,
    surface: bool = True,
) -> dict[str, list[str]]:
    """Logs rows of a run (all of it, or the next block of a live run); returns the panel groups."""
    t = np.asarray(columns["t"], dtype=float)
    n = len(t)
    time = rr.TimeColumn(TIMELINE, duration=t)
    _log_vehicle(rec, m, time, columns, n, static=first, vehicle_desc=vehicle)
    pos = np.stack([columns["x"], columns["y"], columns["z"]], axis=1).astype(float)
    if first:
        rec.log(
            "/world/trail", rr.LineStrips3D.from_fields(colors=[[255, 200, 40]], radii=[-2.5]), static=True
        )
    trail = _segments(pos, None if before is None else before[0])
    rec.send_columns("/world/trail", indexes=[time], columns=rr.LineStrips3D.columns(strips=trail))
    if "z_ref" in columns:
        ref = pos.copy()
        ref[:, 2] = np.asarray(columns["z_ref"], dtype=float)
        if first:
            rec.log(
                "/world/reference",
                rr.LineStrips3D.from_fields(colors=[[80, 220, 120]], radii=[-2.0]),
                static=True,
            )
        rec.send_columns(
            "/world/reference",
            indexes=[time],
            columns=rr.LineStrips3D.columns(strips=_segments(ref, None if before is None else before[1])),
        )
    return _log_plots(rec, time, columns, fin_limit, style=first, floor_depth=floor_depth, surface=surface)


def _thrust_limits(vehicle: Vehicle | None = None) -> tuple[float, float]:
    """The thrust panel's limits [N]: the run's vehicle's (None: the default vehicle's)."""
    lo, hi = (vehicle if vehicle is not None else load_vehicle()).thrust_limits
    return float(lo), float(hi)


def _scenario_vehicle(settings: Mapping) -> Vehicle:
    """The vehicle a scenario run flew, with its overrides (its thrust limits, its fin bodies)."""
    return vehicle_of(settings)


# ------------------------------------------------------------------------------------------------


def write_recording(
    path: str | pathlib.Path,
    columns: Mapping[str, np.ndarray],
    *,
    run_name: str,
    application_id: str = DEFAULT_APPLICATION_ID,
    recording_id: str | None = None,
    fin_limit: float | None = None,
    model: mujoco.MjModel | None = None,
    camera_rate_hz: float = 0.0,
    cameras: Sequence[str] = ("chase",),
    camera_size: tuple[int, int] = (320, 240),
    camera_frames: Mapping[str, tuple[np.ndarray, Iterable[np.ndarray]]] | None = None,
    jpeg_quality: int = 80,
    floor_depth: float | None = None,
    vehicle: Vehicle | None = None,
    surface: bool = True,
) -> pathlib.Path:
    """Writes a run's columns to a Rerun recording file, without a viewer.

    Args:
        path: the ``.rrd`` file to write (parent folders are made; written to a temporary name and
            renamed, so no half-written file is left behind).
        columns: the run's time series (see ``auv_env.loop.runner.RunResult.columns``): at least ``t`` [s],
            ``x, y, z`` (NED [m]) and ``phi, theta, psi`` [rad]; every other known column is plotted.
        run_name: the recording's name in the viewer (e.g. the run id).
        application_id: groups recordings in the viewer; all runs of one sweep use the same one.
        recording_id: unique id of this recording; None uses ``run_name``.
        fin_limit: fin deflection limit [rad], drawn on the fin plot when finite.
        model: compiled scene model whose geoms draw the vehicle (and that renders the camera
            frames); None compiles scene.xml. Not a plant's model: a plant turns its fin bodies,
            and the fins' rest orientation is read from the model.
        camera_rate_hz: rate of rendered camera frames [Hz]; 0 renders none.
        cameras: camera names (scene.xml) to render at ``camera_rate_hz``.
        camera_size: (width, height) of rendered frames [px].
        camera_frames: ready frames by camera name, as (times [s], RGB frames); they replace rendering.
        jpeg_quality: JPEG quality of camera frames (1..95).
        floor_depth: the sea floor's depth [m] (None: the scene's seabed plane; inf: none).
        vehicle: the vehicle the run flew (its scene, fin bodies and thrust limits), with its
            overrides; None: the default vehicle.
        surface: the run has a water surface (false: none is drawn; with no floor either, the
            views say "unbounded water").

    Returns:
        The path written.

    """
    missing = [c for c in ("t", "x", "y", "z", "phi", "theta", "psi") if c not in columns]
    if missing:
        raise KeyError(f"cannot record a run without the columns {missing}")
    if camera_rate_hz < 0 or not math.isfinite(camera_rate_hz):
        raise ValueError(f"camera_rate_hz must be a finite rate >= 0 [Hz], got {camera_rate_hz!r}")
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # the temporary name of auv_env.runs.outputs, so a killed writer's leftover is cleaned up like theirs
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    n = len(columns["t"])
    m = model if model is not None else model_lib.build_model(scene=True, vehicle=vehicle)

    frames_by_cam: dict[str, tuple[np.ndarray, Iterable[np.ndarray]]] = dict(camera_frames or {})
    if camera_rate_hz > 0 and n:
        for cam in cameras:
            if cam not in frames_by_cam:
                frames_by_cam[cam] = _render_frames(columns, cam, camera_rate_hz, camera_size, m, vehicle)

    rec = rr.RecordingStream(
        application_id=application_id, recording_id=recording_id or run_name, send_properties=True
    )
    with rec:
        rec.save(tmp)
        groups = _log_run(
            rec,
            m,
            columns,
            run_name=run_name,
            fin_limit=fin_limit,
            floor_depth=floor_depth,
            vehicle=vehicle,
            surface=surface,
        )
        for cam, (times, images) in frames_by_cam.items():
            _log_camera(rec, cam, np.asarray(times, dtype=float), images, jpeg_quality)
        rec.send_blueprint(
            run_blueprint(
                columns,
                groups,
                list(frames_by_cam),
                fin_limit=fin_limit,
                floor_depth=floor_depth,
                vehicle=vehicle,
                surface=surface,
            )
        )
    rec.flush()
    tmp.replace(path)
    return path


def _log_run(
    rec: rr.RecordingStream,
    m: mujoco.MjModel,
    columns: Mapping[str, np.ndarray],
    *,
    run_name: str,
    fin_limit: float | None,
    floor_depth: float | None,
    vehicle: Vehicle | None = None,
    surface: bool = True,
) -> dict[str, list[str]]:
    """Logs a whole run (static scene and vehicle, every row); returns the panel groups."""
    rec.send_recording_name(run_name)
    rec.log("/world", rr.ViewCoordinates.FRD, static=True)
    _log_scene(rec, m, floor_depth, surface)
    if floor_depth is None:
        floor_depth = render.scene_levels(m)["floor"]
    return _log_block(
        rec,
        m,
        _unwrapped(columns),
        fin_limit,
        first=True,
        floor_depth=floor_depth,
        vehicle=vehicle,
        surface=surface,
    )


def run_blueprint(
    columns: Mapping[str, np.ndarray],
    groups: Mapping[str, Sequence[str]],
    cameras: Sequence[str] = (),
    *,
    fin_limit: float | None = None,
    floor_depth: float | None = None,
    vehicle: Vehicle | None = None,
    surface: bool = True,
) -> rrb.Blueprint:
    """The blueprint of a run: :func:`blueprint` with :func:`panel_ranges` and :func:`framing`.

    ``vehicle``: the run's vehicle, whose thrust limits bound the thrust panel (None: the default);
    ``surface`` and ``floor_depth`` (inf: none): the water the run has, named in the views' titles.
    """
    floor = floor_depth if floor_depth is not None else render.scene_levels()["floor"]
    ranges = panel_ranges(
        columns,
        fin_limit=fin_limit,
        thrust_limits=_thrust_limits(vehicle),
        floor_depth=floor,
        surface=surface,
    )
    has_floor = floor is not None and math.isfinite(floor)
    water = render.water_text({"surface": 0.0 if surface else None, "floor": floor if has_floor else None})
    t = np.asarray(columns.get("t", []), dtype=float)
    t = t[np.isfinite(t)]
    span = (float(t[0]), float(t[-1])) if t.size else None
    eye = framing(columns, floor, surface)
    return blueprint(groups, cameras, ranges=ranges, eye=eye, water=water, t_range=span)


def _render_frames(
    columns: Mapping[str, np.ndarray],
    camera: str,
    rate_hz: float,
    size: tuple[int, int],
    model: mujoco.MjModel,
    vehicle: Vehicle | None = None,
) -> tuple[np.ndarray, Iterable[np.ndarray]]:
    """Frame times [s] and a lazy iterator of RGB frames of ``camera`` at ``rate_hz`` [Hz]."""
    times = render.frame_times(np.asarray(columns["t"], dtype=float), rate_hz)
    # no anti-aliasing: about 2.3x cheaper on a CPU, and the frames are a small panel in the viewer
    look = render.WaterLook(multisamples=0)
    return times, render.render_trajectory(
        columns, times, camera=camera, size=size, model=model, look=look, vehicle=vehicle
    )


#: the recording's file name in a run folder
RUN_FILE = "run.rrd"


def write_run_recording(
    run_folder: str | pathlib.Path, run_id: str, settings: Mapping, columns: Mapping[str, np.ndarray]
) -> pathlib.Path:
    """Writes ``run_folder/run.rrd`` for a scenario run, as ``logging.rerun = true`` asks.

    The application id is the scenario's name, so every run of a sweep opens under one application;
    the recording id and name are the run id.

    Args:
        run_folder: the run's output folder.
        run_id: the run's id.
        settings: the resolved scenario (reads ``name``, ``logging.camera_rate`` [Hz],
            ``logging.camera_size`` ("WxH") and ``actuators.fin_limit`` [rad]; its vehicle,
            ``plant.vehicle`` with ``plant.overrides``, gives the scene and the thrust limits).
        columns: the run's time series.

    """
    log = settings.get("logging", {})
    return write_recording(
        pathlib.Path(run_folder) / RUN_FILE,
        columns,
        run_name=run_id,
        application_id=str(settings.get("name") or DEFAULT_APPLICATION_ID),
        recording_id=run_id,
        fin_limit=settings.get("actuators", {}).get("fin_limit"),
        camera_rate_hz=float(log.get("camera_rate", 0.0)),
        camera_size=parse_size(str(log.get("camera_size", "320x240"))),
        vehicle=_scenario_vehicle(settings),
        **_water(settings),
    )


# ------------------------------------------------------------------------------------------------
# Reading back


def read_component(path: str | pathlib.Path, entity: str, component: str) -> tuple[np.ndarray, list]:
    """Reads one component of one entity back from a ``.rrd`` file (temporal data only).

    Args:
        path: the recording file.
        entity: entity path, e.g. ``/plots/depth/z``.
        component: component column, e.g. ``Scalars:scalars`` or ``Transform3D:translation``.

    Returns:
        ``sim_time`` [s] per row (sorted) and the row values (each a list, as stored).

    """
    stream = (
        rr.chunk.RrdReader(path).stream().filter(content=entity, has_timeline=TIMELINE, components=component)
    )
    times, values = [], []
    for chunk in stream:
        if chunk.entity_path != entity:
            continue
        batch = chunk.to_record_batch()
        times.append(batch.column(TIMELINE).cast("int64").to_numpy() * 1e-9)
        values.extend(batch.column(component).to_pylist())
    if not times:
        return np.empty(0), []
    t = np.concatenate(times)
    order = np.argsort(t, kind="stable")
    return t[order], [values[i] for i in order]


def read_scalars(path: str | pathlib.Path, entity: str) -> tuple[np.ndarray, np.ndarray]:
    """``sim_time`` [s] and values of a ``Scalars`` entity; shape (n,) or (n, k) for k series."""
    t, rows = read_component(path, entity, "Scalars:scalars")
    vals = np.array(rows, dtype=float)
    return t, vals[:, 0] if vals.ndim == 2 and vals.shape[1] == 1 else vals


def entity_paths(path: str | pathlib.Path) -> set[str]:
    """Every entity path in the first recording of a ``.rrd`` file."""
    return {chunk.entity_path for chunk in rr.chunk.RrdReader(path).stream()}


# ------------------------------------------------------------------------------------------------
# Live streaming


#: the longest a live stream waits for the viewer to take what was sent [s]
FLUSH_TIMEOUT = 20.0


class LiveStream:
    """Streams a run to a Rerun viewer while it runs: the entities and blueprint of ``run.rrd``.

    Use it as the runner's ``observer`` (``auv_env.loop.runner.run_closed_loop``): each call logs the new
    rows (buffered to at most one send per ``flush_interval`` seconds of wall time); :meth:`finish`
    logs what the run attached afterwards (e.g. ``diag.*`` columns) and sends the blueprint with the
    ranges of the whole run. The recording file written at the end of the run is not affected.

    Args:
        run_name: the recording's name (the run id); it is also the recording id, so the live
            stream and the file are one recording in the viewer.
        application_id: the application id (the scenario name).
        spawn: start a viewer (the ``rerun`` executable) and stream to it.
        url: stream to a running viewer or server instead (e.g. ``rerun+http://127.0.0.1:9876/proxy``).
        fin_limit: fin limit [rad], drawn on the fin panel.
        floor_depth: the sea floor's depth [m] (None: the scene's seabed; inf: none).
        flush_interval: least wall time between two sends [s].
        stream: an existing ``rr.RecordingStream`` to log to (then ``spawn`` and ``url`` are not used).
        vehicle: the vehicle the run flies (its scene, fin bodies and thrust limits); None: the
            default vehicle.
        surface: the run has a water surface (false: none is drawn).
    """

    def __init__(
        self,
        run_name: str,
        *,
        application_id: str = DEFAULT_APPLICATION_ID,
        spawn: bool = False,
        url: str | None = None,
        fin_limit: float | None = None,
        floor_depth: float | None = None,
        flush_interval: float = 0.5,
        stream: rr.RecordingStream | None = None,
        vehicle: Vehicle | None = None,
        surface: bool = True,
    ):
        import time

        self._clock = time.monotonic
        self.rec = (
            stream
            if stream is not None
            else rr.RecordingStream(
                application_id=application_id, recording_id=run_name, send_properties=True
            )
        )
        if stream is None:
            if spawn:
                self.rec.spawn(connect=True)
            elif url is not None:
                self.rec.connect_grpc(url)
            else:
                raise ValueError("LiveStream needs spawn=True, a url or a stream")
        self.vehicle = vehicle
        self.model = model_lib.build_model(scene=True, vehicle=vehicle)
        self.fin_limit = fin_limit
        floor = floor_depth if floor_depth is not None else render.scene_levels(self.model)["floor"]
        self.floor_depth = floor
        self.surface = surface
        self.flush_interval = flush_interval
        self._pending: list[Mapping[str, np.ndarray]] = []
        self._last_flush = -math.inf
        self._first = True
        self._keys: set[str] = set()
        self._before: np.ndarray | None = None
        self._psi: dict[str, float] = {}
        self.groups: dict[str, list[str]] = {}
        self.rows = 0
        self.rec.send_recording_name(run_name)
        self.rec.log("/world", rr.ViewCoordinates.FRD, static=True)
        _log_scene(self.rec, self.model, floor_depth, surface)

    def __call__(self, rows: Mapping[str, np.ndarray]) -> None:
        """Takes the next block of rows (column -> array); sends when ``flush_interval`` has passed."""
        self._pending.append(rows)
        if self._clock() - self._last_flush >= self.flush_interval:
            self.flush()

    def flush(self) -> None:
        """Sends the buffered rows now."""
        if not self._pending:
            return
        block = {
            k: np.concatenate([np.asarray(p[k], dtype=float) for p in self._pending])
            for k in self._pending[0]
        }
        self._pending = []
        self._last_flush = self._clock()
        if not len(block.get("t", ())):
            return
        unwrapped = _unwrapped(block, self._psi or None)
        for c in ("psi", "psi_ref"):
            if c in block:
                self._psi[f"{c}:raw"] = float(block[c][-1])
                self._psi[f"{c}:unwrapped"] = float(unwrapped[c][-1])
        groups = _log_block(
            self.rec,
            self.model,
            unwrapped,
            self.fin_limit,
            self._first,
            self._before,
            floor_depth=self.floor_depth,
            vehicle=self.vehicle,
            surface=self.surface,
        )
        last = np.array([block["x"][-1], block["y"][-1], block["z"][-1]], dtype=float)
        ref = last.copy()
        if "z_ref" in block:
            ref[2] = float(block["z_ref"][-1])
        self._before = np.stack([last, ref])
        if self._first:
            self.groups = {k: list(v) for k, v in groups.items()}
            ranges = panel_ranges(
                block,
                fin_limit=self.fin_limit,
                thrust_limits=_thrust_limits(self.vehicle),
                floor_depth=self.floor_depth,
                surface=self.surface,
            )
            self.rec.send_blueprint(blueprint(self.groups, ranges=ranges))
            self._keys = set(block)
            self._first = False
        self.rows += len(block["t"])

    def finish(self, columns: Mapping[str, np.ndarray] | None = None) -> None:
        """Sends what is left, the columns the run attached afterwards, and the whole run's blueprint.

        Args:
            columns: the run's final columns (None: only flush).
        """
        self.flush()
        if columns is not None and len(columns.get("t", ())):
            extra = {c: v for c, v in columns.items() if c not in self._keys or c == "t"}
            if len(extra) > 1:  # columns the run attached after the loop (e.g. diag.*)
                time = rr.TimeColumn(TIMELINE, duration=np.asarray(columns["t"], dtype=float))
                more = _log_plots(self.rec, time, extra, None, style=True)
                for k, v in more.items():
                    for f in v:
                        if f not in self.groups.setdefault(k, []):
                            self.groups[k].append(f)
            self.rec.send_blueprint(
                run_blueprint(
                    columns,
                    self.groups,
                    fin_limit=self.fin_limit,
                    floor_depth=self.floor_depth,
                    vehicle=self.vehicle,
                    surface=self.surface,
                )
            )
        self.rec.flush(timeout_sec=FLUSH_TIMEOUT)

    def close(self) -> None:
        """Flushes (waiting at most :data:`FLUSH_TIMEOUT` s for a viewer that went away) and disconnects."""
        self.rec.flush(timeout_sec=FLUSH_TIMEOUT)
        self.rec.disconnect()


def viewer_problem(environ: Mapping[str, str] | None = None) -> str | None:
    """Why a Rerun viewer cannot open on this machine (one line), or None where it can.

    A viewer needs the ``rerun`` executable on ``PATH`` and, on Linux and the BSDs, a display
    (``DISPLAY`` or ``WAYLAND_DISPLAY`` set); macOS and Windows always have one.

    Args:
        environ: the environment to read (None: ``os.environ``).
    """
    import shutil
    import sys

    env = os.environ if environ is None else environ
    if shutil.which("rerun", path=env.get("PATH")) is None:
        return "no `rerun` executable on PATH (pip install rerun-sdk)"
    if sys.platform.startswith(("linux", "freebsd", "openbsd", "netbsd")) and not (
        env.get("DISPLAY") or env.get("WAYLAND_DISPLAY")
    ):
        return "no display (DISPLAY and WAYLAND_DISPLAY are unset)"
    return None


def live_stream(settings: Mapping, run_id: str, *, spawn: bool = False, url: str | None = None) -> LiveStream:
    """A :class:`LiveStream` for a scenario run (application id, fin limit and floor from its settings)."""
    return LiveStream(
        run_id,
        application_id=str(settings.get("name") or DEFAULT_APPLICATION_ID),
        spawn=spawn,
        url=url,
        fin_limit=_finite_or_none(settings.get("actuators", {}).get("fin_limit")),
        vehicle=_scenario_vehicle(settings),
        **_water(settings),
    )


def _finite_or_none(value) -> float | None:
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def send_run(settings: Mapping, run_id: str, columns: Mapping[str, np.ndarray], url: str) -> None:
    """Sends a finished run (the entities and blueprint of its ``run.rrd``) to a viewer or server."""
    rec = rr.RecordingStream(
        application_id=str(settings.get("name") or DEFAULT_APPLICATION_ID),
        recording_id=run_id,
        send_properties=True,
    )
    rec.connect_grpc(url)
    fin = _finite_or_none(settings.get("actuators", {}).get("fin_limit"))
    water = _water(settings)
    vehicle = _scenario_vehicle(settings)
    m = model_lib.build_model(scene=True, vehicle=vehicle)
    groups = _log_run(rec, m, columns, run_name=run_id, fin_limit=fin, vehicle=vehicle, **water)
    rec.send_blueprint(run_blueprint(columns, groups, fin_limit=fin, vehicle=vehicle, **water))
    rec.flush(timeout_sec=FLUSH_TIMEOUT)
    rec.disconnect()
