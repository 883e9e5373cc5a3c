"""What the verbs share: the ``--set`` option, scenario arguments, output folders, one-line errors."""

from __future__ import annotations

import math
import os
import pathlib
import tempfile
from typing import Any

import click

from auv_env.scenario import cost
from auv_env.scenario.load import find_scenario

EXIT_OK, EXIT_RUN_FAILED, EXIT_INPUT, EXIT_INFRASTRUCTURE, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


class InputError(Exception):
    """A user error found by the command line itself (one line; exit status 2)."""


class Seconds(click.FloatRange):
    """A time limit option [s]: a number > 0 (``inf`` allowed), never NaN."""

    name = "seconds"

    def __init__(self) -> None:
        super().__init__(min=0, min_open=True)

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        """The value as a float; NaN is refused like any other value out of range."""
        out = super().convert(value, param, ctx)
        if out != out:  # NaN compares unequal to itself and passes every range check
            self.fail(f"{value!r} is not a number of seconds (NaN); give a number > 0, or inf", param, ctx)
        return out


#: the type of every wall-clock limit option (``--run-timeout``)
SECONDS = Seconds()


class Number(click.FloatRange):
    """A finite number option in a range: NaN and the infinities are refused in one line."""

    name = "number"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        """The value as a float, finite and in range."""
        out = super().convert(value, param, ctx)
        if not math.isfinite(out):  # NaN passes every range check; inf passes a range with no bound
            self.fail(f"{value!r} is not a finite number", param, ctx)
        return out


set_option = click.option(
    "--set",
    "overrides",
    multiple=True,
    metavar="KEY=VALUE",
    help="Override a scenario key, type-checked like the file (repeatable), e.g. "
    "--set duration=2 --set controller.depth.k1=1.5 --set actuators.fin_limit=inf.",
)


#: the address schemes a Rerun viewer or server takes (``--connect``)
RERUN_SCHEMES = ("rerun://", "rerun+http://", "rerun+https://")


def rerun_url(ctx: click.Context, param: click.Parameter, value: str | None) -> str | None:
    """The click callback of ``--connect URL``: a Rerun address, checked before anything runs."""
    if value is not None and not value.startswith(RERUN_SCHEMES):
        raise click.BadParameter(
            f"{value!r} is not a Rerun address; expected e.g. rerun+http://127.0.0.1:9876/proxy "
            f"(schemes {', '.join(RERUN_SCHEMES)})"
        )
    return value


def resolve_scenario(value: str | pathlib.Path) -> pathlib.Path:
    """A scenario argument: a file path, or a shipped scenario's name (see ``find_scenario``)."""
    return find_scenario(value)


def scenario_path(ctx: click.Context, param: click.Parameter, value: str) -> pathlib.Path:
    """The click callback of a SCENARIO argument: a file, or a shipped scenario's name."""
    return resolve_scenario(value)


def echo_notes(sc: Any) -> None:
    """Prints a scenario's notes (e.g. keys a ``--set`` dropped) on stderr."""
    for note in getattr(sc, "notes", ()):
        click.echo(f"note: {note}", err=True)


def one_line(text: Any) -> str:
    """An error message on one line (a diverged state's array spans several)."""
    return " ".join(str(text).split())


def check_out_dir(out: pathlib.Path, option: str = "--out") -> pathlib.Path:
    """Creates the output folder if needed and checks that files can be written there.

    Raises:
        InputError: a file is there, it cannot be created, or it is not writable (one line).
    """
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


def print_warnings(settings_list: Any, source: str, timeout: float | None) -> None:
    """Prints the cost warnings of the costliest of the runs (predicted wall time against the limit)."""
    worst = max(settings_list, key=cost.predicted_wall_time, default=None)
    if worst is not None:
        for w in cost.warnings(worst, source, timeout):
            click.echo(f"warning: {w}", err=True)
