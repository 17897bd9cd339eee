"""``python -m mocapctl`` and the ``mocapctl`` script.

The CLI edge is imported inside ``run`` so that a Ctrl-C while click and the
rest load (the first ~30 ms) ends with exit status 130, not a traceback; and
once the exit status is decided, a late signal is ignored instead of turning
the exit into a traceback. Nothing is imported at this module's top, not even
``signal``: a Ctrl-C there would come before ``run``'s ``try``.
"""

_SIGINT = 2  # signal.SIGINT on every platform Python runs on


def run() -> None:
    try:
        from mocapctl.cli import main

        main()
        code = 0
    except SystemExit as e:
        code = e.code
    except KeyboardInterrupt as e:  # before the CLI's handlers, or while its exit unwinds
        code = 128 + int(getattr(e, "signum", _SIGINT))
    import signal
    import sys

    for name in ("SIGINT", "SIGTERM", "SIGHUP", "SIGQUIT", "SIGUSR1", "SIGUSR2", "SIGALRM"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_IGN)
    sys.exit(code)


if __name__ == "__main__":
    run()
