"""``mocapctl resample``: change the frame rate."""

from __future__ import annotations

import click

from mocapctl.commands.filter_options import run_filter, stream_io


class RateType(click.ParamType):
    """A positive rate: ``60``, ``29.97``, ``30000/1001``, ``1/0.0083333``."""

    name = "FPS"

    def convert(self, value, param, ctx):
        if isinstance(value, (int, float)):
            rate = float(value)
        else:
            try:
                num, _, den = str(value).partition("/")
                rate = float(num) / float(den) if den else float(num)
            except (ValueError, ZeroDivisionError):
                self.fail(f"{value!r} is not a frame rate (examples: 60, 29.97, 30000/1001)", param, ctx)
        if not rate > 0 or rate == float("inf"):
            self.fail(f"the frame rate must be positive, got {value}", param, ctx)
        return rate


@click.command("resample")
@stream_io
@click.option("--fps", type=RateType(), required=True, help="Output frame rate (60, 29.97, 30000/1001).")
def resample(input, output, force, batch, fps):
    """Resample a stream to FPS frames per second, any ratio.

    Positions (channels and world positions) are interpolated linearly,
    rotations by quaternion slerp, written back as Euler angles in each
    joint's own channel order and continuous from frame to frame. Output
    frame k is at time k/FPS; input frames are taken at index/rate (the
    header's). A marker missing on either side of an output frame is
    missing in it. The header's frame_rate and frame_count are updated.

    Latency: 1 input frame (only neighbouring frames are kept).
    """

    def make(header):
        from mocapctl.filters.resample import Resample

        return Resample(header, fps)

    run_filter(input, output, force, batch, make)
