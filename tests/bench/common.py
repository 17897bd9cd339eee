"""What the benchmark scripts share: the checkout on sys.path, the corpus, a best-of timer.

Import it first in a bench script (``from common import CORPUS, best``);
scripts run as ``python tests/bench/bench_x.py``, so this folder is on
sys.path already.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


from tests.paths import CORPUS  # noqa: E402,F401 (after the checkout is on sys.path)


def best(fn, repeat: int) -> float:
    """The best wall-clock seconds of ``repeat`` calls of ``fn()``."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)
