"""Python's ``math.atan2``, ``asin``, ``sin``, ``cos`` and ``tanh`` over arrays, bit for bit.

numpy's own ``arctan2``, ``sin``, ... may differ from the C library in the last bit (SIMD
implementations), and the one-run path computes with Python's ``math``, which calls the C
library. :func:`rows` gives the scalar functions' exact results for a whole array: the plugin
library's ``auv_libm_rows`` calls the same libm functions in a C loop for finite arguments, and any
element with a non-finite argument or a NaN result is recomputed by ``math`` itself (so it also
raises where ``math`` raises, e.g. ``math.asin(2.0)``). Where the loaded plugin library lacks the
function (an older build named by ``AUV_PLUGIN_LIBRARY``), every element goes through ``math``.
"""

from __future__ import annotations

import ctypes
import functools
import math
from collections.abc import Callable

import numpy as np

from auv_env.core import plugin as _plugin

#: the functions the C loop has, by the code ``auv_libm_rows`` takes
_CODES: dict[Callable[..., float], int] = {
    math.atan2: 0, math.asin: 1, math.sin: 2, math.cos: 3, math.tanh: 4,
}  # fmt: skip


@functools.cache
def _c_rows() -> Callable[..., int] | None:

    try:
        fn = ctypes.CDLL(str(_plugin.load_plugin())).auv_libm_rows
    except (AttributeError, OSError):
        return None
    fn.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    fn.restype = ctypes.c_int
    return fn


def by_map(fn: Callable[..., float], *xs: np.ndarray) -> np.ndarray:
    """``fn`` over the arrays element by element in Python (any scalar function; 1-D results)."""
    return np.array(list(map(fn, *(np.asarray(x, dtype=float).ravel().tolist() for x in xs))), dtype=float)


def rows(fn: Callable[..., float], *xs: np.ndarray) -> np.ndarray:
    """``fn`` over arrays of one shape, element by element, with the scalar function's bits.

    ``fn``: ``math.atan2`` (two arrays), ``math.asin``, ``sin``, ``cos`` or ``tanh`` (one) in C;
    any other function through :func:`by_map`. Returns a new 1-D float array (the arguments raveled).
    """
    code = _CODES.get(fn)
    c = _c_rows() if code is not None else None
    if c is None or len(xs) != (2 if code == 0 else 1):
        return by_map(fn, *xs)
    a = _flat(xs[0])
    b = _flat(xs[1]) if code == 0 else a
    if b.shape != a.shape:
        raise ValueError(f"{fn.__name__}: arrays of {a.shape} and {b.shape} elements")
    out = np.empty(a.shape)
    if c(code, len(a), a.ctypes.data, b.ctypes.data, out.ctypes.data) != len(a):
        return by_map(fn, *xs)
    nan = np.isnan(out)
    if nan.any():  # a non-finite argument, or a NaN result: math decides
        redo = np.flatnonzero(nan)
        out[redo] = by_map(fn, *(x[redo] for x in ((a, b) if code == 0 else (a,))))
    return out


def _flat(x: np.ndarray) -> np.ndarray:
    """``x`` as a contiguous 1-D float64 array (itself where it is one already)."""
    if type(x) is np.ndarray and x.dtype == np.float64 and x.ndim == 1 and x.flags.c_contiguous:
        return x
    return np.ascontiguousarray(x, dtype=float).ravel()


__all__ = ["by_map", "rows"]
