"""GLB, binary glTF 2.0: the animated skeleton of :mod:`formats.gltf`, in one binary file."""

from __future__ import annotations

from formats.gltf import Gltf, write as write_gltf


def write(take, target) -> None:
    """Write ``take`` (a Motion) as GLB to ``target`` (a path or a binary file object)."""
    write_gltf(take, target, binary=True)


class Glb(Gltf):
    """A GLB file: read as :class:`formats.gltf.Gltf` reads one, written binary."""

    write = staticmethod(write)
