"""Loads the compiled hydrodynamics plugin into MuJoCo (once per process)."""

from __future__ import annotations

import os
import pathlib

import mujoco

PLUGIN_NAME = "auv.remus100.hydrodynamics"
_LIB_NAME = "libremus_hydro.so"
_loaded: pathlib.Path | None = None


def plugin_library_path() -> pathlib.Path:
    """Path of the plugin shared library: $AUV_PLUGIN_LIBRARY, else the one installed with auv_env."""
    env = os.environ.get("AUV_PLUGIN_LIBRARY")
    if env:
        return pathlib.Path(env)
    return pathlib.Path(__file__).resolve().parent / "_lib" / _LIB_NAME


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
