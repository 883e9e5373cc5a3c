"""Tables encoded in pieces around their changing fields give the text of encoding them whole."""

from __future__ import annotations

import copy
import json
import pathlib

import pytest

from auv_env.core import jsonvalues, pieced_text
from auv_env.core.pieced_text import PiecedText
from auv_env.scenario import expand, loads_scenario
from auv_env.scenario import sweep as sweep_mod

ROOT = pathlib.Path(__file__).resolve().parents[1]
MC = (ROOT / "scenarios" / "monte_carlo_disturbance.toml").read_text().replace("runs = 16", "runs = 8")
SITES = [
    ("disturbance", "d_out", "amplitudes"),
    ("disturbance", "d_out", "phases"),
    ("disturbance", "current", "ned"),
    ("seed",),
]


def _sorted(value):
    return sweep_mod.canonical_json(value)


def _plain(value):
    return jsonvalues.replace_nonfinite(jsonvalues.dumps(value), jsonvalues.TO_JSON_TOKENS)


@pytest.fixture(scope="module")
def runs():
    return [s.settings for s in expand(loads_scenario(MC, "mc.toml"))]


@pytest.mark.parametrize("encode", [_sorted, _plain, json.dumps], ids=["sorted", "plain", "json"])
def test_a_sweeps_runs_get_the_text_of_encoding_them_whole(runs, encode):
    text = PiecedText(SITES, encode)
    assert [text.text(s) for s in runs] == [encode(s) for s in runs]
    assert text.pieced == len(runs) - 1  # all but the first from the pieces


def test_a_shape_that_leaves_keys_out_is_encoded_in_pieces(runs):
    shape = sweep_mod._hashed_material
    text = PiecedText(SITES, _sorted, shape)
    assert [text.text(s) for s in runs] == [_sorted(shape(s)) for s in runs]
    assert text.pieced == len(runs) - 1


CHANGES = {
    "an int for a float": lambda s: s["plant"].__setitem__("timestep", 1),
    "another number": lambda s: s["initial"]["position"].__setitem__(2, 4.5),
    "-0.0 for 0.0": lambda s: s["initial"]["euler"].__setitem__(0, -0.0),
    "a key more": lambda s: s["reference"].__setitem__("extra", None),
    "the keys in another order": lambda s: s.__setitem__("plant", dict(reversed(list(s["plant"].items())))),
    "a field missing": lambda s: s["disturbance"]["current"].pop("ned"),
    "a field of another type": lambda s: s["disturbance"]["current"].__setitem__("ned", {"x": float("inf")}),
}


@pytest.mark.parametrize("change", list(CHANGES))
def test_a_table_that_differs_beyond_its_fields_is_encoded_whole(runs, change):
    """Its text is encode's, not the pieces', and the table is left as it was."""
    text = PiecedText(SITES, _sorted)
    text.text(runs[0])
    other = copy.deepcopy(runs[1])
    CHANGES[change](other)
    before = copy.deepcopy(other)
    assert text.text(other) == _sorted(other)
    assert other == before and list(other) == list(before)
    assert text.pieced == (
        1 if change == "a field of another type" else 0
    )  # a field's value is the run's own
    assert text.text(runs[2]) == _sorted(runs[2])


def test_tables_that_differ_elsewhere_each_time_stop_the_pieces_after_misses(runs):
    text = PiecedText(SITES, _sorted)
    calls = []
    real = text._learn
    text._learn = lambda *a: calls.append(1) or real(*a)
    tables = []
    for i, s in enumerate(runs):
        s = copy.deepcopy(s)
        s["verdict"]["t_start"] = float(i)  # a value that differs outside the fields
        tables.append(s)
        assert text.text(s) == _sorted(s)
    assert text.pieced == 0
    assert len(calls) == pieced_text.MISSES  # the first table, then a learn per miss until given up


def test_a_value_that_does_not_pickle_is_encoded_whole(runs):
    text = PiecedText(SITES, lambda v: json.dumps(v, default=str))
    text.text(runs[0])
    other = copy.deepcopy(runs[1])
    other["description"] = lambda: None  # noqa: E731 (a value pickle refuses)
    assert text.text(other) == json.dumps(other, default=str)
    assert text.text(runs[2]) == json.dumps(runs[2], default=str)


def test_a_table_is_read_not_changed_while_its_text_is_made(runs, monkeypatch):
    """A table is read, never changed, not even for a moment.

    Each time it is pickled or encoded, every table and list in it is as it was.
    """
    import pickle

    tables = []

    def walk(v):
        if isinstance(v, dict | list):
            tables.append((v, copy.copy(v)))
            for x in v.values() if isinstance(v, dict) else v:
                walk(x)

    def unchanged():
        for obj, was in tables:
            assert obj == was and type(obj) is type(was)

    real_dumps, checks = pickle.dumps, []

    def dumps(obj, *a, **k):
        unchanged()
        checks.append(1)
        return real_dumps(obj, *a, **k)

    monkeypatch.setattr(pickle, "dumps", dumps)
    text = PiecedText(SITES, lambda v: (unchanged(), _sorted(v))[1])
    for s in runs[:3]:
        tables.clear()
        walk(s)
        assert text.text(s) == _sorted(s)
        unchanged()
    assert text.pieced == 2 and len(checks) >= 3
