"""The HAL's exception tree, one root for everything a device can raise (after PEP 249).

    HalError
    ├── DeviceError          a device cannot be opened or driven (missing file,
    │   │                    unknown scheme, bad option, wrong state)
    │   ├── NotSupportedError  the device does not offer this operation
    │   └── DeviceUnavailableError  nothing answers (no server, no sender in time): exit 1
    └── KinematicsError      a skeleton and its data do not fit together

Each carries the exit code the CLI ends with (``exit_code``): 2 where the input
(a URI, an option, the data) is wrong, 1 for a failure at run time.
"""

from __future__ import annotations


class HalError(Exception):
    """Root of every error the HAL raises."""

    exit_code = 1


class DeviceError(HalError):
    """A device cannot be opened or driven; the message says what would have worked."""

    exit_code = 2


class NotSupportedError(DeviceError):
    """The device does not offer this (optional) operation."""


class DeviceUnavailableError(DeviceError):
    """The device is not there at run time: a server that does not answer, a sender that
    sends nothing in time, a port already taken."""

    exit_code = 1


class KinematicsError(HalError):
    """A skeleton and its motion data do not fit together."""

    exit_code = 2
