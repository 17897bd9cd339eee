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
declared up/forward (``formats.rotations.change_of_basis``; none declared:
the HAL's Y up, +Z forward, glTF's own). A position channel replaces that axis
of the OFFSET (the project's convention, ``formats.pose``).

The JSON is built with pygltflib (the ``gltf`` extra); the capsule with trimesh.
``.gltf`` embeds its buffer as a base64 data URI, so it is one file as ``.glb`` is.

:func:`read` takes back a file that carries one skinned skeleton and its
animation (as we, Blender or three.js write them): see its doc.
"""

from __future__ import annotations

import base64
import os

import numpy as np
import pygltflib as g

from formats import pose, units as length_units
from formats.conventions import DEFAULT_FORWARD
from formats.errors import FormatError
from formats.model import Motion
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
    up = take.up or "y"
    forward = take.forward or DEFAULT_FORWARD.get(up.lstrip("-"), "z")
    return factor, change_of_basis(up, forward, "y", "z")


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
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
READ_ORDER = "ZXY"  # glTF stores quaternions; the Euler order the channels are written in
MAX_VALUES = 1 << 28  # an accessor of more numbers than this is refused, not allocated
MAX_FRAMES = 10_000_000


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
    """
    where = name or (os.fspath(source) if isinstance(source, (str, os.PathLike)) else "<input>")
    if isinstance(source, (str, os.PathLike)):
        with open(source, "rb") as fp:
            data = fp.read()
        folder = os.path.dirname(os.fspath(source))
    else:
        data, folder = source.read(), None
    doc, blob = _parse(data, where)
    try:
        return _Reader(doc, blob, folder, where).motion()
    except FormatError:
        raise
    except (KeyError, IndexError, TypeError, ValueError, AttributeError, RecursionError, OverflowError) as e:
        # the document's structure is not what glTF says (a node that is not an object ...)
        raise FormatError(f"a glTF document this reader cannot follow ({type(e).__name__}: "
                          f"{str(e)[:60]})", where) from None


def _parse(data: bytes, where: str) -> tuple[dict, bytes | None]:
    import json
    import struct

    if data[:4] == b"glTF":
        if len(data) < 20:
            raise FormatError("a GLB shorter than its header", where, offset=0)
        _, version, length = struct.unpack_from("<4sII", data)
        if version != 2:
            raise FormatError(f"GLB version {version}; glTF 2.0 is read", where, offset=4)
        chunks, at = {}, 12
        while at + 8 <= min(length, len(data)):
            size, kind = struct.unpack_from("<I4s", data, at)
            chunks.setdefault(kind, data[at + 8:at + 8 + size])
            at += 8 + size + (-size % 4)
        if b"JSON" not in chunks:
            raise FormatError("a GLB without a JSON chunk", where, offset=12)
        text, blob = chunks[b"JSON"], chunks.get(b"BIN\0")
    else:
        text, blob = data, None
    try:
        doc = json.loads(text)
    except (ValueError, UnicodeDecodeError) as e:
        raise FormatError(f"not glTF JSON: {str(e)[:80]}", where) from None
    asset = doc.get("asset") if isinstance(doc, dict) else None
    if not isinstance(asset, dict) or not str(asset.get("version", "")).startswith("2"):
        raise FormatError("not a glTF 2.0 document (asset.version)", where)
    return doc, blob


class _Reader:
    def __init__(self, doc: dict, blob: bytes | None, folder: str | None, where: str):
        self.doc, self.blob, self.folder, self.where = doc, blob, folder, where
        self._buffers: dict[int, bytes] = {}

    def fail(self, message: str):
        return FormatError(message, self.where)

    def buffer(self, i: int) -> bytes:
        if i not in self._buffers:
            buf = self.doc["buffers"][i]
            uri = buf.get("uri")
            if uri is None:
                if self.blob is None:
                    raise self.fail(f"buffer {i} has no uri and there is no GLB binary chunk")
                data = self.blob
            elif uri.startswith("data:"):
                data = base64.b64decode(uri.partition(",")[2])
            else:
                from urllib.parse import unquote

                if self.folder is None:
                    raise self.fail(f"buffer {i} is the file {uri!r}, and a stream has no folder to find it in")
                try:
                    with open(os.path.join(self.folder, unquote(uri)), "rb") as fp:
                        data = fp.read()
                except OSError as e:
                    raise self.fail(f"buffer {i}: cannot read {uri[:80]!r} ({e.strerror})") from None
            self._buffers[i] = data
        return self._buffers[i]

    def accessor(self, i: int) -> np.ndarray:
        """Accessor ``i`` as float64 ``(count, width)`` (normalised integers scaled to [-1, 1] / [0, 1])."""
        try:
            acc = self.doc["accessors"][i]
            dtype = np.dtype(_COMPONENTS[acc["componentType"]]).newbyteorder("<")
            width, count = _WIDTH[acc["type"]], int(acc["count"])
            if not 0 <= count * width <= MAX_VALUES:
                raise ValueError(f"count {count}")
            out = np.zeros((count, width))
            if "bufferView" in acc:
                view = self.doc["bufferViews"][acc["bufferView"]]
                data = self.buffer(view.get("buffer", 0))
                start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
                stride = view.get("byteStride") or dtype.itemsize * width
                rows = np.ndarray((count, width), dtype, buffer=data, offset=start, strides=(stride, dtype.itemsize))
                with np.errstate(invalid="ignore", over="ignore"):
                    out = rows.astype(np.float64)
            if acc.get("normalized") and dtype.kind in "iu":
                out = np.maximum(out / np.iinfo(dtype).max, -1.0)
        except (KeyError, IndexError, TypeError, ValueError) as e:
            raise self.fail(f"accessor {i} cannot be read ({type(e).__name__}: {str(e)[:60]})") from None
        return out

    def motion(self) -> Motion:
        from formats.model import Joint, Skeleton
        from formats.rotations import matrix_to_euler, quat_to_matrix, unwrap_euler

        doc = self.doc
        skins = doc.get("skins") or []
        if len(skins) != 1:
            raise self.fail(f"a take in glTF is one skinned skeleton, and this file has {len(skins)} skins")
        nodes = doc.get("nodes") or []
        joints = list(skins[0].get("joints") or [])
        if not joints or not all(isinstance(n, int) and 0 <= n < len(nodes) for n in joints):
            raise self.fail("the skin's joints are not nodes of the file")
        parent = {c: p for p, n in enumerate(nodes) for c in n.get("children", [])}
        members = set(joints)
        tracks = self._tracks(members)
        order: list[int] = []  # depth first from the joints whose parent is not a joint

        def visit(n):
            if n in index_seen:
                raise self.fail(f"node {n} is its own ancestor, or two nodes' child")
            index_seen.add(n)
            order.append(n)
            for c in nodes[n].get("children", []):
                if c in members:
                    visit(c)

        index_seen: set[int] = set()

        for n in joints:
            if parent.get(n) not in members:
                visit(n)
        index = {n: i for i, n in enumerate(order)}
        times, step = self._frame_times(tracks)
        frames = len(times)
        scale = None
        skel_joints, columns = [], []
        for i, n in enumerate(order):
            t, r, s = self._trs(nodes[n])
            if not np.allclose(s, 1.0, rtol=1e-5):
                raise self.fail(f"joint {nodes[n].get('name', n)!r} is scaled ({', '.join(f'{v:g}' for v in s)}); "
                                "BVH-like skeletons have no scale")
            root = parent.get(n) not in members
            turned = (n, "rotation") in tracks
            moved = (n, "translation") in tracks
            quat = self._sample(tracks[(n, "rotation")], times, quaternion=True) if turned else np.tile(r, (frames, 1))
            trans = self._sample(tracks[(n, "translation")], times) if moved else np.tile(t, (frames, 1))
            rot = quat_to_matrix(quat[:, [3, 0, 1, 2]])
            if root:  # the nodes above the skeleton (an Armature) folded into its root
                a_rot, a_pos, a_scale = self._above(parent, parent.get(n), nodes)
                if scale is not None and not np.isclose(a_scale, scale, rtol=1e-6):
                    raise self.fail("the skeleton's roots are scaled differently")
                scale = a_scale
                rot = a_rot @ rot
                trans = a_pos + a_scale * (trans @ a_rot.T)
                offset = trans[0] if frames else a_pos + a_scale * (a_rot @ t)
            else:
                trans = trans * (scale or 1.0)
                offset = t * (scale or 1.0)
            name = nodes[n].get("name") or f"joint{i}"
            leaf = not any(c in members for c in nodes[n].get("children", []))
            p = -1 if root else index[parent[n]]
            if leaf and not root and not turned and not moved:
                skel_joints.append(Joint(name, p, tuple(float(v) for v in offset), (), end_site=True))
                continue
            chans = []
            if root or moved:
                chans += ["Xposition", "Yposition", "Zposition"]
                columns.append(trans)
            chans += [f"{a}rotation" for a in READ_ORDER]
            columns.append(unwrap_euler(matrix_to_euler(rot, READ_ORDER)))
            skel_joints.append(Joint(name, p, tuple(float(v) for v in offset), tuple(chans)))
        channels = np.concatenate(columns, axis=1) if columns else np.zeros((frames, 0))
        return Motion(Skeleton(tuple(skel_joints)), channels, step, "m", {}, up="y", forward="z")

    def _tracks(self, members: set) -> dict:
        """``{(node, "rotation" | "translation"): (times, values, interpolation)}`` of the first animation."""
        anims = self.doc.get("animations") or []
        tracks = {}
        if not anims:
            return tracks
        anim = anims[0]
        for ch in anim.get("channels", []):
            target = ch.get("target", {})
            if target.get("node") in members and target.get("path") in ("rotation", "translation"):
                try:
                    sampler = anim["samplers"][ch["sampler"]]
                    keys = self.accessor(sampler["input"])[:, 0]
                    values = self.accessor(sampler["output"])
                except (KeyError, IndexError, TypeError):
                    raise self.fail(f"animation channel for node {target.get('node')} has no sampler") from None
                how = sampler.get("interpolation", "LINEAR")
                if how not in ("LINEAR", "STEP", "CUBICSPLINE"):
                    raise self.fail(f"unknown interpolation {str(how)[:20]!r}")
                if len(keys) == 0 or np.any(np.diff(keys) < 0):
                    raise self.fail(f"the key times of node {target['node']}'s {target['path']} do not increase")
                tracks[(target["node"], target["path"])] = (keys, values, how)
        return tracks

    def _trs(self, node: dict):
        """A node's rest ``(translation (3,), rotation xyzw (4,), scale (3,))``."""
        if "matrix" in node:
            m = np.asarray(node["matrix"], dtype=np.float64).reshape(4, 4).T  # column-major
            s = np.linalg.norm(m[:3, :3], axis=0)
            r = m[:3, :3] / np.where(s > 0, s, 1.0)
            q = matrix_to_quat(r)
            return m[:3, 3], q[[1, 2, 3, 0]], s
        return (np.asarray(node.get("translation", (0, 0, 0)), dtype=np.float64),
                np.asarray(node.get("rotation", (0, 0, 0, 1)), dtype=np.float64),
                np.asarray(node.get("scale", (1, 1, 1)), dtype=np.float64))

    def _above(self, parent: dict, p, nodes) -> tuple[np.ndarray, np.ndarray, float]:
        """The world transform of the nodes above a root joint: ``(R, t, uniform scale)``."""
        from formats.rotations import quat_to_matrix

        m = np.eye(4)
        while p is not None:
            t, q, s = self._trs(nodes[p])
            local = np.eye(4)
            local[:3, :3] = quat_to_matrix(q[[3, 0, 1, 2]]) * s
            local[:3, 3] = t
            m = local @ m
            p = parent.get(p)
        s = np.linalg.norm(m[:3, :3], axis=0)
        if not np.allclose(s, s[0], rtol=1e-6) or not s[0] > 0:
            raise self.fail(f"the nodes above the skeleton scale it unevenly ({', '.join(f'{v:g}' for v in s)})")
        return m[:3, :3] / s[0], m[:3, 3], float(s[0])

    @staticmethod
    def _frame_times(tracks: dict) -> tuple[np.ndarray, float]:
        """``(times, frame time)``: the keys of the longest track where they are evenly spaced and
        span the animation (as an exporter's baked keys are), else from the first key to the last
        at the median key step. No animation: one frame."""
        if not tracks:
            return np.zeros(1), 1.0 / 30
        inputs = [t for t, _, _ in tracks.values()]
        t0, t1 = min(t[0] for t in inputs), max(t[-1] for t in inputs)
        longest = max(inputs, key=len)
        if len(longest) < 2 or not t1 > t0:
            return np.array([t0]), 1.0 / 30
        step = (longest[-1] - longest[0]) / (len(longest) - 1)
        if (np.allclose(np.diff(longest), step, rtol=1e-3, atol=0)
                and longest[0] <= t0 + 1e-6 * step and longest[-1] >= t1 - 1e-6 * step):
            return longest.copy(), float(step)
        steps = np.diff(longest)
        step = float(np.median(steps[steps > 0]))
        count = int(round((t1 - t0) / step)) + 1
        if not 0 < count <= MAX_FRAMES:
            raise ValueError(f"{count} frames at the median key step")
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
