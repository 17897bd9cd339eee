"""From positions to pixels: framing a take, the camera that frames it, and a frame
renderer owning its buffers (the whole rendering API; ``job`` drives it over a take).

``Renderer.render(positions, out)`` draws one frame into ``out`` (``(H, W, 3)``
uint8): the background (ground plane and sky, computed once per camera
position), contact shadows, then the posed figure's triangles; with
``ssaa=N`` everything is drawn at N× the size and box-downsampled. All
buffers are allocated once, in ``__init__``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from mocapctl.raster.camera import Camera, fit_box_distance, fit_distance, normalize
from mocapctl.raster.errors import RenderError


def _rgb(values) -> np.ndarray:
    return np.asarray(values, dtype=np.float64)


@dataclass
class Style:
    """Colours (linear 0..1 RGB) and light."""

    background: np.ndarray = field(default_factory=lambda: _rgb([0.91, 0.92, 0.94]))
    ground0: np.ndarray = field(default_factory=lambda: _rgb([0.80, 0.81, 0.83]))
    ground1: np.ndarray = field(default_factory=lambda: _rgb([0.71, 0.72, 0.75]))
    ambient: float = 0.35
    shadow_strength: float = 0.5


@dataclass
class Framing:
    """Where a take is: what the camera aims at and how big things are.

    ``center`` and ``radius``: the bounding sphere of everything framed;
    ``scale``: the size of the figure itself (the largest bounding-box
    diagonal of a single frame), which sets sphere, bone, checker and shadow
    sizes; ``ground_y``: the lowest point (minus a joint radius); ``lo``, ``hi``:
    the box of everything framed (None: only the sphere is known, as for
    ``--camera follow``), which the camera fits tighter than the sphere; ``height``: the
    figure's typical height (the median over frames; None: not known).
    """

    center: np.ndarray
    radius: float
    scale: float
    ground_y: float
    lo: np.ndarray | None = None
    hi: np.ndarray | None = None
    height: float | None = None

    @classmethod
    def of(cls, positions: np.ndarray) -> "Framing":
        """Frame ``(F, J, 3)`` positions (NaN allowed): a :class:`~mocapctl.raster.survey.Survey`
        of them, which frames a take fed a chunk at a time the same way."""
        from mocapctl.raster.survey import Survey

        p = np.asarray(positions, dtype=np.float64)
        return Survey.of([p], len(p)).framing()

    @classmethod
    def of_bounds(cls, lo, hi, scale: float, height: float | None = None) -> "Framing":
        """The framing of points within ``lo``..``hi`` (per axis) of a figure of size ``scale``
        (and ``height`` tall)."""
        ground = float(lo[1]) - 0.022 * scale
        hi_g = np.array(hi, dtype=np.float64)
        lo_g = np.array(lo, dtype=np.float64)
        lo_g[1] = ground
        center = (lo_g + hi_g) / 2.0
        radius = max(float(np.linalg.norm(hi_g - lo_g)) / 2.0, 0.25 * scale)
        if radius > float(np.linalg.norm(hi_g - lo_g)) / 2.0:  # a speck: framed by its sphere
            return cls(center, radius, scale, ground, height=height)
        return cls(center, radius, scale, ground, lo_g, hi_g, height)

    def around(self, center) -> "Framing":
        """The same sizes, centred elsewhere: the framing of ``--camera follow`` (the figure, not the path)."""
        return Framing(np.asarray(center, dtype=np.float64), 0.6 * self.scale, self.scale, self.ground_y,
                       height=self.height)


def camera_for(framing: Framing, width: int, height: int, azimuth: float = 30.0, elevation: float = 15.0,
               distance: float | None = None, fovy: float = 40.0) -> Camera:
    """An orbit camera aimed at ``framing``'s centre; ``distance`` None: as near as it can be
    with its bounding sphere or its box (every corner) in the picture."""
    if distance is None:
        distance = fit_distance(framing.radius, fovy, width / height)
        if framing.lo is not None:
            distance = min(distance, fit_box_distance(framing.lo, framing.hi, framing.center, azimuth,
                                                      elevation, fovy, width / height))
    elif not distance > 0:
        raise RenderError(f"camera distance must be positive, got {distance}")
    return Camera(width, height, framing.center, distance, azimuth, elevation, fovy)


class Renderer:
    """Draws frames of one figure through one camera into preallocated buffers.

    Only what changed is redrawn: the kernels report the rectangle they drew
    in, and the next frame restores just that rectangle from the background
    (per output buffer, so a pool of buffers handed round an encoder works).
    Pass the same few ``out`` buffers again and again, and copy a frame with
    :meth:`duplicate`, not by hand (the renderer must know what a buffer holds).
    """

    def __init__(self, figure, camera: Camera, framing: Framing, ssaa: int = 1,
                 style: Style | None = None, backend=None, following: bool = False):
        if backend is None:
            from mocapctl.raster import kernels as backend
        self.k = backend
        self.figure = figure
        self.style = style or Style()
        self.ssaa = int(ssaa)
        if self.ssaa < 1:
            raise RenderError("--ssaa must be 1 or more")
        self.out_camera = camera
        self.camera = camera.scaled(self.ssaa) if self.ssaa > 1 else camera
        self.framing = framing
        self.following = following  # the camera follows the figure (--camera follow, or auto's choice)
        h, w = self.camera.height, self.camera.width
        self.color = np.empty((h, w, 3), np.uint8)  # drawn at ssaa x the size (ssaa > 1 only)
        self.depth = np.empty((h, w), np.float32)
        self.bg_color = np.empty((h, w, 3), np.uint8)
        self.bg_depth = np.empty((h, w), np.float32)
        self.bg_out = np.empty((camera.height, camera.width, 3), np.uint8)  # the background at output size
        self.hit = np.empty((h, w, 2), np.float64)
        self.vertices = np.empty((figure.vertex_count, 3))
        self.normals = np.empty((figure.vertex_count, 3))
        self.screen = np.empty((figure.vertex_count, 3))
        self.rect = np.empty(4, np.int64)
        faces = len(figure.faces)  # what crosses the near plane, clipped (up to two triangles each)
        self.clip_screen = np.empty((4 * faces, 3))
        self.clip_normals = np.empty((4 * faces, 3))
        self.clip_faces = np.empty((2 * faces, 3), np.int64)
        self.clip_rgb = np.empty((2 * faces, 3))
        self.scale = framing.scale
        self.checker = _nice_step(0.25 * framing.scale)
        self.shadow_radius = 0.07 * framing.scale
        self.shadow_height = 0.35 * framing.scale
        self._background()

    def _background(self) -> None:
        cam, s, fr = self.camera, self.style, self.framing
        fade0 = max(fr.radius * 1.2, 1.5 * fr.scale)
        self.k.draw_ground(np.linalg.inv(cam.viewproj), cam.viewproj, cam.eye, fr.ground_y,
                           float(cam.target[0]), float(cam.target[2]), self.checker,
                           fade0, fade0 * 2.0, s.ground0, s.ground1, s.background,
                           self.bg_color, self.bg_depth, self.hit)
        if self.ssaa > 1:
            self.k.downsample(self.bg_color, self.ssaa, self.bg_out, self._full(self.bg_out))
        else:
            np.copyto(self.bg_out, self.bg_color)
        np.copyto(self.depth, self.bg_depth)
        np.copyto(self.color, self.bg_color)
        self._private_dirty = self._empty()  # what of self.depth / self.color differs from the background
        self._dirty: dict = {}  # id(out) -> (out, rect of out that differs from the background)
        # the light comes from above, over the camera's left shoulder
        back = normalize(cam.eye - cam.target)
        side = np.cross([0.0, 1.0, 0.0], back)
        side = side / np.linalg.norm(side) if np.linalg.norm(side) > 1e-9 else np.zeros(3)
        self.light = normalize(back + np.array([0.0, 1.2, 0.0]) - 0.5 * side)

    @staticmethod
    def _full(img) -> np.ndarray:
        return np.array([0, img.shape[0] - 1, 0, img.shape[1] - 1], np.int64)

    def _empty(self) -> np.ndarray:
        h, w = self.depth.shape
        return np.array([h, -1, w, -1], np.int64)

    @staticmethod
    def _restore(dst, src, rect) -> None:
        r0, r1, c0, c1 = (int(v) for v in rect)
        if r0 <= r1 and c0 <= c1:
            dst[r0:r1 + 1, c0:c1 + 1] = src[r0:r1 + 1, c0:c1 + 1]

    def _out_dirty(self, out) -> np.ndarray:
        entry = self._dirty.get(id(out))
        if entry is not None and entry[0] is out:
            return entry[1]
        return self._full(out)  # a buffer never seen: all of it may differ

    def _remember(self, out, rect) -> None:
        if len(self._dirty) > 32 and id(out) not in self._dirty:
            self._dirty.clear()  # many one-off buffers: forget them (they only cost a full copy)
        self._dirty[id(out)] = (out, rect.copy())

    def follow(self, center) -> None:
        """Move the camera (keeping its direction and distance) to aim at ``center``."""
        c = np.asarray(center, dtype=np.float64)
        for cam in {id(self.camera): self.camera, id(self.out_camera): self.out_camera}.values():
            cam.target = c.copy()
            cam.update()
        self.framing = dataclasses.replace(self.framing, center=c)
        self._background()

    def duplicate(self, src: np.ndarray, dst: np.ndarray) -> None:
        """Copy a rendered frame into another buffer (a repeated frame)."""
        np.copyto(dst, src)
        self._remember(dst, self._out_dirty(src))

    def render(self, positions: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Draw one frame of ``(count, 3)`` positions into ``out`` (or a new array)."""
        if out is None:
            out = np.empty((self.out_camera.height, self.out_camera.width, 3), np.uint8)
        f = self.ssaa
        target = out if f == 1 else self.color
        # back to the background where the last frame (in this buffer) drew
        self._restore(self.depth, self.bg_depth, self._private_dirty)
        if f == 1:
            self._restore(out, self.bg_color, self._out_dirty(out))
        else:
            self._restore(self.color, self.bg_color, self._private_dirty)
            self._restore(out, self.bg_out, self._out_dirty(out))
        rect = self.rect
        rect[:] = self._empty()
        pos = np.ascontiguousarray(positions, dtype=np.float64)
        k, cam = self.k, self.camera
        k.draw_shadows(pos, self.framing.ground_y, self.shadow_radius, self.shadow_height,
                       self.style.shadow_strength, cam.screen, self.hit, target, rect)
        v, n = self.figure.pose(pos, self.vertices, self.normals)
        k.project(v, cam.screen, cam.near, self.screen)
        k.draw_triangles(self.screen, n, self.figure.faces, self.figure.face_rgb, self.light,
                         self.style.ambient, target, self.depth, rect)
        clipped = k.clip_near(v, n, self.figure.faces, self.figure.face_rgb, cam.screen, cam.near,
                              self.clip_screen, self.clip_normals, self.clip_faces, self.clip_rgb)
        if clipped:
            k.draw_triangles(self.clip_screen, self.clip_normals, self.clip_faces[:clipped],
                             self.clip_rgb[:clipped], self.light, self.style.ambient, target, self.depth, rect)
        self._private_dirty = rect.copy()
        if f > 1:
            small = np.array([rect[0] // f, rect[1] // f, rect[2] // f, rect[3] // f], np.int64)
            if rect[0] > rect[1]:
                small = np.array([1, 0, 1, 0], np.int64)  # nothing drawn
            k.downsample(self.color, f, out, small)
            rect = small
        self._remember(out, rect)
        return out


def _nice_step(x: float) -> float:
    """1, 2 or 5 times a power of ten, near ``x`` (checker squares of a round size)."""
    if not x > 0:
        return 1.0
    e = math.floor(math.log10(x))
    for m in (1.0, 2.0, 5.0, 10.0):
        if m * 10 ** e >= x / 1.5:
            return m * 10 ** e
    return 10.0 ** (e + 1)
