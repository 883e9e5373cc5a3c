"""The controller registry as the scenario layer sees it: names, documented settings, construction.

Controllers describe their settings in one frozen dataclass (``settings_class``); this module reads
its fields (names, types, defaults) and the Google-style ``Attributes:`` section of its docstring
(meaning, and the unit in square brackets) so that scenario validation and the generated
documentation use the controller's own description. The registry is built afresh on each call
(it includes third-party entry points; nothing is cached process-wide).
"""

from __future__ import annotations

import dataclasses
import inspect
import re
from collections.abc import Mapping
from typing import Any

from auv_env.core.registry import add_builtins
from controllers.composite import Composite
from controllers.registry import BUILTINS, ControllerRegistry, default_registry

#: the table keys of a controller slot that are not the controller's settings
RESERVED = ("name", "depth", "heading", "speed")


@dataclasses.dataclass(frozen=True)
class ControllerInfo:
    """A registered controller.

    Attributes:
        name: registry name.
        doc: first line of the class docstring.
        settings: its settings dataclass (None if it failed to load).
        channels: the command channels it sets (``delta_s``, ``delta_r``, ``thrust``).
        field_docs: setting name -> description from the settings docstring.
        error: why it failed to load (entry points), or None.
    """

    name: str
    doc: str
    settings: type | None
    channels: tuple[str, ...]
    field_docs: dict[str, str]
    error: str | None = None


def registry() -> Any:
    """A fresh registry (built-ins and the entry points installed now)."""
    return default_registry()


_ATTR = re.compile(r"^(\s*)(\w+):\s*(.*)$")


def attribute_docs(cls: type) -> dict[str, str]:
    """Setting name -> description, from the ``Attributes:`` sections of ``cls`` and its bases."""
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        text = inspect.cleandoc(klass.__dict__.get("__doc__") or "")
        lines = text.splitlines()
        try:
            start = next(i for i, ln in enumerate(lines) if ln.strip() == "Attributes:")
        except StopIteration:
            continue
        current: str | None = None
        indent: int | None = None
        for ln in lines[start + 1 :]:
            if not ln.strip():
                current = None
                continue
            m = _ATTR.match(ln)
            if m and (indent is None or len(m.group(1)) == indent):
                indent = len(m.group(1))
                current = m.group(2)
                docs[current] = m.group(3).strip()
            elif current is not None and indent is not None and len(ln) - len(ln.lstrip()) > indent:
                docs[current] += " " + ln.strip()
            else:
                break
    return docs


def unit_of(doc: str) -> str:
    """The unit written in square brackets in a description (``"gain [1/s] (> 0)"`` -> ``1/s``)."""
    m = re.search(r"\[([^\]]+)\]", doc)
    return m.group(1) if m else ""


def registered(builtins_only: bool = False) -> list[ControllerInfo]:
    """Every controller of the registry (built-ins and entry points), sorted by name.

    Args:
        builtins_only: only the controllers shipped with the testbed (for the generated docs).
    """
    reg = default_registry()
    if builtins_only:
        reg = ControllerRegistry()
        add_builtins(reg, BUILTINS)
    out = []
    for name in reg.names():
        try:
            cls = reg.get(name)
        except LookupError as exc:
            out.append(ControllerInfo(name, "(failed to load)", None, (), {}, str(exc)))
            continue
        doc = inspect.cleandoc(cls.__doc__ or "").splitlines()
        settings = getattr(cls, "settings_class", None)
        out.append(
            ControllerInfo(
                name=name,
                doc=doc[0] if doc else "",
                settings=settings,
                channels=tuple(sorted(getattr(cls, "channels", ()))),
                field_docs=attribute_docs(settings) if settings is not None else {},
            )
        )
    return out


def settings_params(table: Mapping[str, Any]) -> dict[str, Any]:
    """The controller settings of a resolved controller table (its keys but ``name``)."""
    return {k: v for k, v in table.items() if k not in RESERVED}


def check_params(name: str, params: Mapping[str, Any], registry: Any = None) -> None:
    """Builds the settings of controller ``name`` from ``params`` (the controller's own checks).

    Args:
        name: registry name.
        params: its settings.
        registry: the registry to use (default: a fresh one).

    Raises:
        ValueError: unknown controller, or a setting the controller refuses (its message).
    """
    try:
        cls = (registry or default_registry()).get(name)
    except LookupError as exc:
        raise ValueError(str(exc)) from None
    cls.settings_class.from_params(**params)


def make(controller: Mapping[str, Any], registry: Any = None, vehicle: Any = None) -> Any:
    """The controller a resolved ``controller`` table describes (a composite or one controller).

    Args:
        controller: the resolved ``controller`` table.
        registry: the registry to use (default: a fresh one).
        vehicle: the vehicle of the controllers' models (:func:`~auv_env.core.vehicle.vehicle_of` a
            scenario); None: the default vehicle.
    """
    reg = registry or default_registry()
    if controller["name"] != "composite":
        return reg.make(controller["name"], vehicle, **settings_params(controller))
    kids: dict[str, Any] = {"depth": None, "heading": None, "speed": None}
    for role in ("depth", "heading", "speed"):
        slot = controller[role]
        if slot["name"] != "none":
            kids[role] = reg.make(slot["name"], vehicle, **settings_params(slot))
    return Composite(**kids, vehicle=vehicle)
