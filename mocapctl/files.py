"""Where outputs go: ``-`` for stdout, files written atomically.

Every command that writes uses these (inputs are opened by ``formats.open``),
so that ``-`` means the same thing everywhere and no command leaves a
half-written file behind: outputs are written to a temporary file beside the
target and renamed into place only when complete.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import sys
import tempfile
from typing import IO, Iterator

from formats.registry import is_std


class OutputExistsError(FileExistsError):
    """An output file exists and ``--force`` was not given (exit 1)."""

    exit_code = 1


@contextlib.contextmanager
def output(path, force: bool = False, inputs=()) -> Iterator[IO[bytes]]:
    """Where a command writes: stdout for ``-``, else a binary file written atomically
    (:func:`atomic_output`: kept only when the block succeeds; never one of ``inputs``)."""
    if is_std(path):
        yield sys.stdout.buffer
    else:
        with atomic_output(path, force=force, inputs=inputs) as fp:
            yield fp


def same_file(a, b) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


@contextlib.contextmanager
def atomic_output(path, force: bool = False, mode: str = "wb", inputs=()) -> Iterator[IO]:
    """Write ``path`` through a temporary file renamed into place on success.

    On any exception (or Ctrl-C) the temporary file is removed and ``path``
    is untouched. ``inputs`` are paths the output must not overwrite.
    """
    text = {} if "b" in mode else {"encoding": "utf-8", "newline": ""}
    with atomic_path(path, force, suffix=".part", inputs=inputs) as tmp:
        with open(tmp, mode, **text) as fp:
            yield fp


@contextlib.contextmanager
def atomic_path(path, force: bool = False, suffix: str = "", inputs=()) -> Iterator[str]:
    """A temporary name beside ``path``, renamed to ``path`` when the block succeeds.

    For writers that want a file name (ffmpeg, trimesh); the temporary keeps
    ``path``'s extension (or ``suffix``) so such writers pick the right format.
    """
    path = os.fspath(path)
    for src in inputs:
        if not is_std(src) and same_file(src, path):
            raise OutputExistsError(17, "refusing to overwrite an input file", path)
    if os.path.exists(path) and not force:
        raise OutputExistsError(17, "output exists (use --force to replace it)", path)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".mocapctl-", suffix=suffix or os.path.splitext(path)[1], dir=folder)
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, _new_file_mode(path))
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask


def _new_file_mode(path: str) -> int:
    """The mode ``open(path, "w")`` would give: the replaced file's, else 0666 less the umask.

    (``mkstemp`` makes its file 0600, which a rename would otherwise keep.)
    """
    try:
        return os.stat(path).st_mode & 0o7777
    except OSError:
        return 0o666 & ~_umask()


@contextlib.contextmanager
def atomic_dir(path, force: bool = False) -> Iterator[str]:
    """A temporary folder beside ``path``, renamed to ``path`` when the block succeeds.

    For outputs made of many files (a PNG per frame). ``path`` may be an
    empty folder (replaced); a folder with files in it only with ``force``,
    and then the new files are moved into it, replacing those of the same
    name and leaving the others. On any exception the temporary folder goes.
    """
    path = os.fspath(path).rstrip("/" + os.sep) or os.sep
    if os.path.exists(path) and not os.path.isdir(path):
        raise OutputExistsError(17, "output exists and is not a folder", path)
    if os.path.isdir(path) and any(os.scandir(path)) and not force:
        raise OutputExistsError(17, "output folder is not empty (use --force to write into it)", path)
    tmp = tempfile.mkdtemp(prefix=".mocapctl-", dir=os.path.dirname(os.path.abspath(path)))
    try:
        yield tmp
        if os.path.isdir(path) and not any(os.scandir(path)):
            os.rmdir(path)
        if os.path.isdir(path):
            for name in sorted(os.listdir(tmp)):
                os.replace(os.path.join(tmp, name), os.path.join(path, name))
            os.rmdir(tmp)
        else:
            os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp made it 0700
            os.replace(tmp, path)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
