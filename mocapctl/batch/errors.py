"""The errors of ``mocapctl batch``, in the ``mocapctl.errors`` tree, each with its exit code."""

from __future__ import annotations

from mocapctl.errors import MocapctlError


class BatchError(MocapctlError):
    """A batch cannot run (exit 1): the engine is missing, the cluster cannot be reached."""

    exit_code = 1


class BatchUsageError(BatchError):
    """Bad usage of ``mocapctl batch``: a command that is not file-to-file, an input that
    matches nothing, a template that names an unknown field (exit 2)."""

    exit_code = 2


class MissingEngineError(BatchError):
    """Dask distributed is not installed (exit 1: the installation is at fault)."""

    def __init__(self, name: str):
        super().__init__(f"mocapctl batch needs the Python package {name!r}: "
                         "pip install 'mocapctl[batch]'")
