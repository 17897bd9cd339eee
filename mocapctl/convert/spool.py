"""The converted chunks of a marker take held on disk until the take's end: what lets a text
output with ``AUTO`` decimals be written after one read of the input.

A text writer's default decimals come from the whole take's figure size
(``formats._text.figure_size``: frames sampled across all of it), and the header
holds the frame count; both are known only at the end of the input. Rather than
read the input a second time to size the figure, :class:`Spool` keeps each
converted chunk's positions (and times) as raw float64 in an anonymous temporary
file (bounded memory, whatever the take's length) and gives them back, chunk for
chunk as they came, once the count and the size are known: the writer then writes
the bytes the whole take would give.
"""

from __future__ import annotations

import tempfile
from dataclasses import replace

import numpy as np

from formats._text import figure_size_chunks


class Spool:
    """``add(take)`` each converted MarkerTake chunk, then :attr:`frames`, :meth:`size` and
    :meth:`chunks` (the same chunks, in order); use as a context manager (the file goes)."""

    def __init__(self):
        self._fp = tempfile.TemporaryFile()
        self._parts: list = []  # (chunk without its arrays, positions' shape, has times)
        self.frames = 0

    def add(self, take) -> None:
        positions = np.ascontiguousarray(take.positions, dtype=np.float64)
        self._fp.write(positions.tobytes())
        times = None if take.times is None else np.ascontiguousarray(take.times, dtype=np.float64)
        if times is not None:
            self._fp.write(times.tobytes())
        self._parts.append((replace(take, positions=positions[:0], times=None), positions.shape, times is not None))
        self.frames += len(positions)

    def _arrays(self):
        self._fp.seek(0)
        for stub, shape, timed in self._parts:
            positions = np.frombuffer(self._fp.read(8 * int(np.prod(shape))), dtype=np.float64).reshape(shape)
            times = np.frombuffer(self._fp.read(8 * shape[0]), dtype=np.float64) if timed else None
            yield stub, positions, times

    def size(self) -> float:
        """The figure size of the whole take (``formats._text.figure_size``), one more read of the spool."""
        return figure_size_chunks((positions for _, positions, _ in self._arrays()), self.frames)

    def chunks(self):
        """The chunks given to :meth:`add`, in order, each as it was."""
        for stub, positions, times in self._arrays():
            yield replace(stub, positions=positions.copy(), times=None if times is None else times.copy())

    def close(self) -> None:
        self._fp.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
