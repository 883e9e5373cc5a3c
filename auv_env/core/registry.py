"""Parts of a run by name: built-ins, and third-party ones through package entry points.

Plants, reference signals, disturbances and sensors are looked up in registries of this module's
:class:`Registry`; the controllers' (``controllers.registry.ControllerRegistry``) is one too,
naming its parts by ``name`` instead of ``kind``. A registered part is a class with a ``kind``
class attribute (its name in scenario files), a one-line docstring and, for parts that occupy one
of several places of a scenario, a ``slot`` (e.g. a disturbance's ``d_out``, ``current`` or
``waves``). A third-party package adds one in its ``pyproject.toml``, without editing this repository::

    [project.entry-points."auv_testbed.references"]
    chirp = "my_package.refs:Chirp"

Built-in parts are registered as ``"module:attribute"`` strings (:meth:`Registry.add_lazy`), as
Gymnasium registers environments: a built-in's module is imported only when its name is asked
for, so a registry (and the schema that lists its names) costs no import of the parts themselves.

In a family with slots an entry point's name is ``<slot>.<kind>`` (``d_out.chirp``); names are
unique within a slot: an entry point repeating a built-in's name is refused
(:class:`DuplicateNameError`). Entry points are read each time a registry is built (nothing is
cached process-wide) and loaded only when their name is asked for (or the schema lists them).
"""

from __future__ import annotations

import dataclasses
import difflib
import importlib
import importlib.metadata
import inspect
from collections.abc import Mapping
from typing import Any, ClassVar

#: entry-point group of each family of parts
GROUPS = {
    "plant": "auv_testbed.plants",
    "reference": "auv_testbed.references",
    "disturbance": "auv_testbed.disturbances",
    "sensor": "auv_testbed.sensors",
}


class RegistryError(LookupError):
    """A name is unknown, or an entry point does not give a usable class."""


class DuplicateNameError(ValueError):
    """Two parts claim the same name (in the same slot)."""


@dataclasses.dataclass(frozen=True)
class _Entry:
    name: str
    source: str
    cls: type | None = None
    entry_point: importlib.metadata.EntryPoint | None = None
    target: str | None = None  # "module:attribute" of a lazily registered built-in


def load_target(target: str) -> Any:
    """The object a ``"module:attribute"`` string names (the module imported; ``attribute`` may be dotted)."""
    module, sep, attr = target.partition(":")
    if not sep or not module or not attr:
        raise ValueError(f"{target!r} is not 'module:attribute'")
    obj = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


def doc_line(cls: type) -> str:
    """The first line of a class's docstring."""
    lines = inspect.cleandoc(cls.__doc__ or "").splitlines()
    return lines[0] if lines else ""


class Registry:
    """Parts of one family by name.

    A subclass may name its parts by another class attribute (:attr:`name_attribute`), raise its
    own error types (:attr:`unknown_error`, :attr:`duplicate_error`) and list its names sorted
    (:attr:`sorted_names`), as the controllers' registry does.

    Args:
        family: ``plant``, ``reference``, ``disturbance`` or ``sensor`` (used in messages).
        base: the class every entry must subclass (None: any class with a ``kind``).
        group: the entry-point group (default: :data:`GROUPS` of ``family``).
        slotted: parts have a ``slot``; they are registered as ``<slot>.<kind>``.
    """

    #: the class attribute that holds a part's registry name
    name_attribute: ClassVar[str] = "kind"
    #: raised for an unknown name or an entry point that does not give a usable class
    unknown_error: ClassVar[type[LookupError]] = RegistryError
    #: raised when two parts claim the same name
    duplicate_error: ClassVar[type[ValueError]] = DuplicateNameError
    #: :meth:`names` sorted (else in registration order, built-ins first)
    sorted_names: ClassVar[bool] = False

    def __init__(
        self, family: str, base: type | None = None, group: str | None = None, slotted: bool = False
    ):
        self.family = family
        self.base = base
        self.group = group or GROUPS[family]
        self.slotted = slotted
        self._entries: dict[str, _Entry] = {}
        self._loaded: dict[str, type] = {}

    def key(self, cls: type) -> str:
        """The registry name of a part class: its ``kind``, or ``<slot>.<kind>`` in a slotted family."""
        kind = getattr(cls, self.name_attribute)
        return f"{cls.slot}.{kind}" if self.slotted else kind

    def _add(self, entry: _Entry) -> None:
        if entry.name in self._entries:
            raise self.duplicate_error(
                f"{self.family} name {entry.name!r} is taken: "
                f"{self._entries[entry.name].source} and {entry.source}"
            )
        self._entries[entry.name] = entry

    def add(self, cls: type, name: str | None = None) -> None:
        """Registers ``cls`` under ``name`` (default :meth:`key`); duplicates are refused."""
        self._check(cls, name or "?", f"{getattr(cls, '__module__', '?')}")
        name = name or self.key(cls)
        self._add(_Entry(name=name, source=f"{cls.__module__}.{cls.__qualname__}", cls=cls))

    def add_lazy(self, name: str, target: str) -> None:
        """Registers the class ``target`` (``"module:attribute"``) as ``name``, imported on first use.

        The class's own name (:meth:`key`) must be ``name``; that is checked when it is loaded.
        """
        self._add(_Entry(name=name, source=target, target=target))

    def add_entry_points(self, snapshot: Any = None, *, group: str | None = None) -> None:
        """Registers every entry point of the group (loaded lazily, on first use).

        Args:
            snapshot: the installed entry points read once (``importlib.metadata.entry_points()``)
                to share between the registries of one validation pass; None: read now.
            group: another entry-point group to read (default: the registry's).
        """
        group = group or self.group
        eps = snapshot.select(group=group) if snapshot is not None else None
        if eps is None:
            eps = importlib.metadata.entry_points(group=group)
        for ep in eps:
            dist = getattr(ep, "dist", None)
            where = f" from {dist.name}" if dist is not None and getattr(dist, "name", None) else ""
            self._add(_Entry(name=ep.name, source=f"entry point {ep.value!r}{where}", entry_point=ep))

    def _check(self, obj: Any, name: str, source: str) -> None:
        ok = isinstance(obj, type) and (self.base is None or issubclass(obj, self.base))
        if not ok or not getattr(obj, self.name_attribute, ""):
            need = self.base.__name__ if self.base is not None else "class"
            raise self.unknown_error(
                f"{self.family} {name!r} ({source}) is {obj!r}, not a {need} with a {self.name_attribute}"
            )
        if self.slotted and not getattr(obj, "slot", ""):
            raise self.unknown_error(f"{self.family} {name!r} ({source}) has no slot")

    def names(self) -> list[str]:
        """The registered names, in registration order (built-ins first), or sorted (:attr:`sorted_names`)."""
        return sorted(self._entries) if self.sorted_names else list(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def get(self, name: str) -> type:
        """The class registered as ``name``.

        Raises:
            RegistryError: unknown name (with close matches), or an entry point that fails to load
                or does not give a class of the family.
        """
        entry = self._entries.get(name)
        if entry is None:
            close = difflib.get_close_matches(name, self.names(), n=3, cutoff=0.5)
            hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
            raise self.unknown_error(f"unknown {self.family} {name!r}{hint} Known: {', '.join(self.names())}")
        if entry.cls is not None:
            return entry.cls
        if name in self._loaded:
            return self._loaded[name]
        try:
            if entry.target is not None:
                obj = load_target(entry.target)
            else:
                assert entry.entry_point is not None
                obj = entry.entry_point.load()
        except Exception as exc:  # noqa: BLE001 (report any import failure with its source)
            msg = f"{self.family} {name!r} ({entry.source}) failed to load: {exc}"
            raise self.unknown_error(msg) from exc
        self._check(obj, name, entry.source)
        if self.slotted and self.key(obj) != name:
            raise self.unknown_error(
                f"{self.family} {name!r} ({entry.source}) is {self.key(obj)!r}: an entry point's name "
                "must be <slot>.<kind> of its class"
            )
        if entry.target is not None and self.key(obj) != name:
            raise self.unknown_error(f"{self.family} {name!r} ({entry.source}) is named {self.key(obj)!r}")
        self._loaded[name] = obj
        return obj

    def classes(self, slot: str | None = None) -> dict[str, type]:
        """Kind -> class of every entry (of ``slot``, if given); entry points that fail are skipped."""
        out = {}
        for name in self.names():
            if slot is not None and not name.startswith(slot + "."):
                continue
            try:
                cls = self.get(name)
            except self.unknown_error:
                continue
            out[getattr(cls, self.name_attribute)] = cls
        return out

    def kind(self, kind: str, slot: str | None = None) -> type:
        """The class of ``kind`` (in ``slot`` for a slotted family); see :meth:`get`."""
        return self.get(f"{slot}.{kind}" if self.slotted else kind)


def build(
    family: str,
    builtins: Mapping[str, str] | tuple[type, ...],
    base: type | None = None,
    *,
    slotted: bool = False,
    entry_points: Any = True,
) -> Registry:
    """A registry of ``builtins`` and the installed entry points of the family's group.

    Args:
        family: the family (a key of :data:`GROUPS`).
        builtins: the built-ins: name -> ``"module:attribute"`` (imported on first use), or classes.
        base: the class every entry must subclass.
        slotted: parts have slots (names ``<slot>.<kind>``).
        entry_points: True: read the entry points now; False: built-ins only; an
            ``importlib.metadata.EntryPoints`` snapshot: take them from it.
    """
    reg = Registry(family, base, slotted=slotted)
    add_builtins(reg, builtins)
    if entry_points is True:
        reg.add_entry_points()
    elif entry_points is not False:
        reg.add_entry_points(entry_points)
    return reg


def add_builtins(reg: Registry, builtins: Mapping[str, str] | tuple[type, ...]) -> None:
    """Registers built-ins: a mapping name -> ``"module:attribute"`` lazily, classes at once."""
    if isinstance(builtins, Mapping):
        for name, target in builtins.items():
            reg.add_lazy(name, target)
    else:
        for cls in builtins:
            reg.add(cls)


def lookup(make_registry: Any, name: str, registry: Registry | None = None) -> type:
    """The class ``name`` of a family, from ``registry`` or else the built-ins.

    The entry points are read only for a name that is not built in, so that building a run's
    objects stays cheap (an entry-point scan costs about 0.1 s).

    Args:
        make_registry: the family's registry function (``entry_points=`` keyword).
        name: the registry name (``<slot>.<kind>`` in a slotted family).
        registry: a registry to use instead.
    """
    if registry is not None:
        return registry.get(name)
    reg = _BUILT_INS.get(make_registry)
    if reg is None:  # the built-ins do not change: one registry of them per family and process
        reg = _BUILT_INS[make_registry] = make_registry(entry_points=False)
    if name not in reg:
        reg = make_registry(entry_points=True)
    return reg.get(name)


#: the built-ins-only registry of each family :func:`lookup` was asked (by registry function)
_BUILT_INS: dict[Any, Registry] = {}
