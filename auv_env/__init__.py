"""AUV testbed: the REMUS 100 in MuJoCo with Prestero's 6-DOF hydrodynamics.

Importing the package registers the hydrodynamics engine plugin with MuJoCo.
"""

import os

# headless rendering by default (EGL works on CPU with Mesa); must precede dm_control's import
os.environ.setdefault("MUJOCO_GL", "egl")

from auv_env._plugin import PLUGIN_NAME, load_plugin  # noqa: E402

load_plugin()

__all__ = ["PLUGIN_NAME", "load_plugin"]
__version__ = "0.1.0"
