"""The batch engine's periods in C (auv_env/runs/native_loop.py) against its Python loop, bit for bit.

Each case runs the same specs through :func:`auv_env.runs.engine.simulate_batch` twice, with the C
loop and with ``AUV_NATIVE_LOOP=0``, and asserts every column of every run equal to the bit, and
every summary equal (its timings aside). The cases reach what the C loop does: a chunk boundary
(10 s), two physics steps a period, controllers sampled every 2 and 3 periods, measurement noise,
waves and the hydrodynamic parts, feedforward off, gains per run, and runs stopped mid-batch by a
diverged state (replayed alone, as the Python loop does).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from auv_env.runs import engine, native_loop
from auv_env.scenario import expand, load_scenario, loads_scenario

_TIMES = ("wall_time_s", "real_time_factor")


def _run(specs, monkeypatch, native: bool, calls: list[int] | None = None):
    monkeypatch.setenv("AUV_NATIVE_LOOP", "1" if native else "0")
    if calls is not None:
        real = native_loop.NativeLoop.run

        def counted(self, *a, **k):
            calls.append(a[2])
            return real(self, *a, **k)

        monkeypatch.setattr(native_loop.NativeLoop, "run", counted)
    out: dict[str, tuple] = {}
    stats: dict[str, float] = {}
    engine.simulate_batch(
        specs, lambda spec, s, c: out.__setitem__(spec.run_id, (s, c)), models={}, stats=stats
    )
    monkeypatch.undo()
    return out, stats


def _summary(s: dict) -> dict:
    s = json.loads(json.dumps(s, default=str))
    for k in _TIMES:
        s.pop(k, None)
    return s


def _assert_same(specs, monkeypatch) -> tuple[dict, list[int]]:
    calls: list[int] = []
    fast, fast_stats = _run(specs, monkeypatch, True, calls)
    slow, slow_stats = _run(specs, monkeypatch, False)
    assert calls, "the C loop did not run"
    assert fast_stats["batched_runs"] == slow_stats["batched_runs"]
    assert list(fast) == list(slow) or set(fast) == set(slow)
    for rid, (s_slow, c_slow) in slow.items():
        s_fast, c_fast = fast[rid]
        assert _summary(s_fast) == _summary(s_slow), rid
        assert list(c_fast) == list(c_slow), rid
        for name in c_slow:
            a, b = np.asarray(c_slow[name]), np.asarray(c_fast[name])
            assert a.dtype == b.dtype and a.shape == b.shape, (rid, name)
            assert a.tobytes() == b.tobytes(), (rid, name)
    return slow, calls


def _specs(path: str, overrides: list[str], runs: int | None = None):
    specs = expand(load_scenario(path, overrides), max_runs=1000)
    return specs[:runs] if runs else specs


def test_monte_carlo_across_a_chunk_with_noise_and_slower_roles(monkeypatch):
    specs = _specs(
        "scenarios/monte_carlo_disturbance.toml",
        [
            "duration=10.5", "noise.kind=gaussian", "noise.depth=0.05", "noise.theta=0.01",
            "controller.depth.sample_time=0.02", "controller.speed.sample_time=0.03",
        ],
        runs=4,
    )  # fmt: skip
    slow, calls = _assert_same(specs, monkeypatch)
    # 2 physics steps a period at the scenario's 5 ms; stretches end at each progress report (every
    # 5 periods of 1,050) and at the chunk's end (1,000 samples)
    assert sum(calls) == 1050 and max(calls) == 5
    columns = next(iter(slow.values()))[1]
    assert len(columns["t"]) == 1050
    assert "ctrl.depth.int_z" in columns and "ctrl.speed.thrust_unsat" in columns


def test_waves_and_hydrodynamic_parts_feedforward_off(monkeypatch):
    specs = _specs(
        "scenarios/monte_carlo_waves.toml",
        [
            "controller.depth.name=pid_depth", "duration=3", "controller.depth.feedforward=false",
            "controller.speed.feedforward=false", "logging.hydro=true",
        ],
        runs=3,
    )  # fmt: skip
    slow, _ = _assert_same(specs, monkeypatch)
    columns = next(iter(slow.values()))[1]
    assert any(k.startswith("hydro.waves.") for k in columns)


_DIVERGING = """
name = "diverging"
duration = 4.0
seed = 3
[plant]
kind = "mujoco6dof"
timestep = 0.01
[initial]
position = [0.0, 0.0, 4.0]
nu = [1.54, 0.0, 0.0, 0.0, 0.0, 0.0]
[reference.depth]
kind = "sine"
offset = 5.0
amplitude = 1.5
period = 20.0
[controller.depth]
name = "pid_depth"
[controller.heading]
name = "heading_pd"
[controller.speed]
name = "speed_pi"
[sweep]
runs = 8
seed = 1
[sweep.random]
"initial.nu[0]" = { dist = "uniform", low = 40.0, high = 60.0 }
"controller.depth.kp_z" = { dist = "uniform", low = 0.0, high = 2.0 }
"""


def test_runs_stopped_by_a_diverged_state(monkeypatch):
    specs = expand(loads_scenario(_DIVERGING, "diverging.toml"), max_runs=100)
    slow, _ = _assert_same(specs, monkeypatch)
    statuses = sorted(s["status"] for s, _ in slow.values())
    assert statuses.count("ok") >= 1 and len(set(statuses)) == 2  # some ran, some diverged


def _native_of(path: str, overrides: list[str]):
    spec = _specs(path, overrides, runs=2)
    runs = [engine._prepare(s) for s in spec]
    batch = engine._Batch(runs, 1, {})
    batch.plant.reset([r.objects.initial for r in runs])
    return native_loop.NativeLoop.of(batch.plant, batch.controller, batch.sensors)


def test_which_batches_take_the_c_loop(monkeypatch):
    assert _native_of("scenarios/monte_carlo_disturbance.toml", []) is not None
    # another depth controller, non-ideal sensors: the Python loop
    assert _native_of("scenarios/monte_carlo_disturbance.toml", ["controller.depth.name=atsmc_ndo"]) is None
    assert _native_of("scenarios/sensors_realistic.toml", ["controller.depth.name=pid_depth"]) is None
    monkeypatch.setenv("AUV_NATIVE_LOOP", "0")
    assert _native_of("scenarios/monte_carlo_disturbance.toml", []) is None


def test_signal_names_are_the_python_loops():
    # the names the Python loop logs come from the controllers' signals() after a step
    specs = _specs("scenarios/monte_carlo_disturbance.toml", [], runs=2)
    runs = [engine._prepare(s) for s in specs]
    batch = engine._Batch(runs, 1, {})
    state = batch.plant.reset([r.objects.initial for r in runs])
    loop = native_loop.NativeLoop.of(batch.plant, batch.controller, batch.sensors)
    ctl = batch.controller
    ctl.reset()
    meas = engine.batched.BatchMeasurement(
        state.t, state.position_ned[:, 2], state.position_dot[:, 2], *state.euler.T, *state.nu.T
    )
    ones = np.ones(2)
    ctl.step(
        meas, engine.batched.BatchReference(5 * ones, 0 * ones, 0 * ones, 0 * ones, 0 * ones, 0 * ones, ones)
    )
    assert list(ctl.signals()) == loop.sig_names


def test_bad_arguments_are_refused():
    loop = _native_of("scenarios/monte_carlo_disturbance.toml", [])
    c = loop._c
    c.nin, c.nlog, c.m, c.j0 = 10, 10, 11, 0  # more periods than the chunk holds
    assert loop._fn(native_loop.ctypes.byref(c)) == -1
    c.m, c.nsig = 1, 12  # a signal layout that is not the 13 signals
    assert loop._fn(native_loop.ctypes.byref(c)) == -1


def test_a_library_with_another_structure_is_not_called(monkeypatch):
    assert native_loop._function() is not None

    class Longer(native_loop._Chunk):
        _fields_ = [("extra", native_loop.ctypes.c_double)]

    monkeypatch.setattr(native_loop, "_Chunk", Longer)
    assert native_loop._function() is None


def test_a_command_that_is_not_finite_stops_its_run_unstepped():
    # run 0's depth is NaN in its state row: its pid_depth command is NaN, so the C loop stops it
    # before its period (status BAD_COMMAND, its state untouched); run 1 flies its periods
    specs = _specs("scenarios/monte_carlo_disturbance.toml", ["plant.timestep=0.01"], runs=2)
    runs = [engine._prepare(s) for s in specs]
    batch = engine._Batch(runs, 1, {})
    plant = batch.plant
    plant.reset([r.objects.initial for r in runs])
    batch.controller.reset()
    batch._rngs = [(None, None), (None, None)]
    loop = native_loop.NativeLoop.of(plant, batch.controller, batch.sensors)
    loop.log(4, 0, True)
    refs, noise, dist_log, dist_steps = batch._inputs(0, 4)
    loop.inputs(refs, noise, np.zeros(2, dtype=bool), dist_log, dist_steps)
    plant._table[0, 3] = np.nan
    before = plant._phys.copy()
    active = np.ones(2, dtype=bool)
    stopped = loop.run(0, 0, 4, batch.period, active)
    assert stopped == [(0, native_loop.BAD_COMMAND)]
    assert active.tolist() == [False, True] and loop.stop_k[0] == 0
    assert plant._phys[0].tobytes() == before[0].tobytes()
    assert plant._phys[1, plant._t_col] == pytest.approx(4 * batch.period, abs=1e-12)
