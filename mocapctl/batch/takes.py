"""Inputs and outputs of a batch: files, globs or a list of paths, and the output template;
:func:`plan` makes them the batch's jobs (:class:`Job`: an input, its output).

A template names each output with fields of its input, Python ``str.format``
style (``{{`` for a brace)::

    {stem}     walk           the file name without its extension
    {name}     walk.bvh       the file name
    {ext}      bvh            the extension, without the dot
    {parent}   cmu/01         the folder of the input, as given
    {relpath}  01/walk        the path below the glob's base folder (the part of the
                              pattern before its first wildcard), without extension
    {reldir}   01             the folder of {relpath} ('.' when none)

For a file named literally or in ``--from-list``, the base folder is its own
(``{relpath}`` is ``{stem}``). An input may carry a ``?query`` (``a.asf?motion=a.amc``):
the fields come from the path before it.
"""

from __future__ import annotations

import glob
import os
import re
import stat
import string
from dataclasses import dataclass

from formats.errors import quote
from formats.registry import input_paths
from mocapctl.batch.errors import BatchUsageError
from mocapctl.files import file_key

FIELDS = ("stem", "name", "ext", "parent", "relpath", "reldir")
_MAGIC = set("*?[")


@dataclass(frozen=True)
class Job:
    """One job of a batch: the command run on one input (a take's file), writing the output
    the template names for it."""

    input: str   # as the command will be given it (a ?query kept)
    output: str


@dataclass(frozen=True)
class Source:
    path: str    # the input as given to the command
    base: str    # the folder {relpath} is relative to


def _path(spec: str) -> str:
    """``spec`` without a ``?key=value`` query (a ``?`` followed by no ``=`` is a wildcard)."""
    head, sep, query = spec.partition("?")
    return head if sep and "=" in query else spec


def _has_magic(part: str) -> bool:
    return any(c in _MAGIC for c in part)


def _base_of(pattern: str) -> str:
    """The folders of ``pattern`` before its first wildcard component."""
    parts = pattern.split("/")
    fixed = []
    for part in parts[:-1]:
        if _has_magic(part):
            break
        fixed.append(part)
    return "/".join(fixed) if fixed else ("/" if pattern.startswith("/") else ".")


def expand(patterns, from_list: list[str] = ()) -> list[Source]:
    """The inputs, in order, each once: globs expanded (``**`` spans folders), sorted."""
    out: list[Source] = []
    for pattern in patterns:
        path = _path(pattern)
        if path == pattern and _has_magic(pattern):
            matches = sorted(m for m in glob.glob(pattern, recursive=True) if os.path.isfile(m))
            if not matches:
                raise BatchUsageError(f"{pattern!r} matches no file")
            base = _base_of(pattern)
            out.extend(Source(m, base) for m in matches)
        else:
            if not os.path.exists(path):
                raise BatchUsageError(f"{path}: no such file")
            out.append(Source(pattern, os.path.dirname(path) or "."))
    for line in from_list:
        if not os.path.exists(_path(line)):
            raise BatchUsageError(f"{line}: no such file (in --from-list)")
        out.append(Source(line, os.path.dirname(_path(line)) or "."))
    seen, unique = set(), []
    for s in out:
        if s.path not in seen:
            seen.add(s.path)
            unique.append(s)
    return unique


def read_list(text: str) -> list[str]:
    """The paths of a ``--from-list`` file: one a line; blank lines and ``#`` comments skipped."""
    return [s for s in (line.strip() for line in text.splitlines()) if s and not s.startswith("#")]


#: the longest line of a --from-list file, in bytes: a path and a ``?query`` naming a few more
LIST_LINE_LIMIT = 4 * 4096


def read_list_file(fp, name: str) -> list[str]:
    """:func:`read_list` of the binary file ``fp`` (named ``name``), read a line at a time: a
    line is a file name in the file system's encoding (any bytes but NUL), and no more than
    LIST_LINE_LIMIT of a line is held. A line longer than that, or naming no file, stops the
    reading at once (BatchUsageError: ``/dev/zero`` or garbage is not read to its end)."""
    paths, number = [], 0
    while True:
        line = fp.readline(LIST_LINE_LIMIT + 1)
        if not line:
            return paths
        number += 1
        if len(line) > LIST_LINE_LIMIT:
            raise BatchUsageError(f"{name}:{number}: a line longer than {LIST_LINE_LIMIT} bytes: "
                                  "not a path (--from-list takes one path a line)")
        for path in read_list(os.fsdecode(line)):
            if not os.path.exists(_path(path)):
                raise BatchUsageError(f"{quote(path)}: no such file (in --from-list {name}:{number})")
            paths.append(path)


def fields(source: Source) -> dict[str, str]:
    path = _path(source.path)
    name = os.path.basename(path)
    stem, ext = os.path.splitext(name)
    rel = os.path.relpath(path, source.base)
    relpath = os.path.splitext(rel)[0]
    return {"stem": stem, "name": name, "ext": ext.lstrip("."), "parent": os.path.dirname(path) or ".",
            "relpath": relpath, "reldir": os.path.dirname(relpath) or "."}


#: the longest path and file name (a path's component) an output may have, in bytes (Linux's
#: PATH_MAX and NAME_MAX): a longer name no file system takes, so it is refused at plan time
PATH_MAX = 4096
NAME_MAX = 255


def _bad(template: str, what: str) -> BatchUsageError:
    return BatchUsageError(f"-o {quote(template, limit=200)}: {what}")


def check_template(template: str) -> None:
    """Raise BatchUsageError for a template naming an unknown field, or naming none, or one
    whose format spec or conversion does not format a name (``{stem:d}``, ``{stem!z}``), or
    asks for a width no path can have (``{stem:>300000000}``, refused before it is built)."""
    try:
        parsed = [(f, spec or "", conv) for _, f, spec, conv in string.Formatter().parse(template)
                  if f is not None]
    except ValueError as e:
        raise _bad(template, str(e)) from None
    unknown = [n for n, _, _ in parsed if n not in FIELDS]
    if unknown:
        raise _bad(template, f"unknown field {{{quote(unknown[0], marks=False)}}} "
                             f"(fields: {', '.join('{' + f + '}' for f in FIELDS)})")
    if not parsed:
        raise _bad(template, "names no field: every take would write the same file (e.g. 'out/{stem}.trc')")
    for name, spec, _ in parsed:
        if "{" in spec or "}" in spec:
            raise _bad(template, f"the format spec of {{{name}}} names a field: a spec is fixed text")
        for digits in re.findall(r"\d+", spec):  # width, precision: no number in a spec may exceed a path
            if len(digits.lstrip("0")) > len(str(PATH_MAX)) or int(digits) > PATH_MAX:
                raise _bad(template, f"{{{name}:{quote(spec, marks=False)}}} asks for a width beyond "
                                     f"the longest path ({PATH_MAX} bytes)")
    try:
        template.format_map({f: "x" for f in FIELDS})
    except (ValueError, TypeError) as e:
        raise _bad(template, str(e)) from None


def _output(template: str, source: Source) -> str:
    """The output of ``source``: the template formatted (checked by :func:`check_template`),
    refused when no file system takes the name (longer than PATH_MAX or NAME_MAX bytes)."""
    try:
        output = os.path.normpath(template.format_map(fields(source)))
    except (ValueError, TypeError) as e:
        raise _bad(template, f"{source.path}: {e}") from None
    raw = os.fsencode(output)
    if len(raw) > PATH_MAX:
        raise _bad(template, f"the output of {quote(source.path)} would be a path of {len(raw)} bytes, "
                             f"beyond the longest path ({PATH_MAX} bytes)")
    longest = max(raw.split(b"/"), key=len)
    if len(longest) > NAME_MAX:
        raise _bad(template, f"the output of {quote(source.path)} would have a name of {len(longest)} "
                             f"bytes ({quote(os.fsdecode(longest))}), beyond the longest file name "
                             f"({NAME_MAX} bytes)")
    return output


def _inside(path: str, folder: str) -> bool:
    """Whether ``path`` names something in ``folder``, by name (``..`` resolved, not symlinks)."""
    path, folder = os.path.abspath(path), os.path.abspath(folder)
    return os.path.commonpath([path, folder]) == folder and path != folder


def reads(spec: str) -> list[str]:
    """Every file the job of input ``spec`` reads: its path and, for a regular file, what its
    reader takes beside it (the AMC of ``subject.asf?motion=take.amc``, a glTF's buffers)."""
    path = _path(spec)
    return [path] + (input_paths(spec)[1:] if os.path.isfile(path) else [])


def plan(sources: list[Source], template: str, listing: list[str] = ()) -> list[Job]:
    """A job per input, its output named by ``template``; two inputs may not share an output
    (by name, through symlinks or hard links), and no output may be a file the run reads (an
    input, a file a job reads beside its input, the ``listing`` files: a job would replace it)."""
    check_template(template)
    folder = template_folder(template)
    inputs = {file_key(p): s.path for s in reversed(sources) for p in reads(s.path)}
    inputs.update({file_key(p): f"the --from-list file {p}" for p in listing})
    jobs, owner = [], {}
    for s in sources:
        output = _output(template, s)
        if folder != "." and not _inside(output, folder):
            raise _bad(template, f"the output of {s.path} would be {output}, outside {folder}, the folder "
                                 "-o names (a field leads out of it with '..')")
        key = file_key(output)
        if key in owner:
            raise BatchUsageError(f"{owner[key]} and {s.path} would both write {output}: "
                                  "use {relpath} or {parent} in -o")
        if key in inputs:
            raise BatchUsageError(f"the output of {s.path} would be {output}, which is an input "
                                  f"of this run ({inputs[key]}): choose an -o that names no input")
        owner[key] = s.path
        jobs.append(Job(s.path, output))
    return jobs


def check_manifest(path: str, jobs: list[Job], also: list[str] = ()) -> None:
    """Refuse a manifest that is a file the run reads (an input, or what a job reads beside
    it), one of its planned outputs, or one of ``also`` (the ``--from-list`` file): writing the
    manifest would replace it; and one that is not a regular file (a FIFO would block the run,
    a device never end its reading)."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        mode = None
    if mode is not None and not stat.S_ISREG(mode):
        raise BatchUsageError(f"the manifest {path} is not a regular file (a folder, FIFO or device): "
                              "choose another --manifest")
    key = file_key(path)
    for t in jobs:
        for read in reads(t.input):
            if file_key(read) == key:
                raise BatchUsageError(f"the manifest {path} is an input of this run ({t.input}): writing it "
                                      "would replace the input; choose another --manifest")
        if file_key(t.output) == key:
            raise BatchUsageError(f"the manifest {path} is the output of {t.input} ({t.output}): the two "
                                  "would replace each other; choose another --manifest or -o")
        real, output = os.path.realpath(path), os.path.realpath(t.output)
        if _inside(output, real) or _inside(real, output):
            raise BatchUsageError(f"the manifest {path} and the output of {t.input} ({t.output}) would be "
                                  "a file inside the other; choose another --manifest or -o")
    for other in also:
        if file_key(other) == key:
            raise BatchUsageError(f"the manifest {path} is the --from-list file {other}: writing it "
                                  "would replace the list; choose another --manifest")


def template_folder(template: str) -> str:
    """The folder of the template's fixed part (before the first field): where the manifest goes."""
    return os.path.dirname(template.split("{", 1)[0]) or "."
