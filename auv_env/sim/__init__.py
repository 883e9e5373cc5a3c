"""The simulated world around one vehicle: its MuJoCo model, the sea, the inputs and the sensors.

* :mod:`~auv_env.sim.model`: composes a vehicle's MuJoCo model (MJCF, dm_control's PyMJCF).
* :mod:`~auv_env.sim.physics`: one vehicle in MuJoCo by name (:class:`VehiclePhysics`).
* :mod:`~auv_env.sim.environment`: water surface, sea floor and the ``env.*`` signals.
* :mod:`~auv_env.sim.waves`: regular and irregular (JONSWAP, Pierson-Moskowitz) waves.
* :mod:`~auv_env.sim.references`: reference signals (depth, heading, speed) over time.
* :mod:`~auv_env.sim.disturbances`: pitch moments, currents, waves and measurement noise.
* :mod:`~auv_env.sim.sensors`, :mod:`~auv_env.sim.sensors_batch`: what the controller measures,
  for one run and for N at once.
"""

from auv_env.sim.waves import WaveField

# the model and physics modules are not re-exported: they load dm_control's PyMJCF, and importing
# the sea, the inputs or the sensors must not
__all__ = ["WaveField"]
