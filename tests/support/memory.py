"""How much a block of code allocates: Python's own allocations (numpy's arrays included), traced."""

from __future__ import annotations

import contextlib
import tracemalloc
from types import SimpleNamespace


@contextlib.contextmanager
def traced():
    """Trace allocations for the ``with`` block; the yielded object's ``peak`` holds the peak
    in bytes once the block has ended (raised or not)."""
    box = SimpleNamespace(peak=None)
    tracemalloc.start()
    try:
        yield box
    finally:
        box.peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
