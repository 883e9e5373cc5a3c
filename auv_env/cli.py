"""The ``auv`` command line: run scenarios, sweeps, list what exists, report results.

Verbs live in modules of their own and are registered here with one line each in
:data:`COMMANDS` (``"verb": "module:attribute"`` naming a ``click.Command``); a module is imported
only when its verb is used. To add a verb, write a ``click.Command`` in your module and add its
line.

Exit status: 0 success; 1 a run failed (its results are recorded); 2 invalid input (a scenario
error naming the file, key and value, or a bad option); 130 interrupted. Input errors print a
message, never a traceback (``auv --debug ...`` shows one). The command never prompts.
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

EXIT_OK, EXIT_RUN_FAILED, EXIT_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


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
        from auv_env.scenario.errors import ScenarioError

        try:
            return super().invoke(ctx)
        except ScenarioError as e:
            if ctx.obj and ctx.obj.get("debug"):
                raise
            click.echo(f"error: {e}", err=True)
            ctx.exit(EXIT_INPUT)
        except KeyboardInterrupt:
            click.echo(
                "interrupted; completed runs are kept (run the same command again to finish)", err=True
            )
            ctx.exit(EXIT_INTERRUPTED)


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


def _scenario_path(ctx: click.Context, param: click.Parameter, value: str) -> pathlib.Path:
    return pathlib.Path(value)


def _one_line(text: Any) -> str:
    """An error message on one line (a diverged state's array spans several)."""
    return " ".join(str(text).split())


def _fmt_metric(name: str, value: Any) -> str:
    if isinstance(value, float):
        return f"{name}={value:.4g}"
    return f"{name}={value}"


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
@click.argument("scenario", type=click.Path(dir_okay=False, path_type=pathlib.Path))
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=pathlib.Path),
    default=None,
    help="Output folder; the run writes OUT/<run id>/ [default: runs/ under the current directory].",
)
@_set_option
@click.option("--quiet", "-q", is_flag=True, help="Print only the results folder.")
def run_command(
    scenario: pathlib.Path, out_dir: pathlib.Path | None, overrides: tuple[str, ...], quiet: bool
) -> None:
    """Run one scenario and write its results.

    Writes OUT/<run id>/timeseries.parquet and summary.json, and prints where they are. A run id
    is the scenario name and a hash of its resolved settings. A scenario with a [sweep] table runs
    its base settings once (use `auv sweep` for all its runs). Exit status 1 if the run failed
    (diverged, NaN or raised: the reason is in summary.json), 2 for an invalid scenario.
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
    # a single run always runs (and replaces an earlier result with the same id)
    summary_path = outputs.run_dir(out, spec.run_id) / outputs.SUMMARY
    if summary_path.exists():
        summary_path.unlink()
    with _run_progress_bar(enabled=not quiet) as on_progress:
        report = batch.run_many([spec], out, workers=1, progress=False, run_progress=on_progress)
    s = report.summaries[0]
    where = outputs.run_dir(out, spec.run_id)
    if quiet:
        click.echo(str(where))
    else:
        line = f"{s['status']}  {spec.run_id}"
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
        click.echo(line)
        click.echo(f"results: {where}")
    if s["status"] != "ok":
        sys.exit(EXIT_RUN_FAILED)


# ------------------------------------------------------------------------------------------
# sweep


@click.command("sweep")
@click.argument("scenario", type=click.Path(dir_okay=False, path_type=pathlib.Path))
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
    type=click.Path(file_okay=False, path_type=pathlib.Path),
    default=None,
    help="Output folder [default: runs/<scenario name>/ under the current directory].",
)
@_set_option
@click.option("--rerun-failed", is_flag=True, help="Run again the runs recorded as failed.")
@click.option(
    "--progress/--no-progress",
    default=True,
    show_default=True,
    help="Progress bar on stderr (shown after a few seconds).",
)
def sweep_command(
    scenario: pathlib.Path,
    workers: int | None,
    scheduler: str | None,
    out_dir: pathlib.Path | None,
    overrides: tuple[str, ...],
    rerun_failed: bool,
    progress: bool,
) -> None:
    """Run every run of a scenario's [sweep] (grid and/or Monte Carlo draws).

    Each run writes OUT/<run id>/; OUT/summary.parquet gets one row per run (run_id, status,
    error, the swept values, every metric). Runs already complete in OUT are skipped, so an
    interrupted sweep (even killed) finishes when started again. Results are identical whatever
    the number of workers or the executor. Exit status 1 if any run failed (the others finish).
    """
    from auv_env import batch, outputs
    from auv_env.scenario import expand, load_scenario

    sc = load_scenario(scenario, overrides)
    specs = expand(sc)
    out = out_dir if out_dir is not None else outputs.default_out_dir() / sc.name
    where = (
        f"Dask scheduler {scheduler}" if scheduler else f"{workers or batch.default_workers()} local workers"
    )
    click.echo(f"{sc.name}: {len(specs)} runs on {where} -> {out}", err=True)
    report = batch.run_many(
        specs, out, workers=workers, scheduler=scheduler, progress=progress, rerun_failed=rerun_failed
    )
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
    """List the registered controllers or the scenario files.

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
            click.echo(f"{f.stem:<{width}}  {n:>4} run{'s' if n != 1 else ' '}  {desc}")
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
    click.echo(f"report: {path}")


if __name__ == "__main__":
    main()
