"""An error as an exit code and one printable line: the classification the CLI edge uses.

``mocapctl/cli.py`` prints these for the command that failed; ``mocapctl batch``
records them per take in its manifest. Every typed error of ``formats``,
``hal`` and ``mocapctl`` carries its ``exit_code`` (2 bad input or usage, 1 a
failure at run time); any other OSError is a failure of the machine (1).
"""

from __future__ import annotations


def classify(exc: BaseException) -> int | None:
    """Exit code for an error we know how to report in one line, else None."""
    code = getattr(exc, "exit_code", None)
    if isinstance(code, int) and not isinstance(code, bool):
        return code
    if isinstance(exc, OSError):
        return 1
    return None


#: characters of one error line at most (a message quoting input quotes ~60 of it,
#: ``formats.errors.quote``; this bounds what slipped past)
MESSAGE_LIMIT = 400


def message(exc: BaseException, command=None) -> str:
    """The error as one printable line: its first line, control characters escaped, at most
    :data:`MESSAGE_LIMIT` characters. ``command``: the click command that met it, whose
    options a hint may name (:func:`partial_hint`)."""
    if isinstance(exc, OSError) and exc.filename and exc.strerror:
        text = f"{exc.filename}: {exc.strerror}"
    else:
        text = str(exc).split("\n")[0] or type(exc).__name__
    hint = partial_hint(exc, command)
    if hint:
        text = f"{text} ({hint})"
    text = printable(text)
    return text if len(text) <= MESSAGE_LIMIT else text[:MESSAGE_LIMIT - 1] + "…"


def printable(text: str) -> str:
    """``text`` with control characters (newlines included) escaped."""
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii") for c in text)


def partial_hint(exc: BaseException, command=None) -> str | None:
    """For a file cut short (``formats.TruncatedFileError``: it has ``held``), how the command
    that met it reads the frames it holds, naming only what that command has: the device's
    ``?partial=yes`` for a file device (``capture --device``), the command's ``--partial``
    (``convert``), else the file's ``?partial=yes``, which every command that opens a file
    takes (``formats.open``). None for any other error."""
    from formats.errors import TruncatedFileError

    if not isinstance(exc, TruncatedFileError):
        return None
    held = "the frames it holds" if exc.held is None else \
        f"the {exc.held} frame{'' if exc.held == 1 else 's'} it holds"
    options = {getattr(p, "name", None) for p in getattr(command, "params", ())}
    device = exc.device
    if device:  # capture --device URI, serve --device URI; view takes the URI as its INPUT
        uri = f"'{_with_query(device, 'partial=yes')}'"
        return f"cut short: {'--device ' if 'device' in options else ''}{uri} plays {held}"
    if "partial" in options:
        return f"cut short: --partial reads {held}"
    path = exc.path or "FILE"
    return f"cut short: '{path}?partial=yes' reads {held}"


def _with_query(uri: str, option: str) -> str:
    return f"{uri}{'&' if '?' in uri else '?'}{option}"
