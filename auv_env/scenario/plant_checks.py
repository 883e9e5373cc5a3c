"""Checks of ``plant.overrides`` at load time, for both plants, before anything runs.

The hydrodynamics plugin (``src/remus_hydro.c``) parses its config when the model compiles; an
entry it refuses would surface only as a failed run at t = 0, and the reduced plant does not read
some entries at all. These checks apply the plugin's rules in Python (the same keys, the same
accepted values), and refuse coefficients no vehicle can have: a weight or buoyancy below zero,
and added-mass terms that make the vehicle's total inertia ``M_RB + M_A`` indefinite (no longer
positive definite, so an acceleration no longer follows from a force). Every check is against the
scenario's vehicle (``plant.vehicle``, :func:`check_scenario`): its mass, inertia and coefficients.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from auv_env.core.fields import format_value
from auv_env.core.vehicle import DEFAULT_VEHICLE, load_vehicle, load_vehicle_params

#: force parts ``terms`` may name (besides ``all`` and ``none``), as the plugin parses them
TERMS = ("added_mass", "drag", "lift", "fins", "propulsion", "hydrostatics")
#: coefficients the plugin accepts as ``inf``
INF_OK = {"fin_limit", "fin_rate", "thrust_min", "thrust_max"}
#: the added-mass coefficients (the plugin puts them into the mass matrix)
ADDED_MASS = (
    "X_udot",
    "Y_vdot",
    "Z_wdot",
    "K_pdot",
    "M_qdot",
    "N_rdot",
    "Y_rdot",
    "N_vdot",
    "Z_qdot",
    "M_wdot",
)


@functools.cache
def _params() -> Any:
    """The default vehicle's parameters (read once per process)."""
    return load_vehicle_params()


def _params_of(vehicle: Any) -> Any:
    """The ``VehicleParams`` of a ``Vehicle``, of params, or the default's (None)."""
    if vehicle is None:
        return _params()
    return getattr(vehicle, "params", vehicle)


def _skew(r: np.ndarray) -> np.ndarray:
    x, y, z = r
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def total_inertia(coef: Mapping[str, float], vehicle: Any = None) -> np.ndarray:
    """``M_RB + M_A`` (6 x 6, SNAME body axes, about the body origin) with the coefficients ``coef``.

    Args:
        coef: the added-mass coefficients by config key.
        vehicle: whose rigid body (mass, centre of gravity, inertia): a
            :class:`~auv_env.core.vehicle.Vehicle` or its params; None: the default vehicle.
    """
    p = _params_of(vehicle)
    m, r_g = p.mass, p.r_G
    m_rb = np.zeros((6, 6))
    m_rb[:3, :3] = m * np.eye(3)
    m_rb[:3, 3:] = -m * _skew(r_g)
    m_rb[3:, :3] = m * _skew(r_g)
    m_rb[3:, 3:] = np.diag(p.inertia_origin)
    c = coef
    m_a = -np.array(
        [
            [c["X_udot"], 0, 0, 0, 0, 0],
            [0, c["Y_vdot"], 0, 0, 0, c["Y_rdot"]],
            [0, 0, c["Z_wdot"], 0, c["Z_qdot"], 0],
            [0, 0, 0, c["K_pdot"], 0, 0],
            [0, 0, c["M_wdot"], 0, c["M_qdot"], 0],
            [0, c["N_vdot"], 0, 0, 0, c["N_rdot"]],
        ],
        dtype=float,
    )
    return m_rb + m_a


#: the hull's lengths [m] (``hull_d`` its diameter), each > 0
HULL_LENGTHS = ("hull_a", "hull_b", "hull_c", "hull_d")


def check_scenario(settings: Mapping[str, Any], add: Callable[[str, str], None], memo: Any = None) -> None:
    """:func:`check_overrides` of a resolved scenario's ``plant.overrides``, against its ``plant.vehicle``.

    Args:
        settings: the resolved scenario (``plant.vehicle`` canonical: a name or an absolute folder).
        add: called with (key path, message) for each refused entry.
        memo: a validation pass's cache (the vehicle is read once per pass).
    """
    plant = settings["plant"]
    name = plant.get("vehicle", DEFAULT_VEHICLE)
    key = ("plant_checks.vehicle", name)
    if name == DEFAULT_VEHICLE:
        vehicle = None  # the default vehicle's params, read once per process
    elif memo is not None and key in memo:
        vehicle = memo[key]
    else:
        vehicle = load_vehicle(name)
        if memo is not None:
            memo[key] = vehicle
    check_overrides(plant.get("overrides", {}), add, vehicle)


def check_overrides(
    overrides: Mapping[str, Any], add: Callable[[str, str], None], vehicle: Any = None
) -> None:
    """Reports every refused ``plant.overrides`` entry with ``add(key path, message)``.

    Args:
        overrides: the scenario's ``plant.overrides``.
        add: called with (key path, message) for each refused entry.
        vehicle: the vehicle they override (a :class:`~auv_env.core.vehicle.Vehicle` or its params; None:
            the default vehicle): the values the overrides leave are its.
    """
    p = _params_of(vehicle)
    coef = dict(p.coef)
    bad: set[str] = set()

    def refuse(key: str, why: str) -> None:
        bad.add(key)
        path = f"plant.overrides.{key}"
        add(path, f"{path} = {format_value(overrides[key])}: {why}")

    for key, value in overrides.items():
        if key == "terms":
            tokens = [t for t in str(value).replace(",", " ").split() if t]
            unknown = [t for t in tokens if t not in (*TERMS, "all", "none")]
            if not tokens or unknown:
                refuse(key, f'expected "all", "none" or names from: {" ".join(TERMS)}')
        elif key == "r_B":
            try:
                xyz = [float(t) for t in str(value).split()]
            except ValueError:
                xyz = []
            if len(xyz) != 3 or not all(math.isfinite(v) for v in xyz):
                refuse(key, 'expected three numbers [m], e.g. "0 0 0"')
        elif isinstance(value, float):
            if math.isnan(value) or (math.isinf(value) and key not in INF_OK):
                refuse(key, "expected a finite number")
            else:
                coef[key] = value
    for key, ok, why in (
        ("W", coef["W"] > 0, "must be > 0 [N] (the weight; a vehicle has positive mass)"),
        ("g", coef["g"] > 0, "must be > 0 [m/s^2] (gravity: the Froude-Krylov mass B / g, wave dispersion)"),
        ("B", coef["B"] >= 0, "must be >= 0 [N] (the buoyancy)"),
        (
            "thrust_max",
            coef["thrust_max"] >= coef["thrust_min"],
            f"must be >= thrust_min = {coef['thrust_min']:g} [N]",
        ),
        (  # one conflict, reported once: at thrust_max when both are set
            "thrust_min",
            coef["thrust_min"] <= coef["thrust_max"] or "thrust_max" in overrides,
            f"must be <= thrust_max = {coef['thrust_max']:g} [N]",
        ),
        ("X_prop", coef["X_prop"] != 0, "must be non-zero (the nominal thrust [N])"),
        # the hull profile of the sea's forces (the plugin's own checks, before anything compiles)
        *((k, coef[k] > 0, "must be > 0 [m] (a hull dimension)") for k in HULL_LENGTHS if k in coef),
        ("hull_n", coef.get("hull_n", 1.0) > 0, "must be > 0 (the nose profile's exponent)"),
        (
            "hull_a_offset",
            0 <= coef.get("hull_a_offset", 0.0) < coef.get("hull_a", math.inf),
            f"must be in [0, hull_a = {coef.get('hull_a', math.inf):g}) [m]",
        ),
        (
            "hull_c_offset",
            0 <= coef.get("hull_c_offset", 0.0) < coef.get("hull_c", math.inf),
            f"must be in [0, hull_c = {coef.get('hull_c', math.inf):g}) [m]",
        ),
        (
            "hull_panels",
            float(coef.get("hull_panels", 1.0)).is_integer() and 1 <= coef.get("hull_panels", 1.0) <= 32,
            "must be a whole number from 1 to 32 (Gauss-Legendre panels per hull segment)",
        ),
        (
            "N_vdot",
            coef["N_vdot"] == coef["Y_rdot"],
            f"must equal Y_rdot = {coef['Y_rdot']:g} (M_A is symmetric)",
        ),
        (
            "M_wdot",
            coef["M_wdot"] == coef["Z_qdot"],
            f"must equal Z_qdot = {coef['Z_qdot']:g} (M_A is symmetric)",
        ),
    ):
        if key in overrides and key not in bad and not ok:
            refuse(key, why)
    touched = [k for k in ADDED_MASS if k in overrides and k not in bad]
    if touched and not bad.intersection(ADDED_MASS):
        sym = total_inertia(coef, p)
        sym = 0.5 * (sym + sym.T)
        low = float(np.linalg.eigvalsh(sym)[0])
        if not low > 0:
            refuse(
                touched[0],
                "the vehicle's inertia M_RB + M_A would not be positive definite (smallest eigenvalue "
                f"{low:.4g}); added-mass coefficients are negative, or small beside the rigid body's",
            )
