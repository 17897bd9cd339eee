"""What is drawn: a posed figure made of unit meshes, and the colours of its sides.

The unit meshes come from trimesh once (``UnitMeshes``); a ``Figure`` fixes
the topology for a skeleton or marker set (which bones, which spheres, face
colours, the face index array) once, and ``Figure.pose(positions)`` places
every instance for one frame with a few vectorised numpy operations:

* a bone (joint and parent; skipped when its rest length is zero, drawn
  once when several children sit at the same offset) is a
  capsule from the parent to the joint, tapering towards the joint: each unit
  capsule vertex is ``(t, offset)`` with t = 0 (parent end) or 1 (joint end)
  and ``offset`` on the unit sphere around that end, placed at
  ``p0 + t (p1 - p0) + r(t) R offset`` with R turning +z onto the bone;
* a joint or marker is an icosphere;
* a link (two markers of a marker take that keep their distance over the take,
  found by :func:`rigid_links`) is a thin capsule between them, so that a
  marker take reads as a body.

A NaN position (a marker not seen) makes its instances NaN; the kernel skips
their triangles.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from formats._text import figure_size
from formats.conventions import CENTRE, sides_of
from mocapctl.raster.survey import LINK_SAMPLE

# default palette (linear 0..1 RGB), indexed by side (formats.conventions.LEFT ...): left blue, centre grey, right orange-red
SIDE_RGB = np.array([[0.22, 0.49, 0.85], [0.62, 0.64, 0.68], [0.89, 0.36, 0.24]])
JOINT_DARKEN = 0.8  # spheres a little darker than their bones

#: what :func:`rigid_links` takes for a rigid pair: the distance varies by at most this
#: share of its mean (soft tissue moves thigh markers by 1-2 %; across a knee, 3 % and more)
RIGID_SPREAD = 0.02
LINK_REACH = 0.35  # links no longer than this share of the figure's size
LINKS_PER_MARKER = 3  # each marker keeps its nearest rigid partners only


#: sphere and bone radii, as shares of the figure's size (``Framing.scale``): a skeleton's
#: joints, markers with a hierarchy's bones, markers with links (render's, and view's page's)
RADII = {"skeleton": (0.022, 0.016), "hierarchy": (0.018, 0.010), "markers": (0.016, 0.0045)}


def figure_kind(markers: bool, hierarchy) -> str:
    """Which of ``RADII`` a take is drawn as."""
    return "skeleton" if not markers else "markers" if hierarchy is None else "hierarchy"


def links_of(markers: bool, hierarchy, link_frames, scale: float) -> np.ndarray:
    """The links drawn between a take's markers: :func:`rigid_links` of the frames its survey
    kept (``Survey.link_frames``) for a marker take without a hierarchy, else none. What
    render draws and what view sends its page."""
    if figure_kind(markers, hierarchy) != "markers" or link_frames is None or not len(link_frames):
        return np.zeros((0, 2), dtype=np.int64)
    return rigid_links(link_frames, None, scale)


def link_sides(sides, links) -> list[int]:
    """The side of each link: the side both its markers are on, else centre."""
    sides = np.asarray(sides, dtype=np.int64)
    return [int(sides[a]) if sides[a] == sides[b] else CENTRE for a, b in np.asarray(links).reshape(-1, 2)]


def rigid_links(positions: np.ndarray, names=None, size: float | None = None) -> np.ndarray:
    """``(L, 2)`` index pairs of markers that stay the same distance apart over ``(F, M, 3)``
    positions (NaN: not seen): the markers of one body segment.

    A pair is rigid when its distance varies by at most ``RIGID_SPREAD`` of its mean
    over the frames where both are seen (half of those looked at, at least) and is no
    longer than ``LINK_REACH`` of the figure's size. Each marker keeps its
    ``LINKS_PER_MARKER`` nearest rigid partners, so a cluster of four thigh markers is
    a few lines, not a hairball. Names play no part (``names`` is for the colours),
    so left and right pelvis markers are linked, as the pelvis is one bone; a take of
    very few frames shows little motion and may link markers that merely stood still
    together (the 10 frames of OpenSim's gait10dof18musc TRC link the two thighs).
    """
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 3 or p.shape[1] < 2 or not len(p):
        return np.zeros((0, 2), dtype=np.int64)
    m = p.shape[1]
    size = figure_size(p) if size is None else size
    q = p[::max(1, len(p) // LINK_SAMPLE)]
    d = np.sqrt(((q[:, :, None, :] - q[:, None, :, :]) ** 2).sum(axis=-1))  # (F, M, M), NaN unseen
    count = np.isfinite(d).sum(axis=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # pairs never seen together
        mean, spread = np.nanmean(d, axis=0), np.nanstd(d, axis=0)
    ok = (count >= max(2, len(q) // 2)) & (mean > 0) & (mean <= LINK_REACH * size) \
        & (spread <= RIGID_SPREAD * mean) & ~np.eye(m, dtype=bool)
    length = np.where(ok, mean, np.inf)
    keep = np.zeros((m, m), dtype=bool)
    nearest = np.argsort(length, axis=1)[:, :LINKS_PER_MARKER]
    rows = np.repeat(np.arange(m), nearest.shape[1])
    cols = nearest.ravel()
    good = np.isfinite(length[rows, cols])
    keep[rows[good], cols[good]] = keep[cols[good], rows[good]] = True
    a, b = np.nonzero(np.triu(keep, 1))
    return np.stack([a, b], axis=1).astype(np.int64)


@dataclass
class UnitMeshes:
    """Unit capsule and icosphere, made once with trimesh."""

    capsule_t: np.ndarray  # (Vc,) 0 or 1: which end a vertex belongs to
    capsule_offset: np.ndarray  # (Vc, 3) unit offsets from that end (bone along +z)
    capsule_faces: np.ndarray  # (Fc, 3)
    sphere: np.ndarray  # (Vs, 3) unit vertices = normals
    sphere_faces: np.ndarray  # (Fs, 3)

    @classmethod
    def for_pixels(cls, joint_px: float, bone_px: float) -> "UnitMeshes":
        """Meshes as fine as their size on screen needs (radii in pixels): a sphere a few
        pixels wide does not need 320 triangles, nor one that fills the frame 20."""
        subdivisions = 0 if joint_px < 4 else 1 if joint_px < 12 else 2
        sections = (6, 3) if bone_px < 3 else (10, 5) if bone_px < 8 else (16, 8)
        return cls.make(sections, subdivisions)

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


def _bone_frames(d: np.ndarray):
    """Unit axes ``x, y, z`` ``(B, 3)`` of a frame per bone, z along ``d`` (NaN for zero length).

    Written out component by component: ``np.cross`` and ``np.linalg.norm``
    cost more in call overhead than the arithmetic on a few dozen bones.
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        z = d / np.sqrt(np.einsum("bi,bi->b", d, d))[:, None]
        # y = z × helper, the helper being world X, or world Y where z is close to X
        near_x = np.abs(z[:, 0]) > 0.9
        y = np.empty_like(z)
        # z × X = (0, z2, -z1); z × Y = (-z2, 0, z0)
        y[:, 0] = np.where(near_x, -z[:, 2], 0.0)
        y[:, 1] = np.where(near_x, 0.0, z[:, 2])
        y[:, 2] = np.where(near_x, z[:, 0], -z[:, 1])
        y /= np.sqrt(np.einsum("bi,bi->b", y, y))[:, None]
    x = np.empty_like(z)  # x = y × z
    x[:, 0] = y[:, 1] * z[:, 2] - y[:, 2] * z[:, 1]
    x[:, 1] = y[:, 2] * z[:, 0] - y[:, 0] * z[:, 2]
    x[:, 2] = y[:, 0] * z[:, 1] - y[:, 1] * z[:, 0]
    return x, y, z


class Figure:
    """The meshes of one skeleton (bones + joint spheres) or marker set (spheres)."""

    def __init__(self, count: int, parents=None, names=None, rest_offsets=None, *,
                 joint_radius: float, bone_radius: float, taper: float = 0.35,
                 meshes: UnitMeshes | None = None, palette=SIDE_RGB, links=None):
        self.meshes = meshes or UnitMeshes.make()
        m = self.meshes
        self.count = count
        self.joint_radius = float(joint_radius)
        self.bone_radius = float(bone_radius)
        self.taper = float(taper)
        names = list(names) if names is not None else [""] * count
        sides = np.array(sides_of(names), dtype=np.int64)
        self.sides = sides
        bones = []
        if parents is not None:
            parents = np.asarray(parents, dtype=np.int64)
            offsets = None if rest_offsets is None else np.asarray(rest_offsets, dtype=np.float64)
            lengths = None if offsets is None else np.linalg.norm(offsets, axis=1)
            kept: dict = {}  # (parent, rest offset) -> index in bones
            for j, p in enumerate(parents):
                if p < 0:
                    continue
                if lengths is not None and not lengths[j] > 1e-9 * max(lengths.max(), 1.0):
                    continue  # zero-length bone (e.g. CMU's zero OFFSETs): nothing to draw
                key = None if offsets is None else (int(p), *np.round(offsets[j], 9))
                if key is not None and key in kept:
                    # the same bone twice (Chest -> LeftCollar, RightCollar and Neck all at the
                    # same offset): draw it once, in the centre colour if one of them is centre
                    if sides[j] == CENTRE:
                        bones[kept[key]] = (j, int(p))
                    continue
                if key is not None:
                    kept[key] = len(bones)
                bones.append((j, int(p)))
        bone_sides = [int(sides[j]) for j, _ in bones]
        links = np.zeros((0, 2), dtype=np.int64) if links is None else np.asarray(links, dtype=np.int64).reshape(-1, 2)
        bones.extend((int(a), int(b)) for a, b in links)
        bone_sides.extend(link_sides(sides, links))
        self.bones = np.array(bones, dtype=np.int64).reshape(-1, 2)  # (B, 2): child, parent
        nb = len(self.bones)
        vc, vs = len(m.capsule_t), len(m.sphere)
        self.vertex_count = nb * vc + count * vs
        bone_faces = (m.capsule_faces[None] + (np.arange(nb) * vc)[:, None, None]).reshape(-1, 3)
        sphere_faces = (m.sphere_faces[None] + (nb * vc + np.arange(count) * vs)[:, None, None]).reshape(-1, 3)
        self.faces = np.ascontiguousarray(np.concatenate([bone_faces, sphere_faces]), dtype=np.int64)
        palette = np.asarray(palette, dtype=np.float64)
        bone_rgb = np.repeat(palette[np.array(bone_sides, dtype=np.int64)] if nb else np.zeros((0, 3)),
                             len(m.capsule_faces), axis=0)
        sphere_rgb = np.repeat(palette[sides] * JOINT_DARKEN, len(m.sphere_faces), axis=0)
        self.face_rgb = np.ascontiguousarray(np.concatenate([bone_rgb, sphere_rgb]), dtype=np.float64)
        # per-vertex radius along a capsule: r(t) = bone_radius * (1 - taper t)
        self._cap_r = self.bone_radius * (1.0 - self.taper * m.capsule_t)
        self._cap_scaled = m.capsule_offset * self._cap_r[:, None]  # (Vc, 3)
        self._cap5 = np.column_stack([self._cap_scaled, 1.0 - m.capsule_t, m.capsule_t])  # (Vc, 5)
        self._bone_m = np.zeros((nb, 5, 3))
        self._sphere4 = np.column_stack([m.sphere * self.joint_radius, np.ones(len(m.sphere))])  # (Vs, 4)
        self._sphere_m = np.zeros((count, 4, 3))
        self._sphere_m[:, :3, :] = np.eye(3)

    @classmethod
    def for_skeleton(cls, skeleton, scale: float, **kw) -> "Figure":
        joint, bone = RADII["skeleton"]
        return cls(len(skeleton), skeleton.parents, skeleton.names, skeleton.offsets,
                   joint_radius=joint * scale, bone_radius=bone * scale, **kw)

    @classmethod
    def for_markers(cls, count: int, names=None, hierarchy=None, scale: float = 1.0, links=None,
                    **kw) -> "Figure":
        """Spheres for markers, with the hierarchy's bones between them, else thin ``links``
        between them (:func:`links_of`)."""
        if hierarchy is not None:
            joint, bone = RADII["hierarchy"]
            return cls(count, hierarchy.parents, names if names is not None else hierarchy.names,
                       hierarchy.offsets, joint_radius=joint * scale, bone_radius=bone * scale, **kw)
        joint, bone = RADII["markers"]
        return cls(count, None, names, joint_radius=joint * scale, bone_radius=bone * scale, taper=0.0,
                   links=links, **kw)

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
            bm = self._bone_m  # rows: the bone's axes x, y, z, then p0 and p1
            np.take(pos, self.bones[:, 1], axis=0, out=bm[:, 3])
            np.take(pos, self.bones[:, 0], axis=0, out=bm[:, 4])
            bm[:, 0], bm[:, 1], bm[:, 2] = _bone_frames(bm[:, 4] - bm[:, 3])
            # vertex = r(t) (o_x x + o_y y + o_z z) + (1 - t) p0 + t p1: (1, Vc, 5) @ (B, 5, 3)
            np.matmul(self._cap5[None], bm, out=vertices[:split].reshape(nb, vc, 3))
            np.matmul(m.capsule_offset[None], bm[:, :3], out=normals[:split].reshape(nb, vc, 3))
        sm = self._sphere_m  # rows: identity, then the centre
        sm[:, 3] = pos
        np.matmul(self._sphere4[None], sm, out=vertices[split:].reshape(self.count, len(m.sphere), 3))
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
