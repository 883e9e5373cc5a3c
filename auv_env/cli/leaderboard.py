"""``auv leaderboard``: the depth controllers on the benchmark set against the bound.

See :mod:`auv_env.analysis.leaderboard`. Registered in :data:`auv_env.cli.COMMANDS` as
``"leaderboard": "auv_env.cli.leaderboard:leaderboard_command"``.
"""

from __future__ import annotations

import sys

import click


@click.command(
    "leaderboard",
    context_settings={"ignore_unknown_options": True, "allow_extra_args": True, "help_option_names": []},
    add_help_option=False,
)
@click.argument("args", nargs=-1, type=click.UNPROCESSED)
def leaderboard_command(args: tuple[str, ...]) -> None:
    """Run the leaderboard (docs/leaderboard.md); --add NAME adds one controller's rows. See --help."""
    # lazy verb: `auv --help` imports every verb module; this verb's machinery loads when it runs
    from auv_env.analysis import leaderboard

    sys.exit(leaderboard.main(list(args)))
