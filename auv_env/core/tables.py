"""Copies of nested tables (dicts of dicts, as settings are) that share what they do not change."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

__all__ = ["copied_on"]


def copied_on(table: dict[str, Any], paths: Iterable[tuple[str, ...]]) -> dict[str, Any]:
    """A copy of ``table`` whose tables on ``paths`` are copies too; the others are ``table``'s own.

    Each path is the keys of a table below ``table``, outermost first (``()``: ``table`` itself);
    every table on the way to it and the table itself are copied, each once, so a value set in one
    of them changes the copy alone. The tables on the paths must be there (a ``KeyError`` otherwise).
    """
    out = dict(table)
    fresh = {id(out)}  # the copies made here (alive in ``out``): copied once
    for keys in paths:
        node = out
        for k in keys:
            child = node[k]
            if id(child) not in fresh:
                child = node[k] = dict(child)
                fresh.add(id(child))
            node = child
    return out
