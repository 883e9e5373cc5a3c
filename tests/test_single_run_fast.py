"""`auv run`'s loop on its fast paths gives the same numbers as the plain paths, bit for bit.

The one-run loop (``auv_env.loop.runner._fast_loop``) steps the plant's stepping model
(``Mujoco6DOF.fast_stepping``: ``plants.batched.physics_model``) where the measurement is the true
state, and calls the shipped controllers' tuple step (``controllers.composite.fast_step_of``).
Here: each shipped controller's fast step against its ``step`` (commands and signals), the
override rule (a subclass that changes ``step`` or ``signals`` runs through them), and a run on
the stepping model against the generic loop on the plant's own model, with the plant's own data
synced afterwards.
"""

from __future__ import annotations

import math
import pathlib
import random

import numpy as np
import pytest

from auv_env.core.contracts import Measurement, Reference
from auv_env.loop import runner
from auv_env.plants.mujoco6dof import Mujoco6DOF
from auv_env.scenario import build, load_scenario, single_run
from auv_env.sim.references import Constant
from controllers.atsmc_ndo import AtsmcNdo
from controllers.composite import Composite, fast_step_of
from controllers.heading_pd import HeadingPd
from controllers.smc import Smc
from controllers.speed_pi import SpeedPi

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _samples(n: int, seed: int = 3) -> list[tuple[Measurement, Reference]]:
    rng = random.Random(seed)
    out = []
    for k in range(n):
        u = rng.uniform
        angles = (u(-0.1, 0.1), u(-0.4, 0.4), u(-4, 4))
        nu = (u(1, 2), u(-0.1, 0.1), u(-0.2, 0.2), u(-0.1, 0.1), u(-0.3, 0.3), u(-0.3, 0.3))
        meas = Measurement(k * 0.01, u(3, 7), u(-1, 1), *angles, *nu)
        speed = None if k % 7 == 3 else u(1.2, 1.8)
        out.append((meas, Reference(u(4, 6), u(-1, 1), u(-1, 1), u(-1, 1), u(-3, 3), u(-0.1, 0.1), speed)))
    return out


CONTROLLERS = {
    "atsmc_ndo": lambda: AtsmcNdo.from_params(delta_max=0.2),
    "atsmc_ndo_filter": lambda: AtsmcNdo.from_params(alpha_derivatives="filter", depth_rate="measured"),
    "smc": lambda: Smc.from_params(),
    "heading_pd": lambda: HeadingPd.from_params(kp=2.0),
    "speed_pi": lambda: SpeedPi.from_params(),
    "composite": lambda: Composite(AtsmcNdo.from_params(), HeadingPd.from_params(), SpeedPi.from_params()),
    "composite_slow_children": lambda: Composite(
        AtsmcNdo.from_params(), HeadingPd.from_params(sample_time=0.03), SpeedPi.from_params(sample_time=0.02)
    ),
    "composite_depth_only": lambda: Composite(depth=AtsmcNdo.from_params()),
}


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_the_fast_step_is_the_step(name):
    plain, fast = CONTROLLERS[name](), CONTROLLERS[name]()
    step = fast_step_of(fast)
    assert step is not None
    for k, (meas, ref) in enumerate(_samples(60)):
        cmd = plain.step(meas, ref)
        c = step(meas, ref)
        assert (cmd.delta_s, cmd.delta_r, cmd.thrust) == c, k
        sigs = plain.signals()
        assert list(sigs) == list(fast.signals()) and len(sigs) == len(fast._sig)
        assert all(a == b or (math.isnan(a) and math.isnan(b)) for a, b in zip(sigs.values(), fast._sig)), k
    assert not plain.signals() or list(plain.signals().values()) == list(fast.signals().values())


class _LoggedHeading(HeadingPd):
    """A third party's change of ``step``: it must be called, not bypassed."""

    def step(self, meas, ref):  # noqa: ANN001, ANN201
        self.calls = getattr(self, "calls", 0) + 1
        return super().step(meas, ref)


class _RenamedSignals(SpeedPi):
    def signals(self):  # noqa: ANN201
        return {f"my_{k}": v for k, v in super().signals().items()}


def test_a_subclass_that_changes_step_or_signals_runs_through_them():
    assert fast_step_of(_LoggedHeading()) is None and fast_step_of(_RenamedSignals()) is None
    assert fast_step_of(Smc()) is not None  # inherits atsmc_ndo's step and signals unchanged
    mixed = Composite(AtsmcNdo.from_params(), _LoggedHeading(), SpeedPi.from_params())
    assert fast_step_of(mixed) is None  # the whole composite takes its plain step
    settings = single_run(
        load_scenario(ROOT / "scenarios" / "paper_case1_6dof_limited.toml", ["duration=0.3"])
    ).settings
    objs = build.make_run(settings)
    result = runner.run_closed_loop(
        objs.plant, mixed, duration=objs.duration, depth_ref=objs.depth_ref, heading_ref=objs.heading_ref,
        speed_ref=objs.speed_ref, disturbance=objs.disturbance, initial=objs.initial, log_hydro=False,
    )  # fmt: skip
    assert result.status == "ok" and mixed.children["heading"].calls == 30
    renamed = Composite(AtsmcNdo.from_params(), HeadingPd.from_params(), _RenamedSignals())
    result = runner.run_closed_loop(
        objs.plant, renamed, duration=objs.duration, depth_ref=objs.depth_ref, initial=objs.initial,
        log_hydro=False,
    )  # fmt: skip
    assert "ctrl.speed.my_e_u" in result.columns and "ctrl.speed.e_u" not in result.columns


def _run(
    overrides: list[str], fast: bool, heading: float | None = None, name: str = "paper_case1_6dof_limited"
):
    scenario = ROOT / "scenarios" / f"{name}.toml"
    objs = build.make_run(single_run(load_scenario(scenario, overrides)).settings)
    if fast:  # compiled now: a run this short would not pay for it (runner.FAST_STEPPING_MIN_STEPS)
        assert objs.plant.prepare_fast_stepping()
    else:
        objs.plant.advance_table = None  # the generic loop, on the plant's own model
    seen: list[dict[str, np.ndarray]] = []
    heading_ref = objs.heading_ref if heading is None else Constant(heading)
    result = runner.run_closed_loop(
        objs.plant, objs.controller, duration=objs.duration, depth_ref=objs.depth_ref,
        heading_ref=heading_ref, speed_ref=objs.speed_ref, disturbance=objs.disturbance,
        noise=objs.noise, seed=objs.seed, initial=objs.initial, log_hydro=True, observer=seen.append,
    )  # fmt: skip
    return result, objs.plant, seen


@pytest.mark.parametrize(
    "name, overrides",
    [
        # D_out from 0.5 s (periods with a per-step disturbance) and a Gauss-Markov current, no
        # noise: the measurement is the true state, so the loop steps the stepping model
        ("paper_case1_6dof_limited",
         ["duration=1.0", "disturbance.d_out.t_start=0.5", "disturbance.current.kind=gauss_markov"]),
        ("near_surface_transit", ["duration=1.0"]),  # the free surface: env.* from the stepping model
    ],
)  # fmt: skip
def test_a_run_on_the_stepping_model_is_the_generic_loop_on_the_plant_model(name, overrides):
    fast, plant, seen = _run(overrides, True, name=name)
    slow, _, _ = _run(overrides, False, name=name)
    assert plant._stepper not in (None, False)  # it stepped the stepping model
    assert fast.status == slow.status == "ok"
    assert list(fast.columns) == list(slow.columns)
    for col in fast.columns:
        assert np.array_equal(fast.columns[col], slow.columns[col], equal_nan=True), col
    assert fast.metrics == slow.metrics
    joined = {c: np.concatenate([s[c] for s in seen]) for c in seen[0]}
    assert all(np.array_equal(joined[c], fast.columns[c]) for c in joined)
    # the plant's own data holds the stepped state afterwards (for sensors, rendering, recording)
    assert not plant._fast
    assert plant.physics.state_row() == plant.row()
    assert plant.data.time == pytest.approx(1.0) and plant.data.time == plant.row()[0]
    assert tuple(plant.applied_view()) == (fast.columns["delta_s"][-1], fast.columns["delta_r"][-1],
                                           fast.columns["thrust"][-1])  # fmt: skip


def test_the_runner_compiles_the_stepping_model_only_for_a_run_that_pays_for_it(monkeypatch):
    monkeypatch.setattr(runner, "FAST_STEPPING_MIN_STEPS", 100)
    objs = build.make_run(
        single_run(load_scenario(ROOT / "scenarios" / "paper_case1_6dof_limited.toml")).settings
    )
    kw = dict(depth_ref=objs.depth_ref, initial=objs.initial, log_hydro=False)
    short = runner.run_closed_loop(objs.plant, objs.controller, duration=0.2, **kw)  # 40 steps
    assert objs.plant._stepper is None
    long = runner.run_closed_loop(objs.plant, objs.controller, duration=0.5, **kw)  # 100 steps
    assert objs.plant._stepper not in (None, False)
    again = runner.run_closed_loop(objs.plant, objs.controller, duration=0.2, **kw)  # compiled: used
    assert all(np.array_equal(short.columns[c], long.columns[c][:20]) for c in short.columns)
    assert all(np.array_equal(short.columns[c], again.columns[c]) for c in short.columns)


#: a pitch moment no vehicle survives from t = 0.2 s: MuJoCo finds a huge acceleration (and resets)
HUGE_MOMENT = ["duration=0.4", "disturbance.d_out.kind=constant", "disturbance.d_out.d_out=2e5"]
HUGE_MOMENT += ["disturbance.d_out.t_start=0.2", "disturbance.d_out.t_end=3.0"]


@pytest.mark.parametrize(
    "overrides, heading, error",
    [
        (HUGE_MOMENT, None, "MuJoCo found a non-finite or huge acceleration"),
        (["duration=0.1"], math.nan, "non-finite command"),  # a NaN heading reference: a NaN rudder
    ],
)
def test_a_failing_run_fails_alike_on_the_stepping_model(overrides, heading, error):
    fast, plant, _ = _run(overrides, True, heading)
    slow, _, _ = _run(overrides, False, heading)
    assert fast.status == "failed" and error in fast.error
    assert (fast.status, fast.error, fast.failed_at) == (slow.status, slow.error, slow.failed_at)
    assert list(fast.columns) == list(slow.columns) and len(fast.t) == len(slow.t)
    assert all(np.array_equal(fast.columns[c], slow.columns[c], equal_nan=True) for c in fast.columns)
    assert not plant._fast


def test_fast_stepping_is_refused_where_the_stepping_model_would_differ():
    floor = Mujoco6DOF(scene=False, floor_depth=30.0)  # MuJoCo's contacts on: its own model
    assert floor.prepare_fast_stepping() is False and floor.fast_stepping() is False
    plant = Mujoco6DOF(scene=False, surface=False)
    assert plant.fast_stepping() is True
    ud = np.zeros((2, plant.data.userdata.shape[0]))
    row = plant.advance_table((0.05, -0.02, 9.0), ud, uniform=True, show_fins=False)
    assert plant.data.time == 0.0  # the plant's own data waits for sync
    plant.sync()
    assert plant.physics.state_row() == row and plant.data.time == row[0]
    plant.reset()  # ends fast stepping without copying back
    assert not plant._fast and plant.data.time == 0.0
