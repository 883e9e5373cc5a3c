"""What the batch steps (``physics_model``) gives the one-run plant's numbers where the sea matters.

With the tail out of the water the plugin scales the fin and propeller forces by the wet fraction
of the hull section at their actuator sites (``env.fin_wet``, ``env.prop_wet``); the stepping model
keeps those sites, so a broaching run is bit-identical in the batch (issue 15).
"""

from __future__ import annotations

import numpy as np

from auv_env.core.contracts import InitialState
from auv_env.plants.batched import MujocoBatch
from auv_env.plants.mujoco6dof import Mujoco6DOF

#: nose down at the surface: the stern planes and the propeller break the surface
TAIL_OUT = InitialState(position_ned=(0.0, 0.0, 0.1), euler=(0.0, -0.5, 0.0), nu=(1.5, 0, 0, 0, 0, 0))


def test_a_run_with_its_tail_out_of_the_water_is_bit_identical_in_the_batch():
    batch_plant, single = Mujoco6DOF(scene=False), Mujoco6DOF(scene=False)
    batch = MujocoBatch([batch_plant])
    state = batch.reset([TAIL_OUT])
    single.reset(TAIL_OUT)
    cmd = np.array([[0.1, -0.05, 9.0]])
    wet = []
    for _ in range(20):
        state = batch.advance(0.01, cmd)
        row = single.advance_table(tuple(cmd[0]), np.zeros((1, single.data.userdata.shape[0])))
        assert np.array_equal(state.nu[0], row[7:13]) and np.array_equal(state.nu_dot[0], row[13:19])
        assert np.array_equal(state.hydro[0], single.hydro_parts_vector())
        assert list(state.env_raw[0]) == list(single.environment_raw().values())
        wet.append(single.environment_raw()["fin_wet"])
    assert min(wet) < 0.5  # the stern planes were out of the water
    batch.close()
