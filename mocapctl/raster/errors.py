"""The one error type of the renderer; the CLI edge reports it in one line, exit 2."""

from __future__ import annotations


class RenderError(ValueError):
    """The input cannot be rendered as asked (no frames, no positions, bad frame number...)."""

    exit_code = 2


class EncoderError(RenderError):
    """The encoder failed, or what it wrote is not the video asked for: a failure at run
    time (a full disk, a broken ffmpeg), exit 1. Nothing is published."""

    exit_code = 1
