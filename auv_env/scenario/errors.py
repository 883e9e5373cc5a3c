"""The error raised for anything wrong in a scenario, before a run starts."""

from __future__ import annotations

from typing import Any


class Problem(str):
    """One problem of a scenario: its one-line message, with where it is as data.

    A :class:`str` (the message, e.g. ``scenarios/x.toml: controller.depth.k1 = -1.0: out of range:
    must be > 0``), so lists of problems compare equal to lists of messages.

    Attributes:
        source: where the value came from (the file, ``--set KEY=VALUE``, a sweep label).
        key: the key path (``controller.depth.k1``), or ``""`` for the whole file.
        value: the offending value, or :attr:`NO_VALUE` when there is none (a missing key).
    """

    #: the ``value`` of a problem that has none (a missing key, an unreadable file)
    NO_VALUE: Any = type("_NoValue", (), {"__repr__": lambda self: "NO_VALUE"})()

    source: str
    key: str
    value: Any

    def __new__(cls, message: str, source: str = "", key: str = "", value: Any = NO_VALUE) -> Problem:
        """A problem of ``message`` at ``key`` of ``source`` with ``value``."""
        obj = super().__new__(cls, message)
        obj.source, obj.key, obj.value = source, key, value
        return obj

    def __reduce__(self) -> tuple[Any, ...]:
        return (Problem, (str(self), self.source, self.key, self.value))


class ScenarioError(ValueError):
    """A scenario file, a ``--set`` override or a sweep table is invalid.

    The message names where the value came from (the file, or ``--set``), the key path (e.g.
    ``controller.depth.k1``) and the offending value. When several problems are found they are
    all reported, one per line.

    Attributes:
        problems: the individual problems, in the order found: each a message (:class:`str`);
            those found by validation are :class:`Problem` objects carrying ``source``, ``key``
            and ``value`` as data.
    """

    def __init__(self, problems: str | list[str]):
        self.problems = [problems] if isinstance(problems, str) else list(problems)
        super().__init__("\n".join(self.problems))

    @property
    def keys(self) -> list[str]:
        """The key paths of the problems that carry one, in order."""
        return [p.key for p in self.problems if isinstance(p, Problem) and p.key]
