"""Rerun recordings: read the .rrd back and check entities, values, blueprint and camera frames."""

from __future__ import annotations

import io
import math
import pathlib

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import rerun as rr

import auv_env  # noqa: F401  (registers the plugin, sets MUJOCO_GL)
from auv_env.core import frames
from auv_env.loop.runner import run_closed_loop
from auv_env.plants.mujoco6dof import Mujoco6DOF
from auv_env.sim.disturbances import paper_disturbance
from auv_env.sim.references import Step
from auv_env.views import recording
from controllers.registry import make_composite

DOCS = pathlib.Path(__file__).resolve().parents[1] / "docs" / "rerun.md"
FIN_LIMIT = 0.2374


@pytest.fixture(scope="module")
def run_columns() -> dict[str, np.ndarray]:
    """A short 6-DOF run with a depth step (fins move) and the paper's disturbance."""
    res = run_closed_loop(
        Mujoco6DOF(fin_limit=FIN_LIMIT),
        make_composite(),
        duration=3.0,
        depth_ref=Step(5.0, 6.0, 0.5),
        disturbance=paper_disturbance(),
    )
    assert res.status == "ok"
    return res.columns


@pytest.fixture(scope="module")
def rrd(run_columns, tmp_path_factory) -> tuple[pathlib.Path, pathlib.Path]:
    """(run.rrd, timeseries.parquet) written from the same run."""
    d = tmp_path_factory.mktemp("run")
    parquet = d / "timeseries.parquet"
    pq.write_table(pa.table({k: pa.array(v) for k, v in run_columns.items()}), parquet)
    path = recording.write_recording(
        d / "run.rrd",
        run_columns,
        run_name="test-run",
        application_id="test-app",
        fin_limit=FIN_LIMIT,
        camera_rate_hz=2.0,
        camera_size=(64, 48),
    )
    return path, parquet


def test_documented_entities_exist(rrd, run_columns):
    path, _ = rrd
    ents = recording.entity_paths(path)
    expected = {
        "/world",
        "/world/auv",
        "/world/auv/hull",
        "/world/auv/propeller",
        "/world/trail",
        "/world/reference",
        "/camera/chase",
    }
    expected |= {
        f"/world/auv/fins/{f}"
        for f in ("stern_plane_starboard", "stern_plane_port", "rudder_top", "rudder_bottom")
    }
    for group, entries in recording.PLOT_GROUPS.items():
        expected |= {f"/plots/{group}/{col}" for col, _ in entries}
    expected |= {"/plots/fins/limit_upper", "/plots/fins/limit_lower", "/plots/disturbance/d_out_hat"}
    expected |= {"/plots/controller/" + c[5:].replace(".", "/") for c in run_columns if c.startswith("ctrl.")}
    expected |= {
        f"/plots/hydro/{p}"
        for p in (
            "added_mass",
            "drag",
            "lift",
            "fins",
            "propulsion",
            "hydrostatics",
            "transport",
            "disturbance",
        )
    }
    assert expected <= ents, sorted(expected - ents)


def test_depth_series_equals_parquet_exactly(rrd):
    path, parquet = rrd
    table = pq.read_table(parquet)
    t, z = recording.read_scalars(path, "/plots/depth/z")
    np.testing.assert_array_equal(z, table.column("z").to_numpy())
    # the sim_time timeline is a duration in ns: exact to the nanosecond
    np.testing.assert_allclose(t, table.column("t").to_numpy(), rtol=0, atol=1e-9)
    _, z_ref = recording.read_scalars(path, "/plots/depth/z_ref")
    np.testing.assert_array_equal(z_ref, table.column("z_ref").to_numpy())
    assert z_ref[0] == 5.0 and z_ref[-1] == 6.0


def test_hydro_part_has_six_series(rrd, run_columns):
    _, vals = recording.read_scalars(rrd[0], "/plots/hydro/fins")
    assert vals.shape == (len(run_columns["t"]), 6)
    np.testing.assert_array_equal(vals[:, 4], run_columns["hydro.fins.M"])


def test_fin_limits_and_estimate(rrd, run_columns):
    t, up = recording.read_scalars(rrd[0], "/plots/fins/limit_upper")
    _, lo = recording.read_scalars(rrd[0], "/plots/fins/limit_lower")
    np.testing.assert_array_equal(up, [FIN_LIMIT, FIN_LIMIT])
    np.testing.assert_array_equal(lo, [-FIN_LIMIT, -FIN_LIMIT])
    assert t[0] == 0.0 and t[-1] == pytest.approx(run_columns["t"][-1], abs=1e-9)
    _, est = recording.read_scalars(rrd[0], "/plots/disturbance/d_out_hat")
    np.testing.assert_array_equal(est, run_columns["ctrl.depth.D_out_hat"])


def test_vehicle_pose_is_ned(rrd, run_columns):
    """/world/auv holds the NED position and the body-to-NED rotation (xyzw) of every step."""
    c = run_columns
    _, tr = recording.read_component(rrd[0], "/world/auv", "Transform3D:translation")
    tr = np.array(tr, dtype=float).reshape(-1, 3)
    np.testing.assert_allclose(tr, np.stack([c["x"], c["y"], c["z"]], 1), rtol=1e-6, atol=1e-5)
    _, q = recording.read_component(rrd[0], "/world/auv", "Transform3D:quaternion")
    q = np.array(q, dtype=float).reshape(-1, 4)
    q_ref = frames.quat_from_euler(c["phi"], c["theta"], c["psi"]).T  # w x y z
    np.testing.assert_allclose(q, q_ref[:, [1, 2, 3, 0]], atol=1e-6)
    # the world is shown as NED (forward/north, right/east, down)
    ents = rr.chunk.RrdReader(rrd[0]).stream().filter(content="/world", is_static=True).to_chunks()
    names = [f.name for ch in ents if ch.entity_path == "/world" for f in ch.to_record_batch().schema]
    assert "ViewCoordinates:xyz" in names


def test_fins_turn_by_the_applied_deflection(rrd, run_columns):
    _, q = recording.read_component(rrd[0], "/world/auv/fins/stern_plane_port", "Transform3D:quaternion")
    q = np.array(q, dtype=float).reshape(-1, 4)  # x y z w, a turn about body y
    angle = 2 * np.arctan2(q[:, 1], q[:, 3])
    ds = run_columns["delta_s"]
    assert np.max(np.abs(ds)) > 0.05  # the step made the stern planes move
    np.testing.assert_allclose(angle, ds, atol=1e-6)
    np.testing.assert_allclose(q[:, [0, 2]], 0.0, atol=1e-7)
    _, qr = recording.read_component(rrd[0], "/world/auv/fins/rudder_top", "Transform3D:quaternion")
    qr = np.array(qr, dtype=float).reshape(-1, 4)
    np.testing.assert_allclose(2 * np.arctan2(qr[:, 2], qr[:, 3]), run_columns["delta_r"], atol=1e-6)


def test_trail_is_the_path_so_far(rrd, run_columns):
    c = run_columns
    t, strips = recording.read_component(rrd[0], "/world/trail", "LineStrips3D:strips")
    seg = np.array(strips, dtype=float).reshape(-1, 2, 3)
    assert len(seg) == len(c["t"])
    np.testing.assert_allclose(seg[1:, 0], seg[:-1, 1])  # contiguous
    np.testing.assert_allclose(seg[:, 1, 2], c["z"], atol=1e-5)
    _, ref = recording.read_component(rrd[0], "/world/reference", "LineStrips3D:strips")
    np.testing.assert_allclose(np.array(ref, dtype=float).reshape(-1, 2, 3)[:, 1, 2], c["z_ref"], atol=1e-6)


def test_camera_frames_at_the_rate(rrd, run_columns):
    from PIL import Image

    t, blobs = recording.read_component(rrd[0], "/camera/chase", "EncodedImage:blob")
    duration = run_columns["t"][-1] - run_columns["t"][0]
    assert len(blobs) == math.floor(duration * 2.0 + 1e-9) + 1
    np.testing.assert_allclose(np.diff(t), 0.5, atol=1e-9)
    img = Image.open(io.BytesIO(bytes(blobs[0][0])))  # row 0, its one blob
    assert img.size == (64, 48)


def test_blueprint_is_stored(rrd):
    reader = rr.chunk.RrdReader(rrd[0])
    (bp,) = reader.blueprints()
    assert bp.application_id == "test-app"
    kinds = []
    for ch in reader.stream(store=bp):
        batch = ch.to_record_batch()
        if "ViewBlueprint:class_identifier" in batch.schema.names:
            kinds += [v[0] for v in batch.column("ViewBlueprint:class_identifier").to_pylist()]
    assert kinds.count("3D") == 1 and kinds.count("2D") == 1
    assert kinds.count("TimeSeries") >= len(recording.PLOT_GROUPS)


def test_runs_of_a_sweep_share_the_application_id(run_columns, tmp_path):
    ids = []
    for k in range(2):
        p = recording.write_recording(
            tmp_path / f"r{k}" / "run.rrd", run_columns, run_name=f"run{k}", application_id="sweep-x"
        )
        (entry,) = rr.chunk.RrdReader(p).recordings()
        ids.append((entry.application_id, entry.recording_id))
    assert ids == [("sweep-x", "run0"), ("sweep-x", "run1")]
    assert not list(tmp_path.rglob("*.tmp"))


def test_missing_pose_columns_refused(tmp_path):
    with pytest.raises(KeyError, match="phi"):
        recording.write_recording(
            tmp_path / "x.rrd",
            {"t": np.zeros(2), "x": np.zeros(2), "y": np.zeros(2), "z": np.zeros(2)},
            run_name="x",
        )


def test_docs_list_every_entity():
    text = DOCS.read_text()
    for entity in recording.ENTITY_DOCS:
        assert f"`{entity}`" in text, entity


def test_write_run_writes_run_rrd_when_asked(run_columns, tmp_path):
    """outputs.write_run writes run.rrd (logging.rerun = true) before summary.json; none otherwise."""
    from auv_env.runs import outputs

    settings = {
        "name": "demo",
        "logging": {"rerun": True, "camera_rate": 0.0},
        "actuators": {"fin_limit": FIN_LIMIT},
    }
    outputs.write_run(tmp_path, "demo-abc", {"status": "ok", "settings": settings}, run_columns)
    d = outputs.run_dir(tmp_path, "demo-abc")
    rrd = d / recording.RUN_FILE
    (entry,) = rr.chunk.RrdReader(rrd).recordings()
    assert (entry.application_id, entry.recording_id) == ("demo", "demo-abc")
    assert rrd.stat().st_mtime_ns <= (d / outputs.SUMMARY).stat().st_mtime_ns
    _, z = recording.read_scalars(rrd, "/plots/depth/z")
    np.testing.assert_array_equal(z, outputs.read_timeseries(d)["z"])
    settings["logging"]["rerun"] = False
    outputs.write_run(tmp_path, "demo-off", {"status": "ok", "settings": settings}, run_columns)
    d2 = outputs.run_dir(tmp_path, "demo-off")
    assert not (d2 / recording.RUN_FILE).exists()


def _sweep_file(tmp_path: pathlib.Path) -> pathlib.Path:
    from auv_env.core import paths

    text = (paths.scenarios_dir() / "paper_case1.toml").read_text()
    text += '\n[sweep.grid]\n"controller.depth.k1" = [1.0, 1.2]\n'
    p = tmp_path / "two_runs.toml"
    p.write_text(text)
    return p


def test_sweep_writes_one_recording_per_run_under_one_application_id(tmp_path):
    """`auv sweep` with logging.rerun = true: run.rrd in every run folder, app id = scenario name."""
    from click.testing import CliRunner

    from auv_env import cli
    from auv_env.runs import outputs
    from auv_env.scenario import load_scenario

    scenario = _sweep_file(tmp_path)
    name = load_scenario(scenario).name
    out = tmp_path / "out"
    res = CliRunner().invoke(
        cli.main,
        [
            "sweep",
            str(scenario),
            "--workers",
            "1",
            "--out",
            str(out),
            "--set",
            "duration=1",
            "--set",
            "logging.rerun=true",
            "--no-progress",
        ],
    )
    assert res.exit_code == 0, res.output
    runs = sorted(p for p in out.iterdir() if p.is_dir())
    assert len(runs) == 2
    entries = [rr.chunk.RrdReader(r / recording.RUN_FILE).recordings()[0] for r in runs]
    assert {e.application_id for e in entries} == {name}
    assert [e.recording_id for e in entries] == [r.name for r in runs]
    for r in runs:
        _, z = recording.read_scalars(r / recording.RUN_FILE, "/plots/depth/z")
        np.testing.assert_array_equal(z, outputs.read_timeseries(r)["z"])


def test_cluster_path_writes_the_recording_too(tmp_path):
    """Runs on a Dask worker send Parquet bytes back; the client writes run.rrd from them."""
    from auv_env.runs import batch, outputs
    from auv_env.scenario import expand, load_scenario

    sets = ["duration=1", "logging.rerun=true", "logging.camera_rate=2", "logging.camera_size=32x24"]
    spec = expand(load_scenario(_sweep_file(tmp_path), sets))[0]
    ((run_id, summary, data),) = batch.execute_remote(spec)
    assert run_id == spec.run_id
    outputs.write_run(tmp_path, spec.run_id, summary, None, timeseries_bytes=data)  # as _run_dask does
    d = outputs.run_dir(tmp_path, spec.run_id)
    _, z = recording.read_scalars(d / recording.RUN_FILE, "/plots/depth/z")
    np.testing.assert_array_equal(z, outputs.read_timeseries(d)["z"])
    _, blobs = recording.read_component(d / recording.RUN_FILE, "/camera/chase", "EncodedImage:blob")
    assert len(blobs) == 2  # t = 0 and 0.5 s of a 1 s run logged up to t < 1


def test_hull_mesh_is_the_mjcf_hull_facing_outwards(rrd):
    """/world/auv/hull: the MJCF hull in the body frame, counter-clockwise faces (Rerun's front)."""
    chunks = rr.chunk.RrdReader(rrd[0]).stream().filter(content="/world/auv/hull", is_static=True).to_chunks()
    batch = next(c.to_record_batch() for c in chunks if c.entity_path == "/world/auv/hull")
    v = np.array(batch.column("Mesh3D:vertex_positions").to_pylist()[0], dtype=float)
    f = np.array(batch.column("Mesh3D:triangle_indices").to_pylist()[0], dtype=int)
    tri = v[f]
    volume = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6
    # 1.33 m long, 0.191 m across: between a cone and the enclosing cylinder
    cylinder = math.pi * 0.0955**2 * (0.611 + 0.7217)
    assert cylinder / 3 < volume < cylinder
    np.testing.assert_allclose(v.min(0), [-0.7217, -0.0955, -0.0955], atol=1e-4)
    np.testing.assert_allclose(v.max(0), [0.611, 0.0955, 0.0955], atol=1e-4)


def test_other_columns_are_plotted_by_prefix(run_columns, tmp_path):
    """Columns beyond the known ones (e.g. diag.*) land under /plots/<prefix>/<name>, exactly."""
    cols = dict(run_columns)
    cols["diag.w"] = np.asarray(run_columns["w"]) * 2.0
    cols["extra"] = np.arange(len(run_columns["t"]), dtype=float)
    p = recording.write_recording(tmp_path / "x.rrd", cols, run_name="x")
    _, w2 = recording.read_scalars(p, "/plots/diag/w")
    np.testing.assert_array_equal(w2, cols["diag.w"])
    _, extra = recording.read_scalars(p, "/plots/other/extra")
    np.testing.assert_array_equal(extra, cols["extra"])
    _, qd = recording.read_scalars(p, "/plots/acceleration/q_dot")
    np.testing.assert_array_equal(qd, run_columns["q_dot"])


def _blueprint_ranges(path) -> dict[str, list[float]]:
    """Time-series view origin -> its explicit y-range, read from the blueprint stored in a .rrd."""
    reader = rr.chunk.RrdReader(path)
    bp = reader.blueprints()[-1]  # a live stream sends one at its start and one at its end
    origins, ranges = {}, {}
    for ch in reader.stream(store=bp):
        batch = ch.to_record_batch()
        names = batch.schema.names
        if "ViewBlueprint:space_origin" in names:
            origins[ch.entity_path] = batch.column("ViewBlueprint:space_origin").to_pylist()[-1][0]
        if "ScalarAxis:range" in names:
            ranges[ch.entity_path.rsplit("/", 1)[0]] = batch.column("ScalarAxis:range").to_pylist()[-1][0]
    return {origins[v]: r for v, r in ranges.items()}


def test_blueprint_ranges_where_the_data_misleads(run_columns, tmp_path):
    """Fins at the limit band, D_out at its own scale, thrust at its limits, depth drawn down."""
    cols = dict(run_columns)
    cols["delta_s_cmd"] = cols["delta_s_cmd"].copy()
    cols["delta_s_cmd"][100] = -3.0e4  # a command off every scale, as the paper's controller gives
    est = next(c for c in cols if c.endswith("D_out_hat"))
    cols[est] = cols[est].copy()
    cols[est][200] = -4.0e5
    cols["d_out"] = 10.0 * np.sin(cols["t"])
    path = recording.write_recording(tmp_path / "r.rrd", cols, run_name="r", fin_limit=FIN_LIMIT)
    ranges = _blueprint_ranges(path)
    np.testing.assert_allclose(ranges["/plots/fins"], [-1.3 * FIN_LIMIT, 1.3 * FIN_LIMIT])
    d = cols["d_out"]
    span = d.max() - d.min()
    np.testing.assert_allclose(ranges["/plots/disturbance"], [d.min() - 0.12 * span, d.max() + 0.12 * span])
    np.testing.assert_allclose(ranges["/plots/thrust"], [-1.2, 11.2])  # thrust_min 0, thrust_max 10 N
    lo, hi = ranges["/plots/depth"]
    assert lo < -max(cols["z"]) and hi > 0.0  # the panel draws -z: surface at the top, deeper lower
    _, down = recording.read_scalars(path, "/plots/depth/down/z")
    np.testing.assert_array_equal(down, -cols["z"])


def test_heading_is_unwrapped_in_the_recording(run_columns, tmp_path):
    cols = dict(run_columns)
    n = len(cols["t"])
    cols["psi"] = np.angle(np.exp(1j * np.linspace(3.0, 3.4, n)))  # crosses +pi: wraps to -pi
    path = recording.write_recording(tmp_path / "r.rrd", cols, run_name="r")
    _, psi = recording.read_scalars(path, "/plots/attitude/psi")
    np.testing.assert_allclose(psi, np.linspace(3.0, 3.4, n), atol=1e-12)


def test_scene_and_framing(rrd, run_columns):
    ents = recording.entity_paths(rrd[0])
    assert {"/world/scene/surface", "/world/scene/floor"} <= ents
    eye = recording.framing(run_columns, 30.0)
    assert 0.0 < eye["position"][2] < 30.0  # under water, above the floor
    x = run_columns["x"]
    assert x.min() <= eye["look_target"][0] <= x.max()


def test_live_stream_logs_what_the_file_holds(tmp_path):
    """The runner's observer streams blocks; the result equals the recording written at the end."""
    live_file = tmp_path / "live.rrd"
    rec = rr.RecordingStream(application_id="a", recording_id="r")
    rec.save(live_file)
    live = recording.LiveStream("r", stream=rec, fin_limit=FIN_LIMIT, flush_interval=0.3)
    res = run_closed_loop(
        Mujoco6DOF(fin_limit=FIN_LIMIT),
        make_composite(),
        duration=2.0,
        depth_ref=Step(5.0, 6.0, 0.5),
        observer=live,
    )
    live.finish(res.columns)
    rec.flush()
    assert live.rows == len(res.columns["t"]) == 200
    pairs = (("/plots/depth/z", "z"), ("/plots/fins/delta_s", "delta_s"), ("/plots/velocity/w", "w"))
    for entity, col in pairs:
        _, v = recording.read_scalars(live_file, entity)
        np.testing.assert_array_equal(v, res.columns[col])
    _, trail = recording.read_component(live_file, "/world/trail", "LineStrips3D:strips")
    assert len(trail) == 200
    # every segment starts where the previous one ended, across the blocks too
    ends = np.array([s[0][1] for s in trail])
    starts = np.array([s[0][0] for s in trail])
    np.testing.assert_allclose(starts[1:], ends[:-1], atol=1e-5)
    assert "/plots/fins" in _blueprint_ranges(live_file)


def test_estimate_alone_does_not_scale_the_disturbance_panel(run_columns):
    cols = dict(run_columns)  # D_out is 0 over these 3 s; the estimate gets one wild sample
    est = next(c for c in cols if c.endswith("D_out_hat"))
    cols[est] = np.sin(5.0 * cols["t"])
    cols[est][10] = 4.0e5
    lo, hi = recording.panel_ranges(cols)["/plots/disturbance"]
    assert -2.0 < lo < -0.5 and 0.5 < hi < 2.0
