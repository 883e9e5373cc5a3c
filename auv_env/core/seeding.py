"""How a run's seed becomes its random streams: one for the measurement noise, one for the disturbances.

Every path that runs a scenario (the runner, the batch engine, the dm_env and Gymnasium
environments) splits a seed this way, so that the same seed gives the same noise and disturbances
whichever path runs it.
"""

from __future__ import annotations

import numpy as np


def seed_rngs(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """The (noise, disturbance) generators of ``seed``: two children of its ``SeedSequence``."""
    noise_ss, dist_ss = np.random.SeedSequence(seed).spawn(2)
    return np.random.default_rng(noise_ss), np.random.default_rng(dist_ss)
