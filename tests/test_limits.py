"""Limits: inputs far outside the usual sizes fail with a clear error, or work.

A 10,000-level hierarchy reads, runs through FK and through a stream; a
1 MB line is read or refused by name; a header that claims 10^12 frames
is a FormatError, never a 10^12-row allocation. (A 5 GB stream through a
real pipeline is measured in tests/bench/bench_limits.py, not here.)
"""

from __future__ import annotations

import io

import numpy as np
import pytest

from formats import aoa, bvh
from formats.errors import FormatError
from mocapctl.stream import (Header, StreamError, StreamReader, StreamWriter,
                             TruncatedStreamError)

DEPTH = 10_000


def chain_bvh(depth: int, frames: int = 2, declared: int | None = None) -> bytes:
    """A BVH whose hierarchy is one chain ``depth`` joints deep (each 1 unit above its parent)."""
    out = ["HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\n"
           "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"]
    for i in range(1, depth):
        out.append(f"JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n")
    out.append("End Site\n{\nOFFSET 0 1 0\n}\n")
    out.append("}\n" * depth)
    out.append(f"MOTION\nFrames: {frames if declared is None else declared}\nFrame Time: 0.01\n")
    line = " ".join(["0"] * (6 + 3 * (depth - 1))) + "\n"
    out.append(line * frames)
    return "".join(out).encode()


@pytest.fixture(scope="module")
def deep_motion():
    return bvh.loads(chain_bvh(DEPTH), "deep.bvh")


# ------------------------------------------------------------------ deep hierarchies

def test_a_10000_level_hierarchy_reads_without_recursion_error(deep_motion):
    skel = deep_motion.skeleton
    assert len(skel) == DEPTH + 1  # the End Site too
    assert skel.joints[-1].name == f"j{DEPTH - 1}_End"
    assert skel.parents[-1] == DEPTH - 1


def test_fk_of_a_10000_level_hierarchy_reaches_the_tip(deep_motion):
    from hal.kinematics import forward

    pos = forward(deep_motion.skeleton, deep_motion.channels)
    assert pos.shape == (2, DEPTH + 1, 3)
    np.testing.assert_allclose(pos[:, -1], [[0.0, DEPTH, 0.0]] * 2)


def test_a_10000_level_hierarchy_survives_a_stream_round_trip(deep_motion):
    buf = io.BytesIO()
    writer = StreamWriter(buf, Header(kind="mechanical", frame_rate=100.0,
                                      skeleton=deep_motion.skeleton))
    for i, row in enumerate(deep_motion.channels):
        writer.write({"time": i / 100, "channels": row})
    writer.end()
    buf.seek(0)
    reader = StreamReader(buf, "deep.ndjson")
    frames = list(reader)
    assert reader.header.skeleton == deep_motion.skeleton
    assert len(frames) == 2 and reader.end_reason == "complete"


def test_a_10000_level_hierarchy_writes_back_to_bvh(deep_motion):
    again = bvh.loads(bvh.dumps(deep_motion), "again.bvh")
    assert again.skeleton == deep_motion.skeleton
