"""Registers ``auv_testbed/DepthTracking-v0`` with Gymnasium (when Gymnasium is installed).

``import auv_env`` calls :func:`register_envs`, so
``gymnasium.make("auv_env:auv_testbed/DepthTracking-v0")`` (Gymnasium imports the module named
before the colon) needs no import of ours first.
Registration is lazy: the environment's module is imported when an environment is made.
``gymnasium.make_vec(ENV_ID, num_envs=N, vectorization_mode="vector_entry_point", ...)`` makes the
vector environment on the batch engine (:mod:`auv_env.envs.gym_vector`); ``vectorization_mode="sync"``
Gymnasium's ``SyncVectorEnv`` over N single environments.
"""

from __future__ import annotations

#: the id under which the environment is registered
ENV_ID = "auv_testbed/DepthTracking-v0"
#: where Gymnasium finds the environment class
ENTRY_POINT = "auv_env.envs.gym_env:DepthTrackingEnv"
#: where ``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")`` finds the vector environment
VECTOR_ENTRY_POINT = "auv_env.envs.gym_vector:DepthTrackingVectorEnv"


def register_envs() -> bool:
    """Registers the testbed's environments unless already registered; False if Gymnasium is absent."""
    try:
        from gymnasium.envs.registration import register, registry
    except ImportError:
        return False
    if ENV_ID not in registry:
        register(id=ENV_ID, entry_point=ENTRY_POINT, vector_entry_point=VECTOR_ENTRY_POINT)
    return True
