"""The ``mocapctl`` command group and the CLI edge.

Subcommands are loaded lazily by name (``mocapctl/commands/__init__.py`` for
built-ins, the ``mocapctl.commands`` entry-point group for plugins); a plugin
that fails to import becomes a command that reports why, instead of breaking
the whole CLI (as rasterio's ``rio`` does).

This is the only place where exceptions become messages: the group runs through
``mocapctl.messages.run`` (as each take of ``mocapctl batch`` does), and a typed error
from ``formats``, ``hal`` or ``mocapctl`` (each carries its ``exit_code``) turns
into one line on stderr and that exit code (0 success, 1 runtime failure or truncated input, 2 bad usage or bad
input data; 128 + the signal number, 130 SIGINT, 143 SIGTERM, 129 SIGHUP, when a signal
stopped the command; one line says so when the signal stopped it where it stood,
before it could end its output). ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import importlib
import os
import signal
import sys

import click

from mocapctl import __version__, signals
from mocapctl.messages import printable, run
from mocapctl.commands import BUILTIN


def _plugin_entry_points() -> dict:
    from importlib.metadata import entry_points

    return {ep.name: ep for ep in entry_points(group="mocapctl.commands")}


def _broken_command(name: str, why: str) -> click.Command:
    """The placeholder of a plug-in command that failed to load: listed with why; running it says so."""
    why = printable(why)

    @click.command(name, help=f"(plugin failed to load: {why})", short_help=f"(plugin failed to load: {why})")
    def broken():
        raise click.ClickException(f"the plugin command {name!r} failed to load: {why}")

    return broken


class _ReaderGone(BaseException):
    """Stdout's reader went away (EPIPE). Carried past click, which would exit 1 on it, and
    past ``messages.run``, which would make it an error's line."""


class _Stopped(BaseException):
    """A signal stopped the command where it stood (its KeyboardInterrupt reached the edge:
    e.g. ``capture`` waiting for a live device's first frame). Carried past click, which
    would print a blank line and "Aborted." for it."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


class LazyGroup(click.Group):
    #: the subcommand being run: the error hints name its options (``messages.run``)
    running: click.Command | None = None

    def main(self, *args, **kwargs):
        """click's ``main``, but a usage error is shown as click shows it (the usage, the
        hint, then the error: several lines, as every click program's), and a signal while
        click parsed the group's own options is a stop like any other."""
        try:
            return super().main(*args, **kwargs)
        except click.ClickException as e:
            e.show()
            return e.exit_code
        except click.Abort as e:
            cause = e.__cause__ if isinstance(e.__cause__, KeyboardInterrupt) else KeyboardInterrupt()
            raise _Stopped(int(getattr(cause, "signum", signal.SIGINT))) from None

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except BrokenPipeError as e:
            raise _ReaderGone() from e
        except KeyboardInterrupt as e:  # SIGINT, or signals.Terminated (SIGTERM, SIGHUP ...)
            raise _Stopped(int(getattr(e, "signum", signal.SIGINT))) from None

    def resolve_command(self, ctx, args):
        name, command, rest = super().resolve_command(ctx, args)
        self.running = command
        return name, command, rest

    def list_commands(self, ctx):
        return sorted(set(BUILTIN) | set(_plugin_entry_points()))

    def get_command(self, ctx, name):
        if name in BUILTIN:
            module, attr = BUILTIN[name].split(":")
            return getattr(importlib.import_module(module), attr)
        ep = _plugin_entry_points().get(name)
        if ep is None:
            return None
        from hal.registry import describe_failure

        try:
            command = ep.load()
        except (Exception, SystemExit) as e:  # noqa: BLE001 - a broken plugin must not break the CLI
            return _broken_command(name, describe_failure(e))
        if not isinstance(command, click.Command):
            return _broken_command(name, f"{ep.value} is a {type(command).__name__}, not a click command")
        return command


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "-V", "--version", prog_name="mocapctl")
@click.option("--debug", is_flag=True, help="Show full tracebacks instead of one-line errors.")
def cli(debug):  # --debug is read by main, before click parses (a usage error's traceback)
    """Motion-capture devices and files as streams of frames.

    Each command reads or writes the mocapctl frame stream (one JSON object
    per line: a header, frames, an end record), so they compose in pipelines:

    \b
      mocapctl capture --device bvh:data/walk.bvh | mocapctl fk | mocapctl info -

    Exit codes: 0 success, 1 runtime failure or truncated input, 2 bad usage
    or bad input data, 128 + N stopped by signal N: 130 SIGINT, 143 SIGTERM,
    129 SIGHUP (the stream still ends with an "interrupted" end record).
    """


def _quiet_broken_pipe() -> None:
    # The reader went away (`| head`): say nothing, and keep Python from
    # complaining again when it flushes stdout at exit.
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def _import_orjson_with_signals_held() -> None:
    """Import orjson (every stream command needs it) while SIGINT/SIGTERM only set a flag.

    orjson's module initialisation crashes the interpreter (a segmentation fault)
    when an import it makes fails (ijl/orjson#310), and a KeyboardInterrupt
    landing in the middle of it is such a failure: seen as ``fk`` killed by
    SIGTERM at start-up. A signal that came during the import is acted on after.
    """
    with signals.deferred() as held:
        __import__("orjson")  # for its initialisation alone: nothing here uses it
    if held.signum is not None:
        sys.exit(held.exit_code)


class _ClosedStdout:
    """Standard output when the shell closed it (``>&-``): any write is an error naming it, so a
    command never exits 0 with its output lost."""

    def _closed(self, *_):
        import errno

        raise OSError(errno.EBADF, "standard output is closed", "<stdout>")

    write = fileno = _closed

    def flush(self):  # nothing was written; Python flushes at exit
        pass

    @property
    def buffer(self):
        return self

    def isatty(self):
        return False


def _say_stopped(signum: int) -> None:
    """The one line of a command a signal stopped where it stood (exit 128 + signum)."""
    try:
        name = signal.Signals(signum).name
    except ValueError:
        name = f"signal {signum}"
    running = cli.running
    command = f"{running.name}: " if running is not None and running.name else ""
    click.echo(f"mocapctl: {command}stopped by {name}", err=True)


def main(argv: list[str] | None = None) -> None:
    if sys.stdout is None:  # started with fd 1 closed
        sys.stdout = _ClosedStdout()
    args = sys.argv[1:] if argv is None else list(argv)
    cli.running = None
    debug = "--debug" in args or os.environ.get("MOCAPCTL_DEBUG") == "1"
    try:  # a Ctrl-C in the first milliseconds is an exit status too, never a traceback
        _import_orjson_with_signals_held()
        signals.install_handlers()  # SIGTERM, SIGHUP ... unwind like Ctrl-C: temporaries are removed
    except KeyboardInterrupt as e:
        sys.exit(signals.exit_code(e))
    try:
        code, line = run(cli, args, "mocapctl", debug)
    except _Stopped as e:
        _say_stopped(e.signum)
        sys.exit(signals.EXIT_SIGNAL_BASE + e.signum)
    except KeyboardInterrupt as e:  # SIGINT, or signals.Terminated for SIGTERM, SIGHUP ...
        sys.exit(signals.exit_code(e))
    except signals.Interrupted as e:  # a signal while a command waited for its input
        sys.exit(signals.EXIT_SIGNAL_BASE + int(e.signum))
    except _ReaderGone:
        _quiet_broken_pipe()
        sys.exit(0)
    if code is None:
        click.echo(f"mocapctl: {line} (run with --debug for the traceback)", err=True)
        sys.exit(1)
    if line is not None:
        click.echo(f"mocapctl: error: {line}", err=True)
        sys.exit(code)
    if signals.pending is not None:  # a signal whose exception something swallowed
        sys.exit(signals.EXIT_SIGNAL_BASE + int(signals.pending))
    sys.exit(code)
