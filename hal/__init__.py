"""The motion-capture hardware abstraction layer: devices, skeletons, kinematics.

Knows devices and nothing of click. Import stays light: numpy-heavy modules
(``hal.kinematics``, the drivers) are imported when first used.
"""

from hal.errors import DeviceError, HalError, KinematicsError, NotSupportedError

__all__ = ["HalError", "DeviceError", "NotSupportedError", "KinematicsError"]
