"""The conventions every layer names: rotation orders, axes, position-channel modes,
and which side of a body a joint or marker name is on (:func:`side_of`).

Plain constants and string rules, no numpy, so command modules can use them in
their options without slowing ``mocapctl --help``. Each is defined here once; the maths
that uses them is in ``formats.rotations`` and ``hal.kinematics``.
"""

import re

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


# -- sides of a body, from names ------------------------------------------------

#: what :func:`side_of` returns (render's palette and the browser viewer index by these)
LEFT, CENTRE, RIGHT = 0, 1, 2

# the CMU ASF bone names after their l/r prefix (lhumerus, rfemur ...)
_ASF_PARTS = {"hipjoint", "femur", "tibia", "foot", "toes", "clavicle", "humerus", "radius",
              "wrist", "hand", "fingers", "thumb"}
_SEPARATORS = re.compile(r"[_.\- ]+")


def side_of(name: str) -> int:
    """LEFT, RIGHT or CENTRE from a joint or marker name.

    Left (the same with Right/R for right): ``LeftArm``, ``mixamorig:LeftHand``
    (Mixamo; a namespace before ``:`` is ignored), ``LHipJoint``, ``LASI``,
    ``LKNE`` (Plug-in Gait), ``L_IAS``, ``LShoulderTop`` (Qualisys),
    ``L.ASIS``, ``L.Knee`` (OpenSim), ``lThigh``, ``lShldr``, ``lCollar``
    (DAZ), ``L_Foot``, ``hand.L``, ``Foot_l``, ``Bip01_L_Thigh``,
    ``lhumerus`` (CMU ASF). A one-letter prefix counts only before a capital,
    a digit or a separator, so ``LowerBack``, ``Root`` and ``lowerback`` are
    centre, as are ``C7``, ``STRN``, ``Hips``.
    """
    base = name.rsplit(":", 1)[-1].strip()
    low = base.lower()
    if not low:
        return CENTRE
    tokens = [t for t in _SEPARATORS.split(low) if t]
    for word, letter, side in (("left", "l", LEFT), ("right", "r", RIGHT)):
        if word in tokens or letter in tokens:  # Bip01_L_Thigh, hand.L, L_Foot, L.ASIS, BN_Ear_R_01
            return side
        if low.startswith(word):  # LeftArm, leftFoot
            return side
        if low[0] == letter and len(low) > 1:
            nxt = base[1]
            if nxt.isupper() or nxt.isdigit():  # LHipJoint, LASI, R1; DAZ's lThigh, rShldr
                return side
            if low[1:] in _ASF_PARTS:  # lhumerus, rfemur
                return side
    return CENTRE
