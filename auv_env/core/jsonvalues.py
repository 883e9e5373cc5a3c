"""JSON values of numbers that JSON cannot hold: NaN as null, +-inf as "inf"/"-inf", numpy to Python."""

from __future__ import annotations

import functools
import json
import math
import re
from collections.abc import Mapping
from typing import Any

import numpy as np


def to_json(value: Any) -> Any:
    """A JSON-safe copy: NaN -> None, +-inf -> "inf"/"-inf", numpy scalars and arrays to Python."""
    if isinstance(value, float | np.floating):
        v = float(value)
        if math.isnan(v):
            return None
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return v
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, Mapping):
        return {str(k): to_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [to_json(v) for v in value]
    return value


#: :func:`replace_nonfinite`'s tokens for :func:`to_json`'s values (NaN null, +-inf "inf"/"-inf")
TO_JSON_TOKENS = {"NaN": "null", "Infinity": '"inf"', "-Infinity": '"-inf"'}
_STRING_OR_TOKEN = re.compile(r'"(?:[^"\\]|\\.)*"|(-?Infinity|NaN)')


def replace_nonfinite(text: str, tokens: Mapping[str, str]) -> str:
    """JSON text with its non-finite number tokens outside strings replaced: ``tokens[token]``.

    ``text`` is what ``json.dumps`` writes with ``allow_nan`` (``NaN``, ``Infinity``, ``-Infinity``
    for the non-finite floats); ``tokens`` maps those three to their replacements. The C encoder and
    this replacement are several times faster than encoding a converted copy, and give the same text.
    In text without escapes, a token lies outside the strings where an even number of quotes
    precede it (counted from one token to the next); text with an escape is scanned string by
    string. Returns ``text`` itself when it has no such token outside its strings.
    """
    if "Infinity" not in text and "NaN" not in text:
        return text
    if "\\" in text:  # an escaped quote may hide in a string: the scanner tells strings from tokens
        return _STRING_OR_TOKEN.sub(lambda m: tokens[m[1]] if m[1] else m[0], text)
    pieces: list[str] = []
    taken = counted = quotes = 0  # text before ``taken`` is in pieces; ``quotes`` quotes before ``counted``
    inf, nan = text.find("Infinity"), text.find("NaN")
    while inf >= 0 or nan >= 0:
        if nan < 0 or 0 <= inf < nan:
            start, end, token = inf, inf + 8, "Infinity"
            if start and text[start - 1] == "-":
                start, token = start - 1, "-Infinity"
            inf = text.find("Infinity", end)
        else:
            start, end, token = nan, nan + 3, "NaN"
            nan = text.find("NaN", end)
        quotes += text.count('"', counted, start)
        counted = start
        if quotes % 2 == 0:  # outside a string: replaced (a token holds no quote)
            pieces += (text[taken:start], tokens[token])
            taken = end
    return "".join((*pieces, text[taken:])) if pieces else text


def from_json_float(value: Any) -> float:
    """Inverse of :func:`to_json` for a number (None -> NaN, "inf" -> inf)."""
    if value is None:
        return math.nan
    if isinstance(value, str):
        return float(value)
    return float(value)


def dumps(value: Any, *, sort_keys: bool = False, compact: bool = False, allow_nan: bool = True) -> str:
    """``json.dumps(value)`` with these options, through one kept encoder (the same text).

    ``compact``: the separators ``(",", ":")``. ``json.dumps`` makes a new C encoder at every call
    of a value that is not a string (about 2.4 us here, more than a number's or a small table's
    encoding); this one is made once per set of options. Where the C encoder is missing or does
    not give ``json.dumps``'s text (another Python), ``json.dumps`` itself.

    Raises:
        TypeError: a value JSON cannot hold (as ``json.dumps``).
        ValueError: a NaN or an inf with ``allow_nan`` false (as ``json.dumps``).
        RecursionError: a value that holds itself (``json.dumps``: ValueError; the kept encoder
            does not look for cycles, which settings and summaries do not have).
    """
    if type(value) is str:
        return json.encoder.encode_basestring_ascii(value)
    encode = _encoder(sort_keys, compact, allow_nan)
    if encode is None:
        separators = (",", ":") if compact else None
        return json.dumps(value, sort_keys=sort_keys, separators=separators, allow_nan=allow_nan)
    return "".join(encode(value, 0))


@functools.cache
def _encoder(sort_keys: bool, compact: bool, allow_nan: bool) -> Any:
    """The C encoder of these options (no circular-reference check: a summary has no cycle), or None."""
    make = getattr(json.encoder, "c_make_encoder", None)
    if make is None:
        return None
    key_sep, item_sep = (":", ",") if compact else (": ", ", ")
    try:
        encode = make(
            None, json.JSONEncoder().default, json.encoder.encode_basestring_ascii, None,
            key_sep, item_sep, sort_keys, False, allow_nan,
        )  # fmt: skip
        probe = {"b": [1.5, -0.0, 3, True, None, "\u00e9"], "a": {"x": 1e300}}
        separators = (item_sep, key_sep)
        if "".join(encode(probe, 0)) != json.dumps(probe, sort_keys=sort_keys, separators=separators):
            return None
    except Exception:  # noqa: BLE001 (another Python's encoder: json.dumps does the work)
        return None
    return encode
