"""A ``mocapctl batch`` running in the background, for tests that act on it while it runs
(a signal, a worker killed): every wait bounded, the process group killed on the way out."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import time
from pathlib import Path
from typing import Callable, Iterator

from tests.support.cli import checkout_env, mocapctl_argv


def wait_until(condition: Callable[[], object], seconds: float, what: str, proc=None):
    """``condition()``'s first true value, polled every 20 ms for at most ``seconds``
    (AssertionError naming ``what`` otherwise, or as soon as ``proc`` has ended)."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"the batch ended (exit {proc.returncode}) before {what}")
        time.sleep(0.02)
    raise AssertionError(f"not within {seconds:g} s: {what}")


def temporaries(folder: Path) -> list[Path]:
    """The ``.mocapctl-*`` temporaries in ``folder``."""
    return sorted(p for p in folder.iterdir() if p.name.startswith(".mocapctl-")) if folder.exists() else []


@contextlib.contextmanager
def batch_in_background(*args: str) -> Iterator[subprocess.Popen]:
    """``mocapctl ARGS`` in its own session (stderr piped); killed with its workers if still
    running when the block ends."""
    proc = subprocess.Popen(mocapctl_argv(*args), env=checkout_env(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, start_new_session=True)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate(timeout=30)


def worker_processes(pid: int) -> list:
    """The local Dask cluster's worker processes of the batch ``pid`` (psutil processes):
    its children that multiprocessing spawned."""
    import psutil

    return [c for c in psutil.Process(pid).children() if "spawn_main" in " ".join(c.cmdline())]


def connect_client(address: str, security=None, timeout: float = 5):
    """``distributed.Client(address)`` as an outsider tries it. One that fails is marked
    closed: Dask's ``__del__`` of a half-made Client would otherwise stop its event loop from
    inside a garbage collection, which can hang the test process."""
    import distributed

    client = distributed.Client.__new__(distributed.Client)
    try:
        client.__init__(address, security=security, timeout=timeout, set_as_default=False)
    except BaseException:
        client.status = "closed"
        raise
    return client
