"""A format made for the tests of ``formats.reader.Format``: what a new format is, at its least.

A ``.toy`` file is one line ``toy RATE``, then a line ``x y z`` per frame (one marker).
:class:`Toy` defines ``read`` and nothing else: ``formats.File`` derives the header, the
chunks, the reader and the frame count from it. :class:`ToyWithHeader` also reads its
header alone (``toy RATE FRAMES``), and counts the whole reads it makes.
"""

from __future__ import annotations

import numpy as np

from formats.model import MarkerTake
from formats.reader import Format
from formats.registry import FileFormat


def _parse(path) -> tuple[float, np.ndarray]:
    with open(path, encoding="utf-8") as fp:
        head = fp.readline().split()
        rows = [[float(v) for v in line.split()] for line in fp if line.strip()]
    return float(head[1]), np.array(rows, dtype=np.float64).reshape(-1, 1, 3)


class Toy(Format):
    def read(self) -> MarkerTake:
        rate, positions = _parse(self.source)
        return MarkerTake(positions, rate, ["M"], "m")


class ToyWithHeader(Toy):
    whole_reads = 0

    def read(self) -> MarkerTake:
        type(self).whole_reads += 1
        return super().read()

    def read_header(self):
        with open(self.source, encoding="utf-8") as fp:
            _, rate, frames = fp.readline().split()
        return MarkerTake(np.empty((0, 1, 3)), float(rate), ["M"], "m").header().replace(frame_count=int(frames))


#: the one registry line each needs
TOY = FileFormat("toy", (".toy",), "tests.support.toy_format:Toy", "markers", description="a test's format")
TOY_WITH_HEADER = FileFormat("toyh", (".toyh",), "tests.support.toy_format:ToyWithHeader", "markers")


def write_toy(path, frames: int, rate: float = 10.0) -> None:
    lines = [f"toy {rate:g} {frames}"] + [f"{i} {i + 0.5} {-i}" for i in range(frames)]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
