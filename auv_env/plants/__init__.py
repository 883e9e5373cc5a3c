"""Vehicle models behind one interface (:class:`~auv_env.plants.base.Plant`).

* :mod:`~auv_env.plants.mujoco6dof`: the REMUS 100 in MuJoCo with Prestero's full 6-DOF hydrodynamics.
* :mod:`~auv_env.plants.reduced3`: the paper's reduced vertical-plane model (eq. 2), RK4.
"""
