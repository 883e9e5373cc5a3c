"""The building blocks of the scenario schema: typed, documented keys and tables of them.

A :class:`Field` is one key with its type, unit, default, allowed range and documentation; a
:class:`Table` groups fields and sub-tables, and may be polymorphic (its ``kind`` or ``name`` key
selects a :class:`Variant` with further fields). The same objects drive validation
(:mod:`auv_env.scenario.load`) and the generated documentation (:mod:`auv_env.scenario.docs`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
from collections.abc import Callable, Mapping
from typing import Any


class _Required:
    """Sentinel default of a key that must be given."""

    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()

#: human wording of each field type, used in error messages and the docs
TYPE_TEXT = {
    "float": "a number",
    "int": "an integer",
    "bool": "true or false",
    "str": "a string",
    "float[]": "a list of numbers",
    "str[]": "a list of strings",
}


class FieldError(ValueError):
    """A value does not fit its field; the message says why (without the key path)."""


def describe_type(value: Any) -> str:
    """The TOML-ish name of a value's type ("a string", "a table", ...)."""
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list | tuple):
        return "a list"
    if isinstance(value, Mapping):
        return "a table"
    return type(value).__name__


def format_value(value: Any) -> str:
    """A value as it would be written in TOML (strings double-quoted, inf as ``inf``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {format_value(v)}" for k, v in value.items()) + "}"
    return repr(value)


def _fmt_bound(x: float) -> str:
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:g}"


@dataclasses.dataclass(frozen=True)
class Field:
    """One scenario key.

    Attributes:
        name: the key's name within its table.
        type: ``float``, ``int``, ``bool``, ``str``, ``float[N]`` (a list of N numbers) or
            ``float[]`` (a list of numbers of any length, at least ``min_len``) or ``str[]`` (a
            list of distinct strings, each among ``choices`` if given).
        default: the value when the key is absent; ``REQUIRED`` if it must be given.
        unit: SI unit of the value (``""`` for none); shown in docs and messages.
        doc: one-sentence description.
        low: smallest allowed value (elementwise for lists); None for no bound.
        high: largest allowed value; None for no bound. ``math.inf`` with ``high_open=False``
            allows inf itself (e.g. "unlimited").
        low_open: the bound ``low`` itself is excluded.
        high_open: the bound ``high`` itself is excluded.
        choices: allowed strings (``str`` fields; each element of a ``str[]`` field).
        choices_from: allowed strings from a registry: a function of the value (None: the names
            to document) returning the names it may be among (``str`` fields).
        pattern: a regular expression the whole string must match (``str`` fields).
        min_len: shortest allowed list (``float[]`` fields).
        finite: numbers must be finite, unless a bound admits inf (``high=math.inf``,
            ``high_open=False``); False admits +-inf anywhere (NaN is never admitted).
    """

    name: str
    type: str
    default: Any = REQUIRED
    unit: str = ""
    doc: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] | None = None
    pattern: str | None = None
    min_len: int = 0
    finite: bool = True
    choices_from: Callable[[str | None], tuple[str, ...]] | None = None

    @property
    def required(self) -> bool:
        """The key must be given (it has no default)."""
        return self.default is REQUIRED

    @property
    def length(self) -> int | None:
        """N of a ``float[N]`` field, else None."""
        return _list_length(self.type)

    @property
    def is_list(self) -> bool:
        """A list of numbers (``float[N]`` or ``float[]``)."""
        return self.type.startswith("float[")

    def type_text(self) -> str:
        """What the value must be, in words ("a number", "a list of 3 numbers")."""
        n = self.length
        if n is not None:
            return f"a list of {n} numbers"
        return TYPE_TEXT[self.type]

    def allowed(self, value: str | None = None) -> tuple[str, ...] | None:
        """The allowed strings (for ``value``: a registry's names may include its entry points)."""
        if self.choices:
            return self.choices
        if self.choices_from is not None:
            return self.choices_from(value)
        return None

    def range_text(self, value: str | None = None) -> str:
        """The allowed values in words ("> 0", "in [0, 10]", "one of ..."), or ``""``."""
        choices = self.allowed(value)
        if choices:
            each = "each " if self.type == "str[]" else ""
            return f"{each}one of " + ", ".join(f'"{c}"' for c in choices)
        lo, hi = self.low, self.high
        if lo is None and hi is None:
            return ""
        if hi is None:
            return f"{'>' if self.low_open else '>='} {_fmt_bound(lo)}"
        if lo is None:
            return f"{'<' if self.high_open else '<='} {_fmt_bound(hi)}"
        left, right = "(" if self.low_open else "[", ")" if self.high_open else "]"
        return f"in {left}{_fmt_bound(lo)}, {_fmt_bound(hi)}{right}"

    def _check_number(self, value: Any, integer: bool) -> float | int:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise FieldError(
                f"expected {'an integer' if integer else 'a number'}, got {describe_type(value)}"
            )
        if integer and not isinstance(value, int):
            raise FieldError(f"expected an integer, got {describe_type(value)}")
        v = value if integer else float(value)
        lo, hi = self.low, self.high
        if isinstance(v, float) and not math.isfinite(v):
            admitted = not math.isnan(v) and (
                not self.finite
                or (v > 0 and hi == math.inf and not self.high_open)
                or (v < 0 and lo == -math.inf and not self.low_open)
            )
            if not admitted:
                raise FieldError("expected a finite number")
        ok = True
        if lo is not None:
            ok = v > lo if self.low_open else v >= lo
        if ok and hi is not None:
            ok = v < hi if self.high_open else v <= hi
        if not ok:
            unit = f" {self.unit}" if self.unit else ""
            raise FieldError(f"out of range: must be {self.range_text()}{unit}")
        return v

    def check(self, value: Any) -> Any:
        """The value, normalized (ints to floats for ``float`` keys, lists as lists).

        Raises:
            FieldError: wrong type, out of range, not among the choices or not matching the pattern.
        """
        t = self.type
        if t == "float":
            return self._check_number(value, integer=False)
        if t == "int":
            return self._check_number(value, integer=True)
        if t == "bool":
            if not isinstance(value, bool):
                raise FieldError(f"expected true or false, got {describe_type(value)}")
            return value
        if t == "str":
            if not isinstance(value, str):
                raise FieldError(f"expected a string, got {describe_type(value)}")
            choices = self.allowed(value)
            if choices and value not in choices:
                raise FieldError(f"must be {self.range_text(value)}")
            if self.pattern and not re.fullmatch(self.pattern, value):
                raise FieldError(f"must match the pattern {self.pattern}")
            return value
        if t == "str[]":
            if not isinstance(value, list | tuple):
                raise FieldError(f"expected a list of strings, got {describe_type(value)}")
            for i, v in enumerate(value):
                if not isinstance(v, str):
                    raise FieldError(
                        f"element [{i}] = {format_value(v)}: expected a string, got {describe_type(v)}"
                    )
                if self.choices and v not in self.choices:
                    names = ", ".join(f'"{c}"' for c in self.choices)
                    raise FieldError(f"element [{i}] = {format_value(v)}: must be one of {names}")
                if v in value[:i]:
                    raise FieldError(f"element [{i}] = {format_value(v)}: given twice")
            return list(value)
        if self.is_list:
            if not isinstance(value, list | tuple):
                raise FieldError(f"expected {self.type_text()}, got {describe_type(value)}")
            n = self.length
            if n is not None and len(value) != n:
                raise FieldError(f"expected {self.type_text()}, got {len(value)}")
            if len(value) < self.min_len:
                raise FieldError(f"expected at least {self.min_len} numbers, got {len(value)}")
            out = []
            for i, v in enumerate(value):
                try:
                    out.append(self._check_number(v, integer=False))
                except FieldError as e:
                    raise FieldError(f"element [{i}] = {format_value(v)}: {e}") from None
            return out
        raise AssertionError(f"field {self.name}: unknown type {t!r}")

    def element(self) -> Field:
        """The field of one list element (for ``key[i]`` paths)."""
        return dataclasses.replace(self, type="float", default=REQUIRED)


@dataclasses.dataclass(frozen=True)
class Variant:
    """The extra keys of one kind of a polymorphic table.

    Attributes:
        name: the value of the table's discriminator that selects this variant.
        doc: what this kind is.
        fields: its keys.
    """

    name: str
    doc: str
    fields: tuple[Field, ...] = ()


@dataclasses.dataclass(frozen=True)
class Table:
    """A table of keys.

    Attributes:
        name: the table's key in its parent (``""`` for the root).
        doc: what the table configures.
        fields: keys present whatever the variant.
        children: sub-tables.
        discriminator: the key that selects a variant (``kind`` or ``name``), if polymorphic.
        variants: the variants by name, or a function returning them (computed on first use,
            for variants that come from a registry).
        mapping: a free-form table of key -> value (e.g. vehicle overrides), checked by
            ``mapping_check``, not by fields.
        mapping_check: for a mapping table, a function (key, value) -> normalized value that
            raises ``KeyError`` (unknown key; its message lists suggestions) or ``FieldError``.
        custom: a table with its own validation (the sweep table), skipped by the generic walk.
        children_variant: the children are allowed only when the discriminator has this value.
    """

    name: str
    doc: str
    fields: tuple[Field, ...] = ()
    children: tuple[Table, ...] = ()
    discriminator: str | None = None
    variants: Mapping[str, Variant] | Callable[[], Mapping[str, Variant]] | None = None
    mapping: bool = False
    mapping_check: Callable[[str, Any], Any] | None = None
    custom: bool = False
    children_variant: str | None = None

    def get_variants(
        self, memo: dict[Any, Mapping[str, Variant]] | None = None, value: Any = None
    ) -> Mapping[str, Variant]:
        """The variants by name.

        Args:
            memo: a cache for computed variants (registry-backed), shared by one validation pass.
            value: the discriminator's value, if known: registry-backed variants then read the
                installed entry points only when it is not a built-in kind.
        """
        v = self.variants
        if v is None:
            return {}
        if not callable(v):
            return v
        if getattr(v, "takes_memo", False):
            return v({} if memo is None else memo, value=value)
        if memo is None:
            return v()
        if v not in memo:
            memo[v] = v()
        return memo[v]

    def field(self, name: str) -> Field | None:
        """The field ``name`` of the table (not of a variant), or None."""
        for f in self.fields:
            if f.name == name:
                return f
        return None

    def child(self, name: str) -> Table | None:
        """The sub-table ``name``, or None."""
        for c in self.children:
            if c.name == name:
                return c
        return None

    def children_for(self, variant: str | None) -> tuple[Table, ...]:
        """The sub-tables allowed with ``variant``."""
        if self.children_variant is not None and variant != self.children_variant:
            return ()
        return self.children

    def fields_for(
        self, variant: str | None, memo: dict[Any, Mapping[str, Variant]] | None = None
    ) -> tuple[Field, ...]:
        """The table's fields plus those of ``variant`` (if it is one of its variants)."""
        if variant is None:
            return self.fields
        var = self.get_variants(memo, variant).get(variant)
        return self.fields + (var.fields if var else ())


@functools.lru_cache(maxsize=64)
def _list_length(type_name: str) -> int | None:
    """N of the type ``float[N]``, else None (read once per type: every check of a list asks)."""
    m = re.fullmatch(r"float\[(\d+)\]", type_name)
    return int(m.group(1)) if m else None
