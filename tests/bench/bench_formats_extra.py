"""Reading big TRC and C3D files: our bulk numpy readers against baselines, in the same run.

    python tests/bench/bench_formats_extra.py [--frames 100000] [--markers 41]

TRC: ours vs ``np.loadtxt`` on the same data block (the floor: numpy's C parser
alone, which cannot read empty cells, so it gets a gap-free file) and vs the
``trc-data-reader`` package (a pure-Python TRC reader) when it is installed.
C3D: ours (the c3d library for the parameters, one numpy frombuffer for the
data) vs the c3d library's own frame-by-frame ``read_frames`` and vs ezc3d
when installed. Prints seconds (best of --repeat) and ratios.
"""

from __future__ import annotations

import argparse
import tempfile
import warnings
from pathlib import Path

from common import best  # (puts the checkout on sys.path)
import numpy as np


from formats import c3d as ourc3d  # noqa: E402
from formats import trc  # noqa: E402
from formats.model import MarkerTake  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=100_000)
    ap.add_argument("--markers", type=int, default=41)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    pos = np.round(rng.normal(0, 500, (args.frames, args.markers, 3)), 6)
    full = MarkerTake(pos.copy(), 120.0, [f"M{i}" for i in range(args.markers)], "mm")
    gappy = pos.copy()
    gappy[rng.random(gappy.shape[:2]) < 0.05] = np.nan
    gaps = MarkerTake(gappy, 120.0, full.names, "mm")

    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        trc.write(full, d / "full.trc")
        trc.write(gaps, d / "gaps.trc")
        ourc3d.write(gaps, d / "gaps.c3d")
        mb = (d / "full.trc").stat().st_size / 1e6
        print(f"{args.frames} frames x {args.markers} markers; TRC {mb:.0f} MB, "
              f"C3D {(d / 'gaps.c3d').stat().st_size / 1e6:.0f} MB; best of {args.repeat}")

        ours_full = best(lambda: trc.read(d / "full.trc"), args.repeat)
        ours_gaps = best(lambda: trc.read(d / "gaps.trc"), args.repeat)
        cols = range(2 + 3 * args.markers)  # our writer ends rows with a tab, as OpenSim does
        floor = best(lambda: np.loadtxt(d / "full.trc", skiprows=6, delimiter="\t", usecols=cols),
                     args.repeat)
        print(f"TRC  ours, no gaps            {ours_full:7.3f} s")
        print(f"TRC  ours, 5% empty cells     {ours_gaps:7.3f} s")
        print(f"TRC  np.loadtxt (no gaps)     {floor:7.3f} s   ours/loadtxt = {ours_full / floor:.2f}")
        try:
            from trc import TRCData
        except ImportError:
            print("TRC  trc-data-reader          not installed (pip install trc-data-reader)")
        else:
            peer = best(lambda: TRCData().load(str(d / "gaps.trc")), 1)
            print(f"TRC  trc-data-reader (gaps)   {peer:7.3f} s   peer/ours = {peer / ours_gaps:.1f}x")

        import c3d as c3dlib

        def library():
            with open(d / "gaps.c3d", "rb") as fp, warnings.catch_warnings():
                warnings.simplefilter("ignore")
                r = c3dlib.Reader(fp)
                return np.stack([p[:, :3].copy() for _, p, _ in r.read_frames()])

        ours_c3d = best(lambda: ourc3d.read(d / "gaps.c3d"), args.repeat)
        lib = best(library, 1)
        print(f"C3D  ours                     {ours_c3d:7.3f} s")
        print(f"C3D  c3d read_frames loop     {lib:7.3f} s   library/ours = {lib / ours_c3d:.1f}x")
        try:
            import ezc3d
        except ImportError:
            print("C3D  ezc3d                    not installed (pip install ezc3d)")
        else:
            ez = best(lambda: ezc3d.c3d(str(d / "gaps.c3d")), args.repeat)
            print(f"C3D  ezc3d (C++)              {ez:7.3f} s   ezc3d/ours = {ez / ours_c3d:.2f}x")


if __name__ == "__main__":
    main()
