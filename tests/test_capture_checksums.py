"""What ``capture --device SCHEME:FILE`` writes, byte for byte, for every corpus file and the
sample data, against the checksums in tests/data/capture_checksums.json: recorded while the
file devices still read TRC, AOA and C3D files whole, so playing them a block at a time is
held to the stream they played before (tests/support/checksums.py, ``--capture``).

An AMC's stream is the exception (``checksums.LIBRARY_FLOATS``): its channels come through
numpy's sin, cos, arcsin and arctan2, whose last bits are numpy's and the CPU's, so its
floats are compared within 1e-12 relative (``checksums.RTOL``) and the rest of the stream
exactly (``checksums.matches``)."""

from __future__ import annotations

import pytest

from tests.support import checksums

STORED = checksums.load(checksums.CAPTURE_STORE)


@pytest.mark.parametrize("case", checksums.capture_cases(), ids=lambda c: c.key)
def test_capture_is_what_was_recorded(case):
    if case.key not in STORED:
        pytest.fail(f"no checksum recorded for {case.key!r}; regenerate: {checksums.REGENERATE} --capture")
    why = checksums.library_floats(case)
    what = f"floats not within {checksums.RTOL:g} relative ({why})" if why else "other bytes"
    assert checksums.matches(checksums.run_capture(case), STORED[case.key]), f"{case.key} streams {what} than recorded"
