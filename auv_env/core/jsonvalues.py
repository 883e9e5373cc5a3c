"""JSON values of numbers that JSON cannot hold: NaN as null, +-inf as "inf"/"-inf", numpy to Python."""

from __future__ import annotations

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
