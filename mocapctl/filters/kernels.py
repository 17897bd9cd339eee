"""numba kernel of the zero-phase Butterworth filter (numpy reference: ``butterworth.py``).

Self-contained (numba's cache does not see other modules): everything is
passed in as arguments.
"""

from __future__ import annotations

import numpy as np

from formats.jit import jit


@jit
def _sos_pass(sos, zi, buf, n, scale, reverse):
    """Filter ``buf[:n]`` in place through every section, states ``zi * scale``."""
    for s in range(sos.shape[0]):
        b0, b1, b2, a1, a2 = sos[s, 0], sos[s, 1], sos[s, 2], sos[s, 4], sos[s, 5]
        z0 = zi[s, 0] * scale
        z1 = zi[s, 1] * scale
        for m in range(n):
            k = n - 1 - m if reverse else m
            xn = buf[k]
            yn = b0 * xn + z0
            z0 = b1 * xn - a1 * yn + z1
            z1 = b2 * xn - a2 * yn
            buf[k] = yn


@jit
def filtfilt_columns(sos, zi, x, padlen, left_cut, right_cut, out):
    """Zero-phase filter each column of ``x (N, C)`` into ``out``, segment by segment
    between non-finite values (left as they are); see ``butterworth.filtfilt_ref``."""
    n_rows, n_cols = x.shape
    buf = np.empty(n_rows + 2 * padlen + 2)
    for c in range(n_cols):
        r = 0
        while r < n_rows:
            if not np.isfinite(x[r, c]):
                out[r, c] = x[r, c]
                r += 1
                continue
            s = r
            while r < n_rows and np.isfinite(x[r, c]):
                r += 1
            e = r
            n = e - s
            if n < 2:
                out[s, c] = x[s, c]
                continue
            pl = min(padlen, n - 1)
            lcut = left_cut and s == 0
            rcut = right_cut and e == n_rows
            lp = 0 if lcut else pl
            rp = 0 if rcut else pl
            x0 = x[s, c]
            x1 = x[e - 1, c]
            for m in range(lp):
                buf[m] = 2.0 * x0 - x[s + lp - m, c]
            for m in range(n):
                buf[lp + m] = x[s + m, c]
            for m in range(rp):
                buf[lp + n + m] = 2.0 * x1 - x[e - 2 - m, c]
            total = lp + n + rp
            _sos_pass(sos, zi, buf, total, buf[0], False)
            _sos_pass(sos, zi, buf, total, buf[total - 1], True)
            for m in range(n):
                out[s + m, c] = buf[lp + m]
