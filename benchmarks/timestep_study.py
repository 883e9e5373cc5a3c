"""What RK4 at 5, 10 and 20 ms costs in accuracy: the 6-DOF plant against the reference ODE.

Usage::

    python benchmarks/timestep_study.py                    # 100 s open loop and closed loop
    python benchmarks/timestep_study.py --duration 30

The reference is the independent implementation of Prestero's model in the tests
(``tests/reference/prestero_ode.py``, scipy DOP853 at rtol 1e-11). Open loop: from the trim state
with the fins at +5 deg / 0 (the vehicle is open-loop unstable, so differences grow). Closed loop:
``pid_depth`` + ``heading_pd`` + ``speed_pi`` (their defaults) flying the paper's depth sine with the
controller at 20 ms (the longest step studied must divide the control period), the reference ODE
integrated over each control period from its own state with the command the controller computed
from that state. Reported: the largest position [m] and Euler-angle [rad] difference over the run,
sampled every control period (open loop: every 0.5 s), and the goal (1 mm, 1e-4 rad). The plant
runs in unbounded water (``surface=False``), as the reference ODE does. The reference runs (open
and closed loop) do not depend on the step studied: each is integrated once and compared with
every step.
"""

from __future__ import annotations

import argparse
import math
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from reference import prestero_ode as ref  # noqa: E402

from auv_env.core.contracts import Command, InitialState  # noqa: E402
from auv_env.plants.mujoco6dof import Mujoco6DOF  # noqa: E402


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


START = InitialState(position_ned=(0, 0, 5.0), euler=(0, 0, 0), nu=(1.5436, 0, 0, 0, 0, 0))


_REFERENCE: dict[tuple, np.ndarray] = {}  # the reference runs, integrated once per setting


def open_loop(
    dt: float, duration: float, ds: float = math.radians(5), dr: float = 0.0, integrator: str = "RK4"
) -> tuple[float, float]:
    """Largest (position [m], angle [rad]) difference, every 0.5 s, fins held (MuJoCo's ``integrator``)."""
    params = ref.canonical_params()
    t_eval = np.arange(0.0, duration + 1e-9, 0.5)
    controls = dict(delta_s=ds, delta_r=dr, thrust=3.86, d_out=0.0, current_ned=(0.0, 0.0, 0.0))
    key = ("open", duration, ds, dr)
    if key not in _REFERENCE:
        _REFERENCE[key] = ref.simulate(
            ref.trim_state(depth=5.0, u=1.5436), duration, params, controls, t_eval=t_eval
        )[1]
    X = _REFERENCE[key]
    plant = Mujoco6DOF(timestep=dt, integrator=integrator, fin_limit=None, surface=False)
    plant.reset(START)
    pos = ang = 0.0
    for k in range(1, len(t_eval)):
        s = plant.advance(0.5, Command(ds, dr, 3.86))
        pos = max(pos, float(np.max(np.abs(s.position_ned - X[k, :3]))))
        ang = max(ang, float(np.max(np.abs(_wrap(s.euler - X[k, 3:6])))))
    return pos, ang


def _measurement(t: float, x: np.ndarray):  # noqa: ANN202
    from auv_env.core.contracts import Measurement

    phi, theta, psi = x[3:6]
    depth_rate = float((ref.rotation(phi, theta, psi) @ x[6:9])[2])
    return Measurement(t, float(x[2]), depth_rate, *(float(v) for v in x[3:6]), *(float(v) for v in x[6:12]))


def closed_loop(
    dt: float, duration: float, period: float = 0.02, integrator: str = "RK4"
) -> tuple[float, float]:
    """Largest (position [m], angle [rad]) difference of the two closed loops, every control period."""
    from auv_env.core.contracts import Reference
    from auv_env.sim.references import paper_depth_reference
    from controllers import make_composite

    zref = paper_depth_reference()
    params = ref.canonical_params()
    n = round(duration / period)
    kw = {"sample_time": period}

    def composite():  # noqa: ANN202
        return make_composite(
            "pid_depth", "heading_pd", "speed_pi", depth_params=kw, heading_params=kw, speed_params=kw
        )

    def reference(k: int) -> Reference:
        z = zref.at(k * period)
        return Reference(z.value, z.d1, z.d2, z.d3, 0.0, 0.0, 1.5436)

    key = ("closed", duration, period)
    if key not in _REFERENCE:  # the reference closed loop: the ODE flown by its own controller
        c_ref = composite()
        x = ref.trim_state(depth=5.0, u=1.5436)
        xs = np.empty((n, len(x)))
        for k in range(n):
            cmd_ref = c_ref.step(_measurement(k * period, x), reference(k))
            controls = dict(
                delta_s=cmd_ref.delta_s, delta_r=cmd_ref.delta_r, thrust=cmd_ref.thrust, d_out=0.0,
                current_ned=(0.0, 0.0, 0.0),
            )  # fmt: skip
            _, X = ref.simulate(
                x, period, params, controls, t_eval=np.array([period]), rtol=1e-10, atol=1e-12
            )
            x = xs[k] = X[-1]
        _REFERENCE[key] = xs
    xs = _REFERENCE[key]
    plant = Mujoco6DOF(timestep=dt, integrator=integrator, fin_limit=None, surface=False)
    state = plant.reset(START)
    c_mj = composite()
    pos = ang = 0.0
    from auv_env.core.contracts import Measurement

    for k in range(n):
        cmd = c_mj.step(Measurement.from_state(state), reference(k))
        state = plant.advance(period, cmd)
        x = xs[k]
        pos = max(pos, float(np.max(np.abs(state.position_ned - x[:3]))))
        ang = max(ang, float(np.max(np.abs(_wrap(state.euler - x[3:6])))))
    return pos, ang


def main(argv: list[str] | None = None) -> int:
    """Prints the study's table."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=100.0, help="run length [s] (default: %(default)s)")
    ap.add_argument("--steps", default="0.005,0.01,0.02", help="physics steps [s] (default: %(default)s)")
    args = ap.parse_args(argv)
    print(f"RK4 against the reference ODE, {args.duration:g} s; goal: 1 mm and 1e-4 rad")
    print(
        f"{'dt [ms]':>8}{'open pos [m]':>15}{'open ang [rad]':>16}{'closed pos [m]':>16}"
        f"{'closed ang [rad]':>18}"
    )
    for dt in (float(v) for v in args.steps.split(",")):
        op, oa = open_loop(dt, args.duration)
        cp, ca = closed_loop(dt, args.duration)
        ok = "within" if max(op, cp) < 1e-3 and max(oa, ca) < 1e-4 else "beyond"
        print(f"{dt * 1e3:8.0f}{op:15.3e}{oa:16.3e}{cp:16.3e}{ca:18.3e}  {ok} the goal")
    return 0


if __name__ == "__main__":
    sys.exit(main())
