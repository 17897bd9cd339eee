"""Inputs and outputs of a batch: files, globs or a list of paths, and the output template.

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
import string
from dataclasses import dataclass

from mocapctl.batch.errors import BatchUsageError

FIELDS = ("stem", "name", "ext", "parent", "relpath", "reldir")
_MAGIC = set("*?[")


@dataclass(frozen=True)
class Take:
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


def fields(source: Source) -> dict[str, str]:
    path = _path(source.path)
    name = os.path.basename(path)
    stem, ext = os.path.splitext(name)
    rel = os.path.relpath(path, source.base)
    relpath = os.path.splitext(rel)[0]
    return {"stem": stem, "name": name, "ext": ext.lstrip("."), "parent": os.path.dirname(path) or ".",
            "relpath": relpath, "reldir": os.path.dirname(relpath) or "."}


def check_template(template: str) -> None:
    """Raise BatchUsageError for a template naming an unknown field, or naming none."""
    try:
        names = [f for _, f, _, _ in string.Formatter().parse(template) if f is not None]
    except ValueError as e:
        raise BatchUsageError(f"-o {template!r}: {e}") from None
    unknown = [n for n in names if n not in FIELDS]
    if unknown:
        raise BatchUsageError(f"-o {template!r}: unknown field {{{unknown[0]}}} "
                              f"(fields: {', '.join('{' + f + '}' for f in FIELDS)})")
    if not names:
        raise BatchUsageError(f"-o {template!r} names no field: every take would write the same "
                              "file (e.g. 'out/{stem}.trc')")


def plan(sources: list[Source], template: str) -> list[Take]:
    """A take per input, its output named by ``template``; two inputs may not share an output."""
    check_template(template)
    takes, owner = [], {}
    for s in sources:
        output = os.path.normpath(template.format_map(fields(s)))
        key = os.path.abspath(output)
        if key in owner:
            raise BatchUsageError(f"{owner[key]} and {s.path} would both write {output}: "
                                  "use {relpath} or {parent} in -o")
        owner[key] = s.path
        takes.append(Take(s.path, output))
    return takes


def template_folder(template: str) -> str:
    """The folder of the template's fixed part (before the first field): where the manifest goes."""
    return os.path.dirname(template.split("{", 1)[0]) or "."
