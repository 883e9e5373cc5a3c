"""Shared set-up of the sea tests: the reference ODE's :class:`Sea` from the model file."""

from __future__ import annotations

import math

import numpy as np

from auv_env.core.vehicle import load_vehicle_params
from tests.reference import prestero_ode as ref

HULL_KEYS = ("a", "a_offset", "b", "c", "c_offset", "n", "theta", "d", "x_nose")


def reference_sea(waves=None, slices: int = 2000) -> ref.Sea:
    """The reference ODE's sea with the model file's hull and g (and the given wave components)."""
    vp = load_vehicle_params()
    hull = {k: vp.coef[f"hull_{k}"] for k in HULL_KEYS}
    comps = np.zeros((0, 5)) if waves is None else np.asarray(waves.components)
    depth = math.inf if waves is None else waves.depth
    x_b = float(np.asarray(vp.r_B, dtype=float)[0])
    return ref.Sea(hull=hull, g=vp.coef["g"], waves=comps, slices=slices, depth=depth, x_b=x_b)
