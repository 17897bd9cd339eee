"""The rasteriser, layer by layer: camera matrices, kernels against the numpy
reference, culling, z-order, the scene's meshes, a golden still checked
against the camera projection, and the frame-rate resampler."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mocapctl.raster import camera as cam_mod
from mocapctl.raster import kernels, reference
from mocapctl.raster.camera import Camera, lookat, perspective, viewport
from mocapctl.raster.job import FramePicker
from mocapctl.raster.renderer import Framing, Renderer, camera_for
from formats.conventions import LEFT, RIGHT
from mocapctl.raster.scene import Figure, UnitMeshes
from tests.support.streams import tpose_skeleton

GOLDEN = Path(__file__).parent / "data" / "render_tpose_96x54.png"

# every kernel compiled and as plain Python (numba's py_func), unless numba is switched off
KERNEL_MODES = ["compiled", "python"] if hasattr(kernels.draw_triangles, "py_func") else ["python"]


def kernel(name: str, mode: str):
    fn = getattr(kernels, name)
    return fn.py_func if mode == "python" and hasattr(fn, "py_func") else fn


# --------------------------------------------------------------------------- camera

def test_lookat_puts_the_eye_at_the_origin_and_the_target_down_minus_z():
    v = lookat([1.0, 2.0, 5.0], [1.0, 2.0, 0.0])
    assert np.allclose(v @ [1, 2, 5, 1], [0, 0, 0, 1])
    assert np.allclose(v @ [1, 2, 0, 1], [0, 0, -5, 1])
    assert np.allclose(v @ [1, 3, 5, 1], [0, 1, 0, 1])  # world up stays up
    assert np.allclose(v[:3, :3] @ v[:3, :3].T, np.eye(3))


def test_perspective_maps_the_near_and_far_planes_to_minus_one_and_one():
    p = perspective(90.0, 2.0, 1.0, 10.0)
    for z, ndc in ((-1.0, -1.0), (-10.0, 1.0)):
        c = p @ [0, 0, z, 1]
        assert c[2] / c[3] == pytest.approx(ndc)
    # at 90° vertical fov, a point at 45° up lands on the top edge; aspect 2 halves x
    c = p @ [1.0, 1.0, -1.0, 1]
    assert c[:2] / c[3] == pytest.approx([0.5, 1.0])


def test_viewport_maps_ndc_corners_to_pixel_corners_with_y_down():
    m = viewport(64, 32)
    assert np.allclose(m @ [-1, 1, -1, 1], [0, 0, 0, 1])
    assert np.allclose(m @ [1, -1, 1, 1], [64, 32, 1, 1])


def test_a_point_projects_where_the_field_of_view_says():
    cam = Camera(200, 100, target=[0, 0, 0], distance=10.0, azimuth=0.0, elevation=0.0, fovy=90.0)
    # the camera is at +Z looking at the origin; the target is the image centre
    assert cam.project([0, 0, 0]) [:2] == pytest.approx([100, 50])
    # a point one unit up at distance 10: tan = 0.1 of the half height (50 px) above the centre
    assert cam.project([0, 1, 0])[:2] == pytest.approx([100, 50 - 5.0])
    # one unit to the right (+X, seen from +Z): half width is 100 px at tan 45° * aspect 2
    assert cam.project([1, 0, 0])[:2] == pytest.approx([100 + 100 * 0.1 / 2, 50])
    assert np.isnan(cam.project([0, 0, 20])).all()  # behind the camera


@pytest.mark.parametrize("mode", KERNEL_MODES)
def test_the_projection_kernel_matches_the_camera(mode):
    cam = Camera(64, 48, target=[0, 1, 0], distance=3.0, azimuth=40.0, elevation=20.0)
    pts = np.random.default_rng(5).normal(size=(200, 3)) * 2
    out = np.empty((200, 3))
    kernel("project", mode)(pts, cam.screen, cam.near, out)
    ref = np.empty((200, 3))
    reference.project(pts, cam.screen, cam.near, ref)
    np.testing.assert_array_equal(out, ref)
    np.testing.assert_allclose(out, cam.project(pts), rtol=1e-12, atol=1e-9)
    assert np.isnan(out).any() and np.isfinite(out).any()  # some points behind the camera


@pytest.mark.parametrize("azimuth, elevation, aspect", [(30.0, 15.0, 16 / 9), (0.0, 0.0, 1.0), (135.0, 40.0, 0.5)])
def test_the_box_fit_puts_every_corner_of_the_box_in_the_picture_and_one_at_its_margin(azimuth, elevation, aspect):
    lo, hi = np.array([-3.0, 0.0, -0.5]), np.array([2.0, 1.8, 1.5])
    target = (lo + hi) / 2
    d = cam_mod.fit_box_distance(lo, hi, target, azimuth, elevation, 40.0, aspect)
    cam = Camera(int(round(360 * aspect)), 360, target, d, azimuth, elevation, 40.0)
    corners = np.array([[(lo, hi)[i >> k & 1][k] for k in range(3)] for i in range(8)])
    x, y = cam.project(corners)[:, 0], cam.project(corners)[:, 1]
    w, h = cam.width, cam.height
    assert (x >= 0).all() and (x <= w).all() and (y >= 0).all() and (y <= h).all()
    # the tightest corner sits at the margin (1.15: 1/1.15 of the half-width or half-height)
    reach = max(np.abs(x - w / 2).max() / (w / 2), np.abs(y - h / 2).max() / (h / 2))
    assert reach == pytest.approx(1 / 1.15, rel=1e-9)


def test_orbit_eye_follows_azimuth_and_elevation():
    assert cam_mod.orbit_eye([0, 0, 0], 90.0, 0.0, 2.0) == pytest.approx([2, 0, 0])
    assert cam_mod.orbit_eye([0, 0, 0], 0.0, 90.0, 2.0) == pytest.approx([0, 2, 0], abs=1e-12)


def test_automatic_framing_keeps_the_bounding_sphere_in_view():
    pts = np.random.default_rng(0).normal(size=(5, 20, 3)) * [3, 1, 1]
    fr = Framing.of(pts)
    cam = camera_for(fr, 160, 90)
    s = cam.project(pts.reshape(-1, 3))
    assert (s[:, 0] >= 0).all() and (s[:, 0] <= 160).all()
    assert (s[:, 1] >= 0).all() and (s[:, 1] <= 90).all()


# --------------------------------------------------------------------------- kernels vs reference

def random_scene(rng, n_tris: int, width: int, height: int):
    screen = np.column_stack([rng.uniform(-10, width + 10, 3 * n_tris),
                              rng.uniform(-10, height + 10, 3 * n_tris),
                              rng.uniform(0.0, 1.0, 3 * n_tris)])
    normals = rng.normal(size=(3 * n_tris, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    faces = np.arange(3 * n_tris, dtype=np.int64).reshape(-1, 3)
    rgb = rng.uniform(0, 1, (n_tris, 3))
    light = np.array([0.3, 0.8, 0.5]) / np.linalg.norm([0.3, 0.8, 0.5])
    return screen, normals, faces, rgb, light


def fresh(width, height):
    return np.full((height, width, 3), 7, np.uint8), np.ones((height, width), np.float32)


def no_rect():
    return np.array([10 ** 6, -1, 10 ** 6, -1])


@pytest.mark.parametrize("mode", KERNEL_MODES)
@pytest.mark.parametrize("seed", range(4))
def test_triangle_kernel_matches_the_reference_bit_for_bit(mode, seed):
    rng = np.random.default_rng(seed)
    w, h = 40, 30
    scene = random_scene(rng, 25, w, h)
    scene[0][rng.integers(0, 75, 3)] = np.nan  # some skipped vertices
    c1, d1 = fresh(w, h)
    c2, d2 = fresh(w, h)
    r1, r2 = np.array([h, -1, w, -1]), np.array([h, -1, w, -1])
    k1 = kernel("draw_triangles", mode)(*scene, 0.3, c1, d1, r1)
    k2 = reference.draw_triangles(*scene, 0.3, c2, d2, r2)
    assert k1 == k2 > 0
    np.testing.assert_array_equal(r1, r2)
    rows, cols = np.nonzero((c1 != 7).any(axis=2))
    assert r1[0] <= rows.min() and rows.max() <= r1[1] and r1[2] <= cols.min() and cols.max() <= r1[3]
    assert (c1 != 7).any()
    np.testing.assert_array_equal(c1, c2)
    np.testing.assert_array_equal(d1, d2)


def one_triangle(front: bool, z: float = 0.5, x0: float = 2.0):
    """A right triangle; ``front``: counter-clockwise as it appears on the image (y down)."""
    pts = [[x0, 2.0, z], [x0, 14.0, z], [x0 + 12.0, 2.0, z]]  # down, then up-right: counter-clockwise
    if not front:
        pts = pts[::-1]
    return np.array(pts), np.tile([0.0, 0.0, 1.0], (3, 1)), np.array([[0, 1, 2]], dtype=np.int64)


@pytest.mark.parametrize("mode", KERNEL_MODES)
def test_back_faces_are_culled(mode):
    draw = kernel("draw_triangles", mode)
    for front, expect in ((True, 1), (False, 0)):
        c, d = fresh(16, 16)
        s, n, f = one_triangle(front)
        assert draw(s, n, f, np.array([[1.0, 0, 0]]), np.array([0.0, 0, 1]), 0.2, c, d, no_rect()) == expect
        assert ((c != 7).any(axis=2).sum() > 0) == bool(expect)


@pytest.mark.parametrize("mode", KERNEL_MODES)
def test_the_nearer_triangle_wins_whatever_the_draw_order(mode):
    draw = kernel("draw_triangles", mode)
    near = one_triangle(True, z=0.2)
    far = one_triangle(True, z=0.6)
    red, green = np.array([[1.0, 0, 0]]), np.array([[0.0, 1, 0]])
    light = np.array([0.0, 0, 1])
    for order in ((near, red, far, green), (far, green, near, red)):
        c, d = fresh(16, 16)
        for (s, n, f), rgb in ((order[0], order[1]), (order[2], order[3])):
            draw(s, n, f, rgb, light, 1.0, c, d, no_rect())
        assert tuple(c[4, 4]) == (255, 0, 0)
        assert d[4, 4] == np.float32(0.2)


@pytest.mark.parametrize("mode", KERNEL_MODES)
def test_a_triangle_covers_the_pixels_whose_centres_it_contains(mode):
    c, d = fresh(16, 16)
    s, n, f = one_triangle(True)  # right angle at (2, 2), legs of 12 px
    rect = no_rect()
    kernel("draw_triangles", mode)(s, n, f, np.array([[1.0, 1, 1]]), np.array([0.0, 0, 1]), 0.0, c, d, rect)
    assert rect.tolist() == [2, 13, 2, 13]
    drawn = (c != 7).any(axis=2)
    rows, cols = np.mgrid[0:16, 0:16] + 0.5
    inside = (cols >= 2) & (rows >= 2) & ((cols - 2) + (rows - 2) <= 12)
    np.testing.assert_array_equal(drawn, inside)
    assert (c[drawn] == 255).all()  # normal towards the light, no ambient: full intensity


def ground_args(cam: Camera, ground_y=-1.0):
    return (np.linalg.inv(cam.viewproj), cam.viewproj, cam.eye, ground_y, 0.0, 0.0, 0.5, 3.0, 6.0,
            np.array([0.8, 0.8, 0.8]), np.array([0.6, 0.6, 0.6]), np.array([0.9, 0.95, 1.0]))


@pytest.mark.parametrize("mode", KERNEL_MODES)
def test_ground_and_shadow_kernels_match_the_reference(mode):
    cam = Camera(48, 32, target=[0, 0, 0], distance=4.0, azimuth=20.0, elevation=10.0)
    bufs = []
    for draw_ground, draw_shadows in ((kernel("draw_ground", mode), kernel("draw_shadows", mode)),
                                      (reference.draw_ground, reference.draw_shadows)):
        c = np.zeros((32, 48, 3), np.uint8)
        d = np.zeros((32, 48), np.float32)
        hit = np.zeros((32, 48, 2))
        draw_ground(*ground_args(cam), c, d, hit)
        before = c.copy()
        pts = np.array([[0.0, -0.95, 0.0], [0.5, -0.5, 0.3], [np.nan, 0, 0], [0.0, 5.0, 0.0]])
        rect = no_rect()
        draw_shadows(pts, -1.0, 0.4, 1.0, 0.6, cam.screen, hit, c, rect)
        bufs.append((c, d, hit, before, rect))
    (c1, d1, h1, b1, rect1), (c2, d2, h2, b2, rect2) = bufs
    np.testing.assert_array_equal(rect1, rect2)
    rows, cols = np.nonzero((c1 != b1).any(axis=2))
    assert rect1[0] <= rows.min() and rows.max() <= rect1[1] and rect1[2] <= cols.min() and cols.max() <= rect1[3]
    np.testing.assert_array_equal(b1, b2)
    np.testing.assert_array_equal(c1, c2)
    np.testing.assert_array_equal(d1, d2)
    np.testing.assert_array_equal(h1, h2)
    assert (c1 < b1).any()  # the shadows darkened something
    assert np.isnan(h1[0, 0]).all() and np.isfinite(h1[-1, 24]).all()  # sky at the top, ground below


@pytest.mark.parametrize("mode", KERNEL_MODES)
@pytest.mark.parametrize("factor", [2, 3])
def test_downsample_matches_the_reference(mode, factor):
    src = np.random.default_rng(factor).integers(0, 256, (6 * factor, 5 * factor, 3)).astype(np.uint8)
    a, b = np.zeros((6, 5, 3), np.uint8), np.zeros((6, 5, 3), np.uint8)
    everything = np.array([0, 5, 0, 4])
    kernel("downsample", mode)(src, factor, a, everything)
    reference.downsample(src, factor, b, everything)
    np.testing.assert_array_equal(a, b)
    part = np.array([1, 3, 2, 9])  # clipped to the image
    a2, b2 = np.zeros_like(a), np.zeros_like(b)
    kernel("downsample", mode)(src, factor, a2, part)
    reference.downsample(src, factor, b2, part)
    np.testing.assert_array_equal(a2, b2)
    np.testing.assert_array_equal(a2[1:4, 2:], a[1:4, 2:])
    assert not a2[0].any() and not a2[:, :2].any()
    assert a[0, 0, 0] == int(src[:factor, :factor, 0].astype(int).sum() / factor ** 2 + 0.5)


# --------------------------------------------------------------------------- scene

def test_zero_length_bones_are_skipped():
    from formats.model import Joint, Skeleton

    sk = Skeleton((Joint("Hips", -1, (0, 0, 0)), Joint("LHipJoint", 0, (0, 0, 0)),
                   Joint("LeftUpLeg", 1, (0.1, -0.1, 0))))
    fig = Figure.for_skeleton(sk, 1.0)
    assert fig.bones.tolist() == [[2, 1]]


def test_coincident_bones_are_drawn_once_in_the_centre_colour():
    from formats.model import Joint, Skeleton

    sk = Skeleton((Joint("Chest", -1, (0, 0, 0)), Joint("LeftCollar", 0, (0, 19, 0)),
                   Joint("RightCollar", 0, (0, 19, 0)), Joint("Neck", 0, (0, 19, 0)),
                   Joint("LeftShoulder", 1, (6.5, 0, 0))))
    fig = Figure.for_skeleton(sk, 30.0)
    assert fig.bones.tolist() == [[3, 0], [4, 1]]


def test_posed_capsules_lie_around_their_bones():
    sk = tpose_skeleton()
    from hal.kinematics.reference import forward

    pos = forward(sk, np.zeros((1, sk.channel_count)))[0]
    fig = Figure.for_skeleton(sk, 2.0)
    v, n = fig.pose(pos)
    vc = len(fig.meshes.capsule_t)
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    for b, (child, parent) in enumerate(fig.bones):
        p0, p1 = pos[parent], pos[child]
        pts = v[b * vc:(b + 1) * vc]
        # distance of each vertex to the segment: at most the bone radius, at least the tapered one
        t = np.clip((pts - p0) @ (p1 - p0) / np.dot(p1 - p0, p1 - p0), 0, 1)
        dist = np.linalg.norm(pts - (p0 + t[:, None] * (p1 - p0)), axis=1)
        assert dist.max() == pytest.approx(fig.bone_radius, rel=1e-6)
        assert dist.min() >= fig.bone_radius * (1 - fig.taper) - 1e-9
    spheres = v[len(fig.bones) * vc:].reshape(len(sk), -1, 3)
    assert np.allclose(np.linalg.norm(spheres - pos[:, None], axis=2), fig.joint_radius)


def test_unit_meshes_are_closed_and_outward():
    import trimesh

    m = UnitMeshes.make()
    for verts, faces in ((m.capsule_offset + np.c_[0 * m.capsule_t, 0 * m.capsule_t, m.capsule_t - 0.5],
                          m.capsule_faces), (m.sphere, m.sphere_faces)):
        mesh = trimesh.Trimesh(verts, faces, process=False)
        assert mesh.is_watertight and mesh.volume > 0


# --------------------------------------------------------------------------- whole frames

def tpose_renderer(width=96, height=54, backend=None, ssaa=1):
    from hal.kinematics.reference import forward

    sk = tpose_skeleton()
    ch = np.zeros((1, sk.channel_count))
    ch[0, 1] = 0.9
    pos = forward(sk, ch)
    fr = Framing.of(pos)
    cam = camera_for(fr, width, height, azimuth=0.0, elevation=10.0)
    fig = Figure.for_skeleton(sk, fr.scale)
    return Renderer(fig, cam, fr, ssaa=ssaa, backend=backend), pos[0], sk


def test_a_whole_frame_is_the_same_with_the_kernels_and_the_reference():
    for ssaa in (1, 2):
        a, pos, _ = tpose_renderer(48, 28, ssaa=ssaa)
        b, _, _ = tpose_renderer(48, 28, backend=reference, ssaa=ssaa)
        np.testing.assert_array_equal(a.render(pos), b.render(pos))


def test_redrawing_only_what_changed_gives_the_same_frames_as_drawing_all():
    """Buffers handed round (as to the encoder) are restored only where the last frame drew."""
    from hal.kinematics.reference import forward
    from tests.support.streams import swing_motion

    m = swing_motion(8)
    pos = forward(m.skeleton, m.channels)
    for ssaa in (1, 2):
        fr = Framing.of(pos)
        cam = camera_for(fr, 64, 36)
        fig = Figure.for_skeleton(m.skeleton, fr.scale)
        pooled = Renderer(fig, cam, fr, ssaa=ssaa)
        pool = [np.zeros((36, 64, 3), np.uint8) for _ in range(3)]
        for i, p in enumerate(pos):
            fresh_frame = Renderer(fig, camera_for(fr, 64, 36), fr, ssaa=ssaa).render(p)
            buf = pool[i % 3]
            pooled.render(p, buf)
            np.testing.assert_array_equal(buf, fresh_frame)
            again = pool[(i + 1) % 3]
            pooled.duplicate(buf, again)
            np.testing.assert_array_equal(again, fresh_frame)


def test_rendering_is_deterministic():
    r, pos, _ = tpose_renderer()
    first = r.render(pos).copy()
    np.testing.assert_array_equal(r.render(pos), first)
    r2, _, _ = tpose_renderer()
    np.testing.assert_array_equal(r2.render(pos), first)


def test_golden_tpose_still_and_where_its_bones_are():
    import imageio.v3 as iio

    r, pos, sk = tpose_renderer()
    img = r.render(pos)
    if os.environ.get("MOCAPCTL_REGEN_GOLDEN") == "1":
        GOLDEN.parent.mkdir(exist_ok=True)
        iio.imwrite(GOLDEN, img)
    golden = iio.imread(GOLDEN)
    # the same code must give the same pixels (a little slack for another LLVM's rounding)
    same = (golden == img).all(axis=2)
    assert same.mean() > 0.995
    # ... and the pixels must be where the camera puts the bones, not only the same as last time
    background = r.bg_color
    for child, parent in r.figure.bones:
        mid = (pos[child] + pos[parent]) / 2
        x, y, _ = r.camera.project(mid)
        col, row = int(x), int(y)
        assert (img[row, col] != background[row, col]).any(), sk.names[child]
        rgb = img[row, col].astype(int)
        side = r.figure.sides[child]
        if side == LEFT:
            assert rgb[2] > rgb[0], sk.names[child]  # blue
        elif side == RIGHT:
            assert rgb[0] > rgb[2], sk.names[child]  # red
    # seen from the front (+Z), the figure's left arm is on the right of the image
    lx = r.camera.project(pos[sk.index("LeftHand")])[0]
    rx = r.camera.project(pos[sk.index("RightHand")])[0]
    assert lx > 48 > rx
    # the far corners show only sky and ground
    for row, col in ((0, 0), (0, 95), (53, 0), (53, 95)):
        assert (img[row, col] == background[row, col]).all()
    assert (img[0, 0] == np.round(r.style.background * 255)).all()


# --------------------------------------------------------------------------- resampling

def test_resampling_picks_the_nearest_frames():
    r = FramePicker(120.0, 30.0)
    assert [r.repeats(i) for i in range(9)] == [1, 0, 0, 0, 1, 0, 0, 0, 1]
    r = FramePicker(30.0, 60.0)
    assert [r.repeats(i) for i in range(3)] == [2, 2, 2]


@settings(max_examples=60, deadline=None)
@given(st.floats(1.0, 240.0), st.floats(1.0, 240.0), st.integers(0, 400))
def test_output_count_is_what_streaming_repeats_make(in_rate, out_rate, frames):
    r = FramePicker(in_rate, out_rate)
    streamed = sum(r.repeats(i) for i in range(frames))
    assert FramePicker(in_rate, out_rate).output_count(frames) == streamed
    if frames:
        assert streamed >= 1
