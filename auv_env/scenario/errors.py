"""The error raised for anything wrong in a scenario, before a run starts."""

from __future__ import annotations


class ScenarioError(ValueError):
    """A scenario file, a ``--set`` override or a sweep table is invalid.

    The message names where the value came from (the file, or ``--set``), the key path (e.g.
    ``controller.depth.k1``) and the offending value. When several problems are found they are
    all reported, one per line.

    Attributes:
        problems: the individual messages, in the order found.
    """

    def __init__(self, problems: str | list[str]):
        self.problems = [problems] if isinstance(problems, str) else list(problems)
        super().__init__("\n".join(self.problems))
