"""The 6-DOF plant's accelerations ``nu_dot`` (which feed the study's pitch residual), checked twice.

1. Against the independent reference ODE (``tests/reference/prestero_ode.py``, numpy, written apart
   from the C plugin): at a few hundred random states, commands, pitch moments and currents, the
   ``nu_dot`` the plant reports equals the reference's ``(M_RB + M_A)^-1 tau`` at the state the
   plant reports with it. Both are the same double-precision sums, so they agree to rounding.
2. Against finite differences of the plant's own velocities along a trajectory: forward
   differences converge as h, central differences as h^2, to the reported ``nu_dot``.

Only the plant's public API is used (``reset``, ``advance``, ``state``, ``applied_command``).
"""

from __future__ import annotations

import numpy as np
from reference import prestero_ode as ref

from auv_env.core.contracts import Command, Disturbance, InitialState
from auv_env.core.vehicle import load_vehicle_params
from auv_env.plants.mujoco6dof import Mujoco6DOF

N_STATES = 300
#: a step short against every time scale of the vehicle (the fastest eigenvalue is about 2.4 /s)
PROBE_STEP = 1e-3


def _random_case(rng: np.random.Generator) -> tuple[InitialState, Command, Disturbance]:
    """A state deep in the water (the whole hull below any surface), a command and a disturbance."""
    initial = InitialState(
        position_ned=(rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(10.0, 80.0)),
        euler=(rng.uniform(-0.6, 0.6), rng.uniform(-0.7, 0.7), rng.uniform(-np.pi, np.pi)),
        nu=(
            rng.uniform(0.3, 2.2),
            rng.uniform(-0.3, 0.3),
            rng.uniform(-0.3, 0.3),
            rng.uniform(-0.5, 0.5),
            rng.uniform(-0.4, 0.4),
            rng.uniform(-0.4, 0.4),
        ),
    )
    command = Command(
        delta_s=rng.uniform(-0.4, 0.4), delta_r=rng.uniform(-0.4, 0.4), thrust=rng.uniform(0.0, 8.0)
    )
    disturbance = Disturbance(
        d_out=rng.uniform(-15, 15) if rng.random() < 0.5 else 0.0,
        current_ned=tuple(rng.uniform(-0.3, 0.3, 3)) if rng.random() < 0.5 else (0.0, 0.0, 0.0),
    )
    return initial, command, disturbance


def test_nu_dot_equals_the_reference_right_hand_side_at_random_states():
    # the model file's numbers (Prestero's canonical ones differ from them in the last printed digit)
    params = ref.params_from_vehicle(load_vehicle_params())
    m = ref.mass_matrix(params)
    plant = Mujoco6DOF(timestep=PROBE_STEP, integrator="RK4", fin_limit=None, scene=False)
    rng = np.random.default_rng(20260514)
    worst = 0.0
    for _ in range(N_STATES):
        initial, command, disturbance = _random_case(rng)
        plant.reset(initial)
        # one step under the command: the state and nu_dot reported after it belong together
        s = plant.advance(PROBE_STEP, command, disturbance)
        a = plant.applied_command
        x = np.concatenate([s.position_ned, s.euler, s.nu])
        controls = dict(
            delta_s=a.delta_s,
            delta_r=a.delta_r,
            thrust=a.thrust,
            d_out=disturbance.d_out,
            current_ned=disturbance.current_ned,
        )
        tau = ref.force_parts(x, params, controls)["total"]
        expected = np.linalg.solve(m, tau)
        # Rounding: each side sums forces of size |tau| (a few eps relative each) and solves with
        # M_RB + M_A (condition number c ~ 270): the two agree to a small multiple of eps c |M^-1 tau|
        # (measured: 7e-13 m/s^2 at most, 0.12 of the bound). 16 eps c |nu_dot| (~1e-11) allows
        # that; the smallest modelling difference that matters (a coefficient off in its 9th digit,
        # as Prestero's canonical I_yy against the model file's) is 1e-8.
        scale = np.max(np.abs(np.linalg.solve(m, np.abs(tau)))) + np.max(np.abs(expected))
        bound = 16 * np.finfo(float).eps * np.linalg.cond(m) * scale
        err = float(np.max(np.abs(np.asarray(s.nu_dot) - expected)))
        assert err <= bound, (initial, command, disturbance, s.nu_dot, expected)
        worst = max(worst, err / bound)
    assert worst < 1.0


#: integrator step of the difference test [s]: RK4's error over one h (~dt^4 h) is far below the
#: difference errors it is compared with (h^2 / 6 times the third derivative, at the smallest h)
FD_DT = 1e-3
#: the point the differences are taken at [s] (a multiple of FD_DT and of every step)
T0 = 0.256
STEPS = (0.032, 0.016, 0.008, 0.004)


def _around(plant: Mujoco6DOF, h: float) -> list:
    """States at T0 - h, T0 and T0 + h [s] of one trajectory under a fixed command and pitch moment."""
    plant.reset(
        InitialState(position_ned=(0, 0, 30.0), euler=(0.2, -0.15, 0.4), nu=(1.4, 0.1, -0.1, 0.2, 0.15, -0.1))
    )
    cmd, dist = Command(delta_s=0.15, delta_r=-0.1, thrust=5.0), Disturbance(d_out=4.0)
    return [plant.advance(T0 - h, cmd, dist), plant.advance(h, cmd, dist), plant.advance(h, cmd, dist)]


def test_nu_dot_is_the_derivative_of_the_reported_velocities():
    plant = Mujoco6DOF(timestep=FD_DT, integrator="RK4", fin_limit=None, scene=False)
    fwd, ctr = [], []
    for h in STEPS:
        before, at, after = _around(plant, h)
        nu0, nu1, nu2 = (np.asarray(x.nu) for x in (before, at, after))
        # forward difference: error h/2 times the second derivative; central: h^2/6 times the third
        fwd.append(np.max(np.abs((nu2 - nu1) / h - at.nu_dot)))
        ctr.append(np.max(np.abs((nu2 - nu0) / (2 * h) - at.nu_dot)))
    fwd, ctr = np.array(fwd), np.array(ctr)
    # halving h halves the forward error and quarters the central one: the reported nu_dot is the
    # derivative of the reported velocities (a wrong frame term would leave an error that stays)
    order_fwd = np.log2(fwd[:-1] / fwd[1:])
    order_ctr = np.log2(ctr[:-1] / ctr[1:])
    assert np.all(np.abs(order_fwd - 1.0) < 0.1), order_fwd
    assert np.all(np.abs(order_ctr - 2.0) < 0.1), order_ctr
    assert ctr[-1] < 1e-4 * np.max(np.abs(at.nu_dot))
