"""The sea around the vehicle: water surface, sea floor and the ``env.*`` signals of a run.

The physics lives in the engine plugin (``src/remus_hydro.c``, config keys ``surface`` and
``waves``) and in MuJoCo's contacts (the sea floor); this module puts the floor into a model,
reads the plugin's environment outputs and turns a run's ``env.*`` columns into events.

Frames: NED. The still-water surface is the plane at depth 0; ``env.eta`` is the wave elevation
*upward* [m] at the vehicle's horizontal position (positive: the surface is above its still level,
i.e. at NED depth ``-eta``).

Columns (one value per control sample, read at the sample time):

==========================  ======  ============================================================
``env.eta``                 m       wave elevation upward at the vehicle's horizontal position
``env.submerged_fraction``  -       submerged volume of the hull / whole hull volume
``env.hull_top``            m       height of the hull's highest point above the local surface
                                    (exact within reach of the surface, an upper bound below)
``env.broached``            -       1.0 while any part of the hull is above the local surface
``env.floating``            -       1.0 while the vehicle floats: broached, positively buoyant
                                    (B > W) and out of the water by at least half its reserve
                                    buoyancy, (1 - f) B >= (B - W) / 2
``env.floor_contact``       -       1.0 while the hull touches the sea floor (MuJoCo contact)
``env.wave_n/e/d``          m/s     wave orbital velocity at the centre of buoyancy (NED)
==========================  ======  ============================================================
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping

import numpy as np
from dm_control import mjcf

from auv_env.core import columns as columns_lib
from auv_env.core import paths
from auv_env.sim import model as model_lib

#: the sea-floor geom's name (in scene.xml, and when added to the bare vehicle)
FLOOR_GEOM = "seabed"
#: the water-surface geom's name in scene.xml (visual)
SURFACE_GEOM = "water_surface"
#: the still-water surface's NED depth [m] (the plugin's free surface is the MuJoCo plane z = 0)
SURFACE_DEPTH = 0.0
#: env.* columns, in order
COLUMNS = tuple(c.name for c in columns_lib.ENV)
#: layout of the plugin sensor's environment block (after 8 parts x 6, 3 applied values, 6 wave force)
ENV_OFFSET = 57
ENV_FIELDS = (
    "surface",
    "fraction",
    "eta",
    "top",
    "vw_n",
    "vw_e",
    "vw_d",
    "aw_n",
    "aw_e",
    "aw_d",
    "fin_wet",
    "prop_wet",
)
WAVE_FORCE_OFFSET = 51
#: events reported in the run's metrics (summary.json): env.<event>_time [s], env.<event>_first_t [s]
EVENTS = ("broached", "floating", "floor_contact")


def _floor_attributes() -> dict[str, str]:
    """Contact attributes of scene.xml's sea floor (friction, solref, solimp): the scene holds them."""
    root = ET.parse(paths.scene_xml()).getroot()
    geom = root.find(f".//geom[@name='{FLOOR_GEOM}']")
    if geom is None:
        raise ValueError(f"{paths.scene_xml()}: no geom named {FLOOR_GEOM!r}")
    return {k: geom.get(k) for k in ("friction", "solref", "solimp") if geom.get(k) is not None}


def add_floor(root: mjcf.RootElement, depth: float) -> None:
    """Puts a rigid sea floor at NED ``depth`` [m] into ``root`` and turns MuJoCo's contacts on.

    The floor is a plane colliding with the hull's collision capsule (class ``collision``), with the
    friction and contact softness of scene.xml's ``seabed`` geom. With the scene loaded, that geom is
    moved to ``depth``; for the bare vehicle a plane with the same attributes is added.

    Raises:
        ValueError: ``depth`` is not a positive, finite number.
    """
    if not (math.isfinite(depth) and depth > 0):
        raise ValueError(f"floor depth must be a positive number of metres, got {depth!r}")
    geom = root.find("geom", FLOOR_GEOM)
    if geom is None:
        attrs = _floor_attributes()
        geom = root.worldbody.add("geom", name=FLOOR_GEOM, type="plane", size=[200, 200, 10], group=1)
        for key, value in attrs.items():
            setattr(geom, key, [float(v) for v in value.split()])
    geom.pos = [0.0, 0.0, -float(depth)]
    geom.contype = 1
    geom.conaffinity = 1
    root.option.flag.contact = "enable"


def floor_depth(model) -> float | None:
    """NED depth [m] of a compiled model's colliding sea floor, or None (no floor, or it is visual only)."""
    import mujoco

    gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_GEOM)
    if gid < 0 or (model.geom_contype[gid] == 0 and model.geom_conaffinity[gid] == 0):
        return None
    if model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT:
        return None
    return float(-model.geom_pos[gid][2])


def scene_levels(settings: Mapping) -> dict[str, float | None]:
    """Where a scenario's water surface and floor are, for renderers and recordings.

    Args:
        settings: a resolved scenario.

    Returns:
        ``surface_depth`` (NED depth of the still-water surface [m], None when the surface is off)
        and ``floor_depth`` (NED depth of the floor [m], None when there is none).
    """
    env = settings.get("environment", {})
    floor = env.get("floor_depth")
    floor = math.inf if floor is None else float(floor)  # float(): also "inf" as summary.json holds it
    return {
        "surface_depth": SURFACE_DEPTH if env.get("surface", True) else None,
        "floor_depth": float(floor) if floor is not None and math.isfinite(floor) else None,
    }


def signals(env: np.ndarray, *, weight: float, buoyancy: float, floor_contact: bool) -> tuple[float, ...]:
    """The ``env.*`` values (in :data:`COLUMNS` order) from the plugin's environment block.

    Args:
        env: the plugin sensor's environment values (:data:`ENV_FIELDS`).
        weight: W [N].
        buoyancy: B [N].
        floor_contact: whether the hull touches the floor now.
    """
    surface, frac, eta, top = float(env[0]), float(env[1]), float(env[2]), float(env[3])
    broached = 1.0 if surface and top > 0 else 0.0
    floating = (
        1.0 if broached and buoyancy > weight and (1 - frac) * buoyancy >= 0.5 * (buoyancy - weight) else 0.0
    )
    return (
        eta,
        frac,
        top,
        broached,
        floating,
        1.0 if floor_contact else 0.0,
        float(env[4]),
        float(env[5]),
        float(env[6]),
    )


def event_metrics(columns: Mapping[str, np.ndarray]) -> dict[str, float]:
    """``env.<event>_time`` (time spent in the event [s]) and ``env.<event>_first_t`` ([s], NaN if never).

    Events: :data:`EVENTS`. Empty if the run has no ``env.*`` columns (e.g. the reduced plant).
    """
    if "env.broached" not in columns:
        return {}
    t = np.asarray(columns["t"])
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    out: dict[str, float] = {}
    for name in EVENTS:
        on = np.asarray(columns[f"env.{name}"]) > 0.5
        out[f"env.{name}_time"] = float(np.count_nonzero(on) * dt)
        out[f"env.{name}_first_t"] = float(t[np.argmax(on)]) if on.any() else math.nan
    eta = np.asarray(columns["env.eta"])
    out["env.max_abs_eta"] = float(np.max(np.abs(eta))) if len(eta) else math.nan
    return out


def scene_model(settings: Mapping):
    """The compiled scene (scene.xml) of a scenario for renderers: the seabed at its floor depth.

    Renderers (:func:`auv_env.views.render.render_trajectory`, ``model=``) draw the water surface plane
    at depth 0 and the seabed where the scenario's floor is (30 m, scene.xml's, when it has none).
    """
    root = model_lib.compose(scene=True)
    floor = scene_levels(settings)["floor_depth"]
    if floor is not None:
        add_floor(root, floor)
    return model_lib.compile_model(root)
