"""SIGINT, SIGTERM and the other stopping signals as a clean stop: between records,
never in the middle of one.

The CLI edge (``mocapctl.cli.main``) makes every signal of :data:`SIGNALS`
(SIGTERM, SIGHUP from a closed terminal or ssh session, SIGQUIT, SIGUSR1/2,
SIGALRM: all of whose default action would kill the process where it stands)
behave like Ctrl-C for every command: it raises :class:`Terminated` (a
``KeyboardInterrupt``), so ``with`` blocks unwind, temporary files
(``.mocapctl-*.part``) are removed and the exit status is 128 + the signal
number (130 SIGINT, 129 SIGHUP, 143 SIGTERM). A signal the parent set to be
ignored (``nohup`` ignores SIGHUP, a shell's background job SIGINT) stays ignored.

A command that writes a stream wants more: the stream it has begun should
end with an ``end`` record whose reason is ``interrupted``, and no line may
be cut in half. :func:`deferred` does that: inside it a signal only sets a
flag, which the command checks between records (``stop.signum``); only while
the command waits for input (``with stop.waiting():``) does a signal raise
:class:`Interrupted` at once, since nothing is half-written then::

    with signals.deferred() as stop:
        for batch in stop.pull(reader.batches(256)):
            writer.write_all(batch)
            if stop.signum:
                break
        writer.end("interrupted" if stop.signum else reader.end_reason)
    stop.exit_if_signalled()   # exit status 130 / 143

A second signal while a write is blocked (a reader that stopped reading)
raises at once: the user insisted. So does the first one, :data:`GRACE`
seconds later, if the command is still inside :func:`deferred` then (it arms a
SIGALRM timer): a write blocked on a full pipe would otherwise wait for a reader
that may never read again, and one ``kill`` would not stop the command.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from typing import Iterator

EXIT_SIGNAL_BASE = 128  # exit status 128 + signal number: 130 SIGINT, 143 SIGTERM
GRACE = 3.0  # seconds a command has, after a signal, to end its stream before it is stopped where it is
#: the signals that stop a command cleanly (those of them this platform has)
SIGNALS = tuple(getattr(signal, n) for n in
                ("SIGINT", "SIGTERM", "SIGHUP", "SIGQUIT", "SIGUSR1", "SIGUSR2", "SIGALRM")
                if hasattr(signal, n))


class Terminated(KeyboardInterrupt):
    """A signal other than SIGINT (SIGTERM unless told), raised like Ctrl-C's
    KeyboardInterrupt so that cleanup runs."""

    def __init__(self, signum: int = signal.SIGTERM):
        super().__init__()
        self.signum = signum


class Interrupted(Exception):
    """A signal arrived while a :func:`deferred` block waited for input."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(f"interrupted by signal {signum}")


#: the signal that came (None: none yet). The exception a signal raises can be
#: lost: raised inside a finalizer (``__del__``, e.g. numba's LLVM objects) or a
#: library's blanket ``except``, Python drops it; :func:`check` raises it again.
pending: int | None = None


def _exception(signum: int) -> KeyboardInterrupt:
    return KeyboardInterrupt() if signum == signal.SIGINT else Terminated(signum)


def exit_code(exc: BaseException) -> int:
    """The exit status of a command stopped by ``exc`` (a KeyboardInterrupt): 128 + its signal."""
    return EXIT_SIGNAL_BASE + int(getattr(exc, "signum", signal.SIGINT))


def _install(handler) -> dict:
    """``handler`` for every signal of :data:`SIGNALS` not ignored; returns the previous handlers."""
    previous = {}
    for s in SIGNALS:
        old = signal.getsignal(s)
        if old == signal.SIG_IGN:
            continue
        previous[s] = signal.signal(s, handler)
    return previous


def raise_signal(signum, _frame):
    global pending
    pending = signum
    raise _exception(signum)


def install_handlers() -> None:
    """SIGINT raises KeyboardInterrupt, the other :data:`SIGNALS` :class:`Terminated`, each
    remembered in :data:`pending` (main thread only; the CLI edge calls this). Python
    drops such an exception where it cannot raise it (a finalizer, an import lock's
    callback) and prints "Exception ignored in ..." with a traceback: the hook set here
    keeps that quiet, since :data:`pending` holds the signal and the exit status says it."""
    if threading.current_thread() is threading.main_thread():
        _install(raise_signal)
        if not getattr(sys.unraisablehook, "quiets_signals", False):  # once, however often main runs
            sys.unraisablehook = quiet_signals(sys.unraisablehook)


def quiet_signals(hook):
    """``hook`` for every unraisable exception but the one a signal of ours raised (a
    KeyboardInterrupt while :data:`pending` is set)."""
    def quiet(unraisable):
        if not (pending is not None and isinstance(unraisable.exc_value, KeyboardInterrupt)):
            hook(unraisable)

    quiet.quiets_signals = True
    return quiet


def check() -> None:
    """Raise the pending signal's exception again: long loops call this once per item,
    so a signal whose first exception was swallowed still stops them."""
    if pending is not None:
        raise _exception(pending)


class Stop:
    """What :func:`deferred` yields: the signal caught (``signum``, None until one came).

    ``on_signal(signum)``, if given, runs in the handler at the first signal: it
    must only set flags (``device.stop``, which a realtime device's sleep sees).
    ``grace``: the seconds after the first signal until the command is stopped where it is.
    """

    def __init__(self, on_signal=None, grace: float = GRACE):
        self.signum: int | None = None
        self._waiting = False
        self._on_signal = on_signal
        self._grace = grace
        self.timer = False  # whether the first signal armed the GRACE timer (cancelled on leaving)

    def _handler(self, signum, _frame):
        first = self.signum is None
        if first:
            self.signum = signum
            if self._on_signal is not None:
                self._on_signal(signum)
            if hasattr(signal, "setitimer") and signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0):
                signal.setitimer(signal.ITIMER_REAL, self._grace)  # its SIGALRM is a second signal
                self.timer = True
        if self._waiting or not first:
            self._waiting = False
            # the GRACE timer's SIGALRM stops the command for the signal that armed it
            raise Interrupted(self.signum if self.timer and signum == signal.SIGALRM else signum)

    @contextlib.contextmanager
    def waiting(self):
        """A blocking read: a signal inside raises :class:`Interrupted` (one already caught too)."""
        if self.signum is not None:
            raise Interrupted(self.signum)
        self._waiting = True
        try:
            yield
        finally:
            self._waiting = False

    def pull(self, iterator) -> Iterator:
        """``iterator``'s items, each fetched inside :meth:`waiting`; stops quietly on a signal."""
        it = iter(iterator)
        while True:
            try:
                with self.waiting():
                    item = next(it)
            except StopIteration:
                return
            except Interrupted:
                close = getattr(it, "close", None)
                if close is not None:
                    close()
                return
            yield item

    @property
    def exit_code(self) -> int | None:
        return None if self.signum is None else EXIT_SIGNAL_BASE + int(self.signum)

    def exit_if_signalled(self) -> None:
        """Exit with 128 + the signal number if a signal came."""
        if self.signum is not None:
            import click

            raise click.exceptions.Exit(self.exit_code)


@contextlib.contextmanager
def deferred(on_signal=None, grace: float = GRACE) -> Iterator[Stop]:
    """While inside, SIGINT, SIGTERM and the other :data:`SIGNALS` set ``stop.signum`` (see the module doc) and call
    ``on_signal(signum)`` once, if given; ``grace`` seconds later the first one raises
    :class:`Interrupted` if the block has not ended.

    Outside the main thread (no signals there) it yields a Stop that never fires.
    """
    stop = Stop(on_signal, grace)
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return
    previous = _install(stop._handler)
    try:
        yield stop
    finally:
        if stop.timer:
            signal.setitimer(signal.ITIMER_REAL, 0)
        for s, h in previous.items():
            signal.signal(s, h)


@contextlib.contextmanager
def held() -> Iterator[None]:
    """Every signal in :data:`SIGNALS` held back (on the main thread) while a child process
    starts (the encoder): one that comes then is delivered just after, when the process can
    be stopped, not while it is half started (it would outlive us, its stdin never closed,
    and write its file after ours was removed). Elsewhere this does nothing."""
    hold = threading.current_thread() is threading.main_thread() and hasattr(signal, "pthread_sigmask")
    old = signal.pthread_sigmask(signal.SIG_BLOCK, set(SIGNALS)) if hold else None
    try:
        yield
    finally:
        if hold:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)


class TimeLimit(BaseException):
    """A block ran past its :func:`time_limit` (a BaseException, as KeyboardInterrupt
    is: the command's cleanup runs, its ``except Exception`` does not keep it)."""


@contextlib.contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    """Raise :class:`TimeLimit` in this (the main) thread after ``seconds``: a watchdog
    thread sends it SIGVTALRM, which no command uses and which interrupts a blocking call
    (an ``open`` of a FIFO no one writes). Off the main thread, or 0: no limit. ``mocapctl
    batch`` bounds a take in its own process with it, and a scheduler's answer."""
    if not seconds or threading.current_thread() is not threading.main_thread() \
            or not hasattr(signal, "pthread_kill"):
        yield
        return
    armed = [True]

    def on_signal(_signum, _frame):
        if armed[0]:
            armed[0] = False
            raise TimeLimit()

    main = threading.main_thread().ident
    previous = signal.signal(signal.SIGVTALRM, on_signal)
    timer = threading.Timer(seconds, signal.pthread_kill, (main, signal.SIGVTALRM))
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        armed[0] = False
        timer.cancel()
        timer.join()
        # never back to the default action (which kills) while a late signal may be pending
        signal.signal(signal.SIGVTALRM, previous if callable(previous) else signal.SIG_IGN)
