"""The lowest layer: what every other layer speaks. Nothing here imports another layer.

* :mod:`~auv_env.core.contracts`: what passes between scenario, plant, controller and runner
  (:class:`Command`, :class:`Disturbance`, :class:`InitialState`, :class:`PlantState`,
  :class:`Measurement`, :class:`Reference`).
* :mod:`~auv_env.core.vehicle`: a vehicle folder read into a :class:`Vehicle` (its numbers from its
  MJCF); :func:`vehicle_of` the vehicle a scenario flies.
* :mod:`~auv_env.core.settings`, :mod:`~auv_env.core.fields`: typed settings of parts; typed,
  documented scenario keys.
* :mod:`~auv_env.core.registry`: parts by name (built-ins as ``"module:attribute"``, entry points).
* :mod:`~auv_env.core.frames`: the paper's frames (NED, SNAME) against MuJoCo's, the one place.
* :mod:`~auv_env.core.plugin`: loads the hydrodynamics engine plugin; its sensor layout.
* :mod:`~auv_env.core.mujoco_timer`: MuJoCo's profiler timer, off in the sweep's own processes.
* :mod:`~auv_env.core.columns`: every column of a run's log, with unit, group and meaning.
* :mod:`~auv_env.core.seeding`: a run's seed split into its noise and disturbance streams.
* :mod:`~auv_env.core.files`, :mod:`~auv_env.core.jsonvalues`: atomic writes; JSON of NaN and inf.
* :mod:`~auv_env.core.pieced_text`: the JSON text of a sweep's tables, made in pieces around the
  fields that change.
* :mod:`~auv_env.core.tables`: copies of nested tables that share what they do not change.
* :mod:`~auv_env.core.libm`, :mod:`~auv_env.core.paths`, :mod:`~auv_env.core.paper_constants`,
  :mod:`~auv_env.core.version`: array libm, data-file locations, the paper's constants, the version.
"""

from auv_env.core.contracts import Command, Disturbance, InitialState, Measurement, PlantState, Reference
from auv_env.core.seeding import seed_rngs
from auv_env.core.vehicle import Vehicle, load_vehicle, vehicle_of

__all__ = [
    "Command",
    "Disturbance",
    "InitialState",
    "Measurement",
    "PlantState",
    "Reference",
    "Vehicle",
    "load_vehicle",
    "seed_rngs",
    "vehicle_of",
]
