"""``auv tune``: a controller's numeric settings searched with CMA-ES over a scenario's runs."""

from __future__ import annotations

import json
import pathlib

import click

from auv_env.cli.common import InputError, check_out_dir, set_option
from auv_env.runs import outputs


def _range(text: str | None, what: str) -> tuple[int, int] | None:
    """``START:STOP`` -> (start, stop); None stays None."""
    if text is None:
        return None
    a, sep, b = text.partition(":")
    try:
        if not sep:
            raise ValueError
        return int(a), int(b)
    except ValueError:
        raise InputError(f"{what} {text!r}: expected START:STOP (draw indices, STOP excluded)") from None


@click.command("tune")
@click.argument("scenario")
@click.option(
    "--controller",
    default=None,
    metavar="NAME",
    help="Fly this registered controller (a third-party one included) in the depth slot, from its "
    "defaults [default: the scenario's own controller, with the scenario's settings].",
)
@click.option(
    "--param",
    "params",
    multiple=True,
    metavar="KEY=LOW:HIGH[:log]",
    help="A searched setting and its range (repeatable); KEY is the controller's setting "
    "(kp_z) or a full scenario key (controller.depth.kp_z); ':log' searches log(value).",
)
@click.option(
    "--draws",
    default=None,
    metavar="START:STOP",
    help="The sweep's draws that tune [default: 16:32 for a Monte Carlo, 0:1 for a single run].",
)
@click.option(
    "--evaluate",
    "eval_draws",
    default=None,
    metavar="START:STOP",
    help="After tuning, fly the best and the starting settings on these draws, kept apart from the "
    "tuning draws [default: 0:16 for a Monte Carlo (the leaderboard's), none for a single run].",
)
@click.option(
    "--popsize", type=click.IntRange(min=2), default=8, show_default=True, help="Candidates per generation."
)
@click.option("--generations", type=click.IntRange(min=1), default=10, show_default=True, help="Generations.")
@click.option(
    "--sigma0",
    type=click.FloatRange(min=0, max=1, min_open=True),
    default=0.25,
    show_default=True,
    help="CMA-ES's initial step, as a fraction of each range.",
)
@click.option("--seed", type=int, default=1, show_default=True, help="CMA-ES's seed (its samples only).")
@click.option(
    "--metric",
    default="rms_depth_error",
    show_default=True,
    help="The run metric averaged by the objective (rms_depth_error: RMS depth error over t >= 10 s [m]).",
)
@click.option(
    "--penalty",
    type=click.FloatRange(min=0),
    default=1.0,
    show_default=True,
    help="Added to the objective for every run whose verdict is not 'controlled' (the metric's unit).",
)
@click.option(
    "--out",
    "out_dir",
    type=click.Path(path_type=pathlib.Path),
    default=None,
    help="Output folder [default: runs/tune-<scenario>-<controller>/]; run the same command again "
    "to resume an interrupted tuning.",
)
@set_option
@click.option(
    "--workers",
    "-j",
    type=click.IntRange(min=1),
    default=None,
    help="Local worker processes [default: one per core].",
)
@click.option("--scheduler", metavar="ADDRESS", default=None, help="Fly the runs on a Dask cluster instead.")
def tune_command(
    scenario: str,
    controller: str | None,
    params: tuple[str, ...],
    draws: str | None,
    eval_draws: str | None,
    popsize: int,
    generations: int,
    sigma0: float,
    seed: int,
    metric: str,
    penalty: float,
    out_dir: pathlib.Path | None,
    overrides: tuple[str, ...],
    workers: int | None,
    scheduler: str | None,
) -> None:
    """Tune a controller's numeric settings with CMA-ES over SCENARIO's runs.

    Each generation's candidates x draws fly as one batch on the batch engine. The objective
    (smaller is better): the mean over the runs of --metric (a failed run counts 5) plus --penalty
    for every run that is not 'controlled'. Writes OUT/best.toml (the best settings as a TOML
    table to paste into a scenario), OUT/history.parquet (one row per candidate),
    OUT/convergence.png and OUT/evaluation.json. Example:

    \b
      auv tune monte_carlo_disturbance --controller pid_depth \\
        --param kp_z=0.05:2:log --param kp_theta=0.5:8:log --popsize 6 --generations 5
    """  # noqa: D301 (\b, a backspace, is click's no-rewrap mark)
    # lazy verb: the search and the run machinery load when this verb runs
    from auv_env.analysis import tune as tune_lib
    from auv_env.scenario.load import find_scenario, load_scenario

    sc = load_scenario(find_scenario(scenario), overrides)
    single = sc.sweep is None
    tdraws = _range(draws, "--draws") or ((0, 1) if single else tune_lib.DEFAULT_TUNING_DRAWS)
    edraws = _range(eval_draws, "--evaluate") or (None if single else tune_lib.DEFAULT_EVALUATION_DRAWS)
    try:
        slot = tune_lib.slot_of(sc.settings)
        setup = tune_lib.TuneSetup(
            scenario=scenario,
            params=tuple(tune_lib.Param.parse(p, slot) for p in params),
            controller=controller,
            overrides=tuple(overrides),
            draws=tdraws,
            popsize=popsize,
            generations=generations,
            sigma0=sigma0,
            seed=seed,
            objective=tune_lib.Objective(metric=metric, penalty=penalty),
        )
        if controller is not None:
            tune_lib.controller_overrides(slot, controller)
        for table in ("grid", "random"):  # the sweep would replace a tuned value in every run
            swept = (sc.sweep or {}).get(table) or {}
            for p in setup.params:
                if p.key in swept:
                    raise tune_lib.TuneError(
                        f"--param {p.key}: swept by sweep.{table} of {sc.name}; tune a setting the "
                        "sweep does not set (or remove it from the sweep table)"
                    )
        start = tune_lib.scenario_values(setup)
        if edraws is not None and edraws[0] < tdraws[1] and tdraws[0] < edraws[1]:
            raise tune_lib.TuneError(
                f"--evaluate {edraws[0]}:{edraws[1]}: overlaps the tuning draws {tdraws[0]}:{tdraws[1]}; "
                "keep them apart"
            )
        name = controller or "scenario"
        out = out_dir if out_dir is not None else outputs.default_out_dir() / f"tune-{sc.name}-{name}"
        check_out_dir(out)
        a, b = tdraws
        click.echo(
            f"tuning {', '.join(p.key for p in setup.params)} of {sc.name} over draws {a}-{b - 1} "
            f"({b - a} runs a candidate, {popsize} candidates a generation, {generations} generations); "
            f"objective: {setup.objective.describe()}; into {out}",
            err=True,
        )
        result = tune_lib.tune(
            setup, out, progress=lambda line: click.echo(line, err=True), workers=workers, scheduler=scheduler
        )
        click.echo(
            tune_lib.best_table(
                setup, {**result.best, "score": result.score, "generation": result.generation}
            )
        )
        if edraws is not None:
            ev = {}
            for label, values in (
                ("start", dict(zip((p.key for p in setup.params), start))),
                ("best", result.best),
            ):
                r = tune_lib.evaluate_settings(
                    setup, values, edraws, out / "evaluation" / label, workers=workers, scheduler=scheduler
                )
                ev[label] = {"settings": values, **r}
                click.echo(
                    f"evaluation draws {edraws[0]}-{edraws[1] - 1}, {label}: score {r['score']:.4g}, "
                    f"mean {metric} {r['mean']:.4g}, verdicts {json.dumps(r['counts'], sort_keys=True)}",
                    err=True,
                )
            (out / "evaluation.json").write_text(json.dumps(ev, indent=1) + "\n")
    except tune_lib.TuneError as e:
        raise InputError(str(e)) from None
