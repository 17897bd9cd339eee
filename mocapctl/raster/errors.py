"""The errors of the renderer, in the ``mocapctl.errors`` tree; the CLI edge reports them in one line."""

from __future__ import annotations

from mocapctl.errors import MocapctlError


class RenderError(MocapctlError, ValueError):
    """The input cannot be rendered as asked (no frames, no positions, bad frame number...)."""

    exit_code = 2


class EncoderError(RenderError):
    """The encoder failed, or what it wrote is not the video asked for: a failure at run
    time (a full disk, a broken ffmpeg), exit 1. Nothing is published."""

    exit_code = 1
