"""``auv bound``: the best achievable depth tracking of a scenario (:mod:`auv_env.analysis.bound`).

Registered in :data:`auv_env.cli.COMMANDS` as ``"bound": "auv_env.cli.bound:bound_command"``.
"""

from __future__ import annotations

import pathlib
import sys

import click

from auv_env.cli.common import Number, check_out_dir


@click.command("bound")
@click.argument("scenario", type=click.Path(path_type=pathlib.Path))
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=pathlib.Path),
    default=None,
    help="Where to write bound.json, trajectory.parquet, samples.parquet and bound.png "
    "[default: bounds/<scenario name>/].",
)
@click.option(
    "--set",
    "overrides",
    multiple=True,
    metavar="KEY=VALUE",
    help="Override a scenario key, as for auv run (repeatable).",
)
@click.option(
    "--interval",
    type=Number(min=0.0, min_open=True),
    default=0.1,
    show_default=True,
    help="Shooting interval [s].",
)
@click.option(
    "--fin-rate-weight",
    type=Number(min=0.0),
    default=1e-3,
    show_default=True,
    help="Weight on the integral of the squared fin rate [m^2 s^2/rad^2].",
)
@click.option(
    "--tol",
    type=Number(min=0.0, min_open=True),
    default=1e-8,
    show_default=True,
    help="IPOPT tolerance.",
)
@click.option(
    "--thrust",
    type=click.Choice(["free", "nominal"]),
    default="free",
    show_default=True,
    help="free: any thrust history within the limits; nominal: held at X_prop (the fin alone).",
)
def bound_command(
    scenario: pathlib.Path,
    out_dir: pathlib.Path | None,
    overrides: tuple[str, ...],
    interval: float,
    fin_rate_weight: float,
    tol: float,
    thrust: str,
) -> None:
    """The clairvoyant optimum of the depth-tracking cost of SCENARIO (a lower bound).

    Minimizes the integral of the squared depth error over t >= 10 s (plus a small weight on fin
    motion) over every stern-plane and thrust history within the scenario's limits, the disturbance
    known in advance, on the vertical-plane model of the scenario's plant (CasADi, IPOPT, direct
    multiple shooting over the whole run). Prints the RMS depth error and where the results are.
    Exit status 1 if IPOPT does not converge (the results are still written).
    """
    # lazy verb: `auv --help` imports every verb module; this verb's machinery loads when it runs (CasADi)
    from auv_env.analysis import bound
    from auv_env.scenario.load import load_scenario

    sc = load_scenario(scenario, overrides)
    out = out_dir if out_dir is not None else pathlib.Path("bounds") / str(sc.settings["name"])
    check_out_dir(out)  # before the solve: its results are never lost to an unusable folder
    try:
        options = bound.BoundOptions(
            interval=interval, fin_rate_weight=fin_rate_weight, tol=tol, thrust=thrust
        )
        result = bound.compute_bound(sc.settings, options)
    except ValueError as e:
        click.echo(f"error: {scenario}: {e}", err=True)
        sys.exit(2)
    path = bound.write_bound(result, out)
    m = result.metrics
    click.echo(
        f"bound {result.scenario}: rms_depth_error={m['rms_depth_error']:.4g} m "
        f"max_depth_error={m['max_depth_error']:.4g} m cost={result.cost:.4g} m^2 s "
        f"ipopt={result.solver['status']} ({result.solver['iterations']} iterations)"
    )
    click.echo(f"results: {path.parent}")
    if not result.solver["success"]:
        sys.exit(1)
