"""MuJoCo's integrators on the 6-DOF plant: their order against the reference ODE; the engines step them.

The evidence of ``benchmarks/integrator_study.py`` (``docs/results/integrators.md``), pinned cheaply:
over 5 s of open loop from the trim state (fins at +5 deg / 0), the end state's error against the
independent reference ODE (``tests/reference/prestero_ode.py``, scipy DOP853) halves with the step
for Euler and implicitfast (order 1) and falls 16-fold for RK4 (order 4); RK4 at 10 ms is within
1e-7 of it, Euler at 5 ms is millimetres off. The batch engine steps the integrator and step a
scenario asks for: bit for bit what the one-run plant's own model gives with them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from reference import prestero_ode as ref

from auv_env.core.contracts import Command, InitialState
from auv_env.plants.batched import MujocoBatch
from auv_env.plants.mujoco6dof import Mujoco6DOF
from auv_env.runs import engine
from auv_env.scenario import expand, load_scenario
from auv_env.sim.model import INTEGRATORS

T = 5.0
DS = math.radians(5)
THRUST = 3.86


@pytest.fixture(scope="module")
def reference_end():
    """The reference ODE's state at T: position, Euler angles, body velocities."""
    controls = dict(delta_s=DS, delta_r=0.0, thrust=THRUST, d_out=0.0, current_ned=(0.0, 0.0, 0.0))
    x0 = ref.trim_state(depth=5.0, u=1.5436)
    _, X = ref.simulate(x0, T, ref.canonical_params(), controls, t_eval=np.array([0.0, T]))
    return X[-1]


def _error(integrator, dt, x_ref):
    """Largest |difference| of the plant's end state (position, angles, velocities) from the reference's."""
    plant = Mujoco6DOF(scene=False, timestep=dt, integrator=integrator, fin_limit=None, surface=False)
    plant.reset(InitialState(position_ned=(0.0, 0.0, 5.0), nu=(1.5436, 0, 0, 0, 0, 0)))
    s = plant.advance(T, Command(DS, 0.0, THRUST))
    return float(np.max(np.abs(np.concatenate([s.position_ned, s.euler, s.nu]) - x_ref)))


def test_rk4_converges_at_order_4_and_10_ms_is_within_1e_7(reference_end):
    e10, e20 = _error("RK4", 0.01, reference_end), _error("RK4", 0.02, reference_end)
    order = math.log2(e20 / e10)
    assert 3.5 < order < 4.5, (e10, e20, order)
    assert e10 < 1e-7, e10


@pytest.mark.parametrize("integrator", ["Euler", "implicitfast"])
def test_euler_and_implicitfast_converge_at_order_1_and_are_millimetres_off(integrator, reference_end):
    e5, e10 = _error(integrator, 0.005, reference_end), _error(integrator, 0.01, reference_end)
    order = math.log2(e10 / e5)
    assert 0.9 < order < 1.1, (e5, e10, order)
    # first order: at 5 ms the end state is 6 mm (position) off after 5 s, 1e5 times RK4's at 10 ms
    assert 5e-3 < e5 < 8e-3, e5


@pytest.mark.parametrize("integrator", sorted(INTEGRATORS))
def test_the_batch_steps_the_integrator_and_step_of_its_plants(integrator):
    """Bit for bit ``mj_step`` on the plant's own model (compiled with that integrator and step)."""
    init = InitialState(position_ned=(0.0, 0.0, 5.0), euler=(0.05, 0.1, 0.3), nu=(1.5, 0, 0.1, 0, 0, 0))
    plant = Mujoco6DOF(scene=False, timestep=0.002, integrator=integrator, fin_limit=None)
    alone = Mujoco6DOF(scene=False, timestep=0.002, integrator=integrator, fin_limit=None)
    batch = MujocoBatch([plant])
    assert batch.timestep == 0.002
    state = batch.reset([init])
    alone.reset(init)
    for k in range(25):
        cmd = np.array([[0.1 * math.sin(k / 5), 0.05, 9.0]])
        state = batch.advance(0.01, cmd, None)
        s = alone.advance(0.01, Command(*cmd[0]))  # mj_step on the plant's own model
        assert np.array_equal(state.position_ned[0], s.position_ned)
        assert np.array_equal(state.nu[0], s.nu)
        assert np.array_equal(state.nu_dot[0], s.nu_dot)
    batch.close()


def test_the_engine_runs_a_scenario_with_the_integrator_and_step_it_sets():
    """``--set plant.integrator=Euler --set plant.timestep=0.002``: the batch is the one-run path.

    Bit for bit, and the numbers are not RK4's.
    """
    runs = {}
    for integ in ("Euler", "RK4"):
        sets = ["duration=2.0", f"plant.integrator={integ}", "plant.timestep=0.002"]
        spec = expand(load_scenario("scenarios/study_case2_limited.toml", sets))[0]
        got, stats = {}, {}
        engine.simulate_batch(
            [spec], lambda sp, summary, cols: got.update(cols=cols), min_batch=1, stats=stats
        )
        assert stats["batched_runs"] == 1  # the batch's own result, not the one-run fallback
        _, one = engine.simulate_one(spec)
        for name in ("z", "theta", "u", "delta_s"):
            assert np.array_equal(got["cols"][name], one[name]), name
        runs[integ] = one
    # Euler's depth after 2 s is tenths of a millimetre from RK4's, not equal
    dz = np.max(np.abs(runs["Euler"]["z"] - runs["RK4"]["z"]))
    assert 1e-6 < dz < 1e-2, dz
