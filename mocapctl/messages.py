"""An error as an exit code and one printable line: the classification the CLI edge uses.

:func:`run` runs a click command in this process and gives its exit code and the
one line that says why it failed: ``mocapctl/cli.py`` runs the ``mocapctl`` group
through it and prints that line; ``mocapctl batch`` runs each take's command
through it and records the line and code in its manifest. Every typed error
carries its ``exit_code`` (2 bad input or usage, 1 a failure at run time) as a
class attribute, in one tree per layer: ``formats``' ``FormatError`` and
``StreamError``, ``hal.errors.HalError``, ``mocapctl.errors.MocapctlError``;
any other OSError is a failure of the machine (1).
"""

from __future__ import annotations

import click

from mocapctl import signals


def run(command: click.Command, argv: list[str], prog_name: str, debug: bool = False) \
        -> tuple[int | None, str | None]:
    """Run ``command`` on ``argv`` in this process: (exit code, the one line saying why it
    failed, or None when it did not or said so itself).

    The code is the command's (what it returned, or its ``ctx.exit``), a click usage error's,
    or the typed error's (:func:`classify`); None for an error no type tells (a bug: the line
    says ``internal error: TYPE: ...``, the CLI adds how to see its traceback). ``debug``: an
    error other than click's is raised instead. A signal is raised, as a KeyboardInterrupt
    (click's ``Abort`` of it becomes that again) or :class:`mocapctl.signals.Interrupted`;
    what the caller does with it is its own. The hints of :func:`message` name the options
    of the command run: ``command``'s, or for a group its ``running`` subcommand's, when it
    keeps one (the CLI's group does).
    """
    try:
        rv = command.main(argv, prog_name=prog_name, standalone_mode=False)
    except click.Abort as e:  # click's form of a KeyboardInterrupt
        raise (e.__cause__ if isinstance(e.__cause__, KeyboardInterrupt) else KeyboardInterrupt()) from None
    except click.ClickException as e:
        return e.exit_code, printable(e.format_message().split("\n")[0])
    except signals.Interrupted:  # a signal while the command waited for its input
        raise
    except Exception as e:  # noqa: BLE001 - the edge: every error becomes its code and one line
        if debug:
            raise
        ran = getattr(command, "running", None) or command
        code = classify(e)
        if code is None:
            return None, f"internal error: {type(e).__name__}: {message(e, ran)}"
        return code, message(e, ran)
    return (rv if isinstance(rv, int) and not isinstance(rv, bool) else 0), None


def classify(exc: BaseException) -> int | None:
    """Exit code for an error we know how to report in one line, else None: a typed error's
    ``exit_code``, 1 for any other OSError."""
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
