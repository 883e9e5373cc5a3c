"""A sweep's runs resolved from its first run's walk are the runs resolved from scratch."""

from __future__ import annotations

import pathlib

import pytest

from auv_env.scenario import ScenarioError, load_scenario, loads_scenario, run_raw
from auv_env.scenario import resolve as resolve_mod
from auv_env.scenario import sweep as sweep_mod
from auv_env.scenario.resolve import KeyPath, set_path
from auv_env.scenario.sweep_template import SweepTemplate, field_site

ROOT = pathlib.Path(__file__).resolve().parents[1]
MC = (ROOT / "scenarios" / "monte_carlo_disturbance.toml").read_text().replace("runs = 16", "runs = 6")


def _from_scratch(monkeypatch, scenario):
    """The sweep expanded with every run walked (no template, no memo, each raw run by set_path)."""
    with monkeypatch.context() as m:
        m.setattr(SweepTemplate, "of", classmethod(lambda cls, *a: None))
        m.setattr(run_raw.RunRaw, "copy", lambda self, raw: run_raw.path_copy(raw, self.paths))
        m.setattr(run_raw.RunRaw, "set", lambda self, raw, i, value: set_path(raw, self.paths[i], value))
        real = resolve_mod.resolve
        m.setattr(sweep_mod, "resolve", lambda raw, src, origins, name, memo: real(raw, src, origins, name))
        return sweep_mod.expand(scenario)


def _same(a, b):
    assert [s.run_id for s in a] == [s.run_id for s in b]
    assert [s.settings for s in a] == [s.settings for s in b]
    assert [list(s.settings) for s in a] == [list(s.settings) for s in b]  # the keys' order too
    assert [s.swept for s in a] == [s.swept for s in b]


def _scenarios():
    shipped = sorted(p for p in (ROOT / "scenarios").glob("*.toml") if "[sweep" in p.read_text())
    yield from ((p.name, load_scenario(p)) for p in shipped)
    grid = '"initial.position[2]" = [5.0, 10.0]\n"controller.depth.name" = ["pid_depth", "atsmc_ndo_sat"]\n'
    yield "kinds swept", loads_scenario(MC.replace("[sweep]", "[sweep.grid]\n" + grid + "[sweep]"), "m.toml")
    sample = '[sweep]\ngrid = { "controller.depth.sample_time" = [0.01, 0.02] }\n'
    yield "sample time swept", loads_scenario(MC.replace("[sweep]\n", sample), "mc.toml", ["duration=1"])
    vehicle = '[sweep.grid]\n"plant.overrides.B" = [300.0, 302.0]\n[sweep]'
    yield "vehicle swept", loads_scenario(MC.replace("[sweep]", vehicle), "v.toml", ["duration=1"])


@pytest.mark.parametrize("label, scenario", list(_scenarios()), ids=lambda v: v if isinstance(v, str) else "")
def test_the_runs_are_those_resolved_from_scratch(monkeypatch, label, scenario):
    specs = sweep_mod.expand(scenario)
    assert len(specs) > 1
    _same(specs, _from_scratch(monkeypatch, scenario))


def test_the_template_makes_the_monte_carlo_runs_without_walking_them(monkeypatch):
    """One walk for the first run and one for the second's check; the others are copies."""
    scenario = loads_scenario(MC, "mc.toml")
    walks = []
    real = resolve_mod._walk
    monkeypatch.setattr(resolve_mod, "_walk", lambda t, raw, p, pr: walks.append(p) or real(t, raw, p, pr))
    specs = sweep_mod.expand(scenario)
    assert len(specs) == 6 and walks.count("") == 2


def test_a_swept_key_is_a_site_only_where_it_is_a_plain_field():
    raw = loads_scenario(MC, "mc.toml").raw
    memo: dict = {}
    assert field_site(KeyPath.parse("disturbance.d_out.amplitudes[0]"), raw, memo)[0] == (
        "disturbance", "d_out", "amplitudes",
    )  # fmt: skip
    assert field_site(KeyPath.parse("controller.depth.k_p"), raw, memo) is None  # not pid_depth's key
    assert field_site(KeyPath.parse("controller.depth.name"), raw, memo) is None  # the variant's key
    assert field_site(KeyPath.parse("plant.overrides.B"), raw, memo) is None  # a free-form table
    assert field_site(KeyPath.parse("disturbance.d_out"), raw, memo) is None  # a table


def test_a_bad_value_in_a_later_run_is_refused_with_the_message_of_a_walk(monkeypatch):
    bad = MC.replace("[sweep]\n", '[sweep]\ngrid = { "controller.depth.sample_time" = [0.01, 0.015] }\n')
    scenario = loads_scenario(bad, "bad.toml", ["duration=1"])
    with pytest.raises(ScenarioError) as ours:
        sweep_mod.expand(scenario)
    with pytest.raises(ScenarioError) as walked:
        _from_scratch(monkeypatch, scenario)
    assert ours.value.problems == walked.value.problems
    assert "sample time 0.015 s is not a whole multiple of the shortest child's" in str(ours.value)


def test_a_value_its_field_refuses_is_walked_for_its_message():
    scenario = loads_scenario(MC, "mc.toml")
    raw = scenario.raw
    template = SweepTemplate.of(raw, [KeyPath.parse("initial.position[2]")], "mc.toml", {}, {})
    assert template is not None and template.walked(raw) == resolve_mod.walk_settings(raw, "mc.toml")
    wrong = {**raw, "initial": {**raw.get("initial", {}), "position": [0.0, 0.0, "deep"]}}
    assert template.walked(wrong) is None
    with pytest.raises(ScenarioError, match="initial.position"):
        template.resolve(wrong, "mc.toml", {}, "mc", {})


#: a swept key of each kind of table: plain fields (the template), variant keys and a free-form table
#: (the full walk), values that move the checks of the whole settings (timestep, sample time, fins)
SWEPT = {
    "plant.timestep": "[0.01, 0.005]",
    "duration": "[1.0, 2.0]",
    "initial.position[2]": "[5.0, 6.0]",
    "actuators.fin_limit": "[0.2, 0.237]",
    "noise.kind": '["none", "gaussian"]',
    "controller.depth.sample_time": "[0.01, 0.02]",
    "reference.depth.amplitude": "[1.0, 2.0]",
    "controller.speed.U_c": "[1.5, 1.54]",
    "environment.surface": "[false, true]",
    "logging.every": "[1, 10]",
    "logging.dtype": '["float64", "float32"]',
    "limits.memory": "[1e9, 2e9]",
    "sensors.depth.kind": '["ideal", "pressure"]',
    "disturbance.d_out.t_start": "[0.0, 0.5]",
    "plant.overrides.W": "[299.0, 300.0]",
}


@pytest.mark.parametrize("key", list(SWEPT))
def test_a_grid_over_any_kind_of_key_gives_the_runs_resolved_from_scratch(monkeypatch, key):
    text = MC.replace("runs = 6", "runs = 3").replace(
        "[sweep]", f'[sweep.grid]\n"{key}" = {SWEPT[key]}\n[sweep]'
    )
    scenario = loads_scenario(text, "g.toml", [] if key == "duration" else ["duration=1"])
    specs = sweep_mod.expand(scenario)
    assert len(specs) == 6
    _same(specs, _from_scratch(monkeypatch, scenario))


def test_a_template_that_makes_the_second_run_wrong_is_dropped_for_the_sweep(monkeypatch):
    """The second run is checked against a full walk; on a difference every later run is walked."""
    from auv_env.scenario.resolve import tree_copy

    scenario = loads_scenario(MC, "mc.toml")
    # a template that leaves every run with the first run's swept values (a dependency it missed):
    # right for the first run, wrong from the second on
    monkeypatch.setattr(SweepTemplate, "walked", lambda self, raw: tree_copy(self._walked))
    specs = sweep_mod.expand(scenario)
    monkeypatch.undo()
    assert len({s.run_id for s in specs}) == 6
    _same(specs, _from_scratch(monkeypatch, scenario))


def _tables(value, keys=()):
    """Every table of resolved settings, by its keys (the top level's are ())."""
    if type(value) is dict:
        yield keys, value
        for k, v in value.items():
            yield from _tables(v, (*keys, k))


def test_the_runs_share_the_tables_they_do_not_change_and_nothing_changes_them(tmp_path):
    """A run's own tables are those on the way to its swept fields; the others are one for the sweep."""
    import pickle

    from auv_env.runs import engine, outputs

    specs = sweep_mod.expand(loads_scenario(MC, "mc.toml", ["duration=1", "plant.timestep=0.01"]))
    first, second = dict(_tables(specs[0].settings)), dict(_tables(specs[1].settings))
    own = sorted(k for k in first if first[k] is not second[k])
    assert own == [(), ("disturbance",), ("disturbance", "current"), ("disturbance", "d_out")]
    assert all(
        dict(_tables(s.settings))[("controller", "depth")] is first[("controller", "depth")] for s in specs
    )
    before = [pickle.dumps(s.settings, 5) for s in specs]
    # the runs flown in this process, as a sweep's worker flies them and writes their files
    written = []

    def on_result(spec, summary, columns):
        written.append(
            outputs.write_run(tmp_path, spec.run_id, summary, columns, sync=False, with_settings=False)
        )

    engine.simulate_batch(specs, on_result, models={}, spool=str(tmp_path))
    engine.simulate_one(specs[0])
    assert len(written) == len(specs) and all(w["status"] == "ok" for w in written)
    assert [pickle.dumps(s.settings, 5) for s in specs] == before


def test_a_resolve_that_changes_a_shared_table_leaves_the_runs_sharing_nothing(monkeypatch):
    """Each shared table is checked when the sweep is expanded; one changed: the sweep expanded again."""
    from auv_env.scenario import sweep_template

    scenario = loads_scenario(MC, "mc.toml")
    real, calls = sweep_template.resolve, []

    def resolve(*a, **k):  # from the third run on, it writes into a table the first two left alone
        out = real(*a, **k)
        calls.append(1)
        if len(calls) > 3:
            out["reference"]["depth"]["seen"] = len(calls)
        return out

    monkeypatch.setattr(sweep_template, "resolve", resolve)
    specs = sweep_mod.expand(scenario)
    tables = [dict(_tables(s.settings)) for s in specs]
    for keys in tables[0]:
        assert len({id(t[keys]) for t in tables}) == len(specs), keys  # no table is two runs'


def test_the_ids_of_the_monte_carlo_runs_are_hashed_from_the_first_runs_pieces(monkeypatch):
    """After the first run, every run's hashed text comes from the pieces: run_id's ids."""
    made = []
    real = sweep_mod._SweepIds.__init__
    monkeypatch.setattr(
        sweep_mod._SweepIds, "__init__", lambda self, sites: made.append(self) or real(self, sites)
    )
    specs = sweep_mod.expand(loads_scenario(MC, "mc.toml"))
    assert len(made) == 1 and made[0].hashed.pieced == 5
    assert [s.run_id for s in specs] == [sweep_mod.run_id(s.settings) for s in specs]


def test_swept_fields_whose_tables_are_hashed_by_their_values_hash_each_run_whole():
    """[logging], [sensors], description, limits and plant.vehicle shape the hashed form: no pieces."""
    first = sweep_mod.expand(loads_scenario(MC, "mc.toml"))[0].settings
    for site in (("logging", "every"), ("sensors", "depth"), ("limits", "memory"), ("plant", "vehicle")):
        ids = sweep_mod._SweepIds([site, ("seed",)])
        assert ids.hashed is None and ids(first) == sweep_mod.run_id(first)


def test_a_runs_raw_settings_are_those_path_copy_and_set_path_make(monkeypatch):
    """RunRaw against the general way: values, shared tables, a new variant, errors, absent tables."""
    import copy

    general_calls = []
    monkeypatch.setattr(run_raw, "set_path", lambda *a: general_calls.append(a[1]) or set_path(*a))
    raw = loads_scenario(MC, "mc.toml").raw
    keys = [
        "disturbance.d_out.amplitudes[1]", "disturbance.current.ned[0]", "initial.position[2]",
        "controller.depth.kp_z", "reference.depth.kind", "plant.timestep", "disturbance.d_out.periods",
        "actuators.fin_limit",
    ]  # fmt: skip
    values = [3.0, -0.1, 7.5, 0.4, "step", 0.02, [10.0, 20.0, 30.0], 0.2]
    paths = [KeyPath.parse(k) for k in keys]
    before = copy.deepcopy(raw)
    made = run_raw.RunRaw(paths)
    fast = made.copy(raw)
    for i, v in enumerate(values):
        made.set(fast, i, v)
    # every table and list on the paths is there: each set in place, but the variant key's
    assert general_calls == [KeyPath.parse("reference.depth.kind")]
    general = run_raw.path_copy(raw, paths)
    for path, v in zip(paths, values):
        set_path(general, path, v)
    assert fast == general and raw == before
    assert (
        fast["plant"] is not raw["plant"] and fast["environment"] is raw["environment"]
    )  # shared, as path_copy
    assert fast["disturbance"]["d_out"]["periods"] is not values[6]  # a list set is a copy
    # an element past the end of its list: set_path's message
    made = run_raw.RunRaw([KeyPath.parse("initial.position[5]")])
    with pytest.raises(ValueError, match="past the end of the 3-element list"):
        made.set(made.copy(raw), 0, 1.0)
    # a table the raw settings lack: made by set_path
    made = run_raw.RunRaw([KeyPath.parse("disturbance.waves.height")])
    out = made.copy({k: v for k, v in raw.items() if k != "disturbance"})
    general_calls.clear()
    made.set(out, 0, 1.5)
    assert out["disturbance"] == {"waves": {"height": 1.5}}
    assert general_calls == [KeyPath.parse("disturbance.waves.height")]
