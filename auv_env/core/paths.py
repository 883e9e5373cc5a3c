"""Where the package's data files live (installed copy first, then the source tree)."""

from __future__ import annotations

import pathlib

#: the ``auv_env`` package folder (this module lives in ``auv_env/core/``)
_PKG = pathlib.Path(__file__).resolve().parent.parent


def _first_existing(*candidates: pathlib.Path) -> pathlib.Path:
    for c in candidates:
        if c.exists():
            return c
    return candidates[0]


def models_dir() -> pathlib.Path:
    """The ``models/`` folder (``auv_env/models`` when installed)."""
    return _first_existing(_PKG / "models", _PKG.parent / "models")


def scenarios_dir() -> pathlib.Path:
    """The ``scenarios/`` folder (``auv_env/scenarios`` when installed)."""
    return _first_existing(_PKG.parent / "scenarios", _PKG / "scenarios")


def remus100_xml() -> pathlib.Path:
    """The REMUS 100 vehicle MJCF."""
    return models_dir() / "remus100" / "remus100.xml"


def scene_xml() -> pathlib.Path:
    """The scene MJCF (vehicle, water surface, seabed, lights, cameras)."""
    return models_dir() / "remus100" / "scene.xml"
