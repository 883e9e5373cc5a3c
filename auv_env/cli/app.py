"""The ``auv`` command: its verbs, looked up lazily, and how errors end (one line, an exit status).

Verbs live in modules of their own (:mod:`auv_env.cli`'s map) and are registered here with one line
each in :data:`COMMANDS` (``"verb": "module:attribute"`` naming a ``click.Command``); a module is
imported only when its verb is used. To add a verb, write a ``click.Command`` in a module and add
its line.

Exit status: 0 success; 1 a run failed (its results are recorded); 2 invalid input (a scenario
error naming the file, key and value, a bad option, an unusable output folder or scheduler
address, a folder another sweep is writing into); 3 the infrastructure failed: the Dask scheduler
was lost mid-sweep, or a file could not be written (disk full, read-only or failing disk, quota);
nothing wrong is recorded for any run and complete runs are kept: run the same command again;
130 interrupted (SIGINT), 143 terminated (SIGTERM).
Input errors print one line, never a traceback (``auv --debug ...`` shows one). The command never
prompts.
"""

from __future__ import annotations

import errno
import signal
from typing import Any

import click

from auv_env.cli.common import EXIT_INFRASTRUCTURE, EXIT_INPUT, InputError, one_line
from auv_env.core.registry import load_target
from auv_env.runs.interrupts import Interrupted, SchedulerLost, WriteFailed, signals_raise
from auv_env.runs.outputs import FolderBusyError
from auv_env.scenario.errors import ScenarioError

#: OSErrors that are the disk's failure, whatever the verb was writing: exit status 3
_DISK_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EIO})

#: verb -> "module:attribute" of its click.Command; one line per verb
COMMANDS: dict[str, str] = {
    "run": "auv_env.cli.run:run_command",
    "sweep": "auv_env.cli.sweep:sweep_command",
    "list": "auv_env.cli.listing:list_command",
    "report": "auv_env.cli.report:report_command",
    "render": "auv_env.cli.render:render_command",
    "assumptions": "auv_env.cli.assumptions:assumptions_command",
    "bound": "auv_env.cli.bound:bound_command",
    "leaderboard": "auv_env.cli.leaderboard:leaderboard_command",
    "tune": "auv_env.cli.tune:tune_command",
}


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
        cmd = load_target(target)
        if not isinstance(cmd, click.Command):
            raise TypeError(f"{target} is not a click.Command")
        return cmd

    def invoke(self, ctx: click.Context) -> Any:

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
            click.echo(f"error: {one_line(e.format_message())}{where}", err=True)
            ctx.exit(EXIT_INPUT)
        except (ScenarioError, InputError, FolderBusyError) as e:
            if debug:
                raise
            click.echo(f"error: {e}", err=True)
            ctx.exit(EXIT_INPUT)
        except SchedulerLost as e:
            if debug:
                raise
            click.echo(f"error: {one_line(e)}; complete runs are kept (run the same command again)", err=True)
            ctx.exit(EXIT_INFRASTRUCTURE)
        except WriteFailed as e:
            if debug:
                raise
            click.echo(f"error: {one_line(e)}", err=True)
            ctx.exit(EXIT_INFRASTRUCTURE)
        except OSError as e:  # a write any verb makes (a page, a figure, summary.parquet) on a full disk
            if debug or e.errno not in _DISK_ERRNOS:
                raise
            where = f"{e.filename}: " if e.filename else ""
            click.echo(
                f"error: {where}{e.strerror or e}; nothing more was written (free space, then run the "
                "same command again)",
                err=True,
            )
            ctx.exit(EXIT_INFRASTRUCTURE)
        except (KeyboardInterrupt, Interrupted) as e:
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
