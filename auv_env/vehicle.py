"""The vehicle's numbers, read from the model file (the single place where they live).

The MJCF ``remus100.xml`` holds the rigid-body data (``<inertial>``) and every hydrodynamic
coefficient (the plugin instance's ``<config>``). This module reads them for Python code that
needs them (the reduced plant, controllers' model constants, tests); it never retypes a value.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import xml.etree.ElementTree as ET

import numpy as np

from auv_env import paths

_STRING_KEYS = {"terms", "stern_actuator", "rudder_actuator", "thrust_actuator", "r_B"}


@dataclasses.dataclass(frozen=True)
class VehicleParams:
    """Rigid-body data and hydrodynamic coefficients of the vehicle (SNAME body axes, SI units).

    Attributes:
        mass: rigid mass m [kg].
        r_G: centre of gravity relative to the body origin (centre of buoyancy) [m].
        r_B: centre of buoyancy relative to the body origin [m].
        inertia_origin: (Ixx, Iyy, Izz) about the body origin [kg m^2].
        inertia_cg: (Ixx, Iyy, Izz) about the centre of gravity [kg m^2] (as in the MJCF).
        coef: every numeric plugin coefficient by its config key (W, B, Z_wdot, M_uuds, ...).
        strings: the non-numeric config entries (terms, actuator names, r_B as text).
        source: the MJCF file the values were read from.
    """

    mass: float
    r_G: np.ndarray
    r_B: np.ndarray
    inertia_origin: np.ndarray
    inertia_cg: np.ndarray
    coef: dict[str, float]
    strings: dict[str, str]
    source: pathlib.Path

    def __getitem__(self, key: str) -> float:
        return self.coef[key]

    @property
    def W(self) -> float:  # noqa: N802 (the paper's symbol)
        """Weight [N]."""
        return self.coef["W"]

    @property
    def B(self) -> float:  # noqa: N802
        """Buoyancy [N]."""
        return self.coef["B"]

    @property
    def fin_limit(self) -> float:
        """Fin deflection limit [rad] (inf: unlimited)."""
        return self.coef["fin_limit"]

    @property
    def nominal_speed(self) -> float:
        """Terminal surge speed at the nominal thrust, sqrt(X_prop / -X_u|u|) [m/s]."""
        return math.sqrt(self.coef["X_prop"] / -self.coef["X_uabsu"])


def _floats(text: str, n: int, what: str, path: pathlib.Path) -> np.ndarray:
    vals = np.array([float(s) for s in text.split()])
    if vals.shape != (n,):
        raise ValueError(f"{path}: {what} must hold {n} numbers, got {text!r}")
    return vals


def load_vehicle_params(path: str | pathlib.Path | None = None) -> VehicleParams:
    """Reads the vehicle's parameters from its MJCF (default: ``models/remus100/remus100.xml``).

    Raises:
        ValueError: the file lacks the vehicle body's ``<inertial>`` or the plugin instance, or a
            value is malformed (the message names the file and the key).
    """
    path = pathlib.Path(path) if path is not None else paths.remus100_xml()
    root = ET.parse(path).getroot()
    inst = root.find("./extension/plugin/instance")
    if inst is None:
        raise ValueError(f"{path}: no <extension><plugin><instance> holding the coefficients")
    coef: dict[str, float] = {}
    strings: dict[str, str] = {}
    for cfg in inst.findall("config"):
        key, value = cfg.get("key"), cfg.get("value", "")
        if key in _STRING_KEYS:
            strings[key] = value
            continue
        try:
            coef[key] = float(value)
        except ValueError:
            raise ValueError(f"{path}: config key {key!r} has malformed value {value!r}") from None
    inertial = root.find(".//body[@name='remus100']/inertial")
    if inertial is None:
        raise ValueError(f"{path}: body 'remus100' has no <inertial>")
    mass = float(inertial.get("mass"))
    r_G = _floats(inertial.get("pos", "0 0 0"), 3, "inertial pos", path)
    i_cg = _floats(inertial.get("diaginertia"), 3, "diaginertia", path)
    # parallel-axis theorem, diagonal terms only (r_G lies on a principal axis for this vehicle)
    shift = mass * np.array([r_G[1] ** 2 + r_G[2] ** 2, r_G[0] ** 2 + r_G[2] ** 2, r_G[0] ** 2 + r_G[1] ** 2])
    r_B = _floats(strings.get("r_B", "0 0 0"), 3, "r_B", path)
    return VehicleParams(
        mass=mass, r_G=r_G, r_B=r_B, inertia_origin=i_cg + shift, inertia_cg=i_cg,
        coef=coef, strings=strings, source=path,
    )
