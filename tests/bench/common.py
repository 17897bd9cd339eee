"""What the benchmark scripts share: the checkout on sys.path, and a best-of timer.

Import it first in a bench script (``from common import best``, or
``import common``); scripts run as ``python tests/bench/bench_x.py``, so this
folder is on sys.path already, and this puts the checkout there too. After
it, the test helpers import as they do everywhere else
(``from tests.support.paths import CORPUS, ROOT``).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

_CHECKOUT = str(Path(__file__).resolve().parents[2])
if _CHECKOUT not in sys.path:
    sys.path.insert(0, _CHECKOUT)


def best(fn, repeat: int) -> float:
    """The best wall-clock seconds of ``repeat`` calls of ``fn()``."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)
