"""Rotations in plain numpy: Euler angles in any BVH channel order, matrices, quaternions.

Convention, once for the whole project: a joint whose CHANNELS line lists
``Zrotation Xrotation Yrotation`` has the local rotation ``Rz · Rx · Ry``
(column vectors, angles in degrees), the *intrinsic* rotation in the listed
order. This is what Blender's BVH importer and fairmotion compute, and equals
``scipy.spatial.transform.Rotation.from_euler("ZXY", angles, degrees=True)``.

Every function takes arrays with any leading shape: ``angles (..., 3)``,
matrices ``(..., 3, 3)``, quaternions ``(..., 4)`` as ``(w, x, y, z)``; the
``unwrap_*`` functions work along the first axis (frames).

Products of small matrices that must give the same bits everywhere (a reader's
conversion, the IK solver) go through :func:`matmul` (and lengths and dot products
through :func:`norms` and :func:`dots`) — each element the sum of its
products in index order, by numpy's elementwise multiply and add — not through
``np.matmul``, which hands a stack of 3×3 matrices to BLAS, whose kernel is picked
per CPU (with fused multiply-adds on one, without on another) and for some shapes
per stack size.

Also here, the one home of each: the choice among the Euler triples and
quaternion signs of a rotation (``other_branch``, ``nearest_*``, ``unwrap_*``:
continuity from frame to frame), the least-squares rotation between vector
sets (``kabsch``, ``rigid_transform``), and the axis conventions
(``change_of_basis``).
"""

from __future__ import annotations

import numpy as np

from formats.conventions import AXES, ORDERS

_AXIS = {"X": 0, "Y": 1, "Z": 2}


def check_order(order: str) -> str:
    """Return ``order`` upper-cased if it names three distinct axes, else raise ValueError."""
    o = order.upper()
    if o not in ORDERS:
        raise ValueError(f"rotation order {order!r} is not one of {', '.join(ORDERS)}")
    return o


def axis_matrix(axis: int, radians: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` about one coordinate axis (0, 1, 2 = X, Y, Z)."""
    c, s = np.cos(radians), np.sin(radians)
    m = np.zeros(np.shape(radians) + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m[..., axis, axis] = 1.0
    m[..., i, i] = c
    m[..., j, j] = c
    m[..., i, j] = -s
    m[..., j, i] = s
    return m


def matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` for stacks of small matrices ``(..., n, m) @ (..., m, p)`` (leading
    shapes broadcast), each element ``a[i, 0] b[0, k] + a[i, 1] b[1, k] + ...`` summed in
    that order by elementwise ufuncs, each operation rounded once (IEEE): the bits of one
    matrix's product depend on that matrix alone, not on the stack around it, numpy's
    version or the CPU's BLAS."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.shape[-1] != b.shape[-2]:
        raise ValueError(f"matmul: shapes {a.shape} and {b.shape} do not multiply")
    n, m, p = a.shape[-2], a.shape[-1], b.shape[-1]
    out = np.empty(np.broadcast_shapes(a.shape[:-2], b.shape[:-2]) + (n, p))
    for i in range(n):
        for k in range(p):
            acc = a[..., i, 0] * b[..., 0, k]
            for j in range(1, m):
                acc = acc + a[..., i, j] * b[..., j, k]
            out[..., i, k] = acc
    return out


def norms(v: np.ndarray) -> np.ndarray:
    """``|v|`` of vectors ``(..., 3)``, written out (``sqrt(x*x + y*y + z*z)``): each
    length's bits depend on its vector alone (``np.linalg.norm`` of one vector is BLAS's dot)."""
    return np.sqrt(v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1] + v[..., 2] * v[..., 2])


def dots(v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """``v · a`` of vectors ``v (..., 3)`` with one ``a (3,)``, written out (not BLAS's gemv)."""
    return v[..., 0] * a[0] + v[..., 1] * a[1] + v[..., 2] * a[2]


def euler_to_matrix(degrees: np.ndarray, order: str) -> np.ndarray:
    """``R = R_order[0](a0) · R_order[1](a1) · R_order[2](a2)`` for angles ``(..., 3)`` in degrees."""
    order = check_order(order)
    rad = np.radians(np.asarray(degrees, dtype=np.float64))
    m = axis_matrix(_AXIS[order[0]], rad[..., 0])
    for k in (1, 2):
        m = m @ axis_matrix(_AXIS[order[k]], rad[..., k])
    return m


def matrix_to_euler(m: np.ndarray, order: str) -> np.ndarray:
    """Angles ``(..., 3)`` in degrees, in ``order``, with ``euler_to_matrix(result, order) == m``.

    The middle angle lies in [-90, 90]; at gimbal lock (middle angle ±90) the
    last angle is set to 0 and the first takes the whole remaining rotation.
    """
    order = check_order(order)
    m = np.asarray(m, dtype=np.float64)
    i, j, k = (_AXIS[a] for a in order)
    s = 1.0 if (j - i) % 3 == 1 else -1.0  # +1 for the cyclic orders XYZ, YZX, ZXY
    sin_b = np.clip(s * m[..., i, k], -1.0, 1.0)
    b = np.arcsin(sin_b)
    a = np.arctan2(-s * m[..., j, k], m[..., k, k])
    c = np.arctan2(-s * m[..., i, j], m[..., i, i])
    lock = np.abs(sin_b) > 1.0 - 1e-12
    if np.any(lock):
        a = np.where(lock, np.arctan2(s * m[..., k, j], m[..., j, j]), a)
        c = np.where(lock, 0.0, c)
    return np.degrees(np.stack([a, b, c], axis=-1))


def matrix_to_quat(m: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` as ``(w, x, y, z)`` with ``w >= 0``."""
    m = np.asarray(m, dtype=np.float64)
    t = np.stack([
        1.0 + m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2],
        1.0 + m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2],
        1.0 - m[..., 0, 0] + m[..., 1, 1] - m[..., 2, 2],
        1.0 - m[..., 0, 0] - m[..., 1, 1] + m[..., 2, 2],
    ], axis=-1)
    best = np.argmax(t, axis=-1)
    q = np.empty(m.shape[:-2] + (4,))
    # Shepperd's method: divide by the largest component for stability.
    cand = [
        np.stack([t[..., 0], m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]], -1),
        np.stack([m[..., 2, 1] - m[..., 1, 2], t[..., 1], m[..., 0, 1] + m[..., 1, 0], m[..., 0, 2] + m[..., 2, 0]], -1),
        np.stack([m[..., 0, 2] - m[..., 2, 0], m[..., 0, 1] + m[..., 1, 0], t[..., 2], m[..., 1, 2] + m[..., 2, 1]], -1),
        np.stack([m[..., 1, 0] - m[..., 0, 1], m[..., 0, 2] + m[..., 2, 0], m[..., 1, 2] + m[..., 2, 1], t[..., 3]], -1),
    ]
    for n in range(4):
        sel = best == n
        q[sel] = cand[n][sel] / (2.0 * np.sqrt(t[..., n][sel]))[..., None]
    q *= np.where(q[..., :1] < 0, -1.0, 1.0)
    return q


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` from quaternions ``(w, x, y, z)`` (normalised first)."""
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def euler_to_quat(degrees: np.ndarray, order: str) -> np.ndarray:
    return matrix_to_quat(euler_to_matrix(degrees, order))


def quat_to_euler(q: np.ndarray, order: str) -> np.ndarray:
    return matrix_to_euler(quat_to_matrix(q), order)


def slerp(q0: np.ndarray, q1: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Spherical linear interpolation along the shorter arc; ``t`` broadcasts against ``q[..., 0]``."""
    q0 = np.asarray(q0, dtype=np.float64)
    q1 = np.asarray(q1, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)[..., None]
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_t = np.sin(theta)
    near = sin_t < 1e-9
    safe = np.where(near, 1.0, sin_t)
    w0 = np.where(near, 1.0 - t, np.sin((1.0 - t) * theta) / safe)
    w1 = np.where(near, t, np.sin(t * theta) / safe)
    out = w0 * q0 + w1 * q1
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


# --------------------------------------------------------------------------- continuity
#
# One rotation has many Euler triples: every angle may move by whole turns,
# and ``(a, b, c)`` and ``(a + 180, 180 - b, c + 180)`` are the same rotation
# (``other_branch``); ``q`` and ``-q`` are the same quaternion. The functions
# below pick among them: ``nearest_*`` the one closest to a reference,
# frame by frame; ``unwrap_*`` along the frames (axis 0), each frame the one
# closest to the frame before.


def other_branch(angles: np.ndarray) -> np.ndarray:
    """The second Euler triple of the same rotation: ``(a + 180, 180 - b, c + 180)``.

    True in every order of this project's convention (``R_i(180) R_j(180) = R_k(180)``
    and ``R_k(180)`` turns the middle axis round). Angles ``(..., 3)`` in degrees.
    """
    a, b, c = angles[..., 0], angles[..., 1], angles[..., 2]
    return np.stack([a + 180.0, 180.0 - b, c + 180.0], axis=-1)


def nearest_turn(angles: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Each angle shifted by whole turns to lie within 180 degrees of ``ref`` (broadcast)."""
    return angles - 360.0 * np.round((angles - ref) / 360.0)


def nearest_euler(q: np.ndarray, order: str, ref: np.ndarray) -> np.ndarray:
    """Euler angles ``(..., 3)`` of quaternions ``q (..., 4)`` in ``order``: of the two
    branches and all whole turns, the triple nearest ``ref`` (degrees, summed absolute
    difference; the principal branch on a tie)."""
    a = quat_to_euler(q, order)
    b = nearest_turn(other_branch(a), ref)
    a = nearest_turn(a, ref)
    da = np.abs(a - ref).sum(axis=-1, keepdims=True)
    db = np.abs(b - ref).sum(axis=-1, keepdims=True)
    return np.where(db < da, b, a)


def unwrap_degrees(angles: np.ndarray, prev: np.ndarray | None = None) -> np.ndarray:
    """Angles ``(F, ...)`` in degrees shifted by whole turns so that each frame lies
    within 180 degrees of the one before (360-degree jumps removed), the first
    frame within 180 of ``prev`` (the frame before these, already unwrapped) if given.

    ``nearest_turn`` applied frame after frame, computed at once. A value that
    needs no shift is returned bit for bit, a shifted one is moved by an exact
    multiple of 360. A missing value (NaN) is no step: the frames after it keep
    the shift of the frames before it.
    """
    angles = np.asarray(angles, dtype=np.float64)
    if prev is None:
        return _unwrapped(angles)[0]
    prev = np.asarray(prev, dtype=np.float64)
    return _unwrapped(angles, prev, np.zeros(prev.shape))[0]


def _unwrapped(angles: np.ndarray, before: np.ndarray | None = None, turns: np.ndarray | None = None):
    """:func:`unwrap_degrees`' arithmetic: ``(result, the last frame's turns)``. ``before``:
    the frame before these as it was given, ``turns``: the whole turns it was shifted by
    (None: the first frame is the first). Steps are taken between the angles as given, so
    that blocks carrying ``before`` and ``turns`` give the whole track's bits, a step of
    exactly half a turn included."""
    if before is None:
        if not len(angles):
            return angles.copy(), None
        rest, last = _unwrapped(angles[1:], angles[0], np.zeros(angles.shape[1:]))
        return np.concatenate([angles[:1], rest]), last
    steps = np.diff(np.concatenate([before[None], angles]), axis=0)
    t = np.round(steps / 360.0)
    t[np.isnan(t)] = 0.0
    t = np.cumsum(np.concatenate([turns[None], t]), axis=0)[1:]
    # Where no turn is due, the angle as it is: a -0.0 stays -0.0 (x - 360 * -0.0 would not),
    # whatever the sign of zero the sum of the turns before it came to.
    return np.where(t == 0.0, angles, angles - 360.0 * t), (t[-1] if len(t) else turns)


def unwrap_euler(angles: np.ndarray, carry: dict | None = None) -> np.ndarray:
    """Euler triples ``(F, 3)`` along frames made continuous: branch, then whole turns.

    ``matrix_to_euler`` always returns the branch with ``|b| <= 90``, which
    jumps by up to 180 degrees where a joint's middle angle passes 90. Here
    each frame takes the triple (of its two, :func:`other_branch`) nearest the
    previous frame's choice (frame 0: the first; distance: the sum of the three
    differences, each taken modulo a turn; on a tie the branch stays), then
    :func:`unwrap_degrees` removes 360-degree jumps. Angles needing neither
    are returned bit for bit.

    ``carry``: a dict kept across calls on consecutive blocks of one track (empty at
    the first): it holds the last frame's triple, branch and turns, so that the
    blocks give, bit for bit, what one call on all the frames gives.
    """
    e1 = np.asarray(angles, dtype=np.float64)
    before = carry.get("raw") if carry else None
    start = 0  # the branch of the frame before these (0: the first)
    if before is not None:
        if not len(e1):
            return e1.copy()
        e1 = np.concatenate([before[None], e1])
        start = carry["branch"]
    frames = e1.shape[0]
    branch = np.zeros(frames, dtype=np.int64)

    def dist(x, y):
        d = x - y
        return np.abs(d - 360.0 * np.round(d / 360.0)).sum(axis=-1)

    if frames >= 2:
        d11 = dist(e1[:-1], e1[1:])
        # The two triples of a frame are at least 360 apart, so by the triangle
        # inequality a step under 180 on the first branch never prefers the second.
        if start or not d11.max() < 180.0:
            e2 = other_branch(e1)
            # Frame f's branch as a function of frame f-1's: stay on a tie.
            to_second_from_first = dist(e1[:-1], e2[1:]) < d11
            stay_on_second = dist(e2[:-1], e2[1:]) <= dist(e2[:-1], e1[1:])
            # Each step is one of four maps: keep, swap, always-first, always-second.
            # The branch at f is the last constant map's value, flipped once per swap since.
            const = np.ones(frames, dtype=bool)  # frame 0: always its known branch
            const[1:] = to_second_from_first == stay_on_second
            value = np.zeros(frames, dtype=np.int64)  # where const: the branch it always gives
            value[0] = start
            value[1:] = to_second_from_first & stay_on_second
            swap = np.zeros(frames, dtype=np.int64)
            swap[1:] = to_second_from_first & ~stay_on_second
            last = np.maximum.accumulate(np.where(const, np.arange(frames), 0))
            swaps = np.cumsum(swap)
            branch = (value[last] + swaps - swaps[last]) % 2
    chosen = np.where(branch[:, None] == 1, other_branch(e1), e1) if branch.any() else e1
    if before is not None:
        out, turns = _unwrapped(chosen[1:], carry["chosen"], carry["turns"])
    else:
        out, turns = _unwrapped(chosen)
    if carry is not None and len(out):
        carry.update(raw=e1[-1].copy(), branch=int(branch[-1]), chosen=chosen[-1].copy(), turns=turns)
    return out


def unwrap_quat(q: np.ndarray, prev: np.ndarray | None = None) -> np.ndarray:
    """Quaternions ``(F, ..., 4)`` with signs flipped so each lies in the same
    hemisphere as the one before (the first as ``prev``, if given): ``q`` and
    ``-q`` are the same rotation, and a filter must not see the jump between them."""
    if len(q) == 0:
        return q
    first = q[:1] if prev is None else np.asarray(prev)[None]
    x = np.concatenate([first, q], axis=0)
    dots = np.sum(x[1:] * x[:-1], axis=-1)
    signs = np.cumprod(np.where(dots < 0, -1.0, 1.0), axis=0)
    return q * signs[..., None]


# --------------------------------------------------------------------------- fitting


def kabsch(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Proper rotations ``R`` (det +1) minimising ``sum_k |R a_k - b_k|^2``, by SVD.

    ``a`` and ``b`` are vectors ``(..., K, 3)`` whose leading shapes broadcast:
    ``(K, 3)`` rest vectors against ``(F, K, 3)`` observed ones give ``(F, 3, 3)``.
    Returns ``(R, sv)``, ``sv (..., 3)`` the singular values of ``sum_k a_k b_kᵀ``,
    largest first: ``sv[..., 1]`` near 0 means the vectors are (nearly) collinear and
    the turn about their line is not determined. Where every vector is zero
    (``sv[..., 0] == 0``) ``R`` is the identity. A reflection fits mirrored data
    better; the result is still a rotation (the best one).
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    h = np.swapaxes(a, -1, -2) @ b
    u, sv, vt = np.linalg.svd(h)
    v = np.swapaxes(vt, -1, -2)
    ut = np.swapaxes(u, -1, -2)
    d = np.sign(np.linalg.det(v @ ut))
    d = np.where(d == 0, 1.0, d)
    v = v.copy()
    v[..., :, 2] *= d[..., None]
    r = v @ ut
    void = sv[..., 0] <= 1e-300  # nothing observed (every vector zero): no rotation
    if np.any(void):
        r = np.where(void[..., None, None], np.eye(3), r)
    return r, sv


def rigid_transform(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rotation ``R``, translation ``t`` with ``dst ≈ src @ R.T + t`` (least squares) for
    points ``(K, 3)``: :func:`kabsch` of the points about their centroids. Returns
    ``(R, t, sv)``; ``sv[1]`` near 0: the points are collinear (see :func:`kabsch`)."""
    src = np.asarray(src, dtype=np.float64)
    dst = np.asarray(dst, dtype=np.float64)
    cs, cd = src.mean(axis=0), dst.mean(axis=0)
    r, sv = kabsch(src - cs, dst - cd)
    return r, cd - r @ cs, sv


# --------------------------------------------------------------------------- axis conventions


def axis_vector(name: str) -> np.ndarray:
    name = name.strip().lower()
    if name not in AXES:
        raise ValueError(f"axis {name!r} is not one of {', '.join(AXES)}")
    v = np.zeros(3)
    v["xyz".index(name[-1])] = -1.0 if name.startswith("-") else 1.0
    return v


def change_of_basis(from_up: str, from_forward: str, to_up: str, to_forward: str) -> np.ndarray:
    """``B`` with ``B·from_up = to_up``, ``B·from_forward = to_forward``, ``det B = +1``."""
    fu, ff, tu, tf = (axis_vector(a) for a in (from_up, from_forward, to_up, to_forward))
    if abs(fu @ ff) > 0 or abs(tu @ tf) > 0:
        raise ValueError("the up and forward axes must be perpendicular")
    src = np.stack([ff, fu, np.cross(ff, fu)], axis=1)
    dst = np.stack([tf, tu, np.cross(tf, tu)], axis=1)
    return dst @ src.T
