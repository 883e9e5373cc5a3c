"""Every registered controller flies both plants: finite, and the same numbers twice.

On the 6-DOF plant (open-loop unstable in pitch and yaw) a controller of one channel is flown in
a composite with the baselines for the other channels: a depth controller with ``heading_pd`` and
``speed_pi``, ``heading_pd`` with ``pid_depth`` and ``speed_pi``, ``speed_pi`` with ``pid_depth``
and ``heading_pd``. A controller of every channel (``constant``) flies alone.

Each (controller, plant) pair has its expected band on this reference case (a smooth 1 m depth
change from 5 m, heading 0): :data:`BANDS` gives the measured values, the band around them, and
why the value is what it is. The band is the measured value times 1/1.5 to 1.5 (``WIDTH``): the
runs are deterministic, so a value moves only when a controller, the plant or the reference
changes, and a change of half or more is a change of behaviour to look at, never rounding (the
same code on another machine moves these by under 1e-9 relative). A thousandfold regression of
any controller fails.
"""

import numpy as np
import pytest

from auv_env.core.contracts import InitialState
from auv_env.loop.runner import run_closed_loop
from auv_env.plants.mujoco6dof import Mujoco6DOF
from auv_env.plants.reduced3 import Reduced3
from auv_env.sim.references import Constant, Waypoints
from controllers import Composite, available_controllers, make_controller

START = InitialState(position_ned=(0.0, 0.0, 5.0))
#: 1 m deeper over 10 s, smoothly (first two derivatives continuous)
DEPTH = Waypoints((0.0, 10.0), (5.0, 6.0), shape="smooth")
PLANTS = {"reduced3": (Reduced3, 20.0), "mujoco6dof": (Mujoco6DOF, 10.0)}


def flown(name, plant_kind):
    ctrl = make_controller(name)
    if plant_kind == "reduced3" or ctrl.channels >= {"delta_s", "delta_r", "thrust"}:
        return ctrl
    roles = {
        "depth": make_controller("pid_depth"),
        "heading": make_controller("heading_pd"),
        "speed": make_controller("speed_pi"),
    }
    role = {"delta_s": "depth", "delta_r": "heading", "thrust": "speed"}[next(iter(ctrl.channels))]
    roles[role] = ctrl
    return Composite(**roles)


WIDTH = 1.5

#: (controller, plant) -> ({quantity: measured}, why). Quantities: ``max_e``, ``end_e`` = max and
#: final |z - z_d| [m]; ``max_psi`` = max |psi| [rad] (heading reference 0); ``end_du`` = final
#: surge speed error |u - U_c| [m/s] (U_c = 1.54 m/s, speed_pi's). Measured on this reference case
#: with this version of the controllers and plants.
BANDS = {
    ("atsmc_ndo", "reduced3"): (
        {"max_e": 1.43e-4, "end_e": 4.30e-6},
        "the paper's controller on the paper's own model: the NDO takes the lumped disturbance out "
        "and the terminal sliding surface holds the error near zero",
    ),
    ("atsmc_ndo", "mujoco6dof"): (
        {"max_e": 0.0614, "end_e": 2.61e-3, "max_psi": 0.0350},
        "designed on the reduced model: the 6-DOF plant's heave, fin limit and coupling it does not model",
    ),
    ("atsmc_ndo_sat", "reduced3"): (
        {"max_e": 2.94e-3, "end_e": 3.09e-5},
        "the bounded virtual pitch and pitch-rate commands slow the start against the unbounded paper law",
    ),
    ("atsmc_ndo_sat", "mujoco6dof"): (
        {"max_e": 0.168, "end_e": 0.101, "max_psi": 0.0295},
        "the saturation-aware variant settles slowly (its integral works against the trim fin) and is "
        "still 0.1 m off at 10 s",
    ),
    ("constant", "reduced3"): (
        {"max_e": 1.0, "end_e": 1.0},
        "fins at zero: the reduced model holds its depth exactly and misses the whole 1 m change",
    ),
    ("constant", "mujoco6dof"): (
        {"max_e": 1.92, "end_e": 1.92, "max_psi": 1.38},
        "fins at zero on the open-loop unstable 6-DOF vehicle: the nose-down spiral (Munk moment)",
    ),
    ("heading_pd", "reduced3"): (
        {"max_e": 1.0, "end_e": 1.0},
        "reduced3 has no rudder: nothing steers the depth, which stays at 5 m",
    ),
    ("heading_pd", "mujoco6dof"): (
        {"max_e": 0.0954, "end_e": 5.91e-3, "max_psi": 0.0354},
        "flown with pid_depth (its depth numbers); the heading held within 2 deg through the dive",
    ),
    ("nmpc_depth", "reduced3"): (
        {"max_e": 0.388, "end_e": 0.0294},
        "its prediction model is the 6-DOF vertical plane, not reduced3's: the mismatch costs 0.39 m",
    ),
    ("nmpc_depth", "mujoco6dof"): (
        {"max_e": 0.0485, "end_e": 9.88e-4, "max_psi": 0.0419},
        "its prediction model is this plant's vertical plane and it sees the whole reference ahead",
    ),
    ("nn_depth", "reduced3"): (
        {"max_e": 0.234, "end_e": 0.0263},
        "trained on the 6-DOF plant's sine tasks, sea and pitch moments, with the fin bounded by "
        "delta_max tanh: on reduced3 it lags the 1 m change and is 0.026 m off at 20 s",
    ),
    ("nn_depth", "mujoco6dof"): (
        {"max_e": 0.335, "end_e": 0.133, "max_psi": 0.0266},
        "trained on sine references and a constant depth at sea, it follows this 1 m change slowly "
        "and is still 0.13 m behind at 10 s (docs/guide/learning.md: 1.05x the best controller on "
        "the paper's task)",
    ),
    ("pid_depth", "reduced3"): (
        {"max_e": 0.139, "end_e": 8.52e-3},
        "a PID lags a moving reference: the error of a type-1 loop on a ramp-like change",
    ),
    ("pid_depth", "mujoco6dof"): (
        {"max_e": 0.0954, "end_e": 5.91e-3, "max_psi": 0.0354},
        "the same PID on the 6-DOF plant, whose pitch responds faster to the fin than reduced3's",
    ),
    ("policy", "reduced3"): (
        {"max_e": 0.424, "end_e": 3.29e-4},
        "the default policy (a linear feedback on the observation, no integrator) reaches the depth late",
    ),
    ("policy", "mujoco6dof"): (
        {"max_e": 0.316, "end_e": 0.0415, "max_psi": 0.0312, "end_du": 0.0570},
        "the default policy (a linear feedback on the observation) flies every channel; its thrust, "
        "the drag at U_c without an integrator, leaves the speed 0.06 m/s low",
    ),
    ("smc", "reduced3"): (
        {"max_e": 2.38e-3, "end_e": 1.31e-5},
        "sliding mode on the reduced model without the disturbance observer: 17x atsmc_ndo's error",
    ),
    ("smc", "mujoco6dof"): (
        {"max_e": 0.0593, "end_e": 2.19e-3, "max_psi": 0.0361},
        "designed on the reduced model, like atsmc_ndo: the same unmodelled 6-DOF effects",
    ),
    ("speed_pi", "reduced3"): (
        {"max_e": 1.0, "end_e": 1.0},
        "reduced3 flies at a fixed speed: nothing steers the depth, which stays at 5 m",
    ),
    ("speed_pi", "mujoco6dof"): (
        {"max_e": 0.0954, "end_e": 5.91e-3, "max_psi": 0.0354, "end_du": 0.0140},
        "flown with pid_depth (its depth numbers); the speed held 0.014 m/s above U_c = 1.54 m/s",
    ),
}


def measured(columns) -> dict[str, float]:
    e = np.abs(columns["z"] - columns["z_ref"])
    return {
        "max_e": float(np.max(e)),
        "end_e": float(e[-1]),
        "max_psi": float(np.max(np.abs(columns["psi"]))),
        "end_du": float(abs(columns["u"][-1] - 1.54)),
    }


def test_every_shipped_controller_has_its_band():
    assert {name for name, _ in BANDS} == set(available_controllers())
    assert {plant for _, plant in BANDS} == set(PLANTS)


@pytest.mark.parametrize("plant_kind", PLANTS)
@pytest.mark.parametrize("name", available_controllers())
def test_every_controller_runs_on_every_plant(name, plant_kind):
    make_plant, duration = PLANTS[plant_kind]
    runs = [
        run_closed_loop(
            make_plant(),
            flown(name, plant_kind),
            duration=duration,
            depth_ref=DEPTH,
            heading_ref=Constant(0.0),
            initial=START,
        )
        for _ in range(2)
    ]
    a, b = runs
    assert a.status == "ok", a.error
    assert all(np.all(np.isfinite(v)) for v in a.columns.values())
    assert set(a.columns) == set(b.columns)
    assert all(np.array_equal(a.columns[k], b.columns[k]) for k in a.columns), "not deterministic"
    assert a.metrics.keys() == b.metrics.keys()
    expected, why = BANDS[(name, plant_kind)]
    got = measured(a.columns)
    for q, value in expected.items():
        assert value / WIDTH <= got[q] <= value * WIDTH, (
            f"{name} on {plant_kind}: {q} = {got[q]:.4g}, expected {value:.4g} x/ {WIDTH} ({why})"
        )
