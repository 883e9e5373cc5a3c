"""Composes a vehicle's MuJoCo model (default the REMUS 100) with dm_control's PyMJCF.

PyMJCF keeps the model editable from Python (coefficients, fin limits, sensors, cameras) before it
is compiled; the MJCF files stay the single source of the vehicle's numbers and every change made
here is an explicit override of one of them.
"""

from __future__ import annotations

import math
import pathlib
from collections.abc import Mapping

import mujoco
from dm_control import mjcf

from auv_env.core.plugin import load_plugin
from auv_env.core.vehicle import Vehicle, load_vehicle, model_timestep

INTEGRATORS = {
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}

#: the default vehicle's names (read from models/remus100; code that takes a vehicle uses its own,
#: through auv_env.sim.physics.VehiclePhysics); kept for modules that index the default model directly
_DEFAULT = load_vehicle()
#: names of the three command actuators, in Command order
ACTUATORS = _DEFAULT.actuators
#: userdata layout read by the plugin: current in NED, then the body-frame disturbance wrench
#: (by name: auv_env.sim.physics.USERDATA)
USERDATA_CURRENT = slice(0, 3)
USERDATA_WRENCH = slice(3, 9)
#: welded, massless fin bodies: their actuator and the body axis each turns about (1: y, 2: z)
FIN_BODIES = {f.body: (ACTUATORS[f.command_index], f.axis) for f in _DEFAULT.fins}
#: the vehicle body (the one carrying the plugin instance)
VEHICLE_BODY = _DEFAULT.body
#: the 6-DOF plant's default physics step [s]: the ``<option timestep>`` of the default vehicle's MJCF
#: (models/remus100/remus100.xml; 10 ms RK4 is within 1e-7 m and rad of the reference ODE over 100 s,
#: benchmarks/timestep_study.py)
DEFAULT_TIMESTEP = model_timestep(_DEFAULT.mjcf)


def _format(value: float | str) -> str:
    if isinstance(value, str):
        return value
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return repr(float(value))


def plugin_config(root: mjcf.RootElement) -> dict[str, mjcf.Element]:
    """The hydrodynamics plugin's ``<config>`` elements by key."""
    inst = root.extension.plugin[0].instance[0]
    return {c.key: c for c in inst.config}


def set_plugin_config(root: mjcf.RootElement, overrides: Mapping[str, float | str]) -> None:
    """Overrides plugin coefficients (numbers or strings such as ``inf`` or a ``terms`` list).

    Raises:
        KeyError: a key the plugin does not have (the message lists the known keys).
    """
    cfg = plugin_config(root)
    for key, value in overrides.items():
        if key not in cfg:
            raise KeyError(f"unknown vehicle parameter {key!r}; known: {', '.join(sorted(cfg))}")
        cfg[key].value = _format(value)


def compose(
    *,
    scene: bool = True,
    timestep: float = DEFAULT_TIMESTEP,
    integrator: str = "RK4",
    overrides: Mapping[str, float | str] | None = None,
    path: str | pathlib.Path | None = None,
    vehicle: Vehicle | str | None = None,
) -> mjcf.RootElement:
    """The model as a PyMJCF tree, with the given options and coefficient overrides.

    Args:
        scene: include water surface, seabed, lights and cameras (scene.xml) or the vehicle alone.
        timestep: physics step [s].
        integrator: one of ``Euler``, ``RK4``, ``implicit``, ``implicitfast``.
        overrides: plugin config key -> value (e.g. ``{"B": 302, "fin_limit": "inf"}``).
        path: an MJCF file to load instead of the vehicle's.
        vehicle: the vehicle whose ``scene.xml`` or MJCF is loaded (a
            :class:`~auv_env.core.vehicle.Vehicle`, a name or a folder); None: the default vehicle.
    """
    if integrator not in INTEGRATORS:
        raise ValueError(f"unknown integrator {integrator!r}; choose one of {', '.join(INTEGRATORS)}")
    if not (timestep > 0 and math.isfinite(timestep)):
        raise ValueError(f"timestep must be a positive number of seconds, got {timestep!r}")
    if path is None:
        v = vehicle if isinstance(vehicle, Vehicle) else load_vehicle(vehicle)
        path = v.scene if scene else v.mjcf
    root = mjcf.from_path(str(path))
    root.option.timestep = timestep
    root.option.integrator = integrator
    if overrides:
        set_plugin_config(root, overrides)
    return root


def compile_model(root: mjcf.RootElement) -> mujoco.MjModel:
    """Compiles a PyMJCF tree (the hydrodynamics plugin is registered first)."""
    load_plugin()
    return mujoco.MjModel.from_xml_string(root.to_xml_string(), assets=root.get_assets())


def build_model(**kwargs) -> mujoco.MjModel:
    """``compile_model(compose(**kwargs))``."""
    return compile_model(compose(**kwargs))
