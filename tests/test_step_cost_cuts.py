"""What the physics step no longer computes gives the same numbers bit for bit (issue 15).

The plugin's added mass sums only the terms of T' (f M_A) T that are not identically zero, in the
full double sum's order; the batch's stepping model (``physics_model``) drops the site
transmission, the unused sites and geoms, the constraint and actuation stages; the end-of-period
state read loops in C (the plugin library's ``auv_forward_rows``). Each is checked here against
the literal arithmetic, the plant's own model or the Python loop, with exact equality.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from auv_env.core.contracts import InitialState
from auv_env.core.vehicle import load_vehicle_params
from auv_env.plants import batched, stepping
from auv_env.plants.mujoco6dof import Mujoco6DOF
from auv_env.sim import model as model_lib
from auv_env.sim import physics as physics_lib
from auv_env.sim import waves
from tests.mj_helpers import added_mass_body, set_state, vehicle_model

P = load_vehicle_params()
D = mujoco.mjtDisableBit
FIELDS = ("t", "position_ned", "quat", "nu", "nu_dot", "applied", "hydro", "wave_force", "env_raw")


def _old_added_mass(R: np.ndarray, f: float, Ma: np.ndarray) -> np.ndarray:
    """The lower triangle of T' (f M_A) T as the plugin summed it before: all 324 terms, in order."""
    A = np.zeros((6, 6))
    for I in range(6):  # noqa: E741 (the matrix row)
        bi, i = divmod(I, 3)
        for J in range(I + 1):
            bj, j = divmod(J, 3)
            s = 0.0
            for k in range(3):
                for l in range(3):  # noqa: E741
                    left = R[i, k] if bi == 0 else float(i == k)
                    right = R[j, l] if bj == 0 else float(j == l)
                    s += left * (f * Ma[3 * bi + k, 3 * bj + l]) * right
            A[I, J] = s
    return A


@pytest.mark.parametrize("depth", [3.0, 0.02])  # submerged (f = 1); broaching (f < 1)
def test_the_added_mass_is_the_full_double_sum_bit_for_bit(depth):
    m, d = vehicle_model()
    set_state(m, d, pos_ned=(0, 0, depth), euler=(0.3, -0.4, 1.1), nu=(1.5, 0.1, -0.1, 0.2, 0.1, -0.3))
    block = d.sensordata[physics_lib.VehiclePhysics(m, d).sensor_block]
    f = block[physics_lib.sensor_slice("environment")][1]  # the submerged fraction
    assert (f == 1.0) == (depth > 1)
    rigid = mujoco.MjData(m)  # M before the plugin adds to it: the same pose, mj_makeM only
    rigid.qpos[:] = d.qpos
    for stage in (mujoco.mj_kinematics, mujoco.mj_comPos, mujoco.mj_makeM):
        stage(m, rigid)
    A = _old_added_mass(d.xmat[1].reshape(3, 3), f, added_mass_body(P))
    for I in range(6):  # noqa: E741
        for a in range(m.M_rowadr[I], m.M_rowadr[I] + m.M_rownnz[I]):
            J = m.M_colind[a]
            assert d.M[a] == rigid.M[a] + A[I, J], (I, J)


def _random_states(m: mujoco.MjModel, n: int, seed: int) -> list[tuple]:
    """Poses near and below the surface, tilted, moving, with commands, current and D_out."""
    rng = np.random.default_rng(seed)
    out = []
    for r in range(n):
        qpos, qvel = np.zeros(m.nq), np.zeros(m.nv)
        qpos[0:2] = rng.uniform(-5, 5, 2)
        qpos[2] = -(rng.uniform(-0.3, 0.5) if r % 2 else rng.uniform(0.5, 3.0))
        quat = np.empty(4)
        mujoco.mju_euler2Quat(quat, rng.uniform(-1, 1, 3) * (0.8, 1.0, math.pi), "xyz")
        qpos[3:7] = quat
        qvel[0:6] = rng.uniform(-0.5, 0.5, 6) + (1.5, 0, 0, 0, 0, 0)
        if r % 4 == 0:  # straight and level: exact zeros in the lateral terms
            qvel[1:6], qpos[3:7] = 0, (1, 0, 0, 0)
        ctrl = np.concatenate([rng.uniform(-0.4, 0.4, m.nu - 1), rng.uniform(-5, 20, 1)])
        out.append((qpos, qvel, ctrl, rng.uniform(-0.3, 0.3, m.nuserdata), rng.uniform(0, 50)))
    return out


def _trace(m: mujoco.MjModel, block: slice, states: list[tuple], steps: int = 8) -> list[bytes]:
    d = mujoco.MjData(m)
    rows = []
    for qpos, qvel, ctrl, ud, t in states:
        mujoco.mj_resetData(m, d)
        d.qpos[:], d.qvel[:], d.ctrl[:], d.userdata[:], d.time = qpos, qvel, ctrl, ud, t
        mujoco.mj_forward(m, d)
        rows.append(np.concatenate([d.qacc, d.xmat[1], d.sensordata[block]]).tobytes())
        for _ in range(steps):
            mujoco.mj_step(m, d)
            rows.append(np.concatenate([d.qpos, d.qvel, d.qacc, d.plugin_state, [d.time]]).tobytes())
    return rows


@pytest.mark.parametrize(
    "kind",
    ["calm", "waves", "no_surface", "fin_servo", "euler"],
)
def test_the_stepping_model_steps_as_the_plant_model_bit_for_bit(kind):
    g = P.coef["g"]
    kwargs = {
        "calm": {},
        "waves": {"waves": waves.irregular(1.0, 6.0, components=8, seed=1, g=g)},
        "no_surface": {"surface": False},
        "fin_servo": {"fin_tau": 0.1, "fin_rate": 1.0},
        "euler": {"integrator": "Euler"},
    }[kind]
    p = Mujoco6DOF(scene=False, **kwargs)
    sm = stepping.physics_model(p)
    adr = int(sm.sensor_adr[0])
    states = _random_states(p.model, 8, seed=11)
    assert _trace(sm, slice(adr, adr + physics_lib.SENSOR_SIZE), states) == _trace(
        p.model, p.physics.sensor_block, states
    )


def test_what_the_stepping_model_leaves_out():
    p = Mujoco6DOF(scene=False)
    m = stepping.physics_model(p)
    assert m.ngeom == 0  # contacts are off and the inertia is the MJCF's <inertial>
    # the two sites the plugin reads the wet fractions at, named in its config (fin_site, prop_site)
    assert [m.site(i).name for i in range(m.nsite)] == ["fin_stern_starboard", "propeller"]
    assert list(m.actuator_trntype) == [mujoco.mjtTrn.mjTRN_JOINT] * 3  # no site Jacobian per stage
    assert m.opt.disableflags & D.mjDSBL_CONSTRAINT and m.opt.disableflags & D.mjDSBL_ACTUATION
    # an actuator with a gain keeps MuJoCo's actuation; contacts on keep the constraint solver
    root = model_lib.compose(scene=False)
    root.actuator.general[0].gainprm = [1.0]
    root.option.flag.contact = "enable"
    busy = model_lib.compile_model(root)
    assert stepping.idle_stages(busy) == 0


def test_a_fin_site_the_model_lacks_stops_loading_naming_the_key():
    root = model_lib.compose(scene=False)
    root.extension.plugin[0].instance[0].add("config", key="fin_site", value="wing")
    with pytest.raises(ValueError, match="config key 'fin_site' names site 'wing'"):
        model_lib.compile_model(root)


@pytest.mark.parametrize("models", ["one", "two"])
def test_the_period_in_c_equals_the_rollout_and_the_read_in_c_or_python(models):
    g = P.coef["g"]
    calm, sea = Mujoco6DOF(scene=False), Mujoco6DOF(scene=False, waves=waves.regular(1.0, 5.0, g=g))
    plants = [calm, sea, calm, sea] if models == "two" else [calm] * 4
    initials = [
        InitialState(position_ned=(0.0, 0.0, 0.3 * i), euler=(0.1, -0.2 * i, 0.3), nu=(1.5, 0, 0.1, 0, 0, 0))
        for i in range(4)
    ]
    in_c, read_in_c, in_python = (batched.MujocoBatch(plants) for _ in range(3))
    assert in_c._c_advance is not None and in_c._c_read is not None  # noqa: SLF001 (the shipped plugin has them)
    read_in_c._c_advance = None  # noqa: SLF001 (mujoco.rollout, then auv_forward_rows)
    in_python._c_advance = in_python._c_read = None  # noqa: SLF001 (mujoco.rollout, then mj_forward in Python)
    batches = (in_c, read_in_c, in_python)
    rng = np.random.default_rng(2)
    for b in batches:
        b.reset(initials)
    for k in range(4):  # all runs, then some (in another order); one, two physics steps a period
        for idx in (np.arange(4), np.array([3, 0, 1])):
            steps = 1 + k % 2
            cmd = rng.uniform(-0.2, 0.2, (len(idx), 3)) + (0, 0, 9.0)
            dist = rng.uniform(-1, 1, (len(idx), steps, 4))
            a, *others = (b.advance(0.01 * steps, cmd, dist, idx=idx) for b in batches)
            for b in others:
                for field in FIELDS:
                    assert np.array_equal(getattr(a, field), getattr(b, field)), field
    # a pitch moment MuJoCo cannot integrate (its reset) fails that run alone, one that spins the hull
    # past the rate limit fails it after its state is written: the same words and states every way
    dist = np.zeros((4, 1, 4))
    dist[2, 0, 0], dist[1, 0, 0] = 1e300, 1e7
    states = [b.advance(0.01, np.tile([0.0, 0.0, 9.0], (4, 1)), dist) for b in batches]
    for b, st in zip(batches, states):
        assert list(b.diverged) == [False, True, True, False]
        assert b.errors == in_c.errors
        assert b.errors[2].startswith("MuJoCo found a non-finite or huge state in the period at t = ")
        assert b.errors[1].startswith("state diverged (speed above ")
        for field in FIELDS:
            assert np.array_equal(getattr(st, field), getattr(states[0], field)), field
    for b in batches:
        b.close()
