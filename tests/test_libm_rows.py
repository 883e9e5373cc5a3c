"""auv_env.core.libm.rows: Python's math functions over arrays, the same bits element by element.

The batch engine's Euler angles and the vectorized controllers take their atan2, asin, sin, cos and
tanh from it; the one-run path takes them from ``math``. Checked on random arguments over wide
ranges, the special values (signed zeros, infinities, NaN, the ends of asin's domain) and on
``math``'s own errors, which it raises as ``math`` does.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_env.core import libm

SPECIAL = [0.0, -0.0, 1.0, -1.0, math.inf, -math.inf, math.nan, 1e-310, -1e-310, 5e-324, 1e300, -1e300]


def _bits(a) -> np.ndarray:  # noqa: ANN001
    return np.asarray(a, dtype=float).view(np.int64)


def _math(fn, *xs):  # noqa: ANN001, ANN202
    out = []
    for args in zip(*(np.asarray(x, dtype=float).tolist() for x in xs)):
        try:
            out.append(fn(*args))
        except ValueError:
            out.append(None)
    return out


def test_the_c_loop_is_the_one_taken():
    assert libm._c_rows() is not None  # the installed plugin library exports auv_libm_rows


@pytest.mark.parametrize("fn", [math.sin, math.cos, math.tanh])
def test_one_argument_functions_have_maths_bits(fn):
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.uniform(-10, 10, 40000), rng.standard_normal(20000) * 1e-3,
                        rng.uniform(-1e6, 1e6, 2000), [v for v in SPECIAL if not math.isinf(v)]])  # fmt: skip
    expected = _math(fn, x)
    assert None not in expected
    assert np.array_equal(_bits(libm.rows(fn, x)), _bits(expected))


def test_asin_has_maths_bits_in_its_domain_and_nan_outside_is_maths_error():
    rng = np.random.default_rng(2)
    x = np.concatenate([rng.uniform(-1, 1, 50000), [0.0, -0.0, 1.0, -1.0, math.nan, 1e-310, -5e-324]])
    assert np.array_equal(_bits(libm.rows(math.asin, x)), _bits(_math(math.asin, x)))
    with pytest.raises(ValueError, match="math domain error"):
        libm.rows(math.asin, np.array([0.5, 1.0 + 2e-16]))
    with pytest.raises(ValueError, match="math domain error"):
        libm.rows(math.sin, np.array([0.5, math.inf]))


def test_atan2_has_maths_bits_every_quadrant_zero_and_infinity_included():
    rng = np.random.default_rng(3)

    def wide(n: int) -> np.ndarray:
        return rng.standard_normal(n) * 10.0 ** rng.integers(-5, 5, n)

    y = np.concatenate([wide(50000), np.repeat(SPECIAL, 12)])  # every pair of special values
    x = np.concatenate([wide(50000), np.tile(SPECIAL, 12)])
    assert np.array_equal(_bits(libm.rows(math.atan2, y, x)), _bits(_math(math.atan2, y, x)))


def test_any_other_function_and_empty_arrays_go_through_math():
    x = np.array([0.25, 4.0])
    assert np.array_equal(libm.rows(math.sqrt, x), [0.5, 2.0])
    assert libm.rows(math.sin, np.empty(0)).shape == (0,)
    with pytest.raises(ValueError, match="arrays of"):
        libm.rows(math.atan2, np.zeros(3), np.zeros(2))
