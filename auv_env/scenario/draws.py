"""A sweep's uniform draws for many draw indices at once, bit for bit what NumPy draws one at a time.

Draw ``i`` of a ``[sweep.random]`` key is the first value of its own generator:
``np.random.default_rng(np.random.SeedSequence([seed, i, key])).uniform(low, high)``. Building a
``SeedSequence`` and a ``PCG64`` costs about 35 us, and a 1 s run of ``monte_carlo_disturbance``
draws eight keys: a third of its expansion. :func:`uniform_draws` computes the same numbers for
all draw indices together: NumPy's ``SeedSequence`` entropy mixing (Melissa O'Neill's
``seed_seq`` alternative, 32-bit words) as array operations over the draws, then each draw's
``PCG64`` seeding, first output (XSL-RR 128/64) and ``uniform`` in Python integers.
``tests/test_scenario_draws.py`` checks it against NumPy itself.
"""

from __future__ import annotations

import numpy as np

__all__ = ["uniform_draws"]

# numpy.random.SeedSequence's constants (pool of four 32-bit words)
_POOL = 4
_INIT_A, _MULT_A = 0x43B0D7E5, 0x931E8875
_INIT_B, _MULT_B = 0x8B51F9DD, 0x58F38DED
_MIX_L, _MIX_R = 0xCA01F9DD, 0x4973F715
_M32 = 0xFFFFFFFF
# PCG64 (a 128-bit LCG, XSL-RR output)
_PCG_MULT = (2549297995355413924 << 64) + 4865540595714422341
_M64, _M128 = (1 << 64) - 1, (1 << 128) - 1


def _words(n: int) -> list[int]:
    """A non-negative integer as SeedSequence reads it: 32-bit words, lowest first ([0] for 0)."""
    if n == 0:
        return [0]
    out = []
    while n:
        out.append(n & _M32)
        n >>= 32
    return out


class _Hash:
    """SeedSequence's hash of a word, whose constant advances with every call (the same for all draws).

    ``hashmix`` (``_INIT_A``, ``_MULT_A``) while mixing the entropy, and the same hash with
    ``_INIT_B``, ``_MULT_B`` while generating the state.
    """

    def __init__(self, init: int, mult: int):
        self.const, self.mult = init, mult

    def __call__(self, value: np.ndarray) -> np.ndarray:
        value = value ^ np.uint32(self.const)
        self.const = (self.const * self.mult) & _M32
        value = value * np.uint32(self.const)
        return value ^ (value >> np.uint32(16))


def _mix(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    result = np.uint32(_MIX_L) * x - np.uint32(_MIX_R) * y
    return result ^ (result >> np.uint32(16))


def _pools(entropy: list[np.ndarray]) -> list[np.ndarray]:
    """SeedSequence's ``mix_entropy``: the four pool words of every draw, from its entropy words."""
    hashmix = _Hash(_INIT_A, _MULT_A)
    zero = np.zeros_like(entropy[0])
    pool = [hashmix(entropy[i] if i < len(entropy) else zero) for i in range(_POOL)]
    for src in range(_POOL):
        for dst in range(_POOL):
            if src != dst:
                pool[dst] = _mix(pool[dst], hashmix(pool[src]))
    for src in range(_POOL, len(entropy)):
        for dst in range(_POOL):
            pool[dst] = _mix(pool[dst], hashmix(entropy[src]))
    return pool


def _state_words(pool: list[np.ndarray], n: int) -> list[np.ndarray]:
    """SeedSequence's ``generate_state``: ``n`` 32-bit words of every draw, cycling through its pool."""
    hash_b = _Hash(_INIT_B, _MULT_B)
    return [hash_b(pool[i % _POOL]) for i in range(n)]


def uniform_draws(seed: int, draws: int, key: int, low: float, high: float) -> list[float]:
    """``[default_rng(SeedSequence([seed, i, key])).uniform(low, high) for i in range(draws)]``.

    Args:
        seed: the sweep's seed (a non-negative integer).
        draws: how many draw indices, from 0 (at most 2**32).
        key: the key's integer (a non-negative integer).
        low: the lower bound.
        high: the upper bound (``high - low`` finite and not negative, as NumPy asks).

    Raises:
        ValueError: a negative integer, more than 2**32 draws, or a range NumPy refuses (negative)
            or overflows (infinite): its own path takes those and says what it says.
    """
    span = high - low
    if seed < 0 or key < 0 or not 0 <= draws <= 1 << 32 or not (np.isfinite(span) and span >= 0):
        raise ValueError(f"uniform_draws({seed}, {draws}, {key}, {low}, {high}): outside its domain")
    if draws == 0:
        return []
    index = np.arange(draws, dtype=np.uint64).astype(np.uint32)  # each draw index is one word
    const = [np.full(draws, w, np.uint32) for w in _words(seed)]
    entropy = [*const, index, *(np.full(draws, w, np.uint32) for w in _words(key))]
    with np.errstate(over="ignore"):
        words = _state_words(_pools(entropy), 8)  # PCG64 asks for 4 uint64: 8 words, low word first
    high_low = [(words[2 * i + 1].astype(np.uint64), words[2 * i].astype(np.uint64)) for i in range(4)]
    v = [(hi << np.uint64(32)) | lo for hi, lo in high_low]
    out = []
    for s0, s1, i0, i1 in zip(*(a.tolist() for a in v), strict=True):
        inc = ((((i0 << 64) | i1) << 1) | 1) & _M128
        state = (inc + ((s0 << 64) | s1)) & _M128  # srandom: step from 0 (the increment), add the seed
        state = (state * _PCG_MULT + inc) & _M128  # and step
        state = (state * _PCG_MULT + inc) & _M128  # the first output's step
        word = ((state >> 64) ^ state) & _M64
        rot = state >> 122
        word = ((word >> rot) | (word << (64 - rot))) & _M64
        out.append(low + span * ((word >> 11) * (1.0 / 9007199254740992.0)))
    return out
