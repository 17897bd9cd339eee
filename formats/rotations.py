"""Rotations in plain numpy: Euler angles in any BVH channel order, matrices, quaternions.

Convention, once for the whole project: a joint whose CHANNELS line lists
``Zrotation Xrotation Yrotation`` has the local rotation ``Rz · Rx · Ry``
(column vectors, angles in degrees), the *intrinsic* rotation in the listed
order. This is what Blender's BVH importer and fairmotion compute, and equals
``scipy.spatial.transform.Rotation.from_euler("ZXY", angles, degrees=True)``.

Every function takes arrays with any leading shape: ``angles (..., 3)``,
matrices ``(..., 3, 3)``, quaternions ``(..., 4)`` as ``(w, x, y, z)``.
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


def unwrap_degrees(angles: np.ndarray, axis: int = 0) -> np.ndarray:
    """Remove 360° jumps along ``axis`` (frames), so filters see a continuous signal."""
    return np.degrees(np.unwrap(np.radians(angles), axis=axis))


def continuous_euler(prev: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Shift each angle by whole turns to lie within 180° of ``prev`` (same shape)."""
    return angles - 360.0 * np.round((angles - prev) / 360.0)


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
