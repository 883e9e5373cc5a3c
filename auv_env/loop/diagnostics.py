r"""What the paper's simplifying assumptions leave out, measured on a run, as ``diag.<name>`` columns.

Chen et al. (2016) design ATSMC + NDO on the reduced model of their eq. (2), obtained from the
vertical-plane equations (1) by assuming w = 0 and w' = 0, u = U_c, x_B = z_B = 0, and treating
D_1 = U_c (theta - sin theta) as a small "internal disturbance"; their fins are unbounded. Every
quantity here is computed from a run's logged columns (:class:`auv_env.loop.runner.RunResult`), so it
can be added to any run of either plant, after the fact:

==============================  ======  ===========================================================
column                          unit    meaning
==============================  ======  ===========================================================
``diag.w``                      m/s     heave velocity (eq. 2 assumes 0)
``diag.w_dot``                  m/s^2   heave acceleration, MuJoCo's ``qacc`` in body axes (eq. 2: 0)
``diag.u_error``                m/s     u - U_c (eq. 2 assumes u = U_c)
``diag.aoa``                    rad     angle of attack atan2(w, u)
``diag.D1``                     m/s     D_1 = U_c (theta - sin theta), the paper's internal disturbance
``diag.depth_rate_model``       m/s     eq. 2's depth rate -U_c x_2 + D_1 = -U_c sin(theta)
``diag.depth_rate_error``       m/s     z' + U_c sin(theta); w cos(theta) - (u - U_c) sin(theta) if no current
``diag.q_dot_model``            rad/s^2 right-hand side of eq. 2 with the applied fin and D_out
``diag.pitch_residual``         rad/s^2 measured q' minus ``diag.q_dot_model``: the pitch dynamics
                                        the reduced model does not know (Munk moment, heave coupling,
                                        fin effectiveness at u != U_c, roll coupling, ...)
``diag.pitch_residual_moment``  N m     the same times I_yy - M_qdot
``diag.d_out_applied``          N m     the D_out in effect for the row's q' (see "Timing" below)
``diag.lumped_d_out``           N m     D_out plus the residual moment: what an NDO built on eq. 2
                                        lumps together and estimates as "D_out"
``diag.D_out_hat``              N m     the controller's estimate (``ctrl.[depth.]D_out_hat``), if any
``diag.ndo_error``              N m     D_out_hat - D_out (the applied one)
``diag.ndo_lumped_error``       N m     D_out_hat - lumped D_out
``diag.fin_saturated``          0/1     the fin at its limit, or the applied fin differs from the
                                        command or from the controller's unsaturated command
``diag.fin_excess``             rad     (unsaturated) command minus applied fin
``diag.phi``                    rad     roll (the vertical-plane model assumes none)
==============================  ======  ===========================================================

Timing. Row k of a run holds the state and its derivatives at t_k, computed by the plant with the
actuator output and the disturbance of the interval that ended at t_k: the applied fin of row k - 1
(0 at row 0, a plant's reset command) and the disturbance sampled at the last physics step of that
interval. The fin of the model's right-hand side is therefore the previous row's ``delta_s``; the
disturbance is ``hydro.disturbance.M`` when the plant logs it (the 6-DOF plant: exactly the moment
in effect), otherwise the previous row's ``d_out`` (0 at row 0): D_out at t_k - T instead of
t_k - dt for a control period T and a physics step dt, so that a jump of D_out is never
misplaced; on the reduced plant the pitch residual is then at most max |D_out'| (T - dt) /
(I_yy - M_qdot), and exactly 0 without D_out or with T = dt.
"""

from __future__ import annotations

from collections.abc import Mapping, MutableMapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from auv_env.core import columns as columns_lib
from auv_env.core.paper_constants import U_C
from auv_env.core.vehicle import Vehicle, VehicleParams, load_vehicle_params, vehicle_of
from auv_env.plants import kinds as plant_kinds
from auv_env.plants.reduced3 import ReducedModel
from auv_env.task.metrics import fed_runs, saturated

#: the columns :func:`add_diagnostics` adds (those that need a controller signal only when it exists)
NAMES = tuple(c.name for c in columns_lib.DIAG)

#: default surge speed of the paper [m/s]
PAPER_U_C = U_C


def controller_signal(columns: Mapping[str, np.ndarray], signal: str) -> np.ndarray | None:
    """The controller signal ``ctrl.<signal>`` or a composite's ``ctrl.depth.<signal>`` (None: absent)."""
    for key in (f"ctrl.{signal}", f"ctrl.depth.{signal}"):
        if key in columns:
            return np.asarray(columns[key], dtype=float)
    return None


def previous_row(x: np.ndarray, first: Any = 0.0) -> np.ndarray:
    """``x`` shifted one row later along its last axis: out[..., 0] = ``first``, out[..., k] = x[..., k - 1].

    ``first``: a number, or one per run of a (run, row) ``x``.
    """
    out = np.empty_like(np.asarray(x, dtype=float))
    if out.shape[-1]:
        out[..., 0] = first
        out[..., 1:] = x[..., :-1]
    return out


def add_diagnostics(
    columns: MutableMapping[str, np.ndarray],
    *,
    U_c: float,  # noqa: N803 (the paper's symbol)
    vehicle_params: VehicleParams | None = None,
    fin_limit: float | None = None,
    vehicle: Vehicle | None = None,
    before: Mapping[str, float] | None = None,
) -> MutableMapping[str, np.ndarray]:
    """Adds the ``diag.*`` columns (see the module docstring) to a run's columns, in place.

    Every column is computed row by row (from the row and the one before it), so the columns of a
    run given in consecutive chunks, each with ``before`` from the one before, are those of the
    whole run (:class:`DiagnosticsStream`).

    Args:
        columns: the run's columns (at least t, theta, u, w, q, w_dot, q_dot, z_dot, phi, delta_s,
            delta_s_cmd, d_out); ``ctrl.[depth.]D_out_hat`` and ``ctrl.[depth.]delta_s_unsat`` are
            used when present, ``hydro.disturbance.M`` likewise.
        U_c: the constant surge speed of the reduced model [m/s] (the paper's 1.54).
        vehicle_params: the vehicle's parameters for M_1..M_5 (default: those of ``vehicle``).
        fin_limit: the plant's stern-plane limit [rad] (None or inf: only a command that differs from
            the applied fin counts as saturated).
        vehicle: the vehicle the run flew, with its overrides (a scenario's: ``vehicle_of``);
            None: the default vehicle, read from its model file.
        before: the row before the first one given, for columns that read the previous row:
            ``delta_s`` and ``d_out`` (None: the run's first row; both 0, as a plant's reset).

    Returns:
        ``columns``, with the diagnostic columns added (float64 arrays of the same length).

    """
    if vehicle_params is not None:
        params = vehicle_params
    else:
        params = vehicle.params if vehicle is not None else load_vehicle_params()
    model = ReducedModel.from_params(U_c, params)
    before = before or {}
    consts = Constants(model.U_c, model.I_eff, model.M1, model.M2, model.M3, model.M4, model.M5, fin_limit)
    columns.update(
        diagnostics_of(columns, consts, float(before.get("delta_s", 0.0)), float(before.get("d_out", 0.0)))
    )
    return columns


class Constants(NamedTuple):
    """What the diagnostics of a run need besides its columns: eq. (2)'s constants and the fin limit.

    Numbers for one run, or (run, 1) arrays for the runs of a batch (:class:`DiagnosticsStream`).
    """

    U_c: Any  # noqa: N815 (the paper's symbol)
    I_eff: Any  # noqa: N815
    M1: Any
    M2: Any
    M3: Any
    M4: Any
    M5: Any
    #: the stern-plane limit [rad]; None, inf or NaN: none
    fin_limit: Any


def diagnostics_of(
    columns: Mapping[str, np.ndarray], c: Constants, before_delta_s: Any = 0.0, before_d_out: Any = 0.0
) -> dict[str, np.ndarray]:
    """The ``diag.*`` columns of rows given as 1-D columns (one run) or (run, row) arrays (a batch).

    Each value is computed from its row and the one before it, element by element, so a run's row
    of a batch's arrays is the same, bit for bit, as the run's own 1-D columns give.

    Args:
        columns: as for :func:`add_diagnostics`.
        c: the constants (numbers, or (run, 1) arrays for (run, row) columns).
        before_delta_s: ``delta_s`` of the row before the first one (a number, or one per run).
        before_d_out: ``d_out`` of that row.
    """
    col = {
        k: np.asarray(columns[k], dtype=float)
        for k in ("theta", "u", "w", "q", "w_dot", "q_dot", "z_dot", "phi", "delta_s", "delta_s_cmd", "d_out")
    }
    theta, q = col["theta"], col["q"]
    u_c = c.U_c
    out: dict[str, np.ndarray] = {}
    out["diag.w"] = col["w"].copy()
    out["diag.w_dot"] = col["w_dot"].copy()
    out["diag.u_error"] = col["u"] - u_c
    out["diag.aoa"] = np.arctan2(col["w"], col["u"])
    out["diag.D1"] = u_c * (theta - np.sin(theta))
    out["diag.depth_rate_model"] = -u_c * np.sin(theta)
    out["diag.depth_rate_error"] = col["z_dot"] - out["diag.depth_rate_model"]
    fin_in_effect = previous_row(col["delta_s"], before_delta_s)
    if "hydro.disturbance.M" in columns:
        d_out = np.asarray(columns["hydro.disturbance.M"], dtype=float).copy()
    else:
        d_out = previous_row(col["d_out"], before_d_out)
    out["diag.d_out_applied"] = d_out
    q_model = (
        c.M1 * q
        + c.M2 * np.sin(theta)
        + c.M3 * fin_in_effect
        + c.M4 * np.abs(q) * q
        + c.M5 * np.cos(theta)
        + d_out / c.I_eff
    )
    out["diag.q_dot_model"] = q_model
    out["diag.pitch_residual"] = col["q_dot"] - q_model
    out["diag.pitch_residual_moment"] = c.I_eff * out["diag.pitch_residual"]
    out["diag.lumped_d_out"] = d_out + out["diag.pitch_residual_moment"]
    est = controller_signal(columns, "D_out_hat")
    if est is not None:
        out["diag.D_out_hat"] = est.copy()
        out["diag.ndo_error"] = est - col["d_out"]
        out["diag.ndo_lumped_error"] = est - out["diag.lumped_d_out"]
    applied, cmd = col["delta_s"], col["delta_s_cmd"]
    unsat = controller_signal(columns, "delta_s_unsat")
    wanted = unsat if unsat is not None else cmd
    out["diag.fin_saturated"] = saturated(cmd, applied, c.fin_limit, unsat).astype(float)
    out["diag.fin_excess"] = wanted - applied
    out["diag.phi"] = col["phi"].copy()
    return out


class DiagnosticsStream:
    """:func:`add_diagnostics` over one run or a batch given in consecutive chunks of rows (the same numbers).

    Args:
        settings: the run's resolved scenario (its vehicle, U_c and fin limit, as :func:`attach`),
            or one per run of a batch, whose chunks :meth:`rows` takes as (run, row) arrays.
    """

    def __init__(self, settings: Mapping[str, Any] | Sequence[Mapping[str, Any]]):
        runs = [settings] if isinstance(settings, Mapping) else list(settings)
        self.size = len(runs)
        made: dict[tuple[int, float, float], tuple[float, ...]] = {}  # a sweep's runs share their vehicle
        per_run, vehicles = [], []  # the vehicles held: their ids stay theirs
        for s in runs:
            vehicle = vehicle_of(s, shared=True)  # read only
            vehicles.append(vehicle)
            key = (id(vehicle), settings_u_c(s), settings_fin_limit(s, vehicle))
            if key not in made:
                m = ReducedModel.from_params(key[1], vehicle.params)
                made[key] = (m.U_c, m.I_eff, m.M1, m.M2, m.M3, m.M4, m.M5, key[2])
            per_run.append(made[key])
        self._consts = np.array(per_run, dtype=float).reshape(self.size, len(Constants._fields))
        self.before = np.zeros((self.size, 2))  # delta_s, d_out of each run's last row (0: a plant's reset)

    def add(self, columns: MutableMapping[str, np.ndarray]) -> MutableMapping[str, np.ndarray]:
        """Adds the ``diag.*`` columns to a one-run stream's next chunk, in place; returns ``columns``."""
        if not len(columns.get("t", ())):
            return columns
        c = Constants(*self._consts[0].tolist())
        columns.update(diagnostics_of(columns, c, float(self.before[0, 0]), float(self.before[0, 1])))
        self.before[0] = float(columns["delta_s"][-1]), float(columns["d_out"][-1])
        return columns

    def rows(self, columns: Mapping[str, np.ndarray], at: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """The ``diag.*`` columns of the next chunk of (run, row) columns of the runs ``at`` (None: all)."""
        _, sel = fed_runs(at, self.size)
        consts = self._consts[sel]
        c = Constants(*(consts[:, [k]] for k in range(len(Constants._fields))))
        before = self.before[sel]
        out = diagnostics_of(columns, c, before[:, 0], before[:, 1])
        self.before[sel, 0] = np.asarray(columns["delta_s"])[:, -1]
        self.before[sel, 1] = np.asarray(columns["d_out"])[:, -1]
        return out


def _flies_at_surge_speed(plant: Mapping[str, Any]) -> bool:
    """Whether the plant kind of a resolved ``[plant]`` table flies at ``plant.surge_speed``."""
    try:
        return "kind" in plant and plant_kinds.kind_of(plant).constant_surge
    except LookupError:
        return False


def settings_u_c(settings: Mapping[str, Any]) -> float:
    """The reduced model's U_c [m/s] for a run's resolved settings.

    The depth controller's ``U_c`` setting if it has one; else the ``surge_speed`` of a plant kind
    that flies at one (the reduced plant); else a constant speed reference; else the scenario's
    ``plant.surge_speed`` (the reduced model's surge speed of the scenario's vehicle: the paper's
    1.54 m/s for the default vehicle, another vehicle's trim speed, see
    :mod:`auv_env.scenario.vehicle_defaults`); else the paper's 1.54 m/s.
    """
    ctl = settings.get("controller", {})
    for table in (ctl.get("depth", {}) if isinstance(ctl.get("depth"), Mapping) else {}, ctl):
        v = table.get("U_c") if isinstance(table, Mapping) else None
        if isinstance(v, int | float) and not isinstance(v, bool) and v > 0:
            return float(v)
    plant = settings.get("plant", {})
    surge = plant.get("surge_speed")
    if _flies_at_surge_speed(plant) and isinstance(surge, int | float):
        return float(surge)
    speed = settings.get("reference", {}).get("speed", {})
    if speed.get("kind") == "constant" and isinstance(speed.get("value"), int | float):
        return float(speed["value"])
    if isinstance(surge, int | float) and not isinstance(surge, bool) and surge > 0:
        return float(surge)
    return PAPER_U_C


def settings_fin_limit(settings: Mapping[str, Any], vehicle: Vehicle | None = None) -> float:
    """The plant's stern-plane limit [rad]: the fin limit of the run's vehicle.

    Args:
        settings: the resolved scenario (or a run summary's settings).
        vehicle: the run's vehicle (default: ``vehicle_of`` of ``settings``), whose fin
            limit is ``actuators.fin_limit`` when the scenario sets it, else its model file's.
    """
    return float((vehicle if vehicle is not None else vehicle_of(settings)).fin_limit)


def attach(result: Any, settings: Mapping[str, Any]) -> Any:
    """Adds the diagnostics to a :class:`~auv_env.loop.runner.RunResult` built from ``settings`` (in place).

    The model constants are those of the scenario's vehicle with its overrides
    (``vehicle_of``), the plant's own: the residuals measure what the reduced model's
    assumptions leave out, not a difference of coefficients. Returns ``result``.
    """
    if len(result.columns.get("t", ())):
        vehicle = vehicle_of(settings)
        add_diagnostics(
            result.columns,
            U_c=settings_u_c(settings),
            vehicle=vehicle,
            fin_limit=settings_fin_limit(settings, vehicle),
        )
    return result
