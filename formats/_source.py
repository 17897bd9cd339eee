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


@contextlib.contextmanager
def text_target(target):
    """``(text file, name or None)`` to write to: a path (opened UTF-8, ``\n`` line ends),
    a text file object, or a binary one (wrapped, and detached again afterwards)."""
    if isinstance(target, (str, os.PathLike)):
        with open(target, "w", encoding="utf-8", newline="\n") as fp:
            yield fp, os.fspath(target)
    elif isinstance(target, io.TextIOBase):
        yield target, None
    else:
        text = io.TextIOWrapper(target, encoding="utf-8", newline="\n", write_through=True)
        try:
            yield text, None
            text.flush()
        finally:
            text.detach()


def marker_table(take, target) -> tuple:
    """``(positions (F, M, 3) float64, names)`` of a MarkerTake about to be written.

    Names default to ``M1``, ``M2``, …; a wrong shape or name count is a
    FormatError naming ``target``.
    """
    import numpy as np

    from formats.errors import FormatError

    pos = np.asarray(take.positions, dtype=np.float64)
    if pos.ndim != 3 or pos.shape[2] != 3:
        raise FormatError(f"positions must be (frames, markers, 3), not {pos.shape}", target_name(target))
    markers = pos.shape[1]
    names = list(take.names) if take.names else [f"M{i + 1}" for i in range(markers)]
    if len(names) != markers:
        raise FormatError(f"{len(names)} names for {markers} markers", target_name(target))
    return pos, names
