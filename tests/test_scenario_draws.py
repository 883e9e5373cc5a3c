"""The sweep's uniform draws computed together are NumPy's, one generator per draw, bit for bit."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from auv_env.scenario import expand, load_scenario
from auv_env.scenario.draws import uniform_draws
from auv_env.scenario.sweep import _key_int


def _numpy(seed: int, draws: int, key: int, low: float, high: float) -> list[float]:
    return [
        float(np.random.default_rng(np.random.SeedSequence([seed, i, key])).uniform(low, high))
        for i in range(draws)
    ]


KEY = int.from_bytes(hashlib.sha256(b"disturbance.d_out.amplitudes[0]").digest()[:8], "little")


@pytest.mark.parametrize(
    ("seed", "key", "low", "high"),
    [
        (2024, KEY, 0.0, 20.0),
        (0, 0, -0.3, 0.3),  # zero words: SeedSequence reads 0 as one word
        (1, 1 << 32, 0.0, 6.283185307179586),  # a two-word key
        (2**40 + 5, KEY, -1e3, 1e-3),  # a two-word seed
        (123456789012345678901234567890, 3, -5.0, 5.0),  # a four-word seed: entropy beyond the pool
        (7, KEY, 1.0, 1.0),  # an empty range
    ],
)
def test_uniform_draws_are_numpys_one_generator_per_draw(seed, key, low, high):
    assert uniform_draws(seed, 257, key, low, high) == _numpy(seed, 257, key, low, high)


def test_every_key_of_every_uniform_sweep_draws_numpys_values():
    rng = np.random.default_rng(5)
    for _ in range(40):
        seed, key = int(rng.integers(0, 2**63)), int(rng.integers(0, 2**63))
        low, high = sorted(rng.normal(0, 10, 2))
        assert uniform_draws(seed, 16, key, low, high) == _numpy(seed, 16, key, low, high)


def test_a_shipped_sweep_expands_to_the_values_numpy_draws():
    scenario = load_scenario("scenarios/monte_carlo_disturbance.toml")
    specs = expand(scenario)
    seed = scenario.sweep["seed"]
    for key, spec in scenario.sweep["random"].items():
        want = _numpy(seed, len(specs), _key_int(key), spec["low"], spec["high"])
        assert [s.swept[key] for s in specs] == want


def test_uniform_draws_refuse_what_numpys_path_takes():
    assert uniform_draws(1, 0, 2, 0.0, 1.0) == []
    with pytest.raises(ValueError, match=r"uniform_draws\(-1, 3, 2, 0.0, 1.0\): outside its domain"):
        uniform_draws(-1, 3, 2, 0.0, 1.0)
    with pytest.raises(ValueError, match="outside its domain"):
        uniform_draws(1, 3, 2, -1e308, 1e308)  # an infinite range: NumPy raises OverflowError
    with pytest.raises(ValueError, match="outside its domain"):
        uniform_draws(1, 3, 2, 2.0, -3.0)  # low above high: NumPy raises "high - low < 0"
    with pytest.raises(ValueError, match="high - low < 0"):
        _numpy(1, 3, 2, 2.0, -3.0)
