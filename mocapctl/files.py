"""Where outputs go: ``-`` for stdout, files written atomically.

Every command that writes uses these (inputs are opened by ``formats.open``),
so that ``-`` means the same thing everywhere and no command leaves a
half-written file behind: outputs are written to a temporary file beside the
target and renamed into place only when complete.

What an output name may be:

* a new name, or an existing regular file (replaced only with ``force``);
* a symlink: it is followed, and its target replaced atomically (the link
  stays a link); a dangling symlink counts as an existing output;
* a character device, FIFO or socket (``/dev/null``, a named pipe), or a name
  under ``/dev/`` or ``/proc/`` (``/dev/stdout``, ``/dev/fd/3``): written in
  place, never renamed over, no ``force`` needed;
* never one of the command's inputs (``inputs``), even with ``force``.

The "exists, use --force" check holds at the moment of publishing: without
``force`` the temporary is renamed with ``renameat2(RENAME_NOREPLACE)`` where
the kernel has it, else hard-linked and unlinked, so an output another
command created meanwhile is never replaced (the error then names where this
command's output was kept). The file is fsynced before the rename, its
folder after.

Temporaries are named ``.mocapctl-*``; inside :func:`tagged_temporaries`
(``mocapctl batch``, for each take) ``.mocapctl-TAG-*``, so that whoever set
the tag can remove exactly those a killed process left
(:func:`remove_temporaries`), and a temporary that lost the race to its
output is removed, not kept.
"""

from __future__ import annotations

import contextlib
import contextvars
import errno
import os
import shutil
import stat
import sys
import tempfile
from typing import IO, Iterator

from formats.registry import is_std
from mocapctl.errors import MocapctlError

#: names written in place, whatever they resolve to (``/dev/stdout`` is a symlink to the terminal,
#: a pipe or the file the shell opened)
IN_PLACE_PREFIXES = ("/dev/", "/proc/")


class OutputExistsError(MocapctlError, FileExistsError):
    """An output file exists and ``--force`` was not given (exit 1)."""

    exit_code = 1


@contextlib.contextmanager
def output(path, force: bool = False, inputs=()) -> Iterator[IO[bytes]]:
    """Where a command writes: stdout for ``-``, a device or FIFO written in place, else a
    binary file written atomically (:func:`atomic_output`: kept only when the block
    succeeds; never one of ``inputs``)."""
    if is_std(path):
        yield sys.stdout.buffer
        return
    _refuse_inputs(os.fspath(path), inputs)
    check_stream_name(path)
    if written_in_place(path):
        with naming(os.fspath(path)):
            fp = open(path, "wb")
        try:
            try:
                yield fp
            except BaseException as e:
                _name_output(e, None, os.fspath(path))
                raise
        finally:
            with naming(os.fspath(path)):
                fp.close()  # what the block wrote is flushed here: /dev/full says ENOSPC now
    else:
        with atomic_output(path, force=force, inputs=inputs) as fp:
            yield fp


class OutputNameError(MocapctlError, ValueError):
    """A stream output named like a file of another format (``-o take.bvh``): usage, exit 2."""

    exit_code = 2


def check_stream_name(path) -> None:
    """Refuse to write a frame stream under a name whose extension says another format
    (``take.bvh`` holding NDJSON would mislead every later reader)."""
    from formats.registry import by_extension, is_stream_path

    if is_std(path) or is_stream_path(path) or written_in_place(path):
        return
    fmt = by_extension(path)
    if fmt is not None:
        raise OutputNameError(f"{os.fspath(path)}: this command writes a frame stream, and the name "
                              f"says {fmt.name}: name it .ndjson or .jsonl, or write the {fmt.name} "
                              f"with `... | mocapctl convert - {os.fspath(path)}`")


def same_file(a, b) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def file_key(path):
    """What ``path`` is, comparable across names: ``(device, inode)`` of the file it names
    (symlinks followed; a hard link is the same file), or, for a name that is no file yet,
    its real path (symlinked folders resolved, so two spellings of one future file are
    equal). Two keys are equal when writing one name would write the other."""
    path = os.fspath(path)
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return os.path.realpath(path)
    return (st.st_dev, st.st_ino)


def written_in_place(path) -> bool:
    """Whether ``path`` is written directly instead of replaced: a character or block device,
    FIFO or socket (symlinks followed), or a name under ``/dev/`` or ``/proc/``."""
    path = os.fspath(path)
    try:
        st = os.stat(path)
    except OSError:
        return False
    if stat.S_ISDIR(st.st_mode):
        return False
    return not stat.S_ISREG(st.st_mode) or os.path.abspath(path).startswith(IN_PLACE_PREFIXES)


_TAG: contextvars.ContextVar[str] = contextvars.ContextVar("mocapctl_temporary_tag", default="")


@contextlib.contextmanager
def tagged_temporaries(tag: str) -> Iterator[None]:
    """Inside (this thread), temporaries are named ``.mocapctl-TAG-*``; one that lost the
    race to its output (another command wrote it meanwhile) is removed, not kept."""
    token = _TAG.set(tag)
    try:
        yield
    finally:
        _TAG.reset(token)


def _temporary_prefix() -> str:
    tag = _TAG.get()
    return f".mocapctl-{tag}-" if tag else ".mocapctl-"


def temporary_folder(name: str) -> "tempfile.TemporaryDirectory":
    """A folder of a command's own in ``$TMPDIR`` (``mocapctl-NAME-*``: an encoder's log); inside
    :func:`tagged_temporaries` ``.mocapctl-TAG-NAME-*``, so that a take killed before it removed
    it has it removed by the batch (:func:`remove_temporaries` of ``$TMPDIR``)."""
    tag = _TAG.get()
    return tempfile.TemporaryDirectory(prefix=f".mocapctl-{tag}-{name}-" if tag else f"mocapctl-{name}-")


def remove_temporaries(folder: str, tag: str) -> list[str]:
    """Remove the temporaries (files and folders) named ``.mocapctl-TAG-*`` in ``folder``:
    what :func:`tagged_temporaries` ``(TAG)`` or ``(TAG-more)`` made there and a process
    killed before it could clean up left. Returns their paths."""
    prefix = f".mocapctl-{tag}-"
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        if entry.name.startswith(prefix):
            with contextlib.suppress(OSError):
                if entry.is_dir(follow_symlinks=False):
                    shutil.rmtree(entry.path)
                else:
                    os.unlink(entry.path)
                removed.append(entry.path)
    return removed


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


def _refuse_inputs(path: str, inputs) -> None:
    for src in inputs:
        if not is_std(src) and same_file(src, path):
            raise OutputExistsError(errno.EEXIST, "refusing to overwrite an input file", path)


def _target(path: str, force: bool) -> str:
    """The file to replace: ``path``, or the end of the symlinks it is (checked for existence)."""
    if os.path.islink(path):
        if not force and not os.path.exists(path):
            raise OutputExistsError(errno.EEXIST, "output exists as a dangling symlink "
                                    "(use --force to create its target)", path)
        return os.path.realpath(path)
    return path


@contextlib.contextmanager
def atomic_path(path, force: bool = False, suffix: str = "", inputs=()) -> Iterator[str]:
    """A temporary name beside ``path``, renamed to ``path`` when the block succeeds.

    For writers that want a file name (ffmpeg, trimesh); the temporary keeps
    ``path``'s extension (or ``suffix``) so such writers pick the right format.
    A device or FIFO (:func:`written_in_place`) gets the finished temporary's bytes
    copied into it. An error that names the temporary is made to name ``path``.
    """
    path = named = os.fspath(path)
    _refuse_inputs(path, inputs)
    in_place = written_in_place(path)
    if not in_place:
        if os.path.isdir(path):
            raise IsADirectoryError(errno.EISDIR, "output is a folder", path)
        path = _target(path, force)
        if os.path.lexists(path) and not force:
            raise OutputExistsError(errno.EEXIST, "output exists (use --force to replace it)", path)
    folder = tempfile.gettempdir() if in_place else os.path.dirname(os.path.abspath(path))
    tmp = _temporary(named, folder, suffix or os.path.splitext(path)[1])
    kept = False
    try:
        try:
            yield tmp
        except BaseException as e:
            _name_output(e, tmp, path)
            raise
        if in_place:
            with open(tmp, "rb") as src, naming(path):
                with open(path, "wb") as dst:
                    shutil.copyfileobj(src, dst, 1 << 20)
            os.unlink(tmp)
            return
        os.chmod(tmp, _new_file_mode(path))
        fsync(tmp)
        _refuse_inputs(path, inputs)
        try:
            publish(tmp, path, replace=force)
        except OutputExistsError as e:  # created while we wrote: keep both, say where ours is
            if _TAG.get():  # a batch's take: no temporary outlives its run
                raise OutputExistsError(errno.EEXIST, "output exists (another command wrote it while "
                                        "this one ran; use --force to replace)", path) from e
            kept = True
            raise OutputExistsError(errno.EEXIST, "output exists (another command wrote it while "
                                    f"this one ran; this output is kept as {tmp}; use --force to "
                                    "replace)", path) from e
        fsync_dir(os.path.dirname(os.path.abspath(path)))
    except BaseException:
        if not kept:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        raise


def _temporary(named: str, folder: str, suffix: str, make=tempfile.mkstemp) -> str:
    """A new temporary file (``make``: ``tempfile.mkdtemp`` for a folder) in ``folder``, for the
    output ``named``; an error names that output, not the temporary it could not make (a
    folder that does not exist: a typo, or a dangling symlink's target's)."""
    try:
        made = make(prefix=_temporary_prefix(), suffix=suffix, dir=folder)
    except FileNotFoundError:
        why = f"the folder {folder} does not exist"
        if os.path.islink(named):
            why = f"it links to {os.readlink(named)}, and {why}"
        raise FileNotFoundError(errno.ENOENT, why, named) from None
    except OSError as e:
        raise OSError(e.errno, f"cannot create a file in {folder}: {e.strerror}", named) from None
    if isinstance(made, tuple):
        os.close(made[0])
        return made[1]
    return made


@contextlib.contextmanager
def naming(path: str):
    """Writing to ``path`` itself: an OSError that names no file (ENOSPC from /dev/full,
    EPIPE from a FIFO, an fdopen's EINVAL) is made to name it."""
    try:
        yield
    except OSError as e:
        if e.filename is None:
            e.filename = path
        raise


def _name_output(exc: BaseException, tmp: str | None, path: str) -> None:
    """Make an error raised while writing ``tmp`` name ``path``, the output the user asked for."""
    if isinstance(exc, OSError):
        if exc.filename is None and exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
            exc.filename = path  # a write or flush names no file: it was the output's
            return
        name = exc.filename
        if tmp is not None and isinstance(name, (str, os.PathLike)):
            name = os.fspath(name)
            if name == tmp or name.startswith(tmp + os.sep):
                exc.filename = path + name[len(tmp):]
        return
    if tmp is None:
        return
    base, want = os.path.basename(tmp), os.path.basename(path)
    if getattr(exc, "path", None) == tmp:
        with contextlib.suppress(AttributeError):
            exc.path = path
    if any(isinstance(a, str) and base in a for a in exc.args):
        exc.args = tuple(a.replace(tmp, path).replace(base, want) if isinstance(a, str) else a
                         for a in exc.args)


def fsync(path: str) -> None:
    """Flush ``path``'s data to the disk (before it is renamed into place)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def fsync_dir(folder: str) -> None:
    """Flush a folder's entries (after a rename into it); a file system that cannot is left be."""
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError as e:
        if e.errno not in (errno.EINVAL, errno.ENOTSUP, errno.EBADF):
            raise
    finally:
        os.close(fd)


_RENAME_NOREPLACE = 1
_AT_FDCWD = -100


def _renameat2():
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return None
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int
    return fn


def publish(tmp: str, path: str, replace: bool = False) -> None:
    """Rename ``tmp`` to ``path``; unless ``replace``, never over a name that exists at that
    moment (:class:`OutputExistsError`): ``renameat2(RENAME_NOREPLACE)``, else a hard link
    and unlink; on a file system with neither, a check just before the rename."""
    if replace:
        os.replace(tmp, path)
        return
    fn = _renameat2()
    if fn is not None:
        import ctypes

        if fn(_AT_FDCWD, os.fsencode(tmp), _AT_FDCWD, os.fsencode(path), _RENAME_NOREPLACE) == 0:
            return
        err = ctypes.get_errno()
        if err == errno.EEXIST:
            raise OutputExistsError(err, "output exists", path)
        if err not in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EPERM):
            raise OSError(err, os.strerror(err), path)
    try:
        os.link(tmp, path)
    except FileExistsError:
        raise OutputExistsError(errno.EEXIST, "output exists", path) from None
    except OSError as e:
        if e.errno not in (errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EMLINK):
            raise
        if os.path.lexists(path):  # no way to be atomic here: the last check
            raise OutputExistsError(errno.EEXIST, "output exists", path) from None
        os.replace(tmp, path)
        return
    os.unlink(tmp)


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
    tmp = _temporary(path, os.path.dirname(os.path.abspath(path)), "", make=tempfile.mkdtemp)
    try:
        try:
            yield tmp
        except BaseException as e:
            _name_output(e, tmp, path)
            raise
        names = sorted(os.listdir(tmp))
        for name in names:
            fsync(os.path.join(tmp, name))
        if os.path.isdir(path) and not any(os.scandir(path)):
            os.rmdir(path)
        if os.path.isdir(path):
            for name in names:
                os.replace(os.path.join(tmp, name), os.path.join(path, name))
            os.rmdir(tmp)
            fsync_dir(path)
        else:
            os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp made it 0700
            fsync_dir(tmp)
            publish(tmp, path, replace=False)
        fsync_dir(os.path.dirname(os.path.abspath(path)))
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
