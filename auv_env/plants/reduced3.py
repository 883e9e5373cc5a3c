"""The paper's reduced vertical-plane model (Chen et al. 2016, eq. 2), integrated with RK4.

States x1 = z (depth [m], NED, positive down), x2 = theta (pitch [rad], nose up positive) and
x3 = q (pitch rate [rad/s]) at a constant surge speed U_c [m/s]::

    z'     = -U_c x2 + D_1          with D_1 = U_c (x2 - sin x2), i.e. z' = -U_c sin(theta)
    theta' = q
    q'     = M_1 q + M_2 sin(theta) + M_3 delta_s + M_4 |q| q + M_5 cos(theta) + D_2

with, writing I' = I_yy - M_qdot (8.33 kg m^2 for the REMUS 100),
``M_1 = M_uq U_c / I'``, ``M_2 = -z_G W / I'``, ``M_3 = M_uu_ds U_c^2 / I'``,
``M_4 = M_q|q| / I'``, ``M_5 = -x_G W / I'`` and ``D_2 = D_out / I'`` (D_out a pitch moment [N m]).
Every number comes from the vehicle's model file through :func:`auv_env.core.vehicle.load_vehicle_params`.

The north position x' = U_c cos(theta) is integrated alongside (it does not feed back); the
water current of a :class:`~auv_env.core.contracts.Disturbance` has no effect on this model (it has
no heave or surge dynamics to act on).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from auv_env.core.paper_constants import U_C
from auv_env.core.vehicle import Vehicle, VehicleParams, load_vehicle, load_vehicle_params
from auv_env.plants.base import (
    Command,
    Disturbance,
    InitialState,
    Plant,
    PlantDivergedError,
    PlantState,
    steps_for,
)

#: a pitch rate beyond this is reported as diverged [rad/s]
MAX_RATE = 1.0e3


@dataclasses.dataclass(frozen=True)
class ReducedModel:
    """The constants of eq. (2) for one surge speed.

    Attributes:
        U_c: constant surge speed [m/s].
        I_eff: I_yy - M_qdot, pitch inertia including added mass [kg m^2].
        M1: M_uq U_c / I_eff [1/s].
        M2: -z_G W / I_eff [1/s^2].
        M3: M_uu_ds U_c^2 / I_eff [1/s^2 per rad of fin].
        M4: M_q|q| / I_eff [1/rad].
        M5: -x_G W / I_eff [1/s^2].

    """

    U_c: float
    I_eff: float
    M1: float
    M2: float
    M3: float
    M4: float
    M5: float

    @classmethod
    def from_params(cls, U_c: float, params: VehicleParams | None = None) -> ReducedModel:  # noqa: N803
        """Derives the constants from the vehicle's parameters at surge speed ``U_c`` [m/s]."""
        p = params if params is not None else load_vehicle_params()
        i_eff = float(p.inertia_origin[1] - p.coef["M_qdot"])
        x_g, _, z_g = (float(v) for v in p.r_G)
        return cls(
            U_c=float(U_c),
            I_eff=i_eff,
            M1=p.coef["M_uq"] * U_c / i_eff,
            M2=-z_g * p.W / i_eff,
            M3=p.coef["M_uuds"] * U_c**2 / i_eff,
            M4=p.coef["M_qabsq"] / i_eff,
            M5=-x_g * p.W / i_eff,
        )

    def q_dot(self, theta: float, q: float, delta_s: float, d2: float) -> float:
        """Pitch acceleration [rad/s^2] of eq. (2) (D_2 = d2 [rad/s^2])."""
        return (
            self.M1 * q
            + self.M2 * math.sin(theta)
            + self.M3 * delta_s
            + self.M4 * abs(q) * q
            + self.M5 * math.cos(theta)
            + d2
        )


class Reduced3(Plant):
    """The paper's three-state plant (eq. 2) with a fixed-step RK4 integrator.

    Args:
        timestep: RK4 step [s].
        U_c: constant surge speed [m/s] (the paper's 1.54).
        fin_limit: stern-plane limit [rad]; None or inf for an unlimited fin (the paper's case).
        params: vehicle parameters (default: those of ``vehicle``, read from its model file).
        vehicle: the vehicle (a :class:`~auv_env.core.vehicle.Vehicle`, a name or a folder); None: the
            default vehicle. Its nominal command is the applied command after a reset.

    The command and the disturbance are held constant over each ``advance``; the rudder and the
    thrust of a command have no effect (they are reported as applied, unchanged).

    """

    kind = "reduced3"

    def __init__(
        self,
        timestep: float = 0.005,
        U_c: float = U_C,  # noqa: N803
        fin_limit: float | None = None,
        params: VehicleParams | None = None,
        vehicle: Vehicle | str | None = None,
    ):
        if not (timestep > 0 and math.isfinite(timestep)):
            raise ValueError(f"timestep must be a positive number of seconds, got {timestep!r}")
        if not (U_c > 0 and math.isfinite(U_c)):
            raise ValueError(f"U_c must be a positive speed [m/s], got {U_c!r}")
        limit = math.inf if fin_limit is None else float(fin_limit)
        if not limit > 0:
            raise ValueError(f"fin_limit must be positive [rad] (None or inf: unlimited), got {fin_limit!r}")
        self._dt = float(timestep)
        self.fin_limit = limit
        self.vehicle = vehicle if isinstance(vehicle, Vehicle) else load_vehicle(vehicle)
        self.model = ReducedModel.from_params(U_c, params if params is not None else self.vehicle.params)
        self._y = np.zeros(4)  # x, z, theta, q
        self._steps = 0
        self._applied = Command.nominal(self.vehicle)
        self._d_out = 0.0
        self._state: PlantState | None = None
        self.reset()

    # ---------------------------------------------------------------------------------------
    @property
    def timestep(self) -> float:
        """The RK4 step [s]."""
        return self._dt

    @property
    def U_c(self) -> float:  # noqa: N802 (the paper's symbol)
        """Constant surge speed [m/s]."""
        return self.model.U_c

    def reset(self, initial: InitialState | None = None) -> PlantState:
        """Resets to ``initial`` (None: the vehicle's trim state).

        Only x, z, theta and q are used (u is U_c, w = 0).
        """
        if initial is None:
            initial = InitialState.trim(self.vehicle)
        self._steps = 0
        self._y = np.array(
            [initial.position_ned[0], initial.position_ned[2], initial.euler[1], initial.nu[4]], dtype=float
        )
        self._applied = Command.nominal(self.vehicle)
        self._d_out = 0.0
        self._state = self._make_state()
        return self._state

    def rhs(self, y: np.ndarray, delta_s: float, d_out: float) -> np.ndarray:
        """Time derivative of (x, z, theta, q) for a fin angle [rad] and pitch moment [N m]."""
        m = self.model
        theta, q = float(y[2]), float(y[3])
        return np.array(
            [
                m.U_c * math.cos(theta),
                -m.U_c * math.sin(theta),
                q,
                m.q_dot(theta, q, delta_s, d_out / m.I_eff),
            ]
        )

    def advance(
        self, duration: float, command: Command, disturbance: Disturbance = Disturbance()
    ) -> PlantState:
        """RK4 steps for ``duration`` [s] holding ``command`` and D_out [N m] (the current is ignored)."""
        n = steps_for(duration, self._dt)
        d_out = float(disturbance.d_out)
        return self._integrate(n, command, lambda t: d_out)

    def advance_sampled(
        self, duration: float, command: Command, disturbance_at: Callable[[float], Disturbance], t0: float
    ) -> PlantState:
        """:meth:`advance` with the disturbance sampled at the start of every RK4 step."""
        n = steps_for(duration, self._dt)
        h = self._dt
        return self._integrate(n, command, lambda j: float(disturbance_at(t0 + j * h).d_out))

    def _integrate(self, n: int, command: Command, d_out_of_step: Callable[[int], float]) -> PlantState:
        """N RK4 steps holding ``command``; D_out [N m] of step j (0-based) is ``d_out_of_step(j)``."""
        ds = min(max(float(command.delta_s), -self.fin_limit), self.fin_limit)
        m, h = self.model, self._dt
        u = m.U_c
        x, z, th, q = (float(v) for v in self._y)
        t0 = self._steps * h
        if not math.isfinite(ds):
            raise PlantDivergedError(f"reduced3: non-finite command {command}", t0, self._y)
        self._applied = Command(delta_s=ds, delta_r=float(command.delta_r), thrust=float(command.thrust))
        for i in range(n):
            self._d_out = d_out_of_step(i)
            d2 = self._d_out / m.I_eff
            # RK4 on (x, z, theta, q), scalar arithmetic (numpy's per-call cost dominates at this size)
            k1x, k1z, k1t, k1q = u * math.cos(th), -u * math.sin(th), q, m.q_dot(th, q, ds, d2)
            t2, q2 = th + 0.5 * h * k1t, q + 0.5 * h * k1q
            k2x, k2z, k2t, k2q = u * math.cos(t2), -u * math.sin(t2), q2, m.q_dot(t2, q2, ds, d2)
            t3, q3 = th + 0.5 * h * k2t, q + 0.5 * h * k2q
            k3x, k3z, k3t, k3q = u * math.cos(t3), -u * math.sin(t3), q3, m.q_dot(t3, q3, ds, d2)
            t4, q4 = th + h * k3t, q + h * k3q
            k4x, k4z, k4t, k4q = u * math.cos(t4), -u * math.sin(t4), q4, m.q_dot(t4, q4, ds, d2)
            x += h / 6.0 * (k1x + 2 * k2x + 2 * k3x + k4x)
            z += h / 6.0 * (k1z + 2 * k2z + 2 * k3z + k4z)
            th += h / 6.0 * (k1t + 2 * k2t + 2 * k3t + k4t)
            q += h / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)
            if not (math.isfinite(z) and math.isfinite(th) and math.isfinite(q)) or abs(q) > MAX_RATE:
                bad = np.array([x, z, th, q])
                self._steps += i
                raise PlantDivergedError("reduced3: non-finite or diverged state", t0 + (i + 1) * h, bad)
        self._y = np.array([x, z, th, q])
        self._steps += n
        self._state = self._make_state()
        return self._state

    @property
    def state(self) -> PlantState:
        """The state after the latest reset or advance (paper frames; u = U_c, w = 0)."""
        assert self._state is not None
        return self._state

    @property
    def applied_command(self) -> Command:
        """The latest command with delta_s clipped to ``fin_limit`` [rad] (rudder, thrust as given)."""
        return self._applied

    def hydro_parts(self) -> dict[str, np.ndarray]:
        """Pitch-moment parts [N m] of eq. (2) times I_yy - M_qdot, in [X, Y, Z, K, M, N] slots.

        Parts: ``damping`` (M_uq U_c q + M_q|q| q|q|), ``restoring`` (-z_G W sin(theta) - x_G W cos(theta))
        and ``fins`` (M_uu_ds U_c^2 delta_s). Their sum plus D_out equals (I_yy - M_qdot) q'.
        """
        m = self.model
        th, q = float(self._y[2]), float(self._y[3])
        ds = self._applied.delta_s
        parts = {
            "damping": (m.M1 * q + m.M4 * abs(q) * q) * m.I_eff,
            "restoring": (m.M2 * math.sin(th) + m.M5 * math.cos(th)) * m.I_eff,
            "fins": m.M3 * ds * m.I_eff,
        }
        return {k: np.array([0.0, 0.0, 0.0, 0.0, v, 0.0]) for k, v in parts.items()}

    # ---------------------------------------------------------------------------------------
    def _make_state(self) -> PlantState:
        x, z, th, q = (float(v) for v in self._y)
        m = self.model
        qd = m.q_dot(th, q, self._applied.delta_s, self._d_out / m.I_eff)
        half = 0.5 * th
        return PlantState(
            t=self._steps * self._dt,
            position_ned=np.array([x, 0.0, z]),
            euler=np.array([0.0, th, 0.0]),
            quat=np.array([math.cos(half), 0.0, math.sin(half), 0.0]),
            nu=np.array([m.U_c, 0.0, 0.0, 0.0, q, 0.0]),
            nu_dot=np.array([0.0, 0.0, 0.0, 0.0, qd, 0.0]),
            position_dot=np.array([m.U_c * math.cos(th), 0.0, -m.U_c * math.sin(th)]),
        )
