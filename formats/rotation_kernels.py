"""numba kernel for the least-squares rotation of every frame, by our own arithmetic.

:func:`formats.rotations.kabsch` (the plain-numpy reference) fits by LAPACK's SVD,
whose last bits are LAPACK's and BLAS's: they change with the library's version and
the kernel it picks for the CPU. :func:`kabsch` here fits each frame on its own by
Horn's quaternion method (J. Opt. Soc. Am. A 4, 1987): with ``S = sum_k a_k b_kᵀ`` the
best proper rotation is the unit quaternion of the largest eigenvalue of a symmetric
4×4 matrix made of ``S``'s entries, found by cyclic Jacobi rotations. Only additions,
multiplications, divisions and square roots, each rounded once, in a fixed order per
frame: a frame's rotation has the same bits however many frames are fitted with it,
compiled or not (``MOCAPCTL_NO_JIT=1``), on any numpy. Tests compare it with the SVD
reference (tests/test_rotation_kernels.py).

The kernel is self-contained (numba's cache does not see other modules).
"""

from __future__ import annotations

import math

import numpy as np

from formats.jit import jit

#: Jacobi sweeps at most; a 4×4 converges to rounding in well under ten
SWEEPS = 32


@jit(nogil=True)
def _largest_eigenvector(n, v):
    """The unit eigenvector of the largest eigenvalue of the symmetric ``n (4, 4)``
    (overwritten) into ``v (4,)``: cyclic Jacobi until what is off the diagonal is below
    1e-18 of it, then the largest diagonal entry (the first on a tie: a zero matrix
    gives ``(1, 0, 0, 0)``)."""
    e = np.zeros((4, 4))
    for i in range(4):
        e[i, i] = 1.0
    for _ in range(SWEEPS):
        off = 0.0
        for p in range(3):
            for q in range(p + 1, 4):
                off += n[p, q] * n[p, q]
        diag = n[0, 0] * n[0, 0] + n[1, 1] * n[1, 1] + n[2, 2] * n[2, 2] + n[3, 3] * n[3, 3]
        if off <= 1e-36 * diag:  # off the diagonal, below 1e-18 of it: converged
            break
        for p in range(3):
            for q in range(p + 1, 4):
                apq = n[p, q]
                if apq == 0.0:
                    continue
                theta = (n[q, q] - n[p, p]) / (2.0 * apq)
                t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(4):  # n <- Jᵀ n J, columns then rows
                    akp = n[k, p]
                    akq = n[k, q]
                    n[k, p] = c * akp - s * akq
                    n[k, q] = s * akp + c * akq
                for k in range(4):
                    apk = n[p, k]
                    aqk = n[q, k]
                    n[p, k] = c * apk - s * aqk
                    n[q, k] = s * apk + c * aqk
                n[p, q] = 0.0
                n[q, p] = 0.0
                for k in range(4):  # e <- e J
                    ekp = e[k, p]
                    ekq = e[k, q]
                    e[k, p] = c * ekp - s * ekq
                    e[k, q] = s * ekp + c * ekq
    best = 0
    for i in range(1, 4):
        if n[i, i] > n[best, best]:
            best = i
    norm = math.sqrt(e[0, best] * e[0, best] + e[1, best] * e[1, best]
                     + e[2, best] * e[2, best] + e[3, best] * e[3, best])
    for i in range(4):
        v[i] = e[i, best] / norm


@jit(nogil=True)
def kabsch_frames(a, b, out):
    """For each frame f the proper rotation ``out[f] (3, 3)`` minimising
    ``sum_k |R a_k - b[f, k]|^2``: ``a (K, 3)`` rest vectors, ``b (F, K, 3)`` observed
    ones. Where every observed vector is zero, the identity."""
    frames = b.shape[0]
    kk = a.shape[0]
    sm = np.zeros((3, 3))
    n = np.zeros((4, 4))
    q = np.zeros(4)
    for f in range(frames):
        for i in range(3):
            for j in range(3):
                acc = 0.0
                for k in range(kk):
                    acc += a[k, i] * b[f, k, j]
                sm[i, j] = acc
        sxx, sxy, sxz = sm[0, 0], sm[0, 1], sm[0, 2]
        syx, syy, syz = sm[1, 0], sm[1, 1], sm[1, 2]
        szx, szy, szz = sm[2, 0], sm[2, 1], sm[2, 2]
        n[0, 0] = sxx + syy + szz
        n[1, 1] = sxx - syy - szz
        n[2, 2] = -sxx + syy - szz
        n[3, 3] = -sxx - syy + szz
        n[0, 1] = n[1, 0] = syz - szy
        n[0, 2] = n[2, 0] = szx - sxz
        n[0, 3] = n[3, 0] = sxy - syx
        n[1, 2] = n[2, 1] = sxy + syx
        n[1, 3] = n[3, 1] = szx + sxz
        n[2, 3] = n[3, 2] = syz + szy
        _largest_eigenvector(n, q)
        w, x, y, z = q[0], q[1], q[2], q[3]
        out[f, 0, 0] = w * w + x * x - y * y - z * z
        out[f, 0, 1] = 2.0 * (x * y - w * z)
        out[f, 0, 2] = 2.0 * (x * z + w * y)
        out[f, 1, 0] = 2.0 * (x * y + w * z)
        out[f, 1, 1] = w * w - x * x + y * y - z * z
        out[f, 1, 2] = 2.0 * (y * z - w * x)
        out[f, 2, 0] = 2.0 * (x * z - w * y)
        out[f, 2, 1] = 2.0 * (y * z + w * x)
        out[f, 2, 2] = w * w - x * x - y * y + z * z


def kabsch(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(F, 3, 3)``: :func:`formats.rotations.kabsch`'s rotations for rest vectors
    ``a (K, 3)`` and observed ``b (F, K, 3)``, each frame fitted on its own by
    :func:`kabsch_frames` (its bits independent of the other frames)."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    b = np.ascontiguousarray(b, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3 or b.ndim != 3 or b.shape[1:] != a.shape:
        raise ValueError(f"kabsch: rest vectors {a.shape} and observed {b.shape} do not match")
    out = np.empty((b.shape[0], 3, 3))
    kabsch_frames(a, b, out)
    return out
