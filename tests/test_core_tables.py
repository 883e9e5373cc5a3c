"""copied_on: a copy of nested tables with the tables on given paths its own, the others shared."""

from __future__ import annotations

import pytest

from auv_env.core.tables import copied_on


def test_the_tables_on_the_paths_are_copies_and_the_others_are_shared():
    table = {"a": {"b": {"c": 1}, "d": {"e": 2}}, "f": {"g": 3}, "h": [1, 2]}
    out = copied_on(table, [("a", "b"), ("a",), ("a", "b")])  # a prefix and a path twice: once each
    assert out == table and out is not table
    assert out["a"] is not table["a"] and out["a"]["b"] is not table["a"]["b"]
    assert out["a"]["d"] is table["a"]["d"] and out["f"] is table["f"] and out["h"] is table["h"]
    out["a"]["b"]["c"] = 9
    out["a"]["x"] = 0
    out["y"] = 0
    assert table == {"a": {"b": {"c": 1}, "d": {"e": 2}}, "f": {"g": 3}, "h": [1, 2]}


def test_no_path_copies_the_top_level_alone_and_a_missing_table_is_refused():
    table = {"a": {"b": 1}}
    out = copied_on(table, [()])
    assert out == table and out is not table and out["a"] is table["a"]
    with pytest.raises(KeyError, match="z"):
        copied_on(table, [("a",), ("z", "b")])
