"""The testbed's version: ``pyproject.toml``'s ``[project] version`` (a test holds them equal)."""

__version__ = "0.1.0"
