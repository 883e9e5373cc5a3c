"""The JSON text of tables that change from one to the next only at a few fields, made in pieces.

A sweep's runs have the same settings but for their swept fields and their seed, and their
settings are encoded for each run (their hash, their ``summary.json``): most of that text is the
same every time. :class:`PiecedText` keeps the text of a first table in pieces around those fields;
the text of a later table is the pieces with its own fields' text between them, where the table
is the first one everywhere else. That is checked exactly, not assumed: the table with those
fields blanked must pickle to the first one's bytes (the same keys in the same order, the same
types and the same numbers to the bit). Any other table is encoded whole, and becomes the one the
pieces come from; after :data:`MISSES` such tables in a row the pieces are given up (tables that
differ elsewhere each time, e.g. a value derived from a field) and every table is encoded whole.
"""

from __future__ import annotations

import pickle
from collections.abc import Callable, Sequence
from typing import Any

from auv_env.core.tables import copied_on

__all__ = ["MISSES", "PiecedText"]

#: tables in a row that are not the pieces' (but for their fields) before the pieces are given up
MISSES = 3
_MARK = "\x00field {}\x00"


class PiecedText:
    """The text ``encode(shape(table))`` of tables that differ from one another only at ``sites``.

    Args:
        sites: the keys of each field that changes, outermost first (the table's fields at those
            keys must exist in every table).
        encode: the JSON text of a value: of the shaped table, and of each field's value, whose
            text within the table's must be its own (as ``json`` writes a value wherever it is).
        shape: what of a table is encoded, where not the table itself; it must not look at the
            fields' values (a key of it that does is not a field to name in ``sites``).

    A table is only read. The pieces are replaced at once (one attribute), so threads may share one.
    """

    def __init__(
        self,
        sites: Sequence[tuple[str, ...]],
        encode: Callable[[Any], str],
        shape: Callable[[dict[str, Any]], Any] | None = None,
    ):
        self.sites = [tuple(keys) for keys in sites]
        self._encode = encode
        self._shape = shape if shape is not None else (lambda table: table)
        # (the pieces' table with its fields blanked, pickled; the text between the fields' values,
        # in the text's order; the field whose value follows each piece but the last), set at once
        self._state: tuple[bytes, list[str], list[int]] | None = None
        self._misses = 0  # tables in a row encoded whole; at MISSES, no more pieces
        #: the tables whose text came from the pieces
        self.pieced = 0

    def text(self, table: dict[str, Any]) -> str:
        """``encode(shape(table))``: from the pieces where ``table`` is theirs but for the fields.

        ``table`` is read, never changed (its fields are blanked in a copy of the tables that hold
        them). Raises what ``encode`` raises for the table.
        """
        if self._misses >= MISSES:
            return self._encode(self._shape(table))
        nodes = self._nodes(table)
        blank = self._blanked(table) if nodes is not None else None
        state = self._state
        if blank is not None and state is not None and blank == state[0]:
            text = self._joined(state, nodes)
            if text is not None:
                self.pieced += 1
                self._misses = 0
                return text
        whole = self._encode(self._shape(table))
        self._misses += state is not None
        if blank is not None and self._misses < MISSES:  # this table's pieces, for those that follow
            self._learn(table, blank, whole)
        return whole

    def _nodes(self, table: dict[str, Any]) -> list[tuple[dict[str, Any], str]] | None:
        """(the table holding each field, its key), or None where ``table`` lacks one."""
        out = []
        for keys in self.sites:
            node: Any = table
            for k in keys[:-1]:
                node = node.get(k) if type(node) is dict else None
            if type(node) is not dict or keys[-1] not in node:
                return None
            out.append((node, keys[-1]))
        return out

    def _blanked(self, table: dict[str, Any]) -> bytes | None:
        """The pickle of ``table`` with every field None (None: it does not pickle).

        The tables on the fields' paths are copied (the others shared), so ``table`` is not changed.
        """
        out = copied_on(table, (keys[:-1] for keys in self.sites))
        for keys in self.sites:
            node = out
            for k in keys[:-1]:
                node = node[k]
            node[keys[-1]] = None
        try:
            return pickle.dumps(out, 5)
        except Exception:  # noqa: BLE001 (a value that does not pickle, whatever it raises)
            return None

    def _learn(self, table: dict[str, Any], blank: bytes, whole: str) -> None:
        """The pieces of ``table`` (a copy with a mark in each field encoded), kept if they give ``whole``."""
        self._state = None
        marked = pickle.loads(blank)
        marks = [_MARK.format(i) for i in range(len(self.sites))]
        for (node, k), mark in zip(self._nodes(marked) or [], marks):
            node[k] = mark
        try:
            text = self._encode(self._shape(marked))
        except (TypeError, ValueError):
            return
        quoted = [self._encode(m) for m in marks]
        if any(text.count(q) != 1 for q in quoted):  # a mark's text elsewhere too: no pieces
            return
        found = sorted((text.find(q), i) for i, q in enumerate(quoted))
        pieces, taken = [], 0
        for at, i in found:
            pieces.append(text[taken:at])
            taken = at + len(quoted[i])
        pieces.append(text[taken:])
        state = (blank, pieces, [i for _, i in found])
        nodes = self._nodes(table)
        if nodes is not None and self._joined(state, nodes) == whole:
            self._state = state

    def _joined(
        self, state: tuple[bytes, list[str], list[int]], nodes: list[tuple[dict[str, Any], str]]
    ) -> str | None:
        """The pieces with the fields' text between them (None: a field's value ``encode`` refuses)."""
        _, pieces, order = state
        parts = [pieces[0]]
        try:
            for i, piece in zip(order, pieces[1:]):
                node, k = nodes[i]
                parts += (self._encode(node[k]), piece)
        except (TypeError, ValueError):
            return None
        return "".join(parts)
