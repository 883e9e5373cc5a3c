"""``auv run``: one scenario run, its results written and its headline printed."""

from __future__ import annotations

import contextlib
import pathlib
import sys
from typing import Any

import click

from auv_env.cli.common import (
    EXIT_RUN_FAILED,
    SECONDS,
    check_out_dir,
    echo_notes,
    one_line,
    print_warnings,
    rerun_url,
    scenario_path,
    set_option,
)
from auv_env.runs import outputs
from auv_env.task.metrics import METRIC_UNITS, left_out


def _fmt_metric(name: str, value: Any, duration: Any = None) -> str:
    """``name=value unit``; a metric without a value says why when the run ends before its window."""
    unit = METRIC_UNITS.get(name, "")
    unit = f" {unit}" if unit and unit != "-" else ""
    if isinstance(value, float) and value == value:
        return f"{name}={value:.4g}{unit}"
    if value is None or isinstance(value, float):
        why = left_out(name, float(duration)) if isinstance(duration, int | float) else None
        return f"{name}=-" + (f" ({why})" if why else "")
    return f"{name}={value}{unit}"


def _result_lines(s: dict[str, Any], where: pathlib.Path, duration: float) -> list[str]:
    """What `auv run` prints: status, run id, verdict and headline metrics; the folder; what to look at next.

    The status says whether the run completed (``ok``) or the plant failed; the verdict (see
    :mod:`auv_env.task.verdict`) whether the vehicle stayed under control.
    """
    # rerun-sdk is heavy (about 0.8 s): loaded only to print or stream a recording
    from auv_env.views import recording

    verdict = s.get("verdict") or ("controlled" if s["status"] == "ok" else "diverged")
    line = f"{s['status']}  {s['run_id']}  verdict={verdict}"
    fins = [f for f in s.get("flags", ()) if f.startswith("fin demand")]
    line += f" ({'; '.join(fins)})" if fins else ""
    if s["status"] == "ok":
        m = s.get("metrics", {})
        line += "  " + "  ".join(_fmt_metric(k, m[k], duration) for k in _HEADLINE if k in m)
        rtf = s.get("real_time_factor")
        if isinstance(rtf, float):
            line += f"  ({rtf:.0f}x real time)"
    else:
        at = s.get("failed_at")
        line += f"  at t = {at:.6g} s" if isinstance(at, float) else ""
        line += f": {one_line(s.get('error'))}"
    return [line, f"results: {where}", _look_line(where, recording.viewer_problem())]


def _look_line(where: pathlib.Path, viewer_problem: str | None) -> str:
    """What to look at next, suggesting only what works on this machine (a viewer needs a display)."""
    # rerun-sdk is heavy (about 0.8 s): loaded only to print or stream a recording
    from auv_env.views import recording

    look = f"look: auv report {where}"
    rrd = where / recording.RUN_FILE
    if rrd.exists() and viewer_problem is None:
        return look + f"   or   rerun {rrd}"
    if rrd.exists():
        return look + f"   (Rerun recording {rrd}: open it with `rerun {rrd}` where there is a display)"
    if viewer_problem is None:
        return look + "   (add --viewer to watch it live in Rerun)"
    return look + "   (add --set logging.rerun=true to record it for Rerun)"


_HEADLINE = (
    "rms_depth_error",
    "max_depth_error",
    "max_abs_delta_s",
    "saturation_fraction",
    "chattering_index",
)


# ------------------------------------------------------------------------------------------
# run


@contextlib.contextmanager
def _run_progress_bar(enabled: bool):
    """A tqdm bar over simulated seconds for one run, shown only if it lasts more than 2 s."""
    if not enabled:
        yield None
        return
    from tqdm import tqdm

    bar = tqdm(
        total=None,
        unit="sim s",
        desc="run",
        delay=2.0,
        file=sys.stderr,
        leave=False,
        bar_format=(
            "{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} sim s [{elapsed}<{remaining}, {rate_fmt}]"
        ),
    )

    def on_progress(done: float, total: float) -> None:
        if bar.total is None:
            bar.total = total
        bar.update(done - bar.n)

    try:
        yield on_progress
    finally:
        bar.close()


@click.command("run")
@click.argument("scenario", callback=scenario_path)
@click.option(
    "--out",
    "out_dir",
    type=click.Path(path_type=pathlib.Path),
    default=None,
    help="Output folder; the run writes OUT/<run id>/ [default: runs/ under the current directory].",
)
@set_option
@click.option(
    "--run-timeout",
    type=SECONDS,
    default=None,
    metavar="SECONDS",
    help="Wall-clock limit of the run [default: limits.run_timeout, or 60 s + 10x its predicted time].",
)
@click.option("--quiet", "-q", is_flag=True, help="Print only the results folder.")
@click.option(
    "--viewer",
    is_flag=True,
    help="Start a Rerun viewer and stream the run to it live (needs the `rerun` executable and a display).",
)
@click.option(
    "--connect",
    "connect_url",
    metavar="URL",
    default=None,
    callback=rerun_url,
    help="Stream the run live to a running Rerun viewer or server, e.g. rerun+http://127.0.0.1:9876/proxy.",
)
def run_command(
    scenario: pathlib.Path,
    out_dir: pathlib.Path | None,
    overrides: tuple[str, ...],
    run_timeout: float | None,
    quiet: bool,
    viewer: bool = False,
    connect_url: str | None = None,
) -> None:
    """Run one scenario and write its results.

    Writes OUT/<run id>/timeseries.parquet and summary.json, and prints where they are. A run id
    is the scenario name and a hash of its resolved settings. A scenario with a [sweep] table runs
    its base settings once (use `auv sweep` for all its runs). SCENARIO is a file or the name of a
    shipped scenario (`auv list scenarios`). An earlier result with the same id is replaced by the
    new one, except that a failed run never replaces a complete ok one (the failure's summary goes
    to failed.json beside it). The printed line gives the status (ok: the run completed), the
    verdict (controlled, lost, surfaced or diverged) and the headline metrics with units. Exit
    status 1 if the run failed (diverged, NaN, raised or timed out: the reason is in
    summary.json), 2 for an invalid scenario.
    """
    # lazy verb: `auv --help` imports every verb module; the run machinery loads when this verb runs
    from auv_env.runs import batch
    from auv_env.scenario import load_scenario, single_run

    sc = load_scenario(scenario, overrides)
    out = out_dir if out_dir is not None else outputs.default_out_dir()
    if sc.sweep is not None and not quiet:
        click.echo(
            f"note: {scenario} has a [sweep] table; running its base settings once "
            "(`auv sweep` runs all of them)",
            err=True,
        )
    spec = single_run(sc)
    check_out_dir(out)
    if not quiet:
        print_warnings([spec.settings], str(scenario), run_timeout)
    where = outputs.run_dir(out, spec.run_id)
    record_after = _viewer_fallback(viewer and connect_url is None, where)
    live = _live_stream(spec, viewer and not record_after, connect_url)
    # a single run always runs (and replaces an earlier result with the same id once it completes)
    with _run_progress_bar(enabled=not quiet) as on_progress:
        report = batch.run_many(
            [spec],
            out,
            workers=1,
            progress=False,
            run_progress=on_progress,
            force=True,
            run_timeout=run_timeout,
            run_observer=live,
        )
    s = report.summaries[0]
    if record_after:
        _record(spec, where)
    if quiet:
        click.echo(str(where))
    else:
        for line in _result_lines(s, where, spec.settings["duration"]):
            click.echo(line)
    if live is not None:
        _finish_live(live, where)
    if s.get("failed_file"):  # the failure did not replace a complete result of the same id
        click.echo(
            f"note: the complete earlier result in {where} is kept; this failure is in "
            f"{where / s['failed_file']}",
            err=True,
        )
    echo_notes(sc)  # after the result line, which stays the first line of the output
    if s["status"] != "ok":
        sys.exit(EXIT_RUN_FAILED)


def _finish_live(live: Any, where: pathlib.Path) -> None:
    """Sends the rest of the run to the live viewer; a viewer that went away is a warning, not an error."""
    try:
        ts = where / outputs.TIMESERIES
        live.finish(outputs.read_timeseries(where) if ts.exists() else None)
        live.close()
    except Exception as e:  # the viewer did not start or closed: the results are on disk anyway
        click.echo(
            f"warning: the live Rerun stream failed ({one_line(e)}); the results are complete", err=True
        )


def _viewer_fallback(viewer: bool, where: pathlib.Path) -> bool:
    """`--viewer` where no viewer can open: says so in one line; True: record run.rrd instead."""
    if not viewer:
        return False
    # rerun-sdk is heavy (about 0.8 s): loaded only to print or stream a recording
    from auv_env.views import recording

    problem = recording.viewer_problem()
    if problem is None:
        return False
    rrd = where / recording.RUN_FILE
    click.echo(
        f"warning: --viewer: {problem}; recording the run to {rrd} instead "
        f"(open it with `rerun {rrd}` where there is a display)",
        err=True,
    )
    return True


def _record(spec: Any, where: pathlib.Path) -> None:
    """Writes the run's run.rrd from its results (`--viewer` without a display)."""
    # rerun-sdk is heavy (about 0.8 s): loaded only to print or stream a recording
    from auv_env.views import recording

    if (where / outputs.TIMESERIES).exists():
        cols = outputs.read_timeseries(where)
        recording.write_run_recording(where, spec.run_id, spec.settings, cols)


def _live_stream(spec: Any, viewer: bool, url: str | None) -> Any:
    """The live Rerun stream `auv run --viewer` / `--connect URL` asks for, or None."""
    if not viewer and url is None:
        return None
    # rerun-sdk is heavy (about 0.8 s): loaded only to print or stream a recording
    from auv_env.views import recording

    try:
        return recording.live_stream(spec.settings, spec.run_id, spawn=viewer and url is None, url=url)
    except Exception as e:  # no viewer executable, a bad URL: say so, run anyway
        click.echo(f"warning: no live Rerun stream ({one_line(e)}); running without it", err=True)
        return None
