"""AUV testbed: the REMUS 100 in MuJoCo with Prestero's 6-DOF hydrodynamics.

Importing the package registers the hydrodynamics engine plugin with MuJoCo and, where Gymnasium
is installed, the environment ``auv_testbed/DepthTracking-v0`` (:mod:`auv_env.envs.gym_env`).
"""

import os

# headless rendering by default (EGL works on CPU with Mesa); must precede dm_control's import
os.environ.setdefault("MUJOCO_GL", "egl")

from auv_env.core.plugin import PLUGIN_NAME, load_plugin  # noqa: E402

load_plugin()

from auv_env.envs.gym_registration import register_envs  # noqa: E402

register_envs()

from auv_env.core.version import __version__  # noqa: E402

__all__ = ["PLUGIN_NAME", "__version__", "load_plugin"]
