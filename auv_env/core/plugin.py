"""Loads the compiled hydrodynamics plugin into MuJoCo (once per process)."""

from __future__ import annotations

import os
import pathlib
import sysconfig

import mujoco

PLUGIN_NAME = "auv.remus100.hydrodynamics"
#: force parts published by the plugin sensor, in its output order (src/remus_hydro.c)
HYDRO_PARTS = ("added_mass", "drag", "lift", "fins", "propulsion", "hydrostatics", "transport", "disturbance")
#: body-frame force components of each part
AXES = ("X", "Y", "Z", "K", "M", "N")
_LIB_NAME = "libremus_hydro.so"
_loaded: pathlib.Path | None = None


def plugin_library_path() -> pathlib.Path:
    """Path of the plugin shared library.

    In order: $AUV_PLUGIN_LIBRARY; the copy beside this module (an installed package); the copy
    in this interpreter's site-packages (when the source tree is imported in a development
    checkout next to an installed package).
    """
    env = os.environ.get("AUV_PLUGIN_LIBRARY")
    if env:
        return pathlib.Path(env)
    candidates = [pathlib.Path(__file__).resolve().parent.parent / "_lib" / _LIB_NAME]
    for key in ("platlib", "purelib"):
        candidates.append(pathlib.Path(sysconfig.get_paths()[key]) / "auv_env" / "_lib" / _LIB_NAME)
    for c in candidates:
        if c.is_file():
            return c
    return candidates[0]


def load_plugin() -> pathlib.Path:
    """Registers the plugin with MuJoCo; later calls are no-ops.

    Raises:
        FileNotFoundError: the library is missing (the package was not installed with pip).
    """
    global _loaded
    if _loaded is not None:
        return _loaded
    path = plugin_library_path()
    if not path.is_file():
        raise FileNotFoundError(
            f"hydrodynamics plugin library not found at {path}; install the package with "
            "`pip install .` so that its native code is compiled"
        )
    mujoco.mj_loadPluginLibrary(str(path))
    _loaded = path
    return path
