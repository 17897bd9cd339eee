"""A small disk for a test: a tmpfs mounted on a folder of its own (needs the right to mount)."""

from __future__ import annotations

import contextlib
import subprocess


@contextlib.contextmanager
def small_disk(folder, size: str = "120k"):
    """Mount a tmpfs of ``size`` on ``folder`` (made here) for the ``with`` block; skips the test
    where mounting is not allowed. Unmounted (lazily) on the way out, whatever happened."""
    import pytest

    folder.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
                       capture_output=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.decode().strip()[:80]}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], capture_output=True)
