"""The runner's fast loop for the 6-DOF plant gives the generic loop's columns bit for bit.

``auv_env.loop.runner._fast_loop`` (tabulated inputs, one MuJoCo call per period whose inputs do not
change, log rows as tuples, ``env.*`` computed after the loop) against ``_loop`` (every input
sampled as the loop goes, one numpy row per period), on the same scenarios: the paper's limited
case with D_out, noise and a Gauss-Markov current, and the sea (near the surface, waves) with the
hydrodynamic parts logged; the observer sees the same rows.
"""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

from auv_env.loop import runner
from auv_env.scenario import build, load_scenario, single_run

ROOT = pathlib.Path(__file__).resolve().parents[1]

CASES = {
    "paper_limited": (
        "paper_case1_6dof_limited",
        ["duration=4.0", "disturbance.d_out.t_start=1.0", "noise.kind=gaussian", "noise.depth=0.02",
         "disturbance.current.kind=gauss_markov"],
    ),
    "near_surface": ("near_surface_transit", ["duration=3.0"]),
    "waves": ("monte_carlo_waves", ["duration=2.0", "disturbance.waves.height=2.0"]),
}  # fmt: skip


def _run(name, overrides, fast):
    settings = single_run(load_scenario(ROOT / "scenarios" / f"{name}.toml", overrides)).settings
    objs = build.make_run(settings)
    if not fast:
        objs.plant.advance_table = None  # the runner then takes the generic loop
    seen = []
    result = runner.run_closed_loop(
        objs.plant, objs.controller, duration=objs.duration, depth_ref=objs.depth_ref,
        heading_ref=objs.heading_ref, speed_ref=objs.speed_ref, disturbance=objs.disturbance,
        noise=objs.noise, seed=objs.seed, initial=objs.initial, log_hydro=True, observer=seen.append,
    )  # fmt: skip
    return result, seen


@pytest.mark.parametrize("case", list(CASES))
def test_the_fast_loop_equals_the_generic_loop(case):
    name, overrides = CASES[case]
    fast, fast_seen = _run(name, overrides, True)
    slow, slow_seen = _run(name, overrides, False)
    assert fast.status == slow.status == "ok"
    assert list(fast.columns) == list(slow.columns)
    assert any(c.startswith("hydro.") for c in fast.columns) and "env.eta" in fast.columns
    for col in fast.columns:
        assert np.array_equal(fast.columns[col], slow.columns[col], equal_nan=True), col
    assert fast.metrics == slow.metrics
    joined = {c: np.concatenate([s[c] for s in fast_seen]) for c in fast_seen[0]}
    assert all(np.array_equal(joined[c], fast.columns[c], equal_nan=True) for c in joined)
    assert len(fast_seen) == len(slow_seen)
