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
Reading glTF is not implemented.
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
