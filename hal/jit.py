"""The one numba decorator every kernel module uses (after quaternionic's ``utilities.jit``).

``jit`` is ``numba.njit(cache=True, ...)``; with ``MOCAPCTL_NO_JIT=1`` it
returns the plain Python function, so tests can run every kernel both
compiled and interpreted. Importing this module imports numba: only kernel
modules do, and only commands that need them import those.
"""

from __future__ import annotations

import os

DISABLED = os.environ.get("MOCAPCTL_NO_JIT") == "1"


def jit(*args, **options):
    """``@jit`` or ``@jit(parallel=True, ...)``: numba.njit with ``cache=True``."""
    options.setdefault("cache", True)

    def wrap(fn):
        if DISABLED:
            return fn
        import numba

        return numba.njit(**options)(fn)

    if args and callable(args[0]):
        return wrap(args[0])
    return wrap
