"""Sweeps: grid and Monte Carlo expansion, stable run ids, per-run seeds."""

from __future__ import annotations

import json
import math
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from auv_env.scenario import ScenarioError, expand, load_scenario, loads_scenario, run_id
from auv_env.scenario.sweep import canonical_json, derived_seed, jsonable, settings_hash

ROOT = pathlib.Path(__file__).resolve().parents[1]

BASE = """\
name = "s"
duration = 2.0
seed = 11

[plant]
kind = "reduced3"

[controller.depth]
name = "atsmc_ndo"
"""

GRID = (
    BASE
    + """
[sweep.grid]
"controller.depth.k1" = [1.0, 1.2, 1.4]
"controller.depth.K_Omega1" = [0.0, 0.5]
"""
)

MC = (
    BASE
    + """
[disturbance.d_out]
kind = "harmonics"

[sweep]
runs = 5
seed = 3

[sweep.random]
"disturbance.d_out.scale" = { dist = "uniform", low = 0.5, high = 1.5 }
"disturbance.d_out.phases[1]" = { dist = "normal", mean = 0.0, std = 0.1 }
"controller.depth.name" = { dist = "choice", values = ["atsmc_ndo", "smc"] }
"""
)


def test_grid_is_the_cartesian_product_in_file_order():
    runs = expand(loads_scenario(GRID, "g.toml"))
    assert [(r.swept["controller.depth.k1"], r.swept["controller.depth.K_Omega1"]) for r in runs] == [
        (1.0, 0.0),
        (1.0, 0.5),
        (1.2, 0.0),
        (1.2, 0.5),
        (1.4, 0.0),
        (1.4, 0.5),
    ]
    for r in runs:
        assert r.settings["controller"]["depth"]["k1"] == r.swept["controller.depth.k1"]
        assert r.settings["controller"]["depth"]["K_Omega1"] == r.swept["controller.depth.K_Omega1"]
    assert [r.index for r in runs] == list(range(6))


def test_run_ids_are_stable_and_depend_only_on_settings():
    a = expand(loads_scenario(GRID, "g.toml"))
    b = expand(loads_scenario(GRID, "g.toml"))
    assert [r.run_id for r in a] == [r.run_id for r in b]
    assert all(r.run_id.startswith("s-") and len(r.run_id) == len("s-") + 12 for r in a)
    assert len({r.run_id for r in a}) == 6
    # reordering the grid keys and values changes the order of the runs, not their ids
    reordered = (
        BASE
        + """
[sweep.grid]
"controller.depth.K_Omega1" = [0.5, 0.0]
"controller.depth.k1" = [1.4, 1.2, 1.0]
"""
    )
    c = expand(loads_scenario(reordered, "other.toml"))
    assert {r.run_id for r in c} == {r.run_id for r in a}
    # the id is a function of the resolved settings (seed included, description excluded)
    for r in a:
        assert r.run_id == run_id(r.settings)
    s = dict(a[0].settings)
    assert settings_hash({**s, "description": "changed"}) == settings_hash(s)
    assert settings_hash({**s, "seed": s["seed"] + 1}) != settings_hash(s)


def test_a_single_run_equals_the_grid_point_with_the_same_settings():
    runs = expand(loads_scenario(GRID.replace('"controller.depth.K_Omega1" = [0.0, 0.5]\n', ""), "g.toml"))
    # with seeds = "common" the runs keep the scenario's seed, so one of them is the plain scenario
    common = GRID.replace("[sweep.grid]", '[sweep]\nseeds = "common"\n\n[sweep.grid]').replace(
        '"controller.depth.K_Omega1" = [0.0, 0.5]\n', ""
    )
    runs_common = expand(loads_scenario(common, "g.toml"))
    plain = expand(
        loads_scenario(BASE.replace('name = "atsmc_ndo"', 'name = "atsmc_ndo"\nk1 = 1.2'), "p.toml")
    )
    assert plain[0].run_id == runs_common[1].run_id
    assert plain[0].run_id != runs[1].run_id  # per-run seeds differ from the scenario's
    assert {r.seed for r in runs_common} == {11}


def test_run_ids_do_not_depend_on_the_process():
    code = (
        "import json,sys; from auv_env.scenario import expand, loads_scenario; "
        "print(json.dumps([r.run_id for r in expand(loads_scenario(sys.stdin.read(), 'g.toml'))]))"
    )
    env = {**os.environ, "PYTHONHASHSEED": "12345"}
    out = subprocess.run(
        [sys.executable, "-c", code], input=GRID, capture_output=True, text=True, env=env, check=True
    ).stdout
    assert json.loads(out) == [r.run_id for r in expand(loads_scenario(GRID, "g.toml"))]


def test_each_run_has_its_own_seed():
    runs = expand(loads_scenario(GRID, "g.toml"))
    seeds = [r.seed for r in runs]
    assert len(set(seeds)) == len(seeds)
    assert all(0 <= s < 2**31 for s in seeds)
    assert seeds[0] == derived_seed(11, 0, runs[0].swept)
    # the seed depends on the scenario seed
    other = expand(loads_scenario(GRID.replace("seed = 11", "seed = 12"), "g.toml"))
    assert [r.seed for r in other] != seeds


def test_monte_carlo_draws_are_seeded_and_independent_of_key_order():
    runs = expand(loads_scenario(MC, "mc.toml"))
    assert len(runs) == 5
    again = expand(loads_scenario(MC, "mc.toml"))
    assert [r.swept for r in runs] == [r.swept for r in again]
    for r in runs:
        assert 0.5 <= r.swept["disturbance.d_out.scale"] < 1.5
        assert r.settings["disturbance"]["d_out"]["scale"] == r.swept["disturbance.d_out.scale"]
        assert r.settings["disturbance"]["d_out"]["phases"][1] == r.swept["disturbance.d_out.phases[1]"]
        assert r.settings["controller"]["depth"]["name"] == r.swept["controller.depth.name"]
    assert len({r.swept["disturbance.d_out.scale"] for r in runs}) == 5
    # keys listed in another order draw the same values
    lines = MC.splitlines()
    i = lines.index("[sweep.random]")
    shuffled = "\n".join(lines[: i + 1] + lines[i + 1 :][::-1]) + "\n"
    assert [r.swept for r in expand(loads_scenario(shuffled, "mc.toml"))] == [r.swept for r in runs]
    # another sweep seed draws other values
    other = expand(loads_scenario(MC.replace("seed = 3", "seed = 4"), "mc.toml"))
    assert [r.swept for r in other] != [r.swept for r in runs]


def test_choice_of_controller_switches_its_settings():
    runs = expand(loads_scenario(MC, "mc.toml"))
    names = {r.settings["controller"]["depth"]["name"] for r in runs}
    assert names <= {"atsmc_ndo", "smc"}
    for r in runs:
        depth = r.settings["controller"]["depth"]
        assert ("m1" in depth) == (depth["name"] == "atsmc_ndo")


def test_grid_times_draws():
    text = MC.replace("runs = 5", "runs = 2") + '\n[sweep.grid]\n"controller.depth.k1" = [1.0, 2.0]\n'
    runs = expand(loads_scenario(text, "mc.toml"))
    assert len(runs) == 4
    # common random numbers: each grid point sees the same draws
    assert runs[0].swept["disturbance.d_out.scale"] == runs[2].swept["disturbance.d_out.scale"]
    assert runs[1].swept["disturbance.d_out.scale"] == runs[3].swept["disturbance.d_out.scale"]
    assert runs[0].swept["disturbance.d_out.scale"] != runs[1].swept["disturbance.d_out.scale"]


def test_duplicate_grid_values_give_one_run():
    text = BASE + '\n[sweep.grid]\n"controller.depth.k1" = [1.0, 1.0, 2.0]\n'
    assert len(expand(loads_scenario(text, "g.toml"))) == 2


def test_no_sweep_table_is_one_run_with_the_scenario_seed():
    (r,) = expand(loads_scenario(BASE, "b.toml"))
    assert r.seed == 11 and r.swept == {} and r.index == 0


def test_overrides_apply_to_every_run(tmp_path):
    p = tmp_path / "g.toml"
    p.write_text(GRID)
    runs = expand(load_scenario(p, ("duration=4", "controller.depth.k2=2.0")))
    assert {r.settings["duration"] for r in runs} == {4.0}
    assert {r.settings["controller"]["depth"]["k2"] for r in runs} == {2.0}


def test_set_on_a_swept_key_is_refused(tmp_path):
    p = tmp_path / "g.toml"
    p.write_text(GRID)
    with pytest.raises(ScenarioError) as info:
        expand(load_scenario(p, ("controller.depth.k1=2.0", "controller.depth={name='smc'}")))
    assert info.value.problems == [
        "--set controller.depth.k1=2.0: 'controller.depth.k1' is swept by sweep.grid; the sweep would "
        "replace the value in every run (edit the sweep table instead)",
        "--set controller.depth={name='smc'}: 'controller.depth.k1' is swept by sweep.grid; the sweep would "
        "replace the value in every run (edit the sweep table instead)",
        "--set controller.depth={name='smc'}: 'controller.depth.K_Omega1' is swept by sweep.grid; the sweep "
        "would replace the value in every run (edit the sweep table instead)",
    ]
    # a single run of the same file takes the override (its sweep table is not used)
    assert load_scenario(p, ("controller.depth.k1=2.0",)).settings["controller"]["depth"]["k1"] == 2.0


def test_expansion_from_the_memo_equals_each_run_resolved_alone(monkeypatch):
    """Runs resolved with the pass's memo are exactly the runs resolved alone, ids included.

    The memo holds the tables and controllers earlier runs resolved; a bad value after good ones
    is still refused with its message.
    """
    from auv_env.scenario import resolve as resolve_mod
    from auv_env.scenario import sweep as sweep_mod

    text = (ROOT / "scenarios" / "monte_carlo_disturbance.toml").read_text().replace("runs = 16", "runs = 6")
    text = text.replace("[sweep]\n", '[sweep]\ngrid = { "controller.depth.sample_time" = [0.01, 0.02] }\n')
    sc = loads_scenario(text, "mc.toml", ["duration=1"])
    memo_specs = sweep_mod.expand(sc)
    real = resolve_mod.resolve
    monkeypatch.setattr(
        sweep_mod, "resolve", lambda raw, src, origins, name, memo: real(raw, src, origins, name)
    )
    monkeypatch.setattr(sweep_mod.SweepTemplate, "of", classmethod(lambda cls, *a: None))  # each run walked
    alone = sweep_mod.expand(sc)
    assert [s.run_id for s in memo_specs] == [s.run_id for s in alone] and len(alone) == 12
    assert [s.settings for s in memo_specs] == [s.settings for s in alone]
    monkeypatch.undo()
    bad = text.replace("[0.01, 0.02]", "[0.01, 0.015]")
    with pytest.raises(ScenarioError) as e:
        sweep_mod.expand(loads_scenario(bad, "mc.toml", ["duration=1"]))
    assert "sample time 0.015 s is not a whole multiple of the shortest child's" in str(e.value)


def test_the_hashing_form_is_the_json_safe_copy_for_every_shipped_scenario():
    """canonical_json encodes plain settings as they are: the text of their jsonable copy, so run ids stay."""
    root = pathlib.Path(__file__).resolve().parents[1] / "scenarios"
    n = 0
    for path in sorted(root.glob("*.toml")):
        for spec in expand(load_scenario(path))[:8]:
            text = json.dumps(jsonable(spec.settings), sort_keys=True, separators=(",", ":"), allow_nan=False)
            assert canonical_json(spec.settings) == text, path.name
            n += 1
    assert n > 20
    inf = {"b": float("inf"), "a": [1, (2.5, "x")]}  # inf and a tuple: "inf" as a string, a list
    assert canonical_json(inf) == '{"a":[1,[2.5,"x"]],"b":"inf"}'
    # the tokens of non-finite numbers are replaced outside strings only
    tricky = {"Infinity": -math.inf, "s": ["NaN", "x:Infinity", 'q"\\"NaN', math.nan], "n": np.float64(2.5)}
    text = json.dumps(jsonable(tricky), sort_keys=True, separators=(",", ":"), allow_nan=False)
    assert canonical_json(tricky) == text and '"Infinity":"-inf"' in text
    plain = {"Infinity": -math.inf, "NaN": [math.inf, "NaN", "x:-Infinity", math.nan]}  # no escapes in it
    text = json.dumps(jsonable(plain), sort_keys=True, separators=(",", ":"), allow_nan=False)
    assert canonical_json(plain) == text == '{"Infinity":"-inf","NaN":["inf","NaN","x:-Infinity","nan"]}'
    assert canonical_json({"i": np.int64(3), "f": np.float32(0.5)}) == '{"f":0.5,"i":3}'  # numpy: the copy


def test_a_sweeps_runs_share_no_table_with_each_other_or_the_scenario():
    """Expansion copies only what a run sets; every run's settings are its own, the scenario unchanged."""
    from auv_env.core.paths import scenarios_dir

    text = (scenarios_dir() / "monte_carlo_disturbance.toml").read_text()
    grid = '"initial.position[2]" = [5.0, 10.0]\n"controller.depth.name" = ["pid_depth", "atsmc_ndo_sat"]\n'
    text = text.replace("[sweep]", "[sweep.grid]\n" + grid + "[sweep]")
    scenario = loads_scenario(text, "m.toml")
    before = repr(scenario.raw)
    specs = expand(scenario)
    assert repr(scenario.raw) == before and len(specs) == 64

    def containers(value, out):
        if isinstance(value, dict | list):
            out.add(id(value))
            for v in value.values() if isinstance(value, dict) else value:
                containers(v, out)
        return out

    raw_ids = containers(scenario.raw, set())
    seen: set[int] = set()
    for s in specs:
        own = containers(s.settings, set())
        assert not own & raw_ids and not own & seen
        seen |= own
    assert len({s.run_id for s in specs}) == 64
    assert {s.settings["initial"]["position"][2] for s in specs} == {5.0, 10.0}


def test_a_table_checked_once_still_refuses_each_runs_bad_values():
    # the checks of [plant] are skipped for a table an earlier run passed with the same values; a run
    # whose values fail (its plant, its kind's table) is refused, with every failing run named
    text = (
        BASE
        + """
[reference.depth]
kind = "ramp"
start = 0.0
rate = 0.1
t_start = 5.0

[sweep.grid]
"reference.depth.t_end" = [10.0, 20.0, 4.0, 30.0, 3.0]
"plant.overrides.W" = [299.0, 300.0, -1.0]
"""
    )
    with pytest.raises(ScenarioError) as e:
        expand(loads_scenario(text, "s.toml"))
    msgs = [str(p) for p in e.value.problems]
    assert sorted(m for m in msgs if "t_end" in m) == sorted(
        f"s.toml [sweep]: reference.depth.t_end = {v}: must be after reference.depth.t_start = 5.0 s"
        for v in ("4.0", "3.0")
    )
    assert [m for m in msgs if "plant.overrides.W" in m] == [
        "s.toml [sweep]: plant.overrides.W = -1.0: must be > 0 [N] (the weight; a vehicle has positive mass)"
    ]
    fine = text.replace("4.0, 30.0, 3.0", "30.0").replace(", -1.0]", "]")
    assert len(expand(loads_scenario(fine, "s.toml"))) == 6
