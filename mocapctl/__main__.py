"""``python -m mocapctl`` and the ``mocapctl`` script.

The CLI edge is imported inside ``run`` so that a Ctrl-C while click and the
rest load (the first ~30 ms) ends with exit status 130, not a traceback.
"""

import sys


def run() -> None:
    try:
        from mocapctl.cli import main
    except KeyboardInterrupt:
        sys.exit(130)
    main()


if __name__ == "__main__":
    run()
