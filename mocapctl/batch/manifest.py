"""The manifest: one JSON object a line per take, what makes a batch resumable.

Each record::

    {"input": "cmu/01/01_01.bvh", "output": "out/01_01.trc", "size": 2391834,
     "mtime": 1765812345.123, "command": "convert", "options": ["--from-units", "cm"],
     "version": "0.1.0", "status": "done", "seconds": 0.093, "error": null,
     "finished": "2026-12-15T18:03:12Z"}

``status`` is ``done`` (this run made the output), ``skipped`` (the output was
there already) or ``failed`` (``error`` holds the one-line message, ``code``
the exit code the single command would have had). ``size`` and ``mtime`` are
the output's, null when it was not written. Records are appended (and
flushed) as takes finish, so an interrupted run leaves a manifest that
resumes; at the end of a run the file is rewritten with the latest record of
each output only, in the order of the takes. A later record of an output
replaces an earlier one.
"""

from __future__ import annotations

import json
import os
import time

from mocapctl import __version__

NAME = "mocapctl-batch.jsonl"
STATUSES = ("done", "skipped", "failed")


def default_path(folder: str) -> str:
    return os.path.join(folder, NAME)


def key(output: str) -> str:
    return os.path.abspath(output)


def load(path: str) -> dict[str, dict]:
    """The latest record of each output (by absolute path); an unreadable line is ignored
    (a run killed in the middle of writing one leaves half a line)."""
    records: dict[str, dict] = {}
    try:
        fp = open(path, encoding="utf-8")
    except FileNotFoundError:
        return records
    with fp:
        for line in fp:
            try:
                rec = json.loads(line)
            except ValueError:
                continue
            if isinstance(rec, dict) and isinstance(rec.get("output"), str) and rec.get("status") in STATUSES:
                records[key(rec["output"])] = rec
    return records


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


class Manifest:
    """Appends records to ``path`` as they come; :meth:`compact` rewrites it at the end."""

    def __init__(self, path: str):
        self.path = path
        self.latest: dict[str, dict] = {}
        self._fp = None

    def append(self, rec: dict) -> None:
        if self._fp is None:
            os.makedirs(os.path.dirname(os.path.abspath(self.path)), exist_ok=True)
            self._fp = open(self.path, "a", encoding="utf-8")
        self._fp.write(json.dumps(rec, ensure_ascii=False) + "\n")
        self._fp.flush()
        self.latest[key(rec["output"])] = rec

    def compact(self, order: list[str]) -> None:
        """Rewrite the file atomically: the latest record of each output, those of ``order``
        (outputs) first in that order, then any other outputs it held."""
        from mocapctl.files import atomic_output

        self.close()
        records = load(self.path)
        records.update(self.latest)
        keys = [key(o) for o in order if key(o) in records]
        rest = [k for k in records if k not in set(keys)]
        with atomic_output(self.path, force=True, mode="w") as fp:
            for k in keys + rest:
                fp.write(json.dumps(records[k], ensure_ascii=False) + "\n")

    def close(self) -> None:
        if self._fp is not None:
            self._fp.close()
            self._fp = None
