"""Where the checkout, its sample data and the real-world corpus are (tests and benches alike)."""

from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "data"


def find_corpus() -> Path:
    """$MOCAPCTL_CORPUS, else ``shared/corpus`` beside the checkout or one folder up."""
    if os.environ.get("MOCAPCTL_CORPUS"):
        return Path(os.environ["MOCAPCTL_CORPUS"])
    for base in (ROOT.parent, ROOT.parent.parent):
        if (base / "shared" / "corpus").is_dir():
            return base / "shared" / "corpus"
    return ROOT.parent / "shared" / "corpus"


CORPUS = find_corpus()


def corpus_files(pattern: str) -> list[Path]:
    """Corpus files matching ``pattern`` (empty when the corpus is absent)."""
    return sorted(CORPUS.glob(pattern)) if CORPUS.is_dir() else []
