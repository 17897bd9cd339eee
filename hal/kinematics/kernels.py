"""numba kernels for forward kinematics over flat skeleton arrays.

The arrays come from :func:`hal.kinematics.prepare` (cached per Skeleton):

* ``parents (J,) int64``: parent index, -1 for a root; a parent comes before
  its children (depth-first order), so one pass in index order suffices and
  no recursion is needed however deep the hierarchy;
* ``offsets (J, 3) float64``: rest OFFSETs;
* ``rot_cols (J, 3) int64``: column of the joint's k-th rotation channel in
  CHANNELS order, -1 when it has fewer than k + 1; ``rot_axes (J, 3) int64``:
  the axis (0, 1, 2 = X, Y, Z) of that channel;
* ``pos_cols (J, 3) int64``: column of the joint's X/Y/Z position channel,
  -1 when it has none for that axis;
* ``add``: False — a position channel replaces that axis of the OFFSET;
  True — it is added to it.

A joint's world rotation is ``W_parent · A_0(a_0) · A_1(a_1) · A_2(a_2)``
(column vectors, degrees, the CHANNELS order) and its world position
``p_parent + W_parent · t``. Multiplying by an axis rotation only mixes two
columns, so the kernel never builds the local matrices.

Kernels are self-contained (numba's cache does not see other modules and
freezes globals): everything arrives as an argument. ``fk_serial`` runs on
one thread; ``fk_parallel`` splits frames into blocks over numba's threads.
"""

from __future__ import annotations

import math

import numpy as np

from formats.jit import DISABLED, jit

if DISABLED:
    prange = range
else:
    from numba import prange


@jit(nogil=True)
def sincos_degrees(deg, s_out, c_out):
    """``sin`` and ``cos`` of every angle in ``deg`` (degrees, any shape, C order).

    Branch-free so that LLVM vectorises it (about 5x faster than ``math.sin`` and
    ``math.cos``): the angle is reduced to [-45, 45] degrees, which is exact in
    floating point, then fdlibm's ``__kernel_sin``/``__kernel_cos`` polynomials
    (error below one ulp on [-pi/4, pi/4]) are picked by quadrant.
    """
    a = deg.ravel()
    so = s_out.ravel()
    co = c_out.ravel()
    d2r = math.pi / 180.0
    for i in range(a.shape[0]):
        d = a[i]
        q = math.floor(d * (1.0 / 90.0) + 0.5)
        x = (d - 90.0 * q) * d2r
        z = x * x
        s = x + x * z * (-1.66666666666666324348e-01 + z * (8.33333333332248946124e-03 + z * (
            -1.98412698298579493134e-04 + z * (2.75573137070700676789e-06 + z * (
                -2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)))))
        w = z * z
        r = (z * (4.16666666666666019037e-02 + z * (-1.38888888888741095749e-03
                                                   + z * 2.48015872894767294178e-05))
             + w * w * (-2.75573143513906633035e-07 + z * (2.08757232129817482790e-09
                                                          + z * -1.13596475577881948265e-11)))
        hz = 0.5 * z
        w = 1.0 - hz
        c = w + (((1.0 - w) - hz) + z * r)
        m = q - 4.0 * math.floor(q * 0.25)  # quadrant 0..3
        swap = m == 1.0 or m == 3.0
        ss = c if swap else s
        cc = s if swap else c
        so[i] = -ss if m >= 2.0 else ss
        co[i] = -cc if (m == 1.0 or m == 2.0) else cc


@jit(nogil=True)
def _fk_frames(parents, offsets, rot_cols, rot_axes, pos_cols, add, channels,
               pos_out, rot_out, want_rot, start, stop, world, sn, cs):
    """Frames ``start:stop``. Scratch: ``world (J, 3, 3)`` for the world rotations,
    ``sn``, ``cs`` ``(>= stop - start, C)`` for the sines and cosines of the channels."""
    n = parents.shape[0]
    sincos_degrees(channels[start:stop], sn[:stop - start], cs[:stop - start])
    for f in range(start, stop):
        row = channels[f]
        srow = sn[f - start]
        crow = cs[f - start]
        for j in range(n):
            # local translation: the OFFSET with position channels applied
            t0 = offsets[j, 0]
            t1 = offsets[j, 1]
            t2 = offsets[j, 2]
            c = pos_cols[j, 0]
            if c >= 0:
                t0 = t0 + row[c] if add else row[c]
            c = pos_cols[j, 1]
            if c >= 0:
                t1 = t1 + row[c] if add else row[c]
            c = pos_cols[j, 2]
            if c >= 0:
                t2 = t2 + row[c] if add else row[c]
            p = parents[j]
            if p < 0:
                m00, m01, m02 = 1.0, 0.0, 0.0
                m10, m11, m12 = 0.0, 1.0, 0.0
                m20, m21, m22 = 0.0, 0.0, 1.0
                pos_out[f, j, 0] = t0
                pos_out[f, j, 1] = t1
                pos_out[f, j, 2] = t2
            else:
                m00, m01, m02 = world[p, 0, 0], world[p, 0, 1], world[p, 0, 2]
                m10, m11, m12 = world[p, 1, 0], world[p, 1, 1], world[p, 1, 2]
                m20, m21, m22 = world[p, 2, 0], world[p, 2, 1], world[p, 2, 2]
                pos_out[f, j, 0] = pos_out[f, p, 0] + m00 * t0 + m01 * t1 + m02 * t2
                pos_out[f, j, 1] = pos_out[f, p, 1] + m10 * t0 + m11 * t1 + m12 * t2
                pos_out[f, j, 2] = pos_out[f, p, 2] + m20 * t0 + m21 * t1 + m22 * t2
            # world rotation: right-multiply by each axis rotation in CHANNELS order;
            # M · R_axis only mixes the two columns other than the axis
            for k in range(3):
                c = rot_cols[j, k]
                if c < 0:
                    break
                ca = crow[c]
                sa = srow[c]
                axis = rot_axes[j, k]
                if axis == 0:  # columns 1, 2
                    m01, m02 = m01 * ca + m02 * sa, m02 * ca - m01 * sa
                    m11, m12 = m11 * ca + m12 * sa, m12 * ca - m11 * sa
                    m21, m22 = m21 * ca + m22 * sa, m22 * ca - m21 * sa
                elif axis == 1:  # columns 2, 0
                    m02, m00 = m02 * ca + m00 * sa, m00 * ca - m02 * sa
                    m12, m10 = m12 * ca + m10 * sa, m10 * ca - m12 * sa
                    m22, m20 = m22 * ca + m20 * sa, m20 * ca - m22 * sa
                else:  # columns 0, 1
                    m00, m01 = m00 * ca + m01 * sa, m01 * ca - m00 * sa
                    m10, m11 = m10 * ca + m11 * sa, m11 * ca - m10 * sa
                    m20, m21 = m20 * ca + m21 * sa, m21 * ca - m20 * sa
            world[j, 0, 0], world[j, 0, 1], world[j, 0, 2] = m00, m01, m02
            world[j, 1, 0], world[j, 1, 1], world[j, 1, 2] = m10, m11, m12
            world[j, 2, 0], world[j, 2, 1], world[j, 2, 2] = m20, m21, m22
            if want_rot:
                for a in range(3):
                    for b in range(3):
                        rot_out[f, j, a, b] = world[j, a, b]


@jit(nogil=True)
def fk_serial(parents, offsets, rot_cols, rot_axes, pos_cols, add, channels,
              pos_out, rot_out, want_rot, block):
    """World positions into ``pos_out (F, J, 3)`` (and rotations into ``rot_out (F, J, 3, 3)``
    when ``want_rot``; otherwise ``rot_out`` may be any float64 4-d array) on one thread,
    ``block`` frames at a time."""
    n = parents.shape[0]
    frames = channels.shape[0]
    world = np.empty((n, 3, 3))
    sn = np.empty((block, channels.shape[1]))
    cs = np.empty((block, channels.shape[1]))
    for start in range(0, frames, block):
        _fk_frames(parents, offsets, rot_cols, rot_axes, pos_cols, add, channels,
                   pos_out, rot_out, want_rot, start, min(start + block, frames), world, sn, cs)


@jit(parallel=True, nogil=True)
def fk_parallel(parents, offsets, rot_cols, rot_axes, pos_cols, add, channels,
                pos_out, rot_out, want_rot, block):
    """:func:`fk_serial` with the blocks of frames spread over numba's threads."""
    frames = channels.shape[0]
    blocks = (frames + block - 1) // block
    for b in prange(blocks):
        world = np.empty((parents.shape[0], 3, 3))
        sn = np.empty((block, channels.shape[1]))
        cs = np.empty((block, channels.shape[1]))
        start = b * block
        _fk_frames(parents, offsets, rot_cols, rot_axes, pos_cols, add, channels,
                   pos_out, rot_out, want_rot, start, min(start + block, frames), world, sn, cs)
