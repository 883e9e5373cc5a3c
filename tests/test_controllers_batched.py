"""Vectorized controllers: each run's command and signals equal the scalar controller's bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from auv_env.core.contracts import Measurement
from controllers import batched, make_composite, make_controller

#: one maker per shipped controller; run i of a batch gets its own settings
from controllers.base import Controller

#: one maker per shipped controller; run i of a batch gets its own settings
MAKERS = {
    "atsmc_ndo": lambda i: make_controller(
        "atsmc_ndo", k1=1.0 + 0.1 * i, depth_rate=("model", "measured")[i % 2]
    ),
    "smc": lambda i: make_controller("smc", L_weight=0.5 + 0.2 * i),
    "atsmc_ndo_sat": lambda i: make_controller(
        "atsmc_ndo_sat",
        pitch_model="paper" if i == 1 else "measured",
        cross_term="paper" if i == 2 else "none",
        anti_windup="none" if i == 3 else "conditional",
    ),
    "pid_depth": lambda i: make_controller("pid_depth", feedforward=i != 0, kd_z=0.1 * i),
    "heading_pd": lambda i: make_controller("heading_pd", kp=0.5 * i),
    "speed_pi": lambda i: make_controller("speed_pi", feedforward=i != 2),
    "constant": lambda i: make_controller("constant", delta_s=0.01 * i),
    "composite": lambda i: make_composite("atsmc_ndo_sat", "heading_pd", "speed_pi"),
    "composite_slow_heading": lambda i: make_composite(
        "pid_depth", "heading_pd", None, heading_params={"sample_time": 0.03}
    ),
}


def _inputs(rng, n, k):
    vals = {f: rng.normal(size=n) * 0.3 for f in Measurement.FIELDS}
    vals["u"] = 1.5 + vals["u"]
    vals["u"][0] = 0.05  # below pid_depth's feedforward floor and atsmc_ndo_sat's U_MIN
    vals["t"] = np.full(n, k * 0.01)
    meas = batched.BatchMeasurement(**vals)
    ref = batched.BatchReference(
        depth=5 + rng.normal(size=n),
        depth_dot=rng.normal(size=n) * 0.5,
        depth_ddot=rng.normal(size=n) * 0.1,
        depth_dddot=rng.normal(size=n) * 0.1,
        heading=rng.normal(size=n) * 4,  # wraps
        heading_dot=rng.normal(size=n) * 0.1,
        speed=np.where(np.arange(n) == 1, np.nan, 1.54),  # run 1: no speed reference
    )
    return meas, ref


@pytest.mark.parametrize("name", list(MAKERS))
def test_vectorized_step_equals_the_scalar_step_bit_for_bit(name):
    n, rng = 5, np.random.default_rng(7)
    scalar = [MAKERS[name](i) for i in range(n)]
    batch = batched.make_batch([MAKERS[name](i) for i in range(n)])
    assert not isinstance(batch, batched.ScalarLoop)
    for k in range(200):
        meas, ref = _inputs(rng, n, k)
        out = batch.step(meas, ref)
        sigs = batch.signals()
        for i, c in enumerate(scalar):
            cmd = c.step(meas.row(i), ref.row(i))
            assert (cmd.delta_s, cmd.delta_r, cmd.thrust) == tuple(out[i]), (k, i)
            s = c.signals()
            assert list(s) == list(sigs)
            assert all(s[key] == sigs[key][i] for key in s), (k, i)


def test_filtered_alpha_derivatives_and_unknown_controllers_run_as_a_scalar_loop():
    assert isinstance(
        batched.make_batch([make_controller("atsmc_ndo", alpha_derivatives="filter")]), batched.ScalarLoop
    )

    class Mine(Controller):
        def reset(self):
            self.k = 0

        def step(self, meas, ref):
            self.k += 1
            if self.k == 3 and meas.depth > 100:
                raise OverflowError("boom")
            from auv_env.core.contracts import Command

            return Command(delta_s=0.1 * self.k)

    loop = batched.make_batch([Mine(), Mine()])
    assert isinstance(loop, batched.ScalarLoop)
    rng = np.random.default_rng(0)
    for k in range(4):
        meas, ref = _inputs(rng, 2, k)
        meas.depth[1] = 200.0
        out = loop.step(meas, ref)
    assert out[0, 0] == pytest.approx(0.4)
    assert np.isnan(out[1]).all()  # run 1 raised at its third step and stays stopped
    assert list(loop.failed()) == [1] and isinstance(loop.failed()[1], OverflowError)


def test_a_subclass_that_changes_step_does_not_inherit_the_vectorized_class():
    from controllers.pid_depth import PidDepth

    class MyPid(PidDepth):
        def step(self, meas, ref):
            return super().step(meas, ref)

    assert isinstance(batched.make_batch([MyPid(), MyPid()]), batched.ScalarLoop)
    assert not isinstance(batched.make_batch([PidDepth(), PidDepth()]), batched.ScalarLoop)


def test_the_guide_example_of_a_vectorized_controller_is_bit_identical():
    import pathlib
    import re

    guide = (pathlib.Path(__file__).resolve().parents[1] / "docs" / "guide" / "controller.md").read_text()
    own = guide.split("## Write your own controller")[1].split("\n## ")[0]
    vec = guide.split("## Vectorize a controller")[1].split("\n## ")[0]
    blocks = [re.findall(r"```python\n(.*?)```", t, re.S)[0] for t in (own, vec)]
    ns: dict = {}
    exec(compile(blocks[0] + blocks[1], "docs/guide/controller.md", "exec"), ns)
    pitch_pd = ns["PitchPd"]
    n, rng = 4, np.random.default_rng(3)
    scalar = [pitch_pd.from_params(kz=0.1 * (i + 1)) for i in range(n)]
    batch = batched.make_batch([pitch_pd.from_params(kz=0.1 * (i + 1)) for i in range(n)])
    assert type(batch).__name__ == "PitchPdBatch"
    for k in range(50):
        meas, ref = _inputs(rng, n, k)
        out = batch.step(meas, ref)
        for i, c in enumerate(scalar):
            cmd = c.step(meas.row(i), ref.row(i))
            assert (cmd.delta_s, cmd.delta_r, cmd.thrust) == tuple(out[i])
            assert c.signals()["e_z"] == batch.signals()["e_z"][i]
