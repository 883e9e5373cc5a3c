"""core.jsonvalues: the non-finite tokens replaced in JSON text, as a converted copy would encode them."""

import json
import math
import random

from auv_env.core.jsonvalues import TO_JSON_TOKENS, replace_nonfinite, to_json

#: strings that hold the tokens, quotes and minus signs (kept as they are: inside strings)
_TRICKY = ["NaN", "-Infinity", "a Infinity b", 'q"x', "NaNInfinity-Infinity", "x-NaN", "", "\u00e9", '"']


def _value(rng: random.Random, depth: int = 0):
    r = rng.random()
    if depth < 3 and r < 0.3:
        return {rng.choice(_TRICKY) + str(i): _value(rng, depth + 1) for i in range(rng.randint(0, 4))}
    if depth < 3 and r < 0.5:
        return [_value(rng, depth + 1) for _ in range(rng.randint(0, 4))]
    return rng.choice([math.inf, -math.inf, math.nan, 1.5, -2.0, 0, None, True, *_TRICKY])


def test_replace_nonfinite_gives_the_text_of_the_converted_copy():
    """20,000 random values: the C encoder's text with its tokens replaced is to_json's text."""
    rng = random.Random(26)
    replaced = kept = 0
    for _ in range(20_000):
        value = _value(rng)
        text = json.dumps(value)
        fixed = replace_nonfinite(text, TO_JSON_TOKENS)
        assert fixed == json.dumps(to_json(value), allow_nan=False)
        if "\\" not in text:  # without escapes: the text itself back when nothing outside strings changed
            assert (fixed is text) == (fixed == text)
        replaced += fixed != text
        kept += fixed == text and ("NaN" in text or "Infinity" in text)
    assert replaced > 1000 and kept > 100  # both kinds of text were met


def test_replace_nonfinite_replaces_each_token_where_it_stands():
    tokens = {"NaN": "N", "Infinity": "I", "-Infinity": "M"}
    assert replace_nonfinite('[NaN, -Infinity, "NaN", Infinity]', tokens) == '[N, M, "NaN", I]'
    assert replace_nonfinite('{"a-Infinity": -Infinity}', tokens) == '{"a-Infinity": M}'
    text = '{"x": "NaN and Infinity"}'
    assert replace_nonfinite(text, tokens) is text


def test_dumps_gives_json_dumps_text_and_errors_for_every_option():
    """The kept encoder: json.dumps's text (20,000 random values x 3 option sets) and its errors."""
    import numpy as np
    import pytest

    from auv_env.core.jsonvalues import dumps

    rng = random.Random(27)
    for _ in range(20_000):
        value = _value(rng)
        assert dumps(value) == json.dumps(value)
        assert dumps(value, sort_keys=True, compact=True) == json.dumps(
            value, sort_keys=True, separators=(",", ":")
        )
        finite = to_json(value)
        assert dumps(finite, compact=True, allow_nan=False) == json.dumps(finite, separators=(",", ":"))
    for bad in (np.float32(1.0), {"a": np.int64(3)}, {"a": {1, 2}}):
        with pytest.raises(TypeError) as theirs:
            json.dumps(bad)
        with pytest.raises(TypeError, match=str(theirs.value)):
            dumps(bad)
    with pytest.raises(ValueError, match="Out of range float values"):
        dumps({"x": [math.inf]}, allow_nan=False)
    with pytest.raises(TypeError):  # keys of mixed types cannot be sorted
        dumps({"a": 1, 2: 3}, sort_keys=True)
    itself: list = []
    itself.append(itself)
    with pytest.raises(RecursionError):  # no cycle check: a value that holds itself
        dumps(itself)
