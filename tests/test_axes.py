"""A take's up and forward axes when it does not say them all: ``formats.conventions.resolve_axes``,
the one rule that normalise (source and target axes), render and view (files and live streams) use.

Up: as given (an option), else as declared (a header), else Y (the HAL's, BVH's). Forward: as
given, else the declared one if it is perpendicular to that up axis, else the one that goes with
the up axis (Z for Y up, -Y for Z up, Z for X up).
"""

from __future__ import annotations

import io

import numpy as np
import pytest

from formats.conventions import perpendicular, resolve_axes
from formats.rotations import change_of_basis
from formats.stream import Header, StreamReader
from tests.support.streams import stream_bytes


@pytest.mark.parametrize("args, axes", [
    ((), ("y", "z")),                                # a take that says nothing: BVH's
    ((None, None, "z"), ("z", "-y")),                # a Z-up lab's C3D: facing -Y
    ((None, None, "-z"), ("-z", "-y")),              # the letter picks the forward
    ((None, None, "x"), ("x", "z")),
    ((None, None, "z", "x"), ("z", "x")),            # declared: kept
    ((None, None, "y", "y"), ("y", "z")),            # a declared forward along up is not one
    (("z", None, "y", "x"), ("z", "x")),             # --up over the header keeps its forward if they pair
    (("z", None, "y", "z"), ("z", "-y")),            # ... else the forward of the new up
    (("y", "-x", "z", "x"), ("y", "-x")),            # a given forward wins
    (("Z", "-X"), ("z", "-x")),                      # lower case out
])
def test_resolve_axes(args, axes):
    assert resolve_axes(*args) == axes


def test_a_given_forward_along_the_up_axis_is_refused_in_the_callers_words():
    with pytest.raises(ValueError, match=r"^the up and forward axes must be perpendicular: --forward -z and --up z$"):
        resolve_axes("z", "-z")
    with pytest.raises(ValueError, match=r"^--from-forward y, up y$"):
        resolve_axes(None, "y", "y", "z", "--from-forward {forward}, up {up}")
    with pytest.raises(ValueError, match="axis 'w' is not one of x, y, z, -x, -y, -z"):
        resolve_axes("w")


def test_perpendicular_axes_are_along_different_letters():
    assert perpendicular("y", "-z") and perpendicular("-x", "y")
    assert not perpendicular("z", "-z") and not perpendicular("y", "y")


# --------------------------------------------------------------------------- the callers agree

HEADER = Header(kind="optical", frame_rate=30.0, source="test", frame_count=2, units="m",
                markers=["Head", "LeftToe", "RightToe"], up="z", forward="x")
POINTS = np.array([[[0.1, 0.2, 1.7], [0.3, 0.1, 0.0], [0.2, -0.2, 0.05]]] * 2)


def _stream():
    return StreamReader(io.BytesIO(stream_bytes(HEADER, positions=POINTS)), "<test>")


@pytest.mark.parametrize("up", [None, "z", "y", "x"])
def test_normalise_render_and_live_view_turn_a_take_by_the_same_axes(up):
    """A stream declaring Z up, facing +X, with --up given or not: normalise's output axes are
    resolve_axes', and render and the live viewer turn the points from those axes to Y up, +Z
    forward (with --up y, the header's +X forward still pairs with Y up and is kept)."""
    from mocapctl.filters.normalise import Normalise
    from mocapctl.raster.takes import from_reader
    from mocapctl.view.sources import LiveSource

    axes = resolve_axes(up, None, "z", "x")
    out = Normalise(HEADER, from_up=up, up=up).out_header
    assert (out.up, out.forward) == axes
    want = POINTS @ change_of_basis(*axes, "y", "z").T
    np.testing.assert_array_equal(from_reader(_stream(), up=up).head, want)
    reader = _stream()
    live = LiveSource(reader.header, reader.batches(256), "<test>", up=up)
    live.start()
    live._thread.join(timeout=60)
    assert live.ended == "complete"
    np.testing.assert_array_equal(live.latest.positions, want[-1])
