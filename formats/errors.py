"""The errors every file reader and writer raises: FormatError, TruncatedFileError and
MissingLibraryError (which the HAL's driver registry raises too: the one class of it)."""

from __future__ import annotations


#: characters of input a message quotes at most
QUOTE_LIMIT = 60


def _text(value, limit: int) -> str:
    """``str(value)``, but a list, tuple, dict or set (a JSON value) shown a few levels deep and a
    few items long: ``str`` of one nested 1,000 deep raises RecursionError, and of a million
    items makes megabytes to show sixty characters of."""
    if not isinstance(value, (list, tuple, dict, set, frozenset)):
        return str(value)
    import reprlib

    shown = reprlib.Repr()
    shown.maxlevel = 4
    shown.maxlist = shown.maxtuple = shown.maxdict = shown.maxset = shown.maxfrozenset = 8
    shown.maxstring = shown.maxother = limit
    return shown.repr(value)


def quote(value, limit: int = QUOTE_LIMIT, marks: bool = True) -> str:
    """``value`` (input text: a token, a line, a name) as messages quote it: at most ``limit``
    characters (then ``…``), control characters escaped (``\\x1b``, ``\\r``), in quotes
    unless ``marks`` is false. Every message that shows input goes through this."""
    text = _text(value, limit)
    shown = "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii")
                    for c in text[:limit]) + ("…" if len(text) > limit else "")
    return f"'{shown}'" if marks else shown


class FormatError(ValueError):
    """A file does not hold what its format promises.

    ``str(err)`` is one line, ``file:line: what was expected`` (or
    ``file: ...`` when no line applies, ``file@offset: ...`` for binary files),
    ready to show a user as it is. Bad input data: the CLI exits 2.
    """

    exit_code = 2

    def __init__(self, message: str, path: str | None = None, line: int | None = None,
                 offset: int | None = None):
        self.message = message
        self.path = path
        self.line = line
        self.offset = offset
        super().__init__(self._render())

    def _render(self) -> str:
        where = self.path or "<input>"
        if self.line is not None:
            where = f"{where}:{self.line}"
        elif self.offset is not None:
            where = f"{where}@{self.offset}"
        return f"{where}: {self.message}"


class TruncatedFileError(FormatError):
    """A file holds fewer frames than its header promises: it was cut short (exit 1, as a
    stream cut before its end record). ``held`` whole frames are there of the ``promised``;
    the reader's option ``partial="yes"`` reads them (how a command asks for that, the CLI
    edge says: ``mocapctl.messages.partial_hint``). ``device``: the URI of the file device
    that met it, whose ``?partial=yes`` plays what it holds (None: a file opened as a file)."""

    exit_code = 1

    def __init__(self, message: str, path: str | None = None, line: int | None = None,
                 offset: int | None = None, held: int | None = None, promised: int | None = None):
        self.held, self.promised = held, promised
        self.device: str | None = None
        super().__init__(message, path, line, offset)


class MissingLibraryError(FormatError):
    """A format's module, or a device driver (``hal.registry``), needs a Python package that
    is not installed (exit 1: the installation, not the input, is at fault). The one class of
    it: defined here, the lowest layer, for both."""

    exit_code = 1

    def __init__(self, message: str):
        super().__init__(message)

    def _render(self) -> str:
        return self.message
