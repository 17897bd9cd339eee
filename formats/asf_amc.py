"""ASF/AMC: Acclaim skeletons and motions, as the CMU motion-capture database ships them.

An ASF file describes bones (``:bonedata``): each has a ``direction`` (a unit
vector in world coordinates at rest), a ``length``, an ``axis`` (the bone's
local frame as three angles and their order, e.g. ``0 0 20 XYZ``) and the
``dof`` its AMC lines carry (``rx ry rz`` …). ``:hierarchy`` links them to
``root``, which carries ``order TX TY TZ RX RY RZ``. An AMC file holds, per
frame, the frame number and one line per bone with its dof values.

What we turn it into (docs/formats.md#asfamc):

* a :class:`formats.model.Skeleton` with one joint per bone placed at the bone's
  *start* (its parent's end): the joint's OFFSET is the parent bone's
  ``direction × length`` (zero under ``root``) and every leaf bone gets an End
  Site ``<bone>_End`` at its own ``direction × length``. Joint names are the ASF's.
* channels: ``root`` has ``Xposition Yposition Zposition Zrotation Yrotation
  Xrotation``, every bone ``Zrotation Yrotation Xrotation`` (bones without dof
  too: all zeros), so forward kinematics (hal.kinematics.reference.forward,
  replace mode) reproduces the ASF/AMC pose. A bone's local rotation is
  ``L = C · M · C⁻¹`` with ``C`` from its ``axis`` and ``M`` from the AMC dof
  values, each applied in the listed order (``XYZ`` / ``rx ry rz`` → ``Rz·Ry·Rx``);
  ``L`` is written as ZYX Euler angles (``formats.rotations.matrix_to_euler``).
  ZYX is also what the CMU BVH conversions use, so for a bone whose axis is
  ``0 0 0`` the channels are the AMC values themselves.
* units: the CMU reading of ``:units length 0.45`` is "file lengths are
  inches × 0.45" (the database FAQ: × (1/0.45) × 2.54/100 for metres). By
  default lengths are converted to inches (``units="in"``); pass another unit
  (``"m"``, ``"cm"``, ``"mm"``) or ``units=None`` to keep the file's own
  numbers (``Motion.units`` is then None) — the latter is what the CMU BVH
  conversion (cgspeed / MotionBuilder-friendly) did: its OFFSETs are the ASF's
  direction × length unchanged.
* AMC files do not say their frame rate: ``frame_rate=120.0`` (the CMU rate) by default.

Reading: ``read("01.asf")`` (skeleton, no frames), ``read("01.asf", motion="01_01.amc")``
(a relative AMC path is taken from the current folder if it is there, else from
the ASF's folder), or ``read("01_01.amc")`` which looks for its ASF beside it
(``01.asf``, the part of the name before the last ``_``, or the only ``.asf``
there). ``formats.open("01.asf?motion=01_01.amc")`` passes the query as options.
Also ``read_asf(path) -> Asf`` and ``read_amc(path, asf) -> Motion``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from formats._source import read_bytes, source_name
from formats.errors import FormatError
from formats.reader import Format
from formats.model import Joint, Motion, Skeleton
from formats.units import normalise, scale as unit_scale
from formats.rotations import axis_matrix, matmul, matrix_to_euler, unwrap_degrees

ROTATION_ORDER = "ZYX"
#: Acclaim's (and the CMU database's) up axis; ASF says nothing of where a subject faces
UP = "y"
_BONE_CHANNELS = ("Zrotation", "Yrotation", "Xrotation")
_ROOT_CHANNELS = ("Xposition", "Yposition", "Zposition") + _BONE_CHANNELS
_AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}
_ROTATION_DOFS = ("rx", "ry", "rz")


@dataclass
class Bone:
    name: str
    direction: tuple[float, float, float]
    length: float
    axis: tuple[float, float, float]  # angles in the ASF's angle unit
    axis_order: str  # "XYZ" ...
    dof: tuple[str, ...]  # lower case: "rx", "ry", "rz"
    line: int


@dataclass
class Asf:
    """What an ASF file says, as it says it (lengths and angles in the file's units)."""

    name: str
    length_unit: float  # the ``:units length`` factor (CMU: 0.45)
    angle_unit: str  # "deg" | "rad"
    root_order: tuple[str, ...]  # e.g. ("tx", "ty", "tz", "rx", "ry", "rz")
    root_axis: str  # order of the orientation angles
    root_position: tuple[float, float, float]
    root_orientation: tuple[float, float, float]
    bones: dict[str, Bone]
    children: dict[str, list[str]]  # "root" -> [...], bone -> [...]
    path: str = ""
    metadata: dict = field(default_factory=dict)


def _numbers(parts, count, what, path, line):
    if len(parts) < count:
        raise FormatError(f"{what} needs {count} numbers", path, line)
    try:
        vals = tuple(float(p) for p in parts[:count])
    except ValueError:
        raise FormatError(f"{what}: {' '.join(parts[:count])!r} are not numbers", path, line) from None
    if not all(np.isfinite(vals)):
        raise FormatError(f"{what}: numbers must be finite", path, line)
    return vals


def _order(text, path, line):
    o = text.upper()
    if len(o) != 3 or sorted(o) != ["X", "Y", "Z"]:
        raise FormatError(f"axis order {text!r} is not a permutation of XYZ", path, line)
    return o


def _decode(data: bytes, path: str) -> list[str]:
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    return text.replace("\r\n", "\n").replace("\r", "\n").split("\n")


def read_asf(source, name: str | None = None) -> Asf:
    """Parse an ASF file; FormatError (file:line) on anything it cannot use."""
    path = source_name(source, name)
    lines = _decode(read_bytes(source), path)
    asf = Asf(name="", length_unit=1.0, angle_unit="deg", root_order=(), root_axis="XYZ",
              root_position=(0.0, 0.0, 0.0), root_orientation=(0.0, 0.0, 0.0), bones={},
              children={}, path=path)
    section = None
    bone: dict | None = None
    seen_sections = set()
    in_hierarchy = False
    for n, raw in enumerate(lines, start=1):
        text = raw.split("#", 1)[0].strip()
        if not text:
            continue
        parts = text.split()
        key = parts[0].lower()
        if key.startswith(":"):
            if bone is not None:
                raise FormatError(f"bone {bone.get('name', '?')!r} has no 'end'", path, n)
            section = key
            seen_sections.add(section)
            _section_line(asf, section, parts)
        elif section == ":units":
            _units_line(asf, key, parts, path, n)
        elif section == ":root":
            _root_line(asf, key, parts, path, n)
        elif section == ":bonedata":
            bone = _bone_line(asf, bone, key, parts, path, n)
        elif section == ":hierarchy":
            in_hierarchy = _hierarchy_line(asf, in_hierarchy, key, parts, path, n)
    if bone is not None:
        raise FormatError(f"bone {bone.get('name', '?')!r} has no 'end'", path, len(lines))
    if ":bonedata" not in seen_sections and ":root" not in seen_sections:
        raise FormatError("not an ASF file: no :root or :bonedata section", path, 1)
    if not asf.root_order:
        asf.root_order = ("tx", "ty", "tz", "rx", "ry", "rz")
    _check_tree(asf, path)
    return asf


def _section_line(asf: Asf, section: str, parts) -> None:
    """A section's keyword line: ``:name`` and ``:version`` carry a value."""
    if section == ":name" and len(parts) > 1:
        asf.name = " ".join(parts[1:])
    elif section == ":version" and len(parts) > 1:
        asf.metadata["asf_version"] = parts[1]


def _units_line(asf: Asf, key: str, parts, path: str, n: int) -> None:
    """A line of ``:units``: ``length``, ``angle``, ``mass``."""
    if key == "length":
        asf.length_unit = _numbers(parts[1:], 1, "length unit", path, n)[0]
        if asf.length_unit <= 0:
            raise FormatError("length unit must be positive", path, n)
    elif key == "angle":
        if len(parts) < 2 or parts[1].lower() not in ("deg", "rad"):
            raise FormatError("angle unit must be 'deg' or 'rad'", path, n)
        asf.angle_unit = parts[1].lower()
    elif key == "mass" and len(parts) > 1:
        asf.metadata["asf_mass_unit"] = parts[1]


def _root_line(asf: Asf, key: str, parts, path: str, n: int) -> None:
    """A line of ``:root``: ``order``, ``axis``, ``position``, ``orientation``."""
    if key == "order":
        order = tuple(p.lower() for p in parts[1:])
        allowed = {"tx", "ty", "tz", "rx", "ry", "rz"}
        if not order or any(o not in allowed for o in order) or len(set(order)) != len(order):
            raise FormatError(f"root order {' '.join(parts[1:])!r}: use TX TY TZ RX RY RZ",
                              path, n)
        asf.root_order = order
    elif key == "axis":
        asf.root_axis = _order(parts[1] if len(parts) > 1 else "", path, n)
    elif key == "position":
        asf.root_position = _numbers(parts[1:], 3, "root position", path, n)
    elif key == "orientation":
        asf.root_orientation = _numbers(parts[1:], 3, "root orientation", path, n)


def _bone_line(asf: Asf, bone: dict | None, key: str, parts, path: str, n: int) -> dict | None:
    """A line of ``:bonedata`` into ``bone``, the block being read (None: between blocks);
    returns the block being read after it (a bone's ``end`` adds it to ``asf.bones``)."""
    if key == "begin":
        if bone is not None:
            raise FormatError("'begin' inside a bone: the previous one has no 'end'", path, n)
        return {"line": n}
    if key == "end":
        if bone is None:
            raise FormatError("'end' without 'begin'", path, n)
        done = _finish_bone(bone, path, n)
        asf.bones[done.name] = done
        return None
    if bone is None:
        raise FormatError(f"{parts[0]!r} outside a begin/end block", path, n)
    if key == "name":
        if len(parts) < 2:
            raise FormatError("bone name missing", path, n)
        bone["name"] = parts[1]
    elif key == "direction":
        bone["direction"] = _numbers(parts[1:], 3, "direction", path, n)
    elif key == "length":
        bone["length"] = _numbers(parts[1:], 1, "length", path, n)[0]
    elif key == "axis":
        bone["axis"] = _numbers(parts[1:], 3, "axis", path, n)
        bone["axis_order"] = _order(parts[4] if len(parts) > 4 else "XYZ", path, n)
    elif key == "dof":
        bone["dof"] = _dof(parts[1:], path, n)
    return bone


def _dof(words, path: str, n: int) -> tuple[str, ...]:
    """A bone's ``dof`` list: rotations only, each once."""
    dof = tuple(p.lower() for p in words)
    for d in dof:
        if d in ("tx", "ty", "tz", "l"):
            raise FormatError(f"dof {d!r} on a bone (translation/stretch) is not "
                              "supported", path, n)
        if d not in _ROTATION_DOFS:
            raise FormatError(f"unknown dof {d!r}", path, n)
    if len(set(dof)) != len(dof):
        raise FormatError("a dof is listed twice", path, n)
    return dof


def _hierarchy_line(asf: Asf, in_hierarchy: bool, key: str, parts, path: str, n: int) -> bool:
    """A line of ``:hierarchy`` (``begin``, ``end``, or a parent and its children between
    them); returns whether the lines after it are between ``begin`` and ``end``."""
    if key == "begin":
        return True
    if key == "end":
        return False
    if in_hierarchy:
        parent = parts[0]
        if parent != "root" and parent not in asf.bones:
            raise FormatError(f"hierarchy names {parent!r}, which no bone is called", path, n)
        for child in parts[1:]:
            if child not in asf.bones:
                raise FormatError(f"hierarchy names {child!r}, which no bone is called",
                                  path, n)
            asf.children.setdefault(parent, []).append(child)
    return in_hierarchy


def _finish_bone(b: dict, path: str, line: int) -> Bone:
    for key in ("name", "direction", "length"):
        if key not in b:
            raise FormatError(f"bone block from line {b['line']} has no {key}", path, line)
    return Bone(name=b["name"], direction=b["direction"], length=b["length"],
                axis=b.get("axis", (0.0, 0.0, 0.0)), axis_order=b.get("axis_order", "XYZ"),
                dof=b.get("dof", ()), line=b["line"])


def _check_tree(asf: Asf, path: str) -> None:
    parent_of: dict[str, str] = {}
    for parent, kids in asf.children.items():
        for k in kids:
            if k in parent_of or k == "root":
                raise FormatError(f"bone {k!r} has two parents in :hierarchy", path,
                                  asf.bones[k].line if k in asf.bones else 1)
            parent_of[k] = parent
    reaches_root = {"root"}  # every chain must reach root, or there is a cycle; each bone walked once
    for k in parent_of:
        chain, seen, at = [], set(), k
        while at not in reaches_root:
            if at in seen or at not in parent_of:
                raise FormatError(f"bone {k!r} is not connected to root in :hierarchy", path,
                                  asf.bones[k].line)
            chain.append(at)
            seen.add(at)
            at = parent_of[at]
        reaches_root.update(chain)


def _length_factor(asf: Asf, units: str | None) -> float:
    """File length → ``units`` (None: keep the file's numbers)."""
    if units is None:
        return 1.0
    return (1.0 / asf.length_unit) * unit_scale("in", units)


def _rotation(angles: np.ndarray, axes: str) -> np.ndarray:
    """``(F, 3, 3)``: rotations about ``axes`` by ``angles`` (F, k) radians, the first applied first."""
    m = np.broadcast_to(np.eye(3), angles.shape[:1] + (3, 3)).copy()
    for k, a in enumerate(axes):
        m = matmul(axis_matrix(_AXIS_INDEX[a.upper()], angles[:, k]), m)
    return m


def skeleton(asf: Asf, units: str | None = "in") -> Skeleton:
    """The joint hierarchy (see the module docstring for the mapping)."""
    f = _length_factor(asf, units)
    joints: list[Joint] = [Joint("root", -1, tuple(np.multiply(asf.root_position, f)), _ROOT_CHANNELS)]

    # depth first, parents before children, with a stack (not recursion: a chain 1,000 bones
    # deep was a RecursionError)
    todo = [(k, 0, (0.0, 0.0, 0.0)) for k in reversed(asf.children.get("root", []))]
    while todo:
        bone_name, parent_index, offset = todo.pop()
        b = asf.bones[bone_name]
        joints.append(Joint(b.name, parent_index, tuple(float(v) for v in offset), _BONE_CHANNELS))
        me = len(joints) - 1
        vec = np.multiply(b.direction, b.length * f)
        kids = asf.children.get(bone_name, [])
        if not kids:
            joints.append(Joint(f"{b.name}_End", me, tuple(float(v) for v in vec), (), end_site=True))
        todo.extend((k, me, vec) for k in reversed(kids))
    return Skeleton(tuple(joints))


def _axis_matrix(angles, order: str, radians: bool) -> np.ndarray:
    a = np.asarray(angles, dtype=np.float64)
    a = a if radians else np.radians(a)
    # ``order`` names the axes the three angles (given as X, Y, Z) are applied about, first first.
    by_axis = {"X": a[0], "Y": a[1], "Z": a[2]}
    return _rotation(np.array([[by_axis[c] for c in order]]), order)[0]


def read_amc(source, asf: Asf, name: str | None = None, units: str | None = "in",
             frame_rate: float = 120.0) -> Motion:
    """Parse an AMC file against its skeleton ``asf`` into a Motion (channels as described above)."""
    path = source_name(source, name)
    if not frame_rate > 0:
        raise ValueError("frame_rate must be positive")
    lines = _decode(read_bytes(source), path)
    radians_amc = asf.angle_unit == "rad"
    body: list[tuple[int, str]] = []
    for n, raw in enumerate(lines, start=1):
        text = raw.strip()
        if not text or text.startswith("#"):
            continue
        if text.startswith(":"):
            word = text.split()[0].upper()
            if word == ":RADIANS":
                radians_amc = True
            elif word == ":DEGREES":
                radians_amc = False
            continue
        body.append((n, text))
    frames_numbers, table = _frames(body, asf, path)
    skel = skeleton(asf, units)
    f = _length_factor(asf, units)
    channels = np.zeros((len(frames_numbers), skel.channel_count))
    starts = skel.channel_starts
    radians_asf = asf.angle_unit == "rad"

    for j, joint in enumerate(skel.joints):
        if joint.end_site:
            continue
        values = table.get(joint.name)
        if joint.name == "root":
            order = asf.root_order
            c = _axis_matrix(asf.root_orientation, asf.root_axis, radians_asf)
            col = {d: i for i, d in enumerate(order)}
            for k, t in enumerate(("tx", "ty", "tz")):
                if t in col and values is not None:
                    channels[:, starts[j] + k] = values[:, col[t]] * f
                else:
                    channels[:, starts[j] + k] = joint.offset[k]
            rot_dofs = tuple(d for d in order if d.startswith("r"))
            rot_cols = [col[d] for d in rot_dofs]
            first = starts[j] + 3
        else:
            b = asf.bones[joint.name]
            c = _axis_matrix(b.axis, b.axis_order, radians_asf)
            rot_dofs = b.dof
            rot_cols = list(range(len(b.dof)))
            first = starts[j]
        frames = channels.shape[0]
        if values is not None and rot_dofs:
            ang = values[:, rot_cols]
            ang = ang if radians_amc else np.radians(ang)
            m = _rotation(ang, "".join(d[1] for d in rot_dofs))
        else:
            m = np.broadcast_to(np.eye(3), (frames, 3, 3))
        local = matmul(matmul(c, m), c.T)  # our products, not BLAS's (formats.rotations.matmul)
        euler = matrix_to_euler(local, ROTATION_ORDER) if frames else np.zeros((0, 3))
        euler[np.abs(euler) < 1e-12] = 0.0
        channels[:, first:first + 3] = unwrap_degrees(euler)
    metadata = {"asf_name": asf.name, "asf_length_unit": asf.length_unit,
                "rotation_order": ROTATION_ORDER, "first_frame": int(frames_numbers[0])
                if len(frames_numbers) else 1,
                "frame_rate_assumed": True}
    return Motion(skeleton=skel, channels=channels, frame_time=1.0 / frame_rate,
                  units=normalise(units) if units else None, metadata=metadata, up=UP)


def _frames(body, asf: Asf, path: str):
    """Frame numbers ``(F,)`` and per bone its values ``(F, dof)``, parsed in bulk.

    Every frame must list the same bones in the same order as the first one
    (what Acclaim writers do); the numbers are converted with one numpy call.
    """
    if not body:
        return np.zeros(0, dtype=np.int64), {}
    marks = [i for i, (_, t) in enumerate(body) if t.isdigit()]
    if not marks or marks[0] != 0:
        raise FormatError("expected a frame number", path, body[0][0])
    per = (marks[1] - marks[0]) if len(marks) > 1 else len(body)
    template = [t.split(None, 1)[0] for _, t in body[1:per]]
    expected_counts = []
    for k, bone in enumerate(template):
        n = body[1 + k][0]
        if bone == "root":
            expected_counts.append(len(asf.root_order))
        elif bone in asf.bones:
            expected_counts.append(len(asf.bones[bone].dof))
        else:
            raise FormatError(f"no bone named {bone!r} in {asf.path or 'the ASF'}", path, n)
    if len(set(template)) != len(template):
        raise FormatError("a bone appears twice in one frame", path, body[0][0])
    frames = len(marks)
    if len(body) != frames * per or any(m != i * per for i, m in enumerate(marks)):
        raise _irregular_frame(body, marks, template, path)
    numbers = np.array([t for _, t in body[0::per]])
    try:
        frame_numbers = numbers.astype(np.int64)
    except (ValueError, OverflowError):
        raise FormatError("frame number too large", path, body[0][0]) from None
    rows = [t.split() for _, t in body]
    names = np.array([r[0] for r in rows], dtype=object).reshape(frames, per)[:, 1:]
    if not np.all(names == np.array(template, dtype=object)):
        f, k = np.argwhere(names != np.array(template, dtype=object))[0]
        raise FormatError(f"expected bone {template[k]!r} (the order of frame 1) here, not "
                          f"{names[f, k]!r}", path, body[f * per + 1 + k][0])
    counts = np.array([len(r) - 1 for r in rows]).reshape(frames, per)[:, 1:]
    if not np.all(counts == np.array(expected_counts)):
        f, k = np.argwhere(counts != np.array(expected_counts))[0]
        raise FormatError(f"{template[k]} needs {expected_counts[k]} values, not {counts[f, k]}",
                          path, body[f * per + 1 + k][0])
    flat = [v for r, (i) in zip(rows, range(len(rows))) if i % per for v in r[1:]]
    try:
        values = np.array(flat, dtype=np.float64).reshape(frames, sum(expected_counts))
    except ValueError:
        raise _locate_bad_number(body, per, path) from None
    if not np.all(np.isfinite(values)):
        f = int(np.argmax(~np.all(np.isfinite(values), axis=1)))
        raise FormatError("values must be finite numbers", path, body[f * per][0])
    table = {}
    at = 0
    for bone, c in zip(template, expected_counts):
        table[bone] = values[:, at:at + c]
        at += c
    return frame_numbers, table


def _irregular_frame(body, marks, template, path) -> FormatError:
    """The first line where a frame's bone list departs from frame 1's (the error path only)."""
    bounds = marks + [len(body)]
    for i in range(len(marks)):
        names = [t.split(None, 1)[0] for _, t in body[bounds[i] + 1:bounds[i + 1]]]
        for k, got in enumerate(names):
            if k >= len(template) or got != template[k]:
                return FormatError(f"every frame must list the same {len(template)} bones as the "
                                   f"first frame; {got!r} is out of place", path,
                                   body[bounds[i] + 1 + k][0])
        if len(names) < len(template):
            return FormatError(f"frame lists {len(names)} of the {len(template)} bones of frame 1",
                               path, body[bounds[i]][0])
    return FormatError("frames do not repeat the first frame's bones", path, body[0][0])


def _locate_bad_number(body, per, path) -> FormatError:
    for i, (n, t) in enumerate(body):
        if i % per == 0:
            continue
        for v in t.split()[1:]:
            try:
                float(v)
            except ValueError:
                return FormatError(f"{v!r} is not a number", path, n)
    return FormatError("values do not parse as numbers", path, body[0][0])


def _find_asf(amc_path: str) -> str | None:
    folder = os.path.dirname(amc_path) or "."
    stem = os.path.splitext(os.path.basename(amc_path))[0]
    if "_" in stem:
        guess = os.path.join(folder, stem.rsplit("_", 1)[0] + ".asf")
        if os.path.isfile(guess):
            return guess
    try:
        found = [f for f in os.listdir(folder) if f.lower().endswith(".asf")]
    except OSError:
        return None
    return os.path.join(folder, found[0]) if len(found) == 1 else None


def motion_path(asf_path, motion) -> str:
    """Where a ``motion=`` given with ``asf_path`` is: as given when it exists (or is
    absolute), else beside the ASF file."""
    motion = os.fspath(motion)
    beside = os.path.join(os.path.dirname(os.fspath(asf_path)), motion)
    if not os.path.isabs(motion) and not os.path.isfile(motion) and os.path.isfile(beside):
        return beside
    return motion


def read(source, name: str | None = None, motion=None, units: str | None = "in",
         rate: float = 120.0) -> Motion:
    """Read an ASF skeleton (and an AMC motion) into a Motion; see the module docstring.

    ``source`` is the ASF, or an AMC whose ASF lies beside it. ``motion``: the AMC
    to play on the ASF (a relative path: see :func:`motion_path`). ``units``: the
    length unit of the result (``None`` or ``"file"``: the file's own numbers).
    ``rate``: frames per second (AMC files do not say).
    """
    units = None if units in (None, "file") else normalise(units)
    if isinstance(source, (str, os.PathLike)):
        text = os.fspath(source)
        if motion is not None:
            motion = motion_path(text, motion)
        elif text.lower().endswith(".amc"):
            asf_path = _find_asf(text)
            if asf_path is None:
                raise FormatError("an AMC file needs its ASF skeleton: none found beside it; "
                                  "name both as 'subject.asf?motion=take.amc'", text)
            motion, source = text, asf_path
    asf = read_asf(source, name)
    if motion is None:
        skel = skeleton(asf, units)
        return Motion(skeleton=skel, channels=np.zeros((0, skel.channel_count)),
                      frame_time=1.0 / rate, units=units, up=UP,
                      metadata={"asf_name": asf.name, "asf_length_unit": asf.length_unit,
                                "rotation_order": ROTATION_ORDER})
    if not os.path.isfile(motion):
        raise FormatError(f"no such file (the motion of {os.fspath(source)})", os.fspath(motion))
    return read_amc(motion, asf, units=units, frame_rate=rate)


class AsfAmc(Format):
    """An ASF skeleton (with the AMC ``motion=`` plays on it), or an AMC with its ASF beside
    it, as ``formats.File`` reads it: ``read()`` (:func:`read`), read whole."""

    def read(self) -> Motion:
        return read(self.source, self.name, **self.options)

    def companion_files(self, read: bool = True) -> list[str]:
        """The other files reading the file takes: the AMC ``motion`` (where :func:`motion_path`
        finds it), or the ASF found beside an AMC; what ``formats.File.paths`` lists."""
        path = os.fspath(self.source)
        motion = self.options.get("motion")
        if motion is not None:
            return [motion_path(path, motion)]
        if path.lower().endswith(".amc"):
            asf = _find_asf(path)
            return [asf] if asf else []
        return []
