"""The motion-capture hardware abstraction layer: devices, skeletons, kinematics.

Knows devices and nothing of click. Two modules are leaves that import
nothing else of hal: ``formats.rotations`` (Euler/matrix/quaternion maths) and
``formats.jit`` (the numba decorator); ``formats`` uses them too (the ASF reader's
rotations, the BVH parser's kernels) without reaching into devices. Import stays light: numpy-heavy modules
(``hal.kinematics``, the drivers) are imported when first used, and so are
``hal.open`` and ``hal.query_drivers`` (from ``hal.registry``)::

    import hal
    with hal.open("synth:walk?frames=120") as dev:
        for frame in dev.frames():
            ...
"""

from hal.errors import DeviceError, HalError, KinematicsError, NotSupportedError

__all__ = ["HalError", "DeviceError", "NotSupportedError", "KinematicsError", "open", "query_drivers"]


def __getattr__(name):
    if name == "open":
        from hal.registry import open

        return open
    if name == "query_drivers":
        from hal.registry import query_drivers

        return query_drivers
    raise AttributeError(f"module 'hal' has no attribute {name!r}")
