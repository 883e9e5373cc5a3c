"""MuJoCo's profiler timer: off in the sweep's own processes, with the same physics bit for bit."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from auv_env.core import mujoco_timer


def _child(code: str) -> str:
    """Runs ``code`` in a fresh interpreter (the timer is process-wide) and returns its stdout."""
    cmd = [sys.executable, "-c", textwrap.dedent(code)]
    return subprocess.run(cmd, capture_output=True, text=True, check=True).stdout.strip()


def test_the_bindings_set_the_timer_and_switch_off_clears_it_once():
    if not mujoco_timer.is_on():
        pytest.skip("this MuJoCo build sets no profiler timer")
    printed = _child(
        """
        from auv_env.core import mujoco_timer
        t = mujoco_timer
        print(t.is_on(), t.switch_off(), t.is_on(), t.switch_off())
        """
    )
    assert printed == "True True False False"


def test_the_6dof_step_is_the_same_bit_for_bit_without_the_timer():
    """200 RK4 steps of the 6-DOF stepping model from trim, with the timer and without it."""
    code = """
        import sys
        import numpy as np
        import mujoco
        from auv_env.core import mujoco_timer
        from auv_env.plants import stepping
        from auv_env.plants.mujoco6dof import Mujoco6DOF

        if sys.argv[-1] == "off":
            mujoco_timer.switch_off()
        m = stepping.physics_model(Mujoco6DOF(scene=False, timestep=0.01))
        d = mujoco.MjData(m)
        d.qvel[0] = 1.54
        d.ctrl[:] = 0.05
        for _ in range(200):
            mujoco.mj_step(m, d)
        state = np.concatenate([d.qpos, d.qvel]).tobytes().hex()
        print(mujoco_timer.is_on(), state, float(d.timer[0].duration))
        """
    outs = {}
    for mode in ("on", "off"):
        r = subprocess.run(
            [sys.executable, "-c", textwrap.dedent(code), mode], capture_output=True, text=True, check=True
        )
        outs[mode] = r.stdout.split()
    on, off = outs["on"], outs["off"]
    assert on[0] == "True" and off[0] == "False"
    assert on[1] == off[1]  # qpos and qvel bit for bit
    assert float(off[2]) == 0.0  # no profiler time accumulated without the clock
    assert np.isfinite(float(on[2]))
