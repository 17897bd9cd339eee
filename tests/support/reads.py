"""Counting what a piece of code reads from given files, in-process: every ``open`` of them
(``builtins.open``, which every reader uses) hands out a file whose reads are added up."""

from __future__ import annotations

import builtins
import contextlib
import os


class _Counted:
    """A binary file whose reads add their bytes to ``tally[path]``; all else is the file's."""

    def __init__(self, fp, tally: dict, path: str):
        self._fp, self._tally, self._path = fp, tally, path

    def _add(self, data):
        self._tally[self._path] += len(data)
        return data

    def read(self, *args):
        return self._add(self._fp.read(*args))

    def read1(self, *args):
        return self._add(self._fp.read1(*args))

    def readline(self, *args):
        return self._add(self._fp.readline(*args))

    def readlines(self, *args):
        lines = self._fp.readlines(*args)
        self._tally[self._path] += sum(map(len, lines))
        return lines

    def readinto(self, buf):
        n = self._fp.readinto(buf)
        self._tally[self._path] += n or 0
        return n

    readinto1 = readinto

    def __iter__(self):
        return iter(self.readline, b"")

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._fp.close()
        return False

    def __getattr__(self, name):
        return getattr(self._fp, name)


@contextlib.contextmanager
def counting(monkeypatch, *paths):
    """``with counting(monkeypatch, a, b) as tally:`` ... ``tally[a]`` is the bytes read from ``a``
    (and ``tally["opens"][a]`` how many times it was opened) inside the block."""
    real = builtins.open
    watched = {os.path.realpath(p) for p in paths}
    tally: dict = {p: 0 for p in watched}
    tally["opens"] = {p: 0 for p in watched}

    def counted_open(file, mode="r", *args, **kwargs):
        fp = real(file, mode, *args, **kwargs)
        if isinstance(file, (str, bytes, os.PathLike)) and "b" in mode and "r" in mode:
            path = os.path.realpath(os.fsdecode(file))
            if path in watched:
                tally["opens"][path] += 1
                return _Counted(fp, tally, path)
        return fp

    monkeypatch.setattr(builtins, "open", counted_open)
    try:
        yield _Tally(tally)
    finally:
        monkeypatch.setattr(builtins, "open", real)


class _Tally:
    def __init__(self, tally: dict):
        self._tally = tally

    def read(self, path) -> int:
        """Bytes read from ``path``."""
        return self._tally[os.path.realpath(path)]

    def opens(self, path) -> int:
        return self._tally["opens"][os.path.realpath(path)]

    def ratio(self, *paths) -> float:
        """Bytes read from ``paths`` over their size."""
        return sum(self.read(p) for p in paths) / sum(os.path.getsize(p) for p in paths)
