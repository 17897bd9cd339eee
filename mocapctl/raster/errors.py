"""The one error type of the renderer; the CLI edge reports it in one line, exit 2."""

from __future__ import annotations


class RenderError(ValueError):
    """The input cannot be rendered as asked (no frames, no positions, bad frame number...)."""

    exit_code = 2
