"""``mocapctl render``: draw a take into a video, GIF, PNG(s) or a mesh, with no GPU and no display."""

from __future__ import annotations

import os
import sys

import click

from formats.conventions import AXES as _AXES  # light: no numpy
from mocapctl import signals

NAMED_COLOURS = {"white": "ffffff", "black": "000000", "grey": "808080", "gray": "808080",
                 "light": "e8eaf0", "dark": "22252b"}


def _size(ctx, param, value):
    try:
        w, h = (int(v) for v in value.lower().split("x"))
    except ValueError:
        raise click.BadParameter(f"{value!r} is not WIDTHxHEIGHT (e.g. 1280x720)") from None
    if w < 2 or h < 2 or w % 2 or h % 2:
        raise click.BadParameter(f"{value!r}: width and height must be even numbers >= 2 "
                                 "(H.264 in yuv420p needs even sizes)")
    if w > 8192 or h > 8192:  # H.264's largest level is 8192x4320; 100000x100000 was a MemoryError
        raise click.BadParameter(f"{value!r}: width and height must be at most 8192")
    return w, h


def _hierarchy(ctx, param, value):
    """``--hierarchy``: a file (stdin is the take's); a missing one is ``formats.open``'s
    one-line "no such file", as a missing INPUT is."""
    if value == "-":
        raise click.BadParameter("stdin is for the take; give the hierarchy as a file")
    return value


def _colour(ctx, param, value):
    if value is None:
        return None
    hexa = NAMED_COLOURS.get(value.lower(), value).lstrip("#")
    if len(hexa) != 6 or any(c not in "0123456789abcdefABCDEF" for c in hexa):
        raise click.BadParameter(f"{value!r} is not a colour (#rrggbb or one of {', '.join(NAMED_COLOURS)})")
    return tuple(int(hexa[i:i + 2], 16) / 255.0 for i in (0, 2, 4))


class _Progress:
    """``frame 120/300`` on stderr, redrawn in place; only for a terminal."""

    def __init__(self):
        import time

        self._time = time.monotonic
        self._last = 0.0

    def __call__(self, done, total):
        now = self._time()
        if now - self._last < 0.2 and done != total:
            return
        self._last = now
        text = f"render: frame {done}" + (f"/{total}" if total else "")
        sys.stderr.write("\r" + text)
        sys.stderr.flush()

    @property
    def shown(self) -> bool:
        return self._last > 0.0

    def finish(self):
        if self.shown:
            sys.stderr.write("\n")


@click.command("render")
@click.argument("input", default="-", metavar="[INPUT]")
@click.option("-o", "--output", "output", required=True, metavar="OUT",
              help="OUT.mp4 (H.264), OUT.gif, OUT.png (one frame), a folder (PNG per frame), "
                   "or OUT.glb/.obj/.ply (the posed figure of one frame as a mesh).")
@click.option("--frame", type=click.IntRange(min=0), default=0, show_default=True,
              help="The frame for a .png still or a mesh.")
@click.option("--size", default="640x360", show_default=True, callback=_size, help="WIDTHxHEIGHT, even numbers.")
@click.option("--fps", type=click.FloatRange(min=0, min_open=True), default=None,
              help="Output frame rate (default: the take's; GIF at most 25). Frames are picked "
                   "nearest in time: repeated or dropped.")
@click.option("--azimuth", type=float, default=30.0, show_default=True,
              help="Degrees about the vertical, from +Z towards +X.")
@click.option("--elevation", type=float, default=15.0, show_default=True, help="Degrees above the ground.")
@click.option("--distance", type=click.FloatRange(min=0, min_open=True), default=None,
              help="Camera distance in the take's units (default: fit the take).")
@click.option("--camera", "camera", type=click.Choice(["auto", "fixed", "follow"]), default="auto",
              show_default=True,
              help="fixed: frame the whole take; follow: frame the figure and keep it centred; "
                   "auto: follow when the take's path is much wider than the figure.")
@click.option("--ssaa", type=click.IntRange(1, 4), default=1, show_default=True,
              help="Supersampling anti-aliasing: draw at N times the size and downsample.")
@click.option("--background", callback=_colour, default=None, help="Background colour, #rrggbb.")
@click.option("--up", type=click.Choice(_AXES), default=None,
              help="The take's up axis (x, y, z, -x, -y, -z). Default: what its header says (BVH, "
                   "ASF: y; C3D: POINT:Y_SCREEN), else the axis the figure is tallest along (a "
                   "note on stderr says which).")
@click.option("--hierarchy", metavar="FILE", callback=_hierarchy, default=None,
              help="Any file or stream with a skeleton (BVH, ASF, a stream...) whose joints give "
                   "bones between markers (marker i = joint i).")
@click.option("-f", "--force", is_flag=True, help="Replace OUT if it exists.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
def render(input, output, frame, size, fps, azimuth, elevation, distance, camera, ssaa, background,
           up, hierarchy, force, quiet):
    """Render a take offscreen: a stream (stdin or a .ndjson file) or any motion or marker
    file (.bvh, .asf?motion=take.amc, .aoa, .trc, .c3d, .csv).

    \b
      mocapctl capture --device synth:walk | mocapctl render -o walk.mp4
      mocapctl render data/walk.bvh -o walk.png --frame 30 --size 1280x720 --ssaa 2
      mocapctl render 'subject.asf?motion=take.amc' -o take.mp4

    Bones are tapered capsules and joints spheres, left side blue, right
    side red, on a checkered ground with soft contact shadows; the camera
    frames the whole take (a stream: its first second). A take without
    positions goes through forward kinematics first.

    Memory stays flat however long the take: a stream is drawn as it comes,
    a BVH, C3D, TRC, AOA or CSV file is read a block at a time in two passes
    (one to frame the camera, one to draw; a CSV in three: it does not say
    its frame count); ASF/AMC files are read whole.
    """
    from mocapctl.raster import job
    from mocapctl.raster.renderer import Style

    kind = job.output_kind(output)
    parent = os.path.dirname(os.path.abspath(output.rstrip("/") or output))
    if not os.path.isdir(parent):
        raise click.BadParameter(f"{output}: the folder {parent} does not exist", param_hint="-o/--output")
    if not os.access(parent, os.W_OK):
        raise click.BadParameter(f"{output}: the folder {parent} is not writable", param_hint="-o/--output")

    style = Style()
    if background is not None:
        import numpy as np

        style.background = np.array(background)
    show = not quiet and sys.stderr.isatty() and kind not in ("png", "mesh")
    progress = _Progress() if show else None
    opts = job.Options(width=size[0], height=size[1], fps=fps, azimuth=azimuth, elevation=elevation,
                       distance=distance, camera=camera, ssaa=ssaa, frame=frame, style=style,
                       progress=progress, check=signals.check, up=up,
                       note=lambda line: click.echo(f"mocapctl render: {line}", err=True))
    try:
        job.render(input, output, opts, hierarchy, force)
    finally:
        if progress is not None:
            progress.finish()
