"""The ``auv`` command line: run scenarios, sweeps, list what exists, report results.

Verbs live in modules of their own and are registered here with one line each in
:data:`COMMANDS` (``"verb": "module:attribute"`` naming a ``click.Command``); a module is imported
only when its verb is used. To add a verb, write a ``click.Command`` in your module and add its
line.

Exit status: 0 success; 1 a run failed (its results are recorded); 2 invalid input (a scenario
error naming the file, key and value, a bad option, an unusable output folder or scheduler
address, a folder another sweep is writing into); 3 the Dask scheduler was lost mid-sweep (nothing
wrong recorded: run the command again); 130 interrupted (SIGINT), 143 terminated (SIGTERM).
Input errors print one line, never a traceback (``auv --debug ...`` shows one). The command never
prompts.
"""

from __future__ import annotations

import contextlib
import importlib
import pathlib
import sys
from typing import Any

import click

#: verb -> "module:attribute" of its click.Command; one line per verb
COMMANDS: dict[str, str] = {
    "run": "auv_env.cli:run_command",
    "sweep": "auv_env.cli:sweep_command",
    "list": "auv_env.cli:list_command",
    "report": "auv_env.cli:report_command",
    "render": "auv_env.cli_render:render_command",
    "assumptions": "auv_env.cli_assumptions:assumptions_command",
    "bound": "auv_env.cli_bound:bound_command",
    "leaderboard": "auv_env.cli_leaderboard:leaderboard_command",
}

EXIT_OK, EXIT_RUN_FAILED, EXIT_INPUT, EXIT_INFRASTRUCTURE, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


class InputError(Exception):
    """A user error found by the command line itself (one line; exit status 2)."""


class _LazyGroup(click.Group):
    """A group whose commands are imported on first use from :data:`COMMANDS`.

    It also turns input errors (:class:`ScenarioError`) into a message and exit status 2.
    """

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(COMMANDS)

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        target = COMMANDS.get(name)
        if target is None:
            return None
        module, _, attr = target.partition(":")
        cmd = getattr(importlib.import_module(module), attr)
        if not isinstance(cmd, click.Command):
            raise TypeError(f"{target} is not a click.Command")
        return cmd

    def invoke(self, ctx: click.Context) -> Any:
        from auv_env.batch import Interrupted, SchedulerLost, signals_raise
        from auv_env.cli import InputError as ModuleInputError  # this file may also run as __main__
        from auv_env.outputs import FolderBusyError
        from auv_env.scenario.errors import ScenarioError

        debug = bool(ctx.obj and ctx.obj.get("debug"))
        try:
            with signals_raise():  # SIGTERM too ends with a message and 143, while loading as well
                return super().invoke(ctx)
        except click.exceptions.NoArgsIsHelpError:
            raise
        except click.UsageError as e:  # a bad option or argument: one line, like every input error
            if debug:
                raise
            where = f" (see 'auv {e.ctx.info_name} --help')" if e.ctx is not None and e.ctx.parent else ""
            click.echo(f"error: {_one_line(e.format_message())}{where}", err=True)
            ctx.exit(EXIT_INPUT)
        except (ScenarioError, InputError, ModuleInputError, FolderBusyError) as e:
            if debug:
                raise
            click.echo(f"error: {e}", err=True)
            ctx.exit(EXIT_INPUT)
        except SchedulerLost as e:
            if debug:
                raise
            click.echo(
                f"error: {_one_line(e)}; complete runs are kept (run the same command again)", err=True
            )
            ctx.exit(EXIT_INFRASTRUCTURE)
        except (KeyboardInterrupt, Interrupted) as e:
            import signal

            signum = e.signum if isinstance(e, Interrupted) else signal.SIGINT
            what = "terminated (SIGTERM)" if signum == signal.SIGTERM else "interrupted (SIGINT)"
            click.echo(
                f"{what}; complete runs are kept, workers stopped (run the same command again to finish)",
                err=True,
            )
            ctx.exit(128 + int(signum))


@click.group(
    cls=_LazyGroup, context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100}
)
@click.option("--debug", is_flag=True, help="Show tracebacks for input errors.")
@click.version_option(package_name="auv-testbed", message="auv-testbed %(version)s")
@click.pass_context
def main(ctx: click.Context, debug: bool) -> None:
    """AUV testbed: REMUS 100 depth control in MuJoCo.

    \b
    Quick start:
      auv run scenarios/paper_case1.toml
      auv sweep scenarios/gain_sweep_atsmc.toml --workers 2
      auv report runs/paper_case1-<id>
    """  # noqa: D301 (\b, a backspace, is click's no-rewrap mark)
    ctx.ensure_object(dict)
    ctx.obj["debug"] = debug


# ------------------------------------------------------------------------------------------
# shared options

_set_option = click.option(
    "--set",
    "overrides",
    multiple=True,
    metavar="KEY=VALUE",
    help="Override a scenario key, type-checked like the file (repeatable), e.g. "
    "--set duration=2 --set controller.depth.k1=1.5 --set actuators.fin_limit=inf.",
)


def resolve_scenario(value: str | pathlib.Path) -> pathlib.Path:
    """A scenario argument: a file path, or the name of a shipped scenario (``paper_case1``).

    A path that exists, or one with a folder part, is used as it is (a missing file is reported by
    the loader); a bare ``NAME`` or ``NAME.toml`` that does not exist here is looked up in the
    shipped ``scenarios/`` folder (`auv list scenarios` prints where it is).

    Raises:
        ScenarioError: a bare name that is neither a file here nor a shipped scenario (with the
            closest shipped names).
    """
    import difflib

    from auv_env import paths
    from auv_env.scenario.errors import ScenarioError

    p = pathlib.Path(value)
    if p.exists() or p.parent != pathlib.Path("."):
        return p
    shipped = paths.scenarios_dir() / (p.name if p.suffix == ".toml" else f"{p.name}.toml")
    if shipped.is_file():
        return shipped
    names = sorted(f.stem for f in paths.scenarios_dir().glob("*.toml"))
    close = difflib.get_close_matches(p.stem, names, n=3)
    hint = f"; did you mean {', '.join(close)}?" if close else f" (shipped: {', '.join(names)})"
    raise ScenarioError(f"{value}: no such scenario file, nor a shipped scenario of that name{hint}")


def _scenario_path(ctx: click.Context, param: click.Parameter, value: str) -> pathlib.Path:
    return resolve_scenario(value)


def echo_notes(sc: Any) -> None:
    """Prints a scenario's notes (e.g. keys a ``--set`` dropped) on stderr."""
    for note in getattr(sc, "notes", ()):
        click.echo(f"note: {note}", err=True)


def _one_line(text: Any) -> str:
    """An error message on one line (a diverged state's array spans several)."""
    return " ".join(str(text).split())


def check_out_dir(out: pathlib.Path, option: str = "--out") -> pathlib.Path:
    """Creates the output folder if needed and checks that files can be written there.

    Raises:
        InputError: a file is there, it cannot be created, or it is not writable (one line).
    """
    import os
    import tempfile

    if out.exists() and not out.is_dir():
        raise InputError(f"{option} {out}: not a folder (a file of that name exists)")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"{option} {out}: cannot create the folder ({e.strerror or e})") from None
    try:
        fd, probe = tempfile.mkstemp(prefix=".probe.", suffix=".tmp", dir=out)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise InputError(f"{option} {out}: cannot write there ({e.strerror or e})") from None
    return out


def _print_warnings(settings_list: Any, source: str, timeout: float | None) -> None:
    from auv_env.scenario import cost

    worst = max(settings_list, key=cost.predicted_wall_time, default=None)
    if worst is not None:
        for w in cost.warnings(worst, source, timeout):
            click.echo(f"warning: {w}", err=True)


def _fmt_metric(name: str, value: Any) -> str:
    from auv_env.report import METRIC_UNITS

    unit = METRIC_UNITS.get(name, "")
    unit = f" {unit}" if unit and unit != "-" else ""
    if isinstance(value, float):
        return f"{name}={value:.4g}{unit}"
    if value is None:
        return f"{name}=-"
    return f"{name}={value}{unit}"


def _result_lines(s: dict[str, Any], where: pathlib.Path) -> list[str]:
    """What `auv run` prints: status, run id, verdict and headline metrics; the folder; what to look at next.

    The status says whether the run completed (``ok``) or the plant failed; the verdict (see
    :mod:`auv_env.verdict`) whether the vehicle stayed under control.
    """
    from auv_env import recording

    verdict = s.get("verdict") or ("controlled" if s["status"] == "ok" else "diverged")
    line = f"{s['status']}  {s['run_id']}  verdict={verdict}"
    if s["status"] == "ok":
        m = s.get("metrics", {})
        line += "  " + "  ".join(_fmt_metric(k, m[k]) for k in _HEADLINE if k in m)
        rtf = s.get("real_time_factor")
        if isinstance(rtf, float):
            line += f"  ({rtf:.0f}x real time)"
    else:
        at = s.get("failed_at")
        line += f"  at t = {at:.6g} s" if isinstance(at, float) else ""
        line += f": {_one_line(s.get('error'))}"
    look = f"look: auv report {where}"
    if (where / recording.RUN_FILE).exists():
        look += f"   or   rerun {where / recording.RUN_FILE}"
    else:
        look += "   (add --viewer to watch it live in Rerun)"
    return [line, f"results: {where}", look]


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
@click.argument("scenario", callback=_scenario_path)
@click.option(
    "--out",
    "out_dir",
    type=click.Path(path_type=pathlib.Path),
    default=None,
    help="Output folder; the run writes OUT/<run id>/ [default: runs/ under the current directory].",
)
@_set_option
@click.option(
    "--run-timeout",
    type=click.FloatRange(min=0, min_open=True),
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
    shipped scenario (`auv list scenarios`). An earlier result with the same id is replaced only
    when the new run completes. The printed line gives the status (ok: the run completed), the
    verdict (controlled, lost, surfaced or diverged) and the headline metrics with units. Exit
    status 1 if the run failed (diverged, NaN, raised or timed out: the reason is in
    summary.json), 2 for an invalid scenario.
    """
    from auv_env import batch, outputs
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
        _print_warnings([spec.settings], str(scenario), run_timeout)
    live = _live_stream(spec, viewer, connect_url)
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
    where = outputs.run_dir(out, spec.run_id)
    if quiet:
        click.echo(str(where))
    else:
        for line in _result_lines(s, where):
            click.echo(line)
    if live is not None:
        _finish_live(live, where)
    echo_notes(sc)  # after the result line, which stays the first line of the output
    if s["status"] != "ok":
        sys.exit(EXIT_RUN_FAILED)


def _finish_live(live: Any, where: pathlib.Path) -> None:
    """Sends the rest of the run to the live viewer; a viewer that went away is a warning, not an error."""
    from auv_env import outputs

    try:
        ts = where / outputs.TIMESERIES
        live.finish(outputs.read_timeseries(where) if ts.exists() else None)
        live.close()
    except Exception as e:  # the viewer did not start or closed: the results are on disk anyway
        click.echo(f"warning: the live Rerun stream failed ({_one_line(e)}); the results are complete",
                   err=True)


def _live_stream(spec: Any, viewer: bool, url: str | None) -> Any:
    """The live Rerun stream `auv run --viewer` / `--connect URL` asks for, or None."""
    if not viewer and url is None:
        return None
    from auv_env import recording

    try:
        return recording.live_stream(spec.settings, spec.run_id, spawn=viewer and url is None, url=url)
    except Exception as e:  # no viewer executable, a bad URL: say so, run anyway
        click.echo(f"warning: no live Rerun stream ({_one_line(e)}); running without it", err=True)
        return None


# ------------------------------------------------------------------------------------------
# sweep


@click.command("sweep")
@click.argument("scenario", callback=_scenario_path)
@click.option(
    "--workers",
    "-j",
    type=click.IntRange(min=1),
    default=None,
    help="Local worker processes [default: one per core]; 1 runs in this process.",
)
@click.option(
    "--scheduler",
    metavar="ADDRESS",
    default=None,
    help="Run on a Dask cluster (dask.distributed scheduler address, e.g. tcp://host:8786) "
    "instead of the local pool; its workers need this package installed.",
)
@click.option(
    "--out",
    "out_dir",
    type=click.Path(path_type=pathlib.Path),
    default=None,
    help="Output folder [default: runs/<scenario name>/ under the current directory].",
)
@_set_option
@click.option("--rerun-failed", is_flag=True, help="Run again the runs recorded as failed.")
@click.option(
    "--engine",
    type=click.Choice(["batch", "pool"]),
    default="batch",
    show_default=True,
    help="batch: each worker steps a batch of runs together (auv_env.engine; the pool engine if it "
    "is not installed); pool: one run at a time per worker.",
)
@click.option(
    "--batch-size",
    type=click.IntRange(min=1),
    default=None,
    help="Runs per batch [default: 64 for the batch engine, 1 for pool].",
)
@click.option(
    "--run-timeout",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    metavar="SECONDS",
    help="Wall-clock limit of each run [default: limits.run_timeout, or 60 s + 10x its predicted "
    "time]; a run past it is recorded as failed (timeout) and the sweep goes on.",
)
@click.option(
    "--retries",
    type=click.IntRange(min=0),
    default=2,
    show_default=True,
    help="Retries, alone on a fresh worker, of a run whose worker died (killed, crashed, out of "
    "memory) before it is recorded as the culprit.",
)
@click.option(
    "--max-runs",
    type=click.IntRange(min=1),
    default=100_000,
    show_default=True,
    help="Refuse a sweep of more runs (its size is computed before it is expanded).",
)
@click.option(
    "--progress/--no-progress",
    default=True,
    show_default=True,
    help="Progress bar on stderr (shown after a few seconds).",
)
@click.option(
    "--connect",
    "connect_url",
    metavar="URL",
    default=None,
    help="Send each finished run to a running Rerun viewer or server (e.g. rerun+http://127.0.0.1:9876/proxy).",
)
def sweep_command(
    scenario: pathlib.Path,
    workers: int | None,
    scheduler: str | None,
    out_dir: pathlib.Path | None,
    overrides: tuple[str, ...],
    rerun_failed: bool,
    engine: str,
    batch_size: int | None,
    run_timeout: float | None,
    retries: int,
    max_runs: int,
    progress: bool,
    connect_url: str | None = None,
) -> None:
    """Run every run of a scenario's [sweep] (grid and/or Monte Carlo draws).

    Each run writes OUT/<run id>/; OUT/summary.parquet gets one row per run (run_id, status,
    error, the swept values, every metric). Runs already complete in OUT are skipped, so an
    interrupted sweep (even killed) finishes when started again. Results are identical whatever
    the number of workers, the engine or the executor. A run past its wall-clock limit is recorded
    as failed (timeout); a run whose worker dies is retried alone on a fresh worker, and recorded as
    failed (the culprit) only if it kills its worker every time. SIGTERM or SIGINT stop every
    worker (exit 143 / 130); complete runs stay complete. Exit status 1 if any run failed (the
    others finish).
    """
    from auv_env import batch, outputs
    from auv_env.scenario import load_scenario
    from auv_env.scenario import sweep as sweep_lib

    sc = load_scenario(scenario, overrides)
    echo_notes(sc)
    n = sweep_lib.check_sweep_size(sc, max_runs)
    if scheduler is not None:
        try:
            batch.check_scheduler(scheduler)
        except ValueError as e:
            raise InputError(str(e)) from None
    out = out_dir if out_dir is not None else outputs.default_out_dir() / sc.name
    check_out_dir(out)
    specs = _expand_with_progress(sc, n, max_runs, progress)
    _print_warnings([s.settings for s in specs], str(scenario), run_timeout)
    where = (
        f"Dask scheduler {scheduler}" if scheduler else f"{workers or batch.default_workers()} local workers"
    )
    click.echo(f"{sc.name}: {len(specs)} runs on {where} -> {out}", err=True)
    report = batch.run_many(
        specs,
        out,
        workers=workers,
        scheduler=scheduler,
        progress=progress,
        rerun_failed=rerun_failed,
        engine=engine,
        batch_size=batch_size,
        run_timeout=run_timeout,
        retries=retries,
        on_done=_sender(out, connect_url),
    )
    for note in report.notes:
        click.echo(f"note: {note}", err=True)
    swept = list(sc.sweep["grid"]) + sorted(sc.sweep["random"]) if sc.sweep else []
    path = outputs.write_sweep_summary(out, report.summaries, swept)
    ok = len(report.summaries) - report.failed
    click.echo(
        f"{ok} ok, {report.failed} failed, {report.skipped} already complete ({report.wall_time_s:.1f} s)"
    )
    for s in report.summaries:
        if s["status"] != "ok":
            click.echo(f"failed  {s['run_id']}: {_one_line(s.get('error'))}", err=True)
    click.echo(f"summary: {path}")
    if report.failed:
        sys.exit(EXIT_RUN_FAILED)


def _expand_with_progress(sc: Any, n: int, max_runs: int, enabled: bool) -> list[Any]:
    """The sweep's runs; a large sweep says how large first and shows its expansion's progress."""
    from auv_env.scenario import sweep as sweep_lib

    if n < 2000:
        return sweep_lib.expand(sc, max_runs)
    click.echo(f"{sc.name}: expanding and validating {n} runs", err=True)
    if not enabled:
        return sweep_lib.expand(sc, max_runs)
    from tqdm import tqdm

    with tqdm(total=n, unit="run", desc="expanding", file=sys.stderr, delay=1.0, leave=False) as bar:
        return sweep_lib.expand(sc, max_runs, progress=lambda done, total: bar.update(done - bar.n))


def _sender(out: pathlib.Path, url: str | None) -> Any:
    """`auv sweep --connect URL`: a callback sending each finished run to the viewer (None without URL)."""
    if url is None:
        return None
    from auv_env import outputs, recording

    def send(summary: dict[str, Any]) -> None:
        d = outputs.run_dir(out, summary["run_id"])
        if not (d / outputs.TIMESERIES).exists():
            return
        try:
            cols = outputs.read_timeseries(d)
            recording.send_run(summary.get("settings", {}), summary["run_id"], cols, url)
        except Exception as e:  # the viewer went away: the sweep goes on
            click.echo(f"warning: could not send {summary['run_id']} to {url}: {_one_line(e)}", err=True)

    return send


# ------------------------------------------------------------------------------------------
# list


@click.command("list")
@click.argument("what", type=click.Choice(["controllers", "scenarios"]))
@click.option(
    "--dir",
    "directory",
    type=click.Path(file_okay=False, path_type=pathlib.Path),
    default=None,
    help="Folder of scenario files [default: the shipped scenarios/].",
)
def list_command(what: str, directory: pathlib.Path | None) -> None:
    """List the registered controllers or the scenario files (with where each file is).

    A shipped scenario runs by its name: `auv run paper_case1`.

    Controllers include third-party ones registered through the `auv_testbed.controllers` entry
    point; `name` is what a scenario's controller table takes.
    """
    if what == "controllers":
        from auv_env.scenario import controllers as ctl

        infos = ctl.registered()
        width = max((len(c.name) for c in infos), default=4)
        for c in infos:
            chans = ",".join(c.channels)
            click.echo(f"{c.name:<{width}}  {chans:<22}  {c.doc if c.error is None else c.error}")
        return
    from auv_env import paths
    from auv_env.scenario import ScenarioError, expand, load_scenario

    folder = directory if directory is not None else paths.scenarios_dir()
    files = sorted(folder.glob("*.toml"))
    width = max((len(f.stem) for f in files), default=4)
    for f in files:
        try:
            sc = load_scenario(f)
            n = len(expand(sc))
            desc = sc.settings.get("description", "")
            click.echo(f"{f.stem:<{width}}  {n:>4} run{'s' if n != 1 else ' '}  {desc}  [{f.resolve()}]")
        except ScenarioError as e:
            click.echo(f"{f.stem:<{width}}  invalid: {e.problems[0]}")


# ------------------------------------------------------------------------------------------
# report


@click.command("report")
@click.argument("directory", type=click.Path(exists=True, file_okay=False, path_type=pathlib.Path))
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=pathlib.Path),
    default=None,
    help="Where to write the report [default: DIRECTORY/report/].",
)
def report_command(directory: pathlib.Path, out_dir: pathlib.Path | None) -> None:
    """Figures (PNG) and a markdown metrics table for a run folder or a sweep folder.

    A run folder holds summary.json (and timeseries.parquet); a sweep folder holds run folders
    (and summary.parquet). Prints the path of the report's report.md.
    """
    from auv_env import report

    try:
        path = report.write_report(directory, out_dir)
    except report.ReportError as e:
        click.echo(f"error: {e}", err=True)
        sys.exit(EXIT_INPUT)
    except (OSError, ValueError) as e:  # a truncated or foreign file (pyarrow.ArrowInvalid is a ValueError)
        if click.get_current_context().find_root().obj.get("debug"):
            raise
        click.echo(f"error: {directory}: unreadable results: {_one_line(e)}", err=True)
        sys.exit(EXIT_INPUT)
    click.echo(f"report: {path}")


if __name__ == "__main__":
    main()
