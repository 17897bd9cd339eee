"""The conventions every layer names: rotation orders, axes, position-channel modes.

Plain constants, no numpy, so command modules can use them in their options
without slowing ``mocapctl --help``. Each is defined here once; the maths
that uses them is in ``formats.rotations`` and ``hal.kinematics``.
"""

#: the six rotation orders a joint's three rotation channels can have
ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")

#: signed coordinate axes, as headers and options spell them
AXES = ("x", "y", "z", "-x", "-y", "-z")

#: axes that can be "up" (a positive axis)
UP_AXES = ("x", "y", "z")

#: the forward axis a take has when only its up axis is known: BVH's Y up faces +Z;
#: Z up (Blender, C3D labs) faces -Y
DEFAULT_FORWARD = {"y": "z", "z": "-y", "x": "z"}

#: what a position channel does to its joint's OFFSET: replaces that axis (Blender) or
#: is added to it (three.js, the 2007 paper's Fig. 8)
POSITION_MODES = ("replace", "add")
