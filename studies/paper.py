"""The paper's simulations (Chen et al. 2016, Section 4) reproduced on the reduced plant.

The cases are the shipped scenario files: Case 1 ``scenarios/paper_case1.toml`` (``atsmc_ndo``
with the paper's parameters), Case 2 ``paper_case2_smc.toml`` (the traditional ``smc``) and
``paper_case2_no_integral.toml`` (``atsmc_ndo`` with K_Omega1 = 0): ``reduced3``, z(0) = 4 m,
theta(0) = q(0) = 0, z_d = 5 + 1.5 sin(pi t / 10) m, U_c = 1.54 m/s, the paper's D_out in
20 <= t < 40 s, unlimited fins, 100 s. Runs outside the paper are the same files with ``--set``
style overrides (:data:`PID_CASE`, :data:`LIMITED_CASES`: the fin limit read from the vehicle).

Writes PNGs equivalent to the paper's Figs. 3-11 and a markdown metrics table::

    python -m studies.paper docs/paper
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import pathlib
from collections.abc import Mapping, Sequence
from typing import Any

from auv_env.core import paths
from auv_env.core.vehicle import load_vehicle_params
from auv_env.loop.runner import RunResult
from studies import markdown, paper_figures

#: the vehicle's stern-plane limit [rad] (from the model file)
FIN = load_vehicle_params().fin_limit
_FIN_TEXT = f"+-{math.degrees(FIN):.1f} deg"


@dataclasses.dataclass(frozen=True)
class Case:
    """One run of the reproduction: a shipped scenario file and ``--set`` style overrides.

    Attributes:
        key: short identifier (file names, table rows).
        label: human-readable name.
        scenario: scenario file name in ``scenarios/`` (without ``.toml``).
        overrides: ``KEY=VALUE`` overrides of the file, as for ``auv run --set``.
    """

    key: str
    label: str
    scenario: str
    overrides: tuple[str, ...] = ()

    def settings(self, duration: float | None = None, disturbance: bool = True) -> dict[str, Any]:
        """The resolved scenario of the case (``disturbance=False`` removes D_out)."""
        from auv_env.scenario import load_scenario, single_run

        over = list(self.overrides)
        if duration is not None:
            over.append(f"duration={duration!r}")
        if not disturbance:
            over.append("disturbance.d_out.kind=none")
        return single_run(load_scenario(paths.scenarios_dir() / f"{self.scenario}.toml", over)).settings

    def run(self, duration: float | None = None, disturbance: bool = True) -> RunResult:
        """Runs the case in this process (the scenario's own duration unless ``duration`` is given)."""
        from auv_env.scenario import build

        return build.run(self.settings(duration, disturbance))


CASES = (
    Case("atsmc_ndo", "ATSMC+NDO (Case 1)", "paper_case1"),
    Case("smc", "Traditional SMC (Case 2)", "paper_case2_smc"),
    Case("atsmc_ndo_no_omega", "ATSMC+NDO, K_Omega1 = 0 (Case 2)", "paper_case2_no_integral"),
)
#: a baseline outside the paper, for scale (gains retuned for unlimited fins: the defaults suit the
#: 6-DOF vehicle's real fins)
PID_CASE = Case(
    "pid_depth",
    "Cascaded PID, retuned (not in the paper)",
    "paper_case1",
    (
        "controller.depth.name=pid_depth",
        "controller.depth.kp_z=0.8",
        "controller.depth.ki_z=0.1",
        "controller.depth.kp_theta=8.0",
        "controller.depth.kd_theta=1.5",
        "controller.depth.ki_theta=2.0",
        "controller.depth.delta_max=inf",
    ),
)
_LIMITED = (f"actuators.fin_limit={FIN!r}",)
#: the same task with the vehicle's real fin limit, which the paper leaves out
LIMITED_CASES = (
    Case(
        "atsmc_ndo_limited",
        f"ATSMC+NDO, fins {_FIN_TEXT} (NDO told the limit)",
        "paper_case1",
        (*_LIMITED, f"controller.depth.delta_max={FIN!r}"),
    ),
    Case(
        "smc_limited",
        f"Traditional SMC, fins {_FIN_TEXT}",
        "paper_case2_smc",
        (*_LIMITED, f"controller.depth.delta_max={FIN!r}"),
    ),
    Case(
        "pid_depth_limited",
        f"Cascaded PID (default gains), fins {_FIN_TEXT}",
        "paper_case1",
        ("controller.depth.name=pid_depth", *_LIMITED),
    ),
)


def labels() -> dict[str, str]:
    """Case key -> label, for every case."""
    return {c.key: c.label for c in (*CASES, PID_CASE, *LIMITED_CASES)}


def run_cases(cases: Sequence[Case]) -> dict[str, RunResult]:
    """Runs the cases, keyed by :attr:`Case.key`.

    Raises:
        RuntimeError: a case that failed (the paper's cases all complete).
    """
    runs = {c.key: c.run() for c in cases}
    for key, r in runs.items():
        if r.status != "ok":
            raise RuntimeError(f"paper case {key!r} failed: {r.error}")
    return runs


def metrics_table(runs: Mapping[str, RunResult]) -> str:
    """The metrics of every run as a markdown table (one row per controller)."""
    return markdown.paper_metrics_table({k: r.metrics for k, r in runs.items()}, labels())


def write_metrics(runs: Mapping[str, RunResult], limited: Mapping[str, RunResult], out: pathlib.Path) -> None:
    """Writes ``metrics.md``, ``metrics_fin_limited.md`` and ``metrics.json`` (every metric of every run)."""
    (out / "metrics.md").write_text(metrics_table(runs))
    (out / "metrics_fin_limited.md").write_text(metrics_table(limited))
    everything = {**runs, **limited}
    (out / "metrics.json").write_text(
        json.dumps({k: r.metrics for k, r in everything.items()}, indent=2, allow_nan=True) + "\n"
    )


def reproduce(out_dir: str | pathlib.Path) -> dict[str, RunResult]:
    """Runs the paper's cases; writes figures, ``metrics.md``, ``metrics_fin_limited.md``, ``metrics.json``.

    Args:
        out_dir: output folder (created if missing).

    Returns:
        The runs by case key (the paper's cases, the PID baseline and the fin-limited runs).
    """
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = run_cases((*CASES, PID_CASE))
    settings = CASES[0].settings()
    paper_figures.paper_figures(runs, settings, out)
    limited = run_cases(LIMITED_CASES)
    paper_figures.fin_limited_figure(limited, FIN, out / "fig_fin_limited.png")
    write_metrics(runs, limited, out)
    return {**runs, **limited}


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``python -m studies.paper [OUT_DIR]``."""
    parser = argparse.ArgumentParser(prog="python -m studies.paper", description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "out_dir",
        nargs="?",
        default="docs/paper",
        help="folder for the figures and the metrics table (default: docs/paper)",
    )
    args = parser.parse_args(argv)
    runs = reproduce(args.out_dir)
    print(metrics_table(runs), end="")
    print(f"figures and tables written to {args.out_dir}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
