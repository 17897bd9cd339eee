"""Butterworth low-pass design and zero-phase filtering, in numpy (no scipy at run time).

Design: the analog prototype's poles ``exp(i*pi*(2k+n+1)/(2n))``, scaled to
the pre-warped cutoff ``2*fs*tan(pi*fc/fs)``, mapped by the bilinear
transform ``z = (2fs + s)/(2fs - s)``, all zeros at ``z = -1``; conjugate
pole pairs become second-order sections ``[b0 b1 b2 1 a1 a2]`` each with unit
gain at DC (the same filter as ``scipy.signal.butter(n, fc, fs=fs,
output="sos")``, sections ordered differently).

Zero-phase: forward then backward through the sections, after an odd
extension of ``padlen`` samples at each end and with initial states for a
constant signal (what ``scipy.signal.sosfiltfilt`` does). The result has the
gain squared: 0.5 (-6 dB) at the cutoff, no phase lag.

The sample loop is a numba kernel (``mocapctl.filters.kernels``); this
module holds the design and a plain numpy reference of the same loop.
"""

from __future__ import annotations

import numpy as np


def butter_sos(order: int, cutoff: float, rate: float) -> np.ndarray:
    """Second-order sections ``(ceil(order/2), 6)`` of a digital Butterworth low-pass."""
    if order < 1:
        raise ValueError("filter order must be at least 1")
    if not 0 < cutoff < rate / 2:
        raise ValueError(f"cutoff {cutoff:g} Hz must lie between 0 and the Nyquist frequency {rate / 2:g} Hz")
    fs2 = 2.0 * rate
    warped = fs2 * np.tan(np.pi * cutoff / rate)
    k = np.arange(order)
    poles_s = warped * np.exp(1j * np.pi * (2 * k + order + 1) / (2 * order))
    poles_z = (fs2 + poles_s) / (fs2 - poles_s)
    sections = []
    upper = sorted((p for p in poles_z if p.imag > 1e-12), key=lambda p: abs(p))
    for p in upper:
        a = np.array([1.0, -2.0 * p.real, abs(p) ** 2])
        sections.append(np.concatenate([np.array([1.0, 2.0, 1.0]) * a.sum() / 4.0, a]))
    if order % 2:
        p = min(poles_z, key=lambda p: abs(p.imag)).real
        a = np.array([1.0, -p, 0.0])
        sections.insert(0, np.concatenate([np.array([1.0, 1.0, 0.0]) * a.sum() / 2.0, a]))
    return np.array(sections)


def sos_zi(sos: np.ndarray) -> np.ndarray:
    """``(sections, 2)`` transposed-direct-form-II states of a unit constant input."""
    zi = np.empty((len(sos), 2))
    scale = 1.0
    for s, (b0, b1, b2, _a0, a1, a2) in enumerate(sos):
        g = (b0 + b1 + b2) / (1.0 + a1 + a2)
        zi[s, 1] = (b2 - a2 * g) * scale
        zi[s, 0] = (b1 - a1 * g) * scale + zi[s, 1]
        scale *= g
    return zi


def default_padlen(sos: np.ndarray) -> int:
    """scipy's ``sosfiltfilt`` default padding for these sections."""
    zeros = min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))
    return 3 * (2 * len(sos) + 1 - zeros)


def settle_length(sos: np.ndarray, tol: float = 1e-7) -> int:
    """Samples after which the impulse response's remaining mass is below ``tol``
    (relative): how far a wrong initial state is still felt."""
    n = 64
    while True:
        x = np.zeros(n)
        x[0] = 1.0
        h = np.abs(sosfilt_ref(sos, x[:, None], np.zeros((len(sos), 2)))[:, 0])
        tail = np.cumsum(h[::-1])[::-1] / h.sum()
        if tail[-1] < tol * 1e-3 or n >= 1 << 22:
            return int(np.argmax(tail < tol)) + 1
        n *= 4


def sosfilt_ref(sos: np.ndarray, x: np.ndarray, zi: np.ndarray) -> np.ndarray:
    """Filter the columns of ``x (N, C)`` with initial states ``zi (S, 2)`` or ``(S, 2, C)``."""
    y = np.array(x, dtype=np.float64, copy=True)
    z = np.broadcast_to(zi[..., None] if zi.ndim == 2 else zi, (len(sos), 2, y.shape[1])).copy()
    for s, (b0, b1, b2, _a0, a1, a2) in enumerate(sos):
        z0, z1 = z[s, 0], z[s, 1]
        for n in range(len(y)):
            xn = y[n].copy()
            yn = b0 * xn + z0
            z0 = b1 * xn - a1 * yn + z1
            z1 = b2 * xn - a2 * yn
            y[n] = yn
    return y


def filtfilt_segment_ref(sos, zi, x, padlen, left_cut=False, right_cut=False):
    """Zero-phase filtering of one finite 1-D segment ``x``.

    At a real edge the segment is extended by an odd reflection of
    ``min(padlen, len - 1)`` samples; at a cut edge (``left_cut`` /
    ``right_cut``: the signal goes on beyond the window) it is not extended,
    and the pass starts from the state of a constant signal.
    """
    x = np.asarray(x, dtype=np.float64)
    n = len(x)
    if n < 2:
        return x.copy()
    pl = min(padlen, n - 1)
    left = [] if left_cut else [2 * x[0] - x[pl:0:-1]]
    right = [] if right_cut else [2 * x[-1] - x[-2:-pl - 2:-1]]
    ext = np.concatenate(left + [x] + right)
    y = sosfilt_ref(sos, ext[:, None], zi * ext[0])[:, 0]
    y = sosfilt_ref(sos, y[::-1, None], zi * y[-1])[::-1, 0]
    start = 0 if left_cut else pl
    return y[start:start + n]


def filtfilt_ref(sos, x, padlen=None, left_cut=False, right_cut=False):
    """Each column of ``x (N, C)`` filtered segment by segment (NaN frames stay NaN)."""
    x = np.asarray(x, dtype=np.float64)
    padlen = default_padlen(sos) if padlen is None else padlen
    zi = sos_zi(sos)
    out = x.copy()
    for c in range(x.shape[1]):
        col = x[:, c]
        ok = np.isfinite(col)
        edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(np.int8), [0]])))
        for s, e in zip(edges[::2], edges[1::2]):
            out[s:e, c] = filtfilt_segment_ref(sos, zi, col[s:e], padlen,
                                               left_cut and s == 0, right_cut and e == len(col))
    return out
