"""A sweep keeps the heap it starts with out of the collector's traversals, and gives it back."""

from __future__ import annotations

import gc
import weakref

from auv_env.runs import batch
from auv_env.runs.frozen_heap import frozen_heap
from auv_env.scenario import expand, loads_scenario


class _Node:
    def __init__(self):
        self.me = self  # a cycle: only the cyclic collector frees it


def _cycle() -> weakref.ref:
    return weakref.ref(_Node())


def test_the_objects_alive_at_the_start_are_frozen_for_the_block_then_collected_again():
    assert gc.get_freeze_count() == 0
    node = _Node()
    gone = weakref.ref(node)
    with frozen_heap():
        assert gc.get_freeze_count() > 0
        del node
        gc.collect()
        assert gone() is not None  # frozen: the collector does not look at it
        fresh = _cycle()
        gc.collect()
        assert fresh() is None  # made inside the block: collected as ever
    assert gc.get_freeze_count() == 0
    gc.collect()
    assert gone() is None  # unfrozen: its cycle is found


def test_a_callers_own_frozen_objects_stay_frozen():
    gc.freeze()
    try:
        before = gc.get_freeze_count()
        with frozen_heap():
            pass
        assert gc.get_freeze_count() >= before > 0
    finally:
        gc.unfreeze()


def test_a_sweep_on_local_workers_leaves_the_heap_as_it_found_it(tmp_path):
    text = """\
name = "f"
duration = 0.5

[plant]
kind = "reduced3"

[controller.depth]
name = "atsmc_ndo"

[sweep.grid]
"controller.depth.k1" = [1.0, 1.4]
"""
    report = batch.run_many(expand(loads_scenario(text, "f.toml")), tmp_path, workers=1, progress=False)
    assert report.failed == 0 and len(report.summaries) == 2
    assert gc.get_freeze_count() == 0
