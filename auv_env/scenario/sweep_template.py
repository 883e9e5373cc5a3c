"""A sweep's runs resolved from its first run's walk: only their swept fields are checked anew.

The runs of a sweep differ only in the values of its swept keys. Where each swept key is a plain
field of a table (not a table's ``kind`` or a controller's ``name``, which choose its variant, and
not inside a free-form table such as ``[plant.overrides]``), the schema walk of a run
(:func:`~auv_env.scenario.resolve.walk_settings`) is the first run's with those fields' checked
values in their places: the variants, the defaults and the other fields' checks do not look at
them. :class:`SweepTemplate` makes a run's walk that way, a copy and a check per swept field in
place of the walk of every table, and :func:`~auv_env.scenario.resolve.resolve` then makes the checks
of the whole settings (vehicle, timestep default, consistency, plant, controllers) on each run as
it does for any scenario. The settings are the same as resolving the run from scratch
(``tests/test_sweep_template.py`` checks every shipped sweep run by run); a run whose swept value
fails its check is resolved from scratch, for the full messages.

The runs share the tables they have alike: a run's own tables are its top level, those on the way
to a swept field, and those the first run's resolve changed (a default it filled in); every other
table of its settings is the template's, one object for the whole sweep (the settings of a 2,000-run
Monte Carlo take 2.3 kB a run, against 14.5 kB as whole copies). Nothing may change
a run's settings in place: the expansion checks that the shared tables are still the first run's
walk when it ends (their pickle), and expands the sweep again with nothing shared if one changed.
"""

from __future__ import annotations

import pickle
from collections.abc import Collection, Mapping, Sequence
from typing import Any

from auv_env.core.fields import Field, FieldError
from auv_env.core.tables import copied_on
from auv_env.scenario import schema
from auv_env.scenario.errors import ScenarioError
from auv_env.scenario.resolve import KeyPath, resolve, tree_copy, variant_of, walk_settings

__all__ = ["SweepTemplate"]


def field_site(
    path: KeyPath, raw: Mapping[str, Any], memo: dict[Any, Any]
) -> tuple[tuple[str, ...], Field] | None:
    """(the keys of the field a swept key sets, the field), or None where the key is not a plain field.

    The field is the whole list for a ``key[i]`` path. None: a table's variant key, a key inside a
    free-form or custom table, or a key the run's variants lack.
    """
    table = schema.ROOT
    node: Any = raw
    for depth, key in enumerate(path.keys):
        if table.mapping or table.custom:
            return None
        variant = variant_of(table, node)
        if depth == len(path.keys) - 1:
            if key == table.discriminator:
                return None
            field = next((f for f in table.fields_for(variant, memo) if f.name == key), None)
            return (path.keys, field) if field is not None else None
        child = next((c for c in table.children_for(variant) if c.name == key), None)
        if child is None:
            return None
        table = child
        node = node.get(key) if isinstance(node, Mapping) else None
    return None


def _changed_tables(before: Mapping[str, Any], after: Mapping[str, Any]) -> set[tuple[str, ...]]:
    """The keys of the tables of ``after`` whose own values differ from ``before``'s.

    A table differs where a key was added or removed, or a value that is not a table is not equal
    (or not of the same type); the tables below it are compared in turn.
    """
    out: set[tuple[str, ...]] = set()

    def walk(b: Mapping[str, Any], a: Mapping[str, Any], keys: tuple[str, ...]) -> None:
        if b.keys() != a.keys():
            out.add(keys)
        for k, v in a.items():
            if k not in b:
                continue
            w = b[k]
            if type(v) is dict and type(w) is dict:
                walk(w, v, (*keys, k))
            elif type(v) is not type(w) or v != w:
                out.add(keys)

    walk(before, after, ())
    return out


class SweepTemplate:
    """The walked settings of a sweep's first run, from which its other runs are resolved.

    Args:
        walked: the first run's :func:`~auv_env.scenario.resolve.walk_settings` (not changed).
        sites: the swept fields, each (its keys, its field).
        changed: the keys of the tables the first run's resolve changed; None: the runs share no
            table (each run's walk is a whole copy).
    """

    def __init__(
        self,
        walked: dict[str, Any],
        sites: Sequence[tuple[tuple[str, ...], Field]],
        changed: Collection[tuple[str, ...]] | None = None,
    ):
        self._walked = tree_copy(walked)
        self._sites = list(sites)
        # the walk's pickle: what the shared tables must still be when the sweep is expanded; a
        # walk that does not come back equal (a value that does not pickle as itself) is copied
        # whole for each run
        self._pickle: bytes | None = None
        try:
            kept = pickle.dumps(self._walked, 5)
            if pickle.loads(kept) == self._walked:
                self._pickle = kept
        except Exception:  # noqa: BLE001 (a value that does not pickle, whatever it raises: copied)
            pass
        # the tables a run has of its own (copied): those on the way to a swept field, and those
        # the first run's resolve changed; the others are the walk's own, shared by every run
        own = {keys[:-1] for keys, _ in self._sites}
        self._own: list[tuple[str, ...]] | None = None
        if changed is not None and self._pickle is not None:
            self._own = sorted(own | set(changed))

    @property
    def sites(self) -> list[tuple[tuple[str, ...], Field]]:
        """The swept fields, each (its keys, its field), as the template was made with them."""
        return list(self._sites)

    @classmethod
    def of(
        cls,
        raw: Mapping[str, Any],
        paths: Sequence[KeyPath],
        source: str,
        origins: Mapping[str, str],
        memo: dict[Any, Any],
        share: bool = True,
    ) -> SweepTemplate | None:
        """The template of a sweep whose first run's raw settings are ``raw`` (its swept keys set).

        None where a swept key is not a plain field, or the first run's walk finds a problem.
        ``share``: the runs share the tables they do not change (else each run's walk is a whole copy).
        """
        sites: dict[tuple[str, ...], Field] = {}
        for path in paths:
            site = field_site(path, raw, memo)
            if site is None:
                return None
            sites[site[0]] = site[1]
        try:
            walked = walk_settings(raw, source, origins, memo)
        except ScenarioError:  # the run's own resolve reports it
            return None
        if not share:
            return cls(walked, list(sites.items()))
        try:  # the tables resolve changes, which each run then has its own copies of
            resolved = resolve(raw, source, origins, "", memo, walked=tree_copy(walked))
            changed: set[tuple[str, ...]] | None = _changed_tables(walked, resolved)
        except ScenarioError:  # the run's own resolve reports it; the runs share nothing
            changed = None
        return cls(walked, list(sites.items()), changed)

    def walked(self, raw: Mapping[str, Any]) -> dict[str, Any] | None:
        """The walk of a run whose raw settings are ``raw`` (None: a swept value fails its check).

        The run's own tables are copies (see the class docstring); the others are the template's.
        """
        if self._own is None:
            settings = tree_copy(self._walked) if self._pickle is None else pickle.loads(self._pickle)
        else:  # the run's own tables copied, the others the template's
            settings = copied_on(self._walked, self._own)
        for keys, field in self._sites:
            value: Any = raw
            node = settings
            try:
                for k in keys:
                    value = value[k]
                for k in keys[:-1]:
                    node = node[k]
                node[keys[-1]] = field.check(value)
            except (KeyError, TypeError, FieldError):
                return None
        return settings

    def intact(self) -> bool:
        """Whether the tables the runs share are still the first run's walk (nothing changed them)."""
        if self._own is None:
            return True
        try:
            return pickle.dumps(self._walked, 5) == self._pickle
        except Exception:  # noqa: BLE001 (a value that no longer pickles: changed)
            return False

    def resolve(
        self,
        raw: Mapping[str, Any],
        source: str,
        origins: Mapping[str, str],
        default_name: str,
        memo: dict[Any, Any],
    ) -> dict[str, Any]:
        """A run's settings, as :func:`~auv_env.scenario.resolve.resolve` gives them for ``raw``.

        Raises:
            ScenarioError: as :func:`~auv_env.scenario.resolve.resolve` does.
        """
        walked = self.walked(raw)
        return resolve(raw, source, origins, default_name, memo, walked=walked)
