"""The HAL's exception tree, one root for everything a device can raise (after PEP 249).

    HalError
    ├── DeviceError          a device cannot be opened or driven (missing file,
    │   │                    unknown scheme, bad option, wrong state)
    │   └── NotSupportedError  the device does not offer this operation
    └── KinematicsError      a skeleton and its data do not fit together
"""

from __future__ import annotations


class HalError(Exception):
    """Root of every error the HAL raises."""


class DeviceError(HalError):
    """A device cannot be opened or driven; the message says what would have worked."""


class NotSupportedError(DeviceError):
    """The device does not offer this (optional) operation."""


class KinematicsError(HalError):
    """A skeleton and its motion data do not fit together."""
