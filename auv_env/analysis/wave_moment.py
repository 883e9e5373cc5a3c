"""The wave pitch moment on the REMUS 100 on its nominal path, against the paper's D_out.

The paper lumps waves into the external pitch moment D_out (20 sin(pi t/10) + 10 sin(pi t/15) +
6 cos(pi t/20 + pi/2) N m). Here the moment the waves really exert is measured on the 6-DOF model:
the vehicle is held on its nominal path (level, straight, at depth z and surge speed U, heading
psi) while the sea passes, and the plugin's total pitch moment with the waves less the one in calm
water at the same state is the wave moment. It holds the Froude-Krylov and added-mass moments of
the wave acceleration and the moments of the relative velocity (Munk moment, lift, drag): exactly
what the plant applies, without the vehicle's response.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import mujoco
import numpy as np

from auv_env.core.contracts import Command, InitialState
from auv_env.core.paper_constants import U_C
from auv_env.core.vehicle import load_vehicle_params
from auv_env.plants.mujoco6dof import Mujoco6DOF
from auv_env.sim import waves as waves_lib
from auv_env.sim.waves import WaveField

#: index of the pitch moment M in a body-frame wrench [X, Y, Z, K, M, N]
_M = 4


def _total(plant) -> np.ndarray:
    return plant.hydro_parts_vector().reshape(-1, 6).sum(axis=0)


def wave_moment_series(
    waves: WaveField,
    *,
    depth: float,
    speed: float,
    heading: float = 0.0,
    times: Sequence[float],
    thrust: float | None = None,
) -> np.ndarray:
    """The wave pitch moment [N m] at ``times`` [s] on the straight, level path (see the module doc).

    Args:
        waves: the sea.
        depth: NED depth of the path [m].
        speed: surge speed [m/s] (the path runs along ``heading`` from the origin).
        heading: heading psi [rad].
        times: sample times [s].
        thrust: propeller thrust [N] (it only enters the calm-water moment, which cancels); None:
            the vehicle's nominal thrust.
    """
    calm = Mujoco6DOF(fin_limit=None)
    wavy = Mujoco6DOF(fin_limit=None, waves=waves)
    out = np.empty(len(times))
    euler = (0.0, 0.0, heading)
    nu = np.array([speed, 0, 0, 0, 0, 0])
    for plant in (calm, wavy):
        plant.reset(InitialState(position_ned=(0.0, 0.0, depth), euler=euler, nu=(speed, 0, 0, 0, 0, 0)))
        nominal = Command.nominal(plant.vehicle)
        plant.physics.set_command((0.0, 0.0, nominal.thrust if thrust is None else thrust))
    for i, t in enumerate(times):
        pos = np.array([speed * t * math.cos(heading), speed * t * math.sin(heading), depth])
        vals = []
        for plant in (calm, wavy):
            d = plant.data
            d.time = float(t)
            plant.physics.set_pose(pos, euler, nu)
            mujoco.mj_forward(plant.model, d)
            vals.append(_total(plant)[_M])
        out[i] = vals[1] - vals[0]
    return out


def paper_d_out(times: Sequence[float]) -> np.ndarray:
    """The paper's D_out [N m] at ``times`` [s] (no window: the moment as if always on)."""
    t = np.asarray(times, dtype=float)
    return (
        20 * np.sin(math.pi * t / 10)
        + 10 * np.sin(math.pi * t / 15)
        + 6 * np.cos(math.pi * t / 20 + math.pi / 2)
    )


#: sea states of the NATO open-ocean table (Lee and Bales 1984): significant height [m] and most
#: probable modal (peak) period [s]
SEA_STATES = {3: (0.88, 7.5), 4: (1.88, 8.8), 5: (3.25, 9.7)}
#: the paper's depth [m] and surge speed [m/s] (z_d = 5 + 1.5 sin(pi t / 10), U_c = 1.54 m/s)
PAPER_DEPTH, PAPER_SPEED = 5.0, U_C


def _dominant_period(t: np.ndarray, y: np.ndarray) -> float:
    spec = np.abs(np.fft.rfft(y - y.mean()))
    freq = np.fft.rfftfreq(len(y), t[1] - t[0])
    return float(1.0 / freq[1 + int(np.argmax(spec[1:]))])


def wave_case(
    *, duration: float = 300.0, dt: float = 0.1, depths: Sequence[float] = (PAPER_DEPTH, 2.0), seeds: int = 2
) -> dict:
    """The study's wave case: RMS, peak and dominant period of the wave pitch moment, against D_out.

    JONSWAP seas of :data:`SEA_STATES` (32 components, ``seeds`` seeds each), head and following, at
    ``depths``, on the paper's path (level, U = 1.54 m/s); the paper's D_out over its window
    20 <= t < 40 s and over a whole 120 s cycle.

    Returns:
        dict: ``paper`` (``rms_window``, ``peak_window``, ``rms_cycle``, ``peak_cycle`` [N m],
        ``periods`` [s]) and ``rows``: one dict per (sea state, heading, depth) with ``hs``, ``tp``,
        ``depth``, ``seas`` (head or following), ``rms``, ``peak`` [N m] (mean over seeds of the
        RMS, max over seeds of the peak), ``period`` (dominant period of the moment [s]) and
        ``rms_over_paper`` (against the RMS of D_out over its window).
    """
    g = load_vehicle_params().coef["g"]
    t = np.arange(0.0, duration, dt)
    win = np.arange(20.0, 40.0, 0.01)
    cyc = np.arange(0.0, 120.0, 0.01)
    d_win, d_cyc = paper_d_out(win), paper_d_out(cyc)
    paper = {
        "rms_window": float(np.sqrt(np.mean(d_win**2))),
        "peak_window": float(np.max(np.abs(d_win))),
        "rms_cycle": float(np.sqrt(np.mean(d_cyc**2))),
        "peak_cycle": float(np.max(np.abs(d_cyc))),
        "periods": [20.0, 30.0, 40.0],
    }
    rows = []
    for state, (hs, tp) in SEA_STATES.items():
        for seas, direction in (("head", math.pi), ("following", 0.0)):
            for depth in depths:
                rms, peak, per = [], [], []
                for seed in range(seeds):
                    sea = waves_lib.irregular(hs, tp, components=32, direction=direction, seed=seed, g=g)
                    m = wave_moment_series(sea, depth=depth, speed=PAPER_SPEED, times=t)
                    rms.append(float(np.sqrt(np.mean(m**2))))
                    peak.append(float(np.max(np.abs(m))))
                    per.append(_dominant_period(t, m))
                rows.append(
                    {
                        "sea_state": state,
                        "hs": hs,
                        "tp": tp,
                        "seas": seas,
                        "depth": depth,
                        "rms": float(np.mean(rms)),
                        "peak": float(np.max(peak)),
                        "period": float(np.median(per)),
                        "rms_over_paper": float(np.mean(rms)) / paper["rms_window"],
                    }
                )
    return {"paper": paper, "rows": rows}


def table(case: Mapping) -> list[str]:
    """Markdown lines of :func:`wave_case`'s result."""
    p = case["paper"]
    lines = [
        f"The paper's D_out: RMS {p['rms_window']:.1f} N m, peak {p['peak_window']:.1f} N m over its "
        f"window 20-40 s (RMS {p['rms_cycle']:.1f}, peak {p['peak_cycle']:.1f} N m over a whole 120 s "
        "cycle); periods " + ", ".join(f"{v:g}" for v in p["periods"]) + " s.",
        "",
        "| sea state | H_s [m] | T_p [s] | seas | depth [m] | RMS wave moment [N m] | peak [N m] | "
        "dominant period [s] | RMS / RMS of D_out |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in case["rows"]:
        lines.append(
            f"| {r['sea_state']} | {r['hs']:g} | {r['tp']:g} | {r['seas']} | {r['depth']:g} | "
            f"{r['rms']:.1f} | {r['peak']:.1f} | {r['period']:.1f} | {r['rms_over_paper']:.2f} |"
        )
    return lines


def main() -> int:
    """Prints the wave case's table (``python -m auv_env.analysis.wave_moment``)."""
    print("\n".join(table(wave_case())))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
