"""The vehicle: its descriptor and its numbers, read from the model files (the single place they live).

A vehicle is a folder ``models/<name>/`` holding the MJCF (the rigid-body data in ``<inertial>``,
every hydrodynamic coefficient, the limits and the nominal thrust in the plugin instance's
``<config>``, the trim state as a keyframe), a ``scene.xml`` that includes it, and a small
descriptor ``vehicle.toml`` with the names the code needs (the files, the fin bodies and the axes
they turn about, the trim keyframe, the plugin's parts sensor). :func:`load_vehicle` reads the
folder into a :class:`Vehicle`; plants, controllers, the dm_env, rendering and recording take one.
This module never retypes a value: a number lives in one model file only.
"""

from __future__ import annotations

import contextlib
import contextvars
import dataclasses
import functools
import math
import os
import pathlib
import tomllib
import types
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np

from auv_env.core import paths

_STRING_KEYS = {
    "terms",
    "stern_actuator",
    "rudder_actuator",
    "thrust_actuator",
    "r_B",
    "surface",
    "waves",
    "water_depth",
}
#: the plugin config keys naming the actuator of each command channel (delta_s, delta_r, thrust)
ACTUATOR_KEYS = ("stern_actuator", "rudder_actuator", "thrust_actuator")
#: the command channels, in Command order
CHANNELS = ("delta_s", "delta_r", "thrust")
#: the default vehicle (a folder of ``models/``)
DEFAULT_VEHICLE = "remus100"
#: the descriptor's file name inside a vehicle folder
DESCRIPTOR = "vehicle.toml"
_AXES = {"x": 0, "y": 1, "z": 2}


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

    def with_overrides(self, overrides: Mapping[str, float | str] | None) -> VehicleParams:
        """A copy with plugin config values replaced by key (numbers, or strings such as ``inf``).

        Raises:
            KeyError: a key the model file's plugin instance does not have.
        """
        if not overrides:
            return self
        coef, strings = dict(self.coef), dict(self.strings)
        for key, value in overrides.items():
            if key not in coef and key not in strings:
                known = ", ".join(sorted({*coef, *strings}))
                raise KeyError(f"unknown vehicle parameter {key!r}; known: {known}")
            if key in _STRING_KEYS:
                strings[key] = str(value)
            else:
                coef[key] = float(value)
        r_B = self.r_B
        if "r_B" in overrides:
            r_B = _floats(strings["r_B"], 3, "r_B", self.source)
        return dataclasses.replace(self, coef=coef, strings=strings, r_B=r_B)


@dataclasses.dataclass(frozen=True)
class Fin:
    """A welded, massless fin body turned to the applied deflection (visual only).

    Attributes:
        body: the MJCF body name.
        channel: the command channel that turns it (``delta_s`` or ``delta_r``).
        axis: the SNAME body axis it turns about (1: y, 2: z).
    """

    body: str
    channel: str
    axis: int

    @property
    def command_index(self) -> int:
        """Index of :attr:`channel` in a command (0: delta_s, 1: delta_r)."""
        return CHANNELS.index(self.channel)


@dataclasses.dataclass(frozen=True)
class Vehicle:
    """A vehicle: what the code needs to know about it, read from its folder.

    Attributes:
        name: the vehicle's name (its descriptor's ``name``).
        folder: the vehicle folder.
        mjcf: the vehicle MJCF.
        scene: the scene MJCF that includes it.
        body: the vehicle body (the one carrying the plugin instance).
        plugin: the engine plugin's name (the MJCF's ``<extension><plugin plugin=...>``).
        plugin_instance: the plugin instance's name.
        parts_sensor: the plugin sensor publishing the force parts.
        actuators: the actuator names of (delta_s, delta_r, thrust), from the plugin's config.
        fins: the fin bodies.
        trim_keyframe: the name of the keyframe holding the trim state.
        trim_speed: the trim surge speed u of that keyframe [m/s].
        params: the rigid-body data and coefficients (with :attr:`overrides` applied).
        overrides: plugin config values replaced by key (e.g. a scenario's ``plant.overrides``).
    """

    name: str
    folder: pathlib.Path
    mjcf: pathlib.Path
    scene: pathlib.Path
    body: str
    plugin: str
    plugin_instance: str
    parts_sensor: str
    actuators: tuple[str, str, str]
    fins: tuple[Fin, ...]
    trim_keyframe: str
    trim_speed: float
    params: VehicleParams
    overrides: Mapping[str, float | str] = dataclasses.field(default_factory=dict)

    @property
    def coef(self) -> dict[str, float]:
        """The numeric plugin coefficients by config key (overrides applied)."""
        return self.params.coef

    @property
    def nominal_thrust(self) -> float:
        """Nominal propeller thrust X_prop [N]: held by controllers that do not set the thrust."""
        return self.params.coef["X_prop"]

    @property
    def fin_limit(self) -> float:
        """Fin deflection limit [rad] (inf: unlimited)."""
        return self.params.coef["fin_limit"]

    @property
    def thrust_limits(self) -> tuple[float, float]:
        """(thrust_min, thrust_max) [N]."""
        return self.params.coef["thrust_min"], self.params.coef["thrust_max"]

    @property
    def trim_nu(self) -> tuple[float, float, float, float, float, float]:
        """Body velocities of the trim state: (trim speed, 0, 0, 0, 0, 0) [m/s, rad/s]."""
        return (self.trim_speed, 0.0, 0.0, 0.0, 0.0, 0.0)

    def with_overrides(self, overrides: Mapping[str, float | str] | None) -> Vehicle:
        """This vehicle with plugin config values replaced (added to any earlier overrides).

        Raises:
            KeyError: a key the plugin instance does not have.
        """
        if not overrides:
            return self
        merged = types.MappingProxyType({**self.overrides, **overrides})
        return dataclasses.replace(self, params=self.params.with_overrides(overrides), overrides=merged)


def _floats(text: str, n: int, what: str, path: pathlib.Path) -> np.ndarray:
    vals = np.array([float(s) for s in text.split()])
    if vals.shape != (n,):
        raise ValueError(f"{path}: {what} must hold {n} numbers, got {text!r}")
    return vals


def _plugin_instance(root: ET.Element, path: pathlib.Path) -> tuple[ET.Element, ET.Element]:
    plugin = root.find("./extension/plugin")
    inst = root.find("./extension/plugin/instance")
    if plugin is None or inst is None:
        raise ValueError(f"{path}: no <extension><plugin><instance> holding the coefficients")
    return plugin, inst


def _vehicle_body(root: ET.Element, inst: ET.Element, path: pathlib.Path) -> ET.Element:
    """The body that carries the plugin instance."""
    name = inst.get("name")
    for body in root.iter("body"):
        if any(p.get("instance") == name for p in body.findall("plugin")):
            return body
    raise ValueError(f"{path}: no body carries the plugin instance {name!r}")


def _check_body(root: ET.Element, body: ET.Element, path: pathlib.Path) -> None:
    """Refuses what MuJoCo would compile into a vehicle that cannot fly, naming the element and value.

    The vehicle body's ``<inertial>``: a mass > 0 and principal moments > 0 that obey the triangle
    inequality (``diaginertia``).

    Raises:
        ValueError: the first such problem (one line, naming the file, the element and the value).
    """
    inertial = body.find("inertial")
    name = body.get("name", "?")
    if inertial is not None:
        where = f"{path}: <body name={name!r}> <inertial>"
        try:
            mass = float(inertial.get("mass", "nan"))
        except ValueError:
            mass = math.nan
        if not (math.isfinite(mass) and mass > 0):
            raise ValueError(f"{where} mass = {inertial.get('mass')!r}: must be a number > 0 [kg]")
        diag = inertial.get("diaginertia")
        if diag is not None:
            try:
                i = [float(v) for v in diag.split()]
            except ValueError:
                i = []
            ok = len(i) == 3 and all(math.isfinite(v) and v > 0 for v in i)
            if not (ok and i[0] + i[1] >= i[2] and i[1] + i[2] >= i[0] and i[0] + i[2] >= i[1]):
                raise ValueError(
                    f"{where} diaginertia = {diag!r}: must be three moments > 0 [kg m^2], each at most "
                    "the sum of the other two"
                )


def _params_from_root(root: ET.Element, path: pathlib.Path) -> VehicleParams:
    _, inst = _plugin_instance(root, path)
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
    body = _vehicle_body(root, inst, path)
    inertial = body.find("inertial")
    if inertial is None:
        raise ValueError(f"{path}: body {body.get('name')!r} has no <inertial>")
    mass = float(inertial.get("mass"))
    r_G = _floats(inertial.get("pos", "0 0 0"), 3, "inertial pos", path)
    i_cg = _floats(inertial.get("diaginertia"), 3, "diaginertia", path)
    # parallel-axis theorem, diagonal terms only (r_G lies on a principal axis for this vehicle)
    shift = mass * np.array([r_G[1] ** 2 + r_G[2] ** 2, r_G[0] ** 2 + r_G[2] ** 2, r_G[0] ** 2 + r_G[1] ** 2])
    r_B = _floats(strings.get("r_B", "0 0 0"), 3, "r_B", path)
    return VehicleParams(
        mass=mass,
        r_G=r_G,
        r_B=r_B,
        inertia_origin=i_cg + shift,
        inertia_cg=i_cg,
        coef=coef,
        strings=strings,
        source=path,
    )


def load_vehicle_params(path: str | pathlib.Path | None = None) -> VehicleParams:
    """Reads the vehicle's parameters from its MJCF (default: the default vehicle's).

    Raises:
        ValueError: the file lacks the plugin instance or the inertial of the body carrying it, or a
            value is malformed (the message names the file and the key).
    """
    path = pathlib.Path(path) if path is not None else paths.remus100_xml()
    return _params_from_root(ET.parse(path).getroot(), path)


def vehicle_folder(name_or_path: str | pathlib.Path | None = None) -> pathlib.Path:
    """The folder of a vehicle given by name (a folder of ``models/``), folder or descriptor path."""
    if name_or_path is None:
        name_or_path = DEFAULT_VEHICLE
    p = pathlib.Path(name_or_path)
    if p.is_file():
        return p.parent
    if p.is_dir():
        return p
    if isinstance(name_or_path, str) and "/" not in name_or_path:
        folder = paths.models_dir() / name_or_path
        if folder.is_dir():
            return folder
        known = sorted(d.name for d in paths.models_dir().iterdir() if (d / DESCRIPTOR).is_file())
        raise FileNotFoundError(f"unknown vehicle {name_or_path!r}; known: {', '.join(known)}")
    raise FileNotFoundError(f"no vehicle folder at {p}")


def _require(table: Mapping, key: str, kind: type, where: pathlib.Path):
    if key not in table:
        raise ValueError(f"{where}: missing key {key!r}")
    value = table[key]
    if not isinstance(value, kind):
        raise ValueError(f"{where}: key {key!r} = {value!r} must be a {kind.__name__}")
    return value


def load_vehicle(
    name_or_path: str | pathlib.Path | None = None, overrides: Mapping[str, float | str] | None = None
) -> Vehicle:
    """Reads a vehicle folder: its descriptor ``vehicle.toml`` and its MJCF.

    Args:
        name_or_path: a vehicle name (a folder of ``models/``, default ``remus100``), a vehicle
            folder, or the path of its ``vehicle.toml``.
        overrides: plugin config values replaced by key (see :meth:`Vehicle.with_overrides`).

    Raises:
        FileNotFoundError: no such vehicle.
        ValueError: a descriptor key is missing or malformed, or the MJCF lacks what it names (the
            message names the file and the key).
    """
    folder = vehicle_folder(name_or_path)
    desc_path = folder / DESCRIPTOR
    try:
        text = desc_path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FileNotFoundError(f"{folder}: no vehicle descriptor {DESCRIPTOR}") from None
    desc = _descriptor(text, desc_path)
    mjcf = folder / _require(desc, "mjcf", str, desc_path)
    scene = folder / _require(desc, "scene", str, desc_path)
    for key, f in (("mjcf", mjcf), ("scene", scene)):
        if not f.is_file():
            raise ValueError(f"{desc_path}: key {key!r}: no file {f}")
    vehicle = _parsed(folder, desc_path, text, mjcf, scene, mjcf.read_bytes())
    return _unshared(vehicle).with_overrides(overrides)


@functools.lru_cache(maxsize=16)
def _descriptor(text: str, desc_path: pathlib.Path) -> dict:
    """The parsed ``vehicle.toml`` (read-only: shared by the calls with the same text)."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{desc_path}: {exc}") from None
    except RecursionError:
        raise ValueError(f"{desc_path}: arrays or tables nested too deep") from None


def _unshared(vehicle: Vehicle) -> Vehicle:
    """A copy of a cached vehicle whose mutable parts (coefficient dicts, arrays) are its own."""
    p = vehicle.params
    params = _with_fields(
        p, coef=dict(p.coef), strings=dict(p.strings), r_G=p.r_G.copy(), r_B=p.r_B.copy(),
        inertia_origin=p.inertia_origin.copy(), inertia_cg=p.inertia_cg.copy(),
    )  # fmt: skip
    return _with_fields(vehicle, params=params)


def _with_fields(obj: Any, **changes: Any) -> Any:
    """``dataclasses.replace(obj, **changes)`` of a vehicle's frozen dataclass, without its ``__init__``.

    The classes have no ``__post_init__`` (nothing to check or derive): the copy holds the same
    fields' values, which ``replace`` took about three times as long to put there.
    """
    new = object.__new__(type(obj))
    values = new.__dict__
    for name in _field_names(type(obj)):
        values[name] = getattr(obj, name)
    values.update(changes)
    return new


@functools.cache
def _field_names(cls: type) -> tuple[str, ...]:
    if hasattr(cls, "__post_init__"):
        raise TypeError(f"{cls.__name__} has a __post_init__: copy it with dataclasses.replace")
    return tuple(f.name for f in dataclasses.fields(cls))


@functools.lru_cache(maxsize=16)
def _parsed(
    folder: pathlib.Path, desc_path: pathlib.Path, text: str, mjcf: pathlib.Path, scene: pathlib.Path,
    mjcf_bytes: bytes,
) -> Vehicle:  # fmt: skip
    """The vehicle the descriptor ``text`` and the MJCF's bytes describe, parsed once per content.

    Keyed by the files' contents (not their times): a batch of runs reads the same vehicle once
    (its parse was about 2 ms a run), and an edited file is parsed again.
    """
    desc = _descriptor(text, desc_path)
    try:
        root = ET.fromstring(mjcf_bytes)
    except ET.ParseError as exc:  # malformed or truncated: the message gives the line and column
        raise ValueError(f"{mjcf}: not valid XML ({exc})") from None
    plugin, inst = _plugin_instance(root, mjcf)
    params = _params_from_root(root, mjcf)
    _check_body(root, _vehicle_body(root, inst, mjcf), mjcf)
    body = _vehicle_body(root, inst, mjcf).get("name")
    if not body:
        raise ValueError(f"{mjcf}: the body carrying the plugin instance has no name")
    bodies = {b.get("name") for b in root.iter("body")}
    actuator_names = {a.get("name") for a in root.findall("./actuator/*")}
    actuators = []
    for key in ACTUATOR_KEYS:
        name = params.strings.get(key)
        if name not in actuator_names:
            raise ValueError(f"{mjcf}: plugin config {key!r} = {name!r} names no <actuator>")
        actuators.append(name)
    fins = []
    for fin_body, spec in _require(desc, "fins", dict, desc_path).items():
        where = f"fins.{fin_body}"
        if fin_body not in bodies:
            raise ValueError(f"{desc_path}: key {where!r}: {mjcf.name} has no body {fin_body!r}")
        channel, axis = spec.get("channel"), spec.get("axis")
        if channel not in CHANNELS[:2]:
            raise ValueError(f"{desc_path}: key '{where}.channel' = {channel!r} must be delta_s or delta_r")
        if axis not in _AXES:
            raise ValueError(f"{desc_path}: key '{where}.axis' = {axis!r} must be x, y or z")
        fins.append(Fin(fin_body, channel, _AXES[axis]))
    key_name = _require(desc, "trim_keyframe", str, desc_path)
    key = root.find(f"./keyframe/key[@name='{key_name}']")
    if key is None or key.get("qvel") is None or key.get("qpos") is None:
        raise ValueError(
            f"{desc_path}: key 'trim_keyframe': {mjcf.name} has no keyframe {key_name!r} with qpos and qvel"
        )
    qpos = _floats(key.get("qpos"), 7, f"keyframe {key_name!r} qpos", mjcf)
    qvel = _floats(key.get("qvel"), 6, f"keyframe {key_name!r} qvel", mjcf)
    # the free joint's linear velocity is in the world frame: u = R(q)[:, 0] . v (exact for a level key)
    w, x, y, z = qpos[3:7]
    body_x = (1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y))
    trim_speed = float(sum(a * b for a, b in zip(body_x, qvel[:3])))
    sensor = _require(desc, "parts_sensor", str, desc_path)
    if root.find(f"./sensor/plugin[@name='{sensor}']") is None:
        raise ValueError(f"{desc_path}: key 'parts_sensor': {mjcf.name} has no plugin sensor {sensor!r}")
    vehicle = Vehicle(
        name=_require(desc, "name", str, desc_path),
        folder=folder,
        mjcf=mjcf,
        scene=scene,
        body=body,
        plugin=plugin.get("plugin", ""),
        plugin_instance=inst.get("name", ""),
        parts_sensor=sensor,
        actuators=tuple(actuators),
        fins=tuple(fins),
        trim_keyframe=key_name,
        trim_speed=trim_speed,
        params=params,
        overrides=types.MappingProxyType({}),
    )
    return vehicle


def vehicle_of(settings: Mapping[str, Any], actuators: bool = True, shared: bool = False) -> Vehicle:
    """The vehicle a resolved scenario flies: ``plant.vehicle`` with the scenario's overrides.

    The overrides are those the plant compiles (``plant.overrides`` and the actuators' fin limit,
    lag and rate limit), so the controllers' model constants are the plant's.

    Args:
        settings: the resolved scenario (or a run summary's settings).
        actuators: apply the ``actuators`` table too; False: the vehicle's own fin limit, lag and
            rate (its model file's, e.g. as the scale of its fin authority), ``plant.overrides`` only.
        shared: the kept vehicle itself, not a copy whose coefficients and arrays are the caller's
            own (for a caller that only reads it: a copy costs about 10 us).
    """
    act = settings.get("actuators", {}) if actuators else {}
    overrides = {k: act[k] for k in ("fin_limit", "fin_tau", "fin_rate") if act.get(k) is not None}
    overrides.update(settings.get("plant", {}).get("overrides", {}) or {})
    name = settings.get("plant", {}).get("vehicle")
    key = (os.getcwd(), str(name), tuple(sorted((k, repr(v)) for k, v in overrides.items())))
    pinned = _PINNED.get()
    if pinned is not None and key in pinned:
        return pinned[key] if shared else _unshared(pinned[key])
    hit = _VEHICLES.get(key)
    if hit is not None and hit[0] == _stamp(hit[1]):
        vehicle = hit[1]
    else:
        vehicle = load_vehicle(name).with_overrides(overrides)
        if len(_VEHICLES) >= 64:
            _VEHICLES.clear()
        _VEHICLES[key] = (_stamp(vehicle), vehicle)
    if pinned is not None:
        pinned[key] = vehicle
    return vehicle if shared else _unshared(vehicle)


@contextlib.contextmanager
def files_pinned() -> Iterator[None]:
    """Within the block, :func:`vehicle_of` looks at a vehicle's files once, not at every call.

    Outside it, each call checks the files' stamps (three ``stat`` calls, about 14 µs) so that an
    edited model file is read again; a batch of runs, which reads the vehicle several times a run,
    holds its files as they were when it first read them. Nested blocks share the outer one's.
    """
    token = _PINNED.set({}) if _PINNED.get() is None else None
    try:
        yield
    finally:
        if token is not None:
            _PINNED.reset(token)


#: the vehicles :func:`vehicle_of` made, by working folder, vehicle setting and overrides, with the
#: stamp of their files: each run of a sweep asks twice (its controllers, its task), and a read of
#: the folder took about 0.2 ms; a file that changed (its time or size) is read again
_VEHICLES: dict[tuple, tuple[tuple, Vehicle]] = {}
#: the vehicles :func:`vehicle_of` gave within a :func:`files_pinned` block (None: outside one)
_PINNED: contextvars.ContextVar[dict[tuple, Vehicle] | None] = contextvars.ContextVar("pinned", default=None)


def _stamp(vehicle: Vehicle) -> tuple:
    """(path, modification time, size) of the vehicle's descriptor, MJCF and scene (None: gone)."""
    out = []
    for path in (vehicle.folder / DESCRIPTOR, vehicle.mjcf, vehicle.scene):
        try:
            st = os.stat(path)
        except OSError:
            out.append((str(path), None))
            continue
        out.append((str(path), st.st_mtime_ns, st.st_size))
    return tuple(out)


def model_timestep(mjcf: str | pathlib.Path) -> float:
    """The physics step [s] a vehicle's MJCF sets (its ``<option timestep>``; MuJoCo's 2 ms if unset)."""
    option = ET.parse(mjcf).getroot().find("option")
    return float(option.get("timestep", "0.002")) if option is not None else 0.002
