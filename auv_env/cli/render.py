"""``auv render``: a video of a run, rendered headlessly.

Registered in :data:`auv_env.cli.COMMANDS` as ``"render": "auv_env.cli.render:render_command"``.
"""

from __future__ import annotations

import pathlib
import sys

import click

from auv_env.cli.common import InputError, Number, check_out_dir, echo_notes, resolve_scenario
from auv_env.core.vehicle import vehicle_of
from auv_env.runs import outputs
from auv_env.views import render as render_lib

#: the largest frame side [px] (an offscreen framebuffer larger than the GL driver's fails in MuJoCo)
MAX_SIDE = 8192


def _size(ctx: click.Context, param: click.Parameter, value: str) -> tuple[int, int]:
    try:
        size = render_lib.parse_size(value)
    except ValueError as e:
        raise click.BadParameter(str(e)) from None
    if max(size) > MAX_SIDE:
        raise click.BadParameter(f"size must be at most {MAX_SIDE}x{MAX_SIDE} pixels, got {value!r}")
    return size


def _vehicle_of(run_folder: pathlib.Path):
    """The vehicle a run folder's run flew (its summary's ``plant.vehicle``; None: the default)."""
    settings = (outputs.read_summary(run_folder) or {}).get("settings")
    return vehicle_of(settings) if settings else None


def _water_of(run_folder: pathlib.Path):
    """The water surface and floor a run folder's run had (None without a summary: the scene's)."""
    settings = (outputs.read_summary(run_folder) or {}).get("settings")
    return render_lib.water_levels(settings) if settings else None


def _columns_of(source: pathlib.Path, overrides: tuple[str, ...], runs_dir: pathlib.Path | None):
    """The time series to render, a description of where they came from, and the run's vehicle."""
    if source.is_dir():
        if not (source / outputs.TIMESERIES).exists():
            raise click.BadParameter(
                f"{source} has no {outputs.TIMESERIES} (is it a run folder?)",
                param_hint="RUN_DIR_OR_SCENARIO",
            )
        return outputs.read_timeseries(source), str(source), _vehicle_of(source)
    if source.suffix == ".parquet":
        import pyarrow.parquet as pq

        table = pq.read_table(source)
        folder = source.parent  # a run folder's timeseries.parquet: the summary beside it
        vehicle = _vehicle_of(folder) if (folder / outputs.SUMMARY).exists() else None
        return {n: table.column(n).to_numpy() for n in table.column_names}, str(source), vehicle
    # a scenario: run it first (like `auv run`), then render its results
    # lazy verb: `auv --help` imports every verb module; this verb's machinery loads when it runs
    from auv_env.runs import batch
    from auv_env.scenario import load_scenario, single_run

    sc = load_scenario(source, overrides)
    echo_notes(sc)
    spec = single_run(sc)
    out = runs_dir if runs_dir is not None else outputs.default_out_dir()
    where = outputs.run_dir(out, spec.run_id)
    if (where / outputs.SUMMARY).exists():
        (where / outputs.SUMMARY).unlink()
    click.echo(f"running {source} -> {where}", err=True)
    report = batch.run_many([spec], out, workers=1, progress=False)
    s = report.summaries[0]
    if s["status"] != "ok":
        click.echo(f"note: the run failed ({s.get('error')}); rendering what it logged", err=True)
    if not (where / outputs.TIMESERIES).exists():
        raise InputError(
            f"{where}: the run wrote no {outputs.TIMESERIES} (logging.timeseries = false, or "
            "logging.columns = []?): nothing to render"
        )
    return outputs.read_timeseries(where), str(where), _vehicle_of(where)


def _source(ctx: click.Context, param: click.Parameter, value: str) -> pathlib.Path:

    p = pathlib.Path(value)
    return p if p.exists() else resolve_scenario(value)


def _video_path(ctx: click.Context, param: click.Parameter, value: pathlib.Path) -> pathlib.Path:
    try:
        return render_lib.check_video_path(value)
    except ValueError as e:
        raise click.BadParameter(str(e)) from None


@click.command("render")
@click.argument("source", metavar="RUN_DIR_OR_SCENARIO", callback=_source)
@click.option(
    "--out",
    "out_file",
    required=True,
    callback=_video_path,
    type=click.Path(dir_okay=False, path_type=pathlib.Path),
    help="The video file to write; .mp4 only (H.264), any other extension is refused.",
)
@click.option(
    "--camera",
    default="chase",
    show_default=True,
    type=click.Choice(render_lib.CAMERAS),
    help="Camera of scene.xml: chase (behind and above) or side (from starboard).",
)
@click.option(
    "--fps",
    default=30.0,
    show_default=True,
    type=Number(min=1.0, max=240.0),
    help="Video frames per second.",
)
@click.option(
    "--size",
    default="640x480",
    show_default=True,
    callback=_size,
    metavar="WxH",
    help=f"Frame size in pixels (at most {MAX_SIDE} a side).",
)
@click.option(
    "--speed",
    default=None,
    type=Number(min=0.01, max=1000.0),
    help="Simulated seconds per second of video (1: real time) [default: 1 for runs up to "
    f"{render_lib.DEFAULT_VIDEO_LENGTH:g} s, faster for longer ones so the video lasts "
    f"{render_lib.DEFAULT_VIDEO_LENGTH:g} s].",
)
@click.option(
    "--annotate/--no-annotate",
    default=True,
    show_default=True,
    help="Draw the trail, the reference depth and a status line (t, depth, reference, fin).",
)
@click.option(
    "--set",
    "overrides",
    multiple=True,
    metavar="KEY=VALUE",
    help="Scenario overrides, as for `auv run` (only when SOURCE is a scenario).",
)
@click.option(
    "--runs-dir",
    type=click.Path(file_okay=False, path_type=pathlib.Path),
    default=None,
    help="Where a scenario's run writes its results [default: runs/].",
)
@click.option("--progress/--no-progress", default=True, show_default=True, help="Progress bar on stderr.")
def render_command(
    source: pathlib.Path,
    out_file: pathlib.Path,
    camera: str,
    fps: float,
    size: tuple[int, int],
    speed: float | None,
    annotate: bool,
    overrides: tuple[str, ...],
    runs_dir: pathlib.Path | None,
    progress: bool,
) -> None:
    """Render a run's trajectory to a video, headlessly (no display needed).

    RUN_DIR_OR_SCENARIO is a run folder (with timeseries.parquet), a timeseries.parquet file, a
    scenario file or a shipped scenario's name, which is run first (its results go to --runs-dir
    like `auv run`). The vehicle is drawn at the logged NED pose with its fins at the applied
    deflections, under water (fog, skybox; the water surface and sea floor only where the run has
    them, else "unbounded water" on the status line), with its
    trail, the reference depth and a status line. Rendering uses MUJOCO_GL (egl by default;
    osmesa where installed).
    """
    from tqdm import tqdm

    try:  # before a scenario runs or a frame is drawn
        check_out_dir(out_file.parent, "--out")
    except InputError as e:
        raise InputError(f"--out {out_file}: {str(e).split(': ', 1)[1]}") from None
    columns, origin, vehicle = _columns_of(source, overrides, runs_dir)
    folder = pathlib.Path(origin)
    water = _water_of(folder if folder.is_dir() else folder.parent)
    if speed is None:
        speed = render_lib.default_speed(columns["t"])
    total = len(render_lib.frame_times(columns["t"], fps, speed))
    bar = tqdm(total=total, unit="frame", desc="render", disable=not progress, file=sys.stderr)

    def tick(done: int, total: int) -> None:
        bar.update(done - bar.n)

    try:
        n = render_lib.write_video(
            out_file,
            columns,
            camera=camera,
            fps=fps,
            size=size,
            speed=speed,
            progress=tick,
            annotate=annotate,
            vehicle=vehicle,
            water=water,
        )
    finally:
        bar.close()
    click.echo(
        f"video: {out_file} ({n} frames, {size[0]}x{size[1]}, {fps:g} fps, {speed:.3g}x real time, "
        f"from {origin})"
    )
