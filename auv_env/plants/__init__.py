"""Vehicle models behind one interface (:class:`Plant`): the layer a controller flies.

* :mod:`~auv_env.plants.base`: the :class:`Plant` interface.
* :mod:`~auv_env.plants.mujoco6dof`: the REMUS 100 in MuJoCo with Prestero's full 6-DOF
  hydrodynamics (:class:`Mujoco6DOF`).
* :mod:`~auv_env.plants.reduced3`: the paper's reduced vertical-plane model, eq. 2 (:class:`Reduced3`).
* :mod:`~auv_env.plants.batched`: many runs advanced together in MuJoCo's C rollout.
* :mod:`~auv_env.plants.stepping`: the model the batch and the fast one-run path step.
* :mod:`~auv_env.plants.kinds`: plant kinds by name, as a scenario's ``[plant]`` names them.
* :mod:`~auv_env.plants.vplane`: the vehicle in the vertical plane in CasADi (``auv bound`` and
  ``nmpc_depth``; imports CasADi, so it is not re-exported here).
"""

from auv_env.plants.base import Plant, PlantDivergedError

# the plants themselves are not re-exported: importing the interface (or the kinds) must not load
# MuJoCo's model composition or the reduced model
__all__ = ["Plant", "PlantDivergedError"]
