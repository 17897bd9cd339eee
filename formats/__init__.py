"""File readers and writers for motion-capture formats. Knows files, nothing of the CLI.

Modules: ``model`` (the in-memory containers every reader returns), ``bvh``,
``aoa`` and further formats, one module each. Import the one you need;
this package's import stays light.
"""

from formats.errors import FormatError

__all__ = ["FormatError"]
