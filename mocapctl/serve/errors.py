"""The errors ``mocapctl serve`` raises, in the ``mocapctl.errors`` tree: bad usage (a bad
endpoint, options that do not go together) or a failure at run time."""

from __future__ import annotations

from mocapctl.errors import MocapctlError


class ServeError(MocapctlError):
    """Bad usage of ``serve``: a bad ``--listen`` endpoint, a take VMC cannot send (exit 2)."""

    exit_code = 2


class ServeRuntimeError(ServeError):
    """``serve`` failed at run time: it cannot listen there (the port is taken) or send there
    (no route to an ``osc://`` receiver), or the one client of ``--backpressure block`` left
    before the end of the take (exit 1)."""

    exit_code = 1
