"""Typed settings of registered parts: one frozen dataclass per kind, its fields documented in place.

A part of a run (a plant kind, a reference signal, a disturbance, a sensor) declares its settings
as a frozen dataclass whose fields carry their unit, range and meaning in ``metadata`` (built with
:func:`setting`). The scenario schema is derived from those fields (:func:`schema_fields`), so a
part's settings are described in one place, as the controllers' are. A refused value raises
:class:`SettingsError`, which carries the key and the value as attributes (callers never parse the
message).
"""

from __future__ import annotations

import dataclasses
import functools
import pickle
import typing
from collections.abc import Mapping
from typing import Any

from auv_env.core.fields import REQUIRED, Field


class SettingsError(ValueError):
    """A setting is unknown or out of range; the message names it.

    Attributes:
        key: the setting's name (None when no single setting is at fault).
        value: the refused value (None for an unknown setting's absent value).
        must: what the value must be (e.g. ``"> 0 [s]"``), or ``""``.
        owner: the settings class's name, or ``""``.
    """

    def __init__(
        self, message: str, *, key: str | None = None, value: Any = None, must: str = "", owner: str = ""
    ):
        super().__init__(message)
        self.key = key
        self.value = value
        self.must = must
        self.owner = owner


#: the metadata keys :func:`setting` stores (the arguments of :class:`auv_env.core.fields.Field`)
_FIELD_ARGS = ("unit", "doc", "type", "low", "high", "low_open", "high_open", "choices", "pattern",
               "min_len", "finite")  # fmt: skip


def setting(default: Any = dataclasses.MISSING, *, channel_default: bool = False, **meta: Any) -> Any:
    """A dataclass field with its schema description in ``metadata``.

    Args:
        default: the default value (a list is copied per instance); omitted: the key is required.
        channel_default: the default depends on where the settings are used (e.g. a constant
            reference's value: 5 m for depth, 0 rad for heading); the schema supplies it.
        **meta: ``unit``, ``doc``, ``type`` (``float``, ``int``, ``bool``, ``str``, ``float[N]``,
            ``float[]``; default from the annotation), ``low``, ``high``, ``low_open``, ``high_open``,
            ``choices``, ``pattern``, ``min_len``, ``finite``, as in
            :class:`auv_env.core.fields.Field`.
    """
    unknown = set(meta) - set(_FIELD_ARGS)
    if unknown:
        raise TypeError(f"setting() got unknown metadata {sorted(unknown)}")
    metadata = {**meta, "channel_default": channel_default}
    if isinstance(default, list | tuple):
        frozen = tuple(default)
        return dataclasses.field(default=frozen, metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


_TYPES = {float: "float", int: "int", bool: "bool", str: "str"}


def _type_of(f: dataclasses.Field, hints: Mapping[str, Any]) -> str:
    if "type" in f.metadata:
        return f.metadata["type"]
    hint = hints.get(f.name, f.type)
    if hint in _TYPES:
        return _TYPES[hint]
    if typing.get_origin(hint) in (tuple, list) or "Sequence" in str(hint):
        return "float[]"
    raise TypeError(f"setting {f.name!r}: no scenario type for {hint!r}; give type= in setting()")


def schema_fields(
    cls: type,
    *,
    unit: str = "",
    channel_default: Any = dataclasses.MISSING,
    skip: tuple[str, ...] = (),
) -> tuple[Any, ...]:
    """The scenario-schema fields (:class:`auv_env.core.fields.Field`) of a settings dataclass.

    Args:
        cls: a dataclass whose fields were made with :func:`setting` (others are documented from
            their annotation and default only).
        unit: replaces ``{unit}`` in the fields' units (a reference's channel unit).
        channel_default: the default of the fields marked ``channel_default``.
        skip: field names left out.
    """
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        if f.name in skip or not f.init:
            continue
        meta = dict(f.metadata)
        if meta.get("channel_default") and channel_default is not dataclasses.MISSING:
            default: Any = channel_default
        elif f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            default = REQUIRED
        typ = _type_of(f, hints)
        if isinstance(default, tuple):
            default = list(default)
        if typ == "float" and isinstance(default, int) and not isinstance(default, bool):
            default = float(default)
        args = {k: meta[k] for k in _FIELD_ARGS if k in meta and k != "type"}
        if "unit" in args:
            args["unit"] = args["unit"].replace("{unit}", unit)
        if "choices" in args:
            args["choices"] = tuple(args["choices"])
        out.append(Field(f.name, typ, default, **args))
    return tuple(out)


def refuse_unknown(cls: type, params: Mapping[str, Any]) -> None:
    """Raises :class:`SettingsError` (key = the name) for a name the dataclass ``cls`` has no field for.

    The message lists the known settings.
    """
    known = [f.name for f in dataclasses.fields(cls) if f.init]
    for key in params:
        if key not in known:
            raise SettingsError(
                f"unknown setting {key!r} for {cls.__name__}; known settings: {', '.join(known)}",
                key=key,
                value=params[key],
                owner=cls.__name__,
            )


@functools.cache
def _check_fields(cls: type) -> tuple[Any, ...]:
    """:func:`schema_fields` of ``cls``, built once per class, to check values (not to hand out defaults).

    ``typing.get_type_hints`` is costly, and a batch builds its settings once per run.
    """
    return schema_fields(cls)


@dataclasses.dataclass(frozen=True)
class Settings:
    """Base of a part's settings: validated at construction against the fields' own metadata.

    Subclasses are frozen dataclasses whose fields are made with :func:`setting`; they may extend
    :meth:`validate` with checks that involve several fields.
    """

    def __post_init__(self) -> None:
        normalized = {}
        for sf in _check_fields(type(self)):
            value = getattr(self, sf.name)
            if isinstance(value, tuple):
                value = list(value)
            try:
                checked = sf.check(value)
            except ValueError as exc:
                raise SettingsError(
                    f"{type(self).__name__}.{sf.name} = {value!r}: {exc}",
                    key=sf.name,
                    value=value,
                    owner=type(self).__name__,
                ) from None
            normalized[sf.name] = tuple(checked) if isinstance(checked, list) else checked
        for name, value in normalized.items():
            object.__setattr__(self, name, value)
        self.validate()

    def validate(self) -> None:
        """Checks involving several settings (raise :class:`SettingsError` with the key at fault)."""

    @classmethod
    def from_params(cls, **params: Any) -> Settings:
        """Settings from keyword values; an unknown name raises :class:`SettingsError` (key = the name).

        Equal values give the one instance, validated once (:func:`built_once`).
        """
        return built_once(cls, params)


def exact_key(value: Any) -> bytes | None:
    """A memo key that is ``value`` exactly: its pickle (types, classes, order, every float's bits).

    Equality would mix up 1, 1.0 and True, or 0.0 and -0.0; the same pickle gives back the same
    value. None where ``value`` does not pickle (the caller then does without its memo).
    """
    try:
        return pickle.dumps(value, 5)
    except Exception:  # noqa: BLE001 (a value that does not pickle, whatever it raises)
        return None


#: the most settings :func:`built_once` keeps
BUILT_ONCE = 256
_BUILT: dict[tuple[type, bytes], Any] = {}


def built_once(cls: type, params: Mapping[str, Any]) -> Any:
    """``cls(**params)`` (an unknown name refused first), the frozen settings made once for the same values.

    A sweep builds the same settings (a controller's gains, a disturbance's table) for every run,
    and validates them each time (every field's check, then the settings' own). The values are kept
    by their :func:`exact_key`, so the settings handed back are those ``cls(**params)`` gives for
    them; values that do not pickle are built each time, and so is anything that raises (the error
    each time).

    Raises:
        SettingsError: an unknown name (key = the name), or a value the settings refuse.
    """
    form = exact_key(params)
    made = _BUILT.get((cls, form)) if form is not None else None
    if made is None:
        refuse_unknown(cls, params)
        made = cls(**params)
        if form is not None:
            if len(_BUILT) >= BUILT_ONCE:
                _BUILT.clear()
            _BUILT[(cls, form)] = made
    return made
