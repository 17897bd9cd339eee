"""Animated glTF 2.0 (``.gltf``, ``.glb``): a skeleton's motion for engines, web pages, DCC tools.

What :func:`write` makes of a :class:`~formats.model.Motion`:

* the skeleton as TRS nodes, one per joint (End Sites included), each node's
  rest translation its OFFSET and its rest rotation the identity (the
  hierarchy with every channel 0);
* **one skin** over all the joints, with inverse bind matrices from that rest
  pose: without a skin, Blender and Godot import empties, not an armature;
* a stick figure skinned to it: a capsule (with normals) from each joint to
  each child, bound rigidly to the joint (the bone moves with it), on a node of
  its own at the scene's root, as the specification wants a skinned mesh;
* one animation ("take"), LINEAR, one key per frame (times in seconds): a
  rotation channel per joint that has rotation channels, unit quaternions made
  continuous along the frames (``formats.rotations.unwrap_quat``: no sign flips),
  and a translation channel per joint that has position channels (the root's).

glTF is metres, Y up, +Z forward: lengths are converted from the take's
declared unit (a take that declares none is refused, exit 2: the numbers
would be a guess; ``convert --from-units`` declares it) and the axes from its
declared up/forward (``formats.conventions.resolve_axes``, then
``formats.rotations.change_of_basis``; none declared: the HAL's Y up, +Z
forward, glTF's own). A position channel replaces that axis
of the OFFSET (the project's convention, ``formats.pose``).

The JSON is built with pygltflib (the ``gltf`` extra); the capsule with trimesh.
``.gltf`` embeds its buffer as a base64 data URI, so it is one file as ``.glb`` is.

:func:`read` takes back a file that carries one skinned skeleton and its
animation (as we, Blender or three.js write them): see its doc.
"""

from __future__ import annotations

import base64
import math
import os

import numpy as np
import pygltflib as g

from formats import pose, units as length_units
from formats.conventions import resolve_axes
from formats.errors import FormatError, quote
from formats.model import Motion
from formats.reader import Format
from formats.rotations import change_of_basis, matrix_to_quat, unwrap_quat

FLOAT, USHORT, UINT = 5126, 5123, 5125
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
BONE_RADIUS = 0.016  # of the figure's size, as `render` draws it
TAPER = 0.35  # the capsule narrows towards the child joint by this much


def write(take, target, binary: bool = False) -> None:
    """Write ``take`` (a Motion) as glTF to ``target`` (a path or a binary file object):
    JSON with the buffer embedded, or GLB if ``binary`` (what ``formats.glb`` writes)."""
    name = target if isinstance(target, (str, os.PathLike)) else getattr(target, "name", "<output>")
    data = to_bytes(take, binary, os.fspath(name) if isinstance(name, os.PathLike) else str(name))
    if isinstance(target, (str, os.PathLike)):
        with open(target, "wb") as fp:
            fp.write(data)
    else:
        target.write(data)


def to_bytes(take, binary: bool = True, name: str = "<output>") -> bytes:
    """The glTF file of ``take``, as :func:`write` writes it."""
    gltf, blob = build(take, name)
    if binary:
        gltf.buffers = [g.Buffer(byteLength=len(blob))]
        gltf.set_binary_blob(blob)
        return b"".join(gltf.save_to_bytes())
    gltf.buffers = [g.Buffer(byteLength=len(blob),
                             uri="data:application/octet-stream;base64," + base64.b64encode(blob).decode("ascii"))]
    return gltf.to_json(separators=(",", ":")).encode("utf-8")


def to_gltf_space(take: Motion, name: str) -> tuple[float, np.ndarray]:
    """``(factor, B)``: lengths times ``factor`` are metres, ``B @ v`` is a vector in glTF's
    axes (Y up, +Z forward). A FormatError for a take without a declared unit."""
    if take.units is None:
        raise FormatError("glTF is in metres, and this take does not declare its unit of length: "
                          f"give --from-units UNIT ({', '.join(length_units.UNITS)})", name)
    factor = length_units.scale(take.units, "m")
    return factor, change_of_basis(*resolve_axes(None, None, take.up, take.forward), "y", "z")


class _Blob:
    """The binary buffer and its bufferViews/accessors, 4-byte aligned."""

    def __init__(self, gltf: g.GLTF2):
        self.gltf = gltf
        self.parts: list[bytes] = []
        self.size = 0

    def add(self, array: np.ndarray, kind: str, component: int, target: int | None = None,
            minmax: bool = False) -> int:
        data = np.ascontiguousarray(array).tobytes()
        view = g.BufferView(buffer=0, byteOffset=self.size, byteLength=len(data), target=target)
        pad = -len(data) % 4
        self.parts.append(data + b"\0" * pad)
        self.size += len(data) + pad
        self.gltf.bufferViews.append(view)
        count = array.shape[0]
        acc = g.Accessor(bufferView=len(self.gltf.bufferViews) - 1, componentType=component,
                         count=count, type=kind)
        if minmax:
            flat = array.reshape(count, -1)
            acc.min = [float(v) for v in flat.min(axis=0)]
            acc.max = [float(v) for v in flat.max(axis=0)]
        self.gltf.accessors.append(acc)
        return len(self.gltf.accessors) - 1

    def bytes(self) -> bytes:
        return b"".join(self.parts)


def build(take, name: str = "<output>") -> tuple[g.GLTF2, bytes]:
    """The glTF document of ``take`` (without its buffer) and the binary blob it refers to."""
    if not isinstance(take, Motion):
        raise FormatError("glTF holds a skeleton's motion; markers need a hierarchy to be solved "
                          "onto (convert --hierarchy FILE)", name)
    skel = take.skeleton
    if len(skel) == 0:
        raise FormatError("the take has no joints to write", name)
    if take.frame_count and not take.frame_time > 0:
        raise FormatError(f"a frame time must be positive to time an animation, got {take.frame_time!r}", name)
    factor, basis = to_gltf_space(take, name)
    channels = np.asarray(take.channels, dtype=np.float64)
    n = len(skel)

    gltf = g.GLTF2(asset=g.Asset(version="2.0", generator="mocapctl"), scene=0)
    blob = _Blob(gltf)
    rest = factor * skel.offsets @ basis.T  # (J, 3) rest translations in glTF space
    for j, joint in enumerate(skel.joints):
        gltf.nodes.append(g.Node(name=joint.name, translation=[float(v) for v in rest[j]],
                                 children=list(skel.children[j]) or None))
    world = np.zeros((n, 3))  # rest world positions: all rotations identity
    for j, p in enumerate(skel.parents):
        world[j] = rest[j] + (world[p] if p >= 0 else 0.0)

    # the skin: inverse bind matrices of the rest pose (identity rotations: a translation each)
    ibm = np.broadcast_to(np.eye(4, dtype=np.float32), (n, 4, 4)).copy()
    ibm[:, 3, :3] = -world  # column-major: the translation is the last column, stored last
    skin_acc = blob.add(ibm, "MAT4", FLOAT)
    gltf.skins.append(g.Skin(name=skel.names[0], joints=list(range(n)), inverseBindMatrices=skin_acc,
                             skeleton=skel.roots[0] if len(skel.roots) == 1 else None))

    # the figure, skinned
    vertices, normals, joints, faces = stick_figure(skel, world)
    attrs = g.Attributes(
        POSITION=blob.add(vertices.astype(np.float32), "VEC3", FLOAT, ARRAY_BUFFER, minmax=True),
        NORMAL=blob.add(normals.astype(np.float32), "VEC3", FLOAT, ARRAY_BUFFER),
        JOINTS_0=blob.add(np.column_stack([joints, np.zeros((len(joints), 3))]).astype(np.uint16),
                          "VEC4", USHORT, ARRAY_BUFFER),
        WEIGHTS_0=blob.add(np.tile(np.array([1, 0, 0, 0], np.float32), (len(joints), 1)), "VEC4", FLOAT,
                           ARRAY_BUFFER))
    index = blob.add(faces.reshape(-1).astype(np.uint32), "SCALAR", UINT, ELEMENT_ARRAY_BUFFER)
    gltf.materials.append(g.Material(name="figure", pbrMetallicRoughness=g.PbrMetallicRoughness(
        baseColorFactor=[0.62, 0.64, 0.68, 1.0], metallicFactor=0.0, roughnessFactor=0.8)))
    gltf.meshes.append(g.Mesh(name="figure", primitives=[g.Primitive(attributes=attrs, indices=index,
                                                                     material=0, mode=4)]))
    gltf.nodes.append(g.Node(name="figure", mesh=0, skin=0))
    gltf.scenes.append(g.Scene(name=take.metadata.get("source") or "take", nodes=skel.roots + [n]))

    if take.frame_count:
        animate(gltf, blob, skel, channels, take.frame_time, factor, basis)
    return gltf, blob.bytes()


def animate(gltf, blob: _Blob, skel, channels: np.ndarray, frame_time: float, factor: float,
            basis: np.ndarray) -> None:
    """One animation: per frame, each rotated joint's rotation and each translated joint's translation."""
    times = (np.arange(channels.shape[0]) * frame_time).astype(np.float32)
    time_acc = blob.add(times, "SCALAR", FLOAT, minmax=True)
    samplers, targets = [], []
    moved = pose.translated_joints(skel)
    if moved:
        t = pose.local_translations(skel, channels)[:, moved] * factor @ basis.T
        for k, j in enumerate(moved):
            samplers.append(blob.add(t[:, k].astype(np.float32), "VEC3", FLOAT))
            targets.append((j, "translation"))
    turned = pose.rotated_joints(skel)
    if turned:
        r = basis @ pose.local_rotations(skel, channels)[:, turned] @ basis.T
        q = unwrap_quat(matrix_to_quat(r))  # (F, K, 4) w, x, y, z; no sign flips along the frames
        xyzw = q[..., [1, 2, 3, 0]].astype(np.float32)
        xyzw /= np.linalg.norm(xyzw, axis=-1, keepdims=True)
        for k, j in enumerate(turned):
            samplers.append(blob.add(xyzw[:, k], "VEC4", FLOAT))
            targets.append((j, "rotation"))
    if not samplers:
        return
    gltf.animations.append(g.Animation(
        name="take",
        samplers=[g.AnimationSampler(input=time_acc, output=out, interpolation="LINEAR") for out in samplers],
        channels=[g.AnimationChannel(sampler=i, target=g.AnimationChannelTarget(node=j, path=path))
                  for i, (j, path) in enumerate(targets)]))


def stick_figure(skel, world: np.ndarray):
    """A capsule from each joint to each child in the rest pose ``world`` (glTF space).

    Returns ``(vertices (V, 3), normals (V, 3), joint (V,), faces (T, 3))``: each
    capsule's vertices bound to the parent joint (the bone from a joint to its
    child turns with the joint). Zero-length bones are left out; a skeleton with
    no bone at all gets a small sphere on each joint.
    """
    import trimesh

    size = float(np.ptp(world, axis=0).max()) if len(world) > 1 else 0.0
    lengths = np.linalg.norm(world - world[np.maximum(skel.parents, 0)], axis=1)
    size = size or float(lengths.max()) or 1.0
    radius = BONE_RADIUS * size
    bones = [(j, int(p)) for j, p in enumerate(skel.parents) if p >= 0 and lengths[j] > 1e-9 * size]
    vs, ns, js, fs, base = [], [], [], [], 0
    if bones:
        cap = trimesh.creation.capsule(height=1.0, radius=1.0, count=[10, 5])
        v0 = np.asarray(cap.vertices, dtype=np.float64)
        t = (v0[:, 2] > 0).astype(np.float64)  # 0: the parent's end, 1: the child's
        unit = v0 - np.column_stack([np.zeros((len(t), 2)), t - 0.5])
        unit /= np.linalg.norm(unit, axis=1, keepdims=True)  # the normal, on the sphere of its end
        r_t = radius * (1.0 - TAPER * t)
        for j, p in bones:
            d = world[j] - world[p]
            frame = _turn_z_onto(d / np.linalg.norm(d))
            vs.append(world[p] + t[:, None] * d + (unit * r_t[:, None]) @ frame.T)
            ns.append(unit @ frame.T)
            js.append(np.full(len(t), p))
            fs.append(np.asarray(cap.faces) + base)
            base += len(t)
    else:
        ico = trimesh.creation.icosphere(subdivisions=1, radius=1.0)
        unit = np.asarray(ico.vertices) / np.linalg.norm(ico.vertices, axis=1, keepdims=True)
        for j in range(len(skel)):
            vs.append(world[j] + unit * radius * 1.4)
            ns.append(unit)
            js.append(np.full(len(unit), j))
            fs.append(np.asarray(ico.faces) + base)
            base += len(unit)
    normals = np.concatenate(ns)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return np.concatenate(vs), normals, np.concatenate(js), np.concatenate(fs)


def _turn_z_onto(z: np.ndarray) -> np.ndarray:
    """A rotation matrix whose third column is the unit vector ``z``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


# --------------------------------------------------------------------------- reading

_COMPONENTS = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_INDEX_COMPONENTS = (5121, 5123, 5125)  # what a sparse accessor's indices may be
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
READ_ORDER = "ZXY"  # glTF stores quaternions; the Euler order the channels are written in
MAX_VALUES = 1 << 28  # an accessor of more numbers than this is refused, not allocated
MAX_FRAMES = 1_000_000  # a resampled animation of more frames is refused
FRAMES_PER_KEY = 1_000  # and so is one of more frames than this per key the file holds
MAX_TAKE_VALUES = 1 << 27  # frames x channels of the take read (1 GiB of float64) at most
MAX_EMPTY_COUNT = MAX_FRAMES  # elements of an accessor without a bufferView (zeros, or sparse) at most
MAX_BUFFER_FILE_BYTES = 1 << 30  # an external buffer's byteLength at most: it is read whole, and a file
#                                  (a sparse one) can claim any size at no cost to whoever made it
MIN_QUAT_NORM = 1e-6  # a rotation quaternion shorter than this is refused (it is no rotation)
MAX_JOINTS = 1 << 15  # joints of the skin, and nodes above its roots, at most (a joint costs ~0.3 ms)


def read(source, name: str | None = None) -> Motion:
    """The skinned skeleton and first animation of a glTF file (``.glb`` or ``.gltf``) as a Motion.

    The joints are the skin's (one skin), in hierarchy order; a leaf joint that
    no channel animates is an End Site. Every other joint gets three rotation
    channels (order ``ZXY``: glTF keeps quaternions), the roots and every joint
    whose translation is animated three position channels; OFFSETs are the
    nodes' rest translations. Nodes above the joints (an ``Armature``) are
    folded into the roots. The animation is sampled at the rate of its keys
    (the median step) from its first key time: LINEAR and STEP as the
    specification says, CUBICSPLINE at its keys' values, linearly between.
    Metres, Y up, +Z forward, as glTF is.

    What is refused (FormatError, exit 2), before anything is sized by it: nodes
    whose children are not a forest (a cycle, a node with two parents); a buffer
    URI that is not ``data:`` or a regular file inside the glTF's folder
    (:func:`buffer_path`), or a buffer, bufferView or accessor larger than the
    data under it; an accessor without a bufferView of more than
    ``MAX_EMPTY_COUNT`` elements; a resampling of more than ``MAX_FRAMES`` frames
    (or ``FRAMES_PER_KEY`` per key); a take of more than ``MAX_TAKE_VALUES``
    numbers; a rotation quaternion of length 0 or a value that is not finite.
    """
    where = name or (os.fspath(source) if isinstance(source, (str, os.PathLike)) else "<input>")
    if isinstance(source, (str, os.PathLike)):
        with open(source, "rb") as fp:
            data = fp.read()
        folder = os.path.dirname(os.fspath(source)) or "."
    else:
        data, folder = source.read(), None
    doc, blob = _parse(data, where)
    try:
        with np.errstate(all="ignore"):  # what overflows is refused by name (_finite), not warned about
            motion = _Reader(doc, blob, folder, where).motion()
        if folder is not None:  # the files it may have read: what File.paths lists (companion_files)
            motion.metadata[FILES] = _buffer_files(doc, os.fspath(source))
        return motion
    except FormatError:
        raise
    except (KeyError, IndexError, TypeError, ValueError, AttributeError, RecursionError, OverflowError) as e:
        # the document's structure is not what glTF says (a node that is not an object ...)
        raise FormatError(f"a glTF document this reader cannot follow ({type(e).__name__}: "
                          f"{str(e)[:60]})", where) from None


#: the key of a Motion's metadata that lists the files its external buffers were named by
FILES = "buffer_files"


def _buffer_files(doc: dict, path: str) -> list[str]:
    """The files the external buffers of the glTF document ``doc`` (read from ``path``) name."""
    buffers = doc.get("buffers") or []
    folder = os.path.dirname(path) or "."
    found = []
    for i, buf in enumerate(buffers if isinstance(buffers, list) else []):
        uri = buf.get("uri") if isinstance(buf, dict) else None
        if isinstance(uri, str) and not _is_data_uri(uri):
            try:
                found.append(buffer_path(uri, folder, path, i))
            except FormatError:
                pass  # refused when it is read
    return found


def _is_data_uri(uri: str) -> bool:
    """Whether ``uri`` is a ``data:`` URI (a URI's scheme is case-insensitive: ``DATA:`` is one)."""
    return uri[:5].lower() == "data:"


def buffer_path(uri: str, folder: str, where: str, index: int) -> str:
    """The file buffer ``index``'s ``uri`` (not a ``data:`` URI) names, symlinks resolved.

    Only a relative URI naming a file inside the glTF's ``folder`` is read: it is
    percent-decoded first (the glTF specification's URIs are), then refused if it has a
    scheme (``file:``, ``http:``), a query or fragment, is an absolute path, or resolves
    (``..``, a symlink) to a path outside the folder, as the folder itself resolves."""
    from urllib.parse import unquote, urlsplit

    what = f"buffer {index} ({quote(uri)})"
    try:
        parts = urlsplit(uri)
    except ValueError:
        raise FormatError(f"{what} is not a URI", where) from None
    if parts.scheme or parts.netloc or parts.query or parts.fragment:
        raise FormatError(f"{what}: only data: URIs and relative paths inside the glTF's folder are read", where)
    rel = unquote(uri)
    if not rel or "\0" in rel:
        raise FormatError(f"{what} names no file", where)
    if os.path.isabs(rel):
        raise FormatError(f"{what} is an absolute path; only files inside the glTF's folder are read", where)
    base = os.path.realpath(folder)
    full = os.path.realpath(os.path.join(base, rel))
    if os.path.commonpath([base, full]) != base:
        raise FormatError(f"{what} leads out of the glTF's folder ({quote(full)}); only files inside it "
                          "are read", where)
    return full


def _open_beneath(path: str, folder: str) -> int:
    """A descriptor of ``path`` (resolved, inside the resolved ``folder``) opened from ``folder`` down
    one name at a time, none followed if it is a symlink: a folder on the way swapped for a
    symlink after :func:`buffer_path` resolved it fails (ELOOP/ENOTDIR) instead of leading out."""
    rel = os.path.relpath(path, folder)
    names = rel.split(os.sep)
    if ".." in names:  # the folder itself moved since buffer_path resolved it
        raise OSError(0, "it is no longer inside the glTF's folder")
    nofollow, cloexec = getattr(os, "O_NOFOLLOW", 0), getattr(os, "O_CLOEXEC", 0)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | nofollow | cloexec
    if os.open not in os.supports_dir_fd:  # no openat here: the last name alone is not followed
        return os.open(path, flags)
    fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | cloexec)
    try:
        for name in names[:-1]:
            inner = os.open(name, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | nofollow | cloexec, dir_fd=fd)
            os.close(fd)
            fd = inner
        return os.open(names[-1], flags, dir_fd=fd)
    finally:
        os.close(fd)


def _read_buffer_file(path: str, length: int, where: str, what: str, folder: str) -> bytes:
    """The first ``length`` bytes of the regular file ``path`` inside ``folder`` (both resolved):
    never a FIFO or a device (opened without blocking, then refused), never more than ``length``
    bytes, never through a symlink swapped in, for the file or a folder above it (_open_beneath)."""
    import stat

    try:
        fd = _open_beneath(path, folder)
    except OSError as e:
        raise FormatError(f"{what}: cannot read {quote(path)} ({e.strerror})", where) from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise FormatError(f"{what}: {quote(path)} is not a regular file", where)
        if st.st_size < length:
            raise FormatError(f"{what}: {quote(path)} holds {st.st_size} bytes, less than the buffer's "
                              f"byteLength {length}", where)
        parts, got = [], 0
        while got < length:
            part = os.read(fd, min(length - got, 1 << 24))
            if not part:
                raise FormatError(f"{what}: {quote(path)} ended after {got} of {length} bytes", where)
            parts.append(part)
            got += len(part)
        return b"".join(parts)
    except OSError as e:
        raise FormatError(f"{what}: cannot read {quote(path)} ({e.strerror})", where) from None
    finally:
        os.close(fd)


def _parse(data: bytes, where: str) -> tuple[dict, bytes | None]:
    import struct

    from formats import _json

    if data[:4] == b"glTF":
        if len(data) < 20:
            raise FormatError("a GLB shorter than its header", where, offset=0)
        _, version, length = struct.unpack_from("<4sII", data)
        if version != 2:
            raise FormatError(f"GLB version {version}; glTF 2.0 is read", where, offset=4)
        if length != len(data):  # chunks past a short one were dropped, a long one is a file cut short
            raise FormatError(f"the GLB header says the file is {length} bytes, and it is {len(data)}"
                              + (": cut short" if length > len(data) else ""), where, offset=8)
        chunks, at = {}, 12
        while at + 8 <= length:
            size, kind = struct.unpack_from("<I4s", data, at)
            if at + 8 + size > length:
                raise FormatError(f"a GLB chunk of {size} bytes runs past the end of the file ({length} bytes)",
                                  where, offset=at)
            chunks.setdefault(kind, data[at + 8:at + 8 + size])
            at += 8 + size + (-size % 4)
        if b"JSON" not in chunks:
            raise FormatError("a GLB without a JSON chunk", where, offset=12)
        text, blob = chunks[b"JSON"], chunks.get(b"BIN\0")
    else:
        text, blob = data, None
    doc = _json.loads(text, where, "glTF JSON")
    asset = doc.get("asset") if isinstance(doc, dict) else None
    if not isinstance(asset, dict) or not str(asset.get("version", "")).startswith("2"):
        raise FormatError("not a glTF 2.0 document (asset.version)", where)
    return doc, blob


def _count(value) -> bool:
    """Whether a document's value is a count or an index: an integer >= 0 (not a bool)."""
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def _node_label(nodes: list, n: int) -> str:
    name = nodes[n].get("name") if isinstance(nodes[n], dict) else None
    return f"node {n} ({quote(name)})" if isinstance(name, str) else f"node {n}"


def _parents(nodes: list, where: str) -> list[int]:
    """Each node's parent (-1: none). A FormatError unless the nodes' children make a forest, as
    glTF says: children that are not nodes, a node that is the child of two nodes (or twice of
    one), a cycle (a node its own ancestor). Linear in the nodes and children, no recursion."""
    parent = [-1] * len(nodes)
    for p, node in enumerate(nodes):
        if not isinstance(node, dict):
            raise FormatError(f"node {p} is not an object", where)
        kids = node.get("children", [])
        if not isinstance(kids, list):
            raise FormatError(f"the children of {_node_label(nodes, p)} are not a list", where)
        for c in kids:
            if not (_count(c) and c < len(nodes)):
                raise FormatError(f"{_node_label(nodes, p)} has a child {quote(c)} that is not a node", where)
            if parent[c] != -1:
                again = "twice" if parent[c] == p else f"and of {_node_label(nodes, parent[c])}"
                raise FormatError(f"{_node_label(nodes, c)} is a child of {_node_label(nodes, p)} {again}: "
                                  "a node has one parent", where)
            parent[c] = p
    state = bytearray(len(nodes))  # 0: not seen, 1: on the chain being walked, 2: the chain ends
    for start in range(len(nodes)):
        chain, n = [], start
        while n != -1 and state[n] == 0:
            state[n] = 1
            chain.append(n)
            n = parent[n]
        if n != -1 and state[n] == 1:
            raise FormatError(f"{_node_label(nodes, n)} is its own ancestor: the nodes' children make "
                              "a cycle", where)
        for m in chain:
            state[m] = 2
    return parent


def _between(parent: list[int], joints: list[int]) -> set[int]:
    """The nodes that are not joints but lie between two joints (a joint's ancestor whose own
    ancestor is a joint): read as joints, or the joints under them would not move with the joints
    above (they were read as roots of their own, still while the joint above turned). Each node
    is walked once (``above``: whether a joint is above it), so many roots under one long chain
    cost the chain once."""
    members = set(joints)
    above: dict[int, bool] = {}
    found: set[int] = set()
    for j in joints:
        chain, p = [], parent[j]
        while p != -1 and p not in members and p not in above:
            chain.append(p)
            p = parent[p]
        joint_above = p != -1 and (p in members or above[p])
        for n in chain:
            above[n] = joint_above
        if joint_above:
            found.update(chain)
    return found


def _joint_order(nodes: list, parent: list[int], joints: list[int], members: set) -> list[int]:
    """The joints depth first (a parent before its children, children in order) from each
    joint whose parent is not a joint, in the skin's order. No recursion."""
    order: list[int] = []
    for root in joints:
        if parent[root] in members:
            continue
        stack = [root]
        while stack:
            n = stack.pop()
            order.append(n)
            stack.extend(reversed([c for c in nodes[n].get("children", []) if c in members]))
    return order


class _Reader:
    def __init__(self, doc: dict, blob: bytes | None, folder: str | None, where: str):
        self.doc, self.blob, self.folder, self.where = doc, blob, folder, where
        self._buffers: dict[int, bytes] = {}
        self.keys_held = 0  # the key times of the tracks read: what bounds a resampling
        self._key_accessors: set[int] = set()  # ... each accessor of them counted once
        self._world: dict[int, np.ndarray] = {}  # world matrices of nodes above the joints (_above)
        self._accessors: dict[int, np.ndarray] = {}  # each accessor read once, however many samplers share it

    def fail(self, message: str):
        return FormatError(message, self.where)

    def _item(self, kind: str, i) -> dict:
        items = self.doc.get(kind)
        if not (_count(i) and isinstance(items, list) and i < len(items) and isinstance(items[i], dict)):
            raise self.fail(f"{kind[:-1]} {quote(i)} is not in the file")
        return items[i]

    def buffer(self, i: int) -> bytes:
        """Buffer ``i``'s ``byteLength`` bytes: the GLB's binary chunk, a ``data:`` URI, or a file
        inside the glTF's folder (:func:`buffer_path`), read no further than that length."""
        if i not in self._buffers:
            buf = self._item("buffers", i)
            length, uri = buf.get("byteLength"), buf.get("uri")
            if not (_count(length) and length > 0):
                raise self.fail(f"buffer {i} has no byteLength (a positive integer)")
            if uri is None:
                if self.blob is None:
                    raise self.fail(f"buffer {i} has no uri and there is no GLB binary chunk")
                data = self.blob
            elif not isinstance(uri, str):
                raise self.fail(f"buffer {i}'s uri is not a string")
            elif _is_data_uri(uri):
                data = self._data_uri(uri, i)
            else:
                if self.folder is None:
                    raise self.fail(f"buffer {i} is the file {quote(uri)}, and a stream has no folder to find it in")
                what = f"buffer {i} ({quote(uri)})"
                if length > MAX_BUFFER_FILE_BYTES:
                    raise self.fail(f"{what} has a byteLength of {length}, more than the {MAX_BUFFER_FILE_BYTES} "
                                    "bytes an external buffer is read with")
                path = buffer_path(uri, self.folder, self.where, i)
                data = _read_buffer_file(path, length, self.where, what, os.path.realpath(self.folder))
            if len(data) < length:
                raise self.fail(f"buffer {i} holds {len(data)} bytes, less than its byteLength {length}")
            self._buffers[i] = memoryview(data)[:length]
        return self._buffers[i]

    def _data_uri(self, uri: str, i: int) -> bytes:
        import binascii
        from urllib.parse import unquote, unquote_to_bytes

        head, comma, body = uri.partition(",")
        if not comma:
            raise self.fail(f"buffer {i}'s data: URI has no ','")
        if head.lower().endswith(";base64"):
            # percent-decoded (a URI may escape '+', '/', '='), whitespace dropped, then strictly
            # base64: b64decode without validate skips any other character, shifting the bytes after it
            text = "".join(unquote(body).split())
            try:
                return base64.b64decode(text, validate=True)
            except (binascii.Error, ValueError):
                raise self.fail(f"buffer {i}'s data: URI is not base64") from None
        return unquote_to_bytes(body)

    def view(self, v) -> memoryview:
        """bufferView ``v``'s bytes, checked to lie inside its buffer."""
        view = self._item("bufferViews", v)
        b, start, length = view.get("buffer", 0), view.get("byteOffset", 0), view.get("byteLength")
        if not (_count(b) and _count(start) and _count(length)):
            raise self.fail(f"bufferView {v} has no buffer, byteOffset or byteLength (integers >= 0)")
        data = self.buffer(b)
        if start + length > len(data):
            raise self.fail(f"bufferView {v} (bytes {start} to {start + length}) runs past the end of "
                            f"buffer {b} ({len(data)} bytes)")
        return data[start:start + length]

    def _rows(self, i, v, offset, count: int, width: int, dtype, stride=None) -> np.ndarray:
        """``count`` elements of ``width`` ``dtype`` numbers from bufferView ``v`` at ``offset``,
        as float64 ``(count, width)``; a FormatError (naming accessor ``i``) if they do not fit."""
        data = self.view(v)
        size = dtype.itemsize * width
        stride = stride or size
        if not (_count(offset) and _count(stride) and stride >= size):
            raise self.fail(f"accessor {i}: byteOffset {quote(offset)} or byteStride {quote(stride)} "
                            f"is not an integer (a stride at least the element's {size} bytes)")
        start = self._item("bufferViews", v).get("byteOffset", 0) + offset
        if start % dtype.itemsize or stride % dtype.itemsize:  # the specification's alignment
            raise self.fail(f"accessor {i}: its numbers of {dtype.itemsize} bytes start at byte {start} of their "
                            f"buffer and stride {stride}, not multiples of {dtype.itemsize}: they would be "
                            "read across each other")
        need = offset + stride * (count - 1) + size if count else offset
        if need > len(data):
            raise self.fail(f"accessor {i}: {count} elements of {size} bytes (stride {stride}) from byte "
                            f"{offset} need {need} bytes, and bufferView {v} holds {len(data)}")
        rows = np.ndarray((count, width), dtype, buffer=data, offset=offset, strides=(stride, dtype.itemsize))
        return rows.astype(np.float64)

    def accessor(self, i) -> np.ndarray:
        """Accessor ``i`` as float64 ``(count, width)`` (normalised integers scaled to [-1, 1] / [0, 1]):
        from its bufferView, else zeros, then its sparse values, each checked against the data under it.
        Read once (a thousand samplers sharing one key accessor held a thousand copies of it); the
        array is shared, so not to be written to."""
        acc = self._item("accessors", i)
        if i not in self._accessors:
            self._accessors[i] = self._read_accessor(i, acc)
        return self._accessors[i]

    def _read_accessor(self, i: int, acc: dict) -> np.ndarray:
        component, kind, count = acc.get("componentType"), acc.get("type"), acc.get("count")
        if component not in _COMPONENTS or kind not in _WIDTH or not _count(count):
            raise self.fail(f"accessor {i} has no componentType, type or count glTF knows")
        dtype = np.dtype(_COMPONENTS[component]).newbyteorder("<")
        width = _WIDTH[kind]
        if count * width > MAX_VALUES:
            raise self.fail(f"accessor {i} has {count} elements of {width}, more than the {MAX_VALUES} "
                            "numbers an accessor is read with")
        if "bufferView" in acc:
            v = acc["bufferView"]
            out = self._rows(i, v, acc.get("byteOffset", 0), count, width, dtype,
                             self._item("bufferViews", v).get("byteStride"))
        elif count > MAX_EMPTY_COUNT:
            raise self.fail(f"accessor {i} has no bufferView (its values are zeros or sparse) and "
                            f"{count} elements, more than the {MAX_EMPTY_COUNT} such an accessor may have")
        else:
            out = np.zeros((count, width))
        if "sparse" in acc:
            self._sparse(i, acc["sparse"], out, width, dtype)
        if acc.get("normalized") and dtype.kind in "iu":
            out = np.maximum(out / np.iinfo(dtype).max, -1.0)
        return out

    def _sparse(self, i, sparse, out: np.ndarray, width: int, dtype) -> None:
        """Put a sparse accessor's values into ``out`` (its base: zeros or its bufferView's)."""
        try:
            n, idx, val = sparse["count"], sparse["indices"], sparse["values"]
            idx_type = idx["componentType"]
            idx_view, val_view = idx["bufferView"], val["bufferView"]
        except (KeyError, TypeError):
            raise self.fail(f"accessor {i}'s sparse has no count, indices or values") from None
        if not (_count(n) and 0 < n <= len(out)) or idx_type not in _INDEX_COMPONENTS:
            raise self.fail(f"accessor {i}'s sparse count {quote(n)} or index type {quote(idx_type)} "
                            f"is not one glTF allows for {len(out)} elements")
        at = self._rows(i, idx_view, idx.get("byteOffset", 0), n, 1, np.dtype(_COMPONENTS[idx_type]).newbyteorder("<"))
        at = at[:, 0].astype(np.int64)
        if at.max() >= len(out):
            raise self.fail(f"accessor {i}'s sparse index {int(at.max())} is past its {len(out)} elements")
        if np.any(np.diff(at) <= 0):  # the specification: strictly increasing (a repeated one: which value?)
            k = int(np.flatnonzero(np.diff(at) <= 0)[0]) + 1
            raise self.fail(f"accessor {i}'s sparse indices do not increase (index {k} is {int(at[k])}, "
                            f"after {int(at[k - 1])})")
        out[at] = self._rows(i, val_view, val.get("byteOffset", 0), n, width, dtype)

    def _plan(self, order: list[int], parent: list[int], members: set, tracks: dict) -> list[tuple]:
        """Per joint in ``order``: ``(node, root, turned, moved, end site)``."""
        nodes = self.doc["nodes"]
        plan = []
        for n in order:
            root = parent[n] not in members
            turned, moved = (n, "rotation") in tracks, (n, "translation") in tracks
            leaf = not any(c in members for c in nodes[n].get("children", []))
            plan.append((n, root, turned, moved, leaf and not root and not turned and not moved))
        return plan

    def motion(self) -> Motion:
        from formats.model import Skeleton

        nodes, joints = self._skin()
        parent = _parents(nodes, self.where)
        members = set(joints) | _between(parent, joints)
        if len(members) > MAX_JOINTS:
            raise self.fail(f"the skin's {len(joints)} joints and the nodes between them are {len(members)}, "
                            f"more than the {MAX_JOINTS} a take is read with")
        order = _joint_order(nodes, parent, joints, members)
        tracks = self._tracks(members, nodes)
        plan = self._plan(order, parent, members, tracks)
        times, step = self._frame_times(tracks)
        self._check_size(len(times), plan)
        rest = [self._trs(nodes, n) for n, *_ in plan]
        self._check_unscaled(nodes, plan, rest)
        skel_joints, channels = self._joints(nodes, parent, plan, rest, tracks, times)
        self._finite(skel_joints, channels)
        return Motion(Skeleton(tuple(skel_joints)), channels, step, "m", {}, up="y", forward="z")

    def _finite(self, skel_joints: list, channels: np.ndarray) -> None:
        """Refuse a take whose offsets or channels are not finite: numbers of the file that are
        finite each but overflow together (a translation of 1e308 under a scale of 10, nodes
        above the skeleton scaling it by 1e200 twice), naming the first joint it happens to."""
        finite = np.isfinite(channels).all(axis=0)
        bad, col = [], 0
        for joint in skel_joints:
            if not (np.isfinite(joint.offset).all() and finite[col:col + len(joint.channels)].all()):
                bad.append(joint)
                break
            col += len(joint.channels)
        if bad:
            raise self.fail(f"joint {quote(bad[0].name)}: its transform overflows (the translations, "
                            "rotations and scales of the nodes make numbers too large for a float)")

    def _skin(self) -> tuple[list, list[int]]:
        """``(nodes, the skin's joints)``: one skin, whose joints are nodes of the file, each once."""
        skins = self.doc.get("skins") or []
        if not isinstance(skins, list) or len(skins) != 1:
            raise self.fail(f"a take in glTF is one skinned skeleton, and this file has "
                            f"{len(skins) if isinstance(skins, list) else 'no list of'} skins")
        nodes = self.doc.get("nodes") or []
        if not isinstance(nodes, list):
            raise self.fail("the file's nodes are not a list")
        joints = skins[0].get("joints") if isinstance(skins[0], dict) else None
        if not joints or not isinstance(joints, list) or not all(_count(n) and n < len(nodes) for n in joints):
            raise self.fail("the skin's joints are not nodes of the file")
        if len(joints) > MAX_JOINTS:
            raise self.fail(f"the skin has {len(joints)} joints, more than the {MAX_JOINTS} a take is read with")
        if len(set(joints)) != len(joints):
            raise self.fail("the skin lists a joint twice")
        return nodes, joints

    def _check_size(self, frames: int, plan: list[tuple]) -> None:
        """Refuse a take of more than MAX_TAKE_VALUES numbers before any is sampled."""
        width = sum(0 if end else 3 + (3 if root or moved else 0) for _, root, _, moved, end in plan)
        if frames * width > MAX_TAKE_VALUES:
            raise self.fail(f"the take would be {frames} frames of {width} channels, more than the "
                            f"{MAX_TAKE_VALUES} numbers a glTF take is read into")

    def _check_unscaled(self, nodes: list, plan: list[tuple], rest: list[tuple]) -> None:
        scaled = [k for k, (_, _, s) in enumerate(rest) if not np.allclose(s, 1.0, rtol=1e-5)]
        if scaled:
            n, s = plan[scaled[0]][0], rest[scaled[0]][2]
            raise self.fail(f"joint {_node_label(nodes, n)} is scaled ({', '.join(f'{v:g}' for v in s)}); "
                            "BVH-like skeletons have no scale")

    def _joints(self, nodes, parent, plan, rest, tracks, times) -> tuple[list, np.ndarray]:
        """``(the skeleton's joints, the channels (frames, n))`` of the joints ``plan`` lists."""
        from formats.model import Joint

        frames = len(times)
        index = {n: i for i, (n, *_) in enumerate(plan)}
        scale = None
        skel_joints, columns, still = [], [], []  # still: (column, joint) turned by its rest rotation alone
        for i, (n, root, turned, moved, end) in enumerate(plan):
            t, r, _ = rest[i]
            above = None
            if root:  # the nodes above the skeleton (an Armature) folded into its root
                above = self._above(parent, parent[n], nodes)
                if scale is not None and not np.isclose(above[2], scale, rtol=1e-6):
                    raise self.fail("the skeleton's roots are scaled differently")
                scale = above[2]
                trans, offset = self._root_place(tracks.get((n, "translation")), t, times, above)
            else:
                trans = (self._sample(tracks[(n, "translation")], times) * (scale or 1.0)) if moved else None
                offset = t * (scale or 1.0)
            name = nodes[n].get("name")
            name = name if isinstance(name, str) and name else f"joint{i}"
            p = -1 if root else index[parent[n]]
            offset = tuple(float(v) for v in offset)
            if end:
                skel_joints.append(Joint(name, p, offset, (), end_site=True))
                continue
            chans = []
            if root or moved:
                chans += ["Xposition", "Yposition", "Zposition"]
                columns.append(trans)
            chans += [f"{a}rotation" for a in READ_ORDER]
            if turned or root:
                columns.append(self._angles(tracks.get((n, "rotation")), r, times, above))
            else:  # the same angles every frame: made for all such joints at once, below
                still.append((len(columns), i))
                columns.append(None)
            skel_joints.append(Joint(name, p, offset, tuple(chans)))
        self._still_angles(columns, still, rest, frames)
        channels = np.concatenate(columns, axis=1) if columns else np.zeros((frames, 0))
        return skel_joints, channels

    def _root_place(self, track, t: np.ndarray, times: np.ndarray, above) -> tuple[np.ndarray, np.ndarray]:
        """A root joint's ``(translation every frame, offset)``, in the world of the nodes ``above``
        it (``(R, t, scale)``); ``track`` its translation track, if it has one."""
        a_rot, a_pos, a_scale = above
        trans = self._sample(track, times) if track is not None else np.tile(t, (len(times), 1))
        trans = a_pos + a_scale * (trans @ a_rot.T)
        offset = trans[0] if len(times) else a_pos + a_scale * (a_rot @ t)
        return trans, offset

    def _angles(self, track, r: np.ndarray, times: np.ndarray, above) -> np.ndarray:
        """A turned (or root) joint's unwrapped angles every frame: its rotation track, else its
        rest rotation ``r``; a root's turned by the nodes ``above`` it."""
        from formats.rotations import matrix_to_euler, quat_to_matrix, unwrap_euler

        quat = self._sample(track, times, quaternion=True) if track is not None else np.tile(r, (len(times), 1))
        rot = quat_to_matrix(quat[:, [3, 0, 1, 2]])
        return unwrap_euler(matrix_to_euler(above[0] @ rot if above is not None else rot, READ_ORDER))

    @staticmethod
    def _still_angles(columns: list, still: list[tuple[int, int]], rest: list[tuple], frames: int) -> None:
        """Fill the columns of the joints turned by their rest rotation alone, all at once (a
        constant track is its own unwrapping: unwrap_euler leaves it bit for bit)."""
        from formats.rotations import matrix_to_euler, quat_to_matrix

        if not still:
            return
        quats = np.array([rest[i][1] for _, i in still])
        angles = matrix_to_euler(quat_to_matrix(quats[:, [3, 0, 1, 2]]), READ_ORDER)
        for (c, _), a in zip(still, angles):
            columns[c] = np.broadcast_to(a, (frames, 3))

    def _tracks(self, members: set, nodes: list) -> dict:
        """``{(node, "rotation" | "translation"): (times, values, interpolation)}`` of the first animation."""
        anims = self.doc.get("animations") or []
        tracks = {}
        if not anims:
            return tracks
        anim = anims[0]
        for ch in anim.get("channels", []):
            target = ch.get("target", {})
            node, path = target.get("node"), target.get("path")
            if node in members and path in ("rotation", "translation"):
                what = f"the {path} of {_node_label(nodes, node)}"
                if (node, path) in tracks:  # the specification forbids it; which one wins is a guess
                    raise self.fail(f"two channels of the first animation target {what}")
                tracks[(node, path)] = self._track(anim, ch, path, what)
        return tracks

    def _track(self, anim: dict, ch: dict, path: str, what: str) -> tuple:
        """One channel's ``(key times, values, interpolation)``: SCALAR key times that do not
        decrease, and one value a key (three, CUBICSPLINE's in-tangent, value and out-tangent)."""
        try:
            sampler = anim["samplers"][ch["sampler"]]
            inp, out = sampler["input"], sampler["output"]
        except (KeyError, IndexError, TypeError):
            raise self.fail(f"the animation channel of {what} has no sampler") from None
        how = sampler.get("interpolation", "LINEAR")
        if how not in ("LINEAR", "STEP", "CUBICSPLINE"):
            raise self.fail(f"unknown interpolation {str(how)[:20]!r}")
        if self._item("accessors", inp).get("type") != "SCALAR":
            raise self.fail(f"the key times of {what} (accessor {inp}) are not SCALAR")
        keys, values = self.accessor(inp)[:, 0], self.accessor(out)
        if len(keys) == 0 or not np.isfinite(keys).all() or np.any(np.diff(keys) < 0):
            raise self.fail(f"the key times of {what} (accessor {inp}) do not increase")
        per_key = 3 if how == "CUBICSPLINE" else 1
        if len(values) != per_key * len(keys):
            raise self.fail(f"{what}: accessor {out} has {len(values)} values for the {len(keys)} key times "
                            f"of accessor {inp} ({how} has {per_key} a key)")
        self._check_values(values[1::3] if how == "CUBICSPLINE" else values, path, what, out)
        if inp not in self._key_accessors:  # samplers sharing key times hold them once
            self._key_accessors.add(inp)
            self.keys_held += len(keys)
        return keys, values, how

    def _check_values(self, values: np.ndarray, path: str, what: str, acc) -> None:
        """A track's key values: finite, three numbers a translation, four a rotation, whose
        length is not 0 (glTF's rotations are unit quaternions: they are normalised, but a
        zero one is no rotation at all)."""
        width = 4 if path == "rotation" else 3
        if values.shape[1] != width:
            raise self.fail(f"{what} (accessor {acc}) has {values.shape[1]} numbers a key, not {width}")
        if not np.isfinite(values).all():
            raise self.fail(f"{what} (accessor {acc}) has a value that is not a finite number")
        if path == "rotation":
            short = np.flatnonzero(np.sqrt(np.sum(values * values, axis=1)) < MIN_QUAT_NORM)
            if len(short):
                raise self.fail(f"{what} (accessor {acc}) is a quaternion of length 0 at key {int(short[0])} "
                                "(glTF rotations are unit quaternions)")

    def _trs(self, nodes: list, n: int):
        """Node ``n``'s rest ``(translation (3,), rotation xyzw (4,), scale (3,))``; a FormatError for
        numbers of the wrong count, a zero rotation or a singular matrix."""
        node = nodes[n]
        try:
            m = np.asarray(node["matrix"], dtype=np.float64).reshape(4, 4).T if "matrix" in node else None
            t = np.asarray(node.get("translation", (0, 0, 0)), dtype=np.float64).reshape(3)
            r = np.asarray(node.get("rotation", (0, 0, 0, 1)), dtype=np.float64).reshape(4)
            s = np.asarray(node.get("scale", (1, 1, 1)), dtype=np.float64).reshape(3)
        except (TypeError, ValueError):
            raise self.fail(f"{_node_label(nodes, n)}: its translation, rotation, scale or matrix is not "
                            "3, 4, 3 or 16 numbers") from None
        if m is not None:  # column-major; its scale is its columns' lengths
            s = np.linalg.norm(m[:3, :3], axis=0)
            if not np.all(s > 1e-12):  # (a FormatError is a ValueError: not inside the try above)
                raise self.fail(f"the matrix of {_node_label(nodes, n)} is singular")
            return m[:3, 3], matrix_to_quat(m[:3, :3] / s)[[1, 2, 3, 0]], s
        length = math.hypot(*r)  # hypot does not overflow, as r @ r would for 1e200
        if not length >= MIN_QUAT_NORM:
            raise self.fail(f"the rotation of {_node_label(nodes, n)} is a quaternion of length 0 "
                            "(glTF rotations are unit quaternions)")
        if not np.isfinite(r @ r):  # normalised as quat_to_matrix would, without overflowing
            r = r / length
        return t, r, s

    def _above(self, parent: list[int], p: int, nodes) -> tuple[np.ndarray, np.ndarray, float]:
        """The world transform of the nodes above a root joint: ``(R, t, uniform scale)``. Each
        node's world matrix is made once (``_world``), so many roots under one long chain cost
        the chain once; the walk up ends (:func:`_parents` refused cycles)."""
        from formats.rotations import quat_to_matrix

        chain = []
        while p != -1 and p not in self._world:
            chain.append(p)
            p = parent[p]
            if len(chain) + len(self._world) > MAX_JOINTS:
                raise self.fail(f"more than {MAX_JOINTS} nodes above the skeleton's roots, the most a take is "
                                "read with")
        m = np.eye(4) if p == -1 else self._world[p]
        for n in reversed(chain):  # from the top down
            t, q, s = self._trs(nodes, n)
            local = np.eye(4)
            local[:3, :3] = quat_to_matrix(q[[3, 0, 1, 2]]) * s
            local[:3, 3] = t
            m = self._world[n] = m @ local
        s = np.linalg.norm(m[:3, :3], axis=0)
        if not np.isfinite(m).all():
            raise self.fail("the nodes above the skeleton transform it by numbers too large for a float")
        if not np.allclose(s, s[0], rtol=1e-6) or not s[0] > 0:
            raise self.fail(f"the nodes above the skeleton scale it unevenly ({', '.join(f'{v:g}' for v in s)})")
        return m[:3, :3] / s[0], m[:3, 3], float(s[0])

    def _frame_times(self, tracks: dict) -> tuple[np.ndarray, float]:
        """``(times, frame time)``: the keys of the longest track where they are evenly spaced and
        span the animation (as an exporter's baked keys are), else from the first key to the last
        at the median key step: at most ``MAX_FRAMES`` frames, and ``FRAMES_PER_KEY`` for each
        key the file holds (a FormatError saying how many it would make). No animation: one frame."""
        if not tracks:
            return np.zeros(1), 1.0 / 30
        inputs = [t for t, _, _ in tracks.values()]
        t0, t1 = min(t[0] for t in inputs), max(t[-1] for t in inputs)
        if not t1 > t0:
            return np.array([t0]), 1.0 / 30
        moving = [t for t in inputs if t[-1] > t[0]]  # tracks with two key times at least
        if not moving:  # each track keys one time only, and they differ
            return np.array([t0, t1]), float(t1 - t0)
        longest = max(moving, key=len)
        step = (longest[-1] - longest[0]) / (len(longest) - 1)
        if (np.allclose(np.diff(longest), step, rtol=1e-3, atol=0)
                and longest[0] <= t0 + 1e-6 * step and longest[-1] >= t1 - 1e-6 * step):
            return longest.copy(), float(step)
        steps = np.diff(longest)
        step = float(np.median(steps[steps > 0]))
        count = (t1 - t0) / step + 1
        limit = min(MAX_FRAMES, FRAMES_PER_KEY * self.keys_held)
        if not count <= limit:
            raise self.fail(f"resampling the animation at its median key step ({step:.6g} s, from {t0:.6g} s "
                            f"to {t1:.6g} s) would make {count:.0f} frames; at most {limit} are made "
                            f"({FRAMES_PER_KEY} for each of the {self.keys_held} keys the file holds, "
                            f"{MAX_FRAMES} in all)")
        count = int(round(count - 1)) + 1
        return t0 + np.arange(count) * step, step

    @staticmethod
    def _sample(track, times: np.ndarray, quaternion: bool = False) -> np.ndarray:
        """A track's values at ``times``: LINEAR (slerp for rotations), STEP, or CUBICSPLINE's key values."""
        from formats.rotations import slerp

        keys, values, how = track
        if how == "CUBICSPLINE":
            values = values[1::3]
        n = min(len(keys), len(values))
        keys, values = keys[:n], values[:n]
        if n == 1:
            return np.broadcast_to(values[0], (len(times), values.shape[1])).copy()
        i = np.clip(np.searchsorted(keys, times, side="right") - 1, 0, n - 2)
        if how == "STEP":
            return values[np.where(times >= keys[-1], n - 1, i)]
        span = keys[i + 1] - keys[i]
        u = np.clip((times - keys[i]) / np.where(span > 0, span, 1.0), 0.0, 1.0)
        if quaternion:
            return slerp(values[i], values[i + 1], u)
        return values[i] + u[:, None] * (values[i + 1] - values[i])


def _companion_files(path) -> list[str]:
    """The files besides ``path`` that reading it takes, from its JSON alone (the binary chunk
    of a GLB not read): :meth:`Gltf.companion_files` without reading the take."""
    path = os.fspath(path)
    try:
        with open(path, "rb") as fp:
            head = fp.read(20)
            if head[:4] == b"glTF" and len(head) == 20:  # a GLB: its JSON chunk, not its binary one
                import struct

                data = head + fp.read(struct.unpack_from("<I", head, 12)[0])
            else:
                data = head + fp.read()
        return _buffer_files(_parse(data, path)[0], path)
    except (OSError, FormatError):
        return []


class Gltf(Format):
    """A glTF file (``.gltf``, or ``.glb``: :class:`formats.glb.Glb`) as ``formats.File``
    reads it: ``read()`` (:func:`read`), read whole."""

    def read(self) -> Motion:
        return read(self.source, self.name)

    def companion_files(self, read: bool = True) -> list[str]:
        """The files besides this one that reading it takes: its external buffers, where
        :func:`buffer_path` finds them (what ``formats.File.paths`` lists, so that no output
        replaces one). ``read``: from the take read whole (and kept: the document is parsed
        once, a FIFO read once), whose ``metadata[FILES]`` :func:`read` filled; False: from
        the document's JSON alone (a file another reader reads, ``formats.input_paths``).
        ``[]`` for a document that cannot be read: the reader says why when it reads it."""
        if not read:
            return _companion_files(self.source)
        try:
            return list(self.whole().metadata.get(FILES, ()))
        except (OSError, FormatError):
            return []

    write = staticmethod(write)
