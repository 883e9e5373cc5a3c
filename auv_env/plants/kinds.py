"""Plant kinds by name: how a scenario's ``[plant]`` table becomes a plant, and what each kind models.

A plant kind is a :class:`PlantKind` subclass registered by its ``kind`` (``plant.kind`` in scenario
files): it builds the plant from typed settings (:class:`PlantSettings`) and says what the plant
models (fin dynamics, the sea, a constant surge speed), so that validation, the diagnostics and the
build ask the kind instead of comparing names. Third-party plants register through the entry-point
group ``auv_testbed.plants``::

    [project.entry-points."auv_testbed.plants"]
    my_plant = "my_package.plants:MyPlantKind"
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from typing import Any, ClassVar

from auv_env.core import registry as registry_lib
from auv_env.core.paper_constants import U_C
from auv_env.core.vehicle import DEFAULT_VEHICLE, load_vehicle, model_timestep
from auv_env.plants.base import Plant


@dataclasses.dataclass(frozen=True)
class PlantSettings:
    """What a plant is built from: the resolved ``[plant]``, ``[actuators]``, ``[environment]`` tables.

    Attributes:
        kind: the plant kind.
        timestep: physics step [s].
        integrator: MuJoCo integrator name (plants that integrate otherwise ignore it).
        surge_speed: constant surge speed [m/s] of plants that fly at one (:attr:`PlantKind.constant_surge`).
        vehicle: the vehicle (``plant.vehicle``: a folder of ``models/`` by name, or a vehicle folder).
        overrides: vehicle coefficients replacing the model file's, by plugin config key.
        fin_limit: fin deflection limit [rad] (inf: unlimited).
        fin_tau: fin lag time constant [s] (0: none).
        fin_rate: fin rate limit [rad/s] (inf: none).
        surface: a free surface at depth 0.
        floor_depth: depth of a rigid sea floor [m] (inf: none).
        waves: the wave field (``auv_env.sim.waves.WaveField``), or None for calm water.
    """

    kind: str
    timestep: float = 0.005
    integrator: str = "RK4"
    surge_speed: float = U_C
    vehicle: str = DEFAULT_VEHICLE
    overrides: Mapping[str, float | str] = dataclasses.field(default_factory=dict)
    fin_limit: float = math.inf
    fin_tau: float = 0.0
    fin_rate: float = math.inf
    surface: bool = True
    floor_depth: float = math.inf
    waves: Any = None

    @classmethod
    def from_scenario(cls, settings: Mapping[str, Any], waves: Any = None) -> PlantSettings:
        """The plant settings of a resolved scenario (``waves``: its built wave field)."""
        plant, act = settings["plant"], settings["actuators"]
        env = settings.get("environment", {})
        return cls(
            kind=plant["kind"],
            timestep=plant["timestep"],
            integrator=plant["integrator"],
            surge_speed=plant["surge_speed"],
            vehicle=plant.get("vehicle", DEFAULT_VEHICLE),
            overrides=dict(plant["overrides"]),
            fin_limit=act["fin_limit"],
            fin_tau=act["fin_tau"],
            fin_rate=act["fin_rate"],
            surface=bool(env.get("surface", True)),
            floor_depth=env.get("floor_depth", math.inf),
            waves=waves,
        )


class PlantKind:
    """A registered plant kind: its name, what it models, and how to build it."""

    #: registry name (``plant.kind``)
    kind: ClassVar[str] = ""
    #: what the kind is, one phrase for the scenario docs
    scenario_doc: ClassVar[str] = ""
    #: it models the fins' lag and rate limit (``actuators.fin_tau``, ``actuators.fin_rate``)
    fin_dynamics: ClassVar[bool] = False
    #: it models the sea: the free surface, a floor and waves (``[environment]``, ``disturbance.waves``)
    sea: ClassVar[bool] = False
    #: it flies at the constant surge speed ``plant.surge_speed`` (the reduced model's U_c)
    constant_surge: ClassVar[bool] = False
    #: the paper's assumptions are measured on its runs (``diag.*`` columns, auv_env.loop.diagnostics)
    assumption_diagnostics: ClassVar[bool] = False
    #: wall time of one physics step [s] for the run-cost model (``auv_env.scenario.cost``), on
    #: this project's machine kind (2 cores, x86_64, under load); None: not declared (the cost
    #: model then takes the slowest built-in kind's)
    step_cost_s: ClassVar[float | None] = None

    #: the plant class, ``"module:attribute"`` (imported when a plant is made, so that the kinds
    #: and the schema that lists them load no plant)
    plant_class: ClassVar[str] = ""

    @classmethod
    def make(cls, settings: PlantSettings) -> Plant:
        """The plant."""
        raise NotImplementedError

    @classmethod
    def plant_type(cls) -> type[Plant]:
        """The class :attr:`plant_class` names (its module imported)."""
        return registry_lib.load_target(cls.plant_class)

    @classmethod
    def default_timestep(cls) -> float:
        """The physics step [s] of a scenario that does not state ``plant.timestep`` (5 ms)."""
        return PlantSettings.timestep


class Reduced3Kind(PlantKind):
    """The reduced 3-state model of the paper's eq. (2)."""

    kind = "reduced3"
    scenario_doc = "the paper's eq. (2) (z, theta, q at constant surge speed)"
    constant_surge = True
    step_cost_s = 200e-6  # the numpy RK4 step
    plant_class = "auv_env.plants.reduced3:Reduced3"

    @classmethod
    def make(cls, settings: PlantSettings) -> Plant:
        """:class:`~auv_env.plants.reduced3.Reduced3`, the overrides applied to the model file's values."""
        vehicle = load_vehicle(settings.vehicle).with_overrides(settings.overrides)
        params = vehicle.params
        return cls.plant_type()(
            timestep=settings.timestep,
            U_c=settings.surge_speed,
            fin_limit=settings.fin_limit,
            params=params,
            vehicle=vehicle,
        )


class Mujoco6dofKind(PlantKind):
    """The full 6-DOF model in MuJoCo with the hydrodynamics plugin."""

    kind = "mujoco6dof"
    scenario_doc = "the full 6-DOF MuJoCo model"
    fin_dynamics = True
    sea = True
    assumption_diagnostics = True
    step_cost_s = 35e-6  # RK4 with the plugin
    plant_class = "auv_env.plants.mujoco6dof:Mujoco6DOF"

    @classmethod
    def default_timestep(cls) -> float:
        """The default vehicle MJCF's ``<option timestep>`` (10 ms, ``sim.model.DEFAULT_TIMESTEP``)."""
        return _default_vehicle_timestep()

    @classmethod
    def make(cls, settings: PlantSettings) -> Plant:
        """:class:`~auv_env.plants.mujoco6dof.Mujoco6DOF` (no scene: the vehicle in open water)."""
        floor = settings.floor_depth
        return cls.plant_type()(
            timestep=settings.timestep,
            integrator=settings.integrator,
            fin_limit=settings.fin_limit,
            fin_tau=settings.fin_tau,
            fin_rate=settings.fin_rate,
            overrides=dict(settings.overrides),
            scene=False,
            surface=settings.surface,
            floor_depth=floor if math.isfinite(floor) else None,
            waves=settings.waves,
            vehicle=settings.vehicle,
        )


@functools.cache
def _default_vehicle_timestep() -> float:
    """The default vehicle MJCF's step, read once per process (each scenario resolve asks for it)."""
    return model_timestep(load_vehicle().mjcf)


#: the built-in kinds, in the order the scenario docs list them
BUILTINS: tuple[type[PlantKind], ...] = (Reduced3Kind, Mujoco6dofKind)


def registry(entry_points: bool = True) -> Any:
    """The plant kinds: the built-ins and the entry points of ``auv_testbed.plants``."""
    return registry_lib.build("plant", BUILTINS, PlantKind, entry_points=entry_points)


def kind_of(settings: Mapping[str, Any], registry_: Any = None) -> type[PlantKind]:
    """The plant kind of a resolved scenario (or of its ``[plant]`` table)."""
    plant = settings.get("plant", settings)
    return registry_lib.lookup(registry, plant["kind"], registry_)


def first_with(capability: str, registry_: Any = None) -> str:
    """The first registered kind that has ``capability`` (for "use plant.kind = ..." hints)."""
    reg = registry_ or registry()
    return next((k for k, c in reg.classes().items() if getattr(c, capability, False)), "")
