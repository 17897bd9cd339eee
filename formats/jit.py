"""The one numba decorator every kernel module uses (after quaternionic's ``utilities.jit``).

``jit`` is ``numba.njit(cache=True, ...)``; with ``MOCAPCTL_NO_JIT=1`` it
returns the plain Python function, so tests can run every kernel both
compiled and interpreted. Importing this module imports numba: only kernel
modules do, and only commands that need them import those.

Where the compiled code is cached (numba's own rules, checked in
tests/test_numba_cache.py): ``$NUMBA_CACHE_DIR`` if set; else ``__pycache__``
beside the kernel's source when that is writable (a checkout, a user's pip
install); else the user-wide ``$XDG_CACHE_HOME/numba`` (``~/.cache/numba``)
— the case of a read-only system install. When none of these is writable
numba refuses ``cache=True`` outright; then ``jit`` caches in a private
``<tempdir>/mocapctl-numba-<uid>`` (mode 0700, owned by us, else no cache).
"""

from __future__ import annotations

import os

DISABLED = os.environ.get("MOCAPCTL_NO_JIT") == "1"


def _private_cache_dir() -> str | None:
    """``<tempdir>/mocapctl-numba-<uid>``, created 0700; None unless it is ours alone."""
    import tempfile

    uid = os.getuid() if hasattr(os, "getuid") else 0
    path = os.path.join(tempfile.gettempdir(), f"mocapctl-numba-{uid}")
    try:
        os.makedirs(path, mode=0o700, exist_ok=True)
        st = os.stat(path)
    except OSError:
        return None
    if hasattr(os, "getuid") and (st.st_uid != uid or st.st_mode & 0o022):
        return None  # someone else's directory: never load cached code from it
    return path


def _njit(fn, options):
    import numba

    try:
        return numba.njit(**options)(fn)
    except RuntimeError as e:  # "cannot cache function ...: no locator available"
        if not options.get("cache") or "locator" not in str(e):
            raise
    from numba.core import config

    path = _private_cache_dir()
    if path is None:
        return numba.njit(**{**options, "cache": False})(fn)
    saved = config.CACHE_DIR
    config.CACHE_DIR = path  # read once, when the function's cache locator is chosen
    try:
        return numba.njit(**options)(fn)
    finally:
        config.CACHE_DIR = saved


def jit(*args, **options):
    """``@jit`` or ``@jit(parallel=True, ...)``: numba.njit with ``cache=True``."""
    options.setdefault("cache", True)

    def wrap(fn):
        if DISABLED:
            return fn
        return _njit(fn, options)

    if args and callable(args[0]):
        return wrap(args[0])
    return wrap
