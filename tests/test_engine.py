"""The batch engine gives, run by run, exactly what the one-run path gives.

Every shipped scenario (shortened) and every shipped controller, batched, against
:func:`auv_env.runs.engine.simulate_one` (the one-run path of ``auv_env.runs.batch._simulate``): the same
summary (timing aside), the same columns bit for bit. Failures stay per run and are recorded as a
single run records them.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest
from scenario_texts import REDUCED3_SINE_TRACKING

from auv_env.runs import engine
from auv_env.scenario import expand, load_scenario, loads_scenario

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))
TIMING = ("wall_time_s", "real_time_factor")


def _same(a, b, path=""):
    """Equal values, NaN equal to NaN, the timing keys skipped; names the first difference."""
    if isinstance(a, dict):
        assert set(a) == set(b), (path, set(a) ^ set(b))
        for k in a:
            if k not in TIMING:
                _same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, float) and isinstance(b, float):
        assert a == b or (math.isnan(a) and math.isnan(b)), (path, a, b)
    else:
        assert a == b, (path, a, b)


def _batched(specs, **kw):
    got, order = {}, []

    def on_result(spec, summary, columns):
        assert spec.run_id not in got, "one result per run"
        got[spec.run_id] = (summary, columns)
        order.append(spec.run_id)

    engine.simulate_batch(specs, on_result, **kw)
    assert sorted(order) == sorted(s.run_id for s in specs)
    return got


def _check_identical(specs, **kw):
    got = _batched(specs, min_batch=1, **kw)
    for spec in specs:
        summary, columns = engine.simulate_one(spec)
        b_summary, b_columns = got[spec.run_id]
        _same(summary, b_summary)
        assert (columns is None) == (b_columns is None)
        if columns is not None:
            assert list(columns) == list(b_columns)
            for name, col in columns.items():
                assert np.array_equal(col, b_columns[name], equal_nan=True), name
    return got


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_shipped_scenario_is_bit_identical(path):
    specs = expand(load_scenario(path, ["duration=1.0"]))[:3]
    stats = {}
    got = _check_identical(specs, stats=stats)
    assert all(s["status"] == "ok" for s, _ in got.values())
    # every run comes from a batch, 6-DOF, the sea and non-ideal sensors (sensors_realistic: MuJoCo's
    # own sensors read in the batch, auv_env.sim.sensors_batch) included, bit-identical
    assert stats.get("batched_runs", 0) == len(specs)


def _sea(text, grid):
    return expand(loads_scenario(text + "[sweep.grid]\n" + grid))


def test_the_sea_in_a_batch_events_waves_and_the_floor_are_bit_identical():
    # surface_float from 0.15 and 0.25 m: the hull breaks the surface and floats (env.broached, env.floating)
    text = (ROOT / "scenarios" / "surface_float.toml").read_text()
    text = text.replace("duration = 150.0", "duration = 2.5").replace("[0.0, 0.0, 2.0]", "[0.0, 0.0, 0.3]")
    specs = _sea(text, '"initial.position" = [[0.0, 0.0, 0.15], [0.0, 0.0, 0.25]]\n')
    # near the surface under waves whose seed differs per run (each run its own compiled model)
    waves = ["duration=1.0", "disturbance.waves.height=2.0", "environment.allow_surfacing=true"]
    specs += expand(load_scenario(ROOT / "scenarios" / "monte_carlo_waves.toml", waves))[3:5]
    # a 19 N heavy vehicle sinking onto a floor at 2.6 m (MuJoCo contacts: each run on its own data)
    floor = text.replace("[0.0, 0.0, 0.3]", "[0.0, 0.0, 2.0]").replace(
        "allow_surfacing", "floor_depth = 2.6\nallow_surfacing"
    )
    floor = floor.replace("[plant]\n", "[plant]\noverrides = { B = 280.0 }\n").replace(
        "duration = 2.5", "duration = 3.0"
    )
    specs += _sea(floor, '"initial.euler" = [[0.0, 0.0, 0.0], [0.0, 0.1, 0.0]]\n')
    stats = {}
    got = _check_identical(specs, stats=stats)
    assert stats["batched_runs"] == len(specs)
    met = [got[s.run_id][0]["metrics"] for s in specs]
    assert all(m["env.broached_time"] > 0 and m["env.floating_time"] > 0 for m in met[:2])
    assert all("hydro.waves.M" in got[s.run_id][1] for s in specs[2:4])
    assert got[specs[2].run_id][1]["env.eta"][-1] != got[specs[3].run_id][1]["env.eta"][-1]  # own seas
    assert all(m["env.floor_contact_time"] > 0 for m in met[4:])
    assert all(math.isnan(m["env.floor_contact_first_t"]) for m in met[:4])


def test_6dof_runs_are_bit_identical_with_noise_and_a_gauss_markov_current():
    # D_out from 3 s on; the current is stochastic, seeded per run
    text = (ROOT / "scenarios" / "paper_case1_6dof_limited.toml").read_text()
    text = text.replace("duration = 100.0", "duration = 6.0").replace("t_start = 20.0", "t_start = 3.0")
    text += '[disturbance.current]\nkind = "gauss_markov"\n[noise]\nkind = "gaussian"\ndepth = 0.02\n'
    text += '[sweep.grid]\n"seed" = [1, 2, 3]\n'
    specs = expand(loads_scenario(text))
    got = _check_identical(specs)
    # the runs differ (their seeds do): the engine did not mix them up
    z = [got[s.run_id][1]["z"][-1] for s in specs]
    assert len(set(z)) == 3


def test_a_batch_makes_generators_only_for_runs_that_draw(monkeypatch):
    """A deterministic disturbance without noise needs no generators; a stochastic current does."""
    from auv_env.sim import disturbances as dist_lib

    made = []
    real = engine.seed_rngs
    monkeypatch.setattr(engine, "seed_rngs", lambda seed: made.append(seed) or real(seed))
    text = (ROOT / "scenarios" / "paper_case1_6dof_limited.toml").read_text()
    text = text.replace("duration = 100.0", "duration = 4.0").replace("t_start = 20.0", "t_start = 1.0")
    steady = text + '[sweep.grid]\n"seed" = [1, 2]\n'
    _check_identical(expand(loads_scenario(steady)))
    assert made == []  # the paper's moment draws nothing
    drifting = text + '[disturbance.current]\nkind = "gauss_markov"\n[sweep.grid]\n"seed" = [1, 2]\n'
    specs = expand(loads_scenario(drifting))
    got = _check_identical(specs)
    assert sorted(made) == sorted(s.seed for s in specs)  # the batch's own, one per run
    assert got[specs[0].run_id][1]["current_n"][-1] != got[specs[1].run_id][1]["current_n"][-1]
    assert not dist_lib.paper_disturbance().draws
    assert not (dist_lib.ConstantMoment(1.0) + dist_lib.ConstantCurrent()).draws
    assert (dist_lib.ConstantMoment(1.0) + dist_lib.GaussMarkovCurrent()).draws

    class Theirs(dist_lib.DisturbanceSource):  # a third party's source: taken to draw
        def at(self, t):
            return dist_lib.Disturbance()

    assert Theirs().draws and (dist_lib.ConstantCurrent() + Theirs()).draws


BASE = f"""\
name = "e"
duration = 2.0

{REDUCED3_SINE_TRACKING}
[disturbance.d_out]
kind = "paper"
t_start = 0.5

[controller.depth]
name = "atsmc_ndo"
"""


def test_specs_of_different_plants_controllers_and_durations_in_one_call():
    specs = []
    for text in (
        BASE,
        BASE.replace("duration = 2.0", "duration = 1.0"),
        BASE + 'alpha_derivatives = "filter"\n',  # not vectorized: a scalar loop inside the batch
        BASE.replace('name = "atsmc_ndo"', 'name = "smc"'),
        BASE.replace('name = "atsmc_ndo"', 'name = "pid_depth"'),
    ):
        specs += expand(loads_scenario(text + '[sweep.grid]\n"seed" = [1, 2]\n'))
    stats = {}
    _check_identical(specs, stats=stats)
    assert stats["batched_runs"] == len(specs)  # D_out reaches the looped reduced plant in the batch


def test_a_diverging_run_fails_alone_with_the_one_run_record():
    text = BASE + 'h3 = 1.0e6\n[sweep.grid]\n"controller.depth.k1" = [1.2, 1.3]\n"seed" = [1, 2]\n'
    specs = expand(loads_scenario(text.replace("h3 = 1.0e6\n", "")))[:2]
    bad = expand(loads_scenario(text))[:1]
    got = _check_identical(specs + bad)
    assert [got[s.run_id][0]["status"] for s in specs] == ["ok", "ok"]
    summary, columns = got[bad[0].run_id]
    assert summary["status"] == "failed" and summary["failed_at"] is not None
    assert 0 < len(columns["t"]) < 200


def test_a_controller_that_raises_fails_alone_with_its_time_and_columns(monkeypatch):
    from controllers.heading_pd import HeadingPd

    step = HeadingPd.step

    def flaky(self, meas, ref):
        if self.settings.kp == 2.0 and meas.t >= 0.5:
            raise ValueError("math domain error")
        return step(self, meas, ref)

    monkeypatch.setattr(HeadingPd, "batch_class", None)  # a scalar (third-party-like) controller
    monkeypatch.setattr(HeadingPd, "step", flaky)
    text = BASE.replace('[controller.depth]\nname = "atsmc_ndo"\n', "")
    text += '[controller.depth]\nname = "pid_depth"\n[controller.heading]\nname = "heading_pd"\n'
    text += '[sweep.grid]\n"controller.heading.kp" = [1.0, 2.0, 3.0]\n'
    specs = expand(loads_scenario(text))
    got = _check_identical(specs)
    status = [got[s.run_id][0]["status"] for s in specs]
    assert status == ["ok", "failed", "ok"]
    summary, columns = got[specs[1].run_id]
    assert summary["error"] == "ValueError: math domain error"
    assert summary["failed_at"] == 0.5
    assert columns["t"][-1] == pytest.approx(0.49)  # the samples before the failure are kept


def test_timeseries_off_gives_no_columns_but_the_same_metrics():
    specs = expand(loads_scenario(BASE + '[logging]\ntimeseries = false\n[sweep.grid]\n"seed" = [1, 2]\n'))
    got = _check_identical(specs)
    assert all(cols is None for _, cols in got.values())
    assert all(s["metrics"]["iae"] > 0 for s, _ in got.values())


def test_a_spec_that_does_not_build_is_recorded_by_the_one_run_path():
    import copy
    import dataclasses

    spec = expand(loads_scenario(BASE))[0]
    settings = copy.deepcopy(spec.settings)
    settings["plant"]["timestep"] = 0.003  # the control period (0.01 s) is not a whole multiple of it
    specs = [dataclasses.replace(spec, settings=settings)]
    got = _check_identical(specs)
    summary, columns = got[specs[0].run_id]
    assert summary["status"] == "failed" and "not a whole multiple of the plant timestep" in summary["error"]
    assert columns is None


@pytest.mark.parametrize("where", ["_prepare", "_Batch"])
def test_a_runs_alarm_while_the_engine_sets_it_up_is_not_run_again_alone(monkeypatch, where):
    """A timeout in the set-up stops the call (its caller records it); no one-run path without a limit."""
    from auv_env.runs import interrupts
    from auv_env.scenario import build

    def alarm(*args, **kwargs):
        raise interrupts.RunTimeout("timeout: the run exceeded its wall-clock limit of 0.01 s")

    if where == "_prepare":
        monkeypatch.setattr(build, "make_controller", alarm)
    else:
        monkeypatch.setattr(engine._Batch, "__init__", alarm)
    alone = []
    monkeypatch.setattr(engine, "simulate_one", lambda *a, **k: alone.append(a) or (None, None))
    specs = expand(loads_scenario(BASE))[:1] * 2
    got = []
    with pytest.raises(interrupts.RunTimeout, match="0.01 s"):
        engine.simulate_batch(specs, lambda *a: got.append(a))
    assert got == [] and alone == []


def test_a_runs_block_is_its_own_contiguous_copy_of_the_batch_logs():
    """engine._run_block: the run's columns of every log, in the layout's order, bit for bit, contiguous."""
    rng = np.random.default_rng(3)
    base = rng.standard_normal((50, 7, len(engine.BASE_COLUMNS)))
    sig, hydro = rng.standard_normal((50, 7, 3)), rng.standard_normal((50, 7, 2))
    base[5, 2, 1] = np.nan
    logs = engine._ChunkLogs(base, hydro, ["h.a", "h.b"], None)
    logs.signals(["s0", "s1", "s2"], sig)
    names, at = logs.layout(["s2", "s0"])  # a run whose controller has two of the three signals
    assert names == [*engine.BASE_COLUMNS, "ctrl.s0", "ctrl.s2", "h.a", "h.b"] and at.tolist() == [0, 2]
    assert logs.layout(None)[1] is None
    block = engine._run_block(logs, 2, 40, at)
    assert block.flags.c_contiguous and block.shape == (len(names), 40)
    expected = [base[:40, 2, c] for c in range(base.shape[2])] + [sig[:40, 2, 0], sig[:40, 2, 2]]
    expected += [hydro[:40, 2, 0], hydro[:40, 2, 1]]
    for row, column in zip(block, expected, strict=True):
        assert np.array_equal(row, column, equal_nan=True)
    base[:] = 0.0  # a copy: the log is reused or freed after the batch
    assert np.isnan(block[1, 5])


def test_a_models_cache_kept_across_calls_compiles_once_and_changes_nothing(monkeypatch):
    """A sweep worker's ``models`` across its batches: the plant and its stepping model built once."""
    from auv_env.plants import batched as batched_plants
    from auv_env.scenario import build

    text = (ROOT / "scenarios" / "monte_carlo_disturbance.toml").read_text().replace("runs = 16", "runs = 4")
    specs = expand(loads_scenario(text, "mc.toml", ["duration=0.5"]))
    fresh = _batched(specs)  # one call, its own cache
    made, compiled = [], []
    real_make, real_compile = build.make_plant, batched_plants.MujocoBatch._stepping_model
    monkeypatch.setattr(build, "make_plant", lambda s: made.append(1) or real_make(s))
    monkeypatch.setattr(
        batched_plants.MujocoBatch,
        "_stepping_model",
        staticmethod(lambda p: compiled.append(1) or real_compile(p)),
    )
    models: dict = {}
    first = _batched(specs[:2], models=models)
    second = _batched(specs[2:], models=models)
    assert (len(made), len(compiled)) == (1, 1)  # one plant settings: compiled by the first batch only
    for rid, (summary, columns) in {**first, **second}.items():
        _same(summary, fresh[rid][0])
        for name, col in columns.items():
            assert np.array_equal(col, fresh[rid][1][name], equal_nan=True), name
    # a cache past its bound is emptied before the next call fills it again
    models.update({f"plant {i}": None for i in range(engine.MAX_MODELS + 1)})
    _batched(specs[:2], models=models)
    assert len(made) == 2 and not any(k.startswith("plant ") for k in models if isinstance(k, str))


def test_a_sweeps_runs_share_their_controller_where_its_batch_is_vectorized(monkeypatch):
    """One controller object for the runs whose controller, plant and actuators tables are one.

    A Monte Carlo over the disturbance shares its controller table: one object for its runs. A
    gain sweep's runs each own theirs (each with its gains). A controller class without a
    vectorized batch is stepped run by run, so each run gets its own object.
    """
    mc = expand(load_scenario(ROOT / "scenarios" / "monte_carlo_disturbance.toml", ["duration=1"]))
    shared: dict = {}
    runs = [engine._prepare(s, None, shared) for s in mc]
    assert len({id(r.objects.controller) for r in runs}) == 1 and len(runs) == 16
    grid = expand(load_scenario(ROOT / "scenarios" / "gain_sweep_atsmc.toml", ["duration=1"]))
    shared = {}
    gains = [engine._prepare(s, None, shared).objects.controller for s in grid]
    assert len({id(c) for c in gains}) == len(grid) > 1
    for spec, c in zip(grid, gains, strict=True):
        depth = c.children["depth"] if hasattr(c, "children") else c
        assert (depth.settings.k1, depth.settings.k2) == (
            spec.swept["controller.depth.k1"],
            spec.swept["controller.depth.k2"],
        )
    from controllers import pid_depth

    monkeypatch.setattr(pid_depth.PidDepth, "batch_class", None)  # stepped as scalars: its own
    shared = {}
    runs = [engine._prepare(s, None, shared) for s in mc]
    assert len({id(r.objects.controller) for r in runs}) == 16


def test_runs_sharing_a_controller_in_a_batch_that_loops_over_that_role_get_one_each():
    """Two runs sharing an analytic ``atsmc_ndo`` batched with a filtered one: the depth role loops.

    The batch steps the depth controllers one by one (its vectorized class refuses the filtered
    one), so each run must have its own object: every run as on the one-run path.
    """
    path = ROOT / "scenarios" / "monte_carlo_disturbance.toml"
    base = ["duration=3", "disturbance.d_out.t_start=0", "controller.depth.name=atsmc_ndo"]
    specs = expand(load_scenario(path, base))[:2]
    specs += expand(load_scenario(path, [*base, "controller.depth.alpha_derivatives=filter"]))[2:3]
    got = {}
    engine.simulate_batch(specs, lambda s, summary, cols: got.__setitem__(s.run_id, summary), min_batch=1)
    for spec in specs:
        alone, _ = engine.simulate_one(spec)
        assert got[spec.run_id]["metrics"] == pytest.approx(alone["metrics"], rel=0, abs=0, nan_ok=True)
