"""The motion-capture hardware abstraction layer: devices, skeletons, kinematics.

Knows devices and nothing of click. Import stays light: numpy-heavy modules
(``hal.kinematics``, the drivers) are imported when first used, and so are
``hal.open`` and ``hal.drivers`` (from ``hal.registry``)::

    import hal
    with hal.open("synth:walk?frames=120") as dev:
        for frame in dev.frames():
            ...
"""

from hal.errors import DeviceError, HalError, KinematicsError, NotSupportedError

__all__ = ["HalError", "DeviceError", "NotSupportedError", "KinematicsError", "open", "drivers"]


def __getattr__(name):
    if name == "open":
        from hal.registry import open

        return open
    if name == "drivers":  # the package hal.drivers, callable: hal.drivers() lists them
        import hal.drivers

        return hal.drivers
    raise AttributeError(f"module 'hal' has no attribute {name!r}")
