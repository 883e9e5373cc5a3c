"""Flying a bound's optimum on the 6-DOF plant (shared by test_bound and test_bound_waves)."""

from __future__ import annotations

import numpy as np

from auv_env.core.contracts import Command, Disturbance, Measurement, Reference
from auv_env.scenario import build
from controllers.heading_pd import HeadingPd


def fly_optimum(settings, result, interval: float, gains=(2.0, 1.0, 2.0)) -> float:
    """Max |depth error to the optimum| [m]: the optimal fin and thrust on the 6-DOF plant.

    A small feedback on pitch, depth and pitch rate along the optimum keeps the open-loop unstable
    vehicle on it, and a heading loop holds the yaw. The plant has the scenario's own D_out and
    current (calm when it has none) and, through its model, its own sea.

    Args:
        settings: the resolved scenario the bound was computed for.
        result: the bound (:func:`auv_env.analysis.bound.compute_bound`).
        interval: the bound's shooting interval [s] (its thrust is held per interval).
        gains: feedback gains on (pitch, depth, pitch rate).
    """
    kt, kz, kq = gains
    nodes = result.nodes
    plant = build.make_plant(settings)
    dist = build.make_disturbance(settings)
    at = dist.at if dist is not None else (lambda _t, calm=Disturbance(): calm)
    state = plant.reset(build.make_initial(settings))
    heading = HeadingPd()
    ts, errs = 0.01, []
    for k in range(round(settings["duration"] / ts)):
        t = k * ts
        z, th, q = (np.interp(t, nodes["t"], nodes[n]) for n in ("z", "theta", "q"))
        meas = Measurement.from_state(state)
        errs.append(meas.depth - z)
        ds = np.interp(t + ts / 2, nodes["t"], nodes["delta_s"])
        ds += kt * (meas.theta - th) - kz * (meas.depth - z) + kq * (meas.q - q)
        thrust = nodes["thrust"][min(int(t / interval), len(nodes["thrust"]) - 1)]
        dr = heading.step(meas, Reference(depth=0.0)).delta_r
        state = plant.advance_sampled(ts, Command(delta_s=ds, delta_r=dr, thrust=thrust), at, t)
    return float(np.max(np.abs(errs)))
