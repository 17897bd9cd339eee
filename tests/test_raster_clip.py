"""Near-plane clipping: geometry that passes behind the camera is cut at the near plane,
not dropped, so a camera close to (or inside) the figure still draws what is in front of
it; the kernel and the numpy reference agree bit for bit."""

from __future__ import annotations

import types

import numpy as np
import pytest

from mocapctl.raster import kernels, reference
from mocapctl.raster.renderer import Framing, Renderer, camera_for
from mocapctl.raster.scene import Figure
from tests.support.streams import tpose_skeleton


def _buffers(faces: int):
    return (np.zeros((4 * faces, 3)), np.zeros((4 * faces, 3)), np.zeros((2 * faces, 3), np.int64),
            np.zeros((2 * faces, 3)))


@pytest.mark.parametrize("seed", range(5))
def test_clip_kernel_matches_the_reference(seed):
    rng = np.random.default_rng(seed)
    fr = Framing(np.zeros(3), 1.0, 1.0, -1.0)
    cam = camera_for(fr, 64, 36, distance=0.5)
    vertices = rng.normal(size=(60, 3)) * 0.8  # around the camera: many triangles cross its near plane
    normals = rng.normal(size=(60, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    faces = rng.integers(0, 60, size=(80, 3)).astype(np.int64)
    rgb = rng.random((80, 3))
    got = []
    for mod in (kernels, reference):
        bufs = _buffers(len(faces))
        n = mod.clip_near(vertices, normals, faces, rgb, cam.screen, cam.near, *bufs)
        got.append((n, *bufs))
    assert got[0][0] > 0
    for a, b in zip(got[0], got[1]):
        np.testing.assert_array_equal(a, b)
    n, screen, _, out_faces, _ = got[0]
    used = np.unique(out_faces[:n])
    assert np.isfinite(screen[used]).all() and (screen[used, 2] >= 0.0).all()


def _inside_renderer(backend, clip=True):
    from hal.kinematics.reference import forward

    sk = tpose_skeleton()
    pos = forward(sk, np.zeros((1, sk.channel_count)))[0]
    fr = Framing.of(pos[None])
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    # the camera inside the figure's bounding box, above the hips, looking down past the legs
    framing = Framing(pos[sk.names.index("Hips")].copy(), fr.radius, fr.scale, fr.ground_y)
    cam = camera_for(framing, 96, 54, azimuth=90.0, elevation=60.0, distance=0.3 * fr.scale)
    assert ((cam.eye > lo) & (cam.eye < hi)).all()
    k = backend
    if not clip:
        k = types.SimpleNamespace(**{n: getattr(backend, n) for n in dir(backend) if not n.startswith("__")})
        k.clip_near = lambda *a: 0  # noqa: ARG005 - yesterday's renderer: crossing triangles dropped
    fig = Figure.for_skeleton(sk, fr.scale)
    return Renderer(fig, cam, framing, backend=k), pos


def test_a_camera_inside_the_figure_draws_the_parts_in_front_of_it():
    a, pos = _inside_renderer(kernels)
    b, _ = _inside_renderer(reference)
    clipped = a.render(pos)
    np.testing.assert_array_equal(clipped, b.render(pos))
    c, _ = _inside_renderer(kernels, clip=False)
    dropped = c.render(pos)
    background = a.bg_out
    drawn = (clipped != background).any(axis=2).sum()
    before = (dropped != background).any(axis=2).sum()
    assert drawn > before, f"clipping drew {drawn} figure pixels, dropping {before}"
    assert drawn - before > 500, "the bones passing the near plane are drawn (cut), not lost"
