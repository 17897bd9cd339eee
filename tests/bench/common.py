"""What the benchmark scripts share: the checkout on sys.path, the corpus, a best-of timer.

Import it first in a bench script (``from common import CORPUS, best``);
scripts run as ``python tests/bench/bench_x.py``, so this folder is on
sys.path already.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def find_corpus() -> Path:
    """$MOCAPCTL_CORPUS, else ``shared/corpus`` beside the checkout or one folder up (as tests/conftest.py)."""
    if os.environ.get("MOCAPCTL_CORPUS"):
        return Path(os.environ["MOCAPCTL_CORPUS"])
    for base in (ROOT.parent, ROOT.parent.parent):
        if (base / "shared" / "corpus").is_dir():
            return base / "shared" / "corpus"
    return ROOT.parent / "shared" / "corpus"


CORPUS = find_corpus()


def best(fn, repeat: int) -> float:
    """The best wall-clock seconds of ``repeat`` calls of ``fn()``."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)
