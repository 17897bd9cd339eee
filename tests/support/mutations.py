"""Small random edits of a valid file, for the readers' "only FormatError" property tests.

(``tests/test_fuzz.py`` has a richer mutator for every reader at once; this one
lets each format's own test aim at the characters that format cares about.)
"""

from __future__ import annotations

from hypothesis import strategies as st


def flip_cut_insert(data, raw: bytes, flips: bytes, cut: int = 30, insert: int = 6) -> bytes:
    """1-4 edits of ``raw`` drawn from ``data`` (hypothesis ``st.data()``): a byte set to
    one of ``flips``, up to ``cut`` bytes deleted, or up to ``insert`` random bytes inserted."""
    out = bytearray(raw)
    for _ in range(data.draw(st.integers(1, 4))):
        kind = data.draw(st.sampled_from(["flip", "cut", "insert"]))
        at = data.draw(st.integers(0, max(len(out) - 1, 0)))
        if kind == "flip" and out:
            out[at] = data.draw(st.sampled_from(flips))
        elif kind == "cut":
            del out[at:at + data.draw(st.integers(1, cut))]
        else:
            out[at:at] = data.draw(st.binary(min_size=1, max_size=insert))
    return bytes(out)
