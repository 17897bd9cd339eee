"""Which marker is which joint: marker map files, markers in joint order, End Sites left out."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from formats.errors import FormatError
from formats.model import MarkerTake, Skeleton
from mocapctl.convert.options import ConvertError


def read_marker_map(path: str) -> list[tuple[str, str, int]]:
    """``(marker, joint, line)`` from a map file: one ``MARKER JOINT`` per line.

    MARKER is a 0-based marker index or a marker name, JOINT a joint name of
    the hierarchy (the rest of the line); ``#`` starts a comment, blank lines
    are skipped.
    """
    out = []
    with open(path, encoding="utf-8-sig") as fp:
        for n, raw in enumerate(fp, 1):
            text = raw.split("#", 1)[0].strip()
            if not text:
                continue
            parts = text.split(None, 1)
            if len(parts) != 2:
                raise FormatError("expected 'MARKER JOINT' (a marker index or name, then a joint name)",
                                  path, n)
            out.append((parts[0], parts[1].strip(), n))
    if not out:
        raise FormatError("the marker map is empty", path)
    return out


def joint_positions(skeleton: Skeleton, take: MarkerTake, marker_map=None, map_path: str | None = None,
                    take_path: str | None = None) -> np.ndarray:
    """``(F, J, 3)`` marker positions in joint order (NaN for a joint without a marker).

    With ``marker_map`` (:func:`read_marker_map`): as it says. Without one: by
    name when the take names every joint (End Sites aside); else marker i is
    joint i, either over all joints or over the joints without End Sites when
    that is how many markers there are.
    """
    n = len(skeleton)
    frames, m = take.positions.shape[:2]
    out = np.full((frames, n, 3), np.nan)
    joints = [j for j in range(n) if not skeleton.joints[j].end_site]
    if marker_map is not None:
        names = list(take.names or [])
        for marker, joint, line in marker_map:
            try:
                j = skeleton.index(joint)
            except KeyError:
                raise FormatError(f"the hierarchy has no joint named {joint!r}", map_path, line) from None
            if marker.isdigit():
                i = int(marker)
                if i >= m:
                    raise FormatError(f"marker {i} does not exist (the take has {m} markers)", map_path, line)
            elif marker in names:
                i = names.index(marker)
            else:
                raise FormatError(f"no marker named {marker!r} in the take", map_path, line)
            out[:, j] = take.positions[:, i]
        return out
    if take.names and all(skeleton.names[j] in take.names for j in joints):
        for j in range(n):
            if skeleton.names[j] in take.names:
                out[:, j] = take.positions[:, take.names.index(skeleton.names[j])]
        return out
    if m == n:
        return take.positions.astype(np.float64, copy=True)
    if m == len(joints):
        out[:, joints] = take.positions
        return out
    raise ConvertError(f"{m} markers do not match the hierarchy's {n} joints ({len(joints)} without "
                       "End Sites); give --map FILE with one 'MARKER JOINT' per line", take_path)


def without_end_sites(take: MarkerTake) -> MarkerTake:
    """The take without the markers of End Sites (``--markers joints``), where its
    ``skeleton`` says which those are; the result belongs to no skeleton."""
    skel = take.skeleton
    if skel is None:
        return take
    keep = [j for j in range(len(skel)) if not skel.joints[j].end_site]
    if len(keep) == len(skel):
        return take
    return replace(take, positions=take.positions[:, keep], skeleton=None,
                   names=[take.names[j] for j in keep] if take.names else None)
