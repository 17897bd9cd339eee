"""Running mocapctl from a test: in this process through the real CLI edge, or as real processes.

``main_cli`` runs ``mocapctl.cli.main`` in this process. A subprocess costs an
interpreter start and the numpy/numba imports (seconds on a loaded machine);
``main`` in-process runs the same error handling, exit codes and one-line
messages in milliseconds (``main_pipe``: a pipeline of them). Tests that need real signals or real pipes start
real processes (``run_mocapctl``, ``run_shell``; tests/test_signals.py), which
import this checkout first.
"""

from __future__ import annotations

import contextlib
import io
import os
import signal
import subprocess
import sys
import time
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


def run_mocapctl(*args: str, input: bytes | None = None, timeout: float = 120, env_extra=None, **kw):
    """``mocapctl ARGS`` as a real process, stdin ``input`` (``env_extra``: variables to
    set): a ``CompletedProcess``."""
    return subprocess.run(mocapctl_argv(*args), input=input, capture_output=True,
                          timeout=timeout, env={**checkout_env(), **(env_extra or {})}, **kw)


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
    from mocapctl.signals import SIGNALS

    handlers = {s: signal.getsignal(s) for s in SIGNALS}
    sys.stdin, sys.stdout, sys.stderr = stdin, stdout, stderr
    try:
        try:
            main(list(args))
            code = 0
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    finally:
        sys.stdin, sys.stdout, sys.stderr = saved
        for s, h in handlers.items():
            signal.signal(s, h)
    return Result(code, stdout.buffer.getvalue(), stderr.buffer.getvalue())


def main_pipe(*commands: str, input: bytes = b"") -> Result:
    """``mocapctl A | mocapctl B | ...`` in this process: each of ``commands`` (the words after
    ``mocapctl``, split as a shell splits them) runs through :func:`main_cli`, its stdout the
    next one's stdin. As ``bash -o pipefail`` reports a pipeline: the status is the last
    non-zero one (0 when all succeed), stderr is all of theirs, stdout the last one's."""
    import shlex

    code, out, err = 0, input, b""
    for command in commands:
        done = main_cli(*shlex.split(command), input=out)
        code, out, err = done.returncode or code, done.stdout, err + done.stderr
    return Result(code, out, err)


class Started:
    """A bash pipeline running in its own process group, started by :func:`started`.

    ``line``: the first line it printed on stdout (e.g. a server's URL).
    After :meth:`interrupt` (or the ``with`` block): ``returncode``, bash's, which
    is the last command's, and ``stderr``, the whole pipeline's.
    """

    def __init__(self, process: subprocess.Popen, line: str):
        self.process = process
        self.line = line
        self.returncode: int | None = None
        self.stderr = b""

    def interrupt(self, signum: int = signal.SIGINT, timeout: float = 30) -> int:
        """Send ``signum`` to the whole pipeline (a terminal's Ctrl-C) and wait for it, bounded."""
        if self.process.poll() is None:
            os.killpg(self.process.pid, signum)
        try:
            self.stderr += self.process.communicate(timeout=timeout)[1]
        except subprocess.TimeoutExpired:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.stderr += self.process.communicate(timeout=10)[1]
            raise AssertionError(f"still running {timeout:g} s after signal {signum}: {self.stderr[-500:]!r}")
        self.returncode = self.process.returncode
        return self.returncode


@contextlib.contextmanager
def started(command: str, timeout: float = 90):
    """Run the bash pipeline ``command`` (``mocapctl`` is this checkout's CLI; ``exec
    "$MOCAPCTL_PYTHON" -m mocapctl ...`` runs one command in bash's place, so that
    ``returncode`` is its own even for a signal that kills bash) until its first stdout line; yield a :class:`Started`; at the end Ctrl-C the pipeline unless the block did
    (the group is killed if it does not stop). Every wait is bounded."""
    import select

    prelude = f'MOCAPCTL_PYTHON="{sys.executable}"\nmocapctl() {{ "$MOCAPCTL_PYTHON" -m mocapctl "$@"; }}\n'
    process = subprocess.Popen(["bash", "-c", prelude + command], stdin=subprocess.DEVNULL,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=checkout_env(),
                               cwd=ROOT, start_new_session=True)
    run = Started(process, "")
    done = False
    try:
        deadline = time.monotonic() + timeout
        line = b""
        while not line.endswith(b"\n"):
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([process.stdout], [], [], left)[0]:
                raise AssertionError(f"no line on stdout within {timeout:g} s from {command!r}")
            chunk = os.read(process.stdout.fileno(), 1)
            if not chunk:
                process.wait(timeout=10)
                raise AssertionError(f"{command!r} ended (status {process.returncode}) before printing a "
                                     f"line: {process.stderr.read()[-800:]!r}")
            line += chunk
        run.line = line.decode().strip()
        yield run
        done = True
    finally:
        if run.returncode is None:
            try:
                run.interrupt()
            except AssertionError:
                if done:  # else the block's own failure is the one to report
                    raise


def one_line(result) -> str:
    """The one line a failed command printed on stderr (asserting there is exactly one)."""
    lines = result.stderr.decode().splitlines()
    assert len(lines) == 1, lines
    return lines[0]
