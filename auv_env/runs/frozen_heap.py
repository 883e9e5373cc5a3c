"""The sweep process's heap kept out of the cyclic garbage collector while its workers run.

A sweep process holds every run's expanded settings and the imported modules; a local worker is
forked from it and inherits all of that. Python's cyclic collector traverses every object of the
oldest generation at each full collection, in the sweep process and in every worker: on a sweep of
2,000 runs of 1 s, seven full collections took about 0.6 s of the two processes' 6 s, and in a
worker they also write to the inherited pages (copy-on-write). :func:`frozen_heap` moves the objects
alive when the workers start into the collector's permanent generation (:func:`gc.freeze`, as the
Python documentation advises before a ``fork``), and back when the sweep ends (:func:`gc.unfreeze`);
``auv sweep`` also holds its whole command in one (the expansion's runs, then their summaries, out
of the sweep process's full collections). The objects are freed as before when their last reference
goes (the settings are trees of dicts and lists, without cycles); only a cycle among them waits for
the end of the sweep to be collected.
"""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Iterator

__all__ = ["frozen_heap"]


@contextlib.contextmanager
def frozen_heap() -> Iterator[None]:
    """The objects alive now frozen (out of the collector's traversals) for the block.

    Where the caller has frozen objects of its own (``gc.get_freeze_count() > 0``), the objects
    frozen here stay frozen after the block with the caller's (unfreezing would also release
    those).
    """
    own = gc.get_freeze_count() == 0
    gc.freeze()
    try:
        yield
    finally:
        if own:
            gc.unfreeze()
