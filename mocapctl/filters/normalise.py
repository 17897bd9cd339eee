"""Axis, unit, floor and root-motion conventions of a stream (``mocapctl normalise``).

Axes: a change of basis ``B`` (a rotation: a signed permutation with
determinant +1) takes the source's up and forward axes to the target's.
The source axes come from the header keys ``up``/``forward`` when a stream
carries them (this filter writes them), else from the options, by default
BVH's: Y up, characters facing +Z. Mechanical streams stay mechanical:

* offsets become ``s·B·o`` (``s`` the unit scale);
* a position channel on axis ``a`` becomes the channel of axis ``B·a``
  (renamed, sign folded into its value, scaled by ``s``), so partial sets of
  position channels stay exact with either FK convention;
* three rotation channels: ``R' = B·R·Bᵀ``, re-expressed as Euler angles in
  the joint's own channel order (principal branch, then whole turns removed
  frame to frame); one or two rotation channels: the rotation axes are
  renamed like position channels (exact);
* world positions, if present, become ``s·B·p``.

Floor (``floor_window`` seconds of look-ahead, 0 for the whole take): the
lowest point of the foot joints (names with foot/toe/ankle/heel, their end
sites included) — or of every joint or marker when none is named so — over
the first ``floor_window`` seconds is moved to height 0. The frames of that
window are held back until it is full (that is the latency); the shift is
then applied to the whole take. Without positions in the frames, the
compiled forward kinematics (hal.kinematics.forward) gives them (position channels replace offsets).

Root motion: a new root joint ``Root`` (on the ground, at the hips'
horizontal position, turned by the hips' heading about the up axis) becomes
the parent of the hips, whose channels are re-expressed relative to it, as
game engines expect. Needs a root joint with three position and three
rotation channels.
"""

from __future__ import annotations

import numpy as np

from formats.conventions import resolve_axes
from formats.model import Joint, Skeleton
from formats.units import scale as units_scale
from formats.rotations import (axis_matrix, axis_vector, change_of_basis, euler_to_matrix, matrix_to_euler,
                               unwrap_degrees)
from formats.stream.arrays import frame_arrays, put_frame_arrays
from mocapctl.filters.driver import Filter, FilterError
from mocapctl.filters.layout import ChannelLayout

FOOT_WORDS = ("foot", "toe", "ankle", "heel")

#: how a --from-forward along the source's up axis is refused (``resolve_axes``)
SOURCE_AXES = ("the source up and forward axes must be perpendicular: --from-forward {forward} "
               "and up {up} (--from-up, or the header's)")


def _axis_map(b: np.ndarray, axis: int) -> tuple[int, float]:
    k = int(np.flatnonzero(b[:, axis])[0])
    return k, float(b[k, axis])


def transform_skeleton(skeleton: Skeleton, b: np.ndarray, scale: float):
    """The skeleton in the new basis and units, and per channel column ``(sign*scale or
    sign, kind)`` where kind is "p" (position), "r3" (a three-channel rotation), "r" (renamed)."""
    joints, col_factor = [], []
    for j, joint in enumerate(skeleton.joints):
        rot3 = len([c for c in joint.channels if c.endswith("rotation")]) == 3
        names = []
        for c in joint.channels:
            axis = "XYZ".index(c[0])
            if c.endswith("position"):
                k, sign = _axis_map(b, axis)
                names.append("XYZ"[k] + "position")
                col_factor.append(sign * scale)
            elif rot3:
                names.append(c)
                col_factor.append(np.nan)
            else:
                k, sign = _axis_map(b, axis)
                names.append("XYZ"[k] + "rotation")
                col_factor.append(sign)
        joints.append(Joint(joint.name, joint.parent, tuple(float(v) for v in scale * (b @ np.array(joint.offset))),
                            tuple(names), joint.end_site))
    return Skeleton(tuple(joints)), np.array(col_factor)


def foot_points(names: list[str]) -> np.ndarray:
    idx = [i for i, n in enumerate(names) if any(w in n.lower() for w in FOOT_WORDS)]
    return np.array(idx if idx else range(len(names)), dtype=np.int64)


class Normalise(Filter):
    """``mocapctl normalise``: axes, units, floor, root motion."""

    def __init__(self, header, up=None, forward=None, units=None, from_units=None,
                 from_up=None, from_forward=None, floor=False, floor_window=2.0, root_motion=False):
        super().__init__(header)
        name = header.source or "<stream>"
        src_up, src_fwd = resolve_axes(from_up, from_forward, header.up, header.forward, SOURCE_AXES)
        to_up, forward = resolve_axes(up, forward, src_up, src_fwd)
        self.b = change_of_basis(src_up, src_fwd, to_up, forward)
        self.identity = bool(np.array_equal(self.b, np.eye(3)))
        self.up_axis = int(np.flatnonzero(axis_vector(to_up))[0])
        self.up_sign = float(axis_vector(to_up)[self.up_axis])
        src_units = from_units or header.units
        if units is not None and src_units is None:
            raise FilterError(f"the stream does not say its units; give --from-units to convert to {units}", name)
        self.scale = units_scale(src_units, units) if units is not None else 1.0
        self.skeleton, self.col_factor, self.layout = self._transformed(header.skeleton, name)
        self._prev_rot = [None] * (len(self.layout.rot_groups) if self.layout is not None else 0)
        self.root_motion = root_motion
        if root_motion:
            self._setup_root_motion(name)
        self.floor = floor
        self.floor_frames = None if not floor else (int(round(floor_window * header.frame_rate)) or None)
        self.shift = 0.0
        self._held: list[tuple] = []  # (frames, channels, positions) of the floor window
        self.base_header = header.replace(skeleton=self.skeleton, units=units or src_units, up=to_up, forward=forward)
        self.out_header = None if floor else self._final_header()
        self.latency = 0 if not floor else self.floor_frames  # None: the whole take

    def _transformed(self, skeleton, name):
        """``(skeleton, col_factor, layout)``: the skeleton in the new basis and units, its
        columns' factors (:func:`transform_skeleton`) and the input's channel layout; for a
        stream without a skeleton, ``(None, None, None)``."""
        if skeleton is None:
            return None, None, None
        for joint in skeleton.joints:
            axes = [c[0] for c in joint.channels if c.endswith("rotation")]
            if len(axes) == 3 and len(set(axes)) != 3:
                raise FilterError(f"joint {joint.name!r} repeats a rotation axis", name)
        return (*transform_skeleton(skeleton, self.b, self.scale), ChannelLayout.of(skeleton))

    # ----------------------------------------------------------------- root motion
    def _setup_root_motion(self, name):
        skel = self.skeleton
        if skel is None or skel.channel_count == 0:
            raise FilterError("--root-motion needs a mechanical stream (a skeleton with channels)", name)
        hips = None
        for r in skel.roots:
            ch = skel.joints[r].channels
            if len([c for c in ch if c.endswith("position")]) == 3 and len([c for c in ch if c.endswith("rotation")]) == 3:
                hips = r
                break
        if hips is None:
            raise FilterError("--root-motion needs a root joint with three position and three rotation channels", name)
        self.hips = hips
        self.hips_order = skel.rotation_order(hips)
        root_name = "Root"
        while root_name in skel.names:
            root_name += "_"
        joints = [Joint(root_name, -1, (0.0, 0.0, 0.0), skel.joints[hips].channels)]
        for j in skel.joints:
            joints.append(Joint(j.name, j.parent + 1, j.offset, j.channels, j.end_site))
        self.rm_skeleton = Skeleton(tuple(joints))
        self._prev_heading = None
        self._prev_hips = None

    def _final_header(self):
        skel = self.skeleton
        if skel is not None and self.floor and self.shift:
            skel = self._floor_offsets(skel)
        h = self.base_header.replace(skeleton=skel)
        if self.root_motion:
            h = h.replace(skeleton=self._root_skeleton(skel))
        return h

    def _root_skeleton(self, skel):
        joints = list(self.rm_skeleton.joints)
        for k, j in enumerate(skel.joints):  # keep the (floor-shifted) offsets
            joints[k + 1] = Joint(j.name, j.parent + 1, j.offset, j.channels, j.end_site)
        return Skeleton(tuple(joints))

    # ----------------------------------------------------------------- floor
    def _roots_up_cols(self, skel):
        """Per root: the column of its up-axis position channel, or None."""
        out = []
        starts = skel.channel_starts
        for r in skel.roots:
            col = None
            for k, c in enumerate(skel.joints[r].channels):
                if c == "XYZ"[self.up_axis] + "position":
                    col = int(starts[r] + k)
            out.append((r, col))
        return out

    def _floor_offsets(self, skel):
        joints = list(skel.joints)
        for r, col in self._roots_up_cols(skel):
            if col is None:
                o = list(joints[r].offset)
                o[self.up_axis] -= self.shift
                joints[r] = Joint(joints[r].name, joints[r].parent, tuple(o), joints[r].channels, joints[r].end_site)
        return Skeleton(tuple(joints))

    def _heights(self, ch, pos):
        if pos is not None:
            names = self.in_header.markers or self.skeleton.names
            p = pos[:, foot_points(names)]
        else:
            from hal.kinematics import forward

            p = forward(self.skeleton, ch)[:, foot_points(self.skeleton.names)]
        return p[..., self.up_axis] * self.up_sign

    # ----------------------------------------------------------------- frames
    def _transform(self, ch, pos):
        if ch is not None:
            out = ch.copy()
            simple = np.isfinite(self.col_factor)
            out[:, simple] = ch[:, simple] * self.col_factor[simple]
            if not self.identity:
                b = self.b
                for g, (order, cols) in enumerate(self.layout.rot_groups):
                    r = b @ euler_to_matrix(ch[:, cols], order) @ b.T
                    ang = unwrap_degrees(matrix_to_euler(r, order), self._prev_rot[g])
                    if len(ang):
                        self._prev_rot[g] = ang[-1]
                    out[:, cols] = ang
            ch = out
        if pos is not None:
            pos = self.scale * (pos @ self.b.T)
        return ch, pos

    def _apply_floor(self, ch, pos):
        if not self.shift:
            return ch, pos
        if pos is not None:
            pos = pos.copy()
            pos[..., self.up_axis] -= self.up_sign * self.shift
        if ch is not None:
            ch = ch.copy()
            for _r, col in self._roots_up_cols(self.skeleton):
                if col is not None:
                    ch[:, col] -= self.up_sign * self.shift
        return ch, pos

    def _root_motion(self, ch, pos):
        skel = self.skeleton
        s = int(skel.channel_starts[self.hips])
        joint = skel.joints[self.hips]
        pcols = [s + k for k, c in enumerate(joint.channels) if c.endswith("position")]
        rcols = [s + k for k, c in enumerate(joint.channels) if c.endswith("rotation")]
        paxes = ["XYZ".index(joint.channels[c - s][0]) for c in pcols]
        p = np.zeros((len(ch), 3))
        p[:, paxes] = ch[:, pcols]
        rot = euler_to_matrix(ch[:, rcols], self.hips_order)
        up = np.zeros(3)
        up[self.up_axis] = 1.0
        fwd = axis_vector(self.base_header.forward)
        v = rot @ fwd
        v = v - np.outer(v @ up, up)
        heading = np.degrees(np.arctan2(np.cross(fwd, v) @ up, v @ fwd))
        heading = unwrap_degrees(heading, self._prev_heading)
        if len(heading):
            self._prev_heading = heading[-1]
        h = axis_matrix(self.up_axis, np.radians(heading))  # (F, 3, 3)
        ground = p - np.outer(p @ up, up)
        local_p = np.einsum("fba,fb->fa", h, p - ground)
        local_r = np.transpose(h, (0, 2, 1)) @ rot
        hips_ang = unwrap_degrees(matrix_to_euler(local_r, self.hips_order), self._prev_hips)
        if len(hips_ang):
            self._prev_hips = hips_ang[-1]
        root_vals = np.zeros((len(ch), len(joint.channels)))
        root_vals[:, [c - s for c in pcols]] = ground[:, paxes]
        up_col = [c - s for c in rcols][self.hips_order.index("XYZ"[self.up_axis])]
        root_vals[:, up_col] = heading
        new = ch.copy()
        new[:, pcols] = local_p[:, paxes]
        new[:, rcols] = hips_ang
        ch = np.concatenate([root_vals, new], axis=1)
        if pos is not None:
            pos = np.concatenate([ground[:, None], pos], axis=1)
        return ch, pos

    def _emit(self, frames, ch, pos):
        ch, pos = self._apply_floor(ch, pos)
        if self.root_motion and ch is not None:
            ch, pos = self._root_motion(ch, pos)
        return put_frame_arrays(frames, ch, pos)

    def push(self, frames):
        if not frames:
            return []
        ch, pos = frame_arrays(self.in_header, frames)
        if self.root_motion and ch is None:
            raise FilterError("--root-motion needs joint channels in the frames", self.in_header.source or "<stream>")
        ch, pos = self._transform(ch, pos)
        if self.out_header is not None:
            return self._emit(frames, ch, pos)
        self._held.append((frames, ch, pos))
        held = sum(len(f) for f, _, _ in self._held)
        if self.floor_frames is not None and held >= self.floor_frames:
            return self._release()
        return []

    def finish(self):
        if self.out_header is None:
            return self._release()
        return []

    def _release(self):
        heights = []
        left = self.floor_frames
        for frames, ch, pos in self._held:
            n = len(frames) if left is None else min(left, len(frames))
            if n > 0:
                heights.append(self._heights(None if ch is None else ch[:n], None if pos is None else pos[:n]))
            if left is not None:
                left -= n
        h = np.concatenate([x.reshape(-1) for x in heights]) if heights else np.array([])
        h = h[np.isfinite(h)]
        self.shift = float(h.min()) if len(h) else 0.0
        self.out_header = self._final_header()
        out = []
        for frames, ch, pos in self._held:
            out.extend(self._emit(frames, ch, pos))
        self._held = []
        return out
