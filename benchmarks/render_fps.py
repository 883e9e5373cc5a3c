"""Headless rendering speed, and what a Rerun recording adds to a run's wall time.

Usage::

    MUJOCO_GL=egl python benchmarks/render_fps.py                 # fps at 320x240 and 640x480
    MUJOCO_GL=egl python benchmarks/render_fps.py --recording     # + recording cost of a scenario run

Rendering: the chase camera following the vehicle along a moving, pitching, turning trajectory with
deflecting fins (a new pose every frame, as when rendering a run), frames read back to host memory.
The first frames (context warm-up) are not timed. Goal: at least 100 fps at 320x240 on one CPU
(Mesa llvmpipe through EGL).

Recording: the scenario's simulation loop (``wall_time_s`` of the run), then ``write_recording``
without camera frames and with the chase camera at ``--camera-rate`` Hz (320x240); each is reported
as a time and as a ratio of the run's wall time.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import platform
import statistics
import sys
import tempfile
import time

os.environ.setdefault("MUJOCO_GL", "egl")
ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from auv_env.views import render  # noqa: E402


def fps(
    width: int, height: int, frames: int, repeats: int, camera: str, look: render.WaterLook
) -> list[float]:
    """Frames per second of ``repeats`` timed batches of ``frames`` frames each."""
    out = []
    with render.VehicleRenderer(width, height, camera=camera, look=look) as r:
        buf = np.empty((height, width, 3), dtype=np.uint8)
        for k in range(5):  # warm-up
            r.render((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), out=buf)
        for _ in range(repeats):
            t0 = time.perf_counter()
            for k in range(frames):
                s = 0.05 * k
                r.render(
                    (1.5 * s, 0.2 * s, 5.0 + np.sin(s)),
                    (0.0, 0.1 * np.sin(s), 0.1 * s),
                    delta_s=0.2 * np.sin(3 * s),
                    delta_r=0.1 * np.cos(3 * s),
                    out=buf,
                )
            out.append(frames / (time.perf_counter() - t0))
    return out


def recording_cost(scenario: pathlib.Path, camera_rate: float) -> dict[str, float]:
    """Seconds of the run's loop and of writing its recording without and with camera frames."""
    from auv_env.scenario import build, load_scenario, single_run
    from auv_env.sim import model as model_lib
    from auv_env.views import recording

    spec = single_run(load_scenario(scenario))
    result = build.run(spec.settings)
    fin_limit = spec.settings.get("actuators", {}).get("fin_limit")
    res = {
        "sim_s": float(result.t[-1] - result.t[0]) if len(result.t) else 0.0,
        "rows": float(len(result.t)),
        "run_wall_s": result.wall_time_s,
    }
    t0 = time.perf_counter()
    model = model_lib.build_model(scene=True)
    res["model_compile_s"] = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as d:
        for label, rate in (("record_s", 0.0), ("record_camera_s", camera_rate)):
            times = []
            for _ in range(3 if rate == 0 else 1):
                t0 = time.perf_counter()
                p = recording.write_recording(
                    pathlib.Path(d) / f"{label}.rrd",
                    result.columns,
                    run_name=label,
                    fin_limit=fin_limit,
                    camera_rate_hz=rate,
                )
                times.append(time.perf_counter() - t0)
            res[label] = min(times)
            res[label.replace("_s", "_mib")] = p.stat().st_size / 2**20
        t0 = time.perf_counter()
        recording.write_recording(
            pathlib.Path(d) / "m.rrd", result.columns, run_name="m", fin_limit=fin_limit, model=model
        )
        res["record_given_model_s"] = time.perf_counter() - t0
    return res


def main(argv: list[str] | None = None) -> int:
    """Runs the benchmark and prints a table."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=300, help="frames per timed batch")
    ap.add_argument("--repeats", type=int, default=3, help="timed batches per size (the median is reported)")
    ap.add_argument("--camera", default="chase", choices=render.CAMERAS)
    ap.add_argument("--msaa", type=int, default=render.WaterLook().multisamples, help="anti-aliasing samples")
    ap.add_argument("--recording", action="store_true", help="also measure the recording cost of a run")
    ap.add_argument(
        "--scenario", type=pathlib.Path, default=ROOT / "scenarios" / "paper_case1_6dof_limited.toml"
    )
    ap.add_argument("--camera-rate", type=float, default=5.0, help="camera frames per simulated second [Hz]")
    args = ap.parse_args(argv)

    look = render.WaterLook(multisamples=args.msaa)
    cpu = platform.processor() or platform.machine()
    print(f"MUJOCO_GL={os.environ['MUJOCO_GL']}  cpu cores={os.cpu_count()}  {cpu}")
    try:
        from OpenGL import GL

        with render.VehicleRenderer(8, 8):
            print(f"GL renderer: {GL.glGetString(GL.GL_RENDERER).decode()}")
    except Exception:  # noqa: BLE001 - informational only
        pass
    print(f"camera={args.camera}  msaa={args.msaa}  {args.frames} frames x {args.repeats} batches")
    for w, h in ((320, 240), (640, 480)):
        vals = fps(w, h, args.frames, args.repeats, args.camera, look)
        print(f"{w}x{h}: {statistics.median(vals):7.1f} fps (batches: {', '.join(f'{v:.1f}' for v in vals)})")
    if args.recording:
        r = recording_cost(args.scenario, args.camera_rate)
        wall = r["run_wall_s"]
        print(
            f"\nrecording of {args.scenario.name}: {r['sim_s']:.0f} s simulated, {int(r['rows'])} rows, "
            f"run loop {wall:.3f} s"
        )
        print(
            f"  write_recording, no camera:    {r['record_s']:.3f} s = {r['record_s'] / wall:.2f} x run "
            f"({r['record_mib']:.1f} MiB; of which compiling the model {r['model_compile_s']:.3f} s; "
            f"model given: {r['record_given_model_s']:.3f} s)"
        )
        print(
            f"  write_recording, camera {args.camera_rate:g} Hz: {r['record_camera_s']:.3f} s = "
            f"{r['record_camera_s'] / wall:.2f} x run ({r['record_camera_mib']:.1f} MiB)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
