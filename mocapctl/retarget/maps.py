"""Which target joint follows which source joint: the bone map of a retarget.

Bone maps go through one canonical humanoid, Unity's ``HumanBodyBones``
(``hal.humanoid``: a table per naming scheme, CMU, Mixamo, Rigify ``DEF-*``,
SMPL, DAZ, Biovision, the VMC/Unity names): a target joint follows the source
joint that stands for the same bone. ``--map`` is

* absent: each side's scheme detected from its names, the one that finds most
  core bones (``hal.humanoid.CORE``: hips, spine, upper and lower arms and
  legs), then most names (FilterError where two schemes fit equally well and
  read the names differently); when the two skeletons share more joint names
  than bones, the same names instead (a skeleton onto itself or a copy of it);
* ``SCHEME`` (both sides) or ``SOURCE:TARGET`` (``cmu-bvh:mixamo``; ``auto``
  for a side to detect): the schemes named;
* ``names``: joints of the same name follow each other;
* a JSON file (``map.json``): an object ``{"source joint": "target joint", ...}``;
  a value ``null`` leaves the source joint out.

Every core bone of the target must follow a source joint: a map that leaves
one behind (the arms of a CMU figure in a T-pose while its legs walk) is
refused, naming the bones, unless it is a map.json, which says so itself
(the filter notes the core bones it leaves at their rest).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

from formats.errors import quote
from formats.model import Skeleton
from mocapctl.filters.driver import FilterError


@dataclass
class BoneMap:
    """The pairs ``(target joint, source joint)`` and what was left out."""

    pairs: list[tuple[int, int]]
    how: str  # what made it: "names", "map.json", ...
    unmapped_source: list[str] = field(default_factory=list)  # source joints with channels no target follows
    canonical_source: dict[int, str] = field(default_factory=dict)  # joint -> humanoid bone, where known
    canonical_target: dict[int, str] = field(default_factory=dict)

    def unfollowed_core(self, target: Skeleton) -> list[str]:
        """The target's core bones (``hal.humanoid.CORE``) that follow no source joint, as
        ``"Bone (joint)"``, in Unity's bone order."""
        from hal import humanoid

        followed = {t for t, _ in self.pairs}
        left = {bone: target.names[j] for j, bone in self.canonical_target.items()
                if bone in humanoid.CORE and j not in followed}
        return [f"{bone} ({left[bone]})" for bone in humanoid.BONES if bone in left]


def _unmapped(source: Skeleton, pairs) -> list[str]:
    used = {s for _, s in pairs}
    return [j.name for i, j in enumerate(source.joints)
            if i not in used and any(c.endswith("rotation") for c in j.channels)]


def read_map_file(path: str) -> dict[str, str | None]:
    """``{source name: target name or None}`` from a JSON file; FilterError naming the file if it
    is not one (not there, not UTF-8, not JSON, nested deeper than JSON is read: ``formats._json``)."""
    from formats import _json
    from formats.errors import FormatError

    try:
        with open(path, "rb") as fp:
            data = _json.loads(fp.read(), path, "a JSON bone map")
    except FileNotFoundError:
        raise FilterError("no such file (the --map bone map)", path) from None
    except OSError as e:
        raise FilterError(f"cannot read the --map bone map ({e.strerror})", path) from None
    except FormatError as e:
        raise FilterError(f"{e.message} (line {e.line})" if e.line else e.message, path) from None
    if not isinstance(data, dict) or not all(isinstance(k, str) and (v is None or isinstance(v, str))
                                             for k, v in data.items()):
        raise FilterError('a bone map is a JSON object {"source joint": "target joint", ...}', path)
    return data


def by_names(source: Skeleton, target: Skeleton, names: dict[str, str | None], how: str,
             where: str = "--map") -> BoneMap:
    """The pairs ``names`` (source name -> target name) gives; FilterError naming a joint
    that is not there."""
    pairs, seen = [], {}
    for s_name, t_name in names.items():
        if t_name is None:
            continue
        for name, skel, side in ((s_name, source, "source"), (t_name, target, "target")):
            if name not in skel.names:
                raise FilterError(f"the {side} skeleton has no joint {quote(name)}", where)
        t = target.index(t_name)
        if t in seen:
            raise FilterError(f"target joint {quote(t_name)} follows both {quote(seen[t])} and {quote(s_name)}",
                              where)
        seen[t] = s_name
        pairs.append((t, source.index(s_name)))
    pairs.sort()
    return BoneMap(pairs, how, _unmapped(source, pairs))


def humanoid_bones(skeleton: Skeleton, scheme: str | None = None) -> dict[int, str]:
    """``{joint index: Unity bone}`` for the joints ``hal.humanoid`` recognises (End Sites left out)."""
    from hal import humanoid

    names = [j.name for j in skeleton.joints if not j.end_site]
    mapping = humanoid.map_names(names, scheme)
    return {skeleton.index(n): bone for n, bone in mapping.items()}


def detect(skeleton: Skeleton, side: str) -> str | None:
    """The naming scheme of ``skeleton``'s joints, None if no scheme knows them; FilterError
    when two schemes know them equally well and read them differently."""
    from hal import humanoid

    names = [j.name for j in skeleton.joints if not j.end_site]
    scores = humanoid.scheme_scores(names)
    best = max(scores.values(), default=(0, 0))
    if best[1] == 0:
        return None
    top = [s for s, v in scores.items() if v == best]
    readings = {tuple(sorted(humanoid.map_names(names, s).items())) for s in top}
    if len(readings) > 1:
        raise FilterError(f"the {side} joints' names fit the naming schemes {' and '.join(top)} equally well, "
                          f"and they read them differently: name one (--map {top[0]}:SCHEME)", "--map")
    return top[0]


def by_humanoid(source: Skeleton, target: Skeleton, schemes: tuple[str | None, str | None]) -> BoneMap:
    """Pairs through the canonical humanoid: joints that stand for the same Unity bone."""
    src = humanoid_bones(source, schemes[0])
    tgt = humanoid_bones(target, schemes[1])
    by_bone = {bone: j for j, bone in src.items()}
    pairs = sorted((t, by_bone[bone]) for t, bone in tgt.items() if bone in by_bone)
    how = f"humanoid ({schemes[0] or '?'} -> {schemes[1] or '?'})"
    return BoneMap(pairs, how, _unmapped(source, pairs), src, tgt)


def _rotated(skeleton: Skeleton, pairs) -> int:
    return sum(1 for t, _ in pairs if skeleton.rotation_order(t))


def _score(found: BoneMap, target: Skeleton) -> tuple[int, int]:
    """How well a bone map serves the target: core bones it leaves behind (fewer is better),
    then joints with rotation channels it pairs."""
    return -len(found.unfollowed_core(target)), _rotated(target, found.pairs)


def resolve(source: Skeleton, target: Skeleton, spec: str | None = None) -> BoneMap:
    """The bone map ``spec`` (``--map``, see the module doc) names for these skeletons; FilterError
    when there is none, or when it leaves a core bone of the target behind (a map.json excepted).
    The humanoid bones of each side are filled in where they are known (what ``--source-pose
    tpose`` needs), whatever made the pairs."""
    from hal import humanoid

    explicit = spec is not None and (spec.lower().endswith(".json") or os.path.isfile(spec))
    if explicit:
        found = by_names(source, target, read_map_file(spec), os.path.basename(spec), spec)
    elif spec == "names":
        found = same_names(source, target)
    elif spec is not None:
        parts = spec.split(":") if ":" in spec else [spec, spec]
        if len(parts) != 2:
            raise FilterError(f"a bone map is names, SCHEME, SOURCE:TARGET or a map.json, got {spec!r}", "--map")
        schemes = []
        for part, skel, side in zip(parts, (source, target), ("source", "target")):
            if part in ("", "auto"):
                part = detect(skel, side)
            elif part not in humanoid.TABLES:
                raise FilterError(f"unknown naming scheme {part!r} (known: {', '.join(humanoid.TABLES)}, "
                                  "or auto; else names or a map.json)", "--map")
            schemes.append(part)
        found = by_humanoid(source, target, tuple(schemes))
    else:
        found = _detected(source, target)
    if not found.pairs:
        raise FilterError(f"the bone map {found.how} pairs no joints of these skeletons", "--map")
    if not found.canonical_source:
        found.canonical_source = _known_bones(source)
    if not found.canonical_target:
        found.canonical_target = _known_bones(target)
    left = found.unfollowed_core(target)
    if left and not explicit:  # a map.json leaves out what it means to (the filter notes it)
        raise FilterError(f"the bone map {found.how} leaves core bones of the target following no source "
                          "joint (name the schemes, --map SOURCE:TARGET, or the joints, --map map.json): "
                          + ", ".join(left), "--map")
    return found


def _detected(source: Skeleton, target: Skeleton) -> BoneMap:
    """The bone map without ``--map``: through the humanoid, each side's scheme detected, or the
    same names where both sides are of one scheme and the names serve the target as well."""
    from hal import humanoid

    names = same_names(source, target)
    try:
        schemes = (detect(source, "source"), detect(target, "target"))
    except FilterError:
        if not names.pairs:
            raise
        schemes = (None, None)
    found = names
    if None not in schemes:
        bones = by_humanoid(source, target, schemes)
        names.canonical_target = bones.canonical_target  # the same names, judged by the same bones
        if schemes[0] != schemes[1] or not names.pairs or _score(bones, target) > _score(names, target):
            found = bones  # two schemes: a shared name may be two bones (CMU's Spine is Mixamo's Spine1)
    if not found.pairs:
        raise FilterError("cannot tell which joint is which: the skeletons share no joint names and "
                          "no humanoid naming scheme knows both; give --map SOURCE:TARGET (schemes: "
                          f"{', '.join(humanoid.TABLES)}) or --map map.json "
                          '({"source joint": "target joint", ...})', "--map")
    return found


def _known_bones(skeleton: Skeleton) -> dict[int, str]:
    """The humanoid bones of a skeleton as far as its names tell (nothing where they are ambiguous)."""
    try:
        scheme = detect(skeleton, "")
    except FilterError:
        return {}
    return humanoid_bones(skeleton, scheme) if scheme else {}


def same_names(source: Skeleton, target: Skeleton) -> BoneMap:
    """Joints of the same name follow each other."""
    shared = set(target.names)
    return by_names(source, target, {n: n for n in source.names if n in shared}, "names")
