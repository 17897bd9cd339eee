"""Inverse kinematics: joint angles from marker positions, one marker per joint.

The paper's optical-to-mechanical direction (AOA → BVH): given a
:class:`formats.model.Skeleton` and world positions ``(F, J, 3)`` where marker
i belongs to joint i, find every joint's local rotation (and the root's
translation) so that forward kinematics (``hal.kinematics``) puts
each joint on its marker. Everything is vectorised over frames; the loop runs
over joints only. A frame's arithmetic never depends on the frames solved with it:
products of small matrices go through ``formats.rotations.matmul`` (elementwise,
not BLAS), lengths and dot products are written out, and the least-squares fit is
``formats.rotation_kernels.kabsch`` (a kernel fitting each frame on its own, not
LAPACK's SVD over the stack), so a take solved in blocks of any size gives the
whole take's bits (:class:`Solver`), on any numpy and any CPU's BLAS.

Per joint j, with its parent's world rotation ``W_p`` already solved (the
identity for a root), the local rotation ``R_j`` makes ``W_p · R_j`` carry
the rest vectors of j's *targets* onto the observed vectors ``p_t - p_j``:

* targets are j's children whose OFFSET is not zero. When every child has a
  zero OFFSET (CMU's Hips → LHipJoint, RHipJoint, LowerBack) the search
  reaches through them to the first descendants off the joint, with the
  summed OFFSETs as rest vectors; the zero-length joints in between then get
  the rotation that puts their own descendants in place;
* two or more targets whose rest vectors are not all parallel: the least
  squares rotation, a proper rotation with det +1 (``formats.rotation_kernels.kabsch``,
  each frame by Horn's quaternion method; ``formats.rotations.kabsch``, by SVD, is
  its reference);
* one target (or parallel ones): the rotation of least twist, the shortest
  arc from the rest bone to the observed bone, in the parent's frame;
* no target (a leaf without End Site, a joint whose descendants have no
  marker): the identity.

Position channels take the observed local translation (the root's from the
root marker; any other joint with position channels likewise), with
``replace`` or ``add`` semantics as in ``hal.kinematics``. Bone
lengths are not changed to fit the markers: their disagreement with the
hierarchy is measured and reported, as are the missing markers filled by
linear interpolation before solving (``hal.gaps``, the first and last
sightings held); the angles are made continuous along the frames
(``formats.rotations.unwrap_euler``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from formats.conventions import POSITION_MODES
from formats.model import POSITION_CHANNELS, Joint, Skeleton
from formats.rotations import check_order, dots, matmul, matrix_to_euler, norms, unwrap_euler
from hal import gaps
from hal.errors import KinematicsError

#: bone lengths may differ from the hierarchy by this fraction of the
#: skeleton's height before :meth:`IKReport.notes` mentions it.
DEFAULT_TOLERANCE = 1e-3

# A rest vector shorter than this fraction of the skeleton's height has no
# direction (a zero OFFSET); observed vectors shorter than it leave the joint
# at the identity in that frame.
_ZERO = 1e-9


# --------------------------------------------------------------------------- report

@dataclass
class IKReport:
    """What the solver had to do and how well the markers fit the hierarchy.

    Lengths are in the markers' units. ``bone_max``/``bone_mean`` are the
    largest and mean ``| |p_child - p_parent| - |OFFSET| |`` over every frame
    and every bone of fixed length (a child without position channels);
    ``residual_max`` is the largest distance between a marker and where
    forward kinematics of the solution puts its joint.
    """

    frames: int
    height: float
    filled: int = 0  # marker positions (frame, marker) filled by interpolation
    gaps: int = 0  # runs of consecutive missing frames that were filled
    unobserved: list[str] = field(default_factory=list)  # joints never seen
    bone_max: float = 0.0
    bone_mean: float = 0.0
    bone_worst: str | None = None
    residual_max: float = 0.0
    tolerance: float = DEFAULT_TOLERANCE

    @property
    def lengths_disagree(self) -> bool:
        return self.bone_max > self.tolerance * self.height

    def notes(self) -> list[str]:
        """One line each for what a user should know (empty when nothing happened)."""
        out = []
        if self.filled:
            out.append(f"filled {self.filled} missing marker positions "
                       f"({self.gaps} gaps) by linear interpolation")
        if self.unobserved:
            out.append(f"no marker for {len(self.unobserved)} joints (left unposed): "
                       + ", ".join(self.unobserved))
        if self.lengths_disagree:
            out.append(f"bone lengths differ from the hierarchy: max {self.bone_max:.6g} "
                       f"({self.bone_worst}), mean {self.bone_mean:.6g} "
                       f"(skeleton height {self.height:.6g})")
        if self.residual_max > self.tolerance * self.height:
            out.append(f"markers are up to {self.residual_max:.6g} from their joints after IK")
        return out


@dataclass
class IKResult:
    skeleton: Skeleton  # the hierarchy with the channels written
    channels: np.ndarray  # (F, skeleton.channel_count)
    report: IKReport


# --------------------------------------------------------------------------- geometry

def rest_positions(skeleton: Skeleton) -> np.ndarray:
    """``(J, 3)`` joint positions of the rest pose: OFFSETs summed down the tree."""
    pos = np.zeros((len(skeleton), 3))
    for j, p in enumerate(skeleton.parents):
        pos[j] = skeleton.offsets[j] + (pos[p] if p >= 0 else 0.0)
    return pos


def rest_height(skeleton: Skeleton) -> float:
    """The extent of the rest pose: the longest side of its bounding box (1.0 if it is a point)."""
    pos = rest_positions(skeleton)
    h = float(np.max(pos.max(axis=0) - pos.min(axis=0))) if len(pos) else 0.0
    return h if h > 0 else 1.0


def min_rotation(a: np.ndarray, b: np.ndarray, scale: float | None = None) -> np.ndarray:
    """``(F, 3, 3)`` rotations of least twist taking direction ``a (3,)`` onto ``b (F, 3)``.

    The shortest arc (axis ``a × b``); opposite directions turn half way
    round an axis perpendicular to ``a``; a zero ``b`` (shorter than a billionth of
    the longest ``b``, or of ``scale`` if given: the longest of the whole take when
    ``b`` is a block of it) gives the identity.
    """
    a = np.asarray(a, dtype=np.float64)
    a = a / norms(a)
    b = np.asarray(b, dtype=np.float64)
    nb = norms(b)
    small = nb <= _ZERO * max(1.0, float(nb.max(initial=0.0)) if scale is None else scale)
    bu = b / np.where(small, 1.0, nb)[..., None]
    v = np.cross(a, bu)
    c = dots(bu, a)
    opposite = (1.0 + c) < 1e-12
    # Rodrigues for the shortest arc: R = c I + [v]x + v v^T / (1 + c)
    r = v[:, :, None] * (v / np.where(opposite, 1.0, 1.0 + c)[:, None])[:, None, :]
    r[:, 0, 0] += c
    r[:, 1, 1] += c
    r[:, 2, 2] += c
    r[:, 0, 1] -= v[:, 2]
    r[:, 0, 2] += v[:, 1]
    r[:, 1, 0] += v[:, 2]
    r[:, 1, 2] -= v[:, 0]
    r[:, 2, 0] -= v[:, 1]
    r[:, 2, 1] += v[:, 0]
    if np.any(opposite):
        n = _perpendicular(a)
        r[opposite] = 2.0 * np.outer(n, n) - np.eye(3)
    if np.any(small):
        r[small] = np.eye(3)
    return r


def _perpendicular(a: np.ndarray) -> np.ndarray:
    e = np.zeros(3)
    e[int(np.argmin(np.abs(a)))] = 1.0
    n = np.cross(a, e)
    return n / norms(n)


# --------------------------------------------------------------------------- solver

@dataclass(frozen=True)
class _Plan:
    """What each joint is solved from, worked out once from the hierarchy."""

    targets: list  # per joint: list of (target joint, rest vector in the joint's frame)
    method: list  # per joint: "none" | "one" | "kabsch"


def _plan(skeleton: Skeleton, seen: np.ndarray, eps: float) -> _Plan:
    offsets = skeleton.offsets
    children = skeleton.children
    targets, methods = [], []
    for j in range(len(skeleton)):
        direct = [(c, offsets[c]) for c in children[j]
                  if seen[c] and norms(offsets[c]) > eps]
        if not direct:  # every child is on the joint: reach through them
            stack = [(c, offsets[c]) for c in reversed(children[j])]
            while stack:
                c, v = stack.pop()
                if norms(v) > eps:
                    if seen[c]:
                        direct.append((c, v))
                    continue
                stack.extend((d, v + offsets[d]) for d in reversed(children[c]))
        if skeleton.joints[j].end_site or not direct:
            methods.append("none")
            targets.append([])
            continue
        vecs = np.array([v for _, v in direct])
        longest = vecs[int(np.argmax(norms(vecs)))]
        unit = longest / norms(longest)
        spread = norms(np.cross(vecs, unit)).max()
        methods.append("kabsch" if len(direct) >= 2 and spread > eps else "one")
        targets.append(direct)
    return _Plan(targets, methods)


def default_order(skeleton: Skeleton) -> str:
    """The rotation order most joints of ``skeleton`` use (``ZXY`` if none has three)."""
    counts: dict[str, int] = {}
    for i in range(len(skeleton)):
        o = skeleton.rotation_order(i)
        if len(o) == 3:
            counts[o] = counts.get(o, 0) + 1
    return max(counts, key=counts.get) if counts else "ZXY"


def solve(skeleton: Skeleton, positions: np.ndarray, rotation_order: str | None = None,
          position_channels: str = "replace", tolerance: float = DEFAULT_TOLERANCE,
          check: bool = True) -> IKResult:
    """Joint angles putting every joint of ``skeleton`` on its marker.

    ``positions`` is ``(F, J, 3)``, marker i for joint i, NaN where a marker
    was not seen (filled first; a joint never seen gets no constraint, which
    is an error for a joint other joints hang from). The result's skeleton
    has three rotation channels, in the joint's own order or
    ``rotation_order``, on every joint that had a target, and position
    channels on every root. ``check`` runs forward kinematics on the result
    to measure :attr:`IKReport.residual_max` (about a third of the time).
    A take too long to hold: :class:`Solver`, a block at a time.
    """
    pos = np.asarray(positions, dtype=np.float64)
    if pos.ndim != 3 or pos.shape[1:] != (len(skeleton), 3):
        _check_args(skeleton, pos, rotation_order, position_channels)
    seen = np.all(np.isfinite(pos), axis=-1).any(axis=0)  # (J,) markers seen at least once
    solver = Solver(skeleton, seen, pos.shape[0], rotation_order, position_channels, tolerance, check)
    filled, gap_counts = gaps.fill_gaps(pos)  # linear; before the first and after the last sighting, held
    channels = solver.block(filled)
    return IKResult(solver.skeleton, channels, solver.finish(gap_counts))


def _check_args(skeleton: Skeleton, pos: np.ndarray | None, rotation_order, position_channels) -> str | None:
    if position_channels not in POSITION_MODES:
        raise ValueError(f"position_channels must be one of {POSITION_MODES}")
    order = check_order(rotation_order) if rotation_order else None
    if pos is not None and (pos.ndim != 3 or pos.shape[1:] != (len(skeleton), 3)):
        raise KinematicsError(f"markers have shape {pos.shape}, the skeleton needs (frames, {len(skeleton)}, 3)")
    return order


class NotStreamable(Exception):
    """A take solved a block at a time came out otherwise than it would have whole (see
    :meth:`Solver.finish`): solve it whole."""


class Solver:
    """:func:`solve` on a take given in consecutive blocks (``block``, in order, then
    ``finish``): the channels and the report one call on the whole take gives, in memory
    that does not grow with the take. What the solver needs from the whole take comes
    from a first pass: ``seen`` (which markers are seen in some frame) and ``frames``;
    the blocks come with their gaps filled as the whole take's are
    (:class:`hal.gaps.BlockFill`). Angles are unwrapped across blocks (the last frame
    carried). The one whole-take quantity left, the largest observed bone of a joint
    with one target (below a billionth of it a bone has no direction), is the largest so
    far; :meth:`finish` raises :class:`NotStreamable` if a frame was decided otherwise
    than the final figure decides it (the report's mean bone error is summed by block,
    so it may differ from the whole take's in its last bits)."""

    def __init__(self, skeleton: Skeleton, seen: np.ndarray, frames: int, rotation_order: str | None = None,
                 position_channels: str = "replace", tolerance: float = DEFAULT_TOLERANCE, check: bool = True):
        order_override = _check_args(skeleton, None, rotation_order, position_channels)
        n = len(skeleton)
        self.source = skeleton
        self.seen = seen = np.asarray(seen, dtype=bool)
        self.position_channels, self.check = position_channels, check
        self.height = height = rest_height(skeleton)
        parents, children = skeleton.parents, skeleton.children
        for j in range(n):
            needed = parents[j] < 0 or any(seen[c] for c in children[j])
            if needed and not seen[j] and frames:
                raise KinematicsError(f"joint {skeleton.names[j]!r} has no marker in any frame, "
                                      "but its position is needed to pose the skeleton")
        self.plan = _plan(skeleton, seen, _ZERO * height)
        self.skeleton = _with_channels(skeleton, [self.plan.method[j] != "none" for j in range(n)], order_override)
        self.report = IKReport(frames=frames, height=height, tolerance=tolerance,
                               unobserved=[skeleton.names[j] for j in range(n)
                                           if not seen[j] and not skeleton.joints[j].end_site])
        self._carry = [{} for _ in range(n)]  # unwrap_euler's, per joint
        self._top = np.zeros(n)  # per joint with one target: the largest observed bone so far
        self._low = np.full(n, np.inf)  # ... and the shortest it did not call too short
        self._nan = False
        self._blocks = 0
        self._bones = None  # (largest error, its joint, sum, count)
        self._residual = 0.0

    def block(self, pos: np.ndarray) -> np.ndarray:
        """The channels ``(F, C)`` of the next block's frames, its positions ``(F, J, 3)`` filled."""
        skeleton, plan, seen = self.source, self.plan, self.seen
        n = len(skeleton)
        frames = pos.shape[0]
        self._blocks += 1
        parents = skeleton.parents
        # Solve rotations root to leaves, on (J, F, 3): each joint's track contiguous.
        jp = np.ascontiguousarray(pos.transpose(1, 0, 2))
        eye = np.broadcast_to(np.eye(3), (frames, 3, 3))
        world = [None] * n
        local = [None] * n
        for j in range(n):
            wp = None if parents[j] < 0 else world[parents[j]]
            method = plan.method[j]
            if method == "none":
                r = eye
            else:
                tj = plan.targets[j]
                obs = np.stack([jp[c] - jp[j] for c, _ in tj], axis=1)  # (F, K, 3) world
                if wp is not None:
                    obs = matmul(obs, wp)  # into the parent's frame: wp^T applied to each vector
                rest = np.array([v for _, v in tj])
                if method == "kabsch":
                    from formats.rotation_kernels import kabsch  # numba: imported when a joint needs it

                    r = kabsch(rest, obs)
                else:
                    unit = rest[int(np.argmax(norms(rest)))]
                    unit = unit / norms(unit)
                    weights = dots(rest, unit)  # signed lengths along the common direction
                    b = obs[:, 0] if len(tj) == 1 else matmul(weights[None], obs)[:, 0]
                    r = min_rotation(unit, b, scale=self._bone_scale(j, b))
            local[j] = r
            world[j] = r if wp is None else matmul(wp, r)

        out_skel = self.skeleton
        channels = np.zeros((frames, out_skel.channel_count))
        starts = out_skel.channel_starts
        offsets = skeleton.offsets
        position_channels = self.position_channels
        for j, joint in enumerate(out_skel.joints):
            rot_cols = [starts[j] + k for k, c in enumerate(joint.channels) if c.endswith("rotation")]
            if len(rot_cols) == 3 and plan.method[j] != "none":
                channels[:, rot_cols] = unwrap_euler(matrix_to_euler(local[j], out_skel.rotation_order(j)),
                                                     self._carry[j])
            pos_cols = [(starts[j] + k, POSITION_CHANNELS.index(c)) for k, c in enumerate(joint.channels)
                        if c.endswith("position")]
            if pos_cols and seen[j]:
                if parents[j] < 0:
                    t = jp[j]
                else:
                    p = parents[j]
                    t = matmul((jp[j] - jp[p])[:, None, :], world[p])[:, 0]
                for col, axis in pos_cols:
                    channels[:, col] = t[:, axis] - (offsets[j, axis] if position_channels == "add" else 0.0)
            elif pos_cols and position_channels == "replace":
                for col, axis in pos_cols:  # no marker: keep the joint at its OFFSET
                    channels[:, col] = offsets[j, axis]

        self._bone_errors(pos)
        if self.check and frames:
            from hal.kinematics import forward

            fk = forward(out_skel, channels, position_channels)
            d = norms(fk[:, seen] - pos[:, seen])
            self._residual = float(np.maximum(self._residual, d.max())) if d.size else self._residual
        return channels

    def _bone_scale(self, j: int, b: np.ndarray) -> float:
        """The largest ``|b|`` so far of joint ``j`` (:func:`min_rotation`'s ``scale``), and
        the bookkeeping :meth:`finish` checks it by."""
        nb = norms(b)
        top = self._top[j] = max(self._top[j], float(nb.max(initial=0.0)))
        if np.isnan(top) or np.isnan(nb).any():
            self._nan = True
        big = nb[nb > _ZERO * max(1.0, top)]
        if big.size:
            self._low[j] = min(self._low[j], float(big.min()))
        return top

    def _bone_errors(self, pos: np.ndarray) -> None:
        skeleton, seen = self.source, self.seen
        bones = [j for j in range(len(skeleton)) if skeleton.parents[j] >= 0 and seen[j]
                 and seen[skeleton.parents[j]]
                 and not any(c.endswith("position") for c in skeleton.joints[j].channels)]
        if not bones or not pos.shape[0]:
            return
        b = np.array(bones)
        obs = norms(pos[:, b] - pos[:, skeleton.parents[b]])  # (F, B)
        dev = np.abs(obs - norms(skeleton.offsets[b]))
        worst = np.unravel_index(int(np.argmax(dev)), dev.shape)
        big, name = dev[worst], skeleton.names[bones[worst[1]]]
        if self._bones is None:
            self._bones = (big, name, dev.sum(), dev.size)
        else:
            top, top_name, total, count = self._bones
            if big > top:
                top, top_name = big, name
            self._bones = (top, top_name, total + dev.sum(), count + dev.size)

    def finish(self, counts: gaps.GapCounts) -> IKReport:
        """The report, with the gap filler's ``counts``; :class:`NotStreamable` if a block
        was solved otherwise than the whole take would have been."""
        if self._blocks > 1:
            limit = _ZERO * np.maximum(1.0, self._top)
            if self._nan or np.any(self._low <= limit):
                raise NotStreamable("a bone's shortest observed length was decided before its longest was seen")
        report = self.report
        report.filled, report.gaps = counts.filled_frames, counts.filled
        if self._bones is not None:
            top, name, total, count = self._bones
            report.bone_max, report.bone_mean, report.bone_worst = float(top), float(total / count), name
        if self.check and report.frames:
            report.residual_max = self._residual
        return report


def _with_channels(skeleton: Skeleton, posed: list[bool], order: str | None) -> Skeleton:
    """The hierarchy with the channels IK writes.

    Position channels stay as they are (a root gets all three); a posed
    joint gets three rotation channels in ``order``, its own order, or the
    skeleton's most common one; an unposed joint keeps its rotation
    channels (re-ordered to ``order`` when it has three).
    """
    fallback = order or default_order(skeleton)
    joints = []
    for j, joint in enumerate(skeleton.joints):
        if joint.end_site:
            joints.append(joint)
            continue
        pos = [c for c in joint.channels if c.endswith("position")]
        if joint.parent < 0:
            pos += [c for c in POSITION_CHANNELS if c not in pos]
        own = skeleton.rotation_order(j)
        if posed[j] or len(own) == 3:
            rot_order = order or (own if len(own) == 3 else fallback)
            rot = [f"{a}rotation" for a in rot_order]
        else:
            rot = [c for c in joint.channels if c.endswith("rotation")]
        joints.append(Joint(joint.name, joint.parent, joint.offset, tuple(pos + rot), joint.end_site))
    return Skeleton(tuple(joints))


# --------------------------------------------------------------------------- re-expressing

def reorder_rotations(skeleton: Skeleton, channels: np.ndarray, order: str,
                      carry: dict | None = None) -> tuple[Skeleton, np.ndarray]:
    """The same motion with every joint's rotation written as three channels in ``order``.

    Forward kinematics is unchanged (to rounding); angles are unwrapped
    across frames. Position channels keep their values; a joint without
    rotation channels gets none. ``carry``: a dict kept across calls on consecutive
    blocks of one take (empty at the first): the blocks then give what the whole take
    gives, the angles unwrapped across them.
    """
    from formats.pose import local_rotations
    from hal.kinematics import check_channels

    order = check_order(order)
    channels = check_channels(skeleton, channels)
    rot = local_rotations(skeleton, channels)
    joints = []
    for j, joint in enumerate(skeleton.joints):
        pos = [c for c in joint.channels if c.endswith("position")]
        rot_ch = [f"{a}rotation" for a in order] if skeleton.rotation_order(j) else []
        joints.append(Joint(joint.name, joint.parent, joint.offset, tuple(pos + rot_ch), joint.end_site))
    out = Skeleton(tuple(joints))
    values = np.zeros((channels.shape[0], out.channel_count))
    s_in, s_out = skeleton.channel_starts, out.channel_starts
    for j, joint in enumerate(skeleton.joints):
        names_in = list(joint.channels)
        for k, c in enumerate(out.joints[j].channels):
            if c.endswith("position"):
                values[:, s_out[j] + k] = channels[:, s_in[j] + names_in.index(c)]
        if out.rotation_order(j):
            cols = [s_out[j] + k for k, c in enumerate(out.joints[j].channels) if c.endswith("rotation")]
            values[:, cols] = unwrap_euler(matrix_to_euler(rot[:, j], order),
                                           None if carry is None else carry.setdefault(j, {}))
    return out, values
