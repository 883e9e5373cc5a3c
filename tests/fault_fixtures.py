"""Fault injection for tests: the ``faulty`` controller (``tests/faults/``) and its plan.

``faulty`` is a third-party controller registered by entry point from ``tests/faults/`` (put on
``sys.path`` and ``PYTHONPATH`` by :func:`fault_plan`); it behaves like ``constant`` and faults where
``$AUV_FAULT_PLAN`` says (see ``tests/faults/auv_fault_controllers.py``).
"""

from __future__ import annotations

import json
import os
import pathlib

import pytest

FAULTS_DIR = pathlib.Path(__file__).parent / "faults"


def grid_scenario(name: str, values: list[float], duration: float = 1.0, plant: str = "reduced3") -> str:
    """A sweep of ``faulty`` runs over ``controller.delta_s`` (one run per value)."""
    return f"""\
name = "{name}"
duration = {duration}

[plant]
kind = "{plant}"

[controller]
name = "faulty"

[sweep.grid]
"controller.delta_s" = {json.dumps(values)}
"""


class Plan:
    """Writes the fault plan and counts the tries it caused."""

    def __init__(self, folder: pathlib.Path):
        self.folder = folder
        self.path = folder / "plan.json"
        self.set({})

    def set(self, entries: dict[float, dict]) -> None:
        """Faults by ``delta_s``: ``{0.01: {"fault": "kill", "at": 0.3, "times": 1}}``."""
        for p in self.folder.glob("try-*"):
            p.unlink()
        self.path.write_text(json.dumps({f"{k:.6g}": v for k, v in entries.items()}))

    def tries(self, delta_s: float) -> int:
        """How many tries of the run with this ``delta_s`` reached its fault."""
        return len(list(self.folder.glob(f"try-{delta_s:.6g}-*")))


@pytest.fixture()
def fault_plan(tmp_path_factory, monkeypatch):
    """An empty fault plan, with ``faulty`` registered here and in subprocesses."""
    folder = tmp_path_factory.mktemp("faults")
    monkeypatch.syspath_prepend(str(FAULTS_DIR))
    monkeypatch.setenv(
        "PYTHONPATH", os.pathsep.join([str(FAULTS_DIR), os.getcwd(), os.environ.get("PYTHONPATH", "")])
    )
    plan = Plan(folder)
    monkeypatch.setenv("AUV_FAULT_PLAN", str(plan.path))
    return plan
