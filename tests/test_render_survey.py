"""render's first pass: a take surveyed a chunk at a time gives the numbers of the whole
take held at once (framing, rigid-link frames, palette frames, the guessed up axis), and
a file read a block at a time renders to the same bytes as one read whole."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import formats
from formats.conventions import resolve_axes
from mocapctl.raster import job, takes
from mocapctl.raster.renderer import Framing
from mocapctl.raster.survey import Survey, UpGuess, palette_picks
from tests.support.paths import DATA


def _cut(p: np.ndarray, sizes) -> list[np.ndarray]:
    out, lo = [], 0
    for n in sizes:
        out.append(p[lo:lo + n])
        lo += n
    out.append(p[lo:])
    return out


def _walk() -> np.ndarray:
    from mocapctl.convert.transform import fk_markers

    return fk_markers(formats.open(DATA / "walk.bvh").read()).positions


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(1, 70), max_size=8), st.integers(0, 2**31))
def test_a_survey_in_chunks_is_the_survey_of_the_whole(sizes, seed):
    p = _walk().copy()
    rng = np.random.default_rng(seed)
    p[rng.random(p.shape[:2]) < 0.1] = np.nan  # markers not seen
    whole, parts = Survey.of([p], len(p)), Survey.of(_cut(p, sizes), len(p))
    a, b = whole.framing(), parts.framing()
    np.testing.assert_array_equal(a.center, b.center)
    assert (a.radius, a.scale, a.ground_y) == (b.radius, b.scale, b.ground_y)
    np.testing.assert_array_equal(whole.link_frames, parts.link_frames)
    np.testing.assert_array_equal(np.stack(whole.palette_frames), np.stack(parts.palette_frames))
    want = Framing.of(p)
    assert (want.radius, want.scale) == (a.radius, a.scale)


def test_the_surveyed_frames_are_the_ones_the_whole_take_samples():
    p = _walk()  # 180 frames
    s = Survey.of(_cut(p, [50, 50]), len(p))
    np.testing.assert_array_equal(s.link_frames, p)  # fewer than 240 frames: every one
    picks = palette_picks(len(p))
    assert len(picks) == 24 and picks[0] == 0 and picks[-1] == 179
    np.testing.assert_array_equal(np.stack(s.palette_frames), p[picks])


@settings(max_examples=30, deadline=None)
@given(st.lists(st.integers(1, 70), max_size=6), st.sampled_from(["y", "z", "-z", "x"]))
def test_the_up_axis_guessed_in_chunks_is_the_one_guessed_whole(sizes, axis):
    from formats.rotations import change_of_basis

    p = _walk() @ change_of_basis("y", "z", axis, "x" if axis.lstrip("-") != "x" else "z").T
    guess = UpGuess(None)
    for c in _cut(p, sizes):
        guess.add(c)
    assert guess.axis() == takes.guess_up(p) == axis


def test_an_empty_survey_has_nothing_to_frame():
    from mocapctl.raster.errors import RenderError

    with pytest.raises(RenderError, match="no finite positions"):
        Survey.of([np.full((3, 2, 3), np.nan)], 3).framing()


@pytest.mark.parametrize("kind", ["gif", "png"])
def test_a_bvh_read_in_blocks_renders_the_bytes_of_one_read_whole(tmp_path, monkeypatch, kind):
    from formats import registry

    opts = job.Options(width=96, height=64)
    monkeypatch.setattr(registry, "READER_CHUNK", 7)  # blocks that do not divide the 180 frames
    job.render(str(DATA / "walk.bvh"), str(tmp_path / f"blocks.{kind}"), opts)
    with formats.open(DATA / "walk.bvh") as f:
        take = takes.from_file(f)
        assert len(take.head) < 180 and take.survey.frames == 180  # two passes, not held whole
    whole = takes.from_take(formats.open(DATA / "walk.bvh").read(), "walk.bvh")
    assert len(whole.head) == 180
    job.write(whole, str(tmp_path / f"whole.{kind}"), kind, job.Options(width=96, height=64))
    assert (tmp_path / f"blocks.{kind}").read_bytes() == (tmp_path / f"whole.{kind}").read_bytes()


def _same_bits(a, b) -> None:
    a, b = np.asarray(a), np.asarray(b)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(np.signbit(a), np.signbit(b))  # -0.0 too


@pytest.mark.parametrize("up", ["x", "-x", "y", "-y", "z", "-z"])
def test_a_survey_of_the_frames_as_read_turned_is_the_survey_of_the_turned_frames(up):
    """A first pass that guesses the up axis surveys the frames as read: turned after, its
    numbers are those of surveying them turned, bit for bit (zeros' signs and NaN rows too)."""
    p = _walk().copy()
    rng = np.random.default_rng(1)
    p[rng.random(p.shape[:2]) < 0.1] = np.nan  # markers not seen
    p[3, 2, 1] = np.nan  # a marker half seen
    p[4, :, 0] = 0.0
    p[5, :, 2] = -0.0
    basis = takes.y_up_basis(*resolve_axes(up, "x" if up == "y" else None))  # y: its own forward, a turn
    parts = _cut(p, [7, 40, 33])
    turned = Survey.of(parts, len(p)).turned(basis)
    want = Survey.of([c @ basis.T for c in parts], len(p))
    for a, b in ((turned.lo, want.lo), (turned.hi, want.hi), (turned.link_frames, want.link_frames),
                 (turned.size_frames, want.size_frames), (turned.palette_frames, want.palette_frames)):
        _same_bits(a, b)
    assert turned.biggest == want.biggest and turned.seen == want.seen
    got, expected = turned.framing(), want.framing()
    _same_bits(got.center, expected.center)
    assert (got.radius, got.scale, got.ground_y, got.height) == \
           (expected.radius, expected.scale, expected.ground_y, expected.height)
