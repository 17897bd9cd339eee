"""Which target joint follows which source joint: the bone map of a retarget.

``--map`` is

* a JSON file (``map.json``): an object ``{"source joint": "target joint", ...}``;
  a value ``null`` leaves the source joint out;
* ``names``: joints of the same name follow each other;
* absent: the same names, when the two skeletons share any.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field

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


def _unmapped(source: Skeleton, pairs) -> list[str]:
    used = {s for _, s in pairs}
    return [j.name for i, j in enumerate(source.joints)
            if i not in used and any(c.endswith("rotation") for c in j.channels)]


def read_map_file(path: str) -> dict[str, str | None]:
    """``{source name: target name or None}`` from a JSON file; FilterError if it is not one."""
    try:
        with open(path, encoding="utf-8") as fp:
            data = json.load(fp)
    except json.JSONDecodeError as e:
        raise FilterError(f"not a JSON bone map: {e.msg} (line {e.lineno})", path) from None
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
                raise FilterError(f"the {side} skeleton has no joint {name!r}", where)
        t = target.index(t_name)
        if t in seen:
            raise FilterError(f"target joint {t_name!r} follows both {seen[t]!r} and {s_name!r}", where)
        seen[t] = s_name
        pairs.append((t, source.index(s_name)))
    pairs.sort()
    return BoneMap(pairs, how, _unmapped(source, pairs))


def resolve(source: Skeleton, target: Skeleton, spec: str | None = None) -> BoneMap:
    """The bone map ``spec`` (``--map``) names for these skeletons; FilterError when there is none."""
    if spec is not None and (spec.lower().endswith(".json") or os.path.isfile(spec)):
        return by_names(source, target, read_map_file(spec), os.path.basename(spec), spec)
    if spec not in (None, "names"):
        raise FilterError(f"unknown bone map {spec!r}: give names or a map.json", "--map")
    shared = {n: n for n in source.names if n in set(target.names)}
    if not shared:
        raise FilterError("the source and target skeletons share no joint names; give "
                          '--map map.json ({"source joint": "target joint", ...})', "--map")
    return by_names(source, target, shared, "names")
