"""The error ``mocapctl serve`` raises for a bad endpoint or a failed session."""

from __future__ import annotations


class ServeError(Exception):
    """Bad usage of ``serve`` (exit 2), or a session that failed (``exit_code=1``)."""

    def __init__(self, message: str, exit_code: int = 2):
        super().__init__(message)
        self.exit_code = exit_code
