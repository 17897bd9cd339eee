"""Helpers for the hardening tests: the real CLI edge (``mocapctl.cli.main``) in this process.

A subprocess costs an interpreter start and the numpy/numba imports (seconds
on a loaded machine); ``main`` in-process runs the same error handling, exit
codes and one-line messages in milliseconds. Tests that need real signals or
real pipes still use subprocesses (tests/test_signals.py).
"""

from __future__ import annotations

import io
import signal
import sys
from dataclasses import dataclass


@dataclass
class Result:
    returncode: int
    stdout: bytes
    stderr: bytes


class _Std:
    """A stand-in for sys.stdin / sys.stdout with a binary ``buffer``."""

    def __init__(self, data: bytes = b""):
        self.buffer = io.BytesIO(data)
        self._text = io.TextIOWrapper(self.buffer, encoding="utf-8", write_through=True)

    def write(self, s):
        return self._text.write(s)

    def flush(self):
        self._text.flush()

    def isatty(self):
        return False

    def fileno(self):
        raise io.UnsupportedOperation("no descriptor")


def main_cli(*args: str, input: bytes = b"") -> Result:
    """``mocapctl ARGS`` through ``mocapctl.cli.main`` in this process, stdin ``input``."""
    from mocapctl.cli import main

    stdin, stdout, stderr = _Std(input), _Std(), _Std()
    saved = sys.stdin, sys.stdout, sys.stderr
    sigterm = signal.getsignal(signal.SIGTERM)
    sys.stdin, sys.stdout, sys.stderr = stdin, stdout, stderr
    try:
        try:
            main(list(args))
            code = 0
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    finally:
        sys.stdin, sys.stdout, sys.stderr = saved
        signal.signal(signal.SIGTERM, sigterm)
    return Result(code, stdout.buffer.getvalue(), stderr.buffer.getvalue())
