"""GLB, binary glTF 2.0: the animated skeleton of :mod:`formats.gltf`, in one binary file."""

from __future__ import annotations

from formats.gltf import companion_files, read, write as write_gltf  # noqa: F401 (the same for both)


def write(take, target) -> None:
    """Write ``take`` (a Motion) as GLB to ``target`` (a path or a binary file object)."""
    write_gltf(take, target, binary=True)
