"""A sweep's runs' raw settings: the scenario's, with each run's swept values set on their paths.

:func:`path_copy` copies the tables and lists on the paths (the rest shared with the scenario) and
:func:`~auv_env.scenario.resolve.set_path` sets each value; :class:`RunRaw` makes the same raw
settings with what those two look up found once for the sweep.
"""

from __future__ import annotations

import copy
from typing import Any

from auv_env.scenario import schema
from auv_env.scenario.resolve import KeyPath, set_path

__all__ = ["RunRaw", "path_copy"]


def path_copy(raw: dict[str, Any], paths: list[KeyPath]) -> dict[str, Any]:
    """``raw`` with the tables and lists on ``paths`` copied, the rest shared with ``raw``.

    :func:`~auv_env.scenario.resolve.set_path` changes only those (the tables down to a key, the
    list of an element), so the sweep's runs share the tables they do not set: a copy of the whole
    scenario per run cost about 15 us, and the validation looks at a shared table once (its text,
    its memo entry).
    """
    out = dict(raw)
    fresh = {id(out)}  # the copies made here (alive in ``out``): copied once
    for path in paths:
        node = out
        for k in path.keys if path.index is not None else path.keys[:-1]:
            nxt = node.get(k)
            if id(nxt) not in fresh:
                if isinstance(nxt, dict):
                    nxt = dict(nxt)
                elif isinstance(nxt, list):
                    nxt = list(nxt)
                else:
                    break  # absent, or not a table: set_path makes it
                node[k] = nxt
                fresh.add(id(nxt))
            node = nxt
    return out


class RunRaw:
    """A sweep's runs' raw settings, as :func:`path_copy` and then ``set_path`` make them.

    What those look up is found once for the sweep: the tables and lists to copy (in order, each
    once), and which paths set a plain field or a list element (not a variant key, whose new value
    drops the old variant's keys), whose value is then put in its place directly. A run whose raw
    settings lack a table or list on a path, or hold something else there, takes the general way
    (set_path makes or refuses it).
    """

    def __init__(self, paths: list[KeyPath]):
        self.paths = paths
        plan: dict[tuple[str, ...], None] = {}
        for path in paths:
            keys = path.keys if path.index is not None else path.keys[:-1]
            plan.update((keys[: i + 1], None) for i in range(len(keys)))
        self._plan = list(plan)
        self._plain = [path.index is not None or not _picks_variant(path) for path in paths]

    def copy(self, raw: dict[str, Any]) -> dict[str, Any]:
        """``raw`` with the tables and lists on the paths copied (:func:`path_copy`)."""
        out = dict(raw)
        try:
            for keys in self._plan:
                node: Any = out
                for k in keys[:-1]:
                    node = node[k]
                nxt = node.get(keys[-1])
                if type(nxt) is dict:
                    node[keys[-1]] = dict(nxt)
                elif type(nxt) is list:
                    node[keys[-1]] = list(nxt)
                else:
                    raise KeyError(keys[-1])
        except (KeyError, TypeError, AttributeError):  # absent, or not a table or list: the general way
            return path_copy(raw, self.paths)
        return out

    def set(self, raw: dict[str, Any], i: int, value: Any) -> None:
        """Sets path ``i`` in a copy :meth:`copy` made, as :func:`set_path` does (and its errors).

        In place where the tables down to the field (and an element's list) are there, which a copy
        holds as its own; else by :func:`set_path`.
        """
        path = self.paths[i]
        node: Any = raw
        for k in path.keys[:-1]:
            node = node.get(k) if type(node) is dict else None
        last = path.keys[-1]
        if not self._plain[i] or type(node) is not dict:
            set_path(raw, path, value)
        elif path.index is None:
            node[last] = value if type(value) in _ATOMS else copy.deepcopy(value)
        elif type(node.get(last)) is list and path.index < len(node[last]):
            node[last][path.index] = value
        else:
            set_path(raw, path, value)  # made from the default, or its message


#: values set_path puts in place as they are (a deep copy of one is itself)
_ATOMS = frozenset((str, int, float, bool, type(None)))


def _picks_variant(path: KeyPath) -> bool:
    """Whether ``path`` sets its table's variant key (set_path then drops the old variant's keys)."""
    table: Any = schema.ROOT
    for k in path.keys[:-1]:
        table = table.child(k) if table is not None else None
    return table is not None and table.discriminator == path.keys[-1]
