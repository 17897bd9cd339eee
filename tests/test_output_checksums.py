"""What convert and render write, byte for byte (renders: pixel for pixel), on every corpus
file and the sample data, against the checksums recorded in tests/data/output_checksums.json.

They were recorded before convert and render learned to stream, so a path that reads and
writes in chunks is held to the bytes of the whole-take path. A deliberate change to a
writer moves them: regenerate with ``python -m tests.support.checksums`` and commit the
diff with the change (tests/support/checksums.py says how each case runs).
"""

from __future__ import annotations

import pytest

from tests.support import checksums

STORED = checksums.load()


@pytest.mark.parametrize("case", checksums.cases(), ids=lambda c: c.key)
def test_output_is_what_was_recorded(case):
    if case.key not in STORED:
        pytest.fail(f"no checksum recorded for {case.key!r}; regenerate: {checksums.REGENERATE}")
    assert checksums.run(case) == STORED[case.key], (
        f"{case.key} writes other bytes than recorded; if that is meant, regenerate: {checksums.REGENERATE}")


def test_every_recorded_case_is_still_run():
    keys = {c.key for c in checksums.cases()}
    gone = [k for k in STORED if k not in keys and not (k.startswith("corpus/") and not checksums.CORPUS.is_dir())]
    assert not gone, f"recorded but no longer run: {gone}; regenerate: {checksums.REGENERATE}"
