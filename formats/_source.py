"""Opening what a reader is given (a path or a binary file object) and naming it in errors."""

from __future__ import annotations

import contextlib
import io
import os


def source_name(source, name: str | None = None) -> str:
    """What error messages call ``source``: ``name`` if given, else its path or ``<input>``."""
    if name:
        return name
    if isinstance(source, (str, os.PathLike)):
        return os.fspath(source)
    return str(getattr(source, "name", None) or "<input>")


def read_bytes(source) -> bytes:
    """All bytes of a path or of a binary file object (read from its current position)."""
    if isinstance(source, (str, os.PathLike)):
        with open(source, "rb") as fp:
            return fp.read()
    data = source.read()
    if isinstance(data, str):
        data = data.encode("utf-8")
    return bytes(data)


def open_binary(source):
    """``(binary file object, close_it)`` for a path or a (binary or text) file object."""
    if isinstance(source, (str, os.PathLike)):
        return open(source, "rb"), True
    if isinstance(source, io.TextIOBase):
        return io.BytesIO(source.read().encode("utf-8")), True
    return source, False


def target_name(target) -> str:
    """What a writer's error messages call ``target``."""
    return source_name(target)


@contextlib.contextmanager
def open_target(target):
    """A binary file to write to: ``target`` itself if it is a file object, else the opened path."""
    if isinstance(target, (str, os.PathLike)):
        with open(target, "wb") as fp:
            yield fp
    else:
        yield target
