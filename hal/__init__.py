"""The motion-capture hardware abstraction layer: devices, skeletons, kinematics.

Knows devices and nothing of click. It sits on ``formats`` (the take model,
the file formats, and the maths both layers need: ``formats.rotations``,
``formats.jit``, ``formats.units``) and below ``mocapctl``, which it never
imports. Its modules:

* ``hal.device``: ``Device`` (the paper's IMoCapDevice) and its capture loop,
  ``Header`` (re-exported from ``formats.model``), ``DeviceCaps``, ``Frame``: what a
  driver subclasses and returns;
* ``hal.options``: ``Option``, the common options and the parsing of option
  values; ``hal.buffer``: the capture buffer (MoCapClass); ``hal.pacing``: the
  realtime schedule; ``hal.pump``: the one path from a device to a stream
  (``pump(device, sink, stop)``, ``record(frame)``);
* ``hal.registry``: URI schemes to drivers (``hal.drivers``, plug-ins);
* ``hal.errors``, ``hal.skeletons``, ``hal.kinematics`` (forward kinematics),
  ``hal.ik`` (inverse kinematics).

Import stays light: numpy-heavy modules (``hal.kinematics``, the drivers) are
imported when first used, and so are ``hal.open`` and ``hal.query_drivers``
(from ``hal.registry``)::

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
