"""``auv assumptions``: the paper's simplifying assumptions measured on a run, as a markdown report.

Registered in :data:`auv_env.cli.COMMANDS` as
``"assumptions": "auv_env.cli.assumptions:assumptions_command"``.
"""

from __future__ import annotations

import pathlib
import sys

import click


def _threshold(ctx: click.Context, param: click.Parameter, values: tuple[str, ...]) -> dict[str, float]:
    out = {}
    for v in values:
        key, sep, num = v.partition("=")
        try:
            if not sep:
                raise ValueError
            out[key.strip()] = float(num)
        except ValueError:
            raise click.BadParameter(f"{v!r} is not NAME=NUMBER", param_hint="--threshold") from None
    return out


@click.command("assumptions")
@click.argument("run_dir", type=click.Path(exists=True, file_okay=False, path_type=pathlib.Path))
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=pathlib.Path),
    default=None,
    help="Where to write assumptions.md, its PNGs and assumptions.json [default: RUN_DIR/assumptions/].",
)
@click.option(
    "--compare",
    "compare",
    type=click.Path(exists=True, file_okay=False, path_type=pathlib.Path),
    default=None,
    help="A second run folder of the same scenario (e.g. on the other plant): its "
    "assumptions too, overlays of depth, pitch, fin and the estimates, and a metrics table.",
)
@click.option(
    "--fraction",
    type=click.FloatRange(min=0.0, min_open=True, max=1.0),
    default=0.1,
    show_default=True,
    help="A neglected term counts as small below this fraction of the scale it competes with "
    "(the reference's peak depth rate, the fin's pitch authority, ...).",
)
@click.option(
    "--threshold",
    "thresholds",
    multiple=True,
    metavar="NAME=VALUE",
    callback=_threshold,
    help="Override one threshold (repeatable): w [m/s], w_dot [m/s^2], u [m/s], D1 [m/s], "
    "depth_rate [m/s], pitch_residual [N m], roll [rad], fins [fraction of samples], "
    "ndo [fraction of RMS(D_out)].",
)
def assumptions_command(
    run_dir: pathlib.Path,
    out_dir: pathlib.Path | None,
    compare: pathlib.Path | None,
    fraction: float,
    thresholds: dict[str, float],
) -> None:
    """Measure the paper's simplifying assumptions on a run: a markdown report with PNG figures.

    For each assumption (w = 0, w' = 0, u = U_c, D_1 small, eq. 2's depth kinematics and pitch
    dynamics, no roll, unbounded fins, the NDO's estimate): its size (max and RMS over the whole run,
    t >= 10 s, 20 <= t < 40 s and t >= 60 s), a threshold with its justification, whether it holds
    and when it first fails. Prints the path of assumptions.md.
    """
    # lazy verb: `auv --help` imports every verb module; this verb's machinery loads when it runs
    from auv_env.analysis import assumptions

    try:
        path = assumptions.write_report(
            run_dir, out_dir, compare=compare, fraction=fraction, thresholds=thresholds
        )
    except assumptions.AssumptionsError as e:
        click.echo(f"error: {e}", err=True)
        sys.exit(2)
    except KeyError as e:
        click.echo(f"error: {e.args[0]}", err=True)
        sys.exit(2)
    click.echo(f"report: {path}")
