"""What convert and render write, byte for byte (renders: pixel for pixel), on every corpus
file and the sample data, against the checksums recorded in tests/data/output_checksums.json.

They were recorded before convert and render learned to stream, so a path that reads and
writes in chunks is held to the bytes of the whole-take path. A deliberate change to a
writer moves them: regenerate with ``python -m tests.support.checksums`` and commit the
diff with the change (tests/support/checksums.py says how each case runs).

Bytes are the check wherever the arithmetic is ours. Where a case's floats come in full
precision from a library whose last bit can change between versions or CPUs
(``checksums.LIBRARY_FLOATS``: an AMC's channels, through numpy's sin, cos, arcsin and
arctan2), its floats are compared within 1e-12 relative (``checksums.RTOL``) and
everything else in it exactly (``checksums.matches``).
"""

from __future__ import annotations

import pytest

from tests.support import checksums

STORED = checksums.load()


@pytest.mark.parametrize("case", checksums.cases(), ids=lambda c: c.key)
def test_output_is_what_was_recorded(case):
    if case.key not in STORED:
        pytest.fail(f"no checksum recorded for {case.key!r}; regenerate: {checksums.REGENERATE}")
    found = checksums.run(case)
    why = checksums.library_floats(case)
    what = f"floats not within {checksums.RTOL:g} relative ({why})" if why else "other bytes"
    assert checksums.matches(found, STORED[case.key]), (
        f"{case.key} writes {what} than recorded; if that is meant, regenerate: {checksums.REGENERATE}")


def test_every_recorded_case_is_still_run():
    keys = {c.key for c in checksums.cases()}
    gone = [k for k in STORED if k not in keys and not (k.startswith("corpus/") and not checksums.CORPUS.is_dir())]
    assert not gone, f"recorded but no longer run: {gone}; regenerate: {checksums.REGENERATE}"


@pytest.mark.parametrize("cases, store", [(checksums.cases, checksums.STORE),
                                          (checksums.capture_cases, checksums.CAPTURE_STORE)],
                         ids=["output", "capture"])
def test_each_entry_is_bytes_unless_its_floats_are_a_librarys(cases, store):
    stored = checksums.load(store)
    wrong = [c.key for c in cases() if c.key in stored
             and isinstance(stored[c.key], str) == bool(checksums.library_floats(c))]
    assert not wrong, f"recorded as the wrong kind (bytes or floats): {wrong}; regenerate: {checksums.REGENERATE}"


STREAM = (b'{"type":"header","frame_count":2,"source":"asf:x.amc"}\n'
          b'{"type":"frame","frame":0,"channels":[1.5,-0.25,null,3.0e-13]}\n'
          b'{"type":"frame","frame":1,"channels":[120.0,0.0,null,-7.75]}\n')


def test_a_float_record_holds_every_float_within_the_tolerance_and_the_rest_exactly():
    recorded = checksums.float_record(STREAM)
    assert recorded["floats"] == 6
    assert checksums.matches(checksums.float_record(STREAM.replace(b"120.0", b"120.00000000000003")), recorded)
    assert not checksums.matches(checksums.float_record(STREAM.replace(b"120.0", b"120.000000001")), recorded)
    assert not checksums.matches(checksums.float_record(STREAM.replace(b"-7.75", b"-7.5")), recorded)
    assert not checksums.matches(checksums.float_record(STREAM.replace(b'"frame":1', b'"frame":2')), recorded)
    assert not checksums.matches(checksums.float_record(STREAM.replace(b"null,3.0e-13", b"3.0e-13,null")), recorded)
    assert not checksums.matches("sha256:" + "0" * 64, recorded)


def test_the_buckets_and_weights_are_fixed_numbers_of_the_index():
    bucket, w = checksums.spread(5000)
    assert w.min() >= -1.0 and w.max() < 1.0 and len(set(w.tolist())) == 5000
    assert set(bucket.tolist()) == set(range(checksums.BUCKETS))
    b3, w3 = checksums.spread(3)
    assert (b3.tolist(), w3.tolist()) == (bucket[:3].tolist(), w[:3].tolist())  # the index's, not the count's
