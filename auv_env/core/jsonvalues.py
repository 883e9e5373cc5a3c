"""JSON values of numbers that JSON cannot hold: NaN as null, +-inf as "inf"/"-inf", numpy to Python."""

from __future__ import annotations

import math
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


def from_json_float(value: Any) -> float:
    """Inverse of :func:`to_json` for a number (None -> NaN, "inf" -> inf)."""
    if value is None:
        return math.nan
    if isinstance(value, str):
        return float(value)
    return float(value)
