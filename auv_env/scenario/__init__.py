"""Scenario files: one TOML file describes a run (or, with ``[sweep]``, many).

* :mod:`~auv_env.scenario.schema`: every key, with type, unit, default, range and meaning.
* :mod:`~auv_env.scenario.load`: reading a file or TOML text into a :class:`Scenario`.
* :mod:`~auv_env.scenario.resolve`: key paths, ``--set`` overrides, validation and resolution.
* :mod:`~auv_env.scenario.sweep`: grids and Monte Carlo draws, run ids and seeds.
* :mod:`~auv_env.scenario.sweep_template`: a sweep's runs resolved from its first run's walk.
* :mod:`~auv_env.scenario.run_raw`: a sweep's runs' raw settings, its swept values set on their paths.
* :mod:`~auv_env.scenario.draws`: a uniform key's draws for all draw indices at once (NumPy's numbers).
* :mod:`~auv_env.scenario.build`: settings -> plant, controller, references, disturbances; the run.
* :mod:`~auv_env.scenario.controllers`: controller tables -> controllers (through the registry).
* :mod:`~auv_env.scenario.vehicle_defaults`, :mod:`~auv_env.scenario.timestep_default`,
  :mod:`~auv_env.scenario.plant_checks`, :mod:`~auv_env.scenario.cost`: defaults that follow the
  vehicle and plant, checks of overrides, the predicted cost of a run.
* :mod:`~auv_env.scenario.vehicle_model`: a vehicle folder's scene compiled once at validation.
* :mod:`~auv_env.scenario.errors`: :class:`ScenarioError`, every problem in one message.
* :mod:`~auv_env.scenario.docs`: ``scenarios/README.md`` generated from the schema.
"""

from auv_env.scenario.errors import ScenarioError
from auv_env.scenario.load import Scenario, load_scenario, loads_scenario
from auv_env.scenario.sweep import RunSpec, expand, run_id, single_run

__all__ = [
    "RunSpec",
    "Scenario",
    "ScenarioError",
    "expand",
    "load_scenario",
    "loads_scenario",
    "run_id",
    "single_run",
]
