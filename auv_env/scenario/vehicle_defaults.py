"""The scenario's vehicle (``plant.vehicle``) and the defaults that come from it.

A scenario flies the vehicle ``plant.vehicle`` names: a folder of ``models/`` by name (default
``remus100``) or a vehicle folder by path, relative to the scenario file's folder. The schema's
defaults of the keys whose value is the vehicle's (the fin limit, the initial velocities at the
trim speed, the reduced plant's surge speed, a speed reference's value, the controllers' fin
limit, thrust and thrust limits) are the default vehicle's; for another vehicle, :func:`apply`
replaces those the scenario does not set by that vehicle's, so that a resolved scenario holds the
numbers it flies.

A run's id hashes a vehicle given by name as its name, and a vehicle given by path as
:func:`content_digest` of its folder (its descriptor and MJCF files), not as the absolute folder the
resolved scenario holds: moving the checkout, or copying a scenario with its vehicle folder elsewhere,
keeps the ids; changing a number in the vehicle's MJCF changes them.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import pathlib
import tomllib
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping
from typing import Any

from auv_env.core.vehicle import DEFAULT_VEHICLE, DESCRIPTOR, Vehicle, load_vehicle
from auv_env.scenario import controllers as ctl
from auv_env.scenario import schema
from controllers import speed_pi
from controllers.base import vehicle_fin_limit, vehicle_thrust


def _is_name(value: str) -> bool:
    """A vehicle name (a folder of ``models/``) rather than a path."""
    return "/" not in value and "\\" not in value and not value.startswith(".")


def resolve_vehicle(value: str, source: str) -> tuple[str, Vehicle]:
    """The canonical ``plant.vehicle`` (a name, or an absolute folder) and the vehicle it names.

    Args:
        value: the scenario's ``plant.vehicle``.
        source: the scenario file (relative folders are resolved against its folder; a source
            without a folder, such as ``<string>``: against the working directory).

    Raises:
        FileNotFoundError: no such vehicle.
        ValueError: its descriptor or MJCF is malformed (the message names the file and the key).
    """
    if _is_name(value):
        return value, load_vehicle(value)
    path = pathlib.Path(value).expanduser()
    if not path.is_absolute():
        path = pathlib.Path(source).parent / path  # "<string>" or "x.toml": the working directory
    path = path.resolve()
    if not path.exists():
        raise FileNotFoundError(f"no vehicle folder at {path}")
    vehicle = load_vehicle(path)
    return str(vehicle.folder), vehicle


def _mjcf_files(main: pathlib.Path) -> list[pathlib.Path]:
    """An MJCF file and the files its ``<include>`` elements name, recursively, in document order.

    MuJoCo resolves an include's ``file`` against the main file's folder; a file that does not
    exist or does not parse is kept (its bytes, or their absence, still go into the digest).
    """
    out: list[pathlib.Path] = []
    todo = [main]
    while todo:
        f = todo.pop(0)
        if f in out:
            continue
        out.append(f)
        try:
            root = ET.parse(f).getroot()
        except (OSError, ET.ParseError):
            continue
        todo += [main.parent / e.get("file") for e in root.iter("include") if e.get("file")]
    return out


def content_digest(folder: str | os.PathLike) -> str:
    """SHA-256 (hex) of a vehicle folder's content: its descriptor and MJCF files.

    The files are the descriptor ``vehicle.toml``, the MJCF and the scene it names, and every file
    their ``<include>`` elements name, each hashed with its path relative to the folder (so the
    digest does not depend on where the folder lies). Meshes and textures are left out: they are
    the vehicle's look (visual geoms, no mass, no contact); its numbers are in the MJCF.

    Args:
        folder: the vehicle folder.
    """
    folder = pathlib.Path(folder)
    desc_path = folder / DESCRIPTOR
    files = [desc_path]
    try:
        desc = tomllib.loads(desc_path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError):
        desc = {}
    for key in ("mjcf", "scene"):
        if isinstance(desc.get(key), str):
            files += [f for f in _mjcf_files(folder / desc[key]) if f not in files]
    h = hashlib.sha256()
    for f in files:
        h.update(os.path.relpath(f, folder).replace(os.sep, "/").encode() + b"\0")
        try:
            data = f.read_bytes()
        except OSError:
            data = b""  # a missing file: its name alone
        h.update(len(data).to_bytes(8, "little") + data)
    return h.hexdigest()


def hashed_form(value: str) -> str:
    """What a run's id hashes for a resolved ``plant.vehicle``: a name as is, a folder by content.

    A folder becomes ``"sha256:<content_digest>"``.
    """
    return value if _is_name(value) else f"sha256:{content_digest(value)}"


def _vehicle_factories() -> dict[Callable[[], Any], Callable[[Vehicle], Any]]:
    """Settings default factories whose value is the default vehicle's -> that value of a vehicle."""
    return {
        vehicle_fin_limit: lambda v: v.fin_limit,
        vehicle_thrust: lambda v: v.nominal_thrust,
        speed_pi._thrust_min: lambda v: v.thrust_limits[0],  # noqa: SLF001 (its settings' default)
        speed_pi._thrust_max: lambda v: v.thrust_limits[1],  # noqa: SLF001
    }


def _given(raw: Mapping[str, Any], *keys: str) -> bool:
    node: Any = raw
    for k in keys:
        if not isinstance(node, Mapping) or k not in node:
            return False
        node = node[k]
    return True


def _controller_slots(settings: Mapping[str, Any]) -> list[tuple[tuple[str, ...], dict[str, Any]]]:
    ctrl = settings.get("controller", {})
    if ctrl.get("name") == "composite":
        return [(("controller", k), ctrl[k]) for k in ("depth", "heading", "speed") if k in ctrl]
    return [(("controller",), ctrl)]


def apply(settings: dict[str, Any], raw: Mapping[str, Any], vehicle: Vehicle, memo: Any = None) -> None:
    """Replaces, in resolved ``settings``, the vehicle-derived defaults the scenario did not set.

    Args:
        settings: the resolved scenario (changed in place).
        raw: the scenario as given (overrides applied): which keys it sets.
        vehicle: the scenario's vehicle (without overrides: a default is the model file's value).
        memo: the validation pass's registry cache.
    """
    if not _given(raw, "actuators", "fin_limit"):
        settings["actuators"]["fin_limit"] = vehicle.fin_limit
    if not _given(raw, "initial", "nu"):
        settings["initial"]["nu"] = list(vehicle.trim_nu)
    if not _given(raw, "plant", "surge_speed"):
        settings["plant"]["surge_speed"] = vehicle.trim_speed
    speed = settings["reference"]["speed"]
    cls = schema.REFERENCE.child("speed").variants.classes(memo).get(speed.get("kind"))
    if cls is not None and dataclasses.is_dataclass(cls):
        for f in dataclasses.fields(cls):
            if f.metadata.get("channel_default") and not _given(raw, "reference", "speed", f.name):
                speed[f.name] = vehicle.trim_speed
    factories = _vehicle_factories()
    reg = ctl.registry()
    for path, slot in _controller_slots(settings):
        name = slot.get("name")
        if not name or name in ("none", "composite"):
            continue
        try:
            settings_cls = getattr(reg.get(name), "settings_class", None)
        except LookupError:
            continue
        if settings_cls is None or not dataclasses.is_dataclass(settings_cls):
            continue
        for f in dataclasses.fields(settings_cls):
            of = factories.get(f.default_factory) if f.default_factory is not dataclasses.MISSING else None
            if of is not None and f.name in slot and not _given(raw, *path, f.name):
                slot[f.name] = of(vehicle)


def vehicle_name(settings: Mapping[str, Any]) -> str:
    """The resolved scenario's ``plant.vehicle`` (default: the default vehicle)."""
    return settings.get("plant", {}).get("vehicle", DEFAULT_VEHICLE)
