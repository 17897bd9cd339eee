"""The canonical humanoid: Unity's ``HumanBodyBones``, and maps from our skeletons' names to it.

Tools that exchange a humanoid pose over the network (VMC, Unity, VTuber
applications) name its bones as Unity's ``HumanBodyBones`` enum does:
``Hips``, ``Spine``, ``Chest``, ``UpperChest``, ``Neck``, ``Head``,
``LeftShoulder`` (the collar bone), ``LeftUpperArm``, ``LeftLowerArm``,
``LeftHand``, ``LeftUpperLeg``, ``LeftLowerLeg``, ``LeftFoot``, ``LeftToes``,
the fingers, eyes and jaw. :data:`BONES` lists them in the enum's order,
:data:`PARENTS` gives each its parent in Unity's humanoid hierarchy.

Skeletons name the same joints in several *schemes* (naming conventions), and
one name can mean different bones in two of them: ``LeftShoulder`` is the
collar bone in Mixamo and in CMU's MotionBuilder BVH, but the upper arm in
the Biovision/paper style where ``LeftCollar`` is the collar bone. So a name
is mapped within a scheme, and :func:`detect_scheme` picks the scheme that
finds most of a skeleton's :data:`CORE` bones (the hips, the spine, the upper
and lower arms and legs), then the one that knows most of its names: a scheme
that knows many finger names and misses the arms is the wrong one. :data:`TABLES` holds one table per scheme,
``{source name, lower case: Unity bone}``; a new scheme is one more entry.
Names are matched case-insensitively after dropping a namespace prefix
(``mixamorig:LeftArm`` -> ``LeftArm``, ``Armature|Hips`` -> ``Hips``).

The API::

    map_names(names, scheme=None) -> {source name: Unity bone}  # the ones that map
    canonical_name(name, scheme=None) -> Unity bone or None
    detect_scheme(names) -> scheme name or None

:func:`map_names` is one to one: when two names of a skeleton map to the
same bone (a skeleton with both ``LeftShoulder`` and ``LeftUpArm``), the
first in joint order wins. End Sites map to nothing.
"""

from __future__ import annotations

from typing import Iterable

# Unity's HumanBodyBones, in the enum's order (0 Hips ... 54 UpperChest; LastBone left out).
_FINGERS = ("Thumb", "Index", "Middle", "Ring", "Little")
_PHALANGES = ("Proximal", "Intermediate", "Distal")

BONES: tuple[str, ...] = (
    "Hips", "LeftUpperLeg", "RightUpperLeg", "LeftLowerLeg", "RightLowerLeg", "LeftFoot",
    "RightFoot", "Spine", "Chest", "Neck", "Head", "LeftShoulder", "RightShoulder",
    "LeftUpperArm", "RightUpperArm", "LeftLowerArm", "RightLowerArm", "LeftHand", "RightHand",
    "LeftToes", "RightToes", "LeftEye", "RightEye", "Jaw",
    *(f"{side}{finger}{phalanx}" for side in ("Left", "Right") for finger in _FINGERS
      for phalanx in _PHALANGES),
    "UpperChest",
)

# The bones a Unity humanoid avatar cannot do without.
REQUIRED: frozenset[str] = frozenset((
    "Hips", "Spine", "Head", "LeftUpperLeg", "RightUpperLeg", "LeftLowerLeg", "RightLowerLeg",
    "LeftFoot", "RightFoot", "LeftUpperArm", "RightUpperArm", "LeftLowerArm", "RightLowerArm",
    "LeftHand", "RightHand",
))

# The bones that carry a figure's motion: the hips, the spine, the upper and lower legs and arms.
# Scheme detection counts them first; a retarget refuses to leave one of the target's behind.
CORE: frozenset[str] = frozenset((
    "Hips", "Spine", "LeftUpperLeg", "LeftLowerLeg", "RightUpperLeg", "RightLowerLeg",
    "LeftUpperArm", "LeftLowerArm", "RightUpperArm", "RightLowerArm",
))


def _parents() -> dict[str, str | None]:
    parents: dict[str, str | None] = {
        "Hips": None, "Spine": "Hips", "Chest": "Spine", "UpperChest": "Chest",
        "Neck": "UpperChest", "Head": "Neck", "LeftEye": "Head", "RightEye": "Head", "Jaw": "Head",
    }
    for side in ("Left", "Right"):
        chain = ("Hips", "UpperLeg", "LowerLeg", "Foot", "Toes")
        for parent, bone in zip(chain, chain[1:]):
            parents[side + bone] = parent if parent == "Hips" else side + parent
        chain = ("UpperChest", "Shoulder", "UpperArm", "LowerArm", "Hand")
        for parent, bone in zip(chain, chain[1:]):
            parents[side + bone] = parent if parent == "UpperChest" else side + parent
        for finger in _FINGERS:
            parent = f"{side}Hand"
            for phalanx in _PHALANGES:
                parents[f"{side}{finger}{phalanx}"] = parent
                parent = f"{side}{finger}{phalanx}"
    return {bone: parents[bone] for bone in BONES}


PARENTS: dict[str, str | None] = _parents()  # every bone's parent in Unity's hierarchy


def _sided(pairs: Iterable[tuple[str, str]], left: str, right: str) -> dict[str, str]:
    """``("{s}Arm", "UpperArm")`` -> both sides: ``leftarm: LeftUpperArm``, ``rightarm: ...``.

    ``{s}`` in the source name is replaced by ``left``/``right`` (``"Left"``, ``"l"``...).
    """
    table = {}
    for source, bone in pairs:
        for prefix, side in ((left, "Left"), (right, "Right")):
            table[source.replace("{s}", prefix).lower()] = side + bone
    return table


def _table(centre: dict[str, str], sided: Iterable[tuple[str, str]], left="Left",
           right="Right") -> dict[str, str]:
    table = {k.lower(): v for k, v in centre.items()}
    table.update(_sided(sided, left, right))
    return table


_MIXAMO_FINGERS = [(f"{{s}}Hand{src}{n}", f"{dst}{_PHALANGES[n - 1]}")
                   for src, dst in (("Thumb", "Thumb"), ("Index", "Index"), ("Middle", "Middle"),
                                    ("Ring", "Ring"), ("Pinky", "Little"))
                   for n in (1, 2, 3)]

TABLES: dict[str, dict[str, str]] = {
    # Unity's own names (what VMC carries): each maps to itself.
    "unity": {bone.lower(): bone for bone in BONES},
    # Mixamo (mixamorig:*), and the MotionBuilder-style names many BVH exporters share.
    "mixamo": _table({"Hips": "Hips", "Spine": "Spine", "Spine1": "Chest", "Spine2": "UpperChest",
                      "Neck": "Neck", "Head": "Head"},
                     [("{s}Shoulder", "Shoulder"), ("{s}Arm", "UpperArm"),
                      ("{s}ForeArm", "LowerArm"), ("{s}Hand", "Hand"),
                      ("{s}UpLeg", "UpperLeg"), ("{s}Leg", "LowerLeg"), ("{s}Foot", "Foot"),
                      ("{s}ToeBase", "Toes"), ("{s}Eye", "Eye"), *_MIXAMO_FINGERS]),
    # CMU's MotionBuilder-friendly BVH (cgspeed): LowerBack/Spine/Spine1, LHipJoint, Neck1;
    # LeftHandIndex1 (the fingers, past LeftFingerBase) as Mixamo names the index finger.
    "cmu-bvh": _table({"Hips": "Hips", "LowerBack": "Spine", "Spine": "Chest",
                       "Spine1": "UpperChest", "Neck": "Neck", "Head": "Head"},
                      [("{s}Shoulder", "Shoulder"), ("{s}Arm", "UpperArm"),
                       ("{s}ForeArm", "LowerArm"), ("{s}Hand", "Hand"), ("{s}HandIndex1", "IndexProximal"),
                       ("{s}UpLeg", "UpperLeg"), ("{s}Leg", "LowerLeg"), ("{s}Foot", "Foot"),
                       ("{s}ToeBase", "Toes")]),
    # CMU's Daz-friendly BVH (cgspeed): hip, abdomen, chest, lCollar, lShldr, lThigh ...
    "cmu-daz": _table({"hip": "Hips", "abdomen": "Spine", "chest": "Chest", "neck": "Neck",
                       "head": "Head"},
                      [("{s}Collar", "Shoulder"), ("{s}Shldr", "UpperArm"),
                       ("{s}ForeArm", "LowerArm"), ("{s}Hand", "Hand"), ("{s}Thigh", "UpperLeg"),
                       ("{s}Shin", "LowerLeg"), ("{s}Foot", "Foot"), ("{s}Toe", "Toes")],
                      left="l", right="r"),
    # CMU's ASF/AMC (Vicon): root, lowerback, lfemur, lhumerus ... (a joint sits at its bone's start).
    "cmu-asf": _table({"root": "Hips", "lowerback": "Spine", "upperback": "Chest",
                       "thorax": "UpperChest", "lowerneck": "Neck", "head": "Head"},
                      [("{s}clavicle", "Shoulder"), ("{s}humerus", "UpperArm"),
                       ("{s}radius", "LowerArm"), ("{s}wrist", "Hand"), ("{s}femur", "UpperLeg"),
                       ("{s}tibia", "LowerLeg"), ("{s}foot", "Foot"), ("{s}toes", "Toes")],
                      left="l", right="r"),
    # Biovision and the paper (data/walk.bvh): LeftCollar is the collar bone, LeftShoulder the
    # upper arm; the first torso joint (Chest) is Unity's Spine.
    "biovision": _table({"Hips": "Hips", "Chest": "Spine", "Chest2": "Chest",
                         "Chest3": "UpperChest", "Neck": "Neck", "Head": "Head"},
                        [("{s}Collar", "Shoulder"), ("{s}Shoulder", "UpperArm"),
                         ("{s}UpArm", "UpperArm"), ("{s}Elbow", "LowerArm"),
                         ("{s}LowArm", "LowerArm"), ("{s}Wrist", "Hand"), ("{s}Hand", "Hand"),
                         ("{s}Hip", "UpperLeg"), ("{s}UpLeg", "UpperLeg"), ("{s}Knee", "LowerLeg"),
                         ("{s}LowLeg", "LowerLeg"), ("{s}Ankle", "Foot"), ("{s}Foot", "Foot"),
                         ("{s}Toe", "Toes")]),
}

_RIGIFY_FINGERS = [(f"DEF-{src}.0{n}{{s}}", f"{dst}{_PHALANGES[n - 1]}")
                   for src, dst in (("thumb", "Thumb"), ("f_index", "Index"), ("f_middle", "Middle"),
                                    ("f_ring", "Ring"), ("f_pinky", "Little"))
                   for n in (1, 2, 3)]
_DAZ_FINGERS = [(f"{{s}}{src}{n}", f"{dst}{_PHALANGES[n - 1]}")
                for src, dst in (("Thumb", "Thumb"), ("Index", "Index"), ("Mid", "Middle"),
                                 ("Ring", "Ring"), ("Pinky", "Little"))
                for n in (1, 2, 3)]
_SMPL = {"pelvis": "Hips", "spine1": "Spine", "spine2": "Chest", "spine3": "UpperChest", "neck": "Neck",
         "head": "Head", "jaw": "Jaw"}
# SMPL names a joint after where it sits: the hip joint starts the upper leg, the knee the lower leg
_SMPL_SIDED = [("{s}collar", "Shoulder"), ("{s}shoulder", "UpperArm"), ("{s}elbow", "LowerArm"),
               ("{s}wrist", "Hand"), ("{s}hip", "UpperLeg"), ("{s}knee", "LowerLeg"), ("{s}ankle", "Foot"),
               ("{s}foot", "Toes"), ("{s}eye", "Eye")]

TABLES.update({
    # Blender's Rigify: the deform bones (DEF-*) that a rig exports; .001 twist halves map to nothing.
    "rigify": _table({"DEF-spine": "Hips", "DEF-spine.001": "Spine", "DEF-spine.002": "Chest",
                      "DEF-spine.003": "UpperChest", "DEF-spine.004": "Neck", "DEF-spine.006": "Head",
                      "DEF-jaw": "Jaw"},
                     [("DEF-shoulder{s}", "Shoulder"), ("DEF-upper_arm{s}", "UpperArm"),
                      ("DEF-forearm{s}", "LowerArm"), ("DEF-hand{s}", "Hand"),
                      ("DEF-thigh{s}", "UpperLeg"), ("DEF-shin{s}", "LowerLeg"), ("DEF-foot{s}", "Foot"),
                      ("DEF-toe{s}", "Toes"), ("DEF-eye{s}", "Eye"), *_RIGIFY_FINGERS],
                     left=".L", right=".R"),
    # SMPL / SMPL-X body joints, as the papers name them (left_hip) and as BVH exports do (L_Hip).
    "smpl": {**_table(_SMPL, _SMPL_SIDED, left="left_", right="right_"),
             **_table(_SMPL, _SMPL_SIDED, left="L_", right="R_")},
    # DAZ Genesis 3/8 figures: hip, abdomenLower ... lShldrBend, lForearmBend, lThighBend (the Twist
    # bones map to nothing).
    "daz": _table({"hip": "Hips", "abdomenLower": "Spine", "chestLower": "Chest", "chestUpper": "UpperChest",
                   "neckLower": "Neck", "head": "Head", "lowerJaw": "Jaw"},
                  [("{s}Collar", "Shoulder"), ("{s}ShldrBend", "UpperArm"), ("{s}ForearmBend", "LowerArm"),
                   ("{s}Hand", "Hand"), ("{s}ThighBend", "UpperLeg"), ("{s}Shin", "LowerLeg"),
                   ("{s}Foot", "Foot"), ("{s}Toe", "Toes"), ("{s}Eye", "Eye"), *_DAZ_FINGERS],
                  left="l", right="r"),
})


def _key(name: str) -> str:
    """The lookup key of a joint name: namespace prefix dropped, lower case."""
    for sep in (":", "|"):
        name = name.rpartition(sep)[2]
    return name.strip().lower()


#: namespaces that name their scheme (``mixamorig:Hips``): worth one bone more in detection,
#: which settles a tie (Mixamo and CMU's BVH share most names, and read Spine differently)
NAMESPACES: dict[str, str] = {"mixamorig": "mixamo"}


def scheme_scores(names: Iterable[str]) -> dict[str, tuple[int, int]]:
    """``{scheme: (how many distinct CORE bones, how many distinct bones its table finds among
    names)}``, in :data:`TABLES` order; the second counts one more for a scheme whose namespace
    the names carry (:data:`NAMESPACES`). Compared as tuples: core bones first."""
    names = list(names)
    keys = {_key(n) for n in names}
    spaces = {NAMESPACES.get(n.partition(":")[0].lower()) for n in names if ":" in n}
    scores = {}
    for scheme, table in TABLES.items():
        bones = set(map(table.get, keys)) - {None}
        scores[scheme] = (len(bones & CORE), len(bones) + (scheme in spaces))
    return scores


def detect_scheme(names: Iterable[str]) -> str | None:
    """The scheme whose table finds most of the :data:`CORE` bones among ``names``, of those the
    one that knows most of the names; None if none knows any.

    A tie goes to the scheme listed first in :data:`TABLES`.
    """
    best, best_score = None, (0, 0)
    for scheme, score in scheme_scores(names).items():
        if score > best_score:
            best, best_score = scheme, score
    return best


def _scheme_table(scheme: str) -> dict[str, str]:
    try:
        return TABLES[scheme]
    except KeyError:
        raise ValueError(f"unknown humanoid naming scheme {scheme!r} "
                         f"(known: {', '.join(TABLES)})") from None


def canonical_name(name: str, scheme: str | None = None) -> str | None:
    """The Unity bone ``name`` stands for, or None.

    Without a ``scheme``, a Unity bone name is itself, and any other name
    maps only where every scheme that knows it agrees (``LeftArm`` ->
    ``LeftUpperArm``; ``LeftElbow`` -> ``LeftLowerArm``); a name the schemes
    disagree on is read as the Unity name it is spelt as. To map a whole
    skeleton, :func:`map_names` (which detects the scheme) is the better call.
    """
    key = _key(name)
    if scheme is not None:
        return _scheme_table(scheme).get(key)
    if key in TABLES["unity"]:
        return TABLES["unity"][key]
    found = {table[key] for table in TABLES.values() if key in table}
    return found.pop() if len(found) == 1 else None


def map_names(names: Iterable[str], scheme: str | None = None) -> dict[str, str]:
    """``{source name: Unity bone}`` for the names that map, one to one, in the order given.

    ``scheme`` None: :func:`detect_scheme` picks it. Names that map to
    nothing (End Sites, twist bones, props) are left out; the caller lists
    them (``[n for n in names if n not in mapping]``).
    """
    names = list(names)
    if scheme is None:
        scheme = detect_scheme(names)
        if scheme is None:
            return {}
    table = _scheme_table(scheme)
    out: dict[str, str] = {}
    taken: set[str] = set()
    for name in names:
        bone = table.get(_key(name))
        if bone is not None and bone not in taken:
            out[name] = bone
            taken.add(bone)
    return out


def nearest_parent(bone: str, present: Iterable[str]) -> str | None:
    """The closest ancestor of ``bone`` in Unity's hierarchy that is among ``present``; None if none."""
    present = set(present)
    parent = PARENTS[bone]
    while parent is not None and parent not in present:
        parent = PARENTS[parent]
    return parent
