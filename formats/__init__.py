"""The data layer: file formats, the frame stream, the take model and the maths every layer shares.

Knows files and numbers, nothing of devices or the CLI; imports nothing from
``hal`` or ``mocapctl``. ``formats.open(path)`` is the one way into any file
or stream (``formats.registry``); ``model`` holds the take (``Header``,
``Motion``, ``MarkerTake``, ``Skeleton``); one module per format (``bvh``,
``aoa``, ``trc``, ``c3d``, ``csv``, ``asf_amc``, and the ``stream`` package);
what the layers above share: ``rotations``, ``units``, ``conventions``, ``jit``.
This package's import stays light: modules load when first used.
"""

from formats.errors import FormatError, MissingLibraryError, TruncatedFileError

__all__ = ["FormatError", "MissingLibraryError", "TruncatedFileError", "input_paths", "open", "read_hierarchy"]


def __getattr__(name):
    if name in ("input_paths", "open", "read_hierarchy"):
        from formats import registry

        return getattr(registry, name)
    raise AttributeError(f"module 'formats' has no attribute {name!r}")
