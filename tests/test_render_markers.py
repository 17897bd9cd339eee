"""Marker takes drawn as bodies (issue 11): rigid links found from the data, left/right
colours from names, a camera that frames the figure (``--camera auto|fixed|follow``).

The stills beside each other in docs/render.md are made by the commands shown there.
"""

from __future__ import annotations

import numpy as np
import pytest

import formats
from formats.conventions import CENTRE, LEFT, RIGHT, side_of
from mocapctl.raster import job, takes
from mocapctl.raster.scene import Figure, rigid_links
from tests.support.paths import DATA


def _c3d_take(corpus):
    with formats.open(corpus / "opensim_test_walking.c3d") as f:
        return takes.from_file(f)


def _frames(take) -> np.ndarray:
    """Every frame of ``take`` (Y up, as drawn)."""
    return np.concatenate(list(take.chunks()))


def test_links_join_the_markers_of_one_segment_and_never_cross_a_joint_or_the_body(corpus):
    take = _c3d_take(corpus)
    names = take.names
    pairs = {frozenset((names[a], names[b])) for a, b in rigid_links(_frames(take), names)}
    assert len(pairs) > 30
    for thigh in (("LTH1", "LTH2"), ("RTH1", "RTH2"), ("LTB1", "LTB2"), ("LPSI", "RPSI"), ("C7", "T10")):
        assert frozenset(thigh) in pairs, thigh
    for a, b in map(tuple, pairs):
        if {side_of(a), side_of(b)} == {LEFT, RIGHT}:  # across the body: only at the pelvis, one bone
            assert a[1:3] in ("AS", "PS", "HJ") or b[1:3] in ("AS", "PS", "HJ"), (a, b)  # hip centres
        segs = {n[1:3] for n in (a, b) if n[1:3] in ("TH", "TB")}
        assert segs != {"TH", "TB"}, (a, b)  # thigh and shank markers: the knee bends between them


def test_a_marker_without_partner_gets_no_link():
    rng = np.random.default_rng(3)
    body = np.array([[0, 0, 0], [0, 100, 0], [0, 200, 0]], dtype=float)
    frames = np.stack([body + [i * 10, 0, 0] for i in range(50)])
    loose = rng.uniform(-500, 500, (50, 1, 3))  # a marker wandering on its own
    pos = np.concatenate([frames, loose], axis=1)
    links = rigid_links(pos, ["A", "B", "C", "D"], size=1000.0)
    assert {tuple(p) for p in links.tolist()} == {(0, 1), (0, 2), (1, 2)}


def test_link_colours_follow_the_side_of_their_markers_daz_names_included():
    pos = np.array([[[0.0, 0, 0], [0, 1, 0], [1, 1, 0], [1, 2, 0]]])
    fig = Figure(4, None, ["lThigh", "lShin", "rShldr", "chest"], joint_radius=1.0, bone_radius=0.2,
                 taper=0.0, links=[(0, 1), (1, 2), (2, 3)])
    assert list(fig.sides) == [LEFT, LEFT, RIGHT, CENTRE]
    faces = len(fig.meshes.capsule_faces)
    rgb = fig.face_rgb[::faces][:3]  # one face of each link
    from mocapctl.raster.scene import SIDE_RGB

    np.testing.assert_allclose(rgb, SIDE_RGB[[LEFT, CENTRE, CENTRE]])
    v, _ = fig.pose(pos[0])
    assert np.isfinite(v).all()


def _figure_pixels(take, opts, pos):
    """Rows on screen between the highest and lowest marker of ``pos`` (a frame)."""
    _, cam, _ = job._setup(take, opts, pos)
    rows = cam.project(pos[np.isfinite(pos).all(axis=1)])[:, 1]
    return (rows.max() - rows.min()) / opts.height


def test_the_camera_frames_a_walking_figure_so_that_it_fills_the_picture(corpus):
    take = _c3d_take(corpus)  # 5.5 m of walking across the lab
    frame = _frames(_c3d_take(corpus))[400]
    auto = _figure_pixels(take, job.Options(width=640, height=360), frame)
    fixed = _figure_pixels(take, job.Options(width=640, height=360, camera="fixed"), frame)
    assert auto > 0.5 > fixed  # auto follows: the figure, not the path, fills the frame
    opts = job.Options(camera="fixed")
    assert job._setup(take, opts)[2] is False


def test_auto_follows_a_take_that_travels_and_not_one_on_the_spot():
    from mocapctl.raster.camera import follows

    def auto(pos):
        take = takes.PointFrames(30.0, pos.shape[1], None, None, True, pos, iter(()), len(pos), "<t>")
        take.survey = takes.Survey.of([pos], len(pos))
        return job._setup(take, job.Options(width=1280, height=720))[2]

    with formats.open(DATA / "walk.aoa") as f:
        pos = _frames(takes.from_file(f, note=lambda _: None))  # every frame (an AOA is read in blocks)
    assert auto(pos)  # it walks 2.3 figure sizes
    assert not auto(pos - pos.mean(axis=1, keepdims=True) + pos[:1].mean(axis=1, keepdims=True))
    assert follows("auto", 0.3, 0.6) and not follows("auto", 0.6, 0.7) and not follows("auto", 0.45, 0.5)
    assert follows("follow") and not follows("fixed", 0.1, 0.9)


def _shortened(path: str, keep: float, out) -> str:
    """The take at ``path`` with its travel shortened to ``keep`` of it (the figure's moves
    kept, its path drawn in towards its start), written as a TRC file ``out``."""
    with formats.open(path) as f:
        take = takes.from_file(f, note=lambda _: None)
        pos = _frames(take)
    centre = np.nanmean(pos, axis=1, keepdims=True)
    drift = (centre - centre[:1]) * np.array([1.0, 0.0, 1.0])
    short = pos - (1.0 - keep) * drift
    formats.open(str(out), writing=True).write(
        formats.model.MarkerTake(short, take.frame_rate, list(take.names), units="cm"))
    return str(out)


@pytest.mark.parametrize("source", ["stroll", "walk.bvh", "opensim_test_walking.c3d",
                                    pytest.param("cmu_01.asf", marks=pytest.mark.slow)])
def test_the_default_camera_fills_half_the_picture_s_height_with_a_figure_that_travels(
        source, corpus, tmp_path):
    """Measured on the frames render draws at 1280x720 (5 per second): the rows
    where they differ from the ground behind the figure. ``stroll``: the sample's walk with its
    path drawn in to 60 % (its bounds 0.9 figure sizes), which a camera fitting the whole path's
    bounding sphere to the picture's height showed at 44 % (and did not follow)."""
    from tests.support.framing import fill

    path = {"stroll": lambda: _shortened(str(DATA / "walk.bvh"), 0.6, tmp_path / "stroll.trc"),
            "walk.bvh": lambda: str(DATA / "walk.bvh"),
            "cmu_01.asf": lambda: f"{corpus / 'cmu_01.asf'}?motion=cmu_01_01.amc"}.get(
        source, lambda: str(corpus / source))()
    drawn = fill(path, 1280, 720, fps=5.0)
    assert drawn.median >= 0.5, drawn.heights
    assert drawn.touches == 0  # the whole figure in the picture, every frame
    fixed = fill(path, 1280, 720, camera="fixed", fps=5.0)
    assert fixed.touches == 0 and fixed.heights.min() > 0  # --camera fixed: the whole take in view


def test_render_of_a_c3d_marker_take_writes_a_still_with_links(corpus, run_cli, tmp_path):
    import imageio.v3 as iio

    out = tmp_path / "t.png"
    res = run_cli("render", str(corpus / "opensim_test_walking.c3d"), "-o", str(out), "--frame", "400")
    assert res.returncode == 0 and res.stderr == b"", res.stderr
    image = iio.imread(out)
    assert image.shape == (360, 640, 3)
    # blue (left) and red (right) pixels: coloured markers and links, not grey dots
    r, g, b = (image[..., i].astype(int) for i in range(3))
    assert ((b - r) > 60).sum() > 300 and ((r - b) > 60).sum() > 300

