"""``auv report``: figures and a metrics table for a run folder or a sweep folder."""

from __future__ import annotations

import pathlib
import sys

import click

from auv_env.cli.common import EXIT_INPUT, check_out_dir, one_line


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
    # lazy verb: `auv --help` imports every verb module; this verb's machinery loads when it runs (matplotlib)
    from auv_env.analysis import report

    if out_dir is not None:  # one that cannot be written is the option's fault, not the results'
        check_out_dir(out_dir)
    try:
        path = report.write_report(directory, out_dir)
    except report.ReportError as e:
        click.echo(f"error: {e}", err=True)
        sys.exit(EXIT_INPUT)
    except (OSError, ValueError) as e:  # a truncated or foreign file (pyarrow.ArrowInvalid is a ValueError)
        if click.get_current_context().find_root().obj.get("debug"):
            raise
        click.echo(f"error: {directory}: unreadable results: {one_line(e)}", err=True)
        sys.exit(EXIT_INPUT)
    click.echo(f"report: {path}")
