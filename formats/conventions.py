"""The conventions every layer names: rotation orders, axes (and a take's up and forward
axes when it does not say them all: :func:`resolve_axes`), position-channel modes, and
which side of a body a joint or marker name is on (:func:`side_of`).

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


def _axis(name: str) -> str:
    axis = str(name).strip().lower()
    if axis not in AXES:
        raise ValueError(f"axis {name!r} is not one of {', '.join(AXES)}")
    return axis


def perpendicular(a: str, b: str) -> bool:
    """Whether two axes (``AXES`` spellings) are perpendicular: along different letters."""
    return _axis(a)[-1] != _axis(b)[-1]


def resolve_axes(up: str | None = None, forward: str | None = None, declared_up: str | None = None,
                 declared_forward: str | None = None,
                 message: str = "the up and forward axes must be perpendicular: --forward {forward} and --up {up}",
                 ) -> tuple[str, str]:
    """A take's ``(up, forward)`` axes, lower case: ``up`` as given (an option), else as declared
    (``declared_up``: a header's), else BVH's Y up (the HAL's convention); ``forward`` as given,
    else the declared one if it is perpendicular to that up axis, else the one that goes with
    the up axis (``DEFAULT_FORWARD``: Z for Y up, -Y for Z up). So an up axis given over a
    header's keeps the header's forward when the two still make a pair.

    A given ``forward`` along the up axis is a ValueError worded by ``message`` (``{up}``,
    ``{forward}``: the axes); so is a name not in ``AXES``."""
    up = _axis(up or declared_up or "y")
    if forward is None:
        keep = declared_forward is not None and perpendicular(declared_forward, up)
        forward = declared_forward if keep else DEFAULT_FORWARD[up[-1]]
    elif not perpendicular(forward, up):
        raise ValueError(message.format(up=up, forward=str(forward).lower()))
    return up, _axis(forward)


# -- sides of a body, from names ------------------------------------------------

#: what :func:`side_of` returns (render's palette and the browser viewer index by these)
LEFT, CENTRE, RIGHT = 0, 1, 2

_WORDS = {"left": LEFT, "l": LEFT, "right": RIGHT, "r": RIGHT}
_LETTER = {"l": LEFT, "r": RIGHT}
_OTHER = {"l": "r", "r": "l", "L": "R", "R": "L"}
# body parts after a lower-case l/r (CMU ASF's lhumerus, rfemur ...): what a name alone is
# read by; in a take, any lower-case name whose mirror is there too (lknee beside rknee) is sided
_PARTS = {"hipjoint", "femur", "tibia", "foot", "toes", "clavicle", "humerus", "radius",
          "wrist", "hand", "fingers", "thumb", "hip", "knee", "ankle", "heel", "toe", "shoulder",
          "elbow", "arm", "forearm", "leg", "thigh", "shin", "eye"}
_SEPARATORS = re.compile(r"[_.\- ]+")
_CAMEL = re.compile(r"[A-Z]?[a-z]+|[A-Z]+(?![a-z])|\d+")  # LeftUpLeg -> Left Up Leg; lThigh -> l Thigh
_SUFFIXED = re.compile(r"([A-Z][A-Z0-9]*[A-Z])([a-z])")  # ASISl, EPICm, STYLr: an upper-case stem, one letter


class _Names:
    """What the other names of a take say about a name's one-letter side spellings."""

    def __init__(self, bases: list[str]):
        self.bases = set(bases)
        self.suffixes: dict[str, set[str]] = {}  # upper-case stem -> the letters after it (ASIS: l, r)
        for base in bases:
            for token in _SEPARATORS.split(base):
                m = _SUFFIXED.fullmatch(token)
                if m:
                    self.suffixes.setdefault(m[1], set()).add(m[2])
        prefixed = {b for b in self.bases if _prefixed(b)}
        # sides spelt as suffixes (ASISl, ASISr) and never as prefixes (LASI, RASI): a leading
        # L or R is part of the name (Vicon's LARMm, the lower arm's medial marker)
        self.suffix_sides = (any({"l", "r"} <= s for s in self.suffixes.values())
                             and not any(_OTHER[b[0]] + b[1:] in prefixed for b in prefixed))


def _base(name: str) -> str:
    return name.rsplit(":", 1)[-1].strip()  # a namespace or subject (mixamorig:, Daphnee:) is not the name


def _prefixed(base: str) -> bool:
    return len(base) > 1 and base[0] in "LR" and (base[1].isupper() or base[1].isdigit())


def _side(base: str, names: _Names) -> int:
    low = base.lower()
    if not low:
        return CENTRE
    tokens = _SEPARATORS.split(base)
    for token in tokens:  # Bip01_L_Thigh, hand.L, L.ASIS, l asis, LeftArm, ShoulderLeft, lThigh, LHipJoint
        words = _CAMEL.findall(token)
        for w, after in zip(words, words[1:] + [""]):
            if w.lower() in _WORDS and not after.isdigit():  # not L5 (a lumbar vertebra)
                return _WORDS[w.lower()]
    for word, side in (("left", LEFT), ("right", RIGHT)):
        if low.startswith(word):  # LEFTHIP, leftfoot
            return side
    mirror = _OTHER.get(base[0], "") + base[1:]
    stem = tokens[0]  # ltoes of ltoes_End
    if stem[0] in "lr" and stem[1:].isalpha() and stem[1:].islower():  # lhumerus, rfemur; not lowerback
        if stem[1:] in _PARTS or mirror in names.bases:
            return _LETTER[stem[0]]
    if _prefixed(base):  # Plug-in Gait's LASI, RKNE, OpenSim's RUA1; L5 is a lumbar vertebra
        if mirror in names.bases or not (base[1:].isdigit() or names.suffix_sides):
            return _LETTER[base[0].lower()]
    for token in tokens:  # ASISl, ASISr; not EPICl beside EPICm (lateral, medial), STYLr beside STYLu
        m = _SUFFIXED.fullmatch(token)
        if m and m[2] in "lr":
            others = names.suffixes.get(m[1], {m[2]}) - {m[2]}
            if _OTHER[m[2]] in others or not others:
                return _LETTER[m[2]]
    return CENTRE


def sides_of(names) -> list[int]:
    """LEFT, RIGHT or CENTRE of each of a take's point names: the side rule, which render,
    view and every other user of sides call.

    A name says its side in one of these spellings (the same with Right/R/r for right),
    after a namespace or subject prefix (``mixamorig:``, ``Daphnee:``) is removed:

    * a word ``Left`` (``LeftArm``, ``ShoulderLeft``, ``left_hip``, ``LEFTHIP``);
    * a one-letter word ``L``/``l`` between separators or before a capital (``L_IAS``,
      ``L.ASIS``, ``l asis``, ``hand.L``, ``foot_l``, ``Bip01_L_Thigh``, ``LHipJoint``,
      DAZ's ``lThigh``, ``lShldr``);
    * ``l`` before a lower-case body part (CMU ASF's ``lhumerus``, ``lfemur``; a take's
      ``lknee`` beside ``rknee``) — so ``lowerback`` and ``root`` stay centre;
    * ``L`` before an upper-case stem (Plug-in Gait's ``LASI``, ``LKNE``, ``LT1``), not
      ``L1``..``L5`` (lumbar vertebrae) unless ``R1`` is there too;
    * ``l`` after an upper-case stem (``ASISl``), when the take has ``ASISr`` too or no
      other letter after that stem.

    The other names settle the one-letter spellings that are sometimes not sides: a take
    that spells its sides ``ASISl``/``ASISr`` and has no ``LASI``/``RASI`` pair reads
    ``LARMm`` as the lower arm's medial marker (centre), and ``EPICl`` beside ``EPICm``
    or ``STYLr`` beside ``STYLu`` as lateral/medial, radial/ulnar: centre. Centre too:
    ``C7``, ``STRN``, ``CLAV``, ``T10``, ``Hips``, ``LowerBack``, ``Spine``, ``root``.
    """
    bases = [_base(str(n)) for n in names]
    context = _Names(bases)
    return [_side(b, context) for b in bases]


def side_of(name: str) -> int:
    """LEFT, RIGHT or CENTRE of one name read alone (:func:`sides_of` of ``[name]``); a
    take's names are better read together, by :func:`sides_of`."""
    return sides_of([name])[0]
