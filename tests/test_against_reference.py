"""The MuJoCo plant against the independent reference ODE of Prestero's model (scipy, DOP853).

Open-loop runs of 30 s from the trim state. With these coefficients the vehicle is open-loop
unstable (it ends in a nose-down spiral), so any modelling difference grows and shows.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from reference import prestero_ode as ref

from auv_env.core.contracts import Command, Disturbance, InitialState
from auv_env.plants.mujoco6dof import Mujoco6DOF

DURATION = 30.0
CASES = {
    "fins_zero": (0.0, 0.0),
    "stern_plus5": (math.radians(5), 0.0),
    "rudder_plus5": (0.0, math.radians(5)),
    "both_plus5": (math.radians(5), math.radians(5)),
}


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def _compare(ds, dr, *, current=(0.0, 0.0, 0.0), d_out=0.0, t_final=DURATION):
    params = ref.canonical_params()
    x0 = ref.trim_state(depth=5.0, u=1.5436)
    t_eval = np.arange(0.0, t_final + 1e-9, 0.5)
    controls = dict(delta_s=ds, delta_r=dr, thrust=3.86, d_out=d_out, current_ned=current)
    _, X = ref.simulate(x0, t_final, params, controls, t_eval=t_eval)
    plant = Mujoco6DOF(timestep=0.005, integrator="RK4", fin_limit=None)
    plant.reset(InitialState(position_ned=(0, 0, 5.0), euler=(0, 0, 0), nu=(1.5436, 0, 0, 0, 0, 0)))
    worst_pos = worst_ang = 0.0
    for k in range(1, len(t_eval)):
        s = plant.advance(0.5, Command(ds, dr, 3.86), Disturbance(d_out=d_out, current_ned=current))
        worst_pos = max(worst_pos, np.max(np.abs(s.position_ned - X[k, :3])))
        worst_ang = max(worst_ang, np.max(np.abs(_wrap(s.euler - X[k, 3:6]))))
    travel = np.max(np.abs(X[-1, :6] - X[0, :6]))
    return worst_pos, worst_ang, travel, X


@pytest.mark.parametrize("case", CASES)
def test_open_loop_matches_reference(case):
    ds, dr = CASES[case]
    worst_pos, worst_ang, travel, X = _compare(ds, dr)
    assert worst_pos < 1e-3, f"{case}: position differs by {worst_pos:.3e} m"
    assert worst_ang < 1e-4, f"{case}: angles differ by {worst_ang:.3e} rad"
    assert travel > 1.0  # the runs do go somewhere (the vehicle is open-loop unstable)


def test_current_and_pitch_disturbance_match_reference():
    """A constant NED current and a constant pitch moment, 15 s (shorter: the spiral tightens)."""
    worst_pos, worst_ang, _, _ = _compare(0.02, -0.03, current=(0.3, -0.2, 0.05), d_out=2.0, t_final=15.0)
    assert worst_pos < 1e-3 and worst_ang < 1e-4, (worst_pos, worst_ang)
