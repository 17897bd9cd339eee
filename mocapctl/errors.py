"""The root of every error the ``mocapctl`` library raises of its own, after ``hal.errors``.

    MocapctlError             exit 1: a failure at run time
    ├── RenderError           exit 2: the take cannot be rendered as asked (raster/)
    │   └── EncoderError      exit 1: the encoder failed, or wrote less than asked
    ├── BatchError            exit 1: the engine is missing, the cluster cannot be reached (batch/)
    │   ├── BatchUsageError   exit 2
    │   ├── MissingEngineError
    │   └── ManifestLockedError
    ├── ServeError            exit 2: bad usage of ``serve`` (serve/)
    │   └── ServeRuntimeError exit 1: it cannot listen or send there, the client left early
    ├── ViewError             exit 1: the viewer cannot serve (view/)
    ├── OutputExistsError     exit 1: an output exists, no ``--force`` (files)
    └── OutputNameError       exit 2: a stream named like a file of another format (files)

Each class sets its ``exit_code`` (2 bad input or usage, 1 a failure at run time);
``mocapctl.messages.classify`` reads it, as it reads that of ``formats``' and ``hal``'s
errors. Where a mocapctl error narrows one of theirs (``ConvertError`` a ``FormatError``,
``FilterError`` a ``StreamError``), it stays in their tree.
"""

from __future__ import annotations


class MocapctlError(Exception):
    """Root of the errors of mocapctl's own library modules."""

    exit_code = 1
