"""``auv sweep``: every run of a scenario's ``[sweep]``, on local workers or a Dask cluster."""

from __future__ import annotations

import pathlib
import sys
from typing import Any

import click

from auv_env.cli.common import (
    EXIT_RUN_FAILED,
    SECONDS,
    InputError,
    check_out_dir,
    echo_notes,
    one_line,
    print_warnings,
    rerun_url,
    scenario_path,
    set_option,
)
from auv_env.runs import outputs
from auv_env.task import verdict as verdict_lib


@click.command("sweep")
@click.argument("scenario", callback=scenario_path)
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
@set_option
@click.option(
    "--runs",
    "draws",
    type=click.IntRange(min=1),
    default=None,
    metavar="N",
    help="Run the first N Monte Carlo draws per grid point [default: the file's sweep.runs]; they have "
    "the same values, seeds and run ids as the full sweep's first N (an error without [sweep.random]).",
)
@click.option("--rerun-failed", is_flag=True, help="Run again the runs recorded as failed.")
@click.option(
    "--engine",
    type=click.Choice(["batch", "pool"]),
    default="batch",
    show_default=True,
    help="batch: each worker steps a batch of runs together (auv_env.runs.engine; the pool engine if it "
    "is not installed); pool: one run at a time per worker.",
)
@click.option(
    "--batch-size",
    type=click.IntRange(min=1),
    default=None,
    help="Runs per batch [default: 256 for the batch engine, 1 for pool].",
)
@click.option(
    "--run-timeout",
    type=SECONDS,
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
    "--verify",
    is_flag=True,
    help="Check every complete run's files against their recorded sizes and SHA-256 before "
    "resuming (else the sweep's index.jsonl and a stat of each run's files decide); a damaged "
    "run is recomputed.",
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
    callback=rerun_url,
    help="Send each finished run to a running Rerun viewer or server (e.g. rerun+http://127.0.0.1:9876/proxy).",
)
def sweep_command(
    scenario: pathlib.Path,
    workers: int | None,
    scheduler: str | None,
    out_dir: pathlib.Path | None,
    overrides: tuple[str, ...],
    draws: int | None,
    rerun_failed: bool,
    engine: str,
    batch_size: int | None,
    run_timeout: float | None,
    retries: int,
    max_runs: int,
    progress: bool,
    connect_url: str | None = None,
    verify: bool = False,
) -> None:
    """Run every run of a scenario's [sweep] (grid and/or Monte Carlo draws).

    Each run writes OUT/<run id>/; OUT/summary.parquet gets one row per run (run_id, status,
    error, the swept values, every metric). Runs already complete in OUT are skipped, so an
    interrupted sweep (even killed) finishes when started again. Results are identical whatever
    the number of workers, the engine or the executor. A run past its wall-clock limit is recorded
    as failed (timeout); a run whose worker dies is retried alone on a fresh worker, and recorded as
    failed (the culprit) only if it kills its worker every time. SIGTERM or SIGINT stop every
    worker (exit 143 / 130); complete runs stay complete. Exit status 1 if any run failed (the
    others finish). The closing line counts the verdicts (controlled, lost, surfaced, diverged) and
    the failures; the exit status is about failures only.
    """
    # lazy verb: `auv --help` imports every verb module; the run machinery loads when this verb runs
    from auv_env.runs import batch
    from auv_env.runs.frozen_heap import frozen_heap
    from auv_env.scenario import load_scenario
    from auv_env.scenario import sweep as sweep_lib

    # what this process holds from here (the modules, each run's settings, then its summary) out of
    # the cyclic collector's full traversals until the sweep is written (auv_env.runs.frozen_heap)
    with frozen_heap():
        sc = load_scenario(scenario, overrides)
        if draws is not None:
            sc = sweep_lib.first_draws(sc, draws)
        echo_notes(sc)
        n = sweep_lib.check_sweep_size(sc, max_runs)
        if scheduler is not None:
            try:
                batch.check_scheduler(scheduler)
            except ValueError as e:
                raise InputError(str(e)) from None
        out = out_dir if out_dir is not None else outputs.default_out_dir() / sc.name
        specs = _expand_with_progress(sc, n, max_runs, progress)
        check_out_dir(out)  # after the runs are validated: a refused sweep leaves no folder behind
        print_warnings([s.settings for s in specs], str(scenario), run_timeout)
        where = (
            f"Dask scheduler {scheduler}"
            if scheduler
            else f"{workers or batch.default_workers()} local workers"
        )
        click.echo(f"{sc.name}: {len(specs)} runs on {where} -> {out}", err=True)
        changed = sweep_lib.command_line_overrides(sc)
        if changed:
            click.echo("overridden on the command line: " + "; ".join(changed.values()), err=True)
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
            verify=verify,
        )
        for note in report.notes:
            click.echo(f"note: {note}", err=True)
        swept = list(sc.sweep["grid"]) + sorted(sc.sweep["random"]) if sc.sweep else []
        path = outputs.write_sweep_summary(out, report.summaries, swept)
        verdicts = [verdict_lib.of_summary(s) for s in report.summaries]
        click.echo(
            f"{len(report.summaries)} runs: {verdict_lib.counts_text(verdicts, report.failed)} "
            f"({report.skipped} already complete, {report.wall_time_s:.1f} s)"
        )
        for s in report.summaries:
            if s["status"] != "ok":
                click.echo(f"failed  {s['run_id']}: {one_line(s.get('error'))}", err=True)
        click.echo(f"summary: {path}")
        if report.failed:
            sys.exit(EXIT_RUN_FAILED)


def _expand_with_progress(sc: Any, n: int, max_runs: int, enabled: bool) -> list[Any]:
    """The sweep's runs; a large sweep says how large first and shows its expansion's progress."""
    # lazy verb: `auv --help` imports every verb module; this verb's machinery loads when it runs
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
    # rerun-sdk is heavy (about 0.8 s): loaded only to stream a recording
    from auv_env.views import recording

    def send(summary: dict[str, Any]) -> None:
        d = outputs.run_dir(out, summary["run_id"])
        if not (d / outputs.TIMESERIES).exists():
            return
        try:
            cols = outputs.read_timeseries(d)
            settings = (outputs.read_summary(d) or {}).get("settings", {})
            recording.send_run(settings, summary["run_id"], cols, url)
        except Exception as e:  # the viewer went away: the sweep goes on
            click.echo(f"warning: could not send {summary['run_id']} to {url}: {one_line(e)}", err=True)

    return send
