"""Steady trim and linearization of the vertical plane, on the 6-DOF model itself.

Everything here goes through the plant's public API (:class:`~auv_env.plants.mujoco6dof.Mujoco6DOF`:
``reset``, ``advance``, ``state.nu_dot``), so it is the model the runs fly. The vehicle's numbers
come from the model file (:func:`auv_env.core.vehicle.load_vehicle_params`), the paper's speed and
reference from the study's scenario file (:func:`paper_conditions`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from auv_env.core import paths
from auv_env.core.vehicle import load_vehicle_params

#: the scenario whose speed and depth reference the limits are computed for
SCENARIO = "study_case3_speed_loop"
#: flight-path angles of the trim map [deg] (positive climbing)
TRIM_MAP_DEG = tuple(range(-36, 37, 2))
#: reference periods of the linearized fin demand [s]
PERIODS = (10.0, 15.0, 20.0, 30.0, 45.0, 60.0, 100.0)


class Probe:
    """Body accelerations of the 6-DOF model at a vertical-plane state, through the plant's public API.

    A plant with a 1 microsecond Euler step is reset to the state and advanced one step under the
    command: the accelerations it reports belong to that state to within 1e-6 relative (they are
    those of the state one step later: a linearization's eigenvalue lambda comes out as
    lambda + STEP lambda^2).
    """

    #: the Euler step [s]
    STEP = 1e-6

    def __init__(self) -> None:
        from auv_env.plants.mujoco6dof import Mujoco6DOF

        self.plant = Mujoco6DOF(timestep=self.STEP, integrator="Euler", fin_limit=None, scene=False)

    def __call__(
        self, theta: float, u: float, w: float, q: float, delta_s: float, thrust: float
    ) -> tuple[np.ndarray, float]:
        """nu_dot (6,) [SI, body frame] and the depth rate z' [m/s] at the state under the command.

        Args:
            theta: pitch [rad], positive nose up.
            u: surge velocity [m/s].
            w: heave velocity [m/s], positive down.
            q: pitch rate [rad/s].
            delta_s: stern plane [rad].
            thrust: propeller thrust [N].
        """
        from auv_env.core.contracts import Command, InitialState

        self.plant.reset(
            InitialState(position_ned=(0.0, 0.0, 50.0), euler=(0.0, theta, 0.0), nu=(u, 0.0, w, 0.0, q, 0.0))
        )
        s = self.plant.advance(self.STEP, Command(delta_s=delta_s, delta_r=0.0, thrust=thrust))
        return np.asarray(s.nu_dot), float(s.position_dot[2])


def paper_conditions(scenario: str = SCENARIO) -> dict[str, float]:
    """U_c [m/s], and the depth reference's amplitude [m] and period [s], of a study scenario."""
    from auv_env.scenario import load_scenario

    s = load_scenario(paths.scenarios_dir() / f"{scenario}.toml").settings
    ref = s["reference"]
    return {
        "U_c": float(ref["speed"]["value"]),
        "amplitude": float(ref["depth"]["amplitude"]),
        "period": float(ref["depth"]["period"]),
    }


def vertical_trim(
    probe: Probe, depth_rate: float, u: float, guess: Sequence[float] | None = None
) -> dict[str, float]:
    """Steady straight flight at surge speed u [m/s] and depth rate z' [m/s] (positive diving).

    Args:
        probe: the model's accelerations.
        depth_rate: z' [m/s], NED (positive diving).
        u: surge speed [m/s].
        guess: (theta, w, delta_s, thrust) to start from [default: level, the nominal thrust X_prop].

    Returns:
        theta [rad], w [m/s], delta_s [rad] and thrust [N] with u' = w' = q' = 0 and the given z';
        ``flight_path`` [rad] (positive climbing), the largest ``residual`` and ``converged``.
    """
    import scipy.optimize

    def res(x: np.ndarray) -> list[float]:
        th, w, ds, thrust = x
        nd, zd = probe(th, u, w, 0.0, ds, thrust)
        return [nd[0], nd[2], nd[4], zd - depth_rate]

    x0 = list(guess) if guess is not None else [0.0, 0.0, 0.0, load_vehicle_params().coef["X_prop"]]
    x, info, ier, _ = scipy.optimize.fsolve(res, x0, full_output=True, xtol=1e-12)
    th, w, ds, thrust = (float(v) for v in x)
    return {
        "theta": th,
        "w": w,
        "delta_s": ds,
        "thrust": thrust,
        "depth_rate": depth_rate,
        "flight_path": -math.asin(max(-1.0, min(1.0, depth_rate / math.hypot(u, w)))),
        "residual": float(np.max(np.abs(info["fvec"]))),
        "converged": ier == 1,
    }


def linearize(
    probe: Probe, trim: Mapping[str, float], u: float, h: float = 1e-5
) -> tuple[np.ndarray, np.ndarray]:
    """A, B of the vertical plane about a trim, states (w, q, theta, z), input delta_s; u held.

    Central differences of the 6-DOF model's accelerations (the speed held as a speed loop would).
    """
    th0, w0, ds0, t0 = trim["theta"], trim["w"], trim["delta_s"], trim["thrust"]

    def f(x: np.ndarray, dds: float) -> np.ndarray:
        w, q, th, _ = x
        nd, zd = probe(th0 + th, u, w0 + w, q, ds0 + dds, t0)
        return np.array([nd[2], nd[4], q, zd])

    a = np.zeros((4, 4))
    for i in range(4):
        e = np.zeros(4)
        e[i] = h
        a[:, i] = (f(e, 0.0) - f(-e, 0.0)) / (2 * h)
    b = (f(np.zeros(4), h) - f(np.zeros(4), -h)) / (2 * h)
    return a, b


def depth_gain(a: np.ndarray, b: np.ndarray, period: float) -> float:
    """|G(j 2 pi / period)| from delta_s to z [m/rad] of the linearized vertical plane."""
    om = 2 * math.pi / period
    return float(abs(np.linalg.solve(1j * om * np.eye(4) - a, b)[3]))


def trim_map(probe: Probe, u: float, angles_deg: Sequence[float] = TRIM_MAP_DEG) -> list[dict[str, float]]:
    """Steady trims over flight-path angles [deg] (positive climbing), each from the previous one."""
    trims, guess = [], None
    for gamma_deg in angles_deg:
        tr = vertical_trim(probe, -u * math.sin(math.radians(gamma_deg)), u, guess=guess)
        guess = (tr["theta"], tr["w"], tr["delta_s"], tr["thrust"])
        tr["gamma_deg"] = gamma_deg
        trims.append(tr)
    return trims


def fin_authority(u: float, fin_limit: float) -> dict[str, float]:
    """The stern plane's pitch authority at speed u [m/s] and the moments it competes with.

    Returns:
        ``I_eff`` = I_yy - M_qdot [kg m^2]; ``fin_moment_authority`` = |M_uu_ds| u^2 delta_max [N m]
        and the pitch acceleration it gives [rad/s^2]; the Munk moment per m/s of heave velocity
        M_uw u [N m s/m] and the w at which it equals the fin authority [m/s]; the hydrostatic moment
        per sin(theta) z_G W [N m]; the net buoyancy W - B [N].
    """
    p = load_vehicle_params()
    i_eff = float(p.inertia_origin[1] - p.coef["M_qdot"])
    fin_moment = abs(p.coef["M_uuds"]) * u**2 * fin_limit
    return {
        "I_eff": i_eff,
        "fin_moment_authority": fin_moment,
        "fin_pitch_acceleration": fin_moment / i_eff,
        "munk_per_w": p.coef["M_uw"] * u,
        "w_munk_equals_fin": fin_moment / (p.coef["M_uw"] * u),
        "hydrostatic_moment_per_sin_theta": p.r_G[2] * p.W,
        "net_buoyancy": p.W - p.B,
    }


def reference_rates(amplitude: float, period: float, u: float) -> dict[str, float]:
    """Peak depth rate [m/s], its flight-path angle [deg] and peak depth acceleration [m/s^2] of a sine."""
    om = 2 * math.pi / period
    return {
        "reference_peak_rate": amplitude * om,
        "reference_peak_flight_path_deg": math.degrees(math.asin(amplitude * om / u)),
        "reference_peak_accel": amplitude * om**2,
    }


def paper_d_out_peak() -> float:
    """The largest |D_out| [N m] of the paper's disturbance over its window (10 ms grid)."""
    from auv_env.sim.disturbances import paper_disturbance

    d = paper_disturbance()
    return float(max(abs(d.at(t).d_out) for t in np.arange(20.0, 40.0, 0.01)))


def physical_limits() -> dict[str, Any]:
    """The numbers behind the physical limit (``docs/assumptions.md``, "The physical limit")."""
    cond = paper_conditions()
    u, amp, per = cond["U_c"], cond["amplitude"], cond["period"]
    fin = load_vehicle_params().fin_limit
    probe = Probe()
    rates = reference_rates(amp, per, u)
    trims = trim_map(probe, u)
    level = vertical_trim(probe, 0.0, u)
    dive = vertical_trim(probe, rates["reference_peak_rate"], u)
    climb = vertical_trim(probe, -rates["reference_peak_rate"], u)
    a, b = linearize(probe, level, u)
    gains = {p: depth_gain(a, b, p) for p in PERIODS}
    margin = fin - abs(level["delta_s"])  # fin left beyond the level trim in the nose-up direction
    climbable = [t for t in trims if abs(t["delta_s"]) <= fin]
    return {
        "U_c": u,
        "fin_limit": fin,
        "reference_amplitude": amp,
        "reference_period": per,
        **fin_authority(u, fin),
        **rates,
        "d_out_peak": paper_d_out_peak(),
        "trim_level": level,
        "trim_dive_peak": dive,
        "trim_climb_peak": climb,
        "trim_map": trims,
        "steepest_climb_within_limit_deg": max(t["gamma_deg"] for t in climbable),
        "A": a.tolist(),
        "B": b.tolist(),
        "open_loop_eigenvalues": [[float(v.real), float(v.imag)] for v in np.linalg.eigvals(a)],
        "nose_up_margin": margin,
        "depth_gain": gains,
        "fin_amplitude_for_reference": {p: amp / g for p, g in gains.items()},
        "max_amplitude_within_margin": {p: margin * g for p, g in gains.items()},
    }
