"""``auv list``: the registered controllers, or the scenario files with their sizes."""

from __future__ import annotations

import pathlib

import click

from auv_env.core import paths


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
        # lazy verb: `auv --help` imports every verb module; this verb's machinery loads when it runs
        from auv_env.scenario import controllers as ctl

        infos = ctl.registered()
        width = max((len(c.name) for c in infos), default=4)
        for c in infos:
            chans = ",".join(c.channels)
            click.echo(f"{c.name:<{width}}  {chans:<22}  {c.doc if c.error is None else c.error}")
        return
    # lazy verb: `auv --help` imports every verb module; this verb's machinery loads when it runs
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
