"""Environments for learning-based control over the 6-DOF plant.

* :mod:`~auv_env.envs.dmenv`: a dm_control ``control.Environment`` (dm_env API).
* :mod:`~auv_env.envs.gym_env`: ``auv_testbed/DepthTracking-v0``, built from a scenario file.
* :mod:`~auv_env.envs.gym_vector`: the same as a vector environment (N vehicles in one call).
* :mod:`~auv_env.envs.gym_registration`: registers the Gymnasium id (where Gymnasium is installed).

Nothing is re-exported: importing ``auv_env`` registers the Gymnasium id through this package, and
that must not load Gymnasium or dm_control.
"""
