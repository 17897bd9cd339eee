"""The manifest: one JSON object a line per take, what makes a batch resumable.

Each record::

    {"input": "cmu/01/01_01.bvh", "output": "out/01_01.trc", "size": 2391834,
     "mtime": 1765812345.123, "command": "convert", "options": ["--from-units", "cm"],
     "version": "0.1.0", "status": "done", "seconds": 0.093, "error": null,
     "finished": "2026-12-15T18:03:12Z"}

``status`` is ``done`` (this run made the output), ``skipped`` (a done take of
the same command line made it before, and it has not changed since: ``made``
holds when) or ``failed`` (``error`` holds the one-line message, ``code``
the exit code the single command would have had). ``size`` and ``mtime`` are
the output's, null when it was not written. Records are appended (and
flushed) as takes finish, so an interrupted run leaves a manifest that
resumes; at the end of a run the file is rewritten with the latest record of
each output only, in the order of the takes. A later record of an output
replaces an earlier one.

A run holds an exclusive ``flock`` on the manifest from before it reads it
until it has rewritten it (:meth:`Manifest.open`): a second run on the same
manifest stops at once (:class:`ManifestLockedError`, exit 1).

Reading is bounded: a line longer than :data:`LINE_LIMIT` is skipped without
being held. A torn last line (a run killed while appending) is ignored and
cut off before this run appends; any other line that is not a record
(damaged: bad UTF-8, not JSON, too long) is ignored with a note naming the
file and line, and is gone when the run rewrites the file.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import stat
import time
from dataclasses import dataclass, field

from formats.errors import quote
from mocapctl import __version__
from mocapctl.batch.errors import BatchError, BatchUsageError
from mocapctl.files import atomic_output, naming

NAME = "mocapctl-batch.jsonl"
STATUSES = ("done", "skipped", "failed")
#: the longest manifest line a reader takes, in bytes (a record is a few hundred; its notes
#: are cut to fit when it is written)
LINE_LIMIT = 1 << 20
NOTES_SHOWN = 5  # damaged lines named one by one; the rest counted
LOCK_TRIES = 20  # opens of a manifest that another run's rewrite replaced meanwhile


class ManifestLockedError(BatchError):
    """Another batch holds the manifest's lock (exit 1)."""


def default_path(folder: str) -> str:
    return os.path.join(folder, NAME)


def key(output: str) -> str:
    return os.path.abspath(output)


def _lines(fp):
    """(line number, the line's bytes or None when it is longer than LINE_LIMIT, the
    offset after it), holding at most LINE_LIMIT bytes."""
    number = 0
    while True:
        line = fp.readline(LINE_LIMIT + 1)
        if not line:
            return
        number += 1
        if len(line) > LINE_LIMIT and not line.endswith(b"\n"):
            while True:  # the rest of it, a piece at a time
                rest = fp.readline(1 << 16)
                if not rest or rest.endswith(b"\n"):
                    break
            yield number, None, fp.tell()
        else:
            yield number, line, fp.tell()


def _parse(line: bytes):
    """The record a line holds, or why it holds none."""
    try:
        rec = json.loads(line.decode("utf-8"))
    except UnicodeDecodeError:
        return None, "not UTF-8"
    except (ValueError, RecursionError):
        return None, "not JSON"
    if isinstance(rec, dict) and isinstance(rec.get("output"), str) and rec.get("status") in STATUSES:
        return rec, None
    return None, "not a record"


@dataclass
class Contents:
    records: dict                              # the latest record of each output (by absolute path)
    notes: list = field(default_factory=list)  # what was ignored, a line each
    torn: int | None = None                    # where a torn last line starts (to cut it off)
    unterminated: bool = False                 # the last line is a record without its newline


def read(path: str) -> Contents:
    """What the manifest at ``path`` holds (nothing when there is none)."""
    out = Contents({})
    try:
        fp = open(path, "rb")
    except FileNotFoundError:
        return out
    damaged = []
    with fp:
        start = 0
        for number, line, end in _lines(fp):
            rec, why = (None, f"longer than {LINE_LIMIT} bytes") if line is None else _parse(line)
            last = line is not None and not line.endswith(b"\n")  # only the last line can lack it
            if rec is not None:
                out.records[key(rec["output"])] = rec
                out.unterminated = last
            elif last:
                out.torn = start  # a run killed while appending: ignored, as promised
            elif line is not None and not line.strip():
                pass
            else:
                damaged.append(f"{path}:{number}: {why}")
            start = end
    out.notes = [f"{d}: ignored (the manifest is rewritten without it at the end of this run)"
                 for d in damaged[:NOTES_SHOWN]]
    if len(damaged) > NOTES_SHOWN:
        out.notes.append(f"{path}: {len(damaged) - NOTES_SHOWN} more damaged lines ignored")
    return out


def load(path: str) -> dict[str, dict]:
    """The latest record of each output (by absolute path); a line that is no record is
    ignored (:func:`read` says which)."""
    return read(path).records


def record(command: str, options: list[str], input: str, output: str, status: str,
           seconds: float = 0.0, error: str | None = None, code: int | None = None) -> dict:
    try:
        st = os.stat(output)
        size, mtime = st.st_size, st.st_mtime
    except OSError:
        size = mtime = None
    rec = {"input": input, "output": output, "size": size, "mtime": mtime, "command": command,
           "options": list(options), "version": __version__, "status": status,
           "seconds": round(seconds, 4), "error": error,
           "finished": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    if code is not None:
        rec["code"] = code
    return rec


def skipped(prev: dict, command: str, options: list[str], input: str, output: str) -> dict:
    """The record of a take skipped because ``prev`` (done, or skipped itself) made its output."""
    rec = record(command, options, input, output, "skipped")
    rec["made"] = prev.get("made") or prev.get("finished") or "unknown"
    return rec


def why_not_made(prev: dict | None, command: str, options: list[str], input: str, output: str) -> str | None:
    """None when ``output`` (it exists) is the one a done take of this command line made, as
    ``prev`` (its latest record) says: same command, input and options, and the size and
    mtime the record holds. Else why not, for a message."""
    if prev is None:
        return "the manifest has no record of it"
    status = prev.get("status")
    if status == "skipped" and not prev.get("made"):
        return "its record, 'skipped' by an older mocapctl, does not say that a done take made it"
    if status not in ("done", "skipped"):
        return f"its last record is {quote(status)}, not done"
    if (prev.get("command"), prev.get("input"), prev.get("options")) != (command, input, list(options)):
        if prev.get("command") != command or prev.get("input") != input:
            return "another command line made it"
        return "it was made with other options"
    try:
        st = os.stat(output)
    except OSError as e:
        return f"it cannot be read ({e.strerror})"
    if st.st_size != prev.get("size"):
        return f"it changed since it was made (size {st.st_size}, recorded {prev.get('size')})"
    if st.st_mtime != prev.get("mtime"):
        return "it changed since it was made (its mtime is not the recorded one)"
    return None


def _dump(rec: dict) -> bytes:
    try:
        return (json.dumps(rec, ensure_ascii=False) + "\n").encode("utf-8")
    except UnicodeEncodeError:  # a name that is not UTF-8 (surrogate escapes): \u escapes
        return (json.dumps(rec) + "\n").encode("ascii")


def line(rec: dict) -> bytes:
    """``rec`` as a manifest line of at most LINE_LIMIT bytes: notes that would not fit are cut."""
    data = _dump(rec)
    notes = list(rec.get("notes") or ())
    total = len(notes)
    while len(data) > LINE_LIMIT and notes:
        notes = notes[:len(notes) // 2]
        data = _dump({**rec, "notes": notes + [f"... {total - len(notes)} more lines not kept"]})
    return data


class Manifest:
    """A run's manifest: :meth:`open` locks it and reads it, :meth:`append` adds records as
    they come, :meth:`compact` rewrites it at the end (and lets the lock go)."""

    def __init__(self, path: str):
        self.path = path
        self.latest: dict[str, dict] = {}
        self.notes: list[str] = []
        self._fp = None

    def open(self) -> dict[str, dict]:
        """Take the manifest's lock (ManifestLockedError when another run holds it), read it,
        cut off a torn last line: the latest record of each output."""
        with naming(self.path):
            return self._open()

    def _open(self) -> dict[str, dict]:
        os.makedirs(os.path.dirname(os.path.abspath(self.path)), exist_ok=True)
        for _ in range(LOCK_TRIES):
            fp = self._lock()
            if fp is not None:
                break
        else:
            raise ManifestLockedError(f"{self.path}: replaced again and again while this run took "
                                      "its lock: is another batch running on it?")
        self._fp = fp
        contents = read(self.path)
        self.notes.extend(contents.notes)
        if contents.torn is not None and os.path.isfile(self.path):
            os.ftruncate(fp.fileno(), contents.torn)
        elif contents.unterminated:
            fp.write(b"\n")
            fp.flush()
        return contents.records

    def _lock(self):
        """The manifest opened for appending and locked; None when the file was replaced
        (a run's rewrite) between the open and the lock: the lock is on a file no longer there.
        Opened without blocking, and refused unless a regular file (a FIFO put there since the
        plan was checked would block the open, a device the reading)."""
        try:
            fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_NONBLOCK | os.O_CLOEXEC, 0o666)
        except OSError as e:
            if e.errno not in (errno.ENXIO, errno.EISDIR):  # ENXIO: a FIFO no one reads
                raise
            fd = None
        if fd is None or not stat.S_ISREG(os.fstat(fd).st_mode):
            if fd is not None:
                os.close(fd)
            raise BatchUsageError(f"the manifest {self.path} is not a regular file (a folder, FIFO or "
                                  "device): choose another --manifest")
        fp = os.fdopen(fd, "ab")
        try:
            fcntl.flock(fp.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as e:
            if e.errno not in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOTSUP, errno.EINVAL):
                fp.close()
                if e.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                    raise ManifestLockedError(
                        f"{self.path}: another batch is running on this manifest (it holds its "
                        "lock): wait for it to end, or give this run another --manifest") from None
                raise
            self.notes.append(f"{self.path}: its file system has no locks: run one batch on it at a time")
            return fp
        held = os.fstat(fp.fileno())
        try:
            now = os.stat(self.path)
        except FileNotFoundError:
            now = None
        if now is None or (now.st_dev, now.st_ino) != (held.st_dev, held.st_ino):
            fp.close()
            return None
        return fp

    def append(self, rec: dict) -> None:
        if self._fp is None:
            self.open()
        with naming(self.path):
            self._fp.write(line(rec))
            self._fp.flush()
        self.latest[key(rec["output"])] = rec

    def compact(self, order: list[str]) -> None:
        """Rewrite the file atomically: the latest record of each output, those of ``order``
        (outputs) first in that order, then any other outputs it held."""
        if self._fp is not None:
            with naming(self.path):
                self._fp.flush()
        try:
            records = load(self.path)
            records.update(self.latest)
            keys = [key(o) for o in order if key(o) in records]
            first = set(keys)
            rest = [k for k in records if k not in first]
            with atomic_output(self.path, force=True) as fp:
                for k in keys + rest:
                    fp.write(line(records[k]))
        finally:
            self.close()

    def close(self) -> None:
        if self._fp is not None:
            fp, self._fp = self._fp, None
            with naming(self.path):
                fp.close()  # and the lock with it
