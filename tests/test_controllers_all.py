"""Every registered controller flies both plants: finite, and the same numbers twice.

On the 6-DOF plant (open-loop unstable in pitch and yaw) a controller of one channel is flown in
a composite with the baselines for the other channels: a depth controller with ``heading_pd`` and
``speed_pi``, ``heading_pd`` with ``pid_depth`` and ``speed_pi``, ``speed_pi`` with ``pid_depth``
and ``heading_pd``. A controller of every channel (``constant``) flies alone.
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
    if name in ("atsmc_ndo", "smc", "pid_depth"):
        # the depth controllers follow the 1 m change; measured max |z - z_d| on reduced3 (20 s):
        # atsmc_ndo 1.4e-4, smc 2.4e-3, pid_depth 0.14 m; on mujoco6dof (10 s): 0.061, 0.059, 0.095 m
        e = np.abs(a.columns["z"] - a.columns["z_ref"])
        assert np.max(e) < 0.2
        assert e[-1] < 0.02
