"""AUV testbed: the REMUS 100 in MuJoCo with Prestero's 6-DOF hydrodynamics.

Importing the package registers the hydrodynamics engine plugin with MuJoCo.
"""

from auv_env._plugin import PLUGIN_NAME, load_plugin

load_plugin()

__all__ = ["PLUGIN_NAME", "load_plugin"]
__version__ = "0.1.0"
