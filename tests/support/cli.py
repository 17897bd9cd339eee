"""Running mocapctl from a test: in this process through the real CLI edge, or as real processes.

``main_cli`` runs ``mocapctl.cli.main`` in this process. A subprocess costs an
interpreter start and the numpy/numba imports (seconds on a loaded machine);
``main`` in-process runs the same error handling, exit codes and one-line
messages in milliseconds. Tests that need real signals or real pipes start
real processes (``run_mocapctl``, ``run_shell``; tests/test_signals.py), which
import this checkout first.
"""

from __future__ import annotations

import io
import os
import signal
import subprocess
import sys
from dataclasses import dataclass

from tests.support.paths import ROOT


def mocapctl_argv(*args: str) -> list[str]:
    """argv that runs this checkout's mocapctl in a subprocess."""
    return [sys.executable, "-m", "mocapctl", *args]


def checkout_env() -> dict[str, str]:
    """This process's environment with the checkout first on PYTHONPATH."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def run_mocapctl(*args: str, input: bytes | None = None, timeout: float = 120, **kw):
    """``mocapctl ARGS`` as a real process, stdin ``input``: a ``CompletedProcess``."""
    return subprocess.run(mocapctl_argv(*args), input=input, capture_output=True,
                          timeout=timeout, env=checkout_env(), **kw)


def run_shell(command: str, timeout: float = 180, cwd=None):
    """A bash pipeline (with pipefail) in which ``mocapctl`` is this checkout's CLI."""
    prelude = f'mocapctl() {{ "{sys.executable}" -m mocapctl "$@"; }}\n'
    return subprocess.run(["bash", "-o", "pipefail", "-c", prelude + command],
                          capture_output=True, timeout=timeout, env=checkout_env(), cwd=cwd or ROOT)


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
