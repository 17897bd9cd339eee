"""What is drawn: a posed figure made of unit meshes, and the colours of its sides.

The unit meshes come from trimesh once (``UnitMeshes``); a ``Figure`` fixes
the topology for a skeleton or marker set (which bones, which spheres, face
colours, the face index array) once, and ``Figure.pose(positions)`` places
every instance for one frame with a few vectorised numpy operations:

* a bone (joint and parent, skipped when its rest length is zero) is a
  capsule from the parent to the joint, tapering towards the joint: each unit
  capsule vertex is ``(t, offset)`` with t = 0 (parent end) or 1 (joint end)
  and ``offset`` on the unit sphere around that end, placed at
  ``p0 + t (p1 - p0) + r(t) R offset`` with R turning +z onto the bone;
* a joint or marker is an icosphere.

A NaN position (a marker not seen) makes its instances NaN; the kernel skips
their triangles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LEFT, CENTRE, RIGHT = 0, 1, 2
# default palette (linear 0..1 RGB): left blue, centre grey, right orange-red
SIDE_RGB = np.array([[0.22, 0.49, 0.85], [0.62, 0.64, 0.68], [0.89, 0.36, 0.24]])
JOINT_DARKEN = 0.8  # spheres a little darker than their bones

_SEP = "_.- "
# the CMU ASF bone names after their l/r prefix (lhumerus, rfemur ...)
_ASF_PARTS = {"hipjoint", "femur", "tibia", "foot", "toes", "clavicle", "humerus", "radius",
              "wrist", "hand", "fingers", "thumb"}


def side_of(name: str) -> int:
    """LEFT, RIGHT or CENTRE from a joint or marker name.

    ``LeftArm``, ``mixamorig:LeftHand``, ``LHipJoint``, ``L_Foot``, ``l.hand``,
    ``LASI``, ``hand.L``, ``Foot_l``, ``lhumerus`` are left (the same with
    Right/R right); a namespace before ``:`` is ignored. A one-letter prefix
    counts only before a capital, a digit or a separator (so ``LowerBack``
    and ``Root`` are centre).
    """
    base = name.rsplit(":", 1)[-1].strip()
    low = base.lower()
    if not low:
        return CENTRE
    for word, letter, side in (("left", "l", LEFT), ("right", "r", RIGHT)):
        if low.startswith(word):
            return side
        if low.endswith(word) and len(low) > len(word) and low[-len(word) - 1] in _SEP:
            return side
        if low[0] == letter and len(low) > 1:
            nxt = base[1]
            if nxt in _SEP or (base[0].isupper() and (nxt.isupper() or nxt.isdigit())):
                return side
            if low[1:] in _ASF_PARTS:
                return side
        if len(low) > 2 and low[-1] == letter and low[-2] in _SEP:
            return side
    return CENTRE


@dataclass
class UnitMeshes:
    """Unit capsule and icosphere, made once with trimesh."""

    capsule_t: np.ndarray  # (Vc,) 0 or 1: which end a vertex belongs to
    capsule_offset: np.ndarray  # (Vc, 3) unit offsets from that end (bone along +z)
    capsule_faces: np.ndarray  # (Fc, 3)
    sphere: np.ndarray  # (Vs, 3) unit vertices = normals
    sphere_faces: np.ndarray  # (Fs, 3)

    @classmethod
    def make(cls, capsule_sections=(10, 5), sphere_subdivisions=1) -> "UnitMeshes":
        import trimesh

        cap = trimesh.creation.capsule(height=1.0, radius=1.0, count=list(capsule_sections))
        v = np.asarray(cap.vertices, dtype=np.float64)
        t = (v[:, 2] > 0).astype(np.float64)
        offset = v - np.stack([np.zeros_like(t), np.zeros_like(t), t - 0.5], axis=1)
        offset /= np.linalg.norm(offset, axis=1, keepdims=True)
        ico = trimesh.creation.icosphere(subdivisions=sphere_subdivisions, radius=1.0)
        s = np.asarray(ico.vertices, dtype=np.float64)
        s /= np.linalg.norm(s, axis=1, keepdims=True)
        return cls(t, offset, np.asarray(cap.faces, dtype=np.int64), s,
                   np.asarray(ico.faces, dtype=np.int64))


def _bone_frames(d: np.ndarray) -> np.ndarray:
    """``(B, 3, 3)`` rotations whose third column is the unit direction of each ``d``."""
    with np.errstate(invalid="ignore", divide="ignore"):
        z = d / np.linalg.norm(d, axis=1, keepdims=True)
    # a helper axis not parallel to z: world X unless z is close to it, then world Y
    helper = np.zeros_like(z)
    near_x = np.abs(z[:, 0]) > 0.9
    helper[~near_x, 0] = 1.0
    helper[near_x, 1] = 1.0
    y = np.cross(z, helper)
    with np.errstate(invalid="ignore", divide="ignore"):
        y /= np.linalg.norm(y, axis=1, keepdims=True)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=2)


class Figure:
    """The meshes of one skeleton (bones + joint spheres) or marker set (spheres)."""

    def __init__(self, count: int, parents=None, names=None, rest_lengths=None, *,
                 joint_radius: float, bone_radius: float, taper: float = 0.35,
                 meshes: UnitMeshes | None = None, palette=SIDE_RGB):
        self.meshes = meshes or UnitMeshes.make()
        m = self.meshes
        self.count = count
        self.joint_radius = float(joint_radius)
        self.bone_radius = float(bone_radius)
        self.taper = float(taper)
        names = list(names) if names is not None else [""] * count
        sides = np.array([side_of(n) for n in names], dtype=np.int64)
        self.sides = sides
        bones = []
        if parents is not None:
            parents = np.asarray(parents, dtype=np.int64)
            for j, p in enumerate(parents):
                if p < 0:
                    continue
                if rest_lengths is not None and not rest_lengths[j] > 0:
                    continue  # zero-length bone (e.g. CMU's zero OFFSETs): nothing to draw
                bones.append((j, int(p)))
        self.bones = np.array(bones, dtype=np.int64).reshape(-1, 2)  # (B, 2): child, parent
        nb = len(self.bones)
        vc, vs = len(m.capsule_t), len(m.sphere)
        self.vertex_count = nb * vc + count * vs
        bone_faces = (m.capsule_faces[None] + (np.arange(nb) * vc)[:, None, None]).reshape(-1, 3)
        sphere_faces = (m.sphere_faces[None] + (nb * vc + np.arange(count) * vs)[:, None, None]).reshape(-1, 3)
        self.faces = np.ascontiguousarray(np.concatenate([bone_faces, sphere_faces]), dtype=np.int64)
        palette = np.asarray(palette, dtype=np.float64)
        bone_rgb = np.repeat(palette[sides[self.bones[:, 0]]] if nb else np.zeros((0, 3)),
                             len(m.capsule_faces), axis=0)
        sphere_rgb = np.repeat(palette[sides] * JOINT_DARKEN, len(m.sphere_faces), axis=0)
        self.face_rgb = np.ascontiguousarray(np.concatenate([bone_rgb, sphere_rgb]), dtype=np.float64)
        # per-vertex radius along a capsule: r(t) = bone_radius * (1 - taper t)
        self._cap_r = self.bone_radius * (1.0 - self.taper * m.capsule_t)
        self._cap_scaled = m.capsule_offset * self._cap_r[:, None]  # (Vc, 3)

    @classmethod
    def for_skeleton(cls, skeleton, scale: float, **kw) -> "Figure":
        lengths = np.linalg.norm(skeleton.offsets, axis=1)
        return cls(len(skeleton), skeleton.parents, skeleton.names, lengths,
                   joint_radius=0.022 * scale, bone_radius=0.016 * scale, **kw)

    @classmethod
    def for_markers(cls, count: int, names=None, hierarchy=None, scale: float = 1.0, **kw) -> "Figure":
        if hierarchy is not None:
            return cls(count, hierarchy.parents, names if names is not None else hierarchy.names,
                       None, joint_radius=0.018 * scale, bone_radius=0.010 * scale, **kw)
        return cls(count, None, names, joint_radius=0.018 * scale, bone_radius=0.0, **kw)

    def pose(self, positions: np.ndarray, vertices: np.ndarray | None = None,
             normals: np.ndarray | None = None):
        """World ``(V, 3)`` vertices and unit normals for one frame of ``(count, 3)`` positions."""
        m = self.meshes
        pos = np.asarray(positions, dtype=np.float64)
        nb, vc = len(self.bones), len(m.capsule_t)
        if vertices is None:
            vertices = np.empty((self.vertex_count, 3))
            normals = np.empty((self.vertex_count, 3))
        split = nb * vc
        if nb:
            p1 = pos[self.bones[:, 0]]
            p0 = pos[self.bones[:, 1]]
            d = p1 - p0
            rot = _bone_frames(d)  # (B, 3, 3)
            rt = np.swapaxes(rot, 1, 2)
            bv = vertices[:split].reshape(nb, vc, 3)
            np.matmul(self._cap_scaled[None], rt, out=bv)
            bv += p0[:, None, :]
            bv += m.capsule_t[None, :, None] * d[:, None, :]
            np.matmul(m.capsule_offset[None], rt, out=normals[:split].reshape(nb, vc, 3))
        sv = vertices[split:].reshape(self.count, len(m.sphere), 3)
        np.multiply(m.sphere[None], self.joint_radius, out=sv)
        sv += pos[:, None, :]
        normals[split:].reshape(self.count, len(m.sphere), 3)[...] = m.sphere[None]
        return vertices, normals

    def trimesh(self, positions: np.ndarray):
        """The posed figure as a ``trimesh.Trimesh`` with face colours (instances with NaN left out)."""
        import trimesh

        v, _ = self.pose(positions)
        ok = np.all(np.isfinite(v[self.faces]), axis=(1, 2))
        rgba = np.concatenate([np.round(self.face_rgb[ok] * 255), np.full((ok.sum(), 1), 255)], axis=1)
        mesh = trimesh.Trimesh(vertices=np.nan_to_num(v), faces=self.faces[ok],
                               face_colors=rgba.astype(np.uint8), process=False)
        mesh.remove_unreferenced_vertices()
        return mesh
