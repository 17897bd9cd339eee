"""TRC files that tests write, shaped as OpenSim's are."""

from __future__ import annotations

import numpy as np

#: OpenSim's std_walking5 style: 110 steps of 0.04 s, then one of 0.008 s (a last frame
#: exported at the end of the trial, off the 25 Hz grid): 112 frames, 0 to 4.408 s
UNEVEN_TIMES = [round(i * 0.04, 6) for i in range(111)] + [4.408]


def opensim_trc(path, times=UNEVEN_TIMES, rate: float = 25.0, markers=("R.ASIS", "L.ASIS")) -> np.ndarray:
    """A TRC as OpenSim writes one (rates with 2 decimals, times with 6, a tab ending every
    row), its Time column ``times``; returns the ``(frames, markers, 3)`` positions written."""
    frames = len(times)
    pos = np.round(np.random.default_rng(3).normal(0.0, 500.0, (frames, len(markers), 3)), 4)
    lines = ["PathFileType\t4\t(X/Y/Z)\twalk.trc",
             "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
             f"{rate:.2f}\t{rate:.2f}\t{frames}\t{len(markers)}\tmm\t{rate:.2f}\t1\t{frames}",
             "Frame#\tTime\t" + "".join(f"{m}\t\t\t" for m in markers),
             "\t\t" + "\t".join(f"X{i}\tY{i}\tZ{i}" for i in range(1, len(markers) + 1)) + "\t",
             ""]
    for i, t in enumerate(times):
        lines.append(f"{i + 1}\t{t:.6f}\t" + "\t".join(f"{v:.4f}" for v in pos[i].ravel()) + "\t")
    with open(path, "w", newline="\n") as fp:
        fp.write("\n".join(lines) + "\n")
    return pos
