"""The render job: a take -> frames -> a sink (a video, a GIF, PNGs, a still or a mesh).

:func:`render` is what ``mocapctl render`` runs: it opens any input
``formats.open`` reads (:func:`mocapctl.raster.takes.from_file`), frames the
take, and draws it into the output that the name asks for
(:func:`output_kind`), written atomically through :mod:`mocapctl.files`. The
pieces are usable alone: :func:`renderer_for` and :func:`render_frames` (what
the benchmark times), :func:`render_still`, :func:`posed_mesh`, and the
:class:`FramePicker` that picks source frames for the output rate (nearest in time:
not the ``resample`` filter's interpolation).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

import formats
from mocapctl.raster import takes
from mocapctl.raster.camera import Camera, fill_at, follows
from mocapctl.raster.errors import RenderError
from mocapctl.raster.renderer import Renderer, Style, camera_for

OUTPUT_KINDS = {".mp4": "mp4", ".gif": "gif", ".png": "png", ".glb": "mesh", ".obj": "mesh", ".ply": "mesh"}
GIF_MAX_FPS = 25.0  # GIF delays are whole centiseconds and browsers slow down anything under 2


def output_kind(path: str) -> str:
    """``mp4``, ``gif``, ``png`` (a still), ``folder`` (PNG sequence) or ``mesh`` from the output name.

    A name ending in ``/``, an existing folder or a name without extension is a folder.
    """
    p = str(path)
    if p.endswith(("/", os.sep)) or os.path.isdir(p):
        return "folder"
    ext = os.path.splitext(p)[1].lower()
    if not ext:
        return "folder"
    try:
        return OUTPUT_KINDS[ext]
    except KeyError:
        known = ", ".join(OUTPUT_KINDS)
        raise RenderError(f"{p}: cannot render to {ext!r} files (known: {known}, or a folder for PNGs)") \
            from None


@dataclass
class Options:
    width: int = 640
    height: int = 360
    fps: float | None = None  # None: the take's rate (GIF: at most GIF_MAX_FPS)
    azimuth: float = 30.0
    elevation: float = 15.0
    distance: float | None = None
    camera: str = "auto"  # camera.CAMERA_MODES: "auto" follows a take that travels, "follow", "fixed"
    ssaa: int = 1
    frame: int = 0
    style: Style = field(default_factory=Style)
    progress: object = None  # callable(done, total | None) or None
    up: str | None = None  # the take's up axis (render --up); None: its header's, else from the data
    note: object = None  # callable(line) for notes (the up axis guessed) or None
    check: object = None  # callable() once per output frame; raises to stop (the CLI: signals.check)


class FramePicker:
    """The source frame each output frame shows, from ``in_rate`` to ``out_rate``.

    Output frame k (at time k / out_rate) shows the source frame nearest in
    time, the earlier one on a tie: ``ceil(k * in_rate / out_rate - 0.5)``.
    Frames are repeated when the output rate is higher and dropped when lower.
    ``repeats(i)``, called for i = 0, 1, 2 ... in order, says how many output
    frames source frame i becomes.
    """

    def __init__(self, in_rate: float, out_rate: float):
        if not (in_rate > 0 and out_rate > 0):
            raise RenderError(f"frame rates must be positive (got {in_rate} -> {out_rate})")
        self.ratio = in_rate / out_rate
        self.k = 0

    def source_of(self, k: int) -> int:
        return max(0, int(math.ceil(k * self.ratio - 0.5)))

    def repeats(self, i: int) -> int:
        n = 0
        while self.source_of(self.k) == i:
            self.k += 1
            n += 1
        return n

    def output_count(self, frames: int) -> int:
        """How many output frames ``frames`` source frames make."""
        if frames <= 0:
            return 0
        # largest k with source_of(k) <= frames - 1, plus one
        k = int(math.floor((frames - 0.5) / self.ratio)) + 2
        while k > 0 and self.source_of(k - 1) > frames - 1:
            k -= 1
        return k


# --------------------------------------------------------------------------- the job, whole

def render(input, output: str, opts: Options, hierarchy=None, force: bool = False) -> None:
    """Render the take at ``input`` (``-``, a stream file or any file ``formats.open`` reads,
    ``subject.asf?motion=take.amc`` too) into ``output``, atomically.

    ``hierarchy``: a path (any file or stream with a skeleton) whose joints give
    bones between markers (marker i = joint i).
    """
    kind = output_kind(output)
    skeleton = formats.read_hierarchy(hierarchy) if hierarchy is not None else None
    with formats.open(input) as f:
        take = takes.from_file(f, skeleton, opts.up, opts.note)
        write(take, output, kind, opts, force, inputs=f.paths + (formats.input_paths(hierarchy) if hierarchy else []))


def write(take, output: str, kind: str, opts: Options, force: bool = False, inputs=()) -> None:
    """Draw ``take`` into ``output`` as ``kind`` (:func:`output_kind`): kept only when complete;
    never one of ``inputs``."""
    from mocapctl import files
    from mocapctl.raster import writers

    if kind == "png":
        image = render_still(take, opts)
        with files.atomic_path(output, force, inputs=inputs) as tmp:
            writers.write_png(tmp, image)
        return
    if kind == "mesh":
        mesh = posed_mesh(take, opts.frame)
        with files.atomic_path(output, force, inputs=inputs) as tmp:
            mesh.export(tmp, file_type=os.path.splitext(output)[1].lstrip(".").lower())
        return
    fps = opts.fps
    if fps is None:
        fps = min(take.frame_rate, GIF_MAX_FPS) if kind == "gif" else take.frame_rate
    shape = (opts.height, opts.width, 3)
    renderer = renderer_for(take, opts)
    if kind == "folder":
        with files.atomic_dir(output, force) as tmp:
            with writers.EncoderThread(writers.PngSequenceWriter(tmp), shape) as sink:
                render_frames(take, renderer, opts, sink, fps)
        return
    samples = palette_samples(take, renderer) if kind == "gif" else None
    with files.atomic_path(output, force, inputs=inputs) as tmp:
        if kind == "gif":
            writer = writers.GifWriter(tmp, fps, (opts.width, opts.height), samples)
        else:
            writer = writers.VideoWriter(tmp, fps, kind, size=(opts.width, opts.height))
        with writers.EncoderThread(writer, shape) as sink:
            render_frames(take, renderer, opts, sink, fps)


# --------------------------------------------------------------------------- its steps

def figure_for(take, scale: float, camera: Camera | None = None, ssaa: int = 1, meshes=None):
    """The figure of ``take``: ``meshes`` (``scene.UnitMeshes``) given, else with a camera, as
    fine as the figure's size on screen needs (None: the default)."""
    from mocapctl.raster.scene import Figure, UnitMeshes, links_of

    if meshes is None and camera is not None:
        # pixels per unit of length at the target's distance
        px = camera.height * ssaa / 2.0 / math.tan(math.radians(camera.fovy) / 2.0) / camera.distance
        meshes = UnitMeshes.for_pixels(0.02 * scale * px, 0.014 * scale * px)
    if take.markers:
        return Figure.for_markers(take.count, take.names, take.hierarchy, scale,
                                  links_of(True, take.hierarchy, take.survey.link_frames, scale), meshes=meshes)
    return Figure.for_skeleton(take.hierarchy, scale, meshes=meshes)


def _centroid(pos: np.ndarray):
    ok = np.isfinite(pos).all(axis=1)
    return pos[ok].mean(axis=0) if ok.any() else None


def _pick_frame(take, n: int) -> np.ndarray:
    seen = 0
    for chunk in take.chunks():
        if n < seen + len(chunk):
            return chunk[n - seen]
        seen += len(chunk)
    raise RenderError(f"{take.source}: --frame {n} is past the end of the take ({seen} frames)")


def following(framing, mode: str, width: int, height: int, azimuth: float = 30.0,
              elevation: float = 15.0) -> bool:
    """Whether ``--camera mode`` follows the figure of a take framed so (``camera.follows``:
    for ``auto``, how big the figure is in the still view of the whole take, and followed)."""
    fills = ()
    if mode == "auto":
        fills = tuple(fill_at(framing.height or 0.0, c.distance, c.fovy) for c in (
            camera_for(f, width, height, azimuth, elevation) for f in (framing, framing.around(framing.center))))
    return follows(mode, *fills)


def _setup(take, opts: Options, first=None):
    """``(framing, camera, follow)``: where ``opts.camera`` aims at ``take`` (at its frame
    ``first``, default its first) and whether it follows the figure."""
    framing = take.survey.framing()
    follow = following(framing, opts.camera, opts.width, opts.height, opts.azimuth, opts.elevation)
    if follow:
        c = _centroid(take.head[0] if first is None else first)
        center = framing.center.copy() if c is None else np.array([c[0], framing.center[1], c[2]])
        framing = framing.around(center)
    cam = camera_for(framing, opts.width, opts.height, opts.azimuth, opts.elevation, opts.distance)
    return framing, cam, follow


def render_still(take, opts: Options):
    """One frame (``opts.frame``) as an ``(H, W, 3)`` image."""
    pos = _pick_frame(take, opts.frame)
    framing, cam, _ = _setup(take, opts, pos)
    figure = figure_for(take, framing.scale, cam, opts.ssaa)
    return Renderer(figure, cam, framing, opts.ssaa, opts.style).render(pos)


def posed_mesh(take, frame: int):
    """The figure of one frame as a trimesh mesh (world coordinates, the take's units)."""
    from mocapctl.raster.scene import UnitMeshes

    fine = UnitMeshes.make((16, 8), 2)  # a mesh file is looked at closely
    figure = figure_for(take, take.survey.framing().scale, meshes=fine)
    return figure.trimesh(_pick_frame(take, frame))


def palette_samples(take, renderer: Renderer) -> list[np.ndarray]:
    """The survey's palette frames (``PALETTE_SAMPLES``, evenly spread over a file, over the
    first second of a stream), rendered: what a GIF's one palette is made from."""
    return [renderer.render(p) for p in take.survey.palette_frames]


def renderer_for(take, opts: Options) -> Renderer:
    """The renderer of a whole take: camera framed, meshes made, buffers allocated.

    Made before the output is opened, so that nothing slow or failing happens
    with a temporary file open (and because ``import trimesh`` swallows a
    KeyboardInterrupt raised while it imports: a Ctrl-C then must not be lost
    in the middle of writing).
    """
    framing, cam, follow = _setup(take, opts)
    return Renderer(figure_for(take, framing.scale, cam, opts.ssaa), cam, framing, opts.ssaa, opts.style,
                    following=follow)


def render_frames(take, renderer: Renderer, opts: Options, sink, fps: float) -> int:
    """Draw every output frame of ``take`` at ``fps`` into ``sink`` (an EncoderThread); returns the count.

    Streams through the take chunk by chunk: memory does not grow with its length.
    """
    framing = renderer.framing
    picker = FramePicker(take.frame_rate, fps)
    total = picker.output_count(take.frame_count) if take.frame_count is not None else None
    follow = renderer.following
    alpha = 1.0 - math.exp(-1.0 / (take.frame_rate * 0.4))  # --camera follow: smooth over ~0.4 s
    target = framing.center.copy()
    i = written = 0
    for chunk in take.chunks():
        for pos in chunk:
            n = picker.repeats(i)
            i += 1
            if follow:
                c = _centroid(pos)
                if c is not None:
                    target[0] += alpha * (c[0] - target[0])
                    target[2] += alpha * (c[2] - target[2])
            if n == 0:
                continue
            if follow:
                renderer.follow(target)
            buf = sink.buffer()
            renderer.render(pos, buf)
            sink.submit(buf)
            for _ in range(n - 1):
                again = sink.buffer()
                renderer.duplicate(buf, again)
                sink.submit(again)
            written += n
            if opts.progress is not None:
                opts.progress(written, total)
            if opts.check is not None:
                opts.check()
    return written
